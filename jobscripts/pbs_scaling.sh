#!/usr/bin/env bash
# Strong and weak scaling sweeps as a PBS job: runs bench/scaling.sh (the bench driver) inside one
# allocation large enough for the largest rank count.
#
#   jobscripts/pbs_scaling.sh --submit strong|weak|both --ranks "1 2 4 8" [options]   # sbatch it
#   jobscripts/pbs_scaling.sh strong|weak|both --ranks "1 2 4 8" [options]            # run it now
#
#PBS -N sandshot-scaling
#PBS -j oe
set -euo pipefail

usage() {
  cat <<'EOF_USAGE'
Usage: pbs_scaling.sh [--submit] strong|weak|both --ranks "1 2 4 ..." [options]

  strong|weak|both      which sweep(s); both = strong, then weak
  --ranks "LIST"        rank counts (required), passed to bench/scaling.sh --ranks
  --case bed|pour       benchmark case (passed on; default: the driver's)
  --out DIR             results folder (default: $SANDSHOT_OUT/scaling, SANDSHOT_OUT default out/);
                        each sweep writes DIR/strong or DIR/weak
  --nodes N, --ranks-per-node M, --time T, --queue Q, --account A, --submit-arg ARG
                        with --submit: the allocation (qsub -l select=N:ncpus=M:mpiprocs=M, M
                        defaulting to the largest rank count / N; -l walltime=T)
  --flavour pro|torque  PBS Pro / OpenPBS (default) or Torque (-l nodes=N:ppn=M, qsub -F)
  --bench-arg ARG       extra bench/scaling.sh argument, e.g. --bench-arg --steps --bench-arg 200 (repeatable)
  --src DIR             source tree holding bench/scaling.sh (default: this script's ..)
  --submit              qsub this script instead of running the sweep
  --dry-run             print the qsub / bench/scaling.sh commands instead of running them
  -h, --help            this text

The sandshot executable is taken from SANDSHOT_BIN / SANDSHOT_EXE by the driver (exported to the job).
EOF_USAGE
}
# lib.sh (the shared option parsing) lies beside this script. A batch system that runs a copy of the
# script from its spool folder (Torque) leaves the job to find lib.sh through SANDSHOT_JOBSCRIPTS,
# which --submit exports (qsub -V).
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
if [[ ! -f "$here/lib.sh" ]]; then
  here=${SANDSHOT_JOBSCRIPTS:-}
  [[ -f "$here/lib.sh" ]] || { echo "pbs_scaling: no lib.sh beside the script; set SANDSHOT_JOBSCRIPTS to the jobscripts/ folder" >&2; exit 2; }
fi
prog=pbs_scaling
# shellcheck source=jobscripts/lib.sh
source "$here/lib.sh"
queue="" flavour=pro
while (($#)); do
  case $1 in
    --queue) queue=${2:?}; shift 2 ;;
    --flavour) flavour=${2:?}; shift 2 ;;
    -h|--help) usage; exit 0 ;;
    *) scaling_option "$@"; ((nshift)) || die "unknown argument '$1' (see --help)"; shift "$nshift" ;;
  esac
done
scaling_resolve
[[ "$flavour" == pro || "$flavour" == torque ]] || die "--flavour must be pro or torque"

if ((submit)); then
  n=${nodes:-1}
  m=${rpn:-$(( (max + n - 1) / n ))}
  cmd=(qsub -N sandshot-scaling -j oe -o "$out/pbs-scaling-$(date +%Y%m%d-%H%M%S)-$$.out" -V)
  if [[ "$flavour" == pro ]]; then cmd+=(-l "select=$n:ncpus=$m:mpiprocs=$m"); else cmd+=(-l "nodes=$n:ppn=$m"); fi
  [[ -n "$walltime" ]] && cmd+=(-l "walltime=$walltime")
  [[ -n "$queue" ]] && cmd+=(-q "$queue")
  [[ -n "$account" ]] && cmd+=(-A "$account")
  cmd+=("${submit_args[@]}")
  scaling_job_args
  if [[ "$flavour" == pro ]]; then
    cmd+=(-- /bin/bash "$here/pbs_scaling.sh" "${job_args[@]}")
  else
    cmd+=(-F "$(printf '%q ' "${job_args[@]}" | sed 's/ $//')" "$here/pbs_scaling.sh")
  fi
  if ((dry)); then show "${cmd[@]}"; exit 0; fi
  command -v qsub >/dev/null || die "qsub not found (no PBS here?); try --dry-run"
  mkdir -p "$out"
  export SANDSHOT_JOBSCRIPTS=$here
  "${cmd[@]}"
  exit 0
fi

scaling_run "${PBS_JOBID:-local}"
