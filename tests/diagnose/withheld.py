#!/usr/bin/python3
"""The withheld-effect check of `sandshot diagnose` (cases/README.md "Diagnosis"): make synthetic
observations with `sandshot observe` and an effect of the catalogue switched on at a random parameter,
run `sandshot diagnose` without saying which, and score it. Also a null case (no effect: verdict 'no
significant gap') and an out-of-catalogue case (a change no effect represents: verdict 'not explained').

    withheld.py --bin SANDSHOT --case CASE --catalogue EFFECTS --work DIR [--cases N] [--seed S]
                [--null] [--out-of-catalogue SET] [--effects A,B,C] [--withhold A,B] [--min-hit-rate 0.8]
                [--min-detectable K] [--np 2]

The truth cycles over --withhold (default: the diagnosed effects, --effects or the whole catalogue).
A case is *detectable* when the truth lies beyond the detection limit the diagnosis reports for that
effect (cases/README.md "Diagnosis": where data made with it would on average show a significant gap).
A hit: for a detectable case, the verdict names the withheld effect, the fitted parameter is within
two of its reported standard deviations of the truth, and the held-out gap after is within noise
(p >= alpha); for an undetectable one, the verdict is "no significant gap" (or such a correct naming).
Naming a wrong effect is a miss either way. The strict rate (detectable cases named) is reported too,
and the check fails with fewer than --min-detectable detectable cases (a check of undetectable cases
only could not fail). Parameters are
drawn uniformly from 30 % to 90 % of the prior's span from "off": closer to off an effect is smaller
than the simulation noise of these small cases, and "no significant gap" is then the right answer (the
null case tests that); at the far end a fit lands on the prior's edge about half the time, and the
diagnosis refuses edge fits (cases/README.md "Diagnosis", verdict rule (c)). Writes WORK/withheld.json and prints a table; exits 1 when the hit
rate is below --min-hit-rate or a null / out-of-catalogue case gets the wrong verdict.
"""
import argparse
import json
import os
import random
import subprocess
import sys

import yaml


def run(cmd, log):
    with open(log, "w") as f:
        f.write(" ".join(cmd) + "\n")
        f.flush()
        rc = subprocess.call(cmd, stdout=f, stderr=subprocess.STDOUT)
    if rc != 0:
        sys.exit(f"withheld: command failed (exit {rc}), see {log}:\n" + open(log).read()[-3000:])


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--bin", required=True)
    ap.add_argument("--case", required=True)
    ap.add_argument("--catalogue", required=True)
    ap.add_argument("--work", required=True)
    ap.add_argument("--cases", type=int, default=1)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--effects", default="")
    ap.add_argument("--withhold", default="", help="effects to draw the truth from (default: those diagnosed)")
    ap.add_argument("--min-detectable", type=int, default=1)
    ap.add_argument("--null", action="store_true")
    ap.add_argument("--out-of-catalogue", default="", help="a --set that no effect represents")
    ap.add_argument("--min-hit-rate", type=float, default=0.8)
    ap.add_argument("--np", type=int, default=2)
    ap.add_argument("--observables", default="")
    ap.add_argument("--noise", default="s=0.004,m=0.002,1=0.02")
    ap.add_argument("--observe-seeds", type=int, default=2)
    ap.add_argument("--diagnose-args", default="", help="extra arguments for diagnose (one string)")
    ap.add_argument("--from-case", type=int, default=0,
                    help="take the cases before this one from their diagnosis.json in --work (made by an earlier run "
                         "with the same arguments) instead of running them again")
    a = ap.parse_args()
    os.makedirs(a.work, exist_ok=True)
    with open(a.catalogue) as f:
        cat = yaml.safe_load(f)["effects"]
    names = [n for n in cat if not a.effects or n in a.effects.split(",")]
    if a.withhold:
        unknown = [n for n in a.withhold.split(",") if n not in names]
        if unknown:
            sys.exit(f"withheld: --withhold names {unknown}, not among the diagnosed effects {names}")
        names = a.withhold.split(",")
    rng = random.Random(a.seed)
    mpi = ["mpirun", "-np", str(a.np), "--oversubscribe"]
    runs = os.path.join(a.work, "runs")  # base and design runs are shared by every diagnosis
    plan = []
    for k in range(a.cases):
        e = names[k % len(names)]
        p = cat[e]["parameter"]
        lo, hi, off = float(p["prior"][0]), float(p["prior"][1]), float(p["baseline"])
        far = hi if abs(hi - off) >= abs(off - lo) else lo
        theta = off + (0.3 + 0.6 * rng.random()) * (far - off)
        sets = [s.replace("{value}", f"{theta:.6g}") for s in cat[e]["set"]]
        plan.append(("withheld", e, theta, sets))
    if a.null:
        plan.append(("null", None, None, []))
    if a.out_of_catalogue:
        plan.append(("out-of-catalogue", None, None, [a.out_of_catalogue]))
    results = []
    for k, (kind, e, theta, sets) in enumerate(plan):
        tag = f"case{k}_{kind}" + (f"_{e}" if e else "")
        obs = os.path.join(a.work, tag + ".yaml")
        out = os.path.join(a.work, tag)
        reused = k < a.from_case
        if reused and not os.path.exists(os.path.join(out, "diagnosis.json")):
            sys.exit(f"withheld: --from-case {a.from_case}: {out}/diagnosis.json is missing")
        cmd = mpi + [a.bin, "observe", a.case, "--out", obs, "--seeds", str(a.observe_seeds), "--noise", a.noise,
                     "--noise-seed", str(a.seed * 1000 + k), "--seed-base", str(500000 + 1000 * k)]
        if a.observables:
            cmd += ["--observables", a.observables]
        for s in sets:
            cmd += ["--set", s]
        if not reused:
            run(cmd, os.path.join(a.work, tag + ".observe.log"))
        cmd = mpi + [a.bin, "diagnose", "--case", a.case, "--observed", obs, "--catalogue", a.catalogue, "--out", out,
                     "--runs", runs]
        if a.effects:
            cmd += ["--effects", a.effects]
        cmd += a.diagnose_args.split()
        if not reused:
            run(cmd, os.path.join(a.work, tag + ".diagnose.log"))
        with open(os.path.join(out, "diagnosis.json")) as f:
            d = json.load(f)
        v = d["verdict"]
        r = {"case": tag, "kind": kind, "effect": e, "truth": theta, "verdict": v["kind"], "named": v["effect"], "reused": reused}
        if kind == "withheld":
            fit = next(x for x in d["effects"] if x["name"] == e)
            r.update(fitted=fit["fitted"], sigma=fit["sigma"], p_held=fit["p_held"], shrink_held=fit["shrink_held"])
            r["named_ok"] = v["kind"] == "explained" and v["effect"] == e
            r["within_2sigma"] = abs(fit["fitted"] - theta) <= 2 * fit["sigma"]
            r["held_within_noise"] = fit["p_held"] is not None and fit["p_held"] >= d["settings"]["alpha"]
            limit, off = fit.get("detection_limit"), float(fit["off"])
            r["detection_limit"] = limit
            r["detectable"] = limit is not None and abs(theta - off) >= abs(limit - off)
            r["named_hit"] = r["named_ok"] and r["within_2sigma"] and r["held_within_noise"]
            r["hit"] = r["named_hit"] or (not r["detectable"] and v["kind"] == "no significant gap")
        elif kind == "null":
            r["hit"] = v["kind"] == "no significant gap"
        else:
            r["hit"] = v["kind"] == "not explained by the catalogue"
        results.append(r)
        print(json.dumps(r), flush=True)
    withheld = [r for r in results if r["kind"] == "withheld"]
    rate = sum(r["hit"] for r in withheld) / len(withheld) if withheld else 1.0
    detectable = [r for r in withheld if r["detectable"]]
    strict = sum(r["named_hit"] for r in detectable) / len(detectable) if detectable else float("nan")
    summary = {"hit_rate": rate, "withheld_cases": len(withheld), "detectable_cases": len(detectable),
               "strict_hit_rate_detectable": strict, "results": results}
    with open(os.path.join(a.work, "withheld.json"), "w") as f:
        json.dump(summary, f, indent=1)
    print(f"\n| case | truth | detection limit | fitted +- sigma | verdict | hit |\n|---|---|---|---|---|---|")
    for r in results:
        fit = f"{r['fitted']:.4g} +- {r['sigma']:.2g}" if "fitted" in r else "-"
        truth = f"{r['effect']} = {r['truth']:.4g}" if r["truth"] is not None else r["kind"]
        lim = "-" if r["kind"] != "withheld" else ("beyond prior" if r["detection_limit"] is None else f"{r['detection_limit']:.4g}")
        print(f"| {r['case']} | {truth} | {lim} | {fit} | {r['verdict']} ({r['named']}) | {'yes' if r['hit'] else 'NO'} |")
    print(f"\nwithheld-effect hit rate {rate:.2f} over {len(withheld)} cases; {len(detectable)} detectable, "
          f"of which {strict:.2f} named with the parameter within 2 sigma and the held-out gap within noise")
    bad = [r for r in results if r["kind"] != "withheld" and not r["hit"]]
    if len(detectable) < a.min_detectable:
        print(f"only {len(detectable)} detectable cases (--min-detectable {a.min_detectable})")
    if rate < a.min_hit_rate or bad or len(detectable) < a.min_detectable:
        print("FAIL")
        return 1
    print("PASS")
    return 0


if __name__ == "__main__":
    sys.exit(main())
