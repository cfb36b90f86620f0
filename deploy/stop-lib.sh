# shellcheck shell=bash
# Sourced (not run) by the deploy scripts that stop their background processes one pid at a time
# (soak.sh, console-typist.sh, and through service-lib.sh or netns-lib.sh the others): the one way
# they are stopped. SIGINT first, because that is the roles' clean shutdown (they finish the step
# at hand and write their summaries and journals); SIGKILL only for a process still running after
# a grace period, so that a hung process cannot hang the script. Sourcing it only defines these
# functions (no traps, no variables).
#
#   stop_pid PID [GRACE_SECONDS [MESSAGE]]
#     Sends PID SIGINT, then checks every 0.1 s, for up to GRACE_SECONDS (whole seconds, default
#     10), whether it has exited. If it is still running then, MESSAGE (when given) goes to stderr
#     and PID gets SIGKILL. A PID already gone gets no SIGKILL. If PID is a child of this shell, it
#     is reaped (wait) and stop_pid returns its exit status (e.g. 137 after the SIGKILL); for any
#     other PID (not our child, or already reaped) it returns 127, bash's "not a child" status.
#     Under `set -e`, call it as `stop_pid ... || true` or `stop_pid ... || rc=$?`.
#   stop_pids GRACE_SECONDS PID...
#     stop_pid for several processes that shut down side by side: all get SIGINT first, then each
#     in turn gets up to GRACE_SECONDS from when the previous one is done. No message; returns 0.

stop_pid() {
  kill -INT "$1" 2>/dev/null || true
  stop_pid_wait_ "$@"
}

stop_pids() {
  local grace="$1" pid
  shift
  for pid in "$@"; do kill -INT "$pid" 2>/dev/null || true; done
  for pid in "$@"; do stop_pid_wait_ "$pid" "$grace" || true; done
}

stop_pid_wait_() {  # PID [GRACE_SECONDS [MESSAGE]]: stop_pid after its SIGINT
  local pid="$1" grace="${2:-10}" message="${3:-}" i
  for ((i = 0; i < grace * 10; i++)); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
  if kill -0 "$pid" 2>/dev/null; then
    [ -z "$message" ] || echo "$message" >&2
    kill -KILL "$pid" 2>/dev/null || true
  fi
  wait "$pid" 2>/dev/null
}
