#!/usr/bin/env bash
# No error leaves an MPI job hanging: every error path of `mpirun -np 2 sandshot run` ends the whole job
# within seconds with a non-zero status and the message (and no crash in MPI_Finalize); signals during
# the set-up are answered; a new run never mixes with an old one in its --out; two runs never share one.
#   test_mpi_errors.sh SANDSHOT SOURCE_DIR WORK_DIR
set -u
bin=$1 src=$2 work=$3
rm -rf "$work" && mkdir -p "$work"
case_file=$src/tests/checkpoint/ckpt_case.yaml
pass=0 fails=0 skipped=0
mounted=()
cleanup() { for m in "${mounted[@]}"; do umount "$m" 2>/dev/null; done; }
trap cleanup EXIT
limit=30    # seconds: a hang is anything longer
slow=20     # seconds: "within seconds" means less than this

# expect NAME WANT_RC(0|nonzero) PATTERN -- command...: runs the command with a time limit; checks the
# status, the output against PATTERN (extended regex), the time taken, and that nothing crashed.
expect() {
  local name=$1 want=$2 pattern=$3
  shift 4
  local t0 t1 rc out
  t0=$(date +%s.%N)
  out=$(timeout -k 5 "$limit" "$@" 2>&1)
  rc=$?
  t1=$(date +%s.%N)
  local took
  took=$(awk -v a="$t0" -v b="$t1" 'BEGIN { printf "%.1f", b - a }')
  local why=""
  if [ "$rc" -eq 124 ] || [ "$rc" -eq 137 ]; then why="hung (killed after $limit s)"
  elif [ "$want" = 0 ] && [ "$rc" -ne 0 ]; then why="status $rc, wanted 0"
  elif [ "$want" != 0 ] && [ "$rc" -eq 0 ]; then why="status 0, wanted non-zero"
  elif ! grep -qE -- "$pattern" <<<"$out"; then why="output does not match /$pattern/"
  elif grep -qE "Segmentation fault|signal 11|core dumped|AddressSanitizer|runtime error:" <<<"$out"; then why="crashed"
  elif awk -v t="$took" -v s="$slow" 'BEGIN { exit !(t > s) }'; then why="took $took s"
  fi
  if [ -n "$why" ]; then
    echo "FAIL $name: $why"
    echo "$out" | grep -v "^ *$" | head -12 | sed 's/^/    /'
    fails=$((fails + 1))
  else
    echo "ok   $name (status $rc, $took s)"
    pass=$((pass + 1))
  fi
}
run2=(mpirun -np 2 --oversubscribe "$bin" run "$case_file" --quiet)
try_mount() {  # try_mount DIR OPTIONS: a tmpfs there (root only); false if impossible
  mkdir -p "$1" && mount -t tmpfs -o "$2" tmpfs "$1" 2>/dev/null && mounted+=("$1")
}

# --- output folders that cannot be used ------------------------------------------------------------
touch "$work/a_file"
expect out_uncreatable nonzero "a_file/sub: cannot create the output folder" -- "${run2[@]}" --out "$work/a_file/sub"
expect out_is_a_file nonzero "a_file: the output folder \(--out\) is a file" -- "${run2[@]}" --out "$work/a_file"
if try_mount "$work/ro" ro,size=1m; then ro=$work/ro; else ro=/proc; fi
expect out_read_only nonzero "cannot write in the output folder \(--out\)" -- "${run2[@]}" --out "$ro"

# --- a full disk: the checkpoint (np 2) or the log (np 1) cannot be written --------------------------
if try_mount "$work/full" size=40k; then
  expect full_disk_np2 nonzero "No space left|cannot write|cannot create" -- "${run2[@]}" --out "$work/full/np2" --set output.checkpoint_every=50
  rm -rf "$work/full/np2"
  expect full_disk_np1 nonzero "No space left|cannot write|cannot create" -- \
    mpirun -np 1 "$bin" run "$case_file" --quiet --out "$work/full/np1" --set output.checkpoint_every=50
else
  echo "skip full_disk_np2, full_disk_np1: cannot mount a tmpfs here"
  skipped=$((skipped + 2))
fi

# --- errors every rank has ---------------------------------------------------------------------------
sed 's/^time: {steps: 400, dt: auto}/time: {stpes: 400, dt: auto}/' "$case_file" >"$work/typo.yaml"
expect bad_case nonzero "typo.yaml: key 'time.stpes' \(line [0-9]+\): unknown key" -- \
  mpirun -np 2 --oversubscribe "$bin" run "$work/typo.yaml" --out "$work/typo"
printf 'not a checkpoint\n' >"$work/garbage.h5"
expect bad_checkpoint nonzero "garbage.h5: not an HDF5 file" -- "${run2[@]}" --out "$work/bad_ckpt" --restart "$work/garbage.h5"
expect no_checkpoint nonzero "no valid checkpoint" -- "${run2[@]}" --out "$work/no_ckpt" --restart latest
expect overwrite_and_restart nonzero "--overwrite starts a run afresh" -- "${run2[@]}" --out "$work/ow" --overwrite --restart latest
expect end_overflow nonzero "key 'time.end': 1e\+300 s is .* steps .* more than a run can count" -- \
  "${run2[@]}" --out "$work/end" --set time.steps=~ --set time.end=1e300
# A time step 60 x the stability limit, forced: the pile blows apart; the run stops naming step and pair.
dt_limit=$("$bin" check "$case_file" | sed -n 's/.*-> limit \([0-9.e+-]*\) s.*/\1/p')
big_dt=$(awk -v l="$dt_limit" 'BEGIN { printf "%.6g", 60 * l }')
expect blow_up nonzero "step [0-9]+ \(t = .*\): particle [0-9]+ and (particle [0-9]+|wall .*) overlap by .* stop.max_overlap = 0.5" -- \
  "${run2[@]}" --out "$work/blowup" --set "time.dt=$big_dt" --set time.force_dt=true --set time.steps=4000
[ ! -e "$work/blowup/observables.json" ] || { echo "FAIL blow_up: a broken run wrote observables.json"; fails=$((fails + 1)); }

# --- an error on one rank only: rank 0's log cannot be written (a full disk at the log) ---------------
"${run2[@]}" --out "$work/one_rank" --set time.steps=60 --set output.checkpoint_every=30 >/dev/null 2>&1
rm -f "$work/one_rank/log.txt" && ln -s /dev/full "$work/one_rank/log.txt"
expect error_on_rank0_only nonzero "log.txt: cannot write the log \(No space left on device\)" -- \
  "${run2[@]}" --out "$work/one_rank" --set time.steps=200 --restart latest

# --- one run per folder --------------------------------------------------------------------------------
"${run2[@]}" --out "$work/old" --set time.steps=40 >/dev/null 2>&1
expect old_folder_refused nonzero "old: the output folder holds another run \(log.txt, observables.json\); continue it with --restart latest, replace it with --overwrite" -- \
  "${run2[@]}" --out "$work/old" --set time.steps=40
expect overwrite 0 "" -- "${run2[@]}" --out "$work/old" --set time.steps=40 --overwrite
if ! grep -q -- "--overwrite: deleted the earlier run's log.txt, observables.json" "$work/old/log.txt" ||
   [ "$(grep -c "^sandshot " "$work/old/log.txt")" -ne 1 ]; then
  echo "FAIL overwrite: log.txt does not show one fresh run"; fails=$((fails + 1))
fi
expect restart_past_end nonzero "past the end of this run" -- \
  "${run2[@]}" --out "$work/one_rank_past" --restart "$work/one_rank/checkpoints/ckpt-60.h5" --set time.steps=30
mkdir -p "$work/stale" && echo "999999 $(uname -n)" >"$work/stale/sandshot.lock"
expect stale_lock 0 "" -- "${run2[@]}" --out "$work/stale" --set time.steps=20
grep -q "took over the stale lock" "$work/stale/log.txt" || { echo "FAIL stale_lock: no note in log.txt"; fails=$((fails + 1)); }
[ ! -e "$work/stale/sandshot.lock" ] || { echo "FAIL stale_lock: the lock was left behind"; fails=$((fails + 1)); }
# Two runs at once in one folder: the second is refused, naming the first's pid.
"${run2[@]}" --out "$work/shared" --set time.steps=100000000 >"$work/shared.log" 2>&1 &
first=$!
for _ in $(seq 1 300); do [ -e "$work/shared/log.txt" ] && break; sleep 0.1; done
expect shared_folder nonzero "shared: another sandshot run \(pid [0-9]+\) is using this output folder" -- \
  "${run2[@]}" --out "$work/shared" --set time.steps=20 --restart latest
kill -USR1 "$first" 2>/dev/null
wait "$first"

# --- a signal during the set-up: answered once it is done (a step-0 checkpoint), not by dying ----------
big=(--set "domain.hi=[0.2, 0.2]" --set "walls.0.hi=[0.2, 0.2]" --set "particles.0.region.hi=[0.195, 0.195]"
     --set particles.0.radius=0.0002 --set particles.0.spacing=0.0004 --set particles.0.jitter=0.00001
     --set time.steps=100000000 --set output.thermo_every=1000000)
"${run2[@]}" --out "$work/setup" "${big[@]}" >"$work/setup.out" 2>&1 &
pid=$!
# The lock is taken (with the handlers installed) before the set-up, which builds 217,532 discs: seconds.
for _ in $(seq 1 1000); do [ -e "$work/setup/sandshot.lock" ] && break; sleep 0.01; done
locked=no
[ -e "$work/setup/sandshot.lock" ] && locked=yes
kill -USR1 "$pid"
timeout -k 5 "$limit" tail --pid="$pid" -f /dev/null
wait "$pid"
rc=$?
if [ "$rc" -ne 0 ]; then
  echo "FAIL signal_during_setup: status $rc"; sed 's/^/    /' "$work/setup.out" | head; fails=$((fails + 1))
elif [ "$locked" = no ]; then
  echo "FAIL signal_during_setup: no sandshot.lock appeared within 10 s (signalled late)"; fails=$((fails + 1))
elif grep -q "stopped by signal 10 during set-up, at step 0" "$work/setup/log.txt" && [ -e "$work/setup/checkpoints/ckpt-0.h5" ]; then
  echo "ok   signal_during_setup (status 0, checkpoint at step 0)"; pass=$((pass + 1))
else
  echo "FAIL signal_during_setup: no 'stopped by signal 10 during set-up' with a step-0 checkpoint:"
  grep "stopped by" "$work/setup/log.txt" | sed 's/^/    /'; fails=$((fails + 1))
fi
expect restart_after_setup_signal 0 "" -- "${run2[@]}" --out "$work/setup" "${big[@]}" --set time.steps=2 --restart latest

# --- a signal to a rank as it starts (in MPI_Init, before the run's handlers stand): answered the same way --
"${run2[@]}" --out "$work/early" --set time.steps=100000000 --set output.thermo_every=1000000 >"$work/early.out" 2>&1 &
pid=$!
rank_pid=""
name=$(basename "$bin" | cut -c1-15)
t_end=$((SECONDS + 10))
# Bash builtins only (a scan of /proc must take milliseconds): a rank is a child of mpirun with the binary's name.
while [ -z "$rank_pid" ] && [ "$SECONDS" -lt "$t_end" ]; do
  for p in /proc/[0-9]*; do
    read -r comm 2>/dev/null <"$p/comm" || continue
    [ "$comm" = "$name" ] || continue
    while read -r key value; do [ "$key" = "PPid:" ] && break; done 2>/dev/null <"$p/status"
    [ "$value" = "$pid" ] && rank_pid=${p#/proc/} && break
  done
done
# Once main() has blocked SIGUSR1 (bit 10 of SigBlk): the signal then lands in MPI_Init or the set-up, never
# before main() runs (where no program can answer it), however loaded the machine is. A binary that never
# blocks it gets the signal after 10 s, and dies of it.
blocked() {
  local key value
  while read -r key value; do [ "$key" = "SigBlk:" ] && break; done 2>/dev/null <"/proc/$rank_pid/status"
  [ -n "$value" ] && (((16#$value >> 9) & 1))
}
while [ -n "$rank_pid" ] && [ "$SECONDS" -lt "$t_end" ] && ! blocked; do :; done
[ -n "$rank_pid" ] && kill -USR1 "$rank_pid"
timeout -k 5 "$limit" tail --pid="$pid" -f /dev/null
wait "$pid"
rc=$?
if [ -z "$rank_pid" ]; then
  echo "FAIL signal_at_start: no rank process of mpirun $pid found within 10 s"; fails=$((fails + 1))
elif ckpts=("$work"/early/checkpoints/ckpt-*.h5) && [ "$rc" -eq 0 ] && [ -e "${ckpts[0]}" ]; then
  # A checkpoint at step 0 when the signal came in MPI_Init or the set-up; a later one on a machine fast
  # enough to be stepping already: either way the rank answered instead of dying (before: status 138).
  echo "ok   signal_at_start (status 0, $(basename "${ckpts[0]}"))"; pass=$((pass + 1))
else
  echo "FAIL signal_at_start: status $rc, checkpoints: $(ls "$work/early/checkpoints" 2>/dev/null)"; fails=$((fails + 1))
fi

echo "$pass passed, $fails failed, $skipped skipped"
[ "$fails" -eq 0 ]
