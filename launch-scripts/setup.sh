#!/usr/bin/env bash
# Installs what toddler needs on a fresh Debian 12 machine and builds it.
#   launch-scripts/setup.sh          system packages + build the nodes
#   launch-scripts/setup.sh --tests  also the Python venvs and npm packages
#                                    the interop and bag tests use
# Idempotent: a second run only checks.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
WITH_TESTS=0
for a in "$@"; do
  case "$a" in
    --tests) WITH_TESTS=1 ;;
    -h|--help) sed -n '2,7p' "$0"; exit 0 ;;
    *) echo "setup.sh: unknown option '$a' (allowed: --tests)" >&2; exit 2 ;;
  esac
done

say() { echo "[setup] $*"; }

# Debian packages: a C toolchain and pkg-config for -sys crates (zstd), iproute2
# for the network-namespace tests, python3-venv for the test venvs.
need=()
for p in build-essential pkg-config iproute2 python3-venv; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || need+=("$p")
done
if ((${#need[@]})); then
  say "installing Debian packages: ${need[*]}"
  SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO="sudo"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq "${need[@]}"
fi

command -v cargo >/dev/null || { echo "setup.sh: cargo not found: install Rust (rustup) first" >&2; exit 1; }
command -v node >/dev/null || { [ "$WITH_TESTS" = 0 ] || { echo "setup.sh: node (Node.js 20) not found" >&2; exit 1; }; }

# A clean checkout with the tests set up took 2.4 GB (target/, the venvs,
# the npm packages); say so before a build fails half-way for want of it.
target="${CARGO_TARGET_DIR:-$ROOT/target}"
d="$target"
while [ ! -d "$d" ]; do d="$(dirname "$d")"; done
free_mb=$(df -Pm "$d" 2> /dev/null | awk 'NR == 2 {print $4}') || free_mb=""
if [ -n "$free_mb" ] && [ "$free_mb" -lt 3000 ] && [ ! -d "$target/debug" ]; then
  say "warning: only $free_mb MB free for $target; a first build with the tests needs about 2400 MB"
fi

say "building the workspace (first build takes several minutes)"
cargo build --workspace --bins --quiet

if [ "$WITH_TESTS" = 1 ]; then
  for s in tests/interop/setup.sh tests/bags/setup.sh; do
    [ -x "$s" ] || [ -f "$s" ] || continue
    say "running $s"
    bash "$s"
  done
fi
say "done"
