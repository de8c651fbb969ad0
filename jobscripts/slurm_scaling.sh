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
die() { echo "slurm_scaling: $*" >&2; exit 2; }
show() { printf '%q ' "$@" | sed 's/ $//'; echo; }

here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
src=$(cd "$here/.." && pwd)
mode="" ranks="" case_name="" out="" nodes="" rpn="" walltime="" partition="" account="" submit=0 dry=0
submit_args=() bench_args=()
while (($#)); do
  case $1 in
    strong|weak|both) mode=$1; shift ;;
    --ranks) ranks=${2:?--ranks needs a list}; shift 2 ;;
    --case) case_name=${2:?}; shift 2 ;;
    --out) out=${2:?}; shift 2 ;;
    --nodes) nodes=${2:?}; shift 2 ;;
    --ranks-per-node) rpn=${2:?}; shift 2 ;;
    --time) walltime=${2:?}; shift 2 ;;
    --partition) partition=${2:?}; shift 2 ;;
    --account) account=${2:?}; shift 2 ;;
    --submit-arg) submit_args+=("${2:?}"); shift 2 ;;
    --bench-arg) bench_args+=("${2:?}"); shift 2 ;;
    --src) src=${2:?}; shift 2 ;;
    --submit) submit=1; shift ;;
    --dry-run) dry=1; shift ;;
    -h|--help) usage; exit 0 ;;
    *) die "unknown argument '$1' (see --help)" ;;
  esac
done
[[ -n "$mode" ]] || die "give strong, weak or both (see --help)"
[[ -n "$ranks" ]] || die "--ranks is required (see --help)"
max=0
for r in $ranks; do
  [[ "$r" =~ ^[1-9][0-9]*$ ]] || die "--ranks: '$r' is not a positive integer"
  ((r > max)) && max=$r
done
[[ "$case_name" == "" || "$case_name" == bed || "$case_name" == pour ]] || die "--case must be bed or pour"
out=${out:-${SANDSHOT_OUT:-out}/scaling}
[[ "$out" == /* ]] || out=$PWD/$out

if ((submit)); then
  cmd=(sbatch --parsable --job-name=sandshot-scaling "--ntasks=$max" "--output=$out/slurm-%j.out")
  [[ -n "$nodes" ]] && cmd+=("--nodes=$nodes")
  [[ -n "$rpn" ]] && cmd+=("--ntasks-per-node=$rpn")
  [[ -n "$walltime" ]] && cmd+=("--time=$walltime")
  [[ -n "$partition" ]] && cmd+=("--partition=$partition")
  [[ -n "$account" ]] && cmd+=("--account=$account")
  cmd+=("${submit_args[@]}" "$here/slurm_scaling.sh" "$mode" --ranks "$ranks" --out "$out" --src "$src")
  [[ -n "$case_name" ]] && cmd+=(--case "$case_name")
  for a in "${bench_args[@]}"; do cmd+=(--bench-arg "$a"); done
  if ((dry)); then show "${cmd[@]}"; exit 0; fi
  command -v sbatch >/dev/null || die "sbatch not found (no SLURM here?); try --dry-run"
  mkdir -p "$out"
  id=$("${cmd[@]}")
  echo "${id%%;*}"
  exit 0
fi

modes=("$mode")
[[ "$mode" == both ]] && modes=(strong weak)
driver=$src/bench/scaling.sh
# bench/scaling.sh reads SANDSHOT_EXE; the job scripts' convention is SANDSHOT_BIN.
if [[ -z "${SANDSHOT_EXE:-}" && -n "${SANDSHOT_BIN:-}" ]]; then export SANDSHOT_EXE=$SANDSHOT_BIN; fi
for m in "${modes[@]}"; do
  cmd=(bash "$driver" "$m" --ranks "$ranks" --out "$out/$m")
  [[ -n "$case_name" ]] && cmd+=(--case "$case_name")
  cmd+=("${bench_args[@]}")
  if ((dry)); then show "${cmd[@]}"; continue; fi
  [[ -f "$driver" ]] || die "no bench driver at $driver"
  mkdir -p "$out"
  echo "=== scaling $m, ranks $ranks, job ${SLURM_JOB_ID:-local}, $(date -u +%Y-%m-%dT%H:%M:%SZ)" | tee -a "$out/jobs.log"
  "${cmd[@]}"
done
