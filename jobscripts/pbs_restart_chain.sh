#!/usr/bin/env bash
# Submit a chain of N dependent PBS jobs that together run one Sandshot case to its end: job 1 starts
# fresh, jobs 2..N wait for the previous one (qsub -W depend=afterany:<id>) and resume with
# `--restart latest`. Each job is jobscripts/pbs_case.sh, which checkpoints on its SIGUSR1 timer before the wall
# limit and exits at once when DIR/final.h5 or DIR/observables.json exists (the case is complete), so
# surplus jobs cost only a few seconds.
set -euo pipefail

usage() {
  cat <<'EOF_USAGE'
Usage: pbs_restart_chain.sh --jobs N --case CASE.yaml --out DIR [--resume] [--after ID] [--dry-run]
                              [pbs_case.sh options: --nodes --ranks-per-node --ranks --time --margin
                               --flavour --set --checkpoint-minutes --queue --account --tag --submit-arg
                               --mpi-arg --bin]

  --jobs N      number of jobs in the chain (default 2); pick N >= expected run time / job time limit
  --resume      job 1 also resumes (--restart latest): continue a chain whose DIR has checkpoints
  --after ID    job 1 waits for the existing job ID (afterany)
  --dry-run     print the qsub commands instead of submitting (job ids shown as JOBID1, JOBID2, ...)
  -h, --help    this text

Prints one line per job: "job K: ID". Cancel the rest with qdel once the case is complete, if you like.
EOF_USAGE
}
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
prog=pbs_restart_chain
# shellcheck source=jobscripts/lib.sh
source "$here/lib.sh"
chain_parse "$@"

prev=$after
stamp=$(date +%Y%m%d-%H%M%S)
for ((k = 1; k <= jobs; k++)); do
  restart=latest
  ((k == 1 && !resume)) && restart=none
  args=(--submit --restart "$restart" --tag "chain$k-$stamp" "${pass[@]}")
  [[ -n "$prev" ]] && args+=(--dependency "$prev")
  if ((dry)); then
    "$here/pbs_case.sh" "${args[@]}" --dry-run
    prev=JOBID$k
  else
    prev=$("$here/pbs_case.sh" "${args[@]}")
    [[ -n "$prev" ]] || die "qsub returned no job id for job $k"
    echo "job $k: $prev"
  fi
done
