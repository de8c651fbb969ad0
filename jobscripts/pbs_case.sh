#!/usr/bin/env bash
# Run one Sandshot case as a PBS (PBS Pro / OpenPBS, or Torque) job; checkpoint and exit cleanly before
# the walltime limit.
#
#   jobscripts/pbs_case.sh --submit --case CASE --out DIR [options]   # qsub this script (prints the job id)
#   jobscripts/pbs_case.sh --case CASE --out DIR [options]            # run now (inside a job)
#
# Signals: PBS has no "signal before the limit" option; at the walltime limit it sends SIGTERM to every
# process of the job, then SIGKILL after the server's kill_delay. mpirun, on SIGTERM, kills the ranks soon
# after forwarding it, so the checkpoint may not finish. Therefore, when --time is given, this script
# sends SIGUSR1 to mpirun itself MARGIN s (default 300) before the walltime ends; mpirun forwards it to
# the ranks, which finish the step, write a checkpoint and exit 0. `trap ... TERM USR1` forwards a SIGTERM
# or SIGUSR1 that reaches this shell (qdel, qsig -s USR1) as SIGUSR1 too. Continue with `--restart latest`
# (pbs_restart_chain.sh). output.checkpoint_wall_minutes (--checkpoint-minutes) is the safety net.
#
#PBS -N sandshot
#PBS -j oe
set -euo pipefail

usage() {
  cat <<'EOF'
Usage: pbs_case.sh [--submit] --case CASE.yaml --out DIR [options] [--set key=value ...]

Options:
  --case FILE           case file (required)
  --out DIR             output folder (default: $SANDSHOT_OUT/<case name>, SANDSHOT_OUT default out/)
  --ranks N             MPI ranks (default: NODES*RANKS_PER_NODE, else the lines of PBS_NODEFILE, else 1)
  --nodes N             nodes (qsub -l select=N:... or -l nodes=N:...; default 1)
  --ranks-per-node M    ranks per node (ncpus/mpiprocs or ppn; mpirun --map-by ppr:M:node)
  --time T              walltime, [[HH:]MM:]SS (qsub -l walltime=T); also starts the SIGUSR1 timer
  --margin S            seconds before the walltime to send SIGUSR1 to mpirun (default 300)
  --flavour F           pro (default; PBS Pro / OpenPBS: -l select, `qsub -- bash SCRIPT ARGS`) or
                        torque (-l nodes=N:ppn=M, qsub -F "ARGS")
  --restart R           none (default): start fresh; latest: resume from the newest checkpoint in
                        DIR/checkpoints (starts fresh, with a warning, when there is none)
  --set key=value       case override passed to `sandshot run` (repeatable)
  --checkpoint-minutes M  add --set output.checkpoint_wall_minutes=M (safety net)
  --dependency ID       with --submit: qsub -W depend=afterany:ID
  --queue Q, --account A   with --submit: qsub -q / -A
  --tag T               with --submit: the job log is DIR/pbs-T.out (default: date and pid)
  --submit-arg ARG      with --submit: extra qsub argument (repeatable)
  --mpi-arg ARG         extra mpirun argument (repeatable)
  --bin PATH            sandshot executable (default: $SANDSHOT_BIN, $SANDSHOT_EXE, build/release/sandshot)
  --submit              submit this script with qsub instead of running it; prints the job id
  --dry-run             print the qsub / mpirun command instead of running it
  -h, --help            this text

A job exits at once (status 0) when DIR/final.h5 or DIR/observables.json exists: the run is complete.
EOF
}

# lib.sh (the shared option parsing) lies beside this script. A batch system that runs a copy of the
# script from its spool folder (Torque) leaves the job to find lib.sh through SANDSHOT_JOBSCRIPTS,
# which --submit exports (qsub -V).
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
if [[ ! -f "$here/lib.sh" ]]; then
  here=${SANDSHOT_JOBSCRIPTS:-}
  [[ -f "$here/lib.sh" ]] || { echo "pbs_case: no lib.sh beside the script; set SANDSHOT_JOBSCRIPTS to the jobscripts/ folder" >&2; exit 2; }
fi
prog=pbs_case
# shellcheck source=jobscripts/lib.sh
source "$here/lib.sh"
flavour=pro tag="" queue=""
while (($#)); do
  case $1 in
    --flavour) flavour=${2:?}; shift 2 ;;
    --tag) tag=${2:?}; shift 2 ;;
    --queue) queue=${2:?}; shift 2 ;;
    -h|--help) usage; exit 0 ;;
    *) case_option "$@"; ((nshift)) || die "unknown argument '$1' (see --help)"; shift "$nshift" ;;
  esac
done
case_resolve
[[ "$flavour" == pro || "$flavour" == torque ]] || die "--flavour must be pro or torque"

# walltime [[HH:]MM:]SS -> seconds
wall_s=""
if [[ -n "$walltime" ]]; then
  [[ "$walltime" =~ ^([0-9]+:){0,2}[0-9]+$ ]] || die "--time must be [[HH:]MM:]SS"
  wall_s=0
  IFS=: read -r -a parts <<<"$walltime"
  for p in "${parts[@]}"; do wall_s=$((wall_s * 60 + 10#$p)); done
fi

if ((submit)); then
  # Submit this script with qsub; the job runs it again without --submit.
  [[ -f "$case_file" ]] || ((dry)) || die "no case file $case_file"
  n=${nodes:-1}
  m=${rpn:-$(( (${ranks:-1} + n - 1) / n ))}
  tag=${tag:-$(date +%Y%m%d-%H%M%S)-$$}
  cmd=(qsub -N "sandshot-$(basename "${case_file%.*}")" -j oe -o "$out/pbs-$tag.out" -V)
  if [[ "$flavour" == pro ]]; then cmd+=(-l "select=$n:ncpus=$m:mpiprocs=$m"); else cmd+=(-l "nodes=$n:ppn=$m"); fi
  [[ -n "$walltime" ]] && cmd+=(-l "walltime=$walltime")
  [[ -n "$dependency" ]] && cmd+=(-W "depend=afterany:$dependency")
  [[ -n "$queue" ]] && cmd+=(-q "$queue")
  [[ -n "$account" ]] && cmd+=(-A "$account")
  cmd+=("${submit_args[@]}")
  if [[ -n "$walltime" ]]; then case_job_args --margin "$margin" --time "$walltime"; else case_job_args --margin "$margin"; fi
  if [[ "$flavour" == pro ]]; then
    cmd+=(-- /bin/bash "$here/pbs_case.sh" "${job_args[@]}")
  else
    cmd+=(-F "$(printf '%q ' "${job_args[@]}" | sed 's/ $//')" "$here/pbs_case.sh")
  fi
  if ((dry)); then show "${cmd[@]}"; exit 0; fi
  command -v qsub >/dev/null || die "qsub not found (no PBS here?); try --dry-run"
  mkdir -p "$out"
  export SANDSHOT_JOBSCRIPTS=$here
  "${cmd[@]}"
  exit 0
fi

# ---- job mode: run the case now ----
if [[ -z "$ranks" ]]; then
  if [[ -n "${PBS_NODEFILE:-}" && -r "${PBS_NODEFILE:-}" ]]; then ranks=$(wc -l <"$PBS_NODEFILE"); else ranks=1; fi
fi
case_job_prepare
cmd=(mpirun -np "$ranks")
[[ -n "${PBS_NODEFILE:-}" ]] && cmd+=(--hostfile "$PBS_NODEFILE")
[[ -n "$rpn" ]] && cmd+=(--map-by "ppr:$rpn:node")
cmd+=("${mpi_args[@]}" "$bin" run "$case_file" --out "$out" "${set_args[@]}" "${restart_args[@]}")
if ((dry)); then show "${cmd[@]}"; exit 0; fi

case_job_start "${PBS_JOBID:-local}" mpirun "${cmd[@]}"
timer=""
if [[ -n "$wall_s" ]]; then
  delay=$((wall_s > margin ? wall_s - margin : wall_s / 2))
  (
    trap 'kill "$s" 2>/dev/null; exit 0' TERM
    sleep "$delay" & s=$!
    wait "$s"
    echo "pbs_case: ${delay} s elapsed (walltime $walltime - ${margin} s): SIGUSR1 to mpirun" | tee -a "$out/jobs.log"
    kill -USR1 "$pid" 2>/dev/null || true
  ) &
  timer=$!
fi
case_job_wait
[[ -z "$timer" ]] || kill "$timer" 2>/dev/null || true
case_job_end
exit "$rc"
