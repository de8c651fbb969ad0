#!/usr/bin/python3
"""Instructions (and optionally cache misses) per particle-step by phase, for Sandshot and LIGGGHTS,
counted with valgrind's callgrind: repeatable on a loaded machine, unlike wall-clock time.

    bench/tools/callgrind_phases.py --code sandshot|liggghts --case bed32k|pour50k \
        [--steps 20,60] [--warm 20] [--cache] [--branch] [--exe PATH] [--set key=value ...] [--out DIR]

Each code runs twice under callgrind, with N1 and N2 timed steps after the same warm-up; the difference
of the two runs' inclusive costs per phase, divided by (N2 - N1) x N, is the cost per particle-step of
that phase, free of the set-up (reading the data file, the first neighbour build). A case with neighbour
rebuilds (the pour) needs N2 - N1 large enough to hold a few: the rebuild count of the two runs is printed.

Phases (inclusive costs of these functions):
  Sandshot  Pair = Simulation::pair_forces*, Walls = Simulation::wall_forces,
            Comm = Comm::update_ghosts + Comm::migrate + Comm::build_ghosts + Simulation::rebuild_due
                   + Simulation::maybe_rebalance,
            Neigh = Simulation::rebuild minus its Comm parts, Modify = the rest of Simulation::step
            (integration, gravity, hooks); total = Simulation::step.
  LIGGGHTS  Pair = PairGran::compute, Neigh = Neighbor::build + Neighbor::decide,
            Comm = Comm::forward_comm*/reverse_comm*/exchange/borders, Modify = Modify::*,
            total = Verlet::run.
--cache adds callgrind's cache simulation (D1 48 KiB 12-way and, as its "last level", the 1 MiB
16-way L2 of this core, 64-byte lines) and reports D1 and L2 misses per particle-step beside the
instructions. --branch adds callgrind's branch simulation and reports conditional branches (Bc) and their
mispredictions (Bcm) per particle-step (a simple predictor's, not this CPU's: a relative measure).
"""
import argparse
import os
import re
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.abspath(os.path.join(HERE, "..", ".."))
BOX = {"bed32k": "[0.0594,0.1008,0.0594]", "bed256k": "[0.2376,0.1008,0.1188]", "pour50k": "[0.0594,0.4479,0.0594]"}
ATOMS = {"bed32k": 32076, "bed256k": 256608, "pour50k": 50000}

PHASES = {
    "sandshot": {
        "total": [r"sandshot::engine::Simulation::step\(\)"],
        "Pair": [r"sandshot::engine::Simulation::pair_forces"],
        "Walls": [r"sandshot::engine::Simulation::wall_forces"],
        "Comm": [r"sandshot::parallel::Comm::update_ghosts", r"sandshot::parallel::Comm::migrate",
                 r"sandshot::parallel::Comm::build_ghosts", r"sandshot::engine::Simulation::rebuild_due",
                 r"sandshot::engine::Simulation::maybe_rebalance"],
        "rebuild": [r"sandshot::engine::Simulation::rebuild\("],
        "rebuild_comm": [r"sandshot::parallel::Comm::migrate", r"sandshot::parallel::Comm::build_ghosts",
                         r"sandshot::engine::Simulation::maybe_rebalance"],
    },
    "liggghts": {
        "total": [r"LAMMPS_NS::Verlet::run\(int\)"],
        "Pair": [r"LAMMPS_NS::PairGran::compute\(int, int\)"],
        "Neigh": [r"LAMMPS_NS::Neighbor::build\(int\)", r"LAMMPS_NS::Neighbor::decide\(\)"],
        "Comm": [r"LAMMPS_NS::Comm::forward_comm", r"LAMMPS_NS::Comm::reverse_comm", r"LAMMPS_NS::Comm::exchange\(\)",
                 r"LAMMPS_NS::Comm::borders\(\)"],
        "Modify": [r"LAMMPS_NS::Modify::"],
    },
}
EVENTS = ["Ir", "D1mr", "D1mw", "DLmr", "DLmw"]
BRANCH_EVENTS = ["Bc", "Bcm"]


def run(code, case, warm, steps, exe, sets, outdir, cache, branch, peer_bench):
    data = os.path.join(peer_bench, "data", case + ".data")
    cg = os.path.join(outdir, f"callgrind.{code}.{case}.{steps}")
    vg = ["valgrind", "--tool=callgrind", f"--callgrind-out-file={cg}"]
    if cache:
        vg += ["--cache-sim=yes", "--D1=49152,12,64", "--I1=32768,8,64", "--LL=1048576,16,64"]
    if branch:
        vg += ["--branch-sim=yes"]
    env = dict(os.environ, OMP_NUM_THREADS="1")
    if code == "sandshot":
        deck = os.path.join(REPO, "bench", "sandshot", "bed.yaml" if case.startswith("bed") else "pour.yaml")
        out = os.path.join(outdir, f"run.{case}.{steps}")
        cmd = vg + [exe, "run", deck, "--quiet", "--out", out, "--set", f"particles.0.file={data}",
                    "--set", f"domain.hi={BOX[case]}", "--set", f"time.steps={warm + steps}",
                    "--set", f"output.timed_from_step={warm}"]
        for s in sets:
            cmd += ["--set", s]
        cwd = REPO
    else:
        deck = "bed.in" if case.startswith("bed") else "pour.in"
        log = os.path.join(outdir, f"liggghts.{case}.{steps}.log")
        cmd = vg + [exe, "-in", deck, "-var", "data", data, "-var", "nwarm", str(warm), "-var", "nsteps", str(steps),
                    "-log", log, "-screen", "none"]
        cwd = os.path.join(peer_bench, "liggghts")
    subprocess.run(cmd, cwd=cwd, env=env, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    rebuilds = None
    if code == "sandshot":
        with open(os.path.join(outdir, f"run.{case}.{steps}", "log.txt")) as f:
            m = re.search(r"neighbour rebuilds\s+(\d+)", f.read())
            rebuilds = int(m.group(1)) if m else None
    else:
        with open(log) as f:
            m = re.findall(r"Neighbor list builds = (\d+)", f.read())
            rebuilds = sum(int(x) for x in m) if m else None
    return cg, rebuilds


def inclusive(cg, events):
    """{function name: [cost per event]} from callgrind_annotate --inclusive=yes (all functions)."""
    txt = subprocess.run(["callgrind_annotate", "--inclusive=yes", "--threshold=100", f"--show={','.join(events)}", cg],
                         check=True, capture_output=True, text=True).stdout
    out = {}
    num = r"([\d,]+|\.)\s+(?:\([^)]*\)\s+)?"
    pat = re.compile(r"^\s*" + num * len(events) + r"(\S.*)$")
    for line in txt.splitlines():
        m = pat.match(line)
        if not m:
            continue
        vals = [0 if g == "." else int(g.replace(",", "")) for g in m.groups()[:-1]]
        name = m.groups()[-1]
        name = re.sub(r"^[^:]*:", "", name, count=1) if name.startswith(("???:", "/", ".")) else name
        out[name] = vals
    return out


def phase_cost(funcs, patterns, k):
    total = 0
    for name, vals in funcs.items():
        # A lambda inside a matched function (the batched pair loop's flush) is already in its inclusive
        # cost; a function matched by two patterns is counted once.
        if "{lambda" not in name and any(re.search(p, name) for p in patterns):
            total += vals[k]
    return total


def phases(code, funcs, k):
    p = PHASES[code]
    out = {"total": phase_cost(funcs, p["total"], k)}
    if code == "sandshot":
        out["Pair"] = phase_cost(funcs, p["Pair"], k)
        out["Walls"] = phase_cost(funcs, p["Walls"], k)
        out["Comm"] = phase_cost(funcs, p["Comm"], k)
        out["Neigh"] = phase_cost(funcs, p["rebuild"], k) - phase_cost(funcs, p["rebuild_comm"], k)
        out["Modify"] = out["total"] - out["Pair"] - out["Walls"] - out["Comm"] - out["Neigh"]
    else:
        for ph in ("Pair", "Neigh", "Comm", "Modify"):
            out[ph] = phase_cost(funcs, p[ph], k)
        out["Other"] = out["total"] - out["Pair"] - out["Neigh"] - out["Comm"] - out["Modify"]
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--code", choices=["sandshot", "liggghts"], required=True)
    ap.add_argument("--case", choices=sorted(BOX), required=True)
    ap.add_argument("--steps", default="20,60", help="N1,N2 timed steps of the two runs")
    ap.add_argument("--warm", type=int, default=20)
    ap.add_argument("--cache", action="store_true")
    ap.add_argument("--branch", action="store_true")
    ap.add_argument("--exe", default=None)
    ap.add_argument("--set", action="append", default=[], help="Sandshot --set overrides")
    ap.add_argument("--peer-bench", default=os.path.join(REPO, "..", "shared", "peer-bench"))
    ap.add_argument("--out", default=None)
    ap.add_argument("--reuse", action="store_true", help="annotate the callgrind files already in --out")
    a = ap.parse_args()
    exe = a.exe or (os.path.join(REPO, "build", "release", "sandshot") if a.code == "sandshot" else "liggghts")
    outdir = a.out or tempfile.mkdtemp(prefix=f"callgrind-{a.code}-{a.case}-")
    os.makedirs(outdir, exist_ok=True)
    n1, n2 = (int(x) for x in a.steps.split(","))
    events = (EVENTS if a.cache else ["Ir"]) + (BRANCH_EVENTS if a.branch else [])
    res = []
    for n in (n1, n2):
        if a.reuse:
            cg, rb = os.path.join(outdir, f"callgrind.{a.code}.{a.case}.{n}"), None
        else:
            cg, rb = run(a.code, a.case, a.warm, n, exe, a.set, outdir, a.cache, a.branch,
                         os.path.abspath(a.peer_bench))
        res.append((inclusive(cg, events), rb))
    np_steps = (n2 - n1) * ATOMS[a.case]
    print(f"# {a.code} {a.case}: warm {a.warm}, timed {n1} and {n2} steps; rebuilds {res[0][1]} and {res[1][1]}; "
          f"files in {outdir}")
    print("phase," + ",".join(f"{e}_per_pstep" for e in events))
    rows = {}
    for k, e in enumerate(events):
        p1, p2 = phases(a.code, res[0][0], k), phases(a.code, res[1][0], k)
        for ph in p1:
            rows.setdefault(ph, []).append((p2[ph] - p1[ph]) / np_steps)
    for ph, vals in rows.items():
        print(ph + "," + ",".join(f"{v:.2f}" for v in vals))
    return 0


if __name__ == "__main__":
    sys.exit(main())
