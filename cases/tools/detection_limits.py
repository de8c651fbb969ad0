#!/usr/bin/python3
"""The detection limits of one or more diagnoses as a Markdown table (cases/results/diagnosis.md).

    cases/tools/detection_limits.py LABEL=OUT/diagnosis.json [LABEL=OUT/diagnosis.json ...]

A detection limit is the smallest distance from "off" at which the effect's fitted response would make the
base model's gap significant at the diagnosis's alpha (cases/README.md "Diagnosis"): the effect is invisible
below it on those observables. Per diagnosis and effect the table gives the prior, the limit on all observed
components in each repeat (seed base), and, for the first repeat, the limits on the calibration and held-out
halves and the observables on which the effect alone is detectable. "-" means not within the prior.
"""
import json
import sys


def fmt(v):
    return "-" if v is None else f"{v:.3g}"


def rows(label, path):
    with open(path) as f:
        d = json.load(f)
    per_repeat = {}
    for r in d["repeats"]:
        for e in r["effects"]:
            per_repeat.setdefault(e["name"], []).append((r["seed_base"], e.get("detection_limit")))
    out = []
    for e in d["effects"]:
        limits = {x["set"]: x["value"] for x in e["detection_limits"]}
        repeats = ", ".join(f"{fmt(v)} ({base})" for base, v in per_repeat.get(e["name"], []))
        singles = [f"{k} {fmt(v)}" for k, v in limits.items() if k not in ("all", "calibration", "held-out") and v is not None]
        prior = f"{e['prior'][0]:g}-{e['prior'][1]:g}"
        out.append(f"| {label} | {e['name']} ({e['unit']}) | {prior} (off {e['off']:g}) | {repeats} | "
                   f"{fmt(limits.get('calibration'))} / {fmt(limits.get('held-out'))} | {'; '.join(singles) or '-'} |")
    return out


def main(argv):
    if not argv or any("=" not in a for a in argv):
        sys.exit(__doc__)
    print("| diagnosis | effect | prior | limit on all components, per repeat (seed base) | calibration / held-out (repeat 1) | "
          "detectable on one observable alone (repeat 1) |")
    print("|---|---|---|---|---|---|")
    for arg in argv:
        label, path = arg.split("=", 1)
        try:
            for line in rows(label, path):
                print(line)
        except (OSError, KeyError, ValueError) as err:
            sys.exit(f"{path}: {err}")


if __name__ == "__main__":
    main(sys.argv[1:])
