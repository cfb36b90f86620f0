# Shell helpers to run ATENA roles as background processes and stop them all cleanly; sourced by
# quickstart.sh, run-role.sh and bench-service.sh. Every process started with svc_start is stopped
# (SIGINT, then SIGKILL after 20 s) by svc_stop_all, which runs on exit.
#   svc_start NAME CMD...   start CMD in the background, output in $ATENA_LOG_DIR/NAME.log
#   svc_stop NAME           SIGINT one process and wait for it
#   svc_stop_all            stop every process still running (runs on EXIT)
source "$(dirname "${BASH_SOURCE[0]}")/stop-lib.sh"  # stop_pid
ATENA_LOG_DIR="${ATENA_LOG_DIR:-${ATENA_DATA_DIR:-data}/logs}"
mkdir -p "$ATENA_LOG_DIR"
declare -A SVC_PIDS=()

svc_start() {
  local name="$1"
  shift
  "$@" >"$ATENA_LOG_DIR/$name.log" 2>&1 &
  SVC_PIDS[$name]=$!
}

svc_stop() {
  local name="$1" pid="${SVC_PIDS[$1]:-}"
  [ -n "$pid" ] || return 0
  stop_pid "$pid" 20 "$name did not stop within 20 s; killing it" || true
  unset "SVC_PIDS[$name]"
}

svc_stop_all() {
  local name
  for name in "${!SVC_PIDS[@]}"; do svc_stop "$name"; done
}
trap svc_stop_all EXIT
