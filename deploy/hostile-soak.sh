#!/usr/bin/env bash
# Hostile participants (a peer on the domain sending malformed samples) at length: the live test
# HostileProcessTest.EveryProcessRefusesAFloodOfMalformedSamplesAndTheRunIsUnchanged with COUNT
# malformed samples per wire type (ctest runs it with 10,000) — a plain peer floods a running
# learner, sync agent, scripted oracle and console (tmux, when installed) with raw garbage,
# truncated samples, unknown schemas, empty and ill-formed ids, sizes that disagree, NaN, wrong
# checksums and shapes, episodes nobody sent and 50 MB payloads; the test checks that every
# process stays up, that each refusal is counted under its reason, that the run ends exactly as a
# clean run of the same seed, and that peak memory stays within 300 MiB of the clean run's.
# Prints the flood's timing, the peak memory of each process and the refusal counts by reason.
# Usage: deploy/hostile-soak.sh [COUNT]    (default 100000; needs the build: ./deploy/build.sh;
#   ATENA_HOSTILE_BIN names another build's test binary)
# Exit: the test's (0 passed, 1 failed), 2 bad arguments.
set -uo pipefail
cd "$(dirname "$0")/.."
count="${1:-100000}"
[[ "$count" =~ ^[0-9]+$ ]] && [ "$count" -ge 10 ] || { echo "hostile-soak.sh: COUNT must be a whole number >= 10, not '$count'" >&2; exit 2; }
bin="${ATENA_HOSTILE_BIN:-build/release/tests/hostile_process_test}"
[ -x "$bin" ] || { echo "hostile-soak.sh: $bin is missing: build first (./deploy/build.sh)" >&2; exit 2; }
log="${TMPDIR:-/tmp}/hostile-soak.$$.log"
ATENA_HOSTILE_COUNT="$count" "$bin" --gtest_color=no >"$log" 2>&1
rc=$?
grep -E '^(hostile:|flood:|peak RSS|learner |agent |oracle )|Failure|Expected|Which is|\[  (PASSED|FAILED)' "$log"
echo "full log: $log"
exit $rc
