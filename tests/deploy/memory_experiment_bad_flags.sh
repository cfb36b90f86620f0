#!/usr/bin/env bash
# ctest Deploy.MemoryExperimentBadFlags: bad invocations of deploy/memory-experiment.sh stop before
# any work with exit 2 and a message naming what is wrong. Usage: memory_experiment_bad_flags.sh SCRIPT BIN_DIR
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
check "matterport3d/connectivity is missing" --vln "$out/vln"
check "--task 'foo'" --task foo
check "--seeds '1,x'" --seeds 1,x
check "--pretrain-seeds needs a value" --pretrain-seeds=
check "--pretrain-seeds '2,'" --pretrain-seeds 2,
check "--threads '0'" --threads 0
check "--holdout-scans: only real data" --holdout-scans 5
check "--task needs a value" --quick --task
check "give one" --embedded --vln "$out/vln"
check "$out/atena-world is missing" --bin "$out"
rm -rf "$out"
exit $bad
