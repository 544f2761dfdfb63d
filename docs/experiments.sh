#!/usr/bin/env bash
# The two experiments of SPEC section 6 at the paper's scale, in process
# (`episodes_inprocess` gives the DDS run's AR and θ bit for bit; see
# results/benchmarks.md), as many runs at a time as there are CPUs:
#   experiment 1: 10 seeds on flat ground from the initial θ, until the
#                 learner converges or reaches its cap (300 episodes);
#   experiment 2: 5 runs uphill (0.01 .. 0.08 rad) and 5 downhill, the slope
#                 steeper every 40 episodes, from the initial θ (our best flat
#                 solution, see results/learning.md);
#   control:      the same θ on every slope from -0.08 to +0.08, 10 episodes
#                 each, with the same exploration but no update (min_episodes
#                 never reached): what the slope does without learning.
# Then writes the figures and tables (docs/figures.sh) next to the summaries.
#   docs/experiments.sh [--episode-secs S] [--max-episodes N] [OUT]
#                                    default OUT: docs/results/experiments
#   --episode-secs S   episode length (default 30, the paper's)
#   --max-episodes N   cap every run at N episodes (a quick check of the
#                      whole pipeline; the slope runs then end early)
# Deterministic: the same command gives the same summaries. TODDLER_BIN=DIR
# uses the episodes_inprocess in DIR instead of building target/release's.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
SECS=30 CAP="" OUT="$ROOT/docs/results/experiments"
die() { echo "experiments.sh: $*" >&2; exit 2; }
while (($#)); do
  case "$1" in
    --episode-secs) [[ "${2-}" =~ ^[0-9]+([.][0-9]+)?$ ]] || die "--episode-secs needs seconds, got '${2-}'"
      SECS="$2"; shift 2 ;;
    --max-episodes) [[ "${2-}" =~ ^[1-9][0-9]*$ ]] || die "--max-episodes needs a number of episodes, got '${2-}'"
      CAP="$2"; shift 2 ;;
    -h|--help) sed -n '2,/^set /{/^#/s/^# \{0,1\}//p}' "$0"; exit 0 ;;
    -*) die "unknown option '$1' (see --help)" ;;
    *) OUT="$1"; shift ;;
  esac
done
mkdir -p "$OUT"
if [ -n "${TODDLER_BIN:-}" ]; then
  BIN="$TODDLER_BIN/episodes_inprocess"
else
  cargo build --release -q -p toddler_inprocess --manifest-path "$ROOT/Cargo.toml"
  BIN="$ROOT/target/release/episodes_inprocess"
fi
# After each run's own options: the runner takes the last --episodes given.
EXTRA="--episode-secs $SECS${CAP:+ --episodes $CAP}"
{
  for s in $(seq 1 10); do echo "exp1_seed$s --seed $s --episodes 1000"; done
  for s in $(seq 1 5); do
    echo "exp2_up_seed$s --seed $s --slopes 0.01:0.08:0.01 --episodes-per-slope 40 --episodes 320"
    echo "exp2_down_seed$s --seed $s --slopes -0.01:-0.08:-0.01 --episodes-per-slope 40 --episodes 320"
  done
  for s in $(seq 1 5); do
    echo "exp2_control_seed$s --seed $s --slopes -0.08:0.08:0.01 --episodes-per-slope 10 --episodes 170 --learner-param min_episodes:=1000000"
  done
} | sed "s/\$/ $EXTRA/" | OUT="$OUT" xargs -P "$(nproc)" -L 1 sh -c '
  name=$1; shift
  "$0" --summary "$OUT/$name.jsonl" "$@" > "$OUT/$name.log" 2>&1 || { echo "$name failed: see $OUT/$name.log" >&2; exit 255; }
  gzip -f "$OUT/$name.jsonl"
  grep "^total: " "$OUT/$name.log" | sed "s/^/$name: /"
' "$BIN"
"$ROOT/docs/figures.sh" --out "$OUT" --no-per-run "$OUT"/exp1_*.jsonl.gz "$OUT"/exp2_up_*.jsonl.gz \
  "$OUT"/exp2_down_*.jsonl.gz | tee "$OUT/tables.md"
"$ROOT/docs/figures.sh" --out "$OUT" --tables-only "$OUT"/exp2_control_*.jsonl.gz | tee "$OUT/control_tables.md"
