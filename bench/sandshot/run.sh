#!/bin/bash
# Sandshot's adapter for shared/peer-bench/run_peers.sh (PEERS="lammps liggghts <this folder>"):
#   run.sh NP CASE DATAFILE NWARM NSTEPS LOGFILE
# Runs NWARM untimed + NSTEPS timed steps of CASE (bed32k | bed256k | pour50k) from DATAFILE on NP
# ranks and leaves in LOGFILE the "Loop time of ..." line and the LAMMPS-style phase breakdown.
set -euo pipefail
np=$1 cs=$2 data=$3 nwarm=$4 nsteps=$5 log=$6
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
exe=${SANDSHOT_EXE:-$here/../../build/release/sandshot}
[ -x "$exe" ] || { echo "run.sh: no sandshot executable at $exe (build the release preset or set SANDSHOT_EXE)" >&2; exit 2; }
case $cs in
  bed32k)  deck=bed.yaml;  box=(0.0594 0.1008 0.0594) ;;
  bed256k) deck=bed.yaml;  box=(0.2376 0.1008 0.1188) ;;
  pour50k) deck=pour.yaml; box=(0.0594 0.4479 0.0594) ;;
  *) echo "run.sh: unknown case $cs" >&2; exit 2 ;;
esac
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMP_NUM_THREADS=1
mpirun -np "$np" --bind-to core "$exe" run "$here/$deck" --quiet --out "$out" \
  --set "particles.0.file=$data" --set "domain.hi=[${box[0]},${box[1]},${box[2]}]" \
  --set "time.steps=$((nwarm + nsteps))" --set "output.timed_from_step=$nwarm"
cp "$out/log.txt" "$log"
