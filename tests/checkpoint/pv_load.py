"""Load OUT/snapshots.xdmf in ParaView (pvpython, Xdmf3ReaderS) and check what it sees at the last time:
the particle grid with N points and its attributes, and the wall grid (6 segments of
tests/checkpoint/ckpt_case.yaml before its gate is removed). Usage: pvpython pv_load.py XDMF N"""
import sys

from paraview.simple import UpdatePipeline, Xdmf3ReaderS, servermanager

xdmf, n = sys.argv[1], int(sys.argv[2])
reader = Xdmf3ReaderS(FileName=[xdmf])
times = list(reader.TimestepValues)
assert len(times) >= 2, times
UpdatePipeline(time=times[-1], proxy=reader)
data = servermanager.Fetch(reader)
blocks = []
it = data.NewIterator()
it.InitTraversal()
while not it.IsDoneWithTraversal():
    b = it.GetCurrentDataObject()
    pd = b.GetPointData()
    blocks.append((b.GetNumberOfPoints(), b.GetNumberOfCells(), {pd.GetArrayName(k) for k in range(pd.GetNumberOfArrays())}))
    it.GoToNextItem()
particles = [b for b in blocks if b[0] == n]
assert particles, f"no block with {n} points: {blocks}"
assert {"velocity", "spin", "radius", "id", "rank"} <= particles[0][2], particles[0][2]
walls = [b for b in blocks if b[0] != n]
assert walls and walls[0][1] == 6, f"wall block: {walls}"
print(f"PASS: ParaView read {len(times)} times, {n} particles with attributes, {walls[0][1]} wall segments")
