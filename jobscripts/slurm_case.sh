#!/usr/bin/env bash
# Run one Sandshot case as a SLURM job; checkpoint and exit cleanly when the time limit nears.
#
#   jobscripts/slurm_case.sh --submit --case CASE --out DIR [options]   # sbatch this script (prints the job id)
#   sbatch jobscripts/slurm_case.sh --case CASE --out DIR [options]     # the same by hand
#   jobscripts/slurm_case.sh --case CASE --out DIR [options]            # run now (inside an allocation)
#
# Signals: the job is submitted with `--signal=B:USR1@MARGIN` (launcher mpirun, the default): SLURM sends
# SIGUSR1 to this batch shell MARGIN s before the limit, and the trap below forwards it to mpirun, which
# passes it to the ranks. With `--launcher srun` it is `--signal=USR1@MARGIN`: SLURM signals the srun tasks
# directly. Either way the trap also forwards a USR1 or TERM that reaches this shell as SIGUSR1 (under
# mpirun a SIGTERM would kill the ranks before they finish the checkpoint). Sandshot then finishes the
# step, writes a checkpoint and exits 0; continue with `--restart latest` (slurm_restart_chain.sh).
#
#SBATCH --job-name=sandshot
#SBATCH --signal=B:USR1@300
#SBATCH --ntasks=1
set -euo pipefail

usage() {
  cat <<'EOF'
Usage: slurm_case.sh [--submit] --case CASE.yaml --out DIR [options] [--set key=value ...]

Options:
  --case FILE           case file (required)
  --out DIR             output folder (default: $SANDSHOT_OUT/<case name>, SANDSHOT_OUT default out/)
  --ranks N             MPI ranks (default: SLURM_NTASKS in a job, else NODES*RANKS_PER_NODE, else 1)
  --nodes N             nodes (sbatch --nodes)
  --ranks-per-node M    ranks per node (sbatch --ntasks-per-node; mpirun --map-by ppr:M:node)
  --time T              time limit, e.g. 02:00:00 (sbatch --time)
  --margin S            seconds before the limit to send SIGUSR1 (default 300; must be shorter than --time)
  --launcher L          mpirun (default) or srun (Open MPI under srun needs SLURM's PMIx: add
                        --mpi-arg --mpi=pmix where the site's MpiDefault is none)
  --restart R           none (default): start fresh; latest: resume from the newest checkpoint in
                        DIR/checkpoints (starts fresh, with a warning, when there is none)
  --set key=value       case override passed to `sandshot run` (repeatable)
  --checkpoint-minutes M  add --set output.checkpoint_wall_minutes=M (safety net)
  --dependency ID       with --submit: sbatch --dependency=afterany:ID
  --partition P, --account A   with --submit: sbatch --partition / --account
  --submit-arg ARG      with --submit: extra sbatch argument (repeatable)
  --mpi-arg ARG         extra launcher argument (repeatable)
  --bin PATH            sandshot executable (default: $SANDSHOT_BIN, $SANDSHOT_EXE, build/release/sandshot)
  --submit              submit this script with sbatch instead of running it; prints the job id
  --dry-run             print the sbatch / mpirun / srun command instead of running it
  -h, --help            this text

A job exits at once (status 0) when DIR/final.h5 or DIR/observables.json exists: the run is complete.
EOF
}

# lib.sh (the shared option parsing) lies beside this script. SLURM runs a copy of the script from its
# spool folder: the job then finds lib.sh through SANDSHOT_JOBSCRIPTS (exported by --submit) or the
# job's command path.
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
if [[ ! -f "$here/lib.sh" ]]; then
  here=${SANDSHOT_JOBSCRIPTS:-$(scontrol show job "${SLURM_JOB_ID:-none}" 2>/dev/null | sed -n 's|^ *Command=\(/[^ ]*\)/[^/ ]*\( .*\)\{0,1\}$|\1|p')}
  [[ -f "$here/lib.sh" ]] || { echo "slurm_case: no lib.sh beside the script; set SANDSHOT_JOBSCRIPTS to the jobscripts/ folder" >&2; exit 2; }
fi
prog=slurm_case
# shellcheck source=jobscripts/lib.sh
source "$here/lib.sh"
launcher=mpirun partition=""
while (($#)); do
  case $1 in
    --launcher) launcher=${2:?}; shift 2 ;;
    --partition) partition=${2:?}; shift 2 ;;
    -h|--help) usage; exit 0 ;;
    *) case_option "$@"; ((nshift)) || die "unknown argument '$1' (see --help)"; shift "$nshift" ;;
  esac
done
case_resolve
[[ "$launcher" == mpirun || "$launcher" == srun ]] || die "--launcher must be mpirun or srun"
# A SLURM time limit in seconds: minutes, MM:SS, HH:MM:SS, D-HH, D-HH:MM or D-HH:MM:SS (sbatch --time);
# empty for UNLIMITED/INFINITE.
slurm_seconds() {
  local t=$1 days=0 h=0 m=0 s=0
  [[ "$t" == UNLIMITED || "$t" == INFINITE ]] && return 0
  if [[ "$t" =~ ^([0-9]+)-([0-9]+)(:([0-9]+))?(:([0-9]+))?$ ]]; then
    days=${BASH_REMATCH[1]} h=${BASH_REMATCH[2]} m=${BASH_REMATCH[4]:-0} s=${BASH_REMATCH[6]:-0}
  elif [[ "$t" =~ ^([0-9]+)$ ]]; then
    m=${BASH_REMATCH[1]}
  elif [[ "$t" =~ ^([0-9]+):([0-9]+)$ ]]; then
    m=${BASH_REMATCH[1]} s=${BASH_REMATCH[2]}
  elif [[ "$t" =~ ^([0-9]+):([0-9]+):([0-9]+)$ ]]; then
    h=${BASH_REMATCH[1]} m=${BASH_REMATCH[2]} s=${BASH_REMATCH[3]}
  else
    die "--time '$t' is not a SLURM time (minutes, MM:SS, HH:MM:SS, D-HH, D-HH:MM, D-HH:MM:SS)"
  fi
  echo $((((10#$days * 24 + 10#$h) * 60 + 10#$m) * 60 + 10#$s))
}
# SLURM sends the --signal as soon as less than MARGIN s are left: a margin not shorter than the limit
# would stop every job at its first scheduler check, before it has run.
if [[ -n "$walltime" ]]; then
  limit_s=$(slurm_seconds "$walltime")
  if [[ -n "$limit_s" ]] && ((margin >= limit_s)); then
    die "--margin $margin s is not shorter than --time $walltime ($limit_s s): SLURM would signal the job at once; give a smaller --margin"
  fi
fi
if ((submit)); then
  # Submit this script with sbatch; the job runs it again without --submit.
  [[ -f "$case_file" ]] || ((dry)) || die "no case file $case_file"
  sig="B:USR1@$margin"
  [[ "$launcher" == srun ]] && sig="USR1@$margin"
  cmd=(sbatch --parsable "--job-name=sandshot-$(basename "${case_file%.*}")" "--ntasks=${ranks:-1}" "--signal=$sig"
       "--output=$out/slurm-%j.out")
  [[ -n "$nodes" ]] && cmd+=("--nodes=$nodes")
  [[ -n "$rpn" ]] && cmd+=("--ntasks-per-node=$rpn")
  [[ -n "$walltime" ]] && cmd+=("--time=$walltime")
  [[ -n "$dependency" ]] && cmd+=("--dependency=afterany:$dependency")
  [[ -n "$partition" ]] && cmd+=("--partition=$partition")
  [[ -n "$account" ]] && cmd+=("--account=$account")
  case_job_args --launcher "$launcher"
  cmd+=("${submit_args[@]}" "$here/slurm_case.sh" "${job_args[@]}")
  if ((dry)); then show "${cmd[@]}"; exit 0; fi
  command -v sbatch >/dev/null || die "sbatch not found (no SLURM here?); try --dry-run"
  mkdir -p "$out"
  export SANDSHOT_JOBSCRIPTS=$here
  id=$("${cmd[@]}")
  echo "${id%%;*}"
  exit 0
fi

# ---- job mode: run the case now ----
ranks=${ranks:-${SLURM_NTASKS:-1}}
case_job_prepare
if [[ "$launcher" == srun ]]; then
  cmd=(srun "--ntasks=$ranks" --kill-on-bad-exit=1)
  [[ -n "$rpn" ]] && cmd+=("--ntasks-per-node=$rpn")
else
  cmd=(mpirun -np "$ranks")
  [[ -n "$rpn" ]] && cmd+=(--map-by "ppr:$rpn:node")
fi
cmd+=("${mpi_args[@]}" "$bin" run "$case_file" --out "$out" "${set_args[@]}" "${restart_args[@]}")
if ((dry)); then show "${cmd[@]}"; exit 0; fi

case_job_start "${SLURM_JOB_ID:-local}" "$launcher" "${cmd[@]}"
case_job_wait
case_job_end
exit "$rc"
