"""Check OUT/snapshots.xdmf against the snapshot .h5 files and its wall collection against the case
tests/checkpoint/ckpt_case.yaml (a 2-D box, a piston plane at x = 0.0045 + 0.3 t, a gate plane removed
at t = 0.0004): usage check_xdmf.py OUT EXPECTED_STEPS."""
import os
import sys
import xml.etree.ElementTree as ET

import h5py

out, expected = sys.argv[1], int(sys.argv[2])
root = ET.parse(os.path.join(out, "snapshots.xdmf")).getroot()
assert root.tag == "Xdmf", root.tag
series = root.find("Domain/Grid")
assert series.get("GridType") == "Collection" and series.get("CollectionType") == "Temporal"
grids = series.findall("Grid")
assert len(grids) == expected, f"{len(grids)} snapshots, expected {expected}"
times = []
for g in grids:
    times.append(float(g.find("Time").get("Value")))
    topo = g.find("Topology")
    assert topo.get("TopologyType") == "Polyvertex"
    n = int(topo.get("NumberOfElements"))
    geo = g.find("Geometry")
    assert geo.get("GeometryType") == "XYZ"
    items = [("geometry", geo.find("DataItem"))] + [(a.get("Name"), a.find("DataItem")) for a in g.findall("Attribute")]
    names = {name for name, _ in items}
    assert {"geometry", "velocity", "spin", "radius", "id", "rank"} <= names, names
    for name, item in items:
        dims = tuple(int(d) for d in item.get("Dimensions").split())
        assert dims[0] == n, (name, dims, n)
        path, dataset = item.text.strip().split(":", 1)
        with h5py.File(os.path.join(out, path), "r") as f:
            shape = f[dataset].shape
            assert shape == dims, f"{path}:{dataset} has shape {shape}, the xdmf says {dims}"
            assert abs(f.attrs["time"] - times[-1]) <= 1e-12 * max(1.0, abs(times[-1])), (f.attrs["time"], times[-1])
            if name == "rank":
                assert set(f[dataset][:]) <= {0, 1}
assert times == sorted(times) and len(set(times)) == len(times), times

# Walls: one spatial collection per snapshot, at the same times, with inline segment data.
walls = [g for g in root.findall("Domain/Grid") if g.get("Name") == "walls"]
assert len(walls) == 1, "no walls collection"
steps = walls[0].findall("Grid")
assert len(steps) == expected, (len(steps), expected)
for g, t in zip(steps, times):
    assert abs(float(g.find("Time").get("Value")) - t) <= 1e-12 * max(1.0, t)
    seg = [s for s in g.findall("Grid") if s.get("Name") == "wall-segments"]
    assert len(seg) == 1, "no wall segments"
    topo = seg[0].find("Topology")
    assert topo.get("TopologyType") == "Polyline" and topo.get("NodesPerElement") == "2"
    ne = int(topo.get("NumberOfElements"))
    conn = [int(v) for v in topo.find("DataItem").text.split()]
    pts = [float(v) for v in seg[0].find("Geometry/DataItem").text.split()]
    npts = int(seg[0].find("Geometry/DataItem").get("Dimensions").split()[0])
    assert len(conn) == 2 * ne and len(pts) == 3 * npts and max(conn) < npts and min(conn) >= 0
    # 4 box sides + piston + gate while it exists
    want = 6 if t < 0.0004 else 5
    assert ne == want, f"t = {t}: {ne} wall segments, expected {want}"
    xyz = [pts[3 * k: 3 * k + 3] for k in range(npts)]
    piston_x = 0.0045 + 0.3 * t
    vertical = [(xyz[conn[2 * e]], xyz[conn[2 * e + 1]]) for e in range(ne)
                if abs(xyz[conn[2 * e]][0] - xyz[conn[2 * e + 1]][0]) < 1e-15]
    assert any(abs(a[0] - piston_x) < 1e-12 for a, _ in vertical), f"t = {t}: no piston segment at x = {piston_x}"
print(f"PASS: {len(grids)} snapshots, {n} particles, walls at every snapshot (piston moving, gate removed at 0.4 ms)")
