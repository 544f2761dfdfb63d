#!/usr/bin/env bash
# Runs all four bag validators on bags or directories of bags.
#   tests/bags/run.sh BAG_OR_DIR... [--sidecar FILE_OR_DIR] [--expect /t=N,...] [--expect-subset]
#                     [--fixed-frame F] [--joint-states-tol TOL] [--namespace NS]
# --sidecar/--expect go to the three decoders; --fixed-frame/--joint-states-tol/--namespace to check_urdf_tf.
# Every validator runs even if an earlier one fails; exit 1 if any failed.
set -uo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
if [[ $# -eq 0 || $1 == -h || $1 == --help ]]; then sed -n '2,6p' "$0" | sed 's/^# \{0,1\}//'; exit 2; fi
"$here/setup.sh" >/dev/null || { echo "run.sh: setup.sh failed" >&2; exit 1; }

common=() urdf=()
while [[ $# -gt 0 ]]; do
  case $1 in
    --sidecar|--expect) common+=("$1" "$2"); shift 2 ;;
    --expect-subset) common+=("$1"); shift ;;
    --fixed-frame|--joint-states-tol|--namespace) urdf+=("$1" "$2"); shift 2 ;;
    -*) echo "run.sh: unknown option $1" >&2; exit 2 ;;
    *) for b in "$1"; do common+=("$b"); urdf+=("$b"); done; shift ;;
  esac
done

py="$here/.venv/bin/python"
failed=0
"$py" "$here/validate_py.py" "${common[@]}" || failed=$((failed + 1))
"$py" "$here/validate_rosbags.py" "${common[@]}" || failed=$((failed + 1))
node "$here/validate.mjs" "${common[@]}" || failed=$((failed + 1))
"$py" "$here/check_urdf_tf.py" "${urdf[@]}" || failed=$((failed + 1))
if [[ $failed -ne 0 ]]; then echo "FAIL run.sh: $failed of 4 validators failed" >&2; exit 1; fi
echo "OK run.sh: all 4 validators passed"
