#!/bin/bash
# Command-line contract: --help/--version, `check`, and bad input giving one clear error naming
# the file, the key and the reason, with a non-zero exit.
#   test_cli.sh SANDSHOT_EXE SOURCE_DIR
set -u
exe=$1
src=$2
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
fails=0
pass=0
expect() {  # expect NAME WANT_RC PATTERN -- command...
  local name=$1 want=$2 pattern=$3
  shift 4
  local out rc
  out=$("$@" 2>&1)
  rc=$?
  if { [ "$want" = 0 ] && [ $rc -ne 0 ]; } || { [ "$want" != 0 ] && [ $rc -eq 0 ]; } || ! grep -qE -- "$pattern" <<<"$out"; then
    echo "FAIL $name: rc=$rc (wanted $want), output did not match /$pattern/:"
    echo "$out" | head -5
    fails=$((fails + 1))
  else
    pass=$((pass + 1))
  fi
}
expect help 0 'Subcommands:' -- "$exe" --help
for sub in run check observe diagnose; do
  expect "help lists $sub" 0 "^  $sub  " -- "$exe" --help
  expect "$sub --help" 0 "Usage: .*$sub" -- "$exe" "$sub" --help
done
expect help_examples 0 'mpirun -np 2 sandshot run cases/default.yaml --out out/default' -- "$exe" --help
expect help_restart 0 '--restart latest' -- "$exe" --help
expect run_help_options 0 '--restart' -- "$exe" run --help
# Every example of --help runs: the case files it names exist (and check passes on them).
while read -r f; do
  expect "help example $f exists" 0 'time step limits' -- "$exe" check "$src/$f"
done < <("$exe" --help | grep -oE 'cases/[A-Za-z0-9_/.-]+\.yaml' | sort -u | grep -v effects_mini)
expect version 0 '^sandshot [0-9]+\.[0-9]+' -- "$exe" --version
expect no_subcommand 1 'subcommand' -- "$exe"
expect check_example 0 'time step limits: Rayleigh' -- "$exe" check "$src/cases/examples/pile_2d.yaml"
expect missing_case 1 'case' -- "$exe" run "$work/nope.yaml"

sed 's/^time: {end: 0.5, dt: auto}/time: {edn: 0.5, dt: auto}/' "$src/cases/examples/pile_2d.yaml" > "$work/typo.yaml"
expect misspelt_key 1 "typo.yaml: key 'time.edn' \(line [0-9]+\): unknown key \(did you mean 'time.end'\?\)" -- "$exe" check "$work/typo.yaml"
sed 's/poisson_ratio: 0.3, density: 2500/poisson_ratio: 0.7, density: 2500/' "$src/cases/examples/pile_2d.yaml" > "$work/nu.yaml"
expect bad_poisson 1 "nu.yaml: key 'materials.sand.poisson_ratio'.*\(-1, 0.5\)" -- "$exe" check "$work/nu.yaml"
expect bad_override 1 "unknown key" -- "$exe" check "$src/cases/examples/pile_2d.yaml" --set time.frobnicate=1
# Three independent mistakes (a misspelt key, a wrong type, a value out of range): all three in one run,
# each with its line, in file order, under a count.
sed -e 's/^time: {end: 0.5, dt: auto}/time: {edn: 0.5, dt: auto}/' -e 's/^seed: 12345/seed: twelve/' \
  -e 's/poisson_ratio: 0.3, density: 2500/poisson_ratio: 0.7, density: 2500/' "$src/cases/examples/pile_2d.yaml" > "$work/three.yaml"
three=$("$exe" check "$work/three.yaml" 2>&1)
three_rc=$?
expect_three() {  # expect_three NAME PATTERN: a line of that run
  if [ "$three_rc" -eq 0 ] || ! grep -qE -- "$2" <<<"$three"; then
    echo "FAIL $1: rc=$three_rc, output did not match /$2/:"
    echo "$three" | head -6
    fails=$((fails + 1))
  else
    pass=$((pass + 1))
  fi
}
expect_three three_errors_count "three.yaml: 3 errors:"
expect_three three_errors_misspelt "^[^ ]*/three.yaml: key 'time.edn' \(line 4\): unknown key \(did you mean 'time.end'\?\)$"
expect_three three_errors_type "^[^ ]*/three.yaml: key 'seed' \(line 6\): expected an integer, got 'twelve'$"
expect_three three_errors_range "^[^ ]*/three.yaml: key 'materials.sand.poisson_ratio' \(line 8\): must be in \(-1, 0.5\), got 0.7$"
order=$(grep -oE '\(line [0-9]+\)' <<<"$three" | grep -oE '[0-9]+' | tr '\n' ' ')
if [ "$order" = "4 6 8 " ]; then pass=$((pass + 1)); else echo "FAIL three_errors_order: lines '$order'"; fails=$((fails + 1)); fi
expect dt_too_large 1 "key 'time.dt'.*exceeds the stability limit" -- "$exe" check "$src/cases/examples/pile_2d.yaml" --set time.dt=1.0e-3
expect dt_forced 0 "forced above the limit" -- "$exe" check "$src/cases/examples/pile_2d.yaml" --set time.dt=1.0e-3 --set time.force_dt=true
cat > "$work/stl.yaml" <<YAML
dimension: 3
domain: {lo: [0, 0, 0], hi: [0.1, 0.1, 0.1]}
time: {end: 0.01}
materials: {a: {youngs_modulus: 1.0e7, poisson_ratio: 0.3, density: 1000}}
interactions: [{materials: [a, a], restitution: 0.5, friction: 0.5}]
walls: [{type: stl, file: missing.stl, material: a}]
particles: [{type: list, material: a, radius: 0.001, positions: [[0.05, 0.05, 0.05]]}]
YAML
expect missing_stl 1 "stl.yaml: key 'walls.0.file'.*missing.stl" -- "$exe" check "$work/stl.yaml"
echo "$pass passed, $fails failed"
[ "$fails" -eq 0 ]
