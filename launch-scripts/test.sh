#!/usr/bin/env bash
# Sets up everything the tests need (launch-scripts/setup.sh --tests) and runs
# the whole suite: cargo tests of every crate (unit, golden, simulator,
# learner, DDS soak and end-to-end runs of the real binaries through the
# launch scripts), the Cyclone DDS interop harness, and the MCAP validators
# (PyPI mcap + mcap-ros2-support, rosbags, npm @mcap/core + @foxglove/rosmsg2-serialization),
# plus the tests of the patches in the vendored RustDDS, ros2-client and
# Rapier, the humble build, the
# clippy lints and the rustfmt check.
# Ends with one line "all: N passed, M failed"; exits non-zero on any failure.
set -uo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
LOG="$(mktemp -d)"
trap 'rm -rf "$LOG"' EXIT

# Disk: a clean run must fit on a machine with little free space. Cargo's
# incremental caches (~1.5 GB here) only speed up rebuilds after an edit;
# CI never makes one, and a developer can set CARGO_INCREMENTAL=1.
export CARGO_INCREMENTAL="${CARGO_INCREMENTAL:-0}"

bash launch-scripts/setup.sh --tests || { echo "test.sh: setup failed" >&2; exit 1; }

passed=0; failed=0; broken=()
tally() { # name logfile rc
  local p f
  p=$(grep -Eo '([0-9]+) passed' "$2" | awk '{s+=$1} END {print s+0}')
  f=$(grep -Eo '([0-9]+) failed' "$2" | awk '{s+=$1} END {print s+0}')
  if [ "$3" -ne 0 ] && [ "$f" -eq 0 ]; then f=1; fi
  passed=$((passed + p)); failed=$((failed + f))
  [ "$3" -eq 0 ] || broken+=("$1")
  echo "== $1: $p passed, $f failed (exit $3)"
}

echo "== cargo test --workspace"
cargo test --workspace --no-fail-fast 2>&1 | tee "$LOG/cargo.log"
rc=${PIPESTATUS[0]}
grep '^test result:' "$LOG/cargo.log" > "$LOG/cargo.sum"
tally "cargo test" "$LOG/cargo.sum" "$rc"

# A vendored crate's own tests of this project's patches (third_party/README.md),
# in a target directory of its own and without debug info (RustDDS's own dev
# profile has full debug info, ~1 GB); at least one must run.
vendored_tests() { # name crate-dir test-filter
  local name=$1 dir=$2 filter=$3 log="$LOG/$2.log"
  echo "== $name"
  CARGO_TARGET_DIR="$ROOT/target/$dir" CARGO_PROFILE_DEV_DEBUG=0 cargo test --locked \
    --manifest-path "third_party/$dir/Cargo.toml" --lib -- "$filter" 2>&1 | tee "$log"
  local rc=${PIPESTATUS[0]}
  grep '^test result:' "$log" > "$LOG/$dir.sum"
  grep -q ' [1-9][0-9]* passed' "$LOG/$dir.sum" || { echo "no $name ran"; rc=1; }
  tally "$name" "$LOG/$dir.sum" "$rc"
}
# RustDDS: only the patches' tests, as its other tests use multicast.
vendored_tests "rustdds patch tests" rustdds toddler_patch
# ros2-client: its QoS tests, where patch 3's latency budget round-trips
# through RustDDS's QoS.
vendored_tests "ros2-client qos tests" ros2-client qos
# Rapier: the mass matrix on each link's ancestors' DoFs is the dense one.
vendored_tests "rapier3d patch tests" rapier3d toddler_patch

# A one-test gate: runs a cargo command, shows the head of its output and
# counts it as one test. A toolchain component missing from rustup's profile
# (clippy, rustfmt) is reported as not run rather than failed.
gate() { # name component cmd...
  local name=$1 component=$2; shift 2
  echo "== $name: $*"
  if [ -n "$component" ] && ! cargo "$component" --version >/dev/null 2>&1; then
    echo "== $name: cargo $component is not installed with this toolchain, check not run"
    return
  fi
  "$@" > "$LOG/gate.log" 2>&1
  local rc=$?
  head -n 60 "$LOG/gate.log"
  if [ "$rc" -eq 0 ]; then echo "1 passed, 0 failed" > "$LOG/gate.sum"; else echo "0 passed, 1 failed" > "$LOG/gate.sum"; fi
  tally "$name" "$LOG/gate.sum" "$rc"
}

# Humble must stay buildable (24-byte Gids in ros_discovery_info).
gate "humble build" "" cargo check --quiet --no-default-features --features humble \
  -p toddler_nao_sim -p toddler_learner -p toddler_stability -p toddler_supervisor
# Lints on every crate and target, default features (the humble-only lines
# are compiled by the check above, not linted).
gate clippy clippy cargo clippy --quiet --workspace --all-targets -- -D warnings
gate rustfmt fmt cargo fmt --all -- --check

for suite in tests/interop/run.sh tests/bags/selftest.sh; do
  [ -f "$suite" ] || continue
  echo "== $suite"
  bash "$suite" 2>&1 | tee "$LOG/suite.log"
  rc=${PIPESTATUS[0]}
  tail -n 1 "$LOG/suite.log" > "$LOG/suite.sum"
  tally "$suite" "$LOG/suite.sum" "$rc"
done

((${#broken[@]})) && echo "failing suites: ${broken[*]}"
echo "all: $passed passed, $failed failed"
[ "$failed" -eq 0 ]
