#!/usr/bin/env bash
# ctest Deploy.FuzzBadArgs: bad invocations of deploy/fuzz.sh stop before any build with exit 2 and
# a message naming what is wrong. Usage: fuzz_bad_args.sh SCRIPT
set -uo pipefail
script="$1"
. "$(dirname "$0")/bad_args_lib.sh"
check "not 'abc'" abc
check "not '-5'" -5
check "at least 1, not '0'" 0
check "not '1.5'" 1.5
check "no harness 'bogus'" 10 bogus
check "no harness '../x'" 10 wire ../x
check "unknown flag '--bogus'" --bogus
check "unknown flag '--update'" 10 wire --update
check "not 'abc'" --update-corpus abc
check "no harness 'bogus'" 10 bogus --update-corpus
exit $bad
