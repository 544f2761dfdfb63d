# Sourced by learn.sh and runs.sh (not run on its own).
# allowed_cpus: fills the array CPUS with the CPUs this script may run on,
# as the kernel reports its affinity (online CPUs only), e.g. "0-3,6" ->
# 0 1 2 3 6; empty without taskset.
allowed_cpus() {
  CPUS=()
  command -v taskset > /dev/null || return 0
  local r ranges list
  list="$(taskset -pc $$ 2> /dev/null)" || return 0
  IFS=',' read -ra ranges <<< "${list##*: }"
  for r in "${ranges[@]}"; do
    if [[ "$r" == *-* ]]; then CPUS+=($(seq "${r%-*}" "${r#*-}")); else CPUS+=("$r"); fi
  done
}
