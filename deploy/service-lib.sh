# Shell helpers to run ATENA roles as background processes and stop them all cleanly; sourced by
# quickstart.sh, run-role.sh and bench-service.sh. Every process started with svc_start is stopped
# (SIGINT, then SIGKILL after 20 s) by svc_stop_all, which runs on exit.
#   svc_start NAME CMD...   start CMD in the background, output in $ATENA_LOG_DIR/NAME.log
#   svc_stop NAME           SIGINT one process and wait for it
#   svc_stop_all            stop every process still running (runs on EXIT)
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
  if kill -0 "$pid" 2>/dev/null; then
    kill -INT "$pid" 2>/dev/null || true
    for _ in $(seq 200); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
    if kill -0 "$pid" 2>/dev/null; then
      echo "$name did not stop within 20 s; killing it" >&2
      kill -KILL "$pid" 2>/dev/null || true
    fi
  fi
  wait "$pid" 2>/dev/null || true
  unset "SVC_PIDS[$name]"
}

svc_stop_all() {
  local name
  for name in "${!SVC_PIDS[@]}"; do svc_stop "$name"; done
}
trap svc_stop_all EXIT
