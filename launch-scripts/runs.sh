#!/usr/bin/env bash
# Several independent runs in parallel on one machine, each on its own ROS
# domain, each a full launch-scripts/learn.sh (four processes).
#
#   launch-scripts/runs.sh -j 2 --seeds 1,2,3,4 --episodes 50
#   launch-scripts/runs.sh -j 2 --seeds 1 --slope-runs 0.02,0.05,-0.05 --episodes 30
#
#   -j N             runs at a time (default 1; each run uses about one core)
#   --no-pin         leave placement to the kernel. By default, with two or more
#                    runs at a time (and two or more CPUs), each run is pinned whole
#                    to a free CPU while one is left (pinned runs each go about as
#                    fast as a lone run left to the kernel, learn.sh --no-pin, see
#                    docs/results/benchmarks.md); runs one at a time place their
#                    nodes as learn.sh does
#   --seeds LIST     comma-separated seeds (default 1)
#   --slope-runs L   one run per slope and seed (run ids slope<s>_seed<n>)
#   --domain-base N  first ROS_DOMAIN_ID (default 10); run i uses base + i. Two
#                    runs.sh at once need bases whose domains do not overlap: a run
#                    that finds another run on its domain stops
#                    ("another run is on ROS_DOMAIN_ID")
# Every other option is passed to learn.sh unchanged (--episodes, --bags, ...).
# Logs go to <bags>/<run-id>.log, appended to (a resumed run keeps the earlier
# part); the exit code is non-zero if any run failed. Ctrl-C, SIGTERM or
# SIGHUP stops every run (each finishes its open bag; run the same command
# again to resume them).
set -uo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
die() { echo "runs.sh: $*" >&2; exit 2; }
source "$ROOT/launch-scripts/lib/args.sh"

JOBS=1 SEEDS=1 SLOPE_RUNS="" SCHEDULE=0 BASE=10 BAGS="$ROOT/bags" PIN=1 PASS=()
while (($#)); do
  case "$1" in
    -j) uint_le "${2-}" 1024 && ((10#$2 > 0)) || die "-j needs an integer in [1, 1024], got '${2-}'"; JOBS=$((10#$2)); shift ;;
    --seeds) [[ "${2-}" =~ ^[0-9]+(,[0-9]+)*$ ]] || die "--seeds needs a comma list of integers"; SEEDS="$2"; shift ;;
    --slope-runs) ((SCHEDULE == 0)) || die "--slopes and --slope-runs: a run follows one schedule, and slope<s>_seed<n> names its slope"
      [[ "${2-}" =~ ^[-+0-9.eE]+(,[-+0-9.eE]+)*$ ]] || die "--slope-runs needs a comma list of slopes"; SLOPE_RUNS="$2"; shift ;;
    --no-pin) PIN=0 ;;
    --domain-base) uint_le "${2-}" 232 || die "--domain-base needs a ROS domain id 0..232, got '${2-}'"; BASE=$((10#$2)); shift ;;
    --bags) BAGS="${2-}"; PASS+=(--bags "$BAGS"); shift ;;
    --seed|--run-id|--slope) die "$1 is set per run by runs.sh; use --seeds / --slope-runs" ;;
    --domain) die "--domain is set per run by runs.sh; use --domain-base" ;;
    --slopes) [ -z "$SLOPE_RUNS" ] || die "--slopes and --slope-runs: a run follows one schedule, and slope<s>_seed<n> names its slope"
      PASS+=("$1" "${2-}"); SCHEDULE=1; shift ;;
    -h|--help) sed -n '2,/^[^#]/{/^#/s/^# \{0,1\}//p}' "$0"; exit 0 ;;
    *) PASS+=("$1") ;;
  esac
  shift
done

# Two runs with the same id would share a run directory and a log.
unique() { [ "$(tr ',' '\n' <<< "$1" | sort | uniq -d)" = "" ]; }
IFS=',' read -ra SEED_LIST <<< "$SEEDS"
SEEDS_N=()
for n in "${SEED_LIST[@]}"; do
  check="$(bash "$ROOT/launch-scripts/learn.sh" --check-only --seed "$n" 2>&1)" || die "--seeds: ${check#learn.sh: }"
  SEEDS_N+=($((10#$n)))
done
SEED_LIST=("${SEEDS_N[@]}")
unique "$(IFS=,; echo "${SEED_LIST[*]}")" || die "--seeds lists a seed twice: $SEEDS"
RUNS=()
if [ -n "$SLOPE_RUNS" ]; then
  IFS=',' read -ra SLOPE_LIST <<< "$SLOPE_RUNS"
  NAMES=()
  for s in "${SLOPE_LIST[@]}"; do
    check="$(bash "$ROOT/launch-scripts/learn.sh" --check-only --slope "$s" 2>&1)" || die "--slope-runs: ${check#learn.sh: }"
    # One name per slope, for its run id: .05, +0.05 and 5e-2 are one run.
    NAMES+=("$(awk "BEGIN { printf \"%.10g\", ($s) + 0 }")")
  done
  unique "$(IFS=,; echo "${NAMES[*]}")" || die "--slope-runs lists a slope twice: $SLOPE_RUNS"
  for i in "${!SLOPE_LIST[@]}"; do
    for n in "${SEED_LIST[@]}"; do RUNS+=("$n ${SLOPE_LIST[$i]} ${NAMES[$i]}"); done
  done
else
  for n in "${SEED_LIST[@]}"; do RUNS+=("$n - -"); done
fi
((BASE + ${#RUNS[@]} - 1 <= 232)) || die "too many runs for domain base $BASE (ROS domains end at 232)"

# Refuse bad learn.sh options before anything starts (or is created).
check="$(bash "$ROOT/launch-scripts/learn.sh" --check-only "${PASS[@]}" 2>&1)" || die "invalid run options: $check"
# What it says of a valid command line (a params file it could not check).
[ -z "$check" ] || echo "$check" >&2
mkdir -p "$BAGS" || die "cannot create $BAGS"
declare -A PIDS
cleanup() { echo "[runs] stopping all runs"; for p in "${!PIDS[@]}"; do kill -TERM "$p" 2>/dev/null; done; wait; exit 130; }
trap cleanup INT TERM HUP

# The CPUs this script may use. With two or more runs at a time, each run
# is pinned whole to a free CPU (learn.sh's own placement is turned off: the
# runs would stack their lockstep nodes on the same CPU); runs one at a time
# place their nodes as learn.sh does.
source "$ROOT/launch-scripts/lib/cpus.sh"
PARALLEL=$((JOBS < ${#RUNS[@]} ? JOBS : ${#RUNS[@]}))
CPUS=()
if ((PIN && PARALLEL > 1)); then
  allowed_cpus
  ((${#CPUS[@]} > 1)) || CPUS=()   # one CPU: nothing to place
fi
((PARALLEL > 1 || !PIN)) && PASS+=(--no-pin)
declare -A CPU_OF   # pid -> the CPU its run is pinned to
free_cpu() {
  local c p
  for c in "${CPUS[@]}"; do
    for p in "${!CPU_OF[@]}"; do [ "${CPU_OF[$p]}" = "$c" ] && continue 2; done
    echo "$c"; return
  done
}
finish_one() {
  local done_pid rc
  wait -n -p done_pid 2>/dev/null; rc=$?  # its own line below, not bash's notice
  if ((rc != 0)); then
    failed=$((failed + 1))
    [ -n "${done_pid:-}" ] && echo "[runs] ${PIDS[$done_pid]:-a run} failed (exit $rc; log $BAGS/${PIDS[$done_pid]:-}.log)"
  fi
  # Forget it: cleanup must not signal a pid the system has reused since.
  [ -n "${done_pid:-}" ] && unset "CPU_OF[$done_pid]" "PIDS[$done_pid]"
}

failed=0 i=0
for run in "${RUNS[@]}"; do
  read -r seed slope name <<< "$run"
  while (( $(jobs -rp | wc -l) >= JOBS )); do finish_one; done
  if [ "$slope" = - ]; then id="seed$seed"; extra=(); else id="slope${name}_seed$seed"; extra=(--slope "$slope"); fi
  domain=$((BASE + i)); i=$((i + 1))
  cpu="$(free_cpu)" pin=() where=""
  [ -n "$cpu" ] && pin=(taskset -c "$cpu") where=", CPU $cpu"
  echo "[runs] $id on ROS_DOMAIN_ID=$domain$where (log $BAGS/$id.log)"
  echo "[runs] $(date -u +%FT%TZ) $id starts on ROS_DOMAIN_ID=$domain$where" >> "$BAGS/$id.log"
  "${pin[@]}" bash "$ROOT/launch-scripts/learn.sh" --seed "$seed" --run-id "$id" --domain "$domain" "${extra[@]}" "${PASS[@]}" \
    >> "$BAGS/$id.log" 2>&1 &
  PIDS[$!]=$id
  [ -n "$cpu" ] && CPU_OF[$!]=$cpu
done
while (( $(jobs -rp | wc -l) > 0 )); do finish_one; done
# A run killed by a signal while this script was not in `wait -n` is dropped
# from its jobs by bash, which keeps its status for `wait PID`.
for p in "${!PIDS[@]}"; do
  wait "$p" 2>/dev/null && continue
  rc=$?
  failed=$((failed + 1))
  echo "[runs] ${PIDS[$p]} failed (exit $rc; log $BAGS/${PIDS[$p]}.log)"
done
echo "[runs] ${#RUNS[@]} runs, $failed failed"
((failed == 0))
