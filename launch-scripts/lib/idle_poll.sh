# Sourced by learn.sh and bench.sh (not run on its own).
# idle_poll_start: while the calling script lives, idle CPUs poll instead of
# halting: a 0 us CPU latency request on /dev/cpu_dma_latency, the kernel's
# PM QoS interface that cyclictest and tuned's latency-performance profile
# use. A datagram to a node asleep on another CPU then needs no
# inter-processor interrupt, which costs the sender ~15 us on the VM the
# figures come from (docs/results/benchmarks.md, "Ninth look"). The request
# lasts while its file is open: a helper holds it and exits with the calling
# script (tail --pid), so it cannot outlive the run. Returns 1 (and holds
# nothing) when the device is not writable, which needs root.
# Sets IDLE_POLL_PID; idle_poll_stop drops the request.
#
# idle_poll_possible: whether the device takes a request. One write of "0":
# a hex string (a write of exactly 4 bytes is read as a binary s32); the
# request is dropped again at once.
idle_poll_possible() {
  [ -w /dev/cpu_dma_latency ] && (printf 0 > /dev/cpu_dma_latency) 2> /dev/null
}
idle_poll_start() {
  IDLE_POLL_PID=""
  idle_poll_possible || return 1
  (printf 0 >&9 && exec tail --pid="$$" -f /dev/null) 9> /dev/cpu_dma_latency &
  IDLE_POLL_PID=$!
}
idle_poll_stop() {
  if [ -n "${IDLE_POLL_PID:-}" ]; then
    # Not before it is tail: signalled while still a copy of this shell, it
    # would run this shell's EXIT trap (bash's, until the copy resets it).
    local _
    for _ in $(seq 200); do
      [ "$(cat "/proc/$IDLE_POLL_PID/comm" 2> /dev/null || echo tail)" = tail ] && break
      sleep 0.005
    done
    kill "$IDLE_POLL_PID" 2> /dev/null
    wait "$IDLE_POLL_PID" 2> /dev/null
  fi
  IDLE_POLL_PID=""
}
