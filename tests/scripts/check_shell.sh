#!/usr/bin/env bash
# ctest `shell_scripts` (label unit): `bash -n` and shellcheck on every shell script of .ci/,
# jobscripts/*.sh, bench/*.sh, bench/*/*.sh and tests/*/*.sh. Usage: check_shell.sh SOURCE_DIR
set -euo pipefail
src=${1:?usage: check_shell.sh SOURCE_DIR}
cd "$src"

if ! command -v shellcheck >/dev/null; then
  echo "check_shell: shellcheck not found (Debian package shellcheck; run .ci/install-deps)" >&2
  exit 1
fi

scripts=()
shopt -s nullglob
for f in .ci/* jobscripts/*.sh bench/*.sh bench/*/*.sh tests/*/*.sh; do
  [[ -f "$f" ]] || continue
  # .ci/ may hold non-shell files (e.g. YAML): take those with a shell shebang or a .sh name.
  first=$(head -n 1 "$f")
  if [[ "$f" == *.sh || "$first" =~ ^#!.*(ba)?sh ]]; then scripts+=("$f"); fi
done
if ((${#scripts[@]} == 0)); then
  echo "check_shell: no scripts found under $src" >&2
  exit 1
fi

status=0
for f in "${scripts[@]}"; do
  if ! bash -n "$f"; then
    echo "check_shell: bash -n failed: $f" >&2
    status=1
  fi
done
if ! shellcheck --shell=bash --external-sources "${scripts[@]}"; then status=1; fi
if ((status == 0)); then echo "check_shell: ${#scripts[@]} scripts pass bash -n and shellcheck: ${scripts[*]}"; fi
exit "$status"
