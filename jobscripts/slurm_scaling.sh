#!/usr/bin/env bash
# Strong and weak scaling sweeps as a SLURM job: runs bench/scaling.sh (the bench driver) inside one
# allocation large enough for the largest rank count.
#
#   jobscripts/slurm_scaling.sh --submit strong|weak|both --ranks "1 2 4 8" [options]   # sbatch it
#   jobscripts/slurm_scaling.sh strong|weak|both --ranks "1 2 4 8" [options]            # run it now
#
#SBATCH --job-name=sandshot-scaling
set -euo pipefail

usage() {
  cat <<'EOF_USAGE'
Usage: slurm_scaling.sh [--submit] strong|weak|both --ranks "1 2 4 ..." [options]

  strong|weak|both      which sweep(s); both = strong, then weak
  --ranks "LIST"        rank counts (required), passed to bench/scaling.sh --ranks
  --case bed|pour       benchmark case (passed on; default: the driver's)
  --out DIR             results folder (default: $SANDSHOT_OUT/scaling, SANDSHOT_OUT default out/);
                        each sweep writes DIR/strong or DIR/weak
  --nodes N, --ranks-per-node M, --time T, --partition P, --account A, --submit-arg ARG
                        with --submit: the allocation (sbatch --ntasks = the largest rank count)
  --bench-arg ARG       extra bench/scaling.sh argument, e.g. --bench-arg --steps --bench-arg 200 (repeatable)
  --src DIR             source tree holding bench/scaling.sh (default: this script's ..)
  --submit              sbatch this script instead of running the sweep
  --dry-run             print the sbatch / bench/scaling.sh commands instead of running them
  -h, --help            this text

The sandshot executable is taken from SANDSHOT_BIN / SANDSHOT_EXE by the driver (exported to the job).
EOF_USAGE
}
# lib.sh (the shared option parsing) lies beside this script. SLURM runs a copy of the script from its
# spool folder: the job then finds lib.sh through SANDSHOT_JOBSCRIPTS (exported by --submit) or the
# job's command path.
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
if [[ ! -f "$here/lib.sh" ]]; then
  here=${SANDSHOT_JOBSCRIPTS:-$(scontrol show job "${SLURM_JOB_ID:-none}" 2>/dev/null | sed -n 's|^ *Command=\(/[^ ]*\)/[^/ ]*\( .*\)\{0,1\}$|\1|p')}
  [[ -f "$here/lib.sh" ]] || { echo "slurm_scaling: no lib.sh beside the script; set SANDSHOT_JOBSCRIPTS to the jobscripts/ folder" >&2; exit 2; }
fi
prog=slurm_scaling
# shellcheck source=jobscripts/lib.sh
source "$here/lib.sh"
partition=""
while (($#)); do
  case $1 in
    --partition) partition=${2:?}; shift 2 ;;
    -h|--help) usage; exit 0 ;;
    *) scaling_option "$@"; ((nshift)) || die "unknown argument '$1' (see --help)"; shift "$nshift" ;;
  esac
done
scaling_resolve

if ((submit)); then
  cmd=(sbatch --parsable --job-name=sandshot-scaling "--ntasks=$max" "--output=$out/slurm-%j.out")
  [[ -n "$nodes" ]] && cmd+=("--nodes=$nodes")
  [[ -n "$rpn" ]] && cmd+=("--ntasks-per-node=$rpn")
  [[ -n "$walltime" ]] && cmd+=("--time=$walltime")
  [[ -n "$partition" ]] && cmd+=("--partition=$partition")
  [[ -n "$account" ]] && cmd+=("--account=$account")
  scaling_job_args
  cmd+=("${submit_args[@]}" "$here/slurm_scaling.sh" "${job_args[@]}")
  if ((dry)); then show "${cmd[@]}"; exit 0; fi
  command -v sbatch >/dev/null || die "sbatch not found (no SLURM here?); try --dry-run"
  mkdir -p "$out"
  export SANDSHOT_JOBSCRIPTS=$here
  id=$("${cmd[@]}")
  echo "${id%%;*}"
  exit 0
fi

scaling_run "${SLURM_JOB_ID:-local}"
