#!/usr/bin/env bash
# Installs the bag validators' third-party decoders, idempotently:
# - Python venv tests/bags/.venv with the exact pins of requirements.txt
# - npm packages of package.json/package-lock.json into tests/bags/node_modules (npm ci)
# Re-running is a no-op unless requirements.txt or package-lock.json changed.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
cd "$here"

need() { command -v "$1" >/dev/null 2>&1 || { echo "setup.sh: '$1' not found; install it first ($2)" >&2; exit 1; }; }
need python3 "Python >= 3.10 with the venv module"
need node "Node.js >= 18"
need npm "npm, shipped with Node.js"

hash_of() { sha256sum "$@" | sha256sum | cut -d' ' -f1; }

py_stamp=.venv/.toddler-requirements.sha256
py_hash="$(hash_of requirements.txt)"
if [[ ! -x .venv/bin/python || ! -f $py_stamp || "$(cat "$py_stamp")" != "$py_hash" ]]; then
  echo "setup.sh: creating .venv from requirements.txt" >&2
  rm -rf .venv
  python3 -m venv .venv
  .venv/bin/python -m pip install --quiet --disable-pip-version-check --no-input -r requirements.txt
  .venv/bin/python -c "import mcap, mcap_ros2, rosbags, zstandard" # fail here, not in a validator
  echo "$py_hash" > "$py_stamp"
fi

js_stamp=node_modules/.toddler-package-lock.sha256
js_hash="$(hash_of package.json package-lock.json)"
if [[ ! -f $js_stamp || "$(cat "$js_stamp")" != "$js_hash" ]]; then
  echo "setup.sh: npm ci into node_modules" >&2
  # No install scripts are needed by these packages (pure JS + bundled wasm).
  npm ci --ignore-scripts --no-audit --no-fund --loglevel=error
  node --input-type=module -e "await import('@mcap/core'); await import('@mcap/support'); await import('@foxglove/rosmsg'); await import('@foxglove/rosmsg2-serialization')"
  echo "$js_hash" > "$js_stamp"
fi
echo "setup.sh: decoders ready ($(.venv/bin/python -c 'import importlib.metadata as m; print(" ".join(f"{p}=={m.version(p)}" for p in ["mcap","mcap-ros2-support","rosbags"]))'); $(node -p "['@mcap/core','@foxglove/rosmsg','@foxglove/rosmsg2-serialization'].map(p=>p+'@'+require('./node_modules/'+p+'/package.json').version).join(' ')"))" >&2
