#!/usr/bin/env bash
# The restart chain of slurm_restart_chain.sh / pbs_restart_chain.sh, on this machine with short
# segments: runs a small case once uninterrupted (WORK/ref) and once as K segments (WORK/chain), each
# segment a separate `sandshot run ... --restart latest` (the first starts fresh) with time.steps raised
# by S and output.checkpoint_every=S, so each segment ends with a checkpoint. Then it compares the two
# final.h5 files particle by particle (matched by gid) and prints PASS when every field is bitwise equal,
# else FAIL, with the max difference. A checkpoint holds the decomposition and the positions of the last
# neighbour rebuild, so a same-rank-count restart must be bit for bit identical (README.md, "Restarts").
set -euo pipefail

usage() {
  cat <<'EOF_USAGE'
Usage: local_restart_chain.sh [options] [--set key=value ...]

  --case FILE           a case with time.steps (default: tests/checkpoint/ckpt_case.yaml)
  --ranks N             MPI ranks for both runs (default 1)
  --segments K          number of segments of the chained run (default 3)
  --steps S             steps per segment (default 200); both runs go to K*S steps
  --work DIR            work folder (default: $SANDSHOT_OUT/local_restart_chain, SANDSHOT_OUT default
                        out/); DIR/ref and DIR/chain are deleted and rewritten
  --bin PATH            sandshot executable (default: $SANDSHOT_BIN, $SANDSHOT_EXE, build/release/sandshot)
  --set key=value       extra case override for both runs (repeatable)
  --dry-run             print the mpirun commands instead of running them
  -h, --help            this text

Both runs use output.checkpoint_every=S and output.final_state=true, so they differ only in the
restarts. Needs Debian's /usr/bin/python3 with h5py and numpy for the comparison. Exit status 0 on PASS.
EOF_USAGE
}
die() { echo "local_restart_chain: $*" >&2; exit 2; }
show() { printf '%q ' "$@" | sed 's/ $//'; echo; }

here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
root=$(cd "$here/.." && pwd)
case_file=$root/tests/checkpoint/ckpt_case.yaml ranks=1 segments=3 steps=200 work="" bin="" dry=0
sets=()
while (($#)); do
  case $1 in
    --case) case_file=${2:?}; shift 2 ;;
    --ranks) ranks=${2:?}; shift 2 ;;
    --segments) segments=${2:?}; shift 2 ;;
    --steps) steps=${2:?}; shift 2 ;;
    --work) work=${2:?}; shift 2 ;;
    --bin) bin=${2:?}; shift 2 ;;
    --set) sets+=("${2:?--set needs key=value}"); shift 2 ;;
    --dry-run) dry=1; shift ;;
    -h|--help) usage; exit 0 ;;
    *) die "unknown argument '$1' (see --help)" ;;
  esac
done
for v in ranks segments steps; do [[ "${!v}" =~ ^[1-9][0-9]*$ ]] || die "--$v must be a positive integer"; done
work=${work:-${SANDSHOT_OUT:-out}/local_restart_chain}
[[ "$work" == /* ]] || work=$PWD/$work
bin=${bin:-${SANDSHOT_BIN:-${SANDSHOT_EXE:-$root/build/release/sandshot}}}
[[ -f "$case_file" ]] || die "no case file $case_file"
((dry)) || [[ -x "$bin" ]] || die "no sandshot executable at $bin (set SANDSHOT_BIN or --bin)"

launch=(mpirun -np "$ranks")
ncpu=$(nproc 2>/dev/null || echo 1)
((ranks > ncpu)) && launch+=(--oversubscribe)
common=(--quiet --set "output.checkpoint_every=$steps" --set output.final_state=true)
for s in "${sets[@]}"; do common+=(--set "$s"); done
total=$((segments * steps))

run() {
  if ((dry)); then show "$@"; return 0; fi
  echo "+ $(show "$@")" >&2
  "$@"
}

((dry)) || { rm -rf "$work/ref" "$work/chain"; mkdir -p "$work"; }
((dry)) || echo "local_restart_chain: $(basename "$case_file"), $ranks rank(s), $segments x $steps steps, $("$bin" --version)"
run "${launch[@]}" "$bin" run "$case_file" --out "$work/ref" "${common[@]}" --set "time.steps=$total"
for ((k = 1; k <= segments; k++)); do
  restart=()
  ((k > 1)) && restart=(--restart latest)
  run "${launch[@]}" "$bin" run "$case_file" --out "$work/chain" "${common[@]}" --set "time.steps=$((k * steps))" \
    "${restart[@]}"
  if ((!dry && k > 1)) && ! grep -q "restarted from .* at step $(((k - 1) * steps))" "$work/chain/log.txt"; then
    echo "FAIL: segment $k did not restart from the checkpoint at step $(((k - 1) * steps)) (see $work/chain/log.txt)"
    exit 1
  fi
done
((dry)) && exit 0

py=/usr/bin/python3
[[ -x "$py" ]] || py=python3
"$py" "$here/../cases/tools/compare_final.py" "$work/ref/final.h5" "$work/chain/final.h5"
