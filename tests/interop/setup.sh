#!/usr/bin/env bash
# Creates tests/interop/.venv with the exact pins of requirements.txt: the PyPI
# cyclonedds wheel (it ships its own libddsc, so no Debian packages are needed)
# and rosbags. Idempotent: re-running is a no-op unless requirements.txt changed.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
venv="$here/.venv"
py="${PYTHON:-python3.11}"
command -v "$py" >/dev/null || py=python3
stamp="$venv/.toddler-requirements.sha256"
want="$(sha256sum "$here/requirements.txt" | cut -d' ' -f1)"
if [ -x "$venv/bin/python" ] && [ -f "$stamp" ] && [ "$(cat "$stamp")" = "$want" ]; then
  exit 0
fi
rm -rf "$venv"
"$py" -m venv "$venv"
"$venv/bin/python" -m pip install --quiet --disable-pip-version-check --no-input -r "$here/requirements.txt"
"$venv/bin/python" -c "import cyclonedds, rosbags.typesys" # fail here, not in the peer
echo "$want" > "$stamp"
echo "interop venv ready in $venv"
