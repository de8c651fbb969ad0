#!/usr/bin/env bash
# ctest `jobscripts_restart_chain` (label checkpoint): jobscripts/local_restart_chain.sh with 3 short
# segments at 1 and 2 ranks must PASS (the chained final.h5 bitwise equal to the uninterrupted one).
# Usage: test_restart_chain.sh SANDSHOT SOURCE_DIR [WORK_DIR]
set -euo pipefail
bin=${1:?usage: test_restart_chain.sh SANDSHOT SOURCE_DIR [WORK_DIR]}
src=${2:?usage: test_restart_chain.sh SANDSHOT SOURCE_DIR [WORK_DIR]}
work=${3:-$(mktemp -d)}
status=0
for np in 1 2; do
  log=$work/np$np.log
  mkdir -p "$work"
  if bash "$src/jobscripts/local_restart_chain.sh" --bin "$bin" --ranks "$np" --segments 3 --steps 150 \
       --work "$work/np$np" >"$log" 2>&1 && grep -q "^PASS" "$log"; then
    echo "np $np: $(grep "^PASS" "$log")"
  else
    echo "np $np: FAIL"; cat "$log"; status=1
  fi
done
exit "$status"
