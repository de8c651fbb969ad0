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

die() { echo "pbs_case: $*" >&2; exit 2; }
show() { printf '%q ' "$@" | sed 's/ $//'; echo; }

here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
root=$(cd "$here/.." && pwd)
case_file="" out="" ranks="" nodes="" rpn="" walltime="" margin=300 restart=none flavour=pro tag=""
ckpt_minutes="" dependency="" queue="" account="" bin="" submit=0 dry=0
sets=() submit_args=() mpi_args=()
while (($#)); do
  case $1 in
    --case) case_file=${2:?--case needs a value}; shift 2 ;;
    --out) out=${2:?--out needs a value}; shift 2 ;;
    --ranks) ranks=${2:?}; shift 2 ;;
    --nodes) nodes=${2:?}; shift 2 ;;
    --ranks-per-node) rpn=${2:?}; shift 2 ;;
    --time) walltime=${2:?}; shift 2 ;;
    --margin) margin=${2:?}; shift 2 ;;
    --flavour) flavour=${2:?}; shift 2 ;;
    --tag) tag=${2:?}; shift 2 ;;
    --restart) restart=${2:?}; shift 2 ;;
    --set) sets+=("${2:?--set needs key=value}"); shift 2 ;;
    --checkpoint-minutes) ckpt_minutes=${2:?}; shift 2 ;;
    --dependency) dependency=${2:?}; shift 2 ;;
    --queue) queue=${2:?}; shift 2 ;;
    --account) account=${2:?}; shift 2 ;;
    --submit-arg) submit_args+=("${2:?}"); shift 2 ;;
    --mpi-arg) mpi_args+=("${2:?}"); shift 2 ;;
    --bin) bin=${2:?}; shift 2 ;;
    --submit) submit=1; shift ;;
    --dry-run) dry=1; shift ;;
    -h|--help) usage; exit 0 ;;
    *) die "unknown argument '$1' (see --help)" ;;
  esac
done
[[ -n "$case_file" ]] || die "--case is required (see --help)"
[[ "$flavour" == pro || "$flavour" == torque ]] || die "--flavour must be pro or torque"
[[ "$restart" == none || "$restart" == latest ]] || die "--restart must be none or latest"
for v in ranks nodes rpn margin; do
  [[ -z "${!v}" || "${!v}" =~ ^[1-9][0-9]*$ ]] || die "--${v/rpn/ranks-per-node} must be a positive integer"
done
if [[ -z "$out" ]]; then
  name=$(basename "$case_file"); out=${SANDSHOT_OUT:-out}/${name%.*}
fi
abspath() { if [[ "$1" == /* ]]; then echo "$1"; else echo "$PWD/$1"; fi; }
case_file=$(abspath "$case_file")
out=$(abspath "$out")
if [[ -z "$bin" ]]; then bin=${SANDSHOT_BIN:-${SANDSHOT_EXE:-$root/build/release/sandshot}}; fi
bin=$(abspath "$bin")
if [[ -z "$ranks" && -n "$nodes" && -n "$rpn" ]]; then ranks=$((nodes * rpn)); fi
if [[ -n "$ranks" && -n "$nodes" && -n "$rpn" ]] && ((ranks > nodes * rpn)); then
  die "--ranks $ranks is more than --nodes $nodes x --ranks-per-node $rpn"
fi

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
  job=(--case "$case_file" --out "$out" --bin "$bin" --restart "$restart" --margin "$margin")
  [[ -n "$ranks" ]] && job+=(--ranks "$ranks")
  [[ -n "$rpn" ]] && job+=(--ranks-per-node "$rpn")
  [[ -n "$walltime" ]] && job+=(--time "$walltime")
  [[ -n "$ckpt_minutes" ]] && job+=(--checkpoint-minutes "$ckpt_minutes")
  for a in "${mpi_args[@]}"; do job+=(--mpi-arg "$a"); done
  for s in "${sets[@]}"; do job+=(--set "$s"); done
  if [[ "$flavour" == pro ]]; then
    cmd+=(-- /bin/bash "$here/pbs_case.sh" "${job[@]}")
  else
    cmd+=(-F "$(printf '%q ' "${job[@]}" | sed 's/ $//')" "$here/pbs_case.sh")
  fi
  if ((dry)); then show "${cmd[@]}"; exit 0; fi
  command -v qsub >/dev/null || die "qsub not found (no PBS here?); try --dry-run"
  mkdir -p "$out"
  "${cmd[@]}"
  exit 0
fi

# ---- job mode: run the case now ----
if [[ -z "$ranks" ]]; then
  if [[ -n "${PBS_NODEFILE:-}" && -r "${PBS_NODEFILE:-}" ]]; then ranks=$(wc -l <"$PBS_NODEFILE"); else ranks=1; fi
fi
if [[ -e "$out/final.h5" || -e "$out/observables.json" ]]; then
  echo "pbs_case: $out is complete (final.h5 or observables.json exists): nothing to do" >&2
  exit 0
fi
restart_args=()
if [[ "$restart" == latest ]]; then
  if compgen -G "$out/checkpoints/ckpt-*.h5" >/dev/null; then
    restart_args=(--restart latest)
  elif ((dry)); then
    echo "pbs_case: note: no checkpoint in $out/checkpoints yet; a real job would start fresh" >&2
    restart_args=(--restart latest)
  else
    echo "pbs_case: warning: no checkpoint in $out/checkpoints: starting fresh" >&2
  fi
fi
run_sets=("${sets[@]}")
[[ -n "$ckpt_minutes" ]] && run_sets+=("output.checkpoint_wall_minutes=$ckpt_minutes")
set_args=()
for s in "${run_sets[@]}"; do set_args+=(--set "$s"); done
cmd=(mpirun -np "$ranks")
[[ -n "${PBS_NODEFILE:-}" ]] && cmd+=(--hostfile "$PBS_NODEFILE")
[[ -n "$rpn" ]] && cmd+=(--map-by "ppr:$rpn:node")
cmd+=("${mpi_args[@]}" "$bin" run "$case_file" --out "$out" "${set_args[@]}" "${restart_args[@]}")
if ((dry)); then show "${cmd[@]}"; exit 0; fi

[[ -x "$bin" ]] || die "no sandshot executable at $bin (set SANDSHOT_BIN or --bin)"
mkdir -p "$out"
{
  echo "=== sandshot job ${PBS_JOBID:-local} on $(hostname) at $(date -u +%Y-%m-%dT%H:%M:%SZ)"
  echo "case: $case_file"
  echo "overrides: ${run_sets[*]:-(none)}"
  echo "restart: ${restart_args[*]:-(fresh start)}"
  echo "version: $("$bin" --version 2>&1)"
  echo "command: $(show "${cmd[@]}")"
} | tee -a "$out/jobs.log"

"${cmd[@]}" &
pid=$!
# shellcheck disable=SC2317  # invoked by the traps
forward() {
  echo "pbs_case: got SIG$1: forwarding SIGUSR1 to mpirun (pid $pid) for a checkpoint" | tee -a "$out/jobs.log"
  kill -USR1 "$pid" 2>/dev/null || true
}
trap 'forward USR1' USR1
trap 'forward TERM' TERM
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
rc=0
while kill -0 "$pid" 2>/dev/null; do
  if wait "$pid"; then rc=0; else rc=$?; fi
done
trap - USR1 TERM
[[ -z "$timer" ]] || kill "$timer" 2>/dev/null || true
echo "=== sandshot job ${PBS_JOBID:-local}: exit status $rc at $(date -u +%Y-%m-%dT%H:%M:%SZ)" | tee -a "$out/jobs.log"
exit "$rc"
