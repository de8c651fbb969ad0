#!/usr/bin/env bash
# ParaView opens the snapshot series: write snapshots, then load snapshots.xdmf with Debian's pvpython
# (headless: the reader needs no display). Skipped (exit 77) where pvpython is not installed: ParaView
# is a large optional package, not in cmake/debian-packages.txt. Usage: test_paraview.sh SANDSHOT SOURCE_DIR WORK_DIR
set -eu
bin=$1 src=$2 work=$3
if ! command -v pvpython > /dev/null; then
  echo "SKIP: pvpython (Debian package paraview) is not installed; install it to run this test"
  exit 77
fi
rm -rf "$work" && mkdir -p "$work"
mpirun -np 2 --oversubscribe "$bin" run "$src/tests/checkpoint/ckpt_case.yaml" --out "$work/out" --quiet \
  --set time.steps=60 --set output.snapshot_every=20
n=$(/usr/bin/python3 -c "import h5py,sys; print(h5py.File(sys.argv[1])['particles/x'].shape[0])" "$work/out/snapshots/snap-60.h5")
timeout 300 pvpython "$src/tests/checkpoint/pv_load.py" "$work/out/snapshots.xdmf" "$n"
