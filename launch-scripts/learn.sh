#!/usr/bin/env bash
# Learn to walk: starts nao_sim, learner, stability_indicator and supervisor
# as four processes on one ROS 2 domain and runs the experiment to its end.
#
#   launch-scripts/learn.sh                 flat ground, seed 1, 100 episodes of 30 s
#   launch-scripts/learn.sh --seed 3 --episodes 20 --episode-secs 10
#   launch-scripts/learn.sh --slopes 0.01:0.08:0.01 --episodes-per-slope 20 \
#       --episodes 160 --theta <θ of a flat run that walks, from its summary.jsonl>
#   (the paper's flat θ, 1.3391,0.4717,3.1593,-0.6291,3.4483,3.1432,-0.6640,
#   0.2293,0.4365, falls within 0.3 s in this CPG: docs/results/learning.md)
#
# Options (all optional):
#   --seed N               run seed (default 1)
#   --episodes N           episode cap of the run (default 100)
#   --episode-secs S       episode length limit, simulated seconds (default 30), in
#                          whole control periods (control_period, 0.01 s by default;
#                          rounded to the nearest)
#   --slope RAD            one slope for the whole run (default 0). Seed 1, default θ,
#                          3 s episodes: uphill it lasts them up to 0.2 rad and tips
#                          over after about 1.3 s from 0.25; downhill it falls within 3 s
#                          from -0.05, within 0.2 s at -0.2
#   --slopes SCHEDULE      slope schedule: comma list or a:b:step (experiment 2); not
#                          with --slope. --episodes caps the whole run: give at least
#                          the schedule's slopes × --episodes-per-slope
#   --episodes-per-slope N at most N episodes per slope before the next: a slope the
#                          learner converges on moves on earlier (supervisor parameter
#                          advance_on_convergence); 0 (the default) = until the learner
#                          stops: converged or its cap
#   --theta LIST           starting θ, 9 comma-separated numbers: θ1..θ6, θp1, θp2 in
#                          [-100, 100], the critic's θ9 in [-1e12, 1e12]
#   --bags DIR             where the run directory is created (default: this
#                          checkout's bags/, wherever learn.sh is started from)
#   --run-id ID            run directory name (default seed<N>)
#   --domain N             ROS_DOMAIN_ID (default: $ROS_DOMAIN_ID, else 0)
#   --namespace NS         ROS namespace of all four nodes and their topics, e.g. /run7
#                          (several runs on one domain; /clock stays global, so one
#                          run per domain when they must not share it)
#   --params-file FILE     a ROS 2 params YAML passed to every node (repeatable, read
#                          in order as rcl reads them: a later section overrides an
#                          earlier one unless its key appeared first): it overrides
#                          the nodes' defaults, the options given here override it;
#                          use_sim_time, run_dir, run_id and bags_dir are always this
#                          script's (use --bags / --run-id). A name in a wildcard
#                          section (/**:) that no node declares stops the run before
#                          its first episode (each node would ignore it). The section key
#                          **/<node> (without the leading /) is this script's own: a file may not use it
#   --no-record            do not write MCAP files
#   --no-respawn           a node that dies ends the run instead of being restarted.
#                          By default nao_sim, the learner or the stability indicator
#                          is restarted when it dies, at most 5 times; one that dies within
#                          2 s of its start (a bad parameter, a missing library) is
#                          not: the run stops. The supervisor is the run: if it dies
#                          the run stops, and the same command resumes it
#   --release              use release binaries (target/release)
#   --no-pin               leave the nodes' placement to the kernel (by default, with
#                          two or more CPUs allowed, nao_sim and the learner share the
#                          first CPU, stability_indicator and the supervisor the second,
#                          the indicator with a 100 us scheduler slice (sched_slice_us:=100,
#                          over a params file's) on Linux 6.12+; on older kernels
#                          the indicator shares the first CPU: faster on the 2-core
#                          machine the figures come from, docs/results/benchmarks.md)
#   --check-only           check the options and exit (nothing is started or created);
#                          with --params-file, each node binary also checks its parameters
#                          as it would start with them (not when the binaries are not built yet)
#   --no-idle-poll         let idle CPUs halt. By default, where /dev/cpu_dma_latency is
#                          writable (root), the run holds a 0 us CPU latency request, as
#                          real-time setups do: idle CPUs poll instead of halting, so a
#                          node woken on another CPU costs its sender no interrupt
#                          (~30 % more episodes per wall second on that machine; idle
#                          CPUs stay busy while the run lasts)
#   --malloc-tcache N      keep up to N freed blocks per size class in glibc's per-thread
#                          malloc cache (GLIBC_TUNABLES glibc.malloc.tcache_count; default
#                          120, glibc's own 7 with 0; a GLIBC_TUNABLES that sets it wins): the
#                          physics frees and reallocates ~300 small matrices a step
#                          (~4 % more episodes per wall second on that machine)
# The run directory <bags>/<run-id>/ receives one MCAP file per episode,
# summary.jsonl (one row per episode), run.json (its settings) and the
# learner's checkpoint; running the same command again resumes the run where
# it stopped (a larger --episodes extends it; another seed, episode length,
# slope schedule, or a params file that changes a node's parameter, ... is
# refused).
# Exit status: 0 the run is complete; 2 it could not start (an option, the
# environment or a parameter refused, a missing binary, an unwritable run
# directory); 130 stopped by a signal (resume with the same command); 1 any
# other failure.
# Ctrl-C / SIGTERM / SIGHUP stops every process; the open episode's bag is finalised
# (as episode_NNNN.interrupted.mcap). A script that starts learn.sh in the
# background (&) stops it with SIGTERM: a non-interactive shell starts
# background jobs with SIGINT ignored, and bash cannot trap a signal ignored
# at its start.
set -uo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"

die() { echo "learn.sh: $*" >&2; exit 2; }
# A line of this script's. On a terminal it first clears the line it lands
# on, as the nodes' lines do (prefix below): the supervisor's progress bar
# may be drawn there.
say() { [ -t 1 ] && printf '\r\e[K'; echo "[launch] $*"; }
source "$ROOT/launch-scripts/lib/args.sh"
# The supervisor's slope-schedule rules (a:b:step with step != 0 heading from a
# to b, or a comma list; every slope within [-0.5, 0.5] rad; at most 10000
# slopes, its MAX_SLOPES), checked here so a bad schedule is refused before any
# node starts.
is_slopes() {
  # Through the environment: awk -v would read the regex's backslashes as escapes.
  s="$1" num="$NUM_RE" awk 'BEGIN {
    s = ENVIRON["s"]; num = ENVIRON["num"]
    n = split(s, p, ":")
    if (n == 3) {
      for (i = 1; i <= 3; i++) if (p[i] !~ num) exit 1
      a = p[1] + 0; b = p[2] + 0; st = p[3] + 0
      if (!(st != 0 && (b - a) * st >= 0 && a >= -0.5 && a <= 0.5 && b >= -0.5 && b <= 0.5)) exit 1
      exit !(int((b - a) / st + 1e-9) + 1 <= 10000)
    }
    if (n != 1) exit 1
    m = split(s, q, ",")
    if (m > 10000) exit 1
    for (i = 1; i <= m; i++) if (q[i] !~ num || q[i] + 0 < -0.5 || q[i] + 0 > 0.5) exit 1
    exit 0
  }' 2> /dev/null
}

SEED=1 EPISODES=100 SECS=30 SLOPES=0 PER_SLOPE=0 THETA="" BAGS="$ROOT/bags" RUN_ID="" DOMAIN="${ROS_DOMAIN_ID:-0}"
source "$ROOT/launch-scripts/lib/malloc.sh"
PARAMS_FILES=() RECORD=true RESPAWN=1 PROFILE=debug CHECK_ONLY=0 NAMESPACE="" PIN=1 IDLE_POLL=1 TCACHE=$MALLOC_TCACHE_DEFAULT SLICE_US=""
declare -A SET   # the parameters given as options here (they override a --params-file)
while (($#)); do
  opt="$1"; val="${2-}"
  case "$opt" in
    --seed) uint_le "$val" 9223372036854775807 || die "--seed needs an integer in [0, 2^63-1], got '$val'"; SEED=$((10#$val)); SET[seed]=1; shift ;;
    --episodes) uint_le "$val" 1000000 && ((10#$val > 0)) || die "--episodes needs an integer in [1, 1000000], got '$val'"; EPISODES=$((10#$val)); SET[episodes]=1; shift ;;
    --episode-secs) num_in "$val" 0.01 3600 || die "--episode-secs needs a number in [0.01, 3600] (no leading zeros), got '$val'"; SECS="$val"; SET[episode_secs]=1; shift ;;
    --slope) [ -z "${SET[slopes]:-}" ] || die "give one --slope or one --slopes"
      num_in "$val" -0.5 0.5 || die "--slope needs a number of radians in [-0.5, 0.5] (no leading zeros), got '$val'"; SLOPES="$val"; SET[slopes]=1; shift ;;
    --slopes) [ -z "${SET[slopes]:-}" ] || die "give one --slope or one --slopes"
      is_slopes "$val" || die "--slopes needs a comma list or a:b:step (step != 0, towards b) of at most 10000 slopes in [-0.5, 0.5] rad (no leading zeros), got '$val'"; SLOPES="$val"; SET[slopes]=1; shift ;;
    --episodes-per-slope) uint_le "$val" 1000000 || die "--episodes-per-slope needs an integer in [0, 1000000], got '$val'"; PER_SLOPE=$((10#$val)); SET[episodes_per_slope]=1; shift ;;
    --theta)
      IFS=',' read -ra T <<< "$val"
      # read drops a trailing empty field: "1,...,9," would pass as nine.
      [[ "$val" != *, ]] && ((${#T[@]} == 9)) || die "--theta needs 9 comma-separated numbers, got '$val'"
      for x in "${T[@]:0:8}"; do
        num_in "$x" -100 100 || die "--theta: '$x' is not a number in [-100, 100] (no leading zeros)"
      done
      # θ9, the critic's weight: a learned run's is ~1e5-1e6.
      num_in "${T[8]}" -1e12 1e12 || die "--theta: θ9 '${T[8]}' is not a number in [-1e12, 1e12] (no leading zeros)"
      THETA="[$val]"; SET[theta_init]=1; shift ;;
    --bags) [ -n "$val" ] && [[ "$val" != *$'\n'* ]] || die "--bags needs a directory (one line)"; BAGS="$val"; shift ;;
    --run-id) [[ "$val" =~ ^[A-Za-z0-9_.-]+$ && "$val" != .* ]] || die "--run-id needs a plain name ([A-Za-z0-9_.-]), got '$val'"; RUN_ID="$val"; shift ;;
    --domain) uint_le "$val" 232 || die "--domain needs a ROS domain id 0..232, got '$val'"; DOMAIN=$((10#$val)); shift ;;
    --namespace) [[ "$val" =~ ^(/[A-Za-z_][A-Za-z0-9_]*)+$ ]] || die "--namespace needs a ROS namespace such as /run7, got '$val'"; NAMESPACE="$val"; shift ;;
    --params-file) [ -f "$val" ] || die "--params-file: no such file '$val'"; PARAMS_FILES+=("$(cd "$(dirname "$val")" && pwd)/$(basename "$val")"); shift ;;
    --no-record) RECORD=false; SET[record]=1 ;;
    --no-respawn) RESPAWN=0 ;;
    --release) PROFILE=release ;;
    --no-pin) PIN=0 ;;
    --no-idle-poll) IDLE_POLL=0 ;;
    --malloc-tcache) uint_le "$val" 65535 || die "--malloc-tcache needs an integer in [0, 65535], got '$val'"; TCACHE=$((10#$val)); shift ;;
    --check-only) CHECK_ONLY=1 ;;
    -h|--help) sed -n '2,/^[^#]/{/^#/s/^# \{0,1\}//p}' "$0"; exit 0 ;;
    *) die "unknown option '$opt' (see --help)" ;;
  esac
  shift
done
uint_le "$DOMAIN" 232 || die "ROS_DOMAIN_ID must be 0..232, got '$DOMAIN'"
DOMAIN=$((10#$DOMAIN))
# The options reach the nodes under the section key `**/<node>` (args_for):
# a file's section of that very key would take them in at its own place,
# where a later section of the file could override them.
for f in "${PARAMS_FILES[@]}"; do
  hit="$(grep -nE "^[[:space:]]*[\"']?\*\*/(nao_sim|learner|stability_indicator|supervisor)[\"']?[[:space:]]*:" "$f" | head -1)"
  [ -z "$hit" ] && continue
  key="$(grep -oE '\*\*/[a-z_]+' <<< "$hit" | head -1)"
  die "$f:${hit%%:*} uses the section key '$key', which learn.sh keeps for its own options: write '/$key' (the same nodes)"
done
# The run directory is named after the seed, which the nodes must then use:
# a seed from the params file would make the name lie, and the next command
# without the file would be refused as the resume of another seed's run.
# (The supervisor checks the same whatever the YAML style; this finds the
# usual one before anything starts.)
if [ -z "${SET[seed]:-}" ] && [ -z "$RUN_ID" ]; then
  for f in "${PARAMS_FILES[@]}"; do
    while IFS= read -r line; do
      value="$(sed -E 's/^[0-9]+:[^:]*:[[:space:]]*//; s/[[:space:]]*(#.*)?$//' <<< "$line")"
      [ "$value" = "$SEED" ] || die "$f:${line%%:*} sets 'seed' to $value, but the run directory is named after --seed (default 1): give the seed as --seed, or name the run with --run-id"
    done < <(grep -nE "^[[:space:]]*[\"']?seed[\"']?[[:space:]]*:" "$f")
  done
fi
RUN_ID_GIVEN=0
[ -n "$RUN_ID" ] && RUN_ID_GIVEN=1
[ -n "$RUN_ID" ] || RUN_ID="seed$SEED"
# The nodes' own rule (toddler_kit::context), checked before four of them
# start to refuse it one by one.
range="$(tr -d '[:space:]' <<< "${ROS_AUTOMATIC_DISCOVERY_RANGE:-}" | tr '[:lower:]' '[:upper:]')"
case "$range" in
  ""|LOCALHOST|SYSTEM_DEFAULT|SUBNET) ;;
  OFF) die "ROS_AUTOMATIC_DISCOVERY_RANGE=OFF turns discovery off, and the four nodes find each other only by discovery: use LOCALHOST" ;;
  *) die "ROS_AUTOMATIC_DISCOVERY_RANGE='$ROS_AUTOMATIC_DISCOVERY_RANGE' is not supported (allowed: LOCALHOST, SYSTEM_DEFAULT, SUBNET)" ;;
esac
[ "$(tr -d '[:space:]' <<< "${ROS_SECURITY_ENABLE:-}")" = true ] \
  && die "ROS_SECURITY_ENABLE=true: ROS 2 security (SROS 2 enclaves) is not supported, the nodes' RustDDS has no DDS Security; unset it"
# A node's command line: the --params-file(s), then what was given as an
# option here (which overrides the files), then where the run lives (the
# learner and the supervisor must agree on it: always this script's). An
# option not given is the node's own default (this script's defaults are
# the nodes'). rcl reads -p and files into one store of sections, each kept
# where its key (as written) first appeared, so an option goes under the
# key `**/<node>` (a toddler extension of rcl's node prefix), which a file
# here may not use (refused above), so that it comes last.
declare -A VAL=([learner.seed]="$SEED" [learner.theta_init]="$THETA" [supervisor.seed]="$SEED"
  [supervisor.episodes]="$EPISODES" [supervisor.episode_secs]="$SECS" [supervisor.slopes]="\"$SLOPES\""
  [supervisor.episodes_per_slope]="$PER_SLOPE" [supervisor.record]="$RECORD")
ARGS=()
args_for() {
  local k
  local own="**/$1:"
  ARGS=(--ros-args)
  [ -n "$NAMESPACE" ] && ARGS+=(-r "__ns:=$NAMESPACE")
  for f in "${PARAMS_FILES[@]}"; do ARGS+=(--params-file "$f"); done
  for k in "${!VAL[@]}"; do
    [ "${k%%.*}" = "$1" ] && [ -n "${SET[${k#*.}]:-}" ] && ARGS+=(-p "$own${k#*.}:=${VAL[$k]}")
  done
  # nao_sim is the clock source and keeps wall time (it warns when told otherwise).
  [ "$1" = nao_sim ] || ARGS+=(-p "${own}use_sim_time:=true")
  case "$1" in
    learner) ARGS+=(-p "${own}run_dir:=$(yaml_str "$RUN_DIR")") ;;
    stability_indicator) [ -n "$SLICE_US" ] && ARGS+=(-p "${own}sched_slice_us:=$SLICE_US") ;;
    # Without --run-id the supervisor names the run after its seed, so that
    # a seed from a params file shows (its run directory is then not the
    # learner's, which it refuses).
    supervisor) ARGS+=(-p "${own}bags_dir:=$(yaml_str "$BAGS")")
      ((RUN_ID_GIVEN)) && ARGS+=(-p "${own}run_id:=$(yaml_str "$RUN_ID")") ;;
  esac
}

# Where the run will live (made below, after the checks).
BAGS="$(realpath -m -- "$BAGS")"
RUN_DIR="$BAGS/$RUN_ID"
BIN="${TODDLER_BIN:-$ROOT/target/$PROFILE}"
NODES=(nao_sim learner stability_indicator supervisor)
# With a params file, each node checks its command line as it would start
# with it (the file's values and the configuration they make), then exits: a
# bad value stops the run here, before any node starts. The options alone
# are checked above against the nodes' own limits. A binary built before
# nodes knew --check-params would start for real instead: the time limit
# ends it.
check_nodes() {
  local n out rc err
  ((${#PARAMS_FILES[@]})) || return 0
  for n in "${NODES[@]}"; do
    args_for "$n"
    out="$(ROS_DOMAIN_ID="$DOMAIN" timeout -k 2 20 "$BIN/$n" --check-params "${ARGS[@]}" 2>&1 >/dev/null)"
    rc=$?
    ((rc == 0)) && continue
    ((rc == 124)) && die "$n did not finish checking its parameters within 20 s: a binary older than --check-params? Rebuild it (launch-scripts/setup.sh, or cargo build --release for --release)"
    # Its error line, without warnings logged before it.
    err="$(grep -m1 "^$n: error: " <<< "$out")"
    ((rc == 2)) && [ -n "$err" ] && die "$n refuses its parameters: ${err#"$n: error: "}"
    die "$n failed checking its parameters (exit $rc): $(tr '\n' ' ' <<< "$out")"
  done
}
# Placement: the lockstep nodes hand each step to one another, and on a CPU
# of their own those hand-offs stay on it; the supervisor (the recorder)
# works on another. Where a task may ask for a short scheduler slice (Linux
# 6.12), the indicator works beside the supervisor instead, while nao_sim
# simulates the next period (it needs the reward only to send that period's
# sample), its slice letting it preempt the recorder's drains when its
# sample comes. Set before the parameter checks, which see the same
# arguments as the start.
declare -A CPU_OF
PLACEMENT=""
if ((PIN)); then
  source "$ROOT/launch-scripts/lib/cpus.sh"
  allowed_cpus
  if ((${#CPUS[@]} > 1)); then
    IFS=.- read -r kmaj kmin _ <<< "$(uname -r)"
    ind=0
    ((kmaj > 6 || (kmaj == 6 && kmin >= 12))) && ind=1 SLICE_US=100
    CPU_OF=([nao_sim]="${CPUS[0]}" [learner]="${CPUS[0]}" [stability_indicator]="${CPUS[$ind]}" [supervisor]="${CPUS[1]}")
    if ((ind)); then
      PLACEMENT=", nao_sim and learner on CPU ${CPUS[0]}, stability_indicator and supervisor on CPU ${CPUS[1]} (stability_indicator with a ${SLICE_US} us scheduler slice)"
    else
      PLACEMENT=", nao_sim, learner and stability_indicator on CPU ${CPUS[0]}, supervisor on CPU ${CPUS[1]}"
    fi
  fi
fi
missing=()
for n in "${NODES[@]}"; do [ -x "$BIN/$n" ] || missing+=("$n"); done
if ((CHECK_ONLY)); then
  if ((${#missing[@]} == 0)); then
    check_nodes
  elif ((${#PARAMS_FILES[@]})); then
    say "the params files' values are not checked: no node binaries in $BIN yet (launch-scripts/setup.sh builds them)" >&2
  fi
  exit 0
fi
if ((${#missing[@]})); then
  if [ -z "${TODDLER_BIN:-}" ] && [ "$PROFILE" = debug ]; then
    say "building the nodes (first run; later runs reuse the build)"
    bash "$ROOT/launch-scripts/setup.sh" >&2 || die "setup failed"
  fi
  missing=()
  for n in "${NODES[@]}"; do [ -x "$BIN/$n" ] || missing+=("$n"); done
  ((${#missing[@]})) && die "missing node binaries in $BIN: ${missing[*]} (run launch-scripts/setup.sh, or cargo build --release for --release)"
fi
# After a pull or an edit, the binaries would run what was built before.
if [ -z "${TODDLER_BIN:-}" ]; then
  newer="$(find "$ROOT/nodes" "$ROOT/msgs" "$ROOT/sim" "$ROOT/third_party" "$ROOT/Cargo.lock" -newer "$BIN/supervisor" \
    \( -name '*.rs' -o -name '*.msg' -o -name '*.srv' -o -name Cargo.toml -o -name Cargo.lock -o -name '*.urdf' \) \
    -print -quit 2>/dev/null)"
  [ -n "$newer" ] && say "the node binaries in $BIN are older than ${newer#"$ROOT"/}: rebuild them (launch-scripts/setup.sh, or cargo build --release for --release) to run what is checked out" >&2
fi

check_nodes
mkdir -p "$RUN_DIR" || die "cannot create $RUN_DIR"
# Before any node starts: a read-only or full run directory would stop the
# supervisor only after all four are up.
probe="$(mktemp -p "$RUN_DIR" .write-probe.XXXXXX 2>/dev/null)" && rm -f "$probe" \
  || die "cannot write to the run directory $RUN_DIR"

export ROS_DOMAIN_ID="$DOMAIN"
malloc_tcache "$TCACHE"
# The idle-poll helper is forked before this script sets any trap: a signal
# between its fork and its exec then finds no trap of ours to run in it.
source "$ROOT/launch-scripts/lib/idle_poll.sh"
IDLE=""
if ((IDLE_POLL)); then
  if idle_poll_start; then
    IDLE=", idle CPUs poll (a 0 us request on /dev/cpu_dma_latency; --no-idle-poll lets them halt)"
  else
    say "idle CPUs may halt between steps: /dev/cpu_dma_latency is not writable (it needs root); see --help, --no-idle-poll" >&2
  fi
fi
trap 'idle_poll_stop' EXIT

declare -A PID STARTED RESPAWNS
STOPPING=0
# A node's log lines, prefixed with its name. The prefixer ignores SIGINT,
# SIGTERM and SIGHUP (a terminal's Ctrl-C reaches the whole process group): it ends when
# its node's output closes, after the node's last lines, not before them.
# On a terminal, each line first clears the line it lands on: the
# supervisor's progress bar is drawn there (it redraws below at its next tick).
prefix() {
  trap '' INT TERM HUP
  local clear=""
  [ -t 1 ] && clear=$'\r\e[K'
  exec sed -u "s/^/$clear[$1] /"
}
start() {
  local n="$1" pin=()
  args_for "$n"
  [ -n "${CPU_OF[$n]:-}" ] && pin=(taskset -c "${CPU_OF[$n]}")
  if [ "$n" = supervisor ] && [ -t 2 ]; then
    # Its progress bar needs the terminal: stderr unprefixed, its log lines
    # named by the supervisor itself.
    TODDLER_LOG_PREFIX="[$n] " "${pin[@]}" "$BIN/$n" "${ARGS[@]}" > >(prefix "$n") &
  else
    "${pin[@]}" "$BIN/$n" "${ARGS[@]}" > >(prefix "$n") 2> >(prefix "$n" >&2) &
  fi
  PID[$n]=$!
  STARTED[$n]=$SECONDS
  say "started $n (pid ${PID[$n]})"
}

stop_all() {
  STOPPING=1
  local n alive
  for n in "${NODES[@]}"; do [ -n "${PID[$n]:-}" ] && kill -TERM "${PID[$n]}" 2>/dev/null; done
  # The idle-poll helper first (it must not be signalled before its exec),
  # then any node started just before the signal came, not yet in PID.
  idle_poll_stop
  for p in $(jobs -p); do kill -TERM "$p" 2>/dev/null; done
  for _ in $(seq 40); do
    alive=0
    for n in "${NODES[@]}"; do [ -n "${PID[$n]:-}" ] && kill -0 "${PID[$n]}" 2>/dev/null && alive=1; done
    ((alive)) || break
    sleep 0.1
  done
  for n in "${NODES[@]}"; do
    if [ -n "${PID[$n]:-}" ] && kill -0 "${PID[$n]}" 2>/dev/null; then
      say "$n did not stop within 4 s; killing it" >&2
      kill -KILL "${PID[$n]}" 2>/dev/null
    fi
  done
  wait 2>/dev/null
}
on_signal() { say "stopping (signal); run the same command again to resume"; stop_all; exit 130; }
# SIGHUP too: a closed terminal or a dropped ssh session stops the run as
# Ctrl-C does (the nodes take it so as well), rather than orphaning the nodes.
trap on_signal INT TERM HUP

# With a params file the values in effect are the supervisor's to say (its
# "run ...:" line): the file may set any of them.
SETTINGS="seed $SEED, $EPISODES episodes of $SECS s, slopes $SLOPES"
((${#PARAMS_FILES[@]})) && SETTINGS="settings from ${PARAMS_FILES[*]} and the options (the supervisor's second line has them)"
say "run $RUN_ID: $SETTINGS, ROS_DOMAIN_ID=$DOMAIN${NAMESPACE:+, namespace $NAMESPACE}, bags in $RUN_DIR$PLACEMENT$IDLE${GLIBC_TUNABLES:+, GLIBC_TUNABLES=$GLIBC_TUNABLES}"
for n in "${NODES[@]}"; do start "$n"; done

while :; do
  # A node killed by a signal while this script was not in `wait -n` (while
  # it started or restarted a node) is dropped from `wait -n`'s jobs by bash,
  # which keeps its status for `wait PID`: look for one first.
  DONE=""
  for n in "${NODES[@]}"; do
    kill -0 "${PID[$n]}" 2>/dev/null && continue
    wait "${PID[$n]}" 2>/dev/null
    rc=$? DONE="${PID[$n]}"
    break
  done
  if [ -z "$DONE" ]; then
    # bash's own "line N: PID Killed ..." notice is left out (unprefixed);
    # the lines below say it.
    wait -n -p DONE "${PID[@]}" 2>/dev/null
    rc=$?
  fi
  ((STOPPING)) && break
  [ -n "${DONE:-}" ] || continue
  for n in "${NODES[@]}"; do [ "${PID[$n]}" = "$DONE" ] && break; done
  how="exited with code $rc"
  ((rc > 128)) && how="was killed by signal $((rc - 128))"
  if [ "$n" = supervisor ]; then
    stop_all
    # The supervisor is the run (its episodes, its bags): it is not
    # restarted under the other nodes; the same command resumes the run.
    case "$rc" in
      0) say "run complete: $RUN_DIR/summary.jsonl" ;;
      130) say "run stopped before its end; run the same command again to resume" >&2 ;;
      2) say "the supervisor could not start (its parameters or environment)" >&2 ;;
      *) say "supervisor $how; the run stops (run the same command again to resume)" >&2
        rc=1 ;;
    esac
    exit "$rc"
  fi
  if [ "$rc" -eq 0 ]; then
    # A node exits 0 only when asked to stop (SIGINT/SIGTERM): the run stops.
    say "$n stopped on a signal; stopping the run" >&2
    stop_all
    exit 130
  fi
  up=$((SECONDS - STARTED[$n]))
  if ((RESPAWN == 0)) || ((up < 2)) || ((${RESPAWNS[$n]:-0} >= 5)); then
    why="$how"
    ((up < 2)) && why="$why within ${up} s of starting"
    ((${RESPAWNS[$n]:-0} >= 5)) && why="$why after 5 restarts"
    say "$n $why; stopping the run" >&2
    stop_all
    # A node's usage error (exit 2: a parameter it refused) is the run's.
    ((rc == 2)) && exit 2
    exit 1
  fi
  RESPAWNS[$n]=$((${RESPAWNS[$n]:-0} + 1))
  say "$n $how after ${up} s; restarting it (restart ${RESPAWNS[$n]} of 5)" >&2
  start "$n"
done
