#!/usr/bin/env bash
# Proves the bag validators: a sample episode written by the real writer
# (nodes/bag/examples/sample_episode.rs) must pass all four with its sidecar and
# exact counts, and faulty copies/bags (negative controls) must make them fail.
# Also checks the shipped Foxglove/Lichtblick layouts against the sample bag.
#   tests/bags/selftest.sh [--steps N] [--keep DIR]
# Prints "N passed, M failed"; exits 1 if anything failed.
set -uo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
root="$(cd "$here/../.." && pwd)"
steps=250
keep=""
while [[ $# -gt 0 ]]; do
  case $1 in
    --steps) steps=$2; shift 2 ;;
    --keep) keep=$2; shift 2 ;;
    *) echo "usage: selftest.sh [--steps N] [--keep DIR]" >&2; exit 2 ;;
  esac
done

"$here/setup.sh" || { echo "selftest: setup.sh failed"; exit 1; }
if [[ -n $keep ]]; then tmp=$keep; rm -rf "$tmp"; mkdir -p "$tmp"; else tmp="$(mktemp -d)"; trap 'rm -rf "$tmp"' EXIT; fi
py="$here/.venv/bin/python"
pass=0 fail=0

ok() { pass=$((pass + 1)); echo "  pass  $1"; }
ko() { fail=$((fail + 1)); echo "  FAIL  $1"; sed 's/^/        | /' "$tmp/last.log" | head -n 12; }
# must_pass NAME CMD...: CMD must exit 0
must_pass() { local n=$1; shift; if "$@" >"$tmp/last.log" 2>&1; then ok "$n"; else ko "$n"; fi; }
# must_fail NAME CMD...: CMD must exit non-zero with a FAIL message (a crash without one does not count)
must_fail() {
  local n=$1; shift
  if "$@" >"$tmp/last.log" 2>&1; then ko "$n (validator accepted a faulty input)"
  elif grep -q "FAIL" "$tmp/last.log"; then ok "$n -> $(grep -m1 FAIL "$tmp/last.log" | cut -c1-150)"
  else ko "$n (failed without a FAIL message)"; fi
}

echo "== building and writing the sample episode ($steps steps) and the negative-control bags"
# The workspace's examples, as `cargo test --workspace` builds them (a no-op
# after it): `-p toddler_bag` alone would resolve other features and build a
# second copy of the dependencies.
examples="${CARGO_TARGET_DIR:-$root/target}/debug/examples"
(cd "$root" && cargo build -q --workspace --examples \
  && "$examples/sample_episode" "$tmp/good" --steps "$steps" \
  && "$examples/negative_bags" "$tmp/neg") >"$tmp/last.log" 2>&1 \
  || { cat "$tmp/last.log"; echo "0 passed, 1 failed"; exit 1; }
bag="$tmp/good/sample_episode.mcap"
side="$tmp/good/sample_episode.jsonl"

# Exact counts, from the example's documented schedule (not from its own output).
S=$steps
expect="/clock=$S,/joint_states=$S,/imu=$S,/foot_pressure=$S,/ground_truth=$S,/tf=$S,/joint_commands=$S,/reward=$S,/cpg_state=$S,/sim_status=$S"
expect+=",/tf_static=1,/robot_description=1,/episode=2,/episode_summary=1,/policy=1"
total=$((10 * S + 6))

V_PY=("$py" "$here/validate_py.py")
V_RB=("$py" "$here/validate_rosbags.py")
V_JS=(node "$here/validate.mjs")
V_TF=("$py" "$here/check_urdf_tf.py")

echo "== positive: the sample episode ($total messages) with its sidecar and exact counts"
must_pass "sidecar has $total lines" test "$(wc -l <"$side")" -eq "$total"
must_pass "validate_py" "${V_PY[@]}" "$bag" --sidecar "$side" --expect "$expect"
must_pass "validate_rosbags" "${V_RB[@]}" "$bag" --sidecar "$side" --expect "$expect"
must_pass "validate.mjs" "${V_JS[@]}" "$bag" --sidecar "$side" --expect "$expect"
must_pass "check_urdf_tf (+ angles == /joint_states)" "${V_TF[@]}" "$bag" --joint-states-tol 1e-9
must_pass "run.sh on the directory (sidecar dir)" "$here/run.sh" "$tmp/good" --sidecar "$tmp/good" --expect "$expect" --joint-states-tol 1e-9

echo "== negative controls: faulty copies of the sample bag"
size=$(stat -c %s "$bag")
head -c $((size * 6 / 10)) "$bag" >"$tmp/truncated.mcap"
head -c $((size - 1)) "$bag" >"$tmp/truncated_1byte.mcap"
# One byte flipped inside the first chunk's compressed data, and one inside the summary section.
read -r chunk_off summary_off < <("$py" - "$bag" <<'EOF'
import sys
from mcap.reader import make_reader
with open(sys.argv[1], "rb") as f:
    r = make_reader(f)
    s = r.get_summary()
    ci = s.chunk_indexes[0]
    f.seek(-8 - 4 - 8 - 8, 2)
    import struct
    summary_start = struct.unpack("<Q", f.read(8))[0]
print(ci.chunk_start_offset + ci.chunk_length // 2, summary_start + 40)
EOF
)
flip() { cp "$bag" "$2"; "$py" -c "import sys; p,o=sys.argv[1],int(sys.argv[2]); b=bytearray(open(p,'rb').read()); b[o]^=0x5a; open(p,'wb').write(b)" "$2" "$1"; }
flip "$chunk_off" "$tmp/corrupt_chunk.mcap"
flip "$summary_off" "$tmp/corrupt_summary.mcap"
# The sidecar with one float changed in its last digit.
"$py" - "$side" "$tmp/off_by_ulp.jsonl" <<'EOF'
import json, math, sys
lines = open(sys.argv[1]).read().splitlines()
for i, l in enumerate(lines):
    r = json.loads(l)
    if r["topic"] == "/reward" and r["msg"]["step"] == 100:
        r["msg"]["r_acc"] = math.nextafter(r["msg"]["r_acc"], 1.0)
        lines[i] = json.dumps(r)
        break
open(sys.argv[2], "w").write("\n".join(lines) + "\n")
EOF
bad_expect="${expect/\/tf=$S/\/tf=$((S + 1))}"

for f in truncated truncated_1byte corrupt_chunk corrupt_summary; do
  must_fail "$f: validate_py" "${V_PY[@]}" "$tmp/$f.mcap" --sidecar "$side" --expect "$expect"
  must_fail "$f: validate_rosbags" "${V_RB[@]}" "$tmp/$f.mcap" --sidecar "$side" --expect "$expect"
  must_fail "$f: validate.mjs" "${V_JS[@]}" "$tmp/$f.mcap" --sidecar "$side" --expect "$expect"
  must_fail "$f: check_urdf_tf" "${V_TF[@]}" "$tmp/$f.mcap" --joint-states-tol 1e-9
done
for v in V_PY V_RB V_JS; do
  declare -n cmd=$v
  must_fail "sidecar off by 1 ulp: $(basename "${cmd[1]}")" "${cmd[@]}" "$bag" --sidecar "$tmp/off_by_ulp.jsonl"
  must_fail "wrong --expect (/tf=$((S + 1))): $(basename "${cmd[1]}")" "${cmd[@]}" "$bag" --expect "$bad_expect"
  must_fail "missing topic in --expect: $(basename "${cmd[1]}")" "${cmd[@]}" "$bag" --expect "${expect%,/policy=1}"
  unset -n cmd
done
must_fail "run.sh on a directory with one bad bag" "$here/run.sh" "$tmp/good" "$tmp/corrupt_chunk.mcap"

echo "== negative controls: bags written with one fault each (nodes/bag/examples/negative_bags.rs)"
must_fail "empty first chunk: validate_py" "${V_PY[@]}" "$tmp/neg/empty_first_chunk.mcap"
must_fail "empty first chunk: validate.mjs" "${V_JS[@]}" "$tmp/neg/empty_first_chunk.mcap"
must_pass "the wrong-hash bag is otherwise sound: validate.mjs" "${V_JS[@]}" "$tmp/neg/wrong_type_hash.mcap"
must_fail "topic_type_hash of another type: validate_py" "${V_PY[@]}" "$tmp/neg/wrong_type_hash.mcap"
if grep -m1 FAIL "$tmp/last.log" | grep -q "topic_type_hash"; then ok "... and it fails for the hash"; else ko "... and it fails for the hash"; fi
must_fail "8 trailing bytes: validate_py" "${V_PY[@]}" "$tmp/neg/trailing_bytes.mcap"
must_fail "8 trailing bytes: validate_rosbags" "${V_RB[@]}" "$tmp/neg/trailing_bytes.mcap"
must_fail "8 trailing bytes: validate.mjs" "${V_JS[@]}" "$tmp/neg/trailing_bytes.mcap"
must_fail "header stamp 1 ns off: validate_py" "${V_PY[@]}" "$tmp/neg/stamp_mismatch.mcap"
must_fail "header stamp 1 ns off: validate.mjs" "${V_JS[@]}" "$tmp/neg/stamp_mismatch.mcap"
must_fail "URDF joint missing from /tf: check_urdf_tf" "${V_TF[@]}" "$tmp/neg/missing_tf_joint.mcap"
must_fail "mesh in the URDF: check_urdf_tf" "${V_TF[@]}" "$tmp/neg/mesh_urdf.mcap"
must_fail "no /robot_description: check_urdf_tf" "${V_TF[@]}" "$tmp/neg/trailing_bytes.mcap"

echo "== layouts (docs/foxglove)"
layouts=("$root/docs/foxglove/toddler_episode.layout.json" "$root/docs/foxglove/toddler_episode.lichtblick.layout.json")
must_pass "layouts parse; topics/fields exist in the bag's definitions; /robot_description visible" \
  "$py" "$here/check_layout.py" --bag "$bag" "${layouts[@]}"
mkdir -p "$tmp/layouts"
if "$py" "$root/docs/foxglove/make_layouts.py" "$tmp/layouts" >"$tmp/last.log" 2>&1 \
  && diff -u "$root/docs/foxglove/toddler_episode.layout.json" "$tmp/layouts/toddler_episode.layout.json" >>"$tmp/last.log" \
  && diff -u "$root/docs/foxglove/toddler_episode.lichtblick.layout.json" "$tmp/layouts/toddler_episode.lichtblick.layout.json" >>"$tmp/last.log"; then
  ok "committed layouts == make_layouts.py output"
else ko "committed layouts == make_layouts.py output (run docs/foxglove/make_layouts.py)"; fi
sed 's#"/reward.r_acc"#"/reward.r_accel"#' "${layouts[1]}" >"$tmp/bad_field.layout.json"
must_fail "layout with an unknown field" "$py" "$here/check_layout.py" --bag "$bag" "$tmp/bad_field.layout.json"
sed 's#"/cpg_state.z\[3\]"#"/cpg_state.z[4]"#' "${layouts[0]}" >"$tmp/bad_index.layout.json"
must_fail "layout with an out-of-range index" "$py" "$here/check_layout.py" --bag "$bag" "$tmp/bad_index.layout.json"
"$py" -c "import json,sys; d=json.load(open(sys.argv[1])); d['configById']['3D!toddler']['topics']['/robot_description']['visible']=False; json.dump(d,open(sys.argv[2],'w'))" "${layouts[1]}" "$tmp/hidden_urdf.layout.json"
must_fail "layout with /robot_description hidden" "$py" "$here/check_layout.py" --bag "$bag" "$tmp/hidden_urdf.layout.json"
sed 's#"frameId": "ground"#"frameId": "floor"#' "${layouts[0]}" >"$tmp/bad_grid_frame.layout.json"
must_fail "layout with its grid on a frame the bag lacks" "$py" "$here/check_layout.py" --bag "$bag" "$tmp/bad_grid_frame.layout.json"
echo '{"configById": ' >"$tmp/broken.layout.json"
must_fail "layout that is not JSON" "$py" "$here/check_layout.py" --bag "$bag" "$tmp/broken.layout.json"

echo "$pass passed, $fail failed"
[[ $fail -eq 0 ]]
