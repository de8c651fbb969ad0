"""Check OUT/snapshots.xdmf against the snapshot .h5 files: usage check_xdmf.py OUT EXPECTED_STEPS."""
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
print(f"PASS: {len(grids)} snapshots, {n} particles")
