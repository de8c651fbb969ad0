#!/usr/bin/env bash
# `observe` and `diagnose` cannot be steered outside their folders and refuse bad inputs naming the file,
# the key and the reason: catalogue effect names (folder names), catalogue and observation types, --alpha,
# an observation the case never produces; the plot script runs without a shell (an --out with a quote);
# `observe` works on the shipped example cases. A tiny study (the example 2-D pile, 0.02 s) keeps it short.
# Usage: test_inputs.sh SANDSHOT SOURCE_DIR WORK_DIR
set -u
bin=$1 src=$2 work=$3
rm -rf "$work" && mkdir -p "$work/sub"
pass=0 fails=0
expect() {  # expect NAME WANT_RC PATTERN -- command...
  local name=$1 want=$2 pattern=$3
  shift 4
  local out rc
  out=$(timeout -k 5 300 "$@" 2>&1)
  rc=$?
  if { [ "$want" = 0 ] && [ $rc -ne 0 ]; } || { [ "$want" != 0 ] && [ $rc -eq 0 ]; } || ! grep -qE -- "$pattern" <<<"$out"; then
    echo "FAIL $name: rc=$rc (wanted $want), output did not match /$pattern/:"
    echo "$out" | tail -5 | sed 's/^/    /'
    fails=$((fails + 1))
  else
    echo "ok   $name"
    pass=$((pass + 1))
  fi
}
case_file=$src/cases/examples/pile_2d.yaml
short=(--set time.end=0.02 --set output.snapshot_every=0)
catalogue() {  # catalogue FILE NAME PRIOR SET
  cat >"$1" <<EOF
format: sandshot-effects/1
seed_keys: [particles.0.seed]
effects:
  $2:
    set: [$4]
    parameter: {name: mu, unit: "1", prior: $3, baseline: 0.5}
EOF
}
observed() {  # observed FILE OBSERVABLE UNIT VALUE
  cat >"$1" <<EOF
format: sandshot-observations/1
observables:
  $2: {value: $4, unit: $3, uncertainty: 0.001}
EOF
}
catalogue "$work/cat.yaml" friction "[0.2, 0.8]" '"interactions.0.friction={value}"'
observed "$work/obs.yaml" kinetic_energy J 0.001
diag=(diagnose --case "$case_file" --observed "$work/obs.yaml" "${short[@]}" --ensemble 2 --design 2 --repeats 1 --refine 0 --seed-bases 1 --max-seed-bases 1 --no-pairs)

# An effect's name is a folder name: no '/', no '..'.
catalogue "$work/escape.yaml" "../../escape" "[0.2, 0.8]" '"interactions.0.friction={value}"'
expect effect_name_traversal 1 "escape.yaml: key 'effects\.\.\./\.\./escape' \(line [0-9]+\): an effect's name names its run folders" -- \
  "$bin" "${diag[@]}" --catalogue "$work/escape.yaml" --out "$work/sub/d1"
[ ! -e "$work/escape" ] || { echo "FAIL effect_name_traversal: $work/escape was written"; fails=$((fails + 1)); }
# Catalogue and observation type errors name the file, the key and the line.
catalogue "$work/prior.yaml" friction "[low, 0.8]" '"interactions.0.friction={value}"'
expect catalogue_type 1 "prior.yaml: key 'effects.friction.parameter.prior.0' \(line [0-9]+\): expected a number, got 'low'" -- \
  "$bin" "${diag[@]}" --catalogue "$work/prior.yaml" --out "$work/d2"
catalogue "$work/set.yaml" friction "[0.2, 0.8]" '{a: 1}'
expect catalogue_set_type 1 "set.yaml: key 'effects.friction.set.0' \(line [0-9]+\): expected a string, got a map" -- \
  "$bin" "${diag[@]}" --catalogue "$work/set.yaml" --out "$work/d3"
observed "$work/obs_unit.yaml" kinetic_energy "[J]" 0.001
expect observation_type 1 "obs_unit.yaml: key 'observables.kinetic_energy.unit' \(line [0-9]+\): expected a string, got a sequence" -- \
  "$bin" diagnose --case "$case_file" --observed "$work/obs_unit.yaml" --catalogue "$work/cat.yaml" --out "$work/d4"
observed "$work/obs_value.yaml" kinetic_energy J abc
expect observation_value 1 "obs_value.yaml: key 'observables.kinetic_energy.value' \(line [0-9]+\): expected a number, got 'abc'" -- \
  "$bin" diagnose --case "$case_file" --observed "$work/obs_value.yaml" --catalogue "$work/cat.yaml" --out "$work/d5"
for a in nan 1.5 0 -0.1 inf; do
  expect "alpha_$a" 1 "--alpha must be a significance level in \(0, 1\)" -- \
    "$bin" "${diag[@]}" --catalogue "$work/cat.yaml" --alpha "$a" --out "$work/d6"
done
# An observation the case never produces is refused by name (after one run), not "no significant gap".
observed "$work/obs_never.yaml" t9_robust s 0.1
expect never_produced 1 "obs_never.yaml: observables.t9_robust: the case never produces 't9_robust'" -- \
  "$bin" diagnose --case "$case_file" --observed "$work/obs_never.yaml" "${short[@]}" --catalogue "$work/cat.yaml" \
  --ensemble 2 --design 2 --repeats 1 --refine 0 --seed-bases 1 --max-seed-bases 1 --no-pairs --out "$work/d7"
# The whole tiny study into an --out with a quote and a would-be command: no shell ever sees it.
weird="$work/q'; touch $work/INJECTED; echo '"
expect quoted_out 0 "verdict:" -- mpirun -np 2 --oversubscribe "$bin" "${diag[@]}" --catalogue "$work/cat.yaml" --out "$weird"
[ ! -e "$work/INJECTED" ] || { echo "FAIL quoted_out: the --out text ran as a command"; fails=$((fails + 1)); }
if [ ! -e "$weird/plot.log" ] || [ ! -e "$weird/diagnosis.json" ]; then
  echo "FAIL quoted_out: no plot.log/diagnosis.json in the quoted folder"; fails=$((fails + 1))
fi
# observe on every shipped example case (they have no probes: a named observable; the refusal without one
# is checked by every_case.sh).
for c in "$src"/cases/examples/*.yaml; do
  n=$(basename "$c" .yaml)
  expect "observe_$n" 0 "run 1/1 observe seed 0: done" -- "$bin" observe "$c" --seeds 1 --set time.end=0.002 --observables kinetic_energy \
    --out "$work/obs_$n.yaml"
done
echo "$pass passed, $fails failed"
[ "$fails" -eq 0 ]
