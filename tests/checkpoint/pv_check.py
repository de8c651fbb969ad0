"""Open a run's snapshots.xdmf the way a user does, with the reader ParaView picks for the file type, and check
what it shows against the .h5 files (h5py): at every snapshot time the particles as points AND vertex cells
with their fields (values compared), the walls as cells (segments in 2-D, triangles in 3-D, counted from the
.xdmf), the contact network as line cells with its force fields; then render the last time to a PNG and check
that the picture is not empty. Run with pvbatch (under xvfb-run where there is no display).

Usage: pvbatch pv_check.py OUT PNG
The file is opened by relative paths: "./snapshots.xdmf" from inside OUT and "<OUT's name>/snapshots.xdmf" from
OUT's parent. (A bare "snapshots.xdmf" from inside OUT is not supported by ParaView 5.11's Xdmf3 readers: they
take the directory of a name without a slash to be the name itself; cases/README.md, "output".)"""
import os
import sys
import xml.etree.ElementTree as ET

import h5py
import numpy as np
from paraview.simple import ColorBy, GetActiveViewOrCreate, OpenDataFile, ResetCamera, SaveScreenshot, Show, Threshold

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import field_table  # noqa: E402

out, png = os.path.abspath(sys.argv[1]), os.path.abspath(sys.argv[2])
fails = []
# The particles' point arrays: the field table's in_snapshot fields but x (the points), and the owning rank.
SOURCE = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..")
POINT_ARRAYS = {f["name"] for f in field_table.particle_fields(SOURCE) if "in_snapshot" in f["phases"] and f["name"] != "x"} | {"rank"}


def check(ok, what):
    if not ok:
        fails.append(what)
        print("FAIL:", what)


# Expected, from the .xdmf text and the .h5 files.
root = ET.parse(os.path.join(out, "snapshots.xdmf")).getroot()
collections = {g.get("Name"): g for g in root.findall("Domain/Grid")}
steps = collections["particles"].findall("Grid")
files = [g.find("Geometry/DataItem").text.split(":")[0] for g in steps]
times = [float(g.find("Time").get("Value")) for g in steps]


def wall_cells(t):
    if "walls" not in collections:
        return 0
    for g in collections["walls"].findall("Grid"):
        if abs(float(g.find("Time").get("Value")) - t) <= 1e-12 * max(1.0, t):
            return sum(int(s.find("Topology").get("NumberOfElements")) for s in g.findall("Grid"))
    return 0


def blocks(reader, t):
    reader.UpdatePipeline(t)  # (simple.UpdatePipeline would drop t = 0 as "no time")
    data = reader.GetClientSideObject().GetOutputDataObject(0)  # pvbatch: the reader's own output
    found = []
    it = data.NewIterator()
    it.InitTraversal()
    while not it.IsDoneWithTraversal():
        found.append(it.GetCurrentDataObject())
        it.GoToNextItem()
    return found


def arrays(fields):
    return {fields.GetArrayName(k): fields.GetArray(k) for k in range(fields.GetNumberOfArrays())}


def to_numpy(a):
    n, c = a.GetNumberOfTuples(), a.GetNumberOfComponents()
    return np.array([a.GetTuple(k) for k in range(n)]).reshape(n, c).squeeze()


def check_time(reader, label, k):
    t = times[k]
    bs = blocks(reader, t)
    with h5py.File(os.path.join(out, files[k]), "r") as f:
        n = f["particles/x"].shape[0]
        m = int(f["contacts"].attrs["count"]) if "contacts" in f else 0
        parts = [b for b in bs if "radius" in arrays(b.GetPointData())]
        check(len(parts) == 1, f"{label} t={t}: one particle block, got {len(parts)}")
        if parts:
            b = parts[0]
            check(b.GetNumberOfPoints() == n and b.GetNumberOfCells() == n,
                  f"{label} t={t}: particles {b.GetNumberOfPoints()} points / {b.GetNumberOfCells()} cells, expected {n} / {n}")
            pd = arrays(b.GetPointData())
            want = POINT_ARRAYS
            check(want <= set(pd), f"{label} t={t}: particle fields {sorted(pd)} lack {sorted(want - set(pd))}")
            if n and want <= set(pd):
                for name in sorted(want):  # every array as the .h5 dataset of its name
                    check(np.array_equal(to_numpy(pd[name]).reshape(f["particles/" + name].shape), f["particles/" + name][:]),
                          f"{label} t={t}: {name} differs from /particles/{name}")
                check(np.allclose(to_numpy(pd["radius"]), f["particles/radius"][:], rtol=0, atol=0),
                      f"{label} t={t}: radii differ")
                xyz = np.array([b.GetPoint(i) for i in range(n)])
                check(np.array_equal(xyz, f["particles/x"][:]), f"{label} t={t}: positions differ")
        lines = [b for b in bs if "force_normal" in arrays(b.GetCellData())]
        if m > 0:
            check(len(lines) == 1, f"{label} t={t}: one contact block, got {len(lines)}")
            if lines:
                b = lines[0]
                check(b.GetNumberOfCells() == m and b.GetNumberOfPoints() == 2 * m,
                      f"{label} t={t}: contacts {b.GetNumberOfCells()} cells / {b.GetNumberOfPoints()} points, expected {m} / {2 * m}")
                cd = arrays(b.GetCellData())
                want = {"force_normal", "force_tangential", "normal", "overlap", "point", "id_i", "id_j"}
                check(want <= set(cd), f"{label} t={t}: contact fields {sorted(cd)} lack {sorted(want - set(cd))}")
                if want <= set(cd):
                    check(np.array_equal(to_numpy(cd["force_normal"]), f["contacts/force_normal"][:]),
                          f"{label} t={t}: contact normal forces differ")
                    check(all(b.GetCell(c).GetNumberOfPoints() == 2 for c in range(m)), f"{label} t={t}: a contact cell is not a line")
        else:
            check(not lines, f"{label} t={t}: a contact block where the file has none")
    walls = [b for b in bs if b.GetPointData().GetNumberOfArrays() == 0 and b.GetCellData().GetNumberOfArrays() == 0]
    want_walls = wall_cells(t)
    got_walls = sum(b.GetNumberOfCells() for b in walls)
    check(got_walls == want_walls, f"{label} t={t}: {got_walls} wall cells, the .xdmf has {want_walls}")
    return n, m, got_walls


# 1. From inside the output folder.
os.chdir(out)
reader = OpenDataFile("./snapshots.xdmf")
name = reader.GetXMLName()
check(name.startswith("Xdmf3Reader"), f"ParaView picked {name}, not an Xdmf3 reader, for .xdmf")
got_times = list(reader.TimestepValues)
check(len(got_times) == len(times) and np.allclose(got_times, times, rtol=1e-12, atol=0),
      f"times {got_times} vs the .xdmf's {times}")
summary = [check_time(reader, "./snapshots.xdmf", k) for k in range(len(times))]

# 2. From the parent folder.
os.chdir(os.path.dirname(out))
reader2 = OpenDataFile(os.path.join(os.path.basename(out), "snapshots.xdmf"))
check_time(reader2, "parent/snapshots.xdmf", len(times) - 1)

# 3. The last time rendered offscreen: walls (and every cell) as grey edges, the particles as spheres coloured by
# speed, the contact lines coloured by their normal force.
os.chdir(out)
view = GetActiveViewOrCreate("RenderView")
view.ViewSize = [800, 600]
view.UseColorPaletteForBackground = 0
view.Background = [1, 1, 1]
view.OrientationAxesVisibility = 0
view.ViewTime = times[-1]
edges = Show(reader, view)
edges.SetRepresentationType("Wireframe")
ColorBy(edges, None)
edges.AmbientColor = edges.DiffuseColor = [0.6, 0.6, 0.6]
# The Xdmf3 reader's blocks have no names: a threshold on an array each block alone carries picks it out.
particles = Show(Threshold(Input=reader, Scalars=["POINTS", "radius"], LowerThreshold=0.0, UpperThreshold=1e30), view)
particles.SetRepresentationType("Points")
ColorBy(particles, ("POINTS", "v", "Magnitude"))
particles.RescaleTransferFunctionToDataRange(True, False)
particles.PointSize = 6
particles.RenderPointsAsSpheres = 1
if summary[-1][1] > 0:
    chains = Show(Threshold(Input=reader, Scalars=["CELLS", "force_normal"], LowerThreshold=-1e30, UpperThreshold=1e30), view)
    ColorBy(chains, ("CELLS", "force_normal"))
    chains.RescaleTransferFunctionToDataRange(True, False)
    chains.LineWidth = 3
with h5py.File(os.path.join(out, files[-1]), "r") as f:
    three_d = bool(np.any(f["particles/x"][:, 2] != 0))
if three_d:
    view.CameraPosition, view.CameraFocalPoint, view.CameraViewUp = [2.5, 2.0, 3.0], [0, 0, 0], [0, 1, 0]
ResetCamera(view)
SaveScreenshot(png, view, ImageResolution=[800, 600])
import matplotlib.image as mpimg  # noqa: E402  (after ParaView has rendered)

img = mpimg.imread(png)[..., :3]
drawn = np.mean(np.any(img < 0.95, axis=2))
colours = len(np.unique((img.reshape(-1, 3) * 255).astype(np.uint8), axis=0))
check(drawn > 0.005 and colours > 8, f"{png}: {drawn:.4f} of the pixels drawn, {colours} colours: empty picture")

if fails:
    print(f"FAIL: {len(fails)} check(s) failed")
    sys.exit(1)
n, m, w = summary[-1]
print(f"PASS: {name} opened ./snapshots.xdmf and {os.path.basename(out)}/snapshots.xdmf: {len(times)} times; at the last "
      f"{n} particles (points and vertex cells, 8 fields, values as in the .h5), {w} wall cells, {m} contact lines; "
      f"{png}: {100 * drawn:.1f} % of the pixels drawn")
