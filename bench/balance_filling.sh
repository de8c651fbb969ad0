#!/usr/bin/env bash
# Load balance on a filling case: the DISAMATIC chamber fills from the bottom while the jet enters at the
# top, so a static split leaves ranks idle. Runs the case on P ranks with rebalancing on (METIS, the
# default) and off (balance.method=none), interleaved, REPS times each, and prints per run the loop time,
# throughput and the mean/max imbalance (max/mean of the ranks' compute time, the thermo column).
#
#   bench/balance_filling.sh [--case cases/disamatic/chamber_2d_fast_2.0bar.yaml] [--end 0.3] [--ranks 2]
#                            [--reps 2] [--out DIR]
set -euo pipefail
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
root=$(cd "$here/.." && pwd)
case_file=$root/cases/disamatic/chamber_2d_fast_2.0bar.yaml end=0.3 ranks=2 reps=2 out=""
while (($#)); do
  case $1 in
    --case) case_file=$2; shift 2 ;;
    --end) end=$2; shift 2 ;;
    --ranks) ranks=$2; shift 2 ;;
    --reps) reps=$2; shift 2 ;;
    --out) out=$2; shift 2 ;;
    -h|--help) sed -n '2,9p' "$0"; exit 0 ;;
    *) echo "balance_filling: unknown argument $1" >&2; exit 2 ;;
  esac
done
exe=${SANDSHOT_EXE:-$root/build/release/sandshot}
out=${out:-/tmp/sandshot-balance-$$}
mkdir -p "$out"
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMP_NUM_THREADS=1
over=()
((ranks > $(nproc))) && over=(--oversubscribe)
csv=$out/balance.csv
echo "method,rep,ranks,steps,loop_s,particle_steps_per_s,mean_imbalance,max_imbalance,final_particles,rebalances" > "$csv"
for rep in $(seq 1 "$reps"); do
  for method in metis none; do
    dir=$out/$method-$rep
    rm -rf "$dir"
    mpirun -np "$ranks" "${over[@]}" --bind-to core "$exe" run "$case_file" --out "$dir" --quiet \
      --set time.end="$end" --set balance.method="$method" --set output.thermo_every=2000 --set stop={} > /dev/null
    /usr/bin/python3 - "$dir/log.txt" "$method" "$rep" "$ranks" >> "$csv" <<'PY'
import re, sys
log, method, rep, ranks = sys.argv[1:]
text = open(log).read()
m = re.search(r"Loop time of ([0-9.eE+-]+) on \d+ procs for (\d+) steps with (\d+)", text)
loop, steps, n = float(m.group(1)), int(m.group(2)), int(m.group(3))
imb, psteps = [], 0.0
rows = [l.split() for l in text.splitlines() if re.match(r"^\s+\d+\s+[0-9.eE+-]+\s+\d+\s", l)]
prev_step = None
for r in rows:
    step, parts, i = int(r[0]), int(r[2]), float(r[5])
    if prev_step is not None:
        imb.append(i)
        psteps += parts * (step - prev_step)
    prev_step = step
mr = re.search(r"load rebalances (\d+)", text)
reb = int(mr.group(1)) if mr else -1
print(f"{method},{rep},{ranks},{steps},{loop:.3f},{psteps / loop:.4g},{sum(imb) / max(1, len(imb)):.3f},{max(imb or [1]):.3f},{n},{reb}")
PY
    tail -1 "$csv"
  done
done
echo "balance_filling: $csv"
