#!/usr/bin/env bash
# SIGUSR1 to a real `mpirun -np 2 sandshot run`: the run writes a checkpoint, exits 0 with a message,
# is carried to a fresh out/ through the chain folder (cases/tools/carry.py save, out/ removed, restore),
# and the checkpoint restarts there. Usage: test_signals.sh SANDSHOT SOURCE_DIR WORK_DIR
set -u
bin=$1 src=$2 work=$3
rm -rf "$work" && mkdir -p "$work"
fail() { echo "FAIL: $*"; cat "$work/stdout" "$work/stderr" 2>/dev/null | tail -30; exit 1; }
case_file=$src/tests/checkpoint/ckpt_case.yaml
mpirun -np 2 --oversubscribe "$bin" run "$case_file" --out "$work/out" --quiet \
  --set time.steps=100000000 --set output.checkpoint_every=100000000 >"$work/stdout" 2>"$work/stderr" &
pid=$!
# Signal only once the run is stepping (its thermo header is in log.txt: the handlers are installed by then);
# a fixed sleep raced the start-up on a loaded machine.
for _ in $(seq 1 600); do grep -q "^ *step " "$work/out/log.txt" 2>/dev/null && break; sleep 0.1; done
sleep 0.5
kill -0 "$pid" 2>/dev/null || fail "the run ended before the signal"
kill -USR1 "$pid"
for _ in $(seq 1 300); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
if kill -0 "$pid" 2>/dev/null; then kill -KILL "$pid"; fail "no exit within 30 s of SIGUSR1"; fi
wait "$pid"; rc=$?
[ "$rc" -eq 0 ] || fail "exit status $rc after SIGUSR1"
grep -q "stopped by signal" "$work/stderr" || fail "no 'stopped by signal' message on stderr"
grep -q "stopped by signal 10" "$work/out/log.txt" || fail "no 'stopped by signal 10' line in log.txt"
# shellcheck disable=SC2012  # our own ckpt-<step>.h5 names
ckpt=$(ls "$work/out/checkpoints"/ckpt-*.h5 2>/dev/null | head -1)
[ -n "$ckpt" ] || fail "no checkpoint written"
[ -z "$(ls "$work/out/checkpoints"/*.tmp 2>/dev/null)" ] || fail "a .tmp file was left behind"
step=$(basename "$ckpt" .h5); step=${step#ckpt-}
# The probes' values so far: observables_partial.json at the checkpoint's time, and no observables.json (a finished run's).
[ ! -e "$work/out/observables.json" ] || fail "an interrupted run wrote observables.json"
/usr/bin/python3 - "$work/out/observables_partial.json" "$ckpt" <<'PY' || fail "observables_partial.json missing or not at the checkpoint's time"
import json, sys, h5py
obs = json.load(open(sys.argv[1]))
t = h5py.File(sys.argv[2], "r")["state"].attrs["time"]
assert obs["time"]["value"] == t and obs["particles"]["value"] > 0, (obs["time"], t)
PY
echo "checkpoint at step $step: $ckpt"
# Carried to "another machine" through the repository: a copy of the project's tree whose out/ holds the
# run, `carry.py save`, out/ deleted, `carry.py restore` (cases/README.md, "Checkpoints and restarts").
tree=$work/tree
mkdir -p "$tree/cases/tools" "$tree/out" && cp "$src/cases/tools/carry.py" "$tree/cases/tools/" && cp -r "$work/out" "$tree/out/run"
carry() { /usr/bin/python3 "$tree/cases/tools/carry.py" "$@" >>"$work/carry.log" 2>&1 || { cat "$work/carry.log"; fail "carry.py $*"; }; }
carry save "$tree/out/run"
# The carried text holds no path of the machine (it is committed): neither the tree's nor the run's.
! grep -q "$work" "$tree/cases/data/chains/run/log.txt" || fail "carried log.txt holds a machine path: $(grep -m1 "$work" "$tree/cases/data/chains/run/log.txt")"
grep -q "stopped by signal 10" "$tree/cases/data/chains/run/log.txt" || fail "carried log.txt lost its lines"
rm -rf "$tree/out" "$work/out"
carry restore
run=$tree/out/run
[ -e "$run/checkpoints/$(basename "$ckpt")" ] || fail "carry.py restore did not bring back $(basename "$ckpt")"
carry restore
grep -q "^kept run: out/ already holds step $step" "$work/carry.log" || fail "a second restore should keep out/'s checkpoint"
ckpt=$run/checkpoints/$(basename "$ckpt")
# It verifies and continues (10 more steps, on 1 rank).
mpirun -np 1 "$bin" run "$case_file" --out "$run" --quiet --restart latest \
  --set time.steps=$((step + 10)) >"$work/stdout2" 2>"$work/stderr2" || { cat "$work/stderr2"; fail "restart failed"; }
grep -q "restarted from $ckpt at step $step" "$run/log.txt" || fail "log.txt does not report the restart"
grep -q "for 10 steps" "$run/log.txt" || fail "the restart did not run the 10 remaining steps"
[ -e "$run/observables.json" ] || fail "the finished restart left no observables.json"
[ ! -e "$run/observables_partial.json" ] || fail "the finished restart left observables_partial.json behind"
grep -q "stopped by signal 10" "$run/log.txt" || fail "the restart overwrote the first run's lines in log.txt (it must append)"
[ "$(grep -c "^sandshot .* rank(s)" "$run/log.txt")" -eq 2 ] || fail "log.txt should hold two banner lines (the run and its restart)"
# A finished run is not carried; drop removes its chain folder.
if /usr/bin/python3 "$tree/cases/tools/carry.py" save "$run" >>"$work/carry.log" 2>&1; then fail "carry.py saved a finished run"; fi
carry drop "$run"
[ ! -e "$tree/cases/data/chains/run" ] || fail "carry.py drop left the chain folder"
echo "PASS"
