#!/usr/bin/env bash
# Snapshots: run with output.snapshot_every, then check snapshots.xdmf against the .h5 files
# (xml.etree + h5py, Debian's /usr/bin/python3). Usage: test_xdmf.sh SANDSHOT SOURCE_DIR WORK_DIR
set -eu
bin=$1 src=$2 work=$3
rm -rf "$work" && mkdir -p "$work"
mpirun -np 2 --oversubscribe "$bin" run "$src/tests/checkpoint/ckpt_case.yaml" --out "$work/out" --quiet \
  --set time.steps=60 --set output.snapshot_every=20
/usr/bin/python3 "$src/tests/checkpoint/check_xdmf.py" "$work/out" 4
