#!/usr/bin/python3
"""Compare two final states (final.h5 of sandshot runs) particle by particle, matched by gid: every dataset of
/particles but `rank` and `vertex` (where a particle sat in the file, not its state) byte for byte, plus the
`step` and `time` attributes. Prints PASS or FAIL with the largest |difference|; exit status 1 on FAIL (also
when the files hold no particle: an empty comparison proves nothing).
Used by jobscripts/local_restart_chain.sh and tests/scripts/test_slurm.sh (a restart chain against an
uninterrupted run). Usage: compare_final.py REF.h5 OTHER.h5"""
import sys
import h5py
import numpy as np

ref_path, chain_path = sys.argv[1], sys.argv[2]
with h5py.File(ref_path, "r") as a, h5py.File(chain_path, "r") as b:
    problems = []
    for attr in ("step", "time"):
        va, vb = a.attrs.get(attr), b.attrs.get(attr)
        if va is None or vb is None or np.asarray(va).tobytes() != np.asarray(vb).tobytes():
            problems.append(f"attribute {attr}: {va!r} vs {vb!r}")
    pa, pb = a["particles"], b["particles"]
    ia, ib = pa["gid"][()], pb["gid"][()]
    if len(ia) != len(ib) or not np.array_equal(np.sort(ia), np.sort(ib)):
        print(f"FAIL: particle ids differ ({len(ia)} vs {len(ib)} particles)")
        sys.exit(1)
    if len(ia) == 0:
        print("FAIL: no particles in either file: nothing to compare")
        sys.exit(1)
    oa, ob = np.argsort(ia, kind="stable"), np.argsort(ib, kind="stable")
    fields = sorted(set(pa.keys()) | set(pb.keys()))
    max_diff, worst = 0.0, ""
    for f in fields:
        if f in ("rank", "vertex"):  # where the particle was written, not its state
            continue
        if f not in pa or f not in pb:
            problems.append(f"field {f} missing in one file")
            continue
        xa, xb = pa[f][()][oa], pb[f][()][ob]
        if xa.shape != xb.shape or xa.dtype != xb.dtype:
            problems.append(f"field {f}: shape/dtype {xa.shape} {xa.dtype} vs {xb.shape} {xb.dtype}")
            continue
        if np.issubdtype(xa.dtype, np.number) and xa.size:
            d = float(np.max(np.abs(xa.astype(np.float64) - xb.astype(np.float64))))
            if d > max_diff or not worst:
                max_diff, worst = max(d, max_diff), (f if d >= max_diff else worst)
        if xa.tobytes() != xb.tobytes():
            n = int(np.count_nonzero(np.any((xa != xb).reshape(len(xa), -1), axis=1)))
            problems.append(f"field {f}: {n} particle(s) differ")
    print(f"compared {len(ia)} particles by gid, fields {', '.join(f for f in fields if f not in ('rank', 'vertex'))}")
    if problems:
        print("FAIL: " + "; ".join(problems) + f"; max |difference| {max_diff:.6g} (field {worst})")
        sys.exit(1)
    print(f"PASS: {chain_path} is bitwise equal to {ref_path}; max |difference| {max_diff:g}")
