#!/bin/bash
# Checkpoint write and read bandwidth for tiled settled beds, beside the raw disk bandwidth (dd).
#   bench/checkpoint_bandwidth.sh [--sizes "1M 4M"] [--ranks "1 2"] [--out DIR]
# Sizes: 1M = bed32k tiled 4x1x8 (1,026,432 particles), 4M = 8x1x16 (4,105,728), 2M = 4x1x16 (2,052,864);
# tiled with bench/tools/tile_bed.py into DIR/data (kept; reused on the next call with the same DIR).
# Per size and rank count:
#   write: `sandshot run bench/sandshot/bed.yaml` for 2 steps with output.checkpoint_every=2, so exactly
#          one checkpoint (DIR/.../checkpoints/ckpt-2.h5) is written; the time is the log's line
#          "checkpoint: wrote FILE (B bytes) in S s" (src/engine/run.cpp), which covers
#          save_checkpoint: gather of the state, collective HDF5 write of ckpt-2.h5.tmp, close, re-open and
#          verify sizes and checksums, rename (so "write" includes one re-read of the file).
#   read:  `--restart FILE` with time.steps=3 (one more step); the time is "restart: read FILE (B bytes)
#          in S s" = io::read_checkpoint (open, read this rank's share, verify checksums) up to a barrier;
#          the log also gives the time to set up the simulation from it.
#   bandwidth = file bytes / seconds (MB/s = 1e6 B/s); bytes/particle = file bytes / N.
# The checkpoint is read right after it was written, so mostly from the page cache unless
# DROP_CACHES=1 (root: sync; echo 3 > /proc/sys/vm/drop_caches before each read run).
# Raw disk, same filesystem as DIR: dd if=/dev/zero of=DIR/dd.tmp bs=1M count=1024 with oflag=direct,
# and with conv=fdatasync; and a read back with iflag=direct.
# Env: SANDSHOT_EXE (default build/release/sandshot), PEER_DATA.
set -euo pipefail
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
exe=${SANDSHOT_EXE:-$here/../build/release/sandshot}
pdata=${PEER_DATA:-$here/../../shared/peer-bench/data}
sizes="1M 4M" ranks="1 2" out=/tmp/sandshot-ckpt-bw
while [ $# -gt 0 ]; do
  case $1 in
    --sizes) sizes=$2; shift 2 ;;
    --ranks) ranks=$2; shift 2 ;;
    --out) out=$2; shift 2 ;;
    *) echo "checkpoint_bandwidth.sh: unknown option $1" >&2; exit 2 ;;
  esac
done
[ -x "$exe" ] || { echo "checkpoint_bandwidth.sh: no sandshot executable at $exe (set SANDSHOT_EXE)" >&2; exit 2; }
mkdir -p "$out/data"
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMP_NUM_THREADS=1
ncpu=$(nproc)
deck=$here/sandshot/bed.yaml

dd_rate() {  # dd's summary "B bytes (...) copied, S s, ..." -> "S MB/s" (B / S / 1e6; dd rounds its own rate)
  tr '\r' '\n' | sed -n 's/^\([0-9]*\) bytes .* copied, \([0-9.e+-]*\) s,.*/\1 \2/p' | tail -1 | awk '{printf "%s %.1f\n", $2, $1 / $2 / 1e6}'
}
echo "# raw disk ($(df -h "$out" | awk 'NR == 2 {print $1 " " $6}')), dd 1 GiB:"
dd if=/dev/zero of="$out/dd.tmp" bs=1M count=1024 oflag=direct 2> "$out/dd1.txt"
read -r ddw1_s ddw1_mb < <(dd_rate < "$out/dd1.txt")
dd if=/dev/zero of="$out/dd.tmp" bs=1M count=1024 conv=fdatasync 2> "$out/dd2.txt"
read -r ddw2_s ddw2_mb < <(dd_rate < "$out/dd2.txt")
dd if="$out/dd.tmp" of=/dev/null bs=1M iflag=direct 2> "$out/dd3.txt"
read -r ddr_s ddr_mb < <(dd_rate < "$out/dd3.txt")
rm -f "$out/dd.tmp"
printf '#   write oflag=direct  %8s s  %8s MB/s\n#   write conv=fdatasync %7s s  %8s MB/s\n#   read  iflag=direct  %8s s  %8s MB/s\n' \
  "$ddw1_s" "$ddw1_mb" "$ddw2_s" "$ddw2_mb" "$ddr_s" "$ddr_mb"

csv=$out/checkpoint_bandwidth.csv
echo "size,N,ranks,file_bytes,bytes_per_particle,write_s,write_MBps,read_s,read_MBps,setup_s,dd_direct_MBps,dd_fdatasync_MBps,dd_read_direct_MBps" > "$csv"
for sz in $sizes; do
  case $sz in
    1M) nx=4 nz=8 ;;
    2M) nx=4 nz=16 ;;
    4M) nx=8 nz=16 ;;
    *) echo "checkpoint_bandwidth.sh: size $sz not one of 1M 2M 4M" >&2; exit 2 ;;
  esac
  file=$out/data/bed-$nx-1-$nz.data
  if [ ! -f "$file" ] || [ ! -f "$file.hi" ]; then
    /usr/bin/python3 "$here/tools/tile_bed.py" "$pdata/bed32k.data" "$file" --nx $nx --nz $nz > "$file.hi"
  fi
  hi=$(cat "$file.hi")
  for p in $ranks; do
    mpiopt=(--bind-to core)
    [ "$p" -gt "$ncpu" ] && mpiopt=(--oversubscribe --bind-to none)
    run=$out/run-$sz-np$p
    rm -rf "$run"
    common=(--set "particles.0.file=$file" --set "domain.hi=$hi" --set output.timed_from_step=0)
    mpirun -np "$p" "${mpiopt[@]}" "$exe" run "$deck" --quiet --out "$run" "${common[@]}" \
      --set time.steps=2 --set output.checkpoint_every=2 > "$run.write.stdout" 2>&1 \
      || { echo "write run failed: $run.write.stdout" >&2; tail -5 "$run.write.stdout" >&2; exit 1; }
    cp "$run/log.txt" "$run/log-write.txt"
    read -r ck bytes ws < <(sed -n 's/^checkpoint: wrote \(.*\) (\([0-9]*\) bytes) in \([0-9.e+-]*\) s.*/\1 \2 \3/p' "$run/log-write.txt" | tail -1)
    [ "${DROP_CACHES:-0}" = 1 ] && { sync; echo 3 > /proc/sys/vm/drop_caches; }
    mpirun -np "$p" "${mpiopt[@]}" "$exe" run "$deck" --quiet --out "$run" "${common[@]}" \
      --set time.steps=3 --set output.checkpoint_every=0 --restart "$ck" > "$run.read.stdout" 2>&1 \
      || { echo "read run failed: $run.read.stdout" >&2; tail -5 "$run.read.stdout" >&2; exit 1; }
    read -r rs ss < <(sed -n 's/^restart: read .* in \([0-9.e+-]*\) s; simulation set up from it in \([0-9.e+-]*\) s.*/\1 \2/p' "$run/log.txt" | tail -1)
    n=$(sed -n 's/^Loop time of .* with \([0-9]*\) atoms.*/\1/p' "$run/log.txt" | tail -1)
    awk -v sz="$sz" -v n="$n" -v p="$p" -v b="$bytes" -v ws="$ws" -v rs="$rs" -v ss="$ss" -v d1="$ddw1_mb" -v d2="$ddw2_mb" -v d3="$ddr_mb" \
      'BEGIN { printf "%s,%d,%d,%d,%.1f,%.3f,%.1f,%.3f,%.1f,%.3f,%s,%s,%s\n", sz, n, p, b, b / n, ws, b / ws / 1e6, rs, b / rs / 1e6, ss, d1, d2, d3 }' >> "$csv"
    rm -rf "$run/checkpoints"   # GBs each
  done
done
column -s, -t "$csv"
echo "# csv: $csv"
