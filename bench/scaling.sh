#!/bin/bash
# Strong and weak scaling of sandshot on the peer-benchmark states (shared/peer-bench/data).
#   bench/scaling.sh strong|weak [--ranks "1 2"] [--case bed|pour] [--steps N] [--warm W] [--out DIR]
#                    [--data FILE --hi "[x,y,z]"]   (strong only: another state, e.g. a tiled bed)
# strong: fixed N -- bed256k (bed) or pour50k (pour), or --data/--hi.
# weak:   fixed N per rank -- bed32k tiled P x 1 x 1 along x (bed; the split axis of P ranks) or
#         pour50k tiled 1 x 1 x P along z (pour: walls at x = 0, Lx stay), with bench/tools/tile_bed.py.
# Each run is a fresh `mpirun -np P sandshot run bench/sandshot/{bed,pour}.yaml` with W untimed + N
# timed steps (as bench/sandshot/run.sh). Prints a table and writes DIR/scaling-<mode>-<case>.csv:
#   ranks, N, steps, loop_s (log's "Loop time", timed steps only), psteps_per_s = N*steps/loop_s,
#   psteps_per_s_core = that / ranks, efficiency = psteps_per_s_core / (that of the 1-rank row, else
#   the first row) -- for strong and weak scaling alike, pair/neigh/comm/modify/other = shares of the
#   summed phase times ("%total" of the log's Section table; phase times cover all W+N steps),
#   imbalance = (max-avg)/max of Pair+Modify, computed from the per-phase max and avg columns
#   ((maxPair+maxModify - avgPair-avgModify)/(maxPair+maxModify); exact when one rank is the slowest
#   in both), bytes_per_particle (log's memory line: peak RSS of all ranks / N), contacts_per_particle,
#   wall_s (whole mpirun incl. reading the data file), load1 (1-min load average before the run: other
#   users of a shared machine show up here).
# Env: SANDSHOT_EXE (default build/release/sandshot), PEER_DATA (default shared/peer-bench/data).
set -euo pipefail
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
exe=${SANDSHOT_EXE:-$here/../build/release/sandshot}
pdata=${PEER_DATA:-$here/../../shared/peer-bench/data}
mode=${1:-}; shift || true
[ "$mode" = strong ] || [ "$mode" = weak ] || { sed -n '2,4p' "$0" >&2; exit 2; }
ranks="1 2" cs=bed steps=400 warm=100 out="" data="" hi=""
while [ $# -gt 0 ]; do
  case $1 in
    --ranks) ranks=$2; shift 2 ;;
    --case) cs=$2; shift 2 ;;
    --steps) steps=$2; shift 2 ;;
    --warm) warm=$2; shift 2 ;;
    --out) out=$2; shift 2 ;;
    --data) data=$2; shift 2 ;;
    --hi) hi=$2; shift 2 ;;
    *) echo "scaling.sh: unknown option $1" >&2; exit 2 ;;
  esac
done
[ -x "$exe" ] || { echo "scaling.sh: no sandshot executable at $exe (set SANDSHOT_EXE)" >&2; exit 2; }
out=${out:-/tmp/sandshot-scaling-$mode-$cs-$(date +%Y%m%d-%H%M%S)}
mkdir -p "$out/data"
case $cs in
  bed)  deck=$here/sandshot/bed.yaml;  base=$pdata/bed32k.data; big=$pdata/bed256k.data; bighi="[0.2376,0.1008,0.1188]" ;;
  pour) deck=$here/sandshot/pour.yaml; base=$pdata/pour50k.data; big=$pdata/pour50k.data; bighi="[0.0594,0.4479,0.0594]" ;;
  *) echo "scaling.sh: unknown case $cs" >&2; exit 2 ;;
esac
if [ -n "$data" ]; then big=$data; bighi=${hi:?--data needs --hi}; fi
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMP_NUM_THREADS=1
ncpu=$(nproc)
csv=$out/scaling-$mode-$cs.csv
echo "ranks,N,steps,loop_s,psteps_per_s,psteps_per_s_core,efficiency,pair,neigh,comm,modify,other,imbalance,bytes_per_particle,contacts_per_particle,wall_s,load1" > "$csv"
for p in $ranks; do
  if [ "$mode" = strong ]; then
    file=$big boxhi=$bighi
  else
    if [ "$cs" = bed ]; then nx=$p nz=1; else nx=1 nz=$p; fi
    file=$out/data/$cs-weak-$p.data
    if [ "$p" = 1 ]; then file=$base; boxhi=$(/usr/bin/python3 "$here/tools/tile_bed.py" "$base" /dev/null 2>/dev/null)
    elif [ -f "$file" ] && [ -f "$file.hi" ]; then boxhi=$(cat "$file.hi")
    else boxhi=$(/usr/bin/python3 "$here/tools/tile_bed.py" "$base" "$file" --nx "$nx" --nz "$nz"); echo "$boxhi" > "$file.hi"; fi
  fi
  mpiopt=(--bind-to core)
  [ "$p" -gt "$ncpu" ] && mpiopt=(--oversubscribe --bind-to none)
  run=$out/run-$mode-$cs-np$p
  rm -rf "$run"
  # pour: the right wall sits at x = Lx of the box.
  extra=()
  [ "$cs" = pour ] && extra=(--set "walls.2.point=[$(echo "$boxhi" | tr -d '[]' | cut -d, -f1),0,0]")
  load1=$(cut -d' ' -f1 /proc/loadavg)
  t0=$(date +%s.%N)
  mpirun -np "$p" "${mpiopt[@]}" "$exe" run "$deck" --quiet --out "$run" \
    --set "particles.0.file=$file" --set "domain.hi=$boxhi" "${extra[@]}" \
    --set "time.steps=$((warm + steps))" --set "output.timed_from_step=$warm" > "$run.stdout" 2>&1 \
    || { echo "scaling.sh: run failed, see $run.stdout" >&2; tail -5 "$run.stdout" >&2; exit 1; }
  t1=$(date +%s.%N)
  awk -v p="$p" -v load1="$load1" -v wall="$(echo "$t1 - $t0" | bc)" -F'|' '
    /^Loop time of/ { split($0, w, " "); loop = w[4]; nst = w[9]; n = w[12] }
    /^(Pair|Neigh|Comm|Modify|Other) *\|/ { k = $1; gsub(/ /, "", k); mn[k] = $2; av[k] = $3; mx[k] = $4; tot += $3 }
    /^memory:/ { match($0, /= [0-9]+ bytes/); bpp = substr($0, RSTART + 2, RLENGTH - 8);
                 match($0, /contacts\/particle [0-9.]+/); cpp = substr($0, RSTART + 18, RLENGTH - 18) }
    END { if (loop == "") exit 1
          rate = n * nst / loop; pm = mx["Pair"] + mx["Modify"]; pa = av["Pair"] + av["Modify"]
          imb = 0; if (pm > 0) imb = (pm - pa) / pm
          printf "%d,%d,%d,%.6g,%.6g,%.6g,,%.4f,%.4f,%.4f,%.4f,%.4f,%.4f,%s,%s,%.2f,%s\n", p, n, nst, loop, rate, rate / p,
                 av["Pair"] / tot, av["Neigh"] / tot, av["Comm"] / tot, av["Modify"] / tot, av["Other"] / tot,
                 imb, bpp, cpp, wall, load1 }' "$run/log.txt" >> "$csv" \
    || { echo "scaling.sh: no Loop time line in $run/log.txt" >&2; exit 1; }
done
# Efficiency against the 1-rank row (else the first row).
awk -F, -v OFS=, 'NR == FNR { if (FNR > 1 && (base == "" || $1 == 1) && !got) { base = $6; if ($1 == 1) got = 1 } next }
  FNR == 1 { print; next } { $7 = sprintf("%.4f", $6 / base); print }' "$csv" "$csv" > "$csv.tmp" && mv "$csv.tmp" "$csv"
if [ "$mode" = weak ]; then what="per rank: $(basename "$base")"; else what=$(basename "$big"); fi
echo "# sandshot $mode scaling, case $cs ($what), $warm+$steps steps, $(hostname), $(date -u +%FT%TZ)"
column -s, -t "$csv"
echo "# csv: $csv"
