#!/usr/bin/python3
"""Checks of a finished run of the small DISAMATIC chamber (cases/disamatic/chamber_2d_mini.yaml):

  1. geometry as intended: the chamber outline, three ribs on the right wall, every probe region inside
     the chamber, each corner box inside its cavity under its rib's tip, the slot centred in the roof;
  2. particle accounting: injected = in the domain + removed + lost, exactly, and nothing lost;
  3. the probes fire in the physically required order: t1 < t2, t3 < t4, t5 < t6 (a cavity is reached
     before its rib corner; first-particle events) and t2 < t4 < t6 < t8 (the rib corners bottom-up, then
     full; the robust variants);
  4. the filling times within stated bands of the stored reference (cases/data/reference_chamber_2d_mini.yaml,
     an ensemble of seeds of the same case: band = the reference mean +- max(4 sd, 10 % of the mean)).

Usage: check_chamber.py CASE.yaml OUT_DIR REFERENCE.yaml
"""
import json
import sys

import yaml


def main(case_file, out, ref_file):
    fails = []
    c = yaml.safe_load(open(case_file))
    walls = {w["name"]: w for w in c["walls"]}
    ch = walls["chamber"]["points"]
    xs, ys = [p[0] for p in ch], [p[1] for p in ch]
    W, H = max(xs), max(ys)
    if min(xs) != 0 or min(ys) != 0:
        fails.append(f"chamber outline does not start at the origin: {ch}")
    ribs = [walls[f"rib{k}"] for k in (1, 2, 3)]
    tips = []
    for k, r in enumerate(ribs, 1):
        px = [p[0] for p in r["points"]]
        if max(px) != W:
            fails.append(f"rib{k} is not on the right wall x = {W}")
        tips.append((min(px), min(p[1] for p in r["points"])))
    if not (tips[0][1] < tips[1][1] < tips[2][1]):
        fails.append(f"ribs not ordered bottom-up: {tips}")
    reg = c["probes"]["regions"]
    for name, r in reg.items():
        (x0, y0), (x1, y1) = r["lo"], r["hi"]
        if not (0 <= x0 < x1 <= W and 0 <= y0 < y1 <= H):
            fails.append(f"region {name} not inside the chamber: {r}")
    for k in (1, 2, 3):
        cb, cv = reg[f"corner{k}"], reg[f"cavity{k}"]
        inside = cv["lo"][0] <= cb["lo"][0] and cb["hi"][0] <= cv["hi"][0] and cv["lo"][1] <= cb["lo"][1] and cb["hi"][1] <= cv["hi"][1]
        if not inside:
            fails.append(f"corner{k} {cb} is not inside cavity{k} {cv}")
        if abs(cb["hi"][1] - tips[k - 1][1]) > 1e-12 or abs(cb["lo"][0] - tips[k - 1][0]) > 1e-12:
            fails.append(f"corner{k} does not touch rib{k}'s tip corner {tips[k - 1]}")
    slot = [walls["slot_left"]["points"][0][0], walls["slot_right"]["points"][0][0]]
    if abs(0.5 * (slot[0] + slot[1]) - 0.5 * W) > 1e-9:
        fails.append(f"slot {slot} not centred in the roof of width {W}")

    obs = json.load(open(f"{out}/observables.json"))
    v = lambda n: obs[n]["value"]  # noqa: E731
    injected, inside, removed, lost = v("particles_injected"), v("particles"), obs.get("particles_removed", {"value": 0})["value"], v("lost")
    if injected != inside + removed + lost:
        fails.append(f"accounting: injected {injected} != in the domain {inside} + removed {removed} + lost {lost}")
    if lost != 0:
        fails.append(f"{lost} particles lost")
    # A cavity before its rib corner: first-particle events (the corner box lies inside the cavity, so
    # this holds exactly when the regions are right; a fill-fraction variant of the cavity may trail the
    # box's first grain). The corners bottom-up and then full: the robust (fill-fraction) variants.
    for suffix, pairs in (("", ((1, 2), (3, 4), (5, 6))), ("_robust", ((2, 4), (4, 6), (6, 8)))):
        t = {k: v(f"t{k}{suffix}") for k in range(1, 9)}
        for a, b in pairs:
            if t[a] is None or t[b] is None:
                fails.append(f"t{a}{suffix} or t{b}{suffix} never fired")
            elif not t[a] < t[b]:
                fails.append(f"order: t{a}{suffix} = {t[a]:.4f} s is not before t{b}{suffix} = {t[b]:.4f} s")
    ref = yaml.safe_load(open(ref_file))["reference"]
    for name, r in ref.items():
        x = obs.get(name, {}).get("value")
        band = max(4 * r["sd"], 0.10 * abs(r["mean"]))
        if x is None or abs(x - r["mean"]) > band:
            fails.append(f"{name} = {x} outside the reference {r['mean']:.4f} +- {band:.4f} (4 sd or 10 %)")
        else:
            print(f"ok: {name} = {x:.4f} within {r['mean']:.4f} +- {band:.4f}")
    for f in fails:
        print("FAIL:", f)
    if not fails:
        print(f"PASS: geometry, accounting ({injected} injected), order of t1..t8 robust, {len(ref)} reference bands")
    return 1 if fails else 0


if __name__ == "__main__":
    if len(sys.argv) != 4:
        sys.exit(__doc__)
    sys.exit(main(*sys.argv[1:]))
