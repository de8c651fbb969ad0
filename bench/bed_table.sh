#!/bin/bash
# Settled cohesive 3-D beds of shared/peer-bench (32k and 256k spheres), the full model, one rank:
# particle-steps per second per core, bytes per particle (peak resident memory / N) and contacts
# per particle, as a small table. For timings beside LIGGGHTS and LAMMPS use shared/peer-bench's
# run_peers.sh with PEERS="lammps liggghts $(pwd)/bench/sandshot" (see bench/README.md).
#   bench/bed_table.sh [REPS]        (SANDSHOT_EXE, NP, STEPS_BED32K, STEPS_BED256K may be set)
set -euo pipefail
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
data=${PEER_DATA:-$here/../../shared/peer-bench/data}
reps=${1:-1}
np=${NP:-1}
printf '%-8s %8s %6s %3s %4s %10s %15s %10s %12s\n' case N steps np rep loop_s "p-steps/s/core" bytes/p contacts/p
for cs in bed32k bed256k; do
  steps=2000
  [ "$cs" = bed256k ] && steps=${STEPS_BED256K:-400}
  [ "$cs" = bed32k ] && steps=${STEPS_BED32K:-2000}
  for rep in $(seq 1 "$reps"); do
    log=$(mktemp)
    "$here/sandshot/run.sh" "$np" "$cs" "$data/$cs.data" 100 "$steps" "$log" > /dev/null
    read -r loop n < <(sed -n 's/^Loop time of \([0-9.e+-]*\) on [0-9]* procs for [0-9]* steps with \([0-9]*\) atoms/\1 \2/p' "$log")
    bpp=$(sed -n 's/.* = \([0-9]*\) bytes\/particle.*/\1/p' "$log")
    cpp=$(sed -n 's/.*contacts\/particle \([0-9.]*\).*/\1/p' "$log")
    rate=$(awk -v n="$n" -v s="$steps" -v t="$loop" -v p="$np" 'BEGIN{printf "%.4g", n*s/(t*p)}')
    printf '%-8s %8s %6s %3s %4s %10.3f %15s %10s %12s\n' "$cs" "$n" "$steps" "$np" "$rep" "$loop" "$rate" "$bpp" "$cpp"
    rm -f "$log"
  done
done
