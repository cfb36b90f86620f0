#!/usr/bin/env bash
# The smoke version of deploy/memory-experiment.sh (ctest Deploy.MemoryExperimentQuick): every step
# on the embedded world (one stream and one pre-training seed, 1 + 3 epochs, 60 episodes), then
# every output a user is promised must be there and non-empty, and the memory rows must have
# kept a memory. Usage: memory_experiment_quick.sh OUT_DIR SCRIPT BIN_DIR
set -euo pipefail
out="$1"
rm -rf "$out"
plots=--no-plots
if command -v gnuplot >/dev/null
then plots=""
fi
"$2" --embedded --quick --out "$out" --bin "$3" $plots
files="world/R2R_val_unseen.json summary.md"
for t in r2r reverie
do
  for k in base mem
  do files="$files ${t}_${k}_p1.ckpt ${t}_${k}_p1.head.ckpt ${t}_${k}_p1.head.json"
  done
  for row in base mem-episode mem-local mem-shared4 mem-local4
  do files="$files $t/p1/$row.json $t/p1/$row.first.json"
  done
  if [ -z "$plots" ]
  then files="$files by_building_rank_$t.png by_building_rank_gain_$t.png by_building_rank_metrics_$t.png"
  fi
  grep -q "^### ${t^^}, one instruction per path (headline)" "$out/summary.md" ||
    { echo "$out/summary.md has no headline table for $t" >&2; exit 1; }
  python3 - "$out/$t/p1/mem-local.first.json" "$out/$t/p1/mem-episode.first.json" <<'PY'
import json, sys
local, episode = (json.load(open(f))["runs"] for f in sys.argv[1:3])
if not all(r["memory_kb"] > 0 for r in local):
    sys.exit(f"{sys.argv[1]}: a local-memory run kept no memory")
if any(r["memory_kb"] != 0 for r in episode):
    sys.exit(f"{sys.argv[2]}: a per-episode run kept a memory past its episode")
PY
done
for f in $files
do
  if [ ! -s "$out/$f" ]
  then
    echo "missing or empty: $out/$f" >&2
    exit 1
  fi
done
echo "all $(echo $files | wc -w) outputs present and non-empty"
