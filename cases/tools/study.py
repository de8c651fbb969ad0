#!/usr/bin/python3
"""Parameter studies of the paper's cases: the sand-pile calibration grid (Table 2, Fig. 8) and the
DISAMATIC shot matrix (Table 3, Fig. 14), run locally, or submitted as cluster jobs, then collected
into a table and a plot.

    cases/tools/study.py list                          # the studies and their points
    cases/tools/study.py run STUDY [--jobs 2] [--out out/studies] [--ranks 1] [--set k=v ...] [--points A,B]
    cases/tools/study.py submit STUDY --scheduler slurm|pbs [--dry-run] [jobscript options...]
    cases/tools/study.py collect STUDY [--out out/studies]  # table (STUDY.md, STUDY.csv) and plot (STUDY.png)

`run` runs the points `--jobs` at a time (each `mpirun -np RANKS sandshot run ...`) and skips points whose
observables.json exists, so an interrupted study resumes (a point with checkpoints goes on with --restart latest); `submit` hands each point to
jobscripts/slurm_case.sh or jobscripts/pbs_case.sh (one job per point; extra arguments such as --time,
--nodes, --ranks-per-node, --partition go through). Studies (cases/README.md "Studies"):

    pile2d         Table 2's 2-D grid: mu_r in {0.1, 0.2, 0.3, 0.4} x W in {0, 0.5, 0.7} J/m^2 (fast preset)
    pile2d_small   the same grid on the small pile (R = 2.5 mm, W as in Table 2, not scaled: with the Bond-number
                   scaling W (R / 1 mm)^2 the sand arches over the 16-grain orifice and never leaves the hopper)
    pile3d         Table 2's 3-D column: mu_r in {0.2, 0.3, 0.4}, W = 0.3 J/m^2, fast 3-D slice (R = 1 mm, E 1.5e8; ~2.5-4.4 core-hours each)
    pile3d_small   the same on the small slice (R = 2 mm, W Bond-scaled to 1.2 J/m^2)
    pile2d_limit   the normal-force convention of the Coulomb/rolling limits (contact.limit_force), fast preset
    pile2d_model   the model-form candidates of the paper's tool (contact.*, two_d_body), one at a time and in pairs,
                   at the paper's calibrated mu_r 0.3, W 0.5 on the fast 2-D pile (cases/results/sand_pile.md);
    pile2d_small_model  the same candidates on the small 2-D pile (~1 min a run: a cheap first screen)
    chamber2d      2.0 / 2.5 / 3.0 bar x mu_s in {0.50, 0.75}, fast preset, 2-D
    chamber3d      the same in the 3-D periodic slice (~46k spheres when full, ~2 h each on 1 core of a 2-vCPU VM)
    *_seeds        inlet-noise ensembles (sources.0.seed = 1..N) of chamber_2d_mini, the default case, the small
                   2-D pile and the fast 2.0 bar shot: collect adds the mean and sd over the seeds; the *_E17G_seeds
                   twins use the paper's E = 17 GPa (fast vs paper E at the same R, W and seeds)
    pile3d_small_seeds  the small 3-D slice at its mu_r 0.3 with 4 other random placements of its fill
                   (every random_fill block's seed + 1000 k, k = 1..4)
"""
import argparse
import csv
import json
import math
import os
import shlex
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor, as_completed

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
MEASURED_HP = (0.054, 0.002)  # Section 4.5
MEASURED_T8 = {"2.0bar": 0.74, "2.5bar": 0.65, "3.0bar": 0.64}


def studies():
    s = {}
    pts = []
    for W in (0.0, 0.5, 0.7):
        for mr in (0.1, 0.2, 0.3, 0.4):
            pts.append((f"W{W}_mur{mr}", {"W": W, "mu_r": mr},
                        [f"interactions.0.rolling_friction={mr}", f"interactions.0.cohesion_energy={W}"]))
    s["pile2d"] = ("cases/sand_pile/sand_pile_2d_fast.yaml", pts)
    s["pile2d_W0.5"] = ("cases/sand_pile/sand_pile_2d_fast.yaml", [p for p in pts if p[1]["W"] == 0.5])
    small = []
    for W in (0.0, 0.5, 0.7):
        for mr in (0.1, 0.2, 0.3, 0.4):
            small.append((f"W{W}_mur{mr}", {"W": W, "mu_r": mr},
                          [f"interactions.0.rolling_friction={mr}", f"interactions.0.cohesion_energy={W:g}"]))
    s["pile2d_small"] = ("cases/sand_pile/sand_pile_2d_small.yaml", small)
    # Table 2's 3-D column: mu_r in {0.2, 0.3, 0.4} at W = 0.3 J/m^2 (R = 1 mm). The small slice (R = 2 mm) carries the
    # Bond-number scaled W = 0.3 (R / 1 mm)^2 = 1.2 J/m^2, as its case file does.
    for name, case, W in (("pile3d", "cases/sand_pile/sand_pile_3d_fast.yaml", 0.3),
                          ("pile3d_small", "cases/sand_pile/sand_pile_3d_small.yaml", 1.2)):
        s[name] = (case, [(f"W{W}_mur{mr}", {"W": W, "mu_r": mr},
                           [f"interactions.0.rolling_friction={mr}", f"interactions.0.cohesion_energy={W}"])
                          for mr in (0.2, 0.3, 0.4)])
    s["pile2d_model"] = ("cases/sand_pile/sand_pile_2d_fast.yaml",
                         [(name, {"variant": name}, sets) for name, sets in MODEL_FORMS])
    s["pile2d_small_model"] = ("cases/sand_pile/sand_pile_2d_small.yaml",
                               [(name, {"variant": name}, sets) for name, sets in MODEL_FORMS])
    s["pile2d_limit"] = ("cases/sand_pile/sand_pile_2d_fast.yaml",
                         [(lf, {"limit_force": lf}, [f"contact.limit_force={lf}"]) for lf in ("repulsive", "hertz", "net", "hertz_pulloff")])
    for dim in ("2d", "3d"):
        s[f"chamber{dim}"] = (None, [(f"{p}_mus{mu}", {"pressure": p, "mu_s": mu, "case": f"cases/disamatic/chamber_{dim}_fast_{p}.yaml"},
                                      [f"interactions.0.friction={mu}"])
                                     for p in ("2.0bar", "2.5bar", "3.0bar") for mu in (0.5, 0.75)])
    # Inlet-noise ensembles: the same case with seeds 1..N of its source (the spread of every observable).
    # The *_E17G_ twins run the same case with the paper's E = 17 GPa (Table 2): what the fast preset's reduced E
    # alone changes, at the same R, W and seeds.
    paper_e = ["materials.sand.youngs_modulus=1.7e10"]
    for name, case, n, extra in (("chamber2d_mini_seeds", "cases/disamatic/chamber_2d_mini.yaml", 8, []),
                                 ("chamber2d_mini_E17G_seeds", "cases/disamatic/chamber_2d_mini.yaml", 8, paper_e),
                                 ("default_seeds", "cases/default.yaml", 8, []),
                                 ("pile2d_small_seeds", "cases/sand_pile/sand_pile_2d_small.yaml", 8, []),
                                 ("pile2d_small_E17G_seeds", "cases/sand_pile/sand_pile_2d_small.yaml", 4, paper_e),
                                 ("chamber2d_fast_seeds", "cases/disamatic/chamber_2d_fast_2.0bar.yaml", 4, [])):
        s[name] = (case, [(f"seed{k}", {"seed": k}, [f"sources.0.seed={k}"] + extra) for k in range(1, n + 1)])
    # The 3-D piles have no source: their sand is placed by random_fill blocks, each with its own seed.
    # Seed k of the ensemble moves every block's seed by 1000 k (a new random placement of the whole fill).
    small3d = "cases/sand_pile/sand_pile_3d_small.yaml"
    s["pile3d_small_seeds"] = (small3d, [(f"seed{k}", {"seed": k},
                                          [f"particles.{i}.seed={b + 1000 * k}" for i, b in fill_seeds(small3d)])
                                         for k in range(1, 5)])
    return s


# The model-form candidates of issue "the paper's calibration reproduced" (cases/README.md "contact"):
# each alone, then pairs. Names are folder names.
MODEL_FORM_SINGLES = [
    ("base", []),
    ("rolling_A", ["contact.rolling_model=constant_torque"]),
    ("rolling_A_limiter", ["contact.rolling_model=constant_torque", "contact.rolling_limiter=0.08"]),
    ("rolling_R_harmonic", ["contact.rolling_radius=harmonic"]),
    ("damping_tool", ["contact.damping=tool"]),
    ("limit_hertz_pulloff", ["contact.limit_force=hertz_pulloff"]),
    ("body_sphere", ["two_d_body=sphere"]),
    ("pulloff_reduced", ["contact.pulloff_radius=reduced"]),
]
MODEL_FORM_PAIRS = [
    ("rolling_A+R_harmonic", ["contact.rolling_model=constant_torque", "contact.rolling_radius=harmonic"]),
    ("R_harmonic+damping_tool", ["contact.rolling_radius=harmonic", "contact.damping=tool"]),
    ("rolling_A+damping_tool", ["contact.rolling_model=constant_torque", "contact.damping=tool"]),
    ("R_harmonic+body_sphere", ["contact.rolling_radius=harmonic", "two_d_body=sphere"]),
    ("R_harmonic+limit_hertz_pulloff", ["contact.rolling_radius=harmonic", "contact.limit_force=hertz_pulloff"]),
    ("star_ccm", ["contact.preset=star_ccm"]),
]
MODEL_FORMS = MODEL_FORM_SINGLES + MODEL_FORM_PAIRS


def fill_seeds(case):
    """(index, seed) of each seeded entry of a case's `particles` list (its random_fill blocks)."""
    import yaml
    with open(os.path.join(ROOT, case)) as f:
        blocks = yaml.safe_load(f).get("particles") or []
    return [(i, b["seed"]) for i, b in enumerate(blocks) if "seed" in b]


def case_of(default_case, params):
    return os.path.join(ROOT, params.get("case", default_case))


def run_point(bin_, case, out, sets, ranks, side_by_side):
    if os.path.exists(os.path.join(out, "observables.json")):
        return out, "done before", 0.0
    os.makedirs(out, exist_ok=True)
    # Each mpirun binds its ranks from core 0 on, unaware of the others: two 1-rank jobs side by side
    # would share core 0 and leave core 1 idle (seen on this project's VM). Unbound, the kernel spreads them.
    binding = ["--bind-to", "none"] if side_by_side else []
    cmd = ["mpirun", "-np", str(ranks), "--oversubscribe", *binding, bin_, "run", case, "--out", out, "--quiet"]
    for s in sets:
        cmd += ["--set", s]
    ckpt_dir = os.path.join(out, "checkpoints")
    resumed = os.path.isdir(ckpt_dir) and any(f.endswith(".h5") for f in os.listdir(ckpt_dir))
    if resumed:  # a point stopped by a signal (or a job's time limit) goes on from its newest valid checkpoint
        cmd += ["--restart", "latest"]
    else:  # the point's own folder: a failed earlier attempt without a checkpoint is replaced
        cmd += ["--overwrite"]
    t0 = time.time()
    with open(os.path.join(out, "study.log"), "a" if resumed else "w") as log:
        log.write(" ".join(shlex.quote(c) for c in cmd) + "\n")
        log.flush()
        env = dict(os.environ)
        if os.geteuid() == 0:  # Open MPI refuses root unless told (as the bench scripts do)
            env.setdefault("OMPI_ALLOW_RUN_AS_ROOT", "1")
            env.setdefault("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1")
        rc = subprocess.call(cmd, stdout=log, stderr=subprocess.STDOUT, env=env)
    return out, ("ok" if rc == 0 else f"FAILED (exit {rc}, see {out}/study.log)"), time.time() - t0


def load(out):
    """A point's observables and whether its run finished: observables.json, else the observables_partial.json
    of a run stopped by a signal (its events so far; "time" says how far it got), else (None, False)."""
    for name, finished in (("observables.json", True), ("observables_partial.json", False)):
        p = os.path.join(out, name)
        if os.path.exists(p):
            with open(p) as f:
                return json.load(f), finished
    return None, False


def value(obs, name):
    v = (obs or {}).get(name, {}).get("value")
    return math.nan if v is None else v


def collect(name, default_case, points, base):
    rows = []
    for pname, params, sets in points:
        obs, finished = load(os.path.join(base, name, pname))
        row = {"point": pname, **{k: v for k, v in params.items() if k != "case"}}
        # How far the point's run got: its end time, or "to T s" for one stopped before the end.
        row["run"] = "–" if obs is None else ("finished" if finished else f"to {value(obs, 'time'):.3f} s")
        if name.startswith("pile"):
            row["h_p_mm"] = 1000 * value(obs, "h_p")
            # pile_arched: the discharge stopped before the box was full; runs from before the flag
            # existed are judged by its main sign, a pile top below the rim.
            arched = value(obs, "pile_arched")
            row["arched"] = int(arched == 1 or (math.isnan(arched) and row["h_p_mm"] < 0))
            row["at_rest_s"] = value(obs, "at_rest_time")
            row["max_overlap_pct"] = 100 * value(obs, "max_overlap_ratio")
            row["max_overlap_at_s"] = value(obs, "max_overlap_time")  # NaN for runs from before it was kept
        else:
            for k in range(1, 9):
                row[f"t{k}"] = value(obs, f"t{k}")
                row[f"t{k}_robust"] = value(obs, f"t{k}_robust")
        rows.append(row)
    if all(r["run"] == "–" for r in rows):  # nothing to table or plot (matplotlib fails on all-NaN bars)
        print(f"study {name}: no point has run yet under {os.path.join(base, name)}", file=sys.stderr)
        return False
    os.makedirs(os.path.join(base, name), exist_ok=True)
    keys = list(rows[0].keys())
    if name.endswith("_seeds"):  # the ensemble's mean and sample sd over the seeds that ran (NaNs and arched piles left out)
        for label, f in (("mean", lambda v: sum(v) / len(v)),
                         ("sd", lambda v: math.sqrt(sum((x - sum(v) / len(v)) ** 2 for x in v) / (len(v) - 1)) if len(v) > 1 else math.nan)):
            row = {"point": label}
            for k in keys[1:]:
                vals = [r[k] for r in rows if r["point"].startswith("seed") and isinstance(r[k], float) and not math.isnan(r[k])
                        and not (k == "h_p_mm" and r.get("arched"))]
                row[k] = f(vals) if vals else math.nan
            rows.append(row)
    with open(os.path.join(base, name, f"{name}.csv"), "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=keys)
        w.writeheader()
        w.writerows(rows)
    fmt = lambda v: f"{v:.4g}" if isinstance(v, float) else str(v)  # noqa: E731
    md = "| " + " | ".join(keys) + " |\n|" + "---|" * len(keys) + "\n"
    md += "".join("| " + " | ".join(fmt(r[k]) for k in keys) + " |\n" for r in rows)
    with open(os.path.join(base, name, f"{name}.md"), "w") as f:
        f.write(md)
    print(md)
    plot(name, rows, os.path.join(base, name, f"{name}.png"))
    return True


def plot(name, rows, png):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(6, 4.2), dpi=120)
    seeds = [r for r in rows if str(r["point"]).startswith("seed")]
    if name.endswith("_seeds") and name.startswith("pile"):
        ax.plot([r["seed"] for r in seeds], [r["h_p_mm"] for r in seeds], "ko")
        mean, sd = rows[-2]["h_p_mm"], rows[-1]["h_p_mm"]
        if not math.isnan(sd):  # one seed has no sd
            ax.axhspan(mean - sd, mean + sd, color="0.85", label=f"mean ± sd = {mean:.1f} ± {sd:.1f} mm")
        ax.set_xlabel("inlet seed")
        ax.set_ylabel("h_p (mm)")
    elif name.endswith("_seeds"):
        for r in seeds:
            ax.plot(range(1, 9), [r[f"t{k}"] for k in range(1, 9)], "-", color="0.6", lw=0.8)
        sd = [rows[-1][f"t{k}"] for k in range(1, 9)]
        ax.errorbar(range(1, 9), [rows[-2][f"t{k}"] for k in range(1, 9)], yerr=[0.0 if math.isnan(v) else v for v in sd],
                    fmt="ko", capsize=3, label=f"mean ± sd over {len(seeds)} seeds")
        ax.set_xlabel("filling time index k (t_k)")
        ax.set_ylabel("t_k (s)")
    elif name.startswith("pile") and name not in ("pile2d_limit", "pile2d_model", "pile2d_small_model"):
        m, s = MEASURED_HP
        ax.axhspan(1000 * (m - s), 1000 * (m + s), color="0.85", label="measured 54 ± 2 mm")
        ax.axhline(1000 * m, color="k", lw=1)
        for W in sorted({r["W"] for r in rows}):
            style = {0.0: "g:o", 0.5: "k:s", 0.7: "r:^"}.get(W, "b:D")
            sel = [r for r in rows if r["W"] == W]
            ax.plot([r["mu_r"] for r in sel], [r["h_p_mm"] for r in sel], style, label=f"W_pp = {W} J/m² (as run)")
        ax.set_xlabel("rolling resistance μ_r,pp")
        ax.set_ylabel("h_p (mm)")
    elif name in ("pile2d_limit", "pile2d_model", "pile2d_small_model"):
        # A point not run here (e.g. `repulsive`, the grid's own point) has no bar: say so instead of an empty slot.
        names = [r["point"] for r in rows]
        ax.bar(names, [0.0 if math.isnan(r["h_p_mm"]) else r["h_p_mm"] for r in rows], color="tab:blue")
        if len(names) > 5:
            ax.tick_params(axis="x", labelrotation=70, labelsize=6)
        for k, r in enumerate(rows):
            if math.isnan(r["h_p_mm"]):
                ax.text(k, 1.0, "not run\nin this study", ha="center", va="bottom", fontsize=7)
        ax.axhline(1000 * MEASURED_HP[0], color="k", label="measured 54 mm")
        ax.set_ylim(0, 1.15 * max([1000 * MEASURED_HP[0]] + [r["h_p_mm"] for r in rows if not math.isnan(r["h_p_mm"])]))
        ax.set_ylabel("h_p (mm)")
    else:
        # One colour per pressure (its measured t8 a star of that colour), solid μ_s 0.50, dashed 0.75;
        # a point stopped before its end is drawn as far as its events went.
        colour = {"2.0bar": "tab:blue", "2.5bar": "tab:orange", "3.0bar": "tab:green"}
        for r in rows:
            if r["run"] == "–":
                continue
            ts = [r[f"t{k}"] for k in range(1, 9)]
            partial = "" if r["run"] == "finished" else f" ({r['run']})"
            ax.plot(range(1, 9), ts, "o-" if r["mu_s"] == 0.5 else "s--", color=colour.get(r["pressure"], "k"),
                    mfc="none" if r["mu_s"] != 0.5 else None, label=f"{r['pressure']}, μ_s {r['mu_s']}{partial}")
        for p, t8 in MEASURED_T8.items():
            ax.plot([8.15], [t8], "*", color=colour[p], mec="k", ms=11)
        ax.plot([], [], "k*", label="measured t8 (star per pressure)")
        ax.set_xlabel("filling time index k (t_k)")
        ax.set_ylabel("t_k (s)")
    ax.set_title(name)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(png)
    print("wrote", png)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("action", choices=["list", "run", "submit", "collect"])
    ap.add_argument("study", nargs="?")
    ap.add_argument("--out", default=os.path.join(ROOT, "out", "studies"))
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--ranks", type=int, default=1)
    ap.add_argument("--set", action="append", default=[])
    ap.add_argument("--points", help="comma-separated point names: run or submit only these (collect still tables all)")
    ap.add_argument("--bin", default=os.environ.get("SANDSHOT_BIN", os.path.join(ROOT, "build", "release", "sandshot")))
    ap.add_argument("--scheduler", choices=["slurm", "pbs"])
    ap.add_argument("--dry-run", action="store_true")
    a, rest = ap.parse_known_args()
    all_ = studies()
    if a.action == "list":
        for n, (c, pts) in all_.items():
            print(f"{n}: {len(pts)} points, case {c or 'per point'}")
        return 0
    if a.study not in all_:
        ap.error(f"unknown study '{a.study}' (one of {', '.join(all_)})")
    if rest and a.action != "submit":
        ap.error(f"unknown arguments {rest}")
    default_case, points = all_[a.study]
    base = os.path.abspath(a.out)
    chosen = points
    if a.points:
        wanted = a.points.split(",")
        unknown = [w for w in wanted if w not in {n for n, _, _ in points}]
        if unknown:
            ap.error(f"--points: no point {', '.join(unknown)} in study '{a.study}' (its points: {', '.join(n for n, _, _ in points)})")
        chosen = [pt for pt in points if pt[0] in wanted]
    if a.action == "run":
        with ThreadPoolExecutor(max_workers=a.jobs) as ex:
            futs = [ex.submit(run_point, a.bin, case_of(default_case, p), os.path.join(base, a.study, n), s + a.set, a.ranks,
                              a.jobs > 1)
                    for n, p, s in chosen]
            failed = done = ran = 0
            start = time.time()
            # Progress as points finish: done / total and the ETA from the time per point run so far (the jobs
            # run side by side, so elapsed / ran already counts them; points done before cost nothing).
            for f in as_completed(futs):
                out, status, secs = f.result()
                failed += status.startswith("FAILED")
                done += 1
                ran += status != "done before"
                eta = (time.time() - start) / ran * (len(futs) - done) if ran else 0.0
                print(f"study {a.study}: {os.path.basename(out)}: {status} ({secs:.0f} s); {done}/{len(futs)} points done, "
                      f"ETA {eta:.0f} s", flush=True)
        return 0 if collect(a.study, default_case, points, base) and not failed else 1
    elif a.action == "collect":
        return 0 if collect(a.study, default_case, points, base) else 1
    else:
        if not a.scheduler:
            ap.error("submit needs --scheduler slurm|pbs")
        script = os.path.join(ROOT, "jobscripts", f"{a.scheduler}_case.sh")
        for n, p, s in chosen:
            cmd = ["bash", script, "--submit", "--case", case_of(default_case, p), "--out", os.path.join(base, a.study, n)]
            for x in s + a.set:
                cmd += ["--set", x]
            cmd += rest + (["--dry-run"] if a.dry_run else [])
            subprocess.check_call(cmd)
    return 0


if __name__ == "__main__":
    sys.exit(main())
