#!/usr/bin/env bash
# Cyclone DDS interop harness, one command: sets up the venv, builds the Rust
# interop node, runs it and the Python Cyclone peer on loopback (unicast-peer
# Cyclone config, private ROS_DOMAIN_ID), kills everything it started, and
# ends with "N passed, M failed"; exit status non-zero on any failure.
set -uo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
root="$(cd "$here/../.." && pwd)"

fail() { echo "interop: $*" >&2; echo "0 passed, 1 failed"; exit 1; }

"$here/setup.sh" >/dev/null || fail "setup.sh failed"
# The whole workspace's binaries, as setup.sh builds them (a no-op after it):
# `-p toddler_kit` alone would resolve other features and build a second
# copy of the dependencies.
cargo build --quiet --manifest-path "$root/Cargo.toml" --workspace --bins || fail "cargo build failed"
target="${CARGO_TARGET_DIR:-$root/target}"
node_bin="$target/debug/interop_node"

# In 192..=195, so that it and the two below (D - 2, D + 1) stay in 190..=196:
# the kit's tests use 10..=99, the learner's 100..=189, the end-to-end tests
# 197..=232, and suites run side by side do not meet.
export ROS_DOMAIN_ID="${INTEROP_DOMAIN_ID:-$(( 192 + ($$ * 7 + RANDOM) % 4 ))}"
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
export CYCLONEDDS_URI="file://$here/cyclone-lo-unicast.xml"
export INTEROP_NS=/interop INTEROP_NODE=interop_node
export INTEROP_RUN_DOMAIN=$(( ROS_DOMAIN_ID < 232 ? ROS_DOMAIN_ID + 1 : ROS_DOMAIN_ID - 1 ))  # check (g): a short learn.sh run of its own
# check (i): one more, away from (h)'s Cyclone `episode` writer, which would
# stop a later run there as "another run".
export INTEROP_FAULT_DOMAIN=$(( ROS_DOMAIN_ID >= 2 ? ROS_DOMAIN_ID - 2 : ROS_DOMAIN_ID + 2 ))

log="$(mktemp)"
"$node_bin" --ros-args -r __ns:=$INTEROP_NS -r __node:=$INTEROP_NODE >"$log" 2>&1 &
node_pid=$!
# The supervisor beside it, for check (f): its recorder's readers must be
# listed under it in ros_discovery_info. Alone it only waits for nao_sim.
sup_dir="$(mktemp -d)"
"$target/debug/supervisor" --ros-args -p "bags_dir:=$sup_dir" -p progress:=false >"$sup_dir/log" 2>&1 &
sup_pid=$!
export INTEROP_RECORDER_NODE=supervisor
cleanup() {
  kill "$node_pid" "$sup_pid" 2>/dev/null
  wait "$node_pid" "$sup_pid" 2>/dev/null
  rm -rf "$log" "$sup_dir"
}
trap cleanup EXIT INT TERM

echo "interop: ROS_DOMAIN_ID=$ROS_DOMAIN_ID, Rust node pid $node_pid, Cyclone config $CYCLONEDDS_URI"
(cd "$here" && "$here/.venv/bin/python" peer.py)
rc=$?
if [ $rc -ne 0 ]; then
  echo "--- Rust interop node log ---"; tail -n 20 "$log"
  echo "--- supervisor log ---"; tail -n 10 "$sup_dir/log"
fi
exit $rc
