#!/usr/bin/env bash
# ctest Deploy.HostileSoakBadArgs: bad invocations of deploy/hostile-soak.sh stop before running
# anything with exit 2 and a message naming what is wrong. Usage: hostile_soak_bad_args.sh SCRIPT
set -uo pipefail
script="$1"
bad=0
check() {
  want="$1"
  shift
  msg="$("$script" "$@" 2>&1)"
  rc=$?
  if [ $rc != 2 ] || [[ "$msg" != *"$want"* ]]; then
    echo "FAIL: hostile-soak.sh $* exited $rc (want 2), said: $msg (want it to name '$want')"
    bad=1
  else
    echo "ok: hostile-soak.sh $* -> $(echo "$msg" | head -1)"
  fi
}
check "not 'abc'" abc
check "not '5'" 5
check "not '1.5'" 1.5
check "not '-10'" -10
ATENA_HOSTILE_BIN=/nonexistent/hostile_process_test check "/nonexistent/hostile_process_test is missing" 100
exit $bad
