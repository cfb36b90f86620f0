#!/usr/bin/env bash
# The smoke version of deploy/adapt-experiment.sh (ctest Deploy.AdaptExperimentQuick): every step on
# the small embedded world, then every output a user is promised must be there and non-empty.
# Usage: adapt_experiment_quick.sh OUT_DIR SCRIPT BIN_DIR
set -euo pipefail
out="$1"
rm -rf "$out"
plots=--no-plots
if command -v gnuplot >/dev/null
then plots=""
fi
"$2" --embedded --quick --out "$out" --bin "$3" $plots
need() {
  if ! grep -q -- "$1" "$2"
  then
    echo "$2 does not hold $1" >&2
    exit 1
  fi
}
files="world/connectivity/scans.txt summary.md"
for t in r2r reverie
do
  files="$files $t.ckpt ${t}_pretrain.json ${t}_head.ckpt ${t}_head.json"
  for run in table noise-0.1 noise-0.25 long budget lambda
  do
    files="$files $t/$run.json $t/$run.log"
    if [ -z "$plots" ]
    then files="$files $t/$run.plots/running_sr.png"
    fi
  done
  if [ -z "$plots" ]
  then files="$files $t/long.plots/per_pass.png $t/budget.plots/sweep_budget.png $t/lambda.plots/sweep_lambda.png"
  fi
  need '"label": "atena+ -anchor"' "$out/$t/table.json"
  need '"passes": 3' "$out/$t/long.json"
  need "^### $t: val_unseen split" "$out/summary.md"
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
