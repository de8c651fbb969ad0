#!/usr/bin/env bash
# ctest `study_tool` (label unit): cases/tools/study.py run and collect with a stand-in for sandshot (it
# writes made-up observables, so no simulation runs): side-by-side points start unbound (two 1-rank
# mpiruns were both bound to core 0 before), a second run skips finished points, a failed point fails
# the command, collect tables a point stopped by a signal as "to T s", an empty study is refused, the
# progress lines count the points done with an ETA, and the tools the READMEs call by path are executable.
# Usage: test_study.sh SOURCE_DIR [WORK_DIR]
set -euo pipefail
src=${1:?usage: test_study.sh SOURCE_DIR [WORK_DIR]}
work=${2:-$(mktemp -d)}
rm -rf "$work" && mkdir -p "$work"
study=$src/cases/tools/study.py
status=0
fail() { echo "FAIL: $*"; status=1; }

# The READMEs call the tools by path (`cases/tools/study.py run ...`): each must be executable (study.py and
# carry.py once were not: "Permission denied").
# sandshot_tools.py is the module they share, imported, not run.
for tool in "$src"/cases/tools/*.py; do
  [ "${tool##*/}" = sandshot_tools.py ] && continue
  [ -x "$tool" ] || fail "${tool#"$src"/} is not executable"
done
"$study" list >/dev/null 2>&1 || fail "study.py list, called by its path, failed"

# The stand-in: `run CASE --out DIR ...`; records its CPU affinity; exits 3 for inlet seed 2 (a failing point).
fake=$work/fake_sandshot
cat >"$fake" <<'EOF'
#!/usr/bin/env bash
out=""; prev=""
for a in "$@"; do [ "$prev" = "--out" ] && out=$a; prev=$a; done
taskset -cp $$ | sed 's/.*: //' >"$out/affinity"
case " $* " in *" sources.0.seed=2 "*) exit 3 ;; esac
printf '{"time": {"value": 0.9}, %s "t8": {"value": 0.7}}\n' \
  "$(for k in 1 2 3 4 5 6 7; do printf '"t%s": {"value": 0.%s}, ' "$k" "$k"; done)" >"$out/observables.json"
EOF
chmod +x "$fake"

# Two points side by side: each mpirun unbound, both finished.
if /usr/bin/python3 "$study" run chamber2d --jobs 2 --points 2.0bar_mus0.5,2.5bar_mus0.5 --out "$work/s" --bin "$fake" \
     >"$work/run1.log" 2>&1; then :; else fail "run of two points"; cat "$work/run1.log"; fi
for p in 2.0bar_mus0.5 2.5bar_mus0.5; do
  grep -q -- "--bind-to none" "$work/s/chamber2d/$p/study.log" || fail "$p: side-by-side mpirun without --bind-to none"
  if [ "$(nproc)" -gt 1 ]; then
    case "$(cat "$work/s/chamber2d/$p/affinity")" in *,* | *-*) ;; *) fail "$p bound to one core: $(cat "$work/s/chamber2d/$p/affinity")" ;; esac
  fi
done
# The progress lines count the points: 1/2 then 2/2 done, ETA 0 at the end.
if ! grep -q "1/2 points done, ETA [0-9]* s" "$work/run1.log" || ! grep -q "2/2 points done, ETA 0 s" "$work/run1.log"; then
  fail "progress lines of the run"; cat "$work/run1.log"
fi
# Again: both skipped as done before.
/usr/bin/python3 "$study" run chamber2d --jobs 2 --points 2.0bar_mus0.5,2.5bar_mus0.5 --out "$work/s" --bin "$fake" >"$work/run2.log" 2>&1 ||
  fail "second run"
[ "$(grep -c "done before" "$work/run2.log")" -eq 2 ] || fail "second run did not skip the finished points"
# One job at a time keeps Open MPI's binding.
/usr/bin/python3 "$study" run chamber2d --jobs 1 --points 3.0bar_mus0.5 --out "$work/s" --bin "$fake" >"$work/run3.log" 2>&1 ||
  fail "run with --jobs 1"
if grep -q -- "--bind-to" "$work/s/chamber2d/3.0bar_mus0.5/study.log"; then fail "--jobs 1 should not unbind"; fi
# A point whose run fails makes the command fail.
if /usr/bin/python3 "$study" run chamber2d_fast_seeds --jobs 2 --points seed1,seed2 --out "$work/s" --bin "$fake" \
     >"$work/run4.log" 2>&1; then
  fail "a failed point did not fail the run"
fi
grep -q "seed2: FAILED (exit 3" "$work/run4.log" || fail "the failed point is not reported"

# A point stopped by a signal: its partial observables, tabled as "to T s".
mkdir -p "$work/s/chamber2d/2.0bar_mus0.75"
printf '{"time": {"value": 0.3215}, "t1": {"value": 0.1}, "t8": {"value": null}}\n' \
  >"$work/s/chamber2d/2.0bar_mus0.75/observables_partial.json"
/usr/bin/python3 "$study" collect chamber2d --out "$work/s" >"$work/collect.log" 2>&1 || fail "collect"
grep -q "| 2.0bar_mus0.75 | .* | to 0.322 s |" "$work/collect.log" || fail "partial point not tabled as 'to 0.322 s'"
grep -q "| 2.0bar_mus0.5 | .* | finished | 0.1 |" "$work/collect.log" || fail "finished point not tabled"
[ -s "$work/s/chamber2d/chamber2d.png" ] || fail "no plot"

# An empty study: a clear message and a failing exit, not a matplotlib error.
if /usr/bin/python3 "$study" collect pile3d --out "$work/empty" >"$work/empty.log" 2>&1; then fail "empty collect passed"; fi
grep -q "no point has run yet" "$work/empty.log" || { fail "empty collect message"; cat "$work/empty.log"; }

[ "$status" -eq 0 ] && echo "study.py: all checks passed"
exit "$status"
