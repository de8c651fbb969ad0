#!/usr/bin/env bash
# `sandshot observe` and `sandshot diagnose` end to end with the smallest settings, over two cases in one
# diagnosis (the small study chamber and the small 2-D pile, cut at 0.8 s by an observation condition),
# calibrating on the pile and holding out the chamber, with one continuous effect (bridges, valid in both)
# and one discrete entry (contact.tension), repeated with two seed bases: the commands run under mpirun,
# write every output, and the files are well formed (diagnosis.json keys, both cases' components, the
# calibration split by case, both repeats, the variant, report.md sections, observations re-readable,
# run folders per seed base and condition); bad catalogues are refused naming the file and key. The
# statistics are tested on synthetic numbers in tests/unit/test_diagnose_{stats,analysis}.cpp and for real
# in diagnose_withheld_* (tests/diagnose/withheld.py).
# Usage: smoke.sh SANDSHOT SOURCE_DIR WORK_DIR
set -euo pipefail
bin=$1 src=$2 work=$3
rm -rf "$work" && mkdir -p "$work"
chamber=$src/cases/disamatic/chamber_2d_mini.yaml
pile=$src/cases/sand_pile/sand_pile_2d_small.yaml
cat > "$work/effects.yaml" <<'EOF'
format: sandshot-effects/1
seed_keys: [seed, sources.0.seed]
effects:
  bridge_range:
    set: ["interactions.0.bridge_range={value}"]
    parameter: {name: rupture_gap, unit: "1", prior: [0, 0.3], baseline: 0}
  tension:
    choices:
      clipped: ["contact.tension=clipped"]
      allowed: ["contact.tension=allowed"]
    baseline: clipped
EOF
mpirun -np 2 --oversubscribe "$bin" observe "$chamber" --seeds 1 --set interactions.0.bridge_range=0.2 \
  --observables t2_robust,t4_robust,t6_robust,t8_robust,front_t4 --out "$work/obs_chamber.yaml"
mpirun -np 2 --oversubscribe "$bin" observe "$pile" --seeds 1 --set interactions.0.bridge_range=0.2 --set time.end=0.8 \
  --observables h_p,pile_profile,pile_hung_up --out "$work/obs_pile.yaml"
# The pile was observed at 0.8 s: that is the condition of its observations (runs of the diagnosis too).
/usr/bin/python3 - "$work/obs_pile.yaml" <<'PY'
import sys, yaml
p = sys.argv[1]
d = yaml.safe_load(open(p))
for o in d["observables"].values():
    o["set"] = ["time.end=0.8"]
yaml.safe_dump(d, open(p, "w"), sort_keys=False)
PY
mpirun -np 2 --oversubscribe "$bin" diagnose --case "$chamber" --case "$pile" --observed "$work/obs_chamber.yaml" \
  --observed "$work/obs_pile.yaml" --catalogue "$work/effects.yaml" --calibration-case "$pile" --ensemble 2 --design 2 --repeats 1 \
  --refine 0 --no-pairs --seed-bases 2 --max-seed-bases 2 --out "$work/diag" | tee "$work/diagnose.log"
/usr/bin/python3 - "$work" <<'PY'
import json, os, sys
import yaml
w = sys.argv[1]
obs = yaml.safe_load(open(f"{w}/obs_chamber.yaml"))
assert obs["format"] == "sandshot-observations/1" and "bridge_range=0.2" in obs["provenance"]["set"], obs.get("provenance")
assert obs["case"].endswith("chamber_2d_mini.yaml"), obs.get("case")
assert set(obs["observables"]) == {"t2_robust", "t4_robust", "t6_robust", "t8_robust", "front_t4"}, obs["observables"].keys()
pile = yaml.safe_load(open(f"{w}/obs_pile.yaml"))
# At 0.8 s the hopper has not drained (a third of the sand is in the box; it rests at ~2 s): the run is
# flagged, so the pile's height and profile are not written and the flag is a count of 1 of 1 runs.
assert set(pile["observables"]) == {"pile_hung_up"}, pile["observables"].keys()
assert pile["observables"]["pile_hung_up"]["value"] == 1.0, pile["observables"]["pile_hung_up"]
d = json.load(open(f"{w}/diag/diagnosis.json"))
for k in ("format", "cases", "verdict", "repeats", "before", "gap_by_region", "gap_by_window", "gap_map", "effects", "variants", "pairs"):
    assert k in d, k
assert d["format"] == "sandshot-diagnosis/2"
assert len(d["cases"]) == 2 and d["settings"]["calibration_case"].endswith("sand_pile_2d_small.yaml")
kinds = ("no significant gap", "explained", "under-determined", "cannot tell", "not explained by the catalogue", "undetermined, more runs needed")
assert d["verdict"]["kind"] in kinds, d["verdict"]
assert len(d["repeats"]) == 2 and [r["seed_base"] for r in d["repeats"]] == [1000, 11000], [r["seed_base"] for r in d["repeats"]]
for r in d["repeats"]:
    assert r["verdict"]["kind"] in kinds[:-1], r["verdict"]
comps = d["before"]["components"]
# Every component of both files, each with its case; the pile's calibrate, the chamber's are held out.
assert {c["case"] for c in comps} == {0, 1}
for c in comps:
    assert c["set"] == ("calibration" if c["case"] == 1 else "held-out"), c
e = d["effects"][0]
assert e["name"] == "bridge_range" and len(e["design"]) == 2 and 0 <= e["fitted"] <= 0.3, e
assert e["detection_limits"][0]["set"] == "all"
v = d["variants"]
assert len(v) == 1 and v[0]["name"] == "tension=allowed", v
md = open(f"{w}/diag/report.md").read()
for s in ("## Verdict", "## Where the gap lies", "## Effects", "### Detection limits", "## Discrete variants", "## Components"):
    assert s in md, s
# Run folders per seed base, one per condition (chamber, pile at 0.8 s); the variant's second member (the
# base's reference half) has a seed no design run shares.
for base in ("s1000", "s11000"):
    runs = sorted(os.listdir(f"{w}/diag/runs/{base}/base"))
    assert runs == ["seed0", "seed1"], runs
    assert sorted(os.listdir(f"{w}/diag/runs/{base}/tension")) == ["allowed_seed0", "allowed_seed1001"]
    assert sorted(os.listdir(f"{w}/diag/runs/{base}/base/seed0")) == ["c0", "c1"]
req = open(f"{w}/diag/runs/s1000/base/seed0/c1/request.txt").read()
assert "sand_pile_2d_small.yaml" in req and "set: time.end=0.8" in req, req
print("PASS: observe + diagnose over two cases wrote well-formed outputs; verdict:", d["verdict"]["kind"])
PY
# The progress lines count the runs over both groups and end at all of them done, ETA 0.
total=$(grep -c '^\[diagnose\] run [0-9]*/[0-9]*' "$work/diagnose.log")
last=$(grep '^\[diagnose\] run ' "$work/diagnose.log" | sed -n 's/.*; \([0-9]*\)\/\([0-9]*\) runs done, ETA \(.*\) s$/\1 \2 \3/p' | sort -n | tail -1)
read -r done_n all_n eta_s <<<"$last"
if [[ -z "$last" || "$done_n" != "$all_n" || "$eta_s" != 0 ]] || ((total < 2)); then
  echo "FAIL: progress lines ($total run lines, last: '$last'):"; grep '^\[diagnose\] run ' "$work/diagnose.log"; exit 1
fi
echo "PASS: progress lines count the runs ($total lines, the last: $done_n/$all_n done, ETA $eta_s s)"
# Catalogues with a misspelt key, a baseline that is not a variant, or a baseline that changes the case are
# refused, naming the file and the key.
refuse() {  # catalogue text, expected message
  printf '%s\n' "$1" > "$work/bad.yaml"
  if "$bin" diagnose --case "$chamber" --observed "$work/obs_chamber.yaml" --catalogue "$work/bad.yaml" --out "$work/bad" 2> "$work/bad.err"; then
    echo "FAIL: a bad catalogue was accepted: $1"; exit 1
  fi
  grep -qF "$2" "$work/bad.err" || { echo "FAIL: message:"; cat "$work/bad.err"; exit 1; }
  echo "PASS: bad catalogue refused: $(cat "$work/bad.err")"
}
sed 's/baseline:/basline:/' "$src/cases/disamatic/effects_mini.yaml" > "$work/misspelt.yaml"
refuse "$(cat "$work/misspelt.yaml")" "bad.yaml: key 'effects.air_drag.parameter.basline' (line 20): unknown key"
refuse "$(printf 'format: sandshot-effects/1\neffects:\n  t:\n    choices: {a: ["contact.tension=clipped"], b: ["contact.tension=allowed"]}\n    baseline: c')" \
  "bad.yaml: key 'effects.t.baseline' (line 5): 'c' is not one of the choices"
refuse "$(printf 'format: sandshot-effects/1\neffects:\n  t:\n    choices: {a: ["contact.tension=clipped"], b: ["contact.tension=allowed"]}\n    baseline: b')" \
  "bad.yaml: effects.t.baseline: the variant 'b' changes"
