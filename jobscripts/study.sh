#!/usr/bin/env bash
# Submit a parameter study of the paper's cases as one cluster job per point (cases/tools/study.py):
#
#   jobscripts/study.sh STUDY --scheduler slurm|pbs [--dry-run] [slurm_case.sh / pbs_case.sh options...]
#   jobscripts/study.sh --list
#
# Studies: pile2d (Table 2's 2-D grid, fast preset), pile2d_small, pile3d and pile3d_small (Table 2's 3-D column),
# pile2d_limit (the normal-force rule),
# chamber2d (three pressures x two mu_s). Each point runs jobscripts/<scheduler>_case.sh --submit with its
# --set overrides; extra options (--time, --nodes, --ranks-per-node, --partition, ...) pass through.
# Collect afterwards with: /usr/bin/python3 cases/tools/study.py collect STUDY --out DIR
set -euo pipefail
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
case ${1:-} in
  -h|--help|"") sed -n '2,11p' "$0"; exit 0 ;;
  --list) exec /usr/bin/python3 "$here/../cases/tools/study.py" list ;;
esac
exec /usr/bin/python3 "$here/../cases/tools/study.py" submit "$@"
