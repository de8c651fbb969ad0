#!/bin/bash
# The SIMD pair kernel against the scalar law on the peer benchmark's states: bed32k and pour50k run for
# STEPS steps (default 2000) with pair_kernel simd and scalar, then the final states are compared particle
# by particle (by id): max |dx| / R, max |dv|, max |domega| and the number of particles whose position,
# velocity or spin differ in any bit. With --baseline EXE it compares instead the binary with EXE (both with
# the SIMD kernel, or both with the kernel --kernel names): a change that should leave every trajectory as it
# was, checked bit for bit.
#   bench/kernel_agreement.sh [--steps N] [--ranks P] [--out DIR] [--baseline EXE [--kernel simd|scalar]]
#   (SANDSHOT_EXE overrides the binary)
set -euo pipefail
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
exe=${SANDSHOT_EXE:-$here/../build/release/sandshot}
steps=2000 ranks=1 out='' baseline='' baseline_kernel=simd
while [ $# -gt 0 ]; do
  case $1 in
    --steps) steps=$2; shift 2 ;;
    --ranks) ranks=$2; shift 2 ;;
    --out) out=$2; shift 2 ;;
    --baseline) baseline=$2; shift 2 ;;
    --kernel) baseline_kernel=$2; shift 2 ;;
    *) echo "kernel_agreement.sh: unknown argument $1" >&2; exit 2 ;;
  esac
done
[ -x "$exe" ] || { echo "kernel_agreement.sh: no sandshot executable at $exe" >&2; exit 2; }
[ -z "$baseline" ] || [ -x "$baseline" ] || { echo "kernel_agreement.sh: no baseline executable at $baseline" >&2; exit 2; }
out=${out:-$(mktemp -d)}
data=$(cd "$here/../../shared/peer-bench/data" && pwd)
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMP_NUM_THREADS=1
for cs in bed32k pour50k; do
  case $cs in
    bed32k) deck=bed.yaml; box="[0.0594,0.1008,0.0594]" ;;
    pour50k) deck=pour.yaml; box="[0.0594,0.4479,0.0594]" ;;
  esac
  for k in simd scalar; do
    run_exe=$exe kernel=$k
    [ -n "$baseline" ] && kernel=$baseline_kernel && [ "$k" = scalar ] && run_exe=$baseline
    mpirun -np "$ranks" --oversubscribe "$run_exe" run "$here/sandshot/$deck" --quiet --out "$out/$cs-$k" \
      --set "particles.0.file=$data/$cs.data" --set "domain.hi=$box" --set "time.steps=$steps" \
      --set output.timed_from_step=0 --set output.final_state=true --set "pair_kernel=$kernel"
  done
  /usr/bin/python3 - "$cs" "$out/$cs-simd/final.h5" "$out/$cs-scalar/final.h5" "$(grep -o 'neighbour rebuilds *[0-9]*' "$out/$cs-simd/log.txt" || true)" <<'PY'
import sys
import h5py
import numpy as np
name, a_path, b_path, rebuilds = sys.argv[1:5]
def load(path):
    with h5py.File(path, "r") as f:
        g = f["particles"]
        # The global id is `gid`; a --baseline built before format version 3 calls it `id`.
        ids = g["gid" if "gid" in g else "id"][...]
        order = np.argsort(ids)
        return dict({k: g[k][...][order] for k in ("x", "v", "omega", "radius")}, gid=ids[order])
a, b = load(a_path), load(b_path)
assert np.array_equal(a["gid"], b["gid"]), "different particles"
dx = np.linalg.norm(a["x"] - b["x"], axis=1) / a["radius"]
dv = np.linalg.norm(a["v"] - b["v"], axis=1)
dw = np.linalg.norm(a["omega"] - b["omega"], axis=1)
differ = np.any(np.concatenate([(a[k].view(np.uint64) != b[k].view(np.uint64)) for k in ("x", "v", "omega")], axis=1), axis=1).sum()
print(f"{name}: {len(dx)} particles, {rebuilds}; max|dx|/R = {dx.max():.3e}, max|dv| = {dv.max():.3e} m/s, "
      f"max|domega| = {dw.max():.3e} rad/s, particles differing in any bit: {differ}")
PY
done
