#!/usr/bin/env bash
# Creates tests/interop/.venv with the PyPI cyclonedds wheel (it ships its own
# libddsc, so no Debian packages are needed). Idempotent: a venv that already
# imports the pinned version is left alone.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
venv="$here/.venv"
want="11.0.1"
py="${PYTHON:-python3.11}"
command -v "$py" >/dev/null || py=python3
if [ -x "$venv/bin/python" ] && "$venv/bin/python" -c "import cyclonedds, importlib.metadata as m; assert m.version('cyclonedds') == '$want'" 2>/dev/null; then
  exit 0
fi
"$py" -m venv "$venv"
"$venv/bin/python" -m pip install --quiet --upgrade pip
"$venv/bin/python" -m pip install --quiet "cyclonedds==$want"
"$venv/bin/python" -c "import cyclonedds; print('cyclonedds', cyclonedds.__version__ if hasattr(cyclonedds, '__version__') else '$want', 'ready in $venv')"
