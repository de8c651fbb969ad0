#!/usr/bin/python3
"""Compare two sandshot particle files (final.h5, the particle group of a checkpoint) bit for bit.

    compare_final.py A.h5 B.h5        # exit 0 and "bitwise" when every field of every particle (by gid) is equal

Prints the fields that differ, with the number of particles and the largest difference.
"""
import sys

import h5py
import numpy as np


def fields(path):
    with h5py.File(path, "r") as f:
        p = f["particles"]
        out = {k: p[k][()] for k in p.keys() if k != "rank"}
        attrs = {k: np.asarray(f.attrs[k]) for k in ("step", "time") if k in f.attrs}
    order = np.argsort(out["gid"], kind="stable")
    return {k: v[order] for k, v in out.items()}, attrs


def main():
    a, aa = fields(sys.argv[1])
    b, ab = fields(sys.argv[2])
    problems = []
    for k in ("step", "time"):
        if k in aa and k in ab and aa[k].tobytes() != ab[k].tobytes():
            problems.append(f"{k} {aa[k]} vs {ab[k]}")
    if len(a["gid"]) != len(b["gid"]) or not np.array_equal(a["gid"], b["gid"]):
        print(f"differ: particle ids ({len(a['gid'])} vs {len(b['gid'])} particles)")
        return 1
    for k in sorted(set(a) | set(b)):
        if k not in a or k not in b:
            problems.append(f"{k} only in one file")
        elif a[k].tobytes() != b[k].tobytes():
            d = np.abs(a[k].astype(np.float64) - b[k].astype(np.float64))
            n = int(np.count_nonzero(np.any((a[k] != b[k]).reshape(len(a[k]), -1), axis=1)))
            problems.append(f"{k}: {n} particle(s), max |difference| {float(np.max(d)):.3g}")
    if problems:
        print("differ: " + "; ".join(problems))
        return 1
    print(f"bitwise: {len(a['gid'])} particles, fields {', '.join(sorted(a))}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
