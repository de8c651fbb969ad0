#!/usr/bin/env bash
# SIGKILL while a large checkpoint is being written: the previous checkpoint stays intact and
# `--restart latest` works. Usage: test_sigkill.sh SANDSHOT SOURCE_DIR WORK_DIR
set -u
bin=$1 src=$2 work=$3
rm -rf "$work" && mkdir -p "$work"
fail() { echo "FAIL: $*"; tail -30 "$work/stderr" "$work/out/log.txt" 2>/dev/null; exit 1; }
case_file=$src/tests/checkpoint/ckpt_case.yaml
big=(--set "particles.0.region.lo=[0.0045, 0.012]" --set "particles.0.region.hi=[0.039, 0.039]"
     --set particles.0.radius=0.0001 --set particles.0.spacing=0.0002 --set particles.0.jitter=0.00001
     --set output.thermo_every=1000000)
mpirun -np 2 --oversubscribe "$bin" run "$case_file" --out "$work/out" --quiet \
  --set time.steps=100000000 --set output.checkpoint_every=3 --set output.keep_checkpoints=2 "${big[@]}" \
  >"$work/stdout" 2>"$work/stderr" &
pid=$!
# SIGKILL the ranks (children of mpirun, in their own process groups) first, then mpirun.
kill_all() { kill -KILL $(pgrep -P "$pid") 2>/dev/null; kill -KILL "$pid" 2>/dev/null; }
dir=$work/out/checkpoints
# Wait for a first complete checkpoint, then for the next write to start, and kill everything.
for _ in $(seq 1 600); do
  [ -n "$(ls "$dir"/ckpt-*.h5 2>/dev/null)" ] && break
  kill -0 "$pid" 2>/dev/null || fail "the run ended early"; sleep 0.05
done
[ -n "$(ls "$dir"/ckpt-*.h5 2>/dev/null)" ] || { kill_all; fail "no checkpoint within 30 s"; }
caught=no
for _ in $(seq 1 4000); do
  if [ -n "$(ls "$dir"/*.h5.tmp 2>/dev/null)" ]; then caught=yes; break; fi
done
kill_all
wait "$pid" 2>/dev/null
sleep 0.5
# shellcheck disable=SC2012  # our own ckpt-<step>.h5 names
echo "killed during a write: $caught; files: $(ls "$dir" | tr '\n' ' ')"
# shellcheck disable=SC2012  # our own ckpt-<step>.h5 names
latest=$(ls "$dir"/ckpt-*.h5 | sed 's/.*ckpt-\([0-9]*\)\.h5/\1/' | sort -n | tail -1)
[ -n "$latest" ] || fail "no complete checkpoint left"
mpirun -np 2 --oversubscribe "$bin" run "$case_file" --out "$work/out" --quiet --restart latest \
  --set time.steps=$((latest + 2)) --set output.checkpoint_every=0 "${big[@]}" >"$work/stdout2" 2>"$work/stderr2" \
  || { cat "$work/stderr2"; fail "--restart latest failed"; }
grep -q "restarted from $dir/ckpt-$latest.h5 at step $latest" "$work/out/log.txt" || fail "log.txt does not report the restart from step $latest"
echo "PASS"
