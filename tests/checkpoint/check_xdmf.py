"""Check OUT/snapshots.xdmf against the snapshot .h5 files and its wall collection against the case
tests/checkpoint/ckpt_case.yaml (a 2-D box, a piston plane at x = 0.0045 + 0.3 t, a gate plane removed
at t = 0.0004), and each snapshot file's stamps: its particle datasets those of the field table
include/sandshot/core/fields.hpp (field_table.py), each with the table's "unit", the point arrays of the series
the table's in_snapshot fields, the case text, the code version, the format version, time and step: usage
check_xdmf.py OUT EXPECTED_STEPS SOURCE_DIR."""
import os
import re
import sys
import xml.etree.ElementTree as ET

import h5py
import yaml

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import field_table  # noqa: E402

out, expected, src = sys.argv[1], int(sys.argv[2]), sys.argv[3]
# The in_checkpoint fields of SANDSHOT_PARTICLE_FIELDS are the particle files' datasets, by name; the series'
# point arrays are the in_snapshot ones but x (the geometry), and the owning rank.
fields = field_table.particle_fields(src)
units = {f["name"]: f["unit"] for f in fields if "in_checkpoint" in f["phases"]}
assert len(units) >= 10 and units["x"] == "m" and units["v"] == "m/s" and "gid" in units, units
point_arrays = {f["name"] for f in fields if "in_snapshot" in f["phases"] and f["name"] != "x"} | {"rank"}
history_units = {f["name"]: f["unit"] for f in field_table.history_fields(src)}
units.update({"rank": "1", "vertex": "1"})
version = re.search(r'project\(\w+ VERSION ([0-9.]+)', open(os.path.join(src, "CMakeLists.txt")).read()).group(1)
format_version = int(re.search(r"kCheckpointFormatVersion = (\d+)", open(os.path.join(src, "include/sandshot/io/checkpoint.hpp")).read()).group(1))
root = ET.parse(os.path.join(out, "snapshots.xdmf")).getroot()
assert root.tag == "Xdmf", root.tag
series = root.find("Domain/Grid")
assert series.get("GridType") == "Collection" and series.get("CollectionType") == "Temporal"
grids = series.findall("Grid")
assert len(grids) == expected, f"{len(grids)} snapshots, expected {expected}"
times = []
contact_steps = []
for g in grids:
    times.append(float(g.find("Time").get("Value")))
    topo = g.find("Topology")
    assert topo.get("TopologyType") == "Polyvertex"
    n = int(topo.get("NumberOfElements"))
    # Explicit connectivity: ParaView's Xdmf3 readers make no cells without it.
    conn = topo.find("DataItem")
    assert conn is not None and conn.text.strip().endswith(":/particles/vertex"), "Polyvertex without connectivity"
    geo = g.find("Geometry")
    assert geo.get("GeometryType") == "XYZ"
    items = [("geometry", geo.find("DataItem")), ("connectivity", conn)] + [(a.get("Name"), a.find("DataItem")) for a in g.findall("Attribute")]
    names = {name for name, _ in items}
    assert names == {"geometry", "connectivity"} | point_arrays, f"arrays {sorted(names)}, the field table's {sorted(point_arrays)}"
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
            if name == "connectivity":
                assert (f[dataset][:] == range(n)).all(), "vertex is not 0..N-1"
    with h5py.File(os.path.join(out, path), "r") as f:
        for ds, ds_unit in units.items():
            got = f["particles/" + ds].attrs["unit"].decode()
            assert got == ds_unit, f"{path}: /particles/{ds} unit {got!r}, the field table says {ds_unit!r}"
            assert f["particles/" + ds].attrs["description"].decode(), f"{path}: /particles/{ds} has no description"
        assert set(f["particles"].keys()) == set(units), f"{path}: datasets {sorted(f['particles'].keys())} vs {sorted(units)}"
        assert f.attrs["sandshot_version"].decode() == version, f.attrs["sandshot_version"]
        assert int(f.attrs["format_version"]) == format_version, f.attrs["format_version"]
        assert int(f.attrs["step"]) == int(g.get("Name").split("-")[1]), (f.attrs["step"], g.get("Name"))
        case = yaml.safe_load(f.attrs["case_text"].decode())
        assert case["dimension"] == 2 and "piston" in {w["name"] for w in case["walls"]}, "case_text is not the case"
        # The contact network (the run has output.contacts on 2 ranks): each touching pair once, its lines'
        # end points the two centres.
        c = f["contacts"]
        m = int(c.attrs["count"])
        ids = list(zip(c["id_i"][:], c["id_j"][:]))
        assert len(ids) == m and len(set(ids)) == m, f"{path}: {m} pairs, {len(set(ids))} distinct"
        assert all(i < j for i, j in ids), "id_i < id_j"
        x = dict(zip(f["particles/gid"][:], f["particles/x"][:]))
        r = dict(zip(f["particles/gid"][:], f["particles/radius"][:]))
        touching = sum(1 for a in x for b in x if a < b and ((x[a] - x[b]) ** 2).sum() < (r[a] + r[b]) ** 2)
        assert m == touching, f"{path}: {m} pairs in /contacts, {touching} touching pairs in /particles"
        ends, conn = c["ends"][:], c["connectivity"][:]
        assert (conn == [[2 * k, 2 * k + 1] for k in range(m)]).all() if m else True
        for k, (i, j) in enumerate(ids):
            assert (ends[2 * k] == x[i]).all() and (ends[2 * k + 1] == x[j]).all(), f"{path}: ends of pair {i}-{j}"
        assert (c["overlap"][:] > 0).all() and c["force_normal"].attrs["unit"].decode() == "N"
        contact_steps.append(m)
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
# The contacts collection: a Polyline grid per snapshot with pairs, pointing at /contacts.
cgrids = [g for g in root.findall("Domain/Grid") if g.get("Name") == "contacts"][0].findall("Grid")
assert len(cgrids) == sum(1 for m in contact_steps if m > 0), (len(cgrids), contact_steps)
for g in cgrids:
    topo = g.find("Topology")
    assert topo.get("TopologyType") == "Polyline" and topo.get("NodesPerElement") == "2"
    assert topo.find("DataItem").text.strip().endswith(":/contacts/connectivity")
    assert {a.get("Name") for a in g.findall("Attribute")} >= {"force_normal", "force_tangential", "overlap", "id_i", "id_j"}
    assert all(a.get("Center") == "Cell" for a in g.findall("Attribute"))
# Checkpoints carry the same stamps: units and descriptions on their particle fields, and in /state the case
# text, the code and format versions, time and step.
ckpts = sorted(os.listdir(os.path.join(out, "checkpoints")))
assert [c for c in ckpts if c.endswith(".h5")], f"no checkpoints in {out}/checkpoints"
for c in (c for c in ckpts if c.endswith(".h5")):
    with h5py.File(os.path.join(out, "checkpoints", c), "r") as f:
        assert set(f["particles"]) == set(units) - {"rank", "vertex"}, f"{c}: datasets {sorted(f['particles'])}"
        for ds in f["particles"]:
            want = units[ds]
            got = f["particles/" + ds].attrs["unit"].decode()
            assert got == want, f"{c}: /particles/{ds} unit {got!r}, the field table says {want!r}"
            assert f["particles/" + ds].attrs["description"].decode(), f"{c}: /particles/{ds} has no description"
        assert history_units and set(history_units) <= set(f["history"]), f"{c}: /history has {sorted(f['history'])}"
        for ds, want in history_units.items():
            assert f["history/" + ds].attrs["unit"].decode() == want, f"{c}: /history/{ds}"
        st = f["state"].attrs
        assert st["sandshot_version"].decode() == version and int(st["format_version"]) == format_version, c
        assert int(st["step"]) == int(re.search(r"(\d+)", c).group(1)), (c, st["step"])
        assert yaml.safe_load(st["case_text"].decode())["dimension"] == 2, f"{c}: case_text is not the case"
print(f"PASS: {len(ckpts)} checkpoints stamped (units, case text, version {version}, step)")
print(f"PASS: contact network in every snapshot ({contact_steps} pairs), each touching pair once")
print(f"PASS: {len(grids)} snapshots, {n} particles (vertex cells, units as declared, case text, version {version}, "
      f"format {format_version}), walls at every snapshot (piston moving, gate removed at 0.4 ms)")
