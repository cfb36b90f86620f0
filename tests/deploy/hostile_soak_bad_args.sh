#!/usr/bin/env bash
# ctest Deploy.HostileSoakBadArgs: bad invocations of deploy/hostile-soak.sh stop before running
# anything with exit 2 and a message naming what is wrong. Usage: hostile_soak_bad_args.sh SCRIPT
set -uo pipefail
script="$1"
. "$(dirname "$0")/bad_args_lib.sh"
check "not 'abc'" abc
check "not '5'" 5
check "not '1.5'" 1.5
check "not '-10'" -10
ATENA_HOSTILE_BIN=/nonexistent/hostile_process_test check "/nonexistent/hostile_process_test is missing" 100
exit $bad
