#!/usr/bin/python3
"""Replicate a periodic settled bed (LAMMPS data file) NX x NY x NZ times into a new data file.

    bench/tools/tile_bed.py IN.data OUT.data --nx 4 --nz 16 [--ny 1]

Input: the format of shared/peer-bench/data/bed32k.data -- a title line, "N atoms", "T atom types",
"lo hi xlo xhi" (y, z), then "Atoms" with rows "id type diameter density x y z" and optionally
"Velocities" with rows "id vx vy vz wx wy wz". Tiles are placed side by side along x (and z, y);
ids are renumbered 1..N*tiles (tile-major, the input order inside a tile), the box is enlarged and,
on the tiled axes, positions are wrapped into the new box. The beds are periodic in x and z, so the
tiles join without seams; tiling along y (ny > 1) stacks beds and is only meaningful for tests.
Prints the new box ("domain.hi") on stdout. numpy only; 2 M particles take a few seconds.
"""
import argparse
import sys
import time

import numpy as np


def read_data(path):
    with open(path) as f:
        lines = f.read().split("\n")
    title = lines[0]
    natoms = ntypes = None
    box = {}
    sections = {}
    i = 1
    while i < len(lines):
        s = lines[i].split("#")[0].strip()
        w = s.split()
        if len(w) >= 2 and w[-1] == "atoms":
            natoms = int(w[0])
        elif len(w) >= 3 and w[-2:] == ["atom", "types"]:
            ntypes = int(w[0])
        elif len(w) == 4 and w[2] in ("xlo", "ylo", "zlo"):
            box[w[2][0]] = (float(w[0]), float(w[1]))
        elif w and w[0] in ("Atoms", "Velocities"):
            name = w[0]
            j = i + 1
            while j < len(lines) and not lines[j].strip():
                j += 1
            k = j + natoms
            block = " ".join(lines[j:k])
            arr = np.array(block.split(), dtype=float)
            ncol = arr.size // natoms
            if arr.size != ncol * natoms:
                sys.exit(f"tile_bed: {path}: section {name} is not {natoms} rows")
            sections[name] = arr.reshape(natoms, ncol)
            i = k
            continue
        i += 1
    if natoms is None or "Atoms" not in sections or len(box) != 3:
        sys.exit(f"tile_bed: {path}: missing atoms count, box or Atoms section")
    return title, natoms, ntypes, box, sections


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("inp")
    ap.add_argument("out")
    ap.add_argument("--nx", type=int, default=1)
    ap.add_argument("--ny", type=int, default=1)
    ap.add_argument("--nz", type=int, default=1)
    a = ap.parse_args()
    t0 = time.time()
    title, n, ntypes, box, sec = read_data(a.inp)
    atoms = sec["Atoms"]
    if atoms.shape[1] != 7:
        sys.exit("tile_bed: Atoms rows must be 'id type diameter density x y z'")
    order = np.argsort(atoms[:, 0], kind="stable")
    atoms = atoms[order]
    vel = None
    if "Velocities" in sec:
        v = sec["Velocities"]
        v = v[np.argsort(v[:, 0], kind="stable")]
        if not np.array_equal(v[:, 0], atoms[:, 0]):
            sys.exit("tile_bed: Velocities ids do not match Atoms ids")
        vel = v
    reps = (a.nx, a.ny, a.nz)
    lo = np.array([box[c][0] for c in "xyz"])
    length = np.array([box[c][1] - box[c][0] for c in "xyz"])
    ntile = a.nx * a.ny * a.nz
    total = n * ntile
    # Tile offsets (tile-major order: x fastest, then z, then y).
    ix, iy, iz = np.meshgrid(np.arange(a.nx), np.arange(a.ny), np.arange(a.nz), indexing="ij")
    offs = np.stack([ix.ravel(), iy.ravel(), iz.ravel()], axis=1) * length  # (ntile, 3)
    pos = (atoms[None, :, 4:7] + offs[:, None, :]).reshape(total, 3)
    newlen = length * np.array(reps)
    for d in range(3):
        if reps[d] > 1:
            pos[:, d] = lo[d] + np.mod(pos[:, d] - lo[d], newlen[d])
    ids = np.arange(1, total + 1, dtype=np.int64)
    typ = np.tile(atoms[:, 1].astype(np.int64), ntile)
    diam = np.tile(atoms[:, 2], ntile)
    dens = np.tile(atoms[:, 3], ntile)
    hi = lo + newlen
    with open(a.out, "w") as f:
        f.write(f"{title.strip()} -- tiled {a.nx}x{a.ny}x{a.nz} by bench/tools/tile_bed.py\n\n")
        f.write(f"{total} atoms\n{ntypes if ntypes else int(typ.max())} atom types\n\n")
        for d, c in enumerate("xyz"):
            f.write(f"{lo[d]:.16g} {hi[d]:.16g} {c}lo {c}hi\n")
        f.write("\nAtoms\n\n")
        _write_rows(f, ids, typ, np.column_stack([diam, dens]), "%.12g %.12g", pos, "%.12e %.12e %.12e")
        if vel is not None:
            f.write("\nVelocities\n\n")
            vv = np.tile(vel[:, 1:7], (ntile, 1))
            _write_rows(f, ids, None, None, None, vv, " ".join(["%.8e"] * 6))
    sys.stderr.write(f"tile_bed: {n} x {ntile} = {total} particles -> {a.out} in {time.time() - t0:.1f} s\n")
    print(f"[{hi[0]:.10g},{hi[1]:.10g},{hi[2]:.10g}]")


def _write_rows(f, ids, typ, mid, midfmt, vals, valfmt, chunk=200000):
    """Write rows 'id [type] [mid...] vals...' in chunks (savetxt is the bottleneck, so join by chunk)."""
    fmt = "%d " + ("%d " if typ is not None else "") + (midfmt + " " if mid is not None else "") + valfmt
    for s in range(0, len(ids), chunk):
        e = min(s + chunk, len(ids))
        cols = [ids[s:e].astype(object)]
        if typ is not None:
            cols.append(typ[s:e].astype(object))
        if mid is not None:
            cols.extend(mid[s:e].T)
        cols.extend(vals[s:e].T)
        rows = zip(*cols)
        f.write("\n".join(fmt % r for r in rows))
        f.write("\n")


if __name__ == "__main__":
    main()
