# Sourced by learn.sh and runs.sh (not run on its own).
# allowed_cpus: fills the array CPUS with the CPUs this process may run on,
# e.g. Cpus_allowed_list "0-3,6" -> 0 1 2 3 6; empty without taskset.
allowed_cpus() {
  CPUS=()
  command -v taskset > /dev/null || return 0
  local r ranges
  IFS=',' read -ra ranges <<< "$(sed -n 's/^Cpus_allowed_list:[[:space:]]*//p' /proc/self/status)"
  for r in "${ranges[@]}"; do
    if [[ "$r" == *-* ]]; then CPUS+=($(seq "${r%-*}" "${r#*-}")); else CPUS+=("$r"); fi
  done
}
