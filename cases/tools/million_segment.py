#!/usr/bin/python3
"""A segment of the headline 3-D chamber with more than a million spheres in it, checkpointed on one rank
count and restarted on another (issue: the paper's experiments, "the user's headline run").

    cases/tools/million_segment.py [--case cases/disamatic/chamber_3d_million_2.0bar.yaml] [--out out/million_segment]
                                   [--fill-top 0.45] [--ranks-first 2] [--ranks-restart 1] [--steps 600 600] [--prepare-only]

Filling the headline slice takes ~210 core-hours, so the segment starts from a PRE-FILLED state: the chamber below
`--fill-top` is packed with the case's spheres (R = 1 mm) on a face-centred lattice, stretched along z so that a
whole number of cells fits the periodic depth D (cell a = 2 sqrt(2) R (1 - 1e-7) in x and y, D / floor(D / a) in z):
each sphere is in contact with its four in-plane diagonal neighbours (overlap 2e-7 R) and 2.03 R from the others,
and the outer spheres touch the walls and rib faces (overlap 1e-10 m). So every contact carries its cohesion and
Hertz force from the first step, as in a deposited bed: a lattice at rest released under gravity. (With gaps the
whole lattice falls in unison and no contact forms in a segment of a few hundred steps.) This is a lattice, not a settled deposit: the
segment measures the code at the headline's size (memory, step rate, checkpoint, restart across rank counts), not
the physics of the shot, while the slot keeps injecting at the case's speed above the bed.

It writes OUT/prefill.data (a LAMMPS data file) and OUT/case.yaml (the headline case plus that `particles` block),
then runs: segment 1 on --ranks-first ranks for steps[0] steps with a checkpoint at its end; segment 2 restarted from
that checkpoint on --ranks-restart ranks for steps[1] more; and prints/writes OUT/segment.json with the particle
counts, the wall time of each phase (setup, steps, checkpoint write, restart read) from the engine's logs, the
checkpoint's size and the peak resident memory of each run.
"""
import argparse
import json
import math
import os
import re
import subprocess
import sys
import time

import numpy as np

from sandshot_tools import ROOT, check, default_bin, geometry


def prefill_positions(g, R, depth, fill_top, gap=-1e-10, spacing_factor=1.0 - 1e-7):
    """Centres of a z-stretched FCC lattice over the chamber below fill_top, outside the ribs, gap from every face."""
    a = math.sqrt(2.0) * 2.0 * R * spacing_factor
    nz = int(depth // a)
    az = depth / nz
    basis = np.array([[0, 0, 0], [0.5, 0.5, 0], [0.5, 0, 0.5], [0, 0.5, 0.5]])
    clear = R + gap
    ix = np.arange(int(g["W"] // a) + 1)
    iy = np.arange(int(fill_top // a) + 1)
    iz = np.arange(nz)
    cells = np.stack(np.meshgrid(ix, iy, iz, indexing="ij"), -1).reshape(-1, 3).astype(float)
    pts = (cells[:, None, :] + basis[None, :, :]).reshape(-1, 3) * np.array([a, a, az])
    pts[:, 0] += clear
    pts[:, 1] += clear
    x, y = pts[:, 0], pts[:, 1]
    keep = (x <= g["W"] - clear) & (y <= fill_top)
    for b in g["rib_bottoms"]:
        # distance from the centre to the rib rectangle [tip, W] x [b, b + thick] must exceed `clear`
        dx = np.maximum(g["tip"] - x, 0.0)
        dy = np.maximum(np.maximum(b - y, y - (b + g["rib_thick"])), 0.0)
        keep &= np.hypot(dx, dy) > clear
    pts = pts[keep]
    # nearest-neighbour distance of the lattice (the check that no pair overlaps)
    nearest = min(a / math.sqrt(2.0), math.hypot(a, az) / 2.0)
    return pts, nearest, a, az


def write_data(path, pts, R, density, lo, hi):
    n = len(pts)
    with open(path, "w") as f:
        f.write("million-segment prefill (id type diameter density x y z)\n\n")
        f.write(f"{n} atoms\n1 atom types\n\n")
        for k, ax in enumerate("xyz"):
            f.write(f"{lo[k]:.9g} {hi[k]:.9g} {ax}lo {ax}hi\n")
        f.write("\nAtoms # sphere\n\n")
        cols = np.column_stack([np.arange(1, n + 1), np.ones(n), np.full(n, 2 * R), np.full(n, density), pts])
        np.savetxt(f, cols, fmt=["%d", "%d", "%.6g", "%.6g", "%.9e", "%.9e", "%.9e"])


def case_values(text):
    def num(pattern):
        m = re.search(pattern, text)
        if not m:
            sys.exit(f"million_segment: cannot read {pattern!r} from the case")
        return float(m.group(1))
    R = num(r"radius: ([0-9.eE+-]+)")
    density = num(r"sand: \{[^}]*density: ([0-9.eE+-]+)")
    m = re.search(r"domain: \{lo: \[([^\]]+)\], hi: \[([^\]]+)\]", text)
    lo = [float(v) for v in m.group(1).split(",")]
    hi = [float(v) for v in m.group(2).split(",")]
    return R, density, lo, hi


def run(cmd, log):
    """Run cmd, sampling the summed resident memory of its sandshot processes every 0.5 s.
    Returns (wall s, peak MB, [(s since start, MB)...])."""
    t0 = time.time()
    peak = 0.0
    trace = []
    with open(log, "w") as f:
        p = subprocess.Popen(cmd, stdout=f, stderr=subprocess.STDOUT)
        while p.poll() is None:
            try:
                out = subprocess.run(["ps", "-C", os.path.basename(cmd[cmd.index("run") - 1]), "-o", "rss="], capture_output=True, text=True).stdout
                mb = sum(int(v) for v in out.split()) / 1024.0
                peak = max(peak, mb)
                trace.append((round(time.time() - t0, 1), round(mb, 1)))
            except (OSError, ValueError):
                pass
            time.sleep(0.5)
    if p.returncode != 0:
        sys.exit(f"million_segment: {' '.join(cmd)} failed ({p.returncode}); see {log}")
    return time.time() - t0, peak, trace


def log_times(path, wall):
    """The engine's own timings from log.txt (the last run in it): the loop, each checkpoint written in it, the steps
    alone (loop less checkpoints) and the rest of the wall time (process start, reading the data file or the
    checkpoint, the first neighbour build, teardown)."""
    text = open(path).read()
    loops = re.findall(r"Loop time of ([0-9.eE+-]+) on (\d+) procs for (\d+) steps with (\d+) atoms", text)
    last_run = text[text.rfind("sandshot "):] if "sandshot " in text else text
    ckpt = [float(v) for v in re.findall(r"checkpoint \([^)]*\) at step \d+: \S+ \(([0-9.eE+-]+) s\)", last_run)]
    loop_s, procs, steps, atoms = (float(loops[-1][0]), int(loops[-1][1]), int(loops[-1][2]), int(loops[-1][3]))
    steps_s = loop_s - sum(ckpt)  # the loop time includes the checkpoints written inside it
    return {"loop_s": loop_s, "steps_s": steps_s, "loop_steps": steps, "particles_at_end": atoms,
            "particle_steps_per_s_per_core": atoms * steps / (steps_s * procs),
            "checkpoint_write_s": ckpt, "other_s": wall - loop_s}


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--case", default=os.path.join(ROOT, "cases/disamatic/chamber_3d_million_2.0bar.yaml"))
    ap.add_argument("--out", default=os.path.join(ROOT, "out/million_segment"))
    ap.add_argument("--fill-top", type=float, default=0.45, help="pre-fill the chamber up to this height (m)")
    ap.add_argument("--ranks-first", type=int, default=2)
    ap.add_argument("--ranks-restart", type=int, default=1)
    ap.add_argument("--steps", type=int, nargs=2, default=[600, 600])
    ap.add_argument("--bin", default=default_bin())
    ap.add_argument("--prepare-only", action="store_true")
    a = ap.parse_args()
    os.makedirs(a.out, exist_ok=True)
    text = open(a.case).read()
    if re.search(r"^particles:", text, re.M):
        sys.exit(f"million_segment: {a.case} already has a particles block")
    R, density, lo, hi = case_values(text)
    depth = hi[2] - lo[2]
    g = geometry(1.0, None, R)
    pts, nearest, ax, az = prefill_positions(g, R, depth, a.fill_top)
    if nearest < 2 * R * (1 - 1e-6):
        sys.exit(f"million_segment: lattice neighbours {nearest:.6g} m apart overlap by more than 1e-6 of 2R")
    write_data(os.path.join(a.out, "prefill.data"), pts, R, density, lo, hi)
    case = os.path.join(a.out, "case.yaml")
    with open(case, "w") as f:
        f.write(f"# {os.path.relpath(a.case, ROOT)} with a pre-filled chamber (cases/tools/million_segment.py)\n")
        f.write(text)
        f.write("particles:\n  - {type: lammps_data, material: sand, file: prefill.data}\n")
    n0 = len(pts)
    print(f"million_segment: {n0} spheres below y = {a.fill_top} m (FCC cell {ax * 1e3:.4f} x {ax * 1e3:.4f} x "
          f"{az * 1e3:.4f} mm, nearest {nearest / R:.4f} R), depth {depth * 1e3:g} mm", flush=True)
    if a.prepare_only:
        return 0
    dt = check(case, a.bin).dt
    env_mpi = ["mpirun", "--allow-run-as-root", "--oversubscribe"]
    runs = os.path.join(a.out, "run")
    end1 = a.steps[0] * dt * (1 + 1e-9)
    end2 = (a.steps[0] + a.steps[1]) * dt * (1 + 1e-9)
    seg1 = [*env_mpi, "-np", str(a.ranks_first), a.bin, "run", case, "--out", runs, "--overwrite", "--set", f"time.end={end1:.9g}",
            "--set", f"output.checkpoint_every={a.steps[0]}", "--set", "output.thermo_every=100",
            "--set", "output.final_state=false"]
    wall1, rss1, trace1 = run(seg1, os.path.join(a.out, "segment1.out"))
    t1 = log_times(os.path.join(runs, "log.txt"), wall1)
    ckpts = sorted(os.listdir(os.path.join(runs, "checkpoints")))
    ckpt = os.path.join(runs, "checkpoints", ckpts[-1])
    seg2 = [*env_mpi, "-np", str(a.ranks_restart), a.bin, "run", case, "--out", runs, "--restart", ckpt,
            "--set", f"time.end={end2:.9g}", "--set", f"output.checkpoint_every={a.steps[0]}",
            "--set", "output.thermo_every=100", "--set", "output.final_state=false"]
    wall2, rss2, trace2 = run(seg2, os.path.join(a.out, "segment2.out"))
    t2 = log_times(os.path.join(runs, "log.txt"), wall2)
    res = {"case": os.path.relpath(a.case, ROOT), "prefill_spheres": n0, "fill_top_m": a.fill_top, "dt_s": dt,
           "checkpoint": os.path.basename(ckpt), "checkpoint_bytes": os.path.getsize(ckpt),
           "segment1": {"ranks": a.ranks_first, "steps": a.steps[0], "wall_s": wall1, "peak_rss_mb_sum": rss1, **t1, "rss_trace_s_mb": trace1},
           "segment2": {"ranks": a.ranks_restart, "steps": a.steps[1], "wall_s": wall2, "peak_rss_mb_sum": rss2, **t2, "rss_trace_s_mb": trace2}}
    with open(os.path.join(a.out, "segment.json"), "w") as f:
        json.dump(res, f, indent=1)
    for k in ("segment1", "segment2"):
        res[k] = {**res[k], "rss_trace_s_mb": f"{len(res[k]['rss_trace_s_mb'])} samples (in segment.json)"}
    print(json.dumps(res, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
