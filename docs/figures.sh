#!/usr/bin/env bash
# Plots a run (or several) from its summary.jsonl into docs/results/:
#   docs/figures.sh bags/seed1 [bags/seed2 ...]
# Installs matplotlib into docs/.venv on first use.
set -euo pipefail
HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
if [ ! -x "$HERE/.venv/bin/python" ] || ! cmp -s "$HERE/requirements.txt" "$HERE/.venv/requirements.txt"; then
  python3 -m venv "$HERE/.venv"
  "$HERE/.venv/bin/pip" install -q -r "$HERE/requirements.txt"
  cp "$HERE/requirements.txt" "$HERE/.venv/requirements.txt"
fi
exec "$HERE/.venv/bin/python" "$HERE/figures.py" --out "$HERE/results" "$@"
