#!/usr/bin/env bash
# Every benchmark of the project, one `name: value unit` line per figure on
# stdout (nothing else); progress and logs go to stderr.
#
#   launch-scripts/bench.sh                  build release binaries, run everything
#   launch-scripts/bench.sh --episodes 5     episodes per end-to-end run (default 5)
#   launch-scripts/bench.sh --episode-secs 30  their length, simulated s (default 30)
#   launch-scripts/bench.sh --no-build       reuse target/release as it is
#   launch-scripts/bench.sh --only sim,controller,lockstep,episodes,parallel
#   launch-scripts/bench.sh --only learning  100 default flat-ground episodes (AR, GAR,
#                                            distance per episode on stderr; ~40 s)
#
# Figures (docs/results/benchmarks.md says how each is measured):
#   load_avg_1m_start / load_avg_1m_end       machine load around the run (2 cores)
#   sim_step_us_p50 / _p99, sim_rtf           target/release/sim_bench (physics only, standing)
#   controller_step_us_p50 / _p99             target/release/controller_bench (CPG + actor)
#   lockstep_rtt_*                            target/release/lockstep_peer bench (two processes, DDS),
#                                             placement left to the kernel (they land on both CPUs)
#   lockstep_rtt_1cpu_*                       the same, both processes on the first CPU (taskset), as
#                                             learn.sh places nao_sim and the learner
#   lockstep_rtt_inline_1cpu_*                the 1cpu bench with both processes' RustDDS event loops on
#                                             their main threads (dds_inline_event_loop, RustDDS patch 6)
#   lockstep_rtt_idlepoll_*                   the first again (both CPUs) while idle CPUs poll (a 0 us
#                                             request on /dev/cpu_dma_latency, as learn.sh holds by default)
#   idle_poll_available                       1 if that request could be held (root), else 0: the
#                                             idle-poll figures then equal the others
#   malloc_tcache_count                       glibc's per-thread malloc cache depth every process of
#                                             the bench runs with (lib/malloc.sh, as learn.sh's nodes)
#   episode_rtf_dds                           learn.sh --release, N × 30 s flat episodes, seed 1:
#                                             median over episodes of simulated s / wall_secs
#   episode_rtf_dds_norecord                  the same with --no-record
#   episode_rtf_dds_noidlepoll                the same with --no-idle-poll (idle CPUs may halt; placed as
#                                             learn.sh always places them)
#   episode_rtf_dds_threaded                  the same with every node's event loop on a thread of its own
#                                             (dds_inline_event_loop:=false from a params file)
#   episode_rtf_inprocess                     episodes_inprocess, the same episodes, no DDS
#   episode_rtf_inprocess_record              episodes_inprocess --record (CDR + MCAP in process)
#   dds_overhead_ratio                        median wall per episode DDS / in-process
#   dds_overhead_ratio_norecord               the same, both without recording
#   dds_cost_per_step_us                      median over episodes of (wall_dds − wall_inproc) / steps
#                                             (DDS run as launched: recording; in-process: none)
#   dds_cost_per_step_us_norecord             DDS --no-record vs in-process: the transport alone
#   dds_cost_per_step_us_both_record          DDS vs in-process --record: recorder's DDS side
#   episode_step_us_p50_dds / _p99_dds        a control step's wall time as nao_sim lives it (physics,
#                                             publishing, the wait for both answers), all steps of the run
#   episode_step_us_p50_dds_norecord          the same with --no-record
#   episode_step_us_p50_dds_noidlepoll        the same with --no-idle-poll
#   episode_step_us_p50_inprocess / _p99_...  the same Stepper in process (episodes_inprocess)
#   dds_cost_per_step_us_p50                  episode_step_us_p50_dds − episode_step_us_p50_inprocess
#   dds_cost_per_step_us_p50_noidlepoll       the same for the --no-idle-poll run
#   bag_bytes_per_episode                     mean size of the DDS run's MCAP files
#   recording_overhead_pct                    (median wall DDS / median wall DDS --no-record − 1) · 100
#   inprocess_dds_identical_episodes          episodes whose episode, AR, GAR, accepted, θ, distance, steps
#                                             and fell are bit-equal in DDS, DDS --no-record, DDS
#                                             --no-idle-poll and in-process
#   runs_j2_episode_rtf                       runs.sh -j 2 --seeds 1,2 (each run pinned to a CPU of its own),
#                                             the same episodes: median over both runs' episodes
#   runs_j2_sim_s_per_wall_s                  that runs.sh: simulated s of both runs / its wall time (with start-up)
#   runs_j2_nopin_episode_rtf                 the same runs.sh with --no-pin
#   learning_ar_first10 / _last10, learning_distance_first10 / _last10, learning_updates, learning_falls
#                                             (--only learning, or add it to --only)
# ROS_DOMAIN_ID 60–68 are used (override the base with BENCH_DOMAIN_BASE).
set -uo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
die() { echo "bench.sh: $*" >&2; exit 2; }
log() { echo "[bench] $*" >&2; }
source "$ROOT/launch-scripts/lib/args.sh"

EPISODES=5 SECS=30 BUILD=1 ONLY="sim,controller,lockstep,episodes,parallel" BASE="${BENCH_DOMAIN_BASE:-60}"
while (($#)); do
  case "$1" in
    --episodes) [[ "${2-}" =~ ^[1-9][0-9]*$ ]] || die "--episodes needs a positive integer"; EPISODES="$2"; shift ;;
    --episode-secs) num_in "${2-}" 0.01 3600 || die "--episode-secs needs a number of seconds in [0.01, 3600] (no leading zeros), got '${2-}'"; SECS="$2"; shift ;;
    --no-build) BUILD=0 ;;
    --only) ONLY="${2-}"; shift ;;
    -h|--help) sed -n '2,/^[^#]/{/^#/s/^# \{0,1\}//p}' "$0"; exit 0 ;;
    *) die "unknown option '$1' (see --help)" ;;
  esac
  shift
done
IFS=',' read -ra parts <<< "$ONLY"
((${#parts[@]})) || die "--only needs a comma list of: sim,controller,lockstep,episodes,parallel,learning"
for p in "${parts[@]}"; do
  [[ "$p" =~ ^(sim|controller|lockstep|episodes|parallel|learning)$ ]] ||
    die "--only: unknown benchmark '$p' (sim, controller, lockstep, episodes, parallel, learning)"
done
want() { [[ ",$ONLY," == *",$1,"* ]]; }
BIN="$ROOT/target/release"
load1() { cut -d' ' -f1 /proc/loadavg; }
emit() { printf '%s: %s %s\n' "$1" "$2" "$3"; }
# Passes through a benchmark's `name: value unit` lines, everything else to stderr.
figures() { while IFS= read -r line; do
  if [[ "$line" =~ ^[A-Za-z0-9_.]+:\ [-+0-9.eE]+\ [^\ ]+$ ]]; then echo "$line"; else echo "  $line" >&2; fi
done; }

if ((BUILD)); then
  log "building release binaries (cargo build --release --workspace --bins)"
  (cd "$ROOT" && cargo build --release --workspace --bins) >&2 || die "release build failed"
fi
for b in sim_bench controller_bench lockstep_peer nao_sim learner stability_indicator supervisor episodes_inprocess; do
  [ -x "$BIN/$b" ] || die "missing $BIN/$b (run without --no-build)"
done

WORK="$(mktemp -d /tmp/toddler-bench.XXXXXX)"
# Only in this shell: a copy forked for the idle-poll helper, signalled
# before its exec, would run the trap too.
# A run whose episodes differ from the in-process ones leaves its logs, bags
# and summaries behind for a look (`$WORK/KEEP` says why).
trap '[ "$BASHPID" = "$$" ] && if [ -e "$WORK/KEEP" ]; then echo "[bench] kept $WORK: $(cat "$WORK/KEEP")" >&2; else rm -rf "$WORK"; fi' EXIT
emit load_avg_1m_start "$(load1)" load
source "$ROOT/launch-scripts/lib/idle_poll.sh"
if idle_poll_possible; then emit idle_poll_available 1 bool; else emit idle_poll_available 0 bool; fi
# Every process of the bench, in process and over DDS alike, with the malloc
# cache learn.sh gives its nodes.
source "$ROOT/launch-scripts/lib/malloc.sh"
malloc_tcache "$MALLOC_TCACHE_DEFAULT"
emit malloc_tcache_count "$(grep -oE 'glibc.malloc.tcache_count=[0-9]+' <<< "${GLIBC_TUNABLES:-}" | cut -d= -f2 || echo 7)" blocks

if want sim; then
  log "sim_bench (30 s standing episode, physics only)"
  "$BIN/sim_bench" 2>&2 | figures
fi
if want controller; then
  log "controller_bench (CPG + actor per control step)"
  "$BIN/controller_bench" 2>&2 | figures
fi
if want lockstep; then
  log "lockstep_peer bench (two processes, 2 × 20000 round trips, ROS_DOMAIN_ID=$BASE)"
  ROS_DOMAIN_ID="$BASE" "$BIN/lockstep_peer" bench 2>&2 | figures
  if command -v taskset >/dev/null && (($(nproc) > 1)); then
    first_cpu="$(taskset -pc $$ | sed 's/.*: *//; s/[-,].*//')"
    log "lockstep_peer bench, both processes on CPU $first_cpu"
    ROS_DOMAIN_ID="$BASE" taskset -c "$first_cpu" "$BIN/lockstep_peer" bench 2>&2 | figures | sed 's/^lockstep_rtt_/lockstep_rtt_1cpu_/'
    log "lockstep_peer bench, both processes on CPU $first_cpu, event loops on their main threads"
    ROS_DOMAIN_ID="$BASE" taskset -c "$first_cpu" "$BIN/lockstep_peer" bench --ros-args -p dds_inline_event_loop:=true 2>&2 \
      | figures | sed 's/^lockstep_rtt_/lockstep_rtt_inline_1cpu_/'
  fi
  log "lockstep_peer bench while idle CPUs poll"
  idle_poll_start
  ROS_DOMAIN_ID="$BASE" "$BIN/lockstep_peer" bench 2>&2 | figures | sed 's/^lockstep_rtt_/lockstep_rtt_idlepoll_/'
  idle_poll_stop
fi

if want episodes; then
  run_dds() { # name domain extra-args...
    local name="$1" domain="$2"; shift 2
    log "DDS run '$name': $EPISODES × $SECS s, seed 1, ROS_DOMAIN_ID=$domain $*"
    "$ROOT/launch-scripts/learn.sh" --release --no-respawn --seed 1 --episodes "$EPISODES" --episode-secs "$SECS" \
      --bags "$WORK" --run-id "$name" --domain "$domain" "$@" > "$WORK/$name.log" 2>&1 \
      || { tail -20 "$WORK/$name.log" >&2; die "DDS run '$name' failed (log above)"; }
  }
  run_dds dds $((BASE + 1))
  run_dds dds_norecord $((BASE + 2)) --no-record
  run_dds dds_noidlepoll $((BASE + 3)) --no-idle-poll
  printf '/**:\n  ros__parameters:\n    dds_inline_event_loop: false\n' > "$WORK/threaded.yaml"
  run_dds dds_threaded $((BASE + 8)) --params-file "$WORK/threaded.yaml"
  log "in-process runs: $EPISODES × $SECS s, seed 1 (with and without recording)"
  "$BIN/episodes_inprocess" --episodes "$EPISODES" --episode-secs "$SECS" --seed 1 \
    --summary "$WORK/inproc.jsonl" > "$WORK/inproc.out"
  rc=$?
  cat "$WORK/inproc.out" >&2
  ((rc == 0)) || die "in-process run failed"
  mkdir -p "$WORK/inproc_bags"
  "$BIN/episodes_inprocess" --episodes "$EPISODES" --episode-secs "$SECS" --seed 1 \
    --summary "$WORK/inproc_record.jsonl" --record "$WORK/inproc_bags" >&2 || die "in-process run (record) failed"
  python3 - "$WORK" <<'EOF'
import json, os, re, statistics, sys
w = sys.argv[1]
rows = lambda f: [json.loads(l) for l in open(os.path.join(w, f)) if l.strip()]
dds, dnr, dnp = rows("dds/summary.jsonl"), rows("dds_norecord/summary.jsonl"), rows("dds_noidlepoll/summary.jsonl")
dth = rows("dds_threaded/summary.jsonl")
inp, inr = rows("inproc.jsonl"), rows("inproc_record.jsonl")
P = 0.01  # control period, s
med = statistics.median
rtf = lambda rs: med(r["steps"] * P / r["wall_secs"] for r in rs)
wall = lambda rs: med(r["wall_secs"] for r in rs)
out = []
out.append(("episode_rtf_dds", rtf(dds), "x"))
out.append(("episode_rtf_dds_norecord", rtf(dnr), "x"))
out.append(("episode_rtf_dds_noidlepoll", rtf(dnp), "x"))
out.append(("episode_rtf_dds_threaded", rtf(dth), "x"))
out.append(("episode_rtf_inprocess", rtf(inp), "x"))
out.append(("episode_rtf_inprocess_record", rtf(inr), "x"))
out.append(("episode_wall_s_dds", wall(dds), "s"))
out.append(("episode_wall_s_inprocess", wall(inp), "s"))
out.append(("dds_overhead_ratio", wall(dds) / wall(inp), "x"))
out.append(("dds_overhead_ratio_norecord", wall(dnr) / wall(inp), "x"))
cost = lambda a, b: med((x["wall_secs"] - y["wall_secs"]) / x["steps"] * 1e6 for x, y in zip(a, b))
out.append(("dds_cost_per_step_us", cost(dds, inp), "us"))
out.append(("dds_cost_per_step_us_norecord", cost(dnr, inp), "us"))
out.append(("dds_cost_per_step_us_both_record", cost(dds, inr), "us"))
bags = [os.path.getsize(os.path.join(w, "dds", r["bag"])) for r in dds if r["bag"]]
out.append(("bag_bytes_per_episode", statistics.mean(bags) if bags else 0, "bytes"))
out.append(("recording_overhead_pct", (wall(dds) / wall(dnr) - 1) * 100, "%"))
out.append(("recording_overhead_pct_inprocess", (wall(inr) / wall(inp) - 1) * 100, "%"))
def step_wall(f):
    """(p50, p99) of nao_sim's "step wall time" line (the Stepper's, in process);
    None if the log has none (nao_sim's info log filtered out by RUST_LOG)."""
    m = re.findall(r"step wall time p50 (\d+) us, p99 (\d+) us", open(os.path.join(w, f)).read())
    if not m:
        print(f"[bench] no 'step wall time' line in {f}: its step figures are left out", file=sys.stderr)
        return None
    return tuple(map(float, m[-1]))
sd, sn, sp, st, si = (
    step_wall(f) for f in ("dds.log", "dds_norecord.log", "dds_noidlepoll.log", "dds_threaded.log", "inproc.out")
)
if sd:
    out.append(("episode_step_us_p50_dds", sd[0], "us"))
    out.append(("episode_step_us_p99_dds", sd[1], "us"))
if sn:
    out.append(("episode_step_us_p50_dds_norecord", sn[0], "us"))
if sp:
    out.append(("episode_step_us_p50_dds_noidlepoll", sp[0], "us"))
if st:
    out.append(("episode_step_us_p50_dds_threaded", st[0], "us"))
if si:
    out.append(("episode_step_us_p50_inprocess", si[0], "us"))
    out.append(("episode_step_us_p99_inprocess", si[1], "us"))
if sd and si:
    out.append(("dds_cost_per_step_us_p50", sd[0] - si[0], "us"))
if sp and si:
    out.append(("dds_cost_per_step_us_p50_noidlepoll", sp[0] - si[0], "us"))
if st and si:
    out.append(("dds_cost_per_step_us_p50_threaded", st[0] - si[0], "us"))
key = lambda r: (r["episode"], r["steps"], r["ar"], r["gar"] if r["gar"] == r["gar"] else None, r["accepted"], r["theta"], r["distance"], r["fell"])
same = sum(key(a) == key(b) == key(c) == key(d) for a, b, c, d in zip(dds, dnr, dnp, inp))
out.append(("inprocess_dds_identical_episodes", same, f"of_{len(dds)}"))
runs = {"dds": dds, "dds_norecord": dnr, "dds_noidlepoll": dnp}
differ = [f"{n} episode {a['episode']}" for n, rs in runs.items() for a, b in zip(rs, inp) if key(a) != key(b)]
differ += [f"{n} has {len(rs)} rows" for n, rs in runs.items() if len(rs) != len(inp)]
if differ:
    with open(os.path.join(w, "KEEP"), "w") as f:
        f.write("differs from in process: " + ", ".join(differ))
for name, v, unit in out:
    print(f"{name}: {v:.6g} {unit}" if isinstance(v, float) else f"{name}: {v} {unit}")
EOF
  [ $? -eq 0 ] || die "summary statistics failed"
fi
if want parallel; then
  run_j2() { # name domain-base extra-args...
    local name="$1" base="$2"; shift 2
    log "runs.sh -j 2 --seeds 1,2 '$name': $EPISODES × $SECS s each, ROS_DOMAIN_ID=$base,$((base + 1)) $*"
    local t0; t0=$(date +%s.%N)
    "$ROOT/launch-scripts/runs.sh" -j 2 --seeds 1,2 --domain-base "$base" --bags "$WORK/$name" "$@" \
      --release --no-respawn --episodes "$EPISODES" --episode-secs "$SECS" > "$WORK/$name.log" 2>&1 \
      || { tail -20 "$WORK/$name.log" >&2; die "runs.sh '$name' failed (log above)"; }
    echo "$t0 $(date +%s.%N)" > "$WORK/$name/wall"
  }
  run_j2 j2 $((BASE + 4))
  run_j2 j2_nopin $((BASE + 6)) --no-pin
  python3 - "$WORK" <<'EOF'
import json, os, statistics, sys
w = sys.argv[1]
P = 0.01  # control period, s
def rows(name):
    return [json.loads(l) for s in ("seed1", "seed2") for l in open(os.path.join(w, name, s, "summary.jsonl")) if l.strip()]
rtf = lambda rs: statistics.median(r["steps"] * P / r["wall_secs"] for r in rs)
t0, t1 = map(float, open(os.path.join(w, "j2", "wall")).read().split())
print(f"runs_j2_episode_rtf: {rtf(rows('j2')):.6g} x")
print(f"runs_j2_sim_s_per_wall_s: {sum(r['steps'] * P for r in rows('j2')) / (t1 - t0):.6g} x")
print(f"runs_j2_nopin_episode_rtf: {rtf(rows('j2_nopin')):.6g} x")
EOF
  [ $? -eq 0 ] || die "parallel-run statistics failed"
fi
if want learning; then
  log "learning: 100 default flat-ground episodes of 30 s, seed 1, in process (per-episode AR, GAR, distance on stderr)"
  "$BIN/episodes_inprocess" --episodes 100 --episode-secs 30 --seed 1 > "$WORK/learning.txt" 2>&2 || die "episodes_inprocess failed"
  sed 's/^/  /' "$WORK/learning.txt" >&2
  python3 - "$WORK/learning.txt" <<'EOF2'
import statistics, sys
rows = [l.split() for l in open(sys.argv[1]) if l.split() and l.split()[0].isdigit()]
ar = [float(r[1]) for r in rows]; dist = [float(r[4]) for r in rows]
print(f"learning_ar_first10: {statistics.fmean(ar[:10]):.4f} reward")
print(f"learning_ar_last10: {statistics.fmean(ar[-10:]):.4f} reward")
print(f"learning_distance_first10: {statistics.fmean(dist[:10]):.4f} m")
print(f"learning_distance_last10: {statistics.fmean(dist[-10:]):.4f} m")
print(f"learning_updates: {sum(r[3] == 'true' for r in rows)} episodes")
print(f"learning_falls: {sum(r[5] == 'true' for r in rows)} episodes")
EOF2
fi
emit load_avg_1m_end "$(load1)" load
