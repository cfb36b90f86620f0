#!/usr/bin/env bash
# ctest Deploy.AdaptExperimentBadFlags: bad invocations of deploy/adapt-experiment.sh stop before any
# work with exit 2 and a message naming what is wrong. Usage: adapt_experiment_bad_flags.sh SCRIPT BIN_DIR
set -uo pipefail
script="$1"
bin="$2"
out="$(mktemp -d)"
mkdir "$out/vln"
bad=0
check() {
  want="$1"
  shift
  msg="$("$script" --out "$out/o" --bin "$bin" --no-plots "$@" 2>&1)"
  rc=$?
  if [ $rc != 2 ] || [[ "$msg" != *"$want"* ]] || [ -e "$out/o" ]
  then
    echo "FAIL: $* exited $rc (want 2), said: $msg (want it to name '$want'), created --out: $([ -e "$out/o" ] && echo yes || echo no)"
    bad=1
  else
    echo "ok: $* -> $msg"
  fi
}
check "'--bogus'" --bogus
check "/nonexistent/vln" --vln /nonexistent/vln
check "$out/vln/matterport3d/connectivity/scans.txt" --vln "$out/vln"
check "--task 'foo'" --task foo
check "--seeds '1,x'" --seeds 1,x
check "--threads '0'" --threads 0
check "--holdout-scans" --holdout-scans 5
check "--task needs a value" --quick --task
check "no atena-world in $out" --bin "$out"
rm -rf "$out"
exit $bad
