#!/usr/bin/env bash
# The SLURM job scripts under a real SLURM (Debian's slurm-wlm and munge): starts a one-node cluster on
# this machine (munged with its own key, slurmctld and slurmd from a generated slurm.conf for this host
# with 2 CPUs, free ports, all state in a temporary folder, as root), then
#   1. jobscripts/slurm_restart_chain.sh: 4 dependent jobs of 2 ranks (mpirun) on a deterministic case;
#      jobs 1 and 2 are sent SIGUSR1 (scancel --batch --signal=USR1, the path of sbatch --signal=B:USR1@M)
#      once they are stepping: each checkpoints and exits 0, the next restarts from it, job 3 finishes and
#      job 4 finds the case complete. The chain's final.h5 must equal an uninterrupted 1-rank run bit for
#      bit (cases/tools/compare_final.py);
#   2. jobscripts/slurm_case.sh with --launcher srun (2 ranks, srun --mpi=pmix): runs to the end; then the
#      script submitted by hand with sbatch (a spool copy that must find jobscripts/lib.sh) finds it complete;
#   3. jobscripts/slurm_scaling.sh: a strong-scaling job (1 and 2 ranks) on a small generated bed;
# and with --long also
#   4. the time limit itself: a 2-minute job submitted with --signal=B:USR1@60 must be stopped by SLURM's
#      signal with a checkpoint, and a job with --restart latest go on from it 20000 steps, bitwise equal to
#      the same steps run uninterrupted;
#   5. a restart chain with --launcher srun, interrupted with scancel --signal=USR1 (the ranks' step).
# Then it cancels its jobs and stops the daemons. Skipped (exit 77, with the reason) without root or
# without the SLURM and munge commands. Usage: test_slurm.sh SANDSHOT SOURCE_DIR WORK_DIR [--long]
set -euo pipefail
bin=${1:?usage: test_slurm.sh SANDSHOT SOURCE_DIR WORK_DIR [--long]}
src=${2:?usage: test_slurm.sh SANDSHOT SOURCE_DIR WORK_DIR [--long]}
work=${3:?usage: test_slurm.sh SANDSHOT SOURCE_DIR WORK_DIR [--long]}
long=0
[[ "${4:-}" == --long ]] && long=1
for c in munged munge sbatch squeue scancel scontrol sinfo slurmctld slurmd; do
  if ! command -v "$c" > /dev/null; then
    echo "SKIP: '$c' not found: install Debian's slurm-wlm and munge (bash .ci/install-deps)"
    exit 77
  fi
done
if ((EUID != 0)); then
  echo "SKIP: the test runs munged, slurmctld and slurmd as root (SlurmUser=root); run it as root"
  exit 77
fi
bin=$(cd "$(dirname "$bin")" && pwd)/$(basename "$bin")
src=$(cd "$src" && pwd)
rm -rf "$work" && mkdir -p "$work"
work=$(cd "$work" && pwd)
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMPI_MCA_rmaps_base_oversubscribe=1
py=/usr/bin/python3
start=$SECONDS
say() { echo "[slurm $((SECONDS - start)) s] $*"; }
fail() { echo "FAIL: $*"; exit 1; }

# ---- a one-node SLURM in a temporary folder (short path: munge's socket path is limited to 108 bytes) ----
state=$(mktemp -d /tmp/sandshot-slurm.XXXXXX)
chmod 700 "$state"
mkdir -m 700 "$state/munge" "$state/ctld" "$state/spool" "$state/log"
stop_cluster() {
  set +e
  if [[ -f "$state/slurm.conf" ]]; then
    scancel --quiet --user=root 2> /dev/null
    sleep 1
  fi
  local p
  for p in slurmd slurmctld munge/munged; do
    [[ -f "$state/$p.pid" ]] || continue
    local pid
    pid=$(cat "$state/$p.pid")
    kill "$pid" 2> /dev/null
    for _ in $(seq 50); do kill -0 "$pid" 2> /dev/null || break; sleep 0.2; done
    kill -9 "$pid" 2> /dev/null
  done
  cp -r "$state/log" "$work/daemon-logs" 2> /dev/null
  cp "$state/slurm.conf" "$work/" 2> /dev/null
  rm -rf "$state"
}
trap stop_cluster EXIT

dd if=/dev/urandom of="$state/munge/munge.key" bs=1024 count=1 status=none
chmod 400 "$state/munge/munge.key"
munged --force --socket="$state/munge/munge.sock" --key-file="$state/munge/munge.key" --pid-file="$state/munge/munged.pid" \
  --log-file="$state/log/munged.log" --seed-file="$state/munge/munged.seed"
munge -n -S "$state/munge/munge.sock" | unmunge -S "$state/munge/munge.sock" > /dev/null || fail "munge does not work (see $state/log/munged.log)"
read -r port_ctld port_d < <("$py" -c "
import socket
s = [socket.socket() for _ in range(2)]
for x in s: x.bind(('127.0.0.1', 0))
print(*[x.getsockname()[1] for x in s])")
node=$(hostname -s)
cat > "$state/slurm.conf" <<EOF
# One-node test cluster of tests/scripts/test_slurm.sh (generated).
ClusterName=sandshot-test
SlurmctldHost=$node(127.0.0.1)
SlurmctldPort=$port_ctld
SlurmdPort=$port_d
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
AuthInfo=socket=$state/munge/munge.sock
CredType=cred/munge
StateSaveLocation=$state/ctld
SlurmdSpoolDir=$state/spool
SlurmctldPidFile=$state/slurmctld.pid
SlurmdPidFile=$state/slurmd.pid
SlurmctldLogFile=$state/log/slurmctld.log
SlurmdLogFile=$state/log/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
SchedulerType=sched/backfill
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
MpiDefault=none
SwitchType=switch/none
ReturnToService=2
MinJobAge=3600
NodeName=$node NodeAddr=127.0.0.1 CPUs=2 State=UNKNOWN
PartitionName=test Nodes=ALL Default=YES MaxTime=INFINITE State=UP
EOF
export SLURM_CONF=$state/slurm.conf
slurmctld -i
slurmd
for _ in $(seq 60); do
  [[ "$(sinfo -h -o %T 2> /dev/null)" == idle ]] && break
  sleep 1
done
[[ "$(sinfo -h -o %T)" == idle ]] || { tail -20 "$state"/log/*.log; fail "the node did not come up idle"; }
say "cluster up: node $node, 2 CPUs, slurmctld port $port_ctld, slurmd port $port_d ($(sinfo --version))"

# ---- helpers ----
job_state() { scontrol show job "$1" 2> /dev/null | sed -n 's/.*JobState=\([A-Z_]*\).*/\1/p'; }
job_exit() { scontrol show job "$1" 2> /dev/null | sed -n 's/.* ExitCode=\([0-9:]*\).*/\1/p'; }
# wait_state ID STATE...: until the job's state is one of them (300 s at most: a job that runs its case to the
# end needs that on a loaded machine; ~20 s on a quiet one).
wait_state() {
  local id=$1 s
  shift
  for _ in $(seq 600); do
    s=$(job_state "$id")
    for want in "$@"; do [[ "$s" == "$want" ]] && return 0; done
    sleep 0.5
  done
  fail "job $id is $s, not ${*} after 300 s"
}
# wait_stepping FILE: until the job log FILE has two thermo lines after its last header (the run is in its loop).
wait_stepping() {
  for _ in $(seq 240); do
    if [[ -f "$1" ]] && awk '/ step +time +particles/ { n = 0; next } /^ +[0-9]+ +[0-9.]+ +[0-9]+ / { n++ } END { exit !(n >= 2) }' "$1"; then
      return 0
    fi
    sleep 0.5
  done
  fail "$1 shows no stepping run after 120 s"
}
expect_done() {  # ID: completed with exit code 0:0
  wait_state "$1" COMPLETED FAILED CANCELLED TIMEOUT NODE_FAIL OUT_OF_MEMORY
  [[ "$(job_state "$1")" == COMPLETED && "$(job_exit "$1")" == 0:0 ]] || fail "job $1: $(job_state "$1"), exit code $(job_exit "$1")"
}

# ---- 1. restart chain, 2 ranks, 2 interruptions ----
case_file=$src/tests/checkpoint/ckpt_case.yaml
# Long enough that each signalled job is still stepping when its SIGUSR1 lands (on a quiet machine the case
# makes ~20k steps/s on 2 ranks, and a 30,000-step run was nearly over before job 1's signal arrived); the piston
# held still, as in the long variant below, since it would crush the packing within 0.1 s.
sets=(--set time.steps=200000 --set deterministic=true --set output.final_state=true --set output.thermo_every=1000
      --set "walls.1.velocity=[0, 0]")
say "reference: the case uninterrupted on 1 rank"
"$bin" run "$case_file" --out "$work/reference" --quiet "${sets[@]}"
chain=$work/chain
mapfile -t ids < <(bash "$src/jobscripts/slurm_restart_chain.sh" --jobs 4 --case "$case_file" --out "$chain" --ranks 2 \
  --time 10 --margin 60 --bin "$bin" "${sets[@]}" | sed -n 's/^job [0-9]*: //p')
((${#ids[@]} == 4)) || fail "slurm_restart_chain.sh submitted ${#ids[@]} jobs, not 4"
say "chain submitted: jobs ${ids[*]}"
for k in 0 1; do
  id=${ids[$k]}
  wait_state "$id" RUNNING
  wait_stepping "$chain/slurm-$id.out"
  scancel --batch --signal=USR1 "$id"
  expect_done "$id"
  grep -q "checkpoint (signal) at step" "$chain/slurm-$id.out" || fail "job $id: no checkpoint on SIGUSR1 (see $chain/slurm-$id.out)"
  say "job $id: SIGUSR1 -> $(sed -n 's/^checkpoint (signal) at step \([0-9]*\).*/checkpoint at step \1/p' "$chain/slurm-$id.out"), exit 0"
done
expect_done "${ids[2]}"
expect_done "${ids[3]}"
grep -q "is complete" "$chain/slurm-${ids[3]}.out" || fail "job ${ids[3]} did not find the case complete"
restarts=$(grep -c "^restarted from .*/ckpt-[0-9]*.h5 at step" "$chain/log.txt" || true)
((restarts == 2)) || fail "$restarts restarts in $chain/log.txt, expected 2"
for k in 1 2; do
  grep -q "^restarted from" "$chain/slurm-${ids[$k]}.out" || fail "job ${ids[$k]} did not restart"
done
say "chain: job ${ids[2]} finished the case after $restarts restarts; job ${ids[3]} found it complete"
"$py" "$src/cases/tools/compare_final.py" "$work/reference/final.h5" "$chain/final.h5" || fail "the chain's final state differs"

# ---- 2. one 2-rank job launched by srun ----
id=$(bash "$src/jobscripts/slurm_case.sh" --submit --case "$case_file" --out "$work/srun" --ranks 2 --launcher srun \
  --mpi-arg --mpi=pmix --time 10 --margin 60 --bin "$bin" --set time.steps=2000 --set output.final_state=true)
expect_done "$id"
if ! grep -q "on 2 rank(s)" "$work/srun/slurm-$id.out" || [[ ! -f "$work/srun/final.h5" ]]; then
  fail "srun job $id did not run the case on 2 ranks to its end (see $work/srun/slurm-$id.out)"
fi
say "srun job $id: 2 ranks, finished"
# The same script submitted by hand: SLURM runs a spool copy of it, which finds jobscripts/lib.sh through the
# job's command path (no SANDSHOT_JOBSCRIPTS) and finds the run complete.
id=$(env -u SANDSHOT_JOBSCRIPTS sbatch --parsable --output="$work/srun/byhand-%j.out" "$src/jobscripts/slurm_case.sh" \
  --case "$case_file" --out "$work/srun" --bin "$bin")
id=${id%%;*}
expect_done "$id"
grep -q "is complete" "$work/srun/byhand-$id.out" || fail "job $id submitted by hand did not run (see $work/srun/byhand-$id.out)"
say "job $id submitted with sbatch by hand: found lib.sh and the run complete"

# ---- 3. a strong-scaling job on a small bed (LAMMPS data file of 8 x 4 x 8 touching spheres) ----
bed=$work/bed256.data
"$py" - "$bed" <<'EOF_PY'
import sys
rows = [(i, j, k) for j in range(4) for k in range(8) for i in range(8)]
with open(sys.argv[1], "w") as f:
    f.write("256 touching spheres (id type diameter density x y z)\n\n%d atoms\n1 atom types\n\n" % len(rows))
    f.write("0 0.016 xlo xhi\n0 0.02 ylo yhi\n0 0.016 zlo zhi\n\nAtoms\n\n")
    for n, (i, j, k) in enumerate(rows, 1):
        f.write(f"{n} 1 0.002 2100 {0.001 + 0.002 * i:.6e} {0.001 + 0.002 * j:.6e} {0.001 + 0.002 * k:.6e}\n")
EOF_PY
id=$(SANDSHOT_BIN=$bin bash "$src/jobscripts/slurm_scaling.sh" --submit strong --ranks "1 2" --out "$work/scaling" --time 10 \
  --bench-arg --data --bench-arg "$bed" --bench-arg --hi --bench-arg "[0.016,0.02,0.016]" \
  --bench-arg --steps --bench-arg 200 --bench-arg --warm --bench-arg 20)
expect_done "$id"
csv=$work/scaling/strong/scaling-strong-bed.csv
[[ -f "$csv" && $(grep -c '^[12],256,200,' "$csv") -eq 2 ]] || fail "scaling job $id: no rows for 1 and 2 ranks in $csv"
say "scaling job $id: $(awk -F, 'NR > 1 { printf "%s rank(s) %.3g particle-steps/s, efficiency %s; ", $1, $5, $7 }' "$csv")"

if ((long)); then
  # ---- 4. SLURM's own signal before the time limit ----
  lim=$work/limit
  # The piston held still (it would sweep the box empty after 0.12 s): the packing settles behind the gate.
  sets_long=(--set deterministic=true --set output.final_state=true --set output.thermo_every=20000 --set "walls.1.velocity=[0, 0]")
  id=$(bash "$src/jobscripts/slurm_case.sh" --submit --case "$case_file" --out "$lim" --ranks 2 --time 2 --margin 60 \
    --bin "$bin" "${sets_long[@]}" --set time.steps=5000000)
  say "time-limit job $id: --time 2 --signal=B:USR1@60 (SLURM checks the limits every ~30 s)"
  expect_done "$id"
  if ! grep -q "got SIGUSR1" "$lim/slurm-$id.out" || ! grep -q "checkpoint (signal) at step" "$lim/slurm-$id.out"; then
    fail "job $id was not stopped by SLURM's signal with a checkpoint (see $lim/slurm-$id.out)"
  fi
  stopped=$(sed -n 's/^checkpoint (signal) at step \([0-9]*\).*/\1/p' "$lim/slurm-$id.out")
  say "job $id: SLURM's SIGUSR1 -> checkpoint at step $stopped"
  # Resume to 20000 steps beyond the checkpoint (time.steps may change on a restart) and compare with the
  # same steps run uninterrupted.
  end=$((stopped + 20000))
  id=$(bash "$src/jobscripts/slurm_case.sh" --submit --case "$case_file" --out "$lim" --ranks 2 --restart latest --time 10 \
    --margin 60 --bin "$bin" "${sets_long[@]}" --set time.steps=$end)
  expect_done "$id"
  if ! grep -q "^restarted from .*ckpt-$stopped.h5 at step $stopped" "$lim/slurm-$id.out" || [[ ! -f "$lim/final.h5" ]]; then
    fail "job $id did not resume from step $stopped and finish (see $lim/slurm-$id.out)"
  fi
  mpirun -np 2 "$bin" run "$case_file" --out "$work/limit_reference" --quiet "${sets_long[@]}" --set time.steps=$end
  "$py" "$src/cases/tools/compare_final.py" "$work/limit_reference/final.h5" "$lim/final.h5" || fail "the resumed time-limit run differs"
  say "job $id: resumed at step $stopped, finished at $end, bitwise equal to the uninterrupted run"
  # ---- 5. a chain launched by srun, interrupted through the ranks' job step ----
  chain2=$work/chain_srun
  mapfile -t ids < <(bash "$src/jobscripts/slurm_restart_chain.sh" --jobs 3 --case "$case_file" --out "$chain2" --ranks 2 \
    --launcher srun --mpi-arg --mpi=pmix --time 10 --margin 60 --bin "$bin" "${sets[@]}" | sed -n 's/^job [0-9]*: //p')
  for k in 0 1; do
    wait_state "${ids[$k]}" RUNNING
    wait_stepping "$chain2/slurm-${ids[$k]}.out"
    scancel --signal=USR1 "${ids[$k]}"
    expect_done "${ids[$k]}"
    grep -q "checkpoint (signal) at step" "$chain2/slurm-${ids[$k]}.out" || fail "srun job ${ids[$k]}: no checkpoint on SIGUSR1"
  done
  expect_done "${ids[2]}"
  "$py" "$src/cases/tools/compare_final.py" "$work/reference/final.h5" "$chain2/final.h5" || fail "the srun chain's final state differs"
  say "srun chain ${ids[*]}: 2 interruptions, bitwise equal to the reference"
fi
say "PASS: all jobs completed; logs in $work"
