# shellcheck shell=bash
# What the SLURM and PBS job scripts share: their option parsing, its checks and defaults, and the job's
# run with the signal forwarding. Sourced by jobscripts/{slurm,pbs}_{case,restart_chain,scaling}.sh, never
# run. The sourcing script sets `prog` (its name in messages) and `here` (the jobscripts/ folder) first.
#
# A scheduler-specific option is parsed by the script itself; every other one goes to the *_option
# function of its kind, which assigns it and sets `nshift` to the words it took (0: not an option of
# that kind). The variables assigned here are the sourcing script's.
# shellcheck disable=SC2034
: "${prog:?lib.sh: the sourcing script sets prog}" "${here:?lib.sh: the sourcing script sets here}"

die() { echo "$prog: $*" >&2; exit 2; }
show() { printf '%q ' "$@" | sed 's/ $//'; echo; }
abspath() { if [[ "$1" == /* ]]; then echo "$1"; else echo "$PWD/$1"; fi; }
positive_integer() { [[ "$1" =~ ^[1-9][0-9]*$ ]]; }
root=$(cd "$here/.." && pwd)

# ---- slurm_case.sh, pbs_case.sh ----
case_file="" out="" ranks="" nodes="" rpn="" walltime="" margin=300 restart=none
ckpt_minutes="" dependency="" account="" bin="" submit=0 dry=0
sets=() submit_args=() mpi_args=()

case_option() {
  nshift=2
  case $1 in
    --case) case_file=${2:?--case needs a value} ;;
    --out) out=${2:?--out needs a value} ;;
    --ranks) ranks=${2:?} ;;
    --nodes) nodes=${2:?} ;;
    --ranks-per-node) rpn=${2:?} ;;
    --time) walltime=${2:?} ;;
    --margin) margin=${2:?} ;;
    --restart) restart=${2:?} ;;
    --set) sets+=("${2:?--set needs key=value}") ;;
    --checkpoint-minutes) ckpt_minutes=${2:?} ;;
    --dependency) dependency=${2:?} ;;
    --account) account=${2:?} ;;
    --submit-arg) submit_args+=("${2:?}") ;;
    --mpi-arg) mpi_args+=("${2:?}") ;;
    --bin) bin=${2:?} ;;
    --submit) submit=1; nshift=1 ;;
    --dry-run) dry=1; nshift=1 ;;
    *) nshift=0 ;;
  esac
}

# After the parsing: the checks, then absolute paths, the default output folder and executable, and
# the rank count from --nodes x --ranks-per-node.
case_resolve() {
  [[ -n "$case_file" ]] || die "--case is required (see --help)"
  [[ "$restart" == none || "$restart" == latest ]] || die "--restart must be none or latest"
  local v
  for v in ranks nodes rpn margin; do
    [[ -z "${!v}" ]] || positive_integer "${!v}" || die "--${v/rpn/ranks-per-node} must be a positive integer"
  done
  if [[ -z "$out" ]]; then
    local name
    name=$(basename "$case_file"); out=${SANDSHOT_OUT:-out}/${name%.*}
  fi
  case_file=$(abspath "$case_file")
  out=$(abspath "$out")
  if [[ -z "$bin" ]]; then bin=${SANDSHOT_BIN:-${SANDSHOT_EXE:-$root/build/release/sandshot}}; fi
  bin=$(abspath "$bin")
  if [[ -z "$ranks" && -n "$nodes" && -n "$rpn" ]]; then ranks=$((nodes * rpn)); fi
  if [[ -n "$ranks" && -n "$nodes" && -n "$rpn" ]] && ((ranks > nodes * rpn)); then
    die "--ranks $ranks is more than --nodes $nodes x --ranks-per-node $rpn"
  fi
}

# case_job_args [ARG...]: the options a submitted job runs this script again with (its own, without
# --submit); the scheduler's own ARGs follow --restart.
case_job_args() {
  job_args=(--case "$case_file" --out "$out" --bin "$bin" --restart "$restart" "$@")
  [[ -n "$ranks" ]] && job_args+=(--ranks "$ranks")
  [[ -n "$rpn" ]] && job_args+=(--ranks-per-node "$rpn")
  [[ -n "$ckpt_minutes" ]] && job_args+=(--checkpoint-minutes "$ckpt_minutes")
  local a
  for a in "${mpi_args[@]}"; do job_args+=(--mpi-arg "$a"); done
  for a in "${sets[@]}"; do job_args+=(--set "$a"); done
}

# Job mode, before the launch: exit 0 when the run is complete; else the restart and --set arguments of
# `sandshot run` (restart_args, set_args) and the overrides for the log (run_sets).
case_job_prepare() {
  if [[ -e "$out/final.h5" || -e "$out/observables.json" ]]; then
    echo "$prog: $out is complete (final.h5 or observables.json exists): nothing to do" >&2
    exit 0
  fi
  restart_args=()
  if [[ "$restart" == latest ]]; then
    if compgen -G "$out/checkpoints/ckpt-*.h5" >/dev/null; then
      restart_args=(--restart latest)
    elif ((dry)); then
      echo "$prog: note: no checkpoint in $out/checkpoints yet; a real job would start fresh" >&2
      restart_args=(--restart latest)
    else
      echo "$prog: warning: no checkpoint in $out/checkpoints: starting fresh" >&2
    fi
  fi
  run_sets=("${sets[@]}")
  [[ -n "$ckpt_minutes" ]] && run_sets+=("output.checkpoint_wall_minutes=$ckpt_minutes")
  set_args=()
  local s
  for s in "${run_sets[@]}"; do set_args+=(--set "$s"); done
}

# case_job_start JOBID LAUNCHER CMD...: the job's header in DIR/jobs.log, then CMD in the background
# (pid) with a SIGUSR1 or SIGTERM to this shell forwarded to it as SIGUSR1 (under mpirun a SIGTERM
# would kill the ranks before they finish the checkpoint). case_job_wait then waits for it (rc).
case_job_start() {
  job_id=$1 launcher_name=$2; shift 2
  [[ -x "$bin" ]] || die "no sandshot executable at $bin (set SANDSHOT_BIN or --bin)"
  mkdir -p "$out"
  {
    echo "=== sandshot job $job_id on $(hostname) at $(date -u +%Y-%m-%dT%H:%M:%SZ)"
    echo "case: $case_file"
    echo "overrides: ${run_sets[*]:-(none)}"
    echo "restart: ${restart_args[*]:-(fresh start)}"
    echo "version: $("$bin" --version 2>&1)"
    echo "command: $(show "$@")"
  } | tee -a "$out/jobs.log"
  "$@" &
  pid=$!
  trap 'forward USR1' USR1
  trap 'forward TERM' TERM
}
# shellcheck disable=SC2317  # invoked by the traps
forward() {
  echo "$prog: got SIG$1: forwarding SIGUSR1 to $launcher_name (pid $pid) for a checkpoint" | tee -a "$out/jobs.log"
  kill -USR1 "$pid" 2>/dev/null || true
}
case_job_wait() {
  rc=0
  while kill -0 "$pid" 2>/dev/null; do
    if wait "$pid"; then rc=0; else rc=$?; fi
  done
  trap - USR1 TERM
}
case_job_end() {
  echo "=== sandshot job $job_id: exit status $rc at $(date -u +%Y-%m-%dT%H:%M:%SZ)" | tee -a "$out/jobs.log"
}

# ---- slurm_restart_chain.sh, pbs_restart_chain.sh: everything but the chain's own options passes on to
# the case script ----
jobs=2 resume=0 after="" have_case=0
pass=()
chain_parse() {
  while (($#)); do
    case $1 in
      --jobs) jobs=${2:?--jobs needs a value}; shift 2 ;;
      --resume) resume=1; shift ;;
      --after) after=${2:?--after needs a job id}; shift 2 ;;
      --dry-run) dry=1; shift ;;
      -h|--help) usage; exit 0 ;;
      --restart|--dependency|--submit) die "$1 is set by the chain itself" ;;
      --case) have_case=1; pass+=("$1" "${2:?--case needs a value}"); shift 2 ;;
      --mpi-arg|--submit-arg) pass+=("$1" "${2:?$1 needs a value}"); shift 2 ;;
      --*) if [[ $# -ge 2 && "$2" != --* ]]; then pass+=("$1" "$2"); shift 2; else pass+=("$1"); shift; fi ;;
      *) die "unexpected argument '$1' (see --help)" ;;
    esac
  done
  positive_integer "$jobs" || die "--jobs must be a positive integer"
  ((have_case)) || die "--case is required (see --help)"
}

# ---- slurm_scaling.sh, pbs_scaling.sh ----
mode="" case_name="" src=""
bench_args=()
scaling_option() {
  nshift=2
  case $1 in
    strong|weak|both) mode=$1; nshift=1 ;;
    --ranks) ranks=${2:?--ranks needs a list} ;;
    --case) case_name=${2:?} ;;
    --out) out=${2:?} ;;
    --nodes) nodes=${2:?} ;;
    --ranks-per-node) rpn=${2:?} ;;
    --time) walltime=${2:?} ;;
    --account) account=${2:?} ;;
    --submit-arg) submit_args+=("${2:?}") ;;
    --bench-arg) bench_args+=("${2:?}") ;;
    --src) src=${2:?} ;;
    --submit) submit=1; nshift=1 ;;
    --dry-run) dry=1; nshift=1 ;;
    *) nshift=0 ;;
  esac
}
# The checks; the largest rank count (max), the results folder and the source tree.
scaling_resolve() {
  [[ -n "$mode" ]] || die "give strong, weak or both (see --help)"
  [[ -n "$ranks" ]] || die "--ranks is required (see --help)"
  max=0
  local r
  for r in $ranks; do
    positive_integer "$r" || die "--ranks: '$r' is not a positive integer"
    ((r > max)) && max=$r
  done
  [[ "$case_name" == "" || "$case_name" == bed || "$case_name" == pour ]] || die "--case must be bed or pour"
  out=${out:-${SANDSHOT_OUT:-out}/scaling}
  [[ "$out" == /* ]] || out=$PWD/$out
  [[ -n "$src" ]] || src=$root
}
# The options the submitted job runs this script again with.
scaling_job_args() {
  job_args=("$mode" --ranks "$ranks" --out "$out" --src "$src")
  [[ -n "$case_name" ]] && job_args+=(--case "$case_name")
  local a
  for a in "${bench_args[@]}"; do job_args+=(--bench-arg "$a"); done
}
# scaling_run JOBID: the sweep(s) now, with bench/scaling.sh.
scaling_run() {
  local job_id=$1 m modes=("$mode") driver=$src/bench/scaling.sh
  [[ "$mode" == both ]] && modes=(strong weak)
  # bench/scaling.sh reads SANDSHOT_EXE; the job scripts' convention is SANDSHOT_BIN.
  if [[ -z "${SANDSHOT_EXE:-}" && -n "${SANDSHOT_BIN:-}" ]]; then export SANDSHOT_EXE=$SANDSHOT_BIN; fi
  for m in "${modes[@]}"; do
    local cmd=(bash "$driver" "$m" --ranks "$ranks" --out "$out/$m")
    [[ -n "$case_name" ]] && cmd+=(--case "$case_name")
    cmd+=("${bench_args[@]}")
    if ((dry)); then show "${cmd[@]}"; continue; fi
    [[ -f "$driver" ]] || die "no bench driver at $driver"
    mkdir -p "$out"
    echo "=== scaling $m, ranks $ranks, job $job_id, $(date -u +%Y-%m-%dT%H:%M:%SZ)" | tee -a "$out/jobs.log"
    "${cmd[@]}"
  done
}
