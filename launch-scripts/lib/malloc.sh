# Sourced by learn.sh and bench.sh (not run on its own).
# malloc_tcache N: glibc's per-thread cache of freed blocks (tcache) keeps at
# most 7 blocks per size class by default; past that a free goes to the
# arenas' bins and the next malloc of that size back through them. Rapier's
# multibody solver allocates and frees some 300 small matrices per control
# step, in bursts of one size. N blocks per class (glibc.malloc.tcache_count)
# keep those bursts in the cache: +4 % episodes per wall second over DDS and
# 3 us less per step in process on the machine the figures come from
# (docs/results/benchmarks.md, "Eighteenth look"). Exports GLIBC_TUNABLES for
# the processes started afterwards; 0 leaves glibc's default, and a
# GLIBC_TUNABLES of the caller's that sets tcache_count is kept as it is.
MALLOC_TCACHE_DEFAULT=120
malloc_tcache() {
  (($1 > 0)) || return 0
  case ":${GLIBC_TUNABLES:-}" in *:glibc.malloc.tcache_count=*) return 0 ;; esac
  export GLIBC_TUNABLES="${GLIBC_TUNABLES:+$GLIBC_TUNABLES:}glibc.malloc.tcache_count=$1"
}
