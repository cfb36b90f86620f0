#!/usr/bin/env bash
# The smoke version of deploy/console-typist.sh (ctest Deploy.ConsoleTypist): 5 episodes end to
# end (world, policy, learner, agent, a console in tmux read and typed at by the typist); it must
# exit 0 and its report must hold the accuracies of all 5 decisions. Exit 77 (skipped) without tmux.
# Usage: console_typist_check.sh OUT_DIR SCRIPT BIN_DIR
set -euo pipefail
if ! command -v tmux >/dev/null
then
  echo "tmux is not installed: skipped"
  exit 77
fi
out="$1"
rm -rf "$out"
"$2" --episodes 5 --out "$out" --bin "$3"
python3 - "$out/report.json" <<'PY'
import json, sys
r = json.load(open(sys.argv[1]))
assert r["episodes"] == 5, r
for k in ("accuracy_with_evidence", "accuracy_without_evidence"):
    assert 0.0 <= r[k] <= 1.0, (k, r[k])
c = r["confusion_with_evidence"]
assert sum(c.values()) == 5, c
# Without evidence the rule always says failure: its accuracy is the share of failures.
assert abs(r["accuracy_without_evidence"] - (1 - r["success_rate_of_these_episodes"])) < 1e-9, r
print("report ok:", {k: r[k] for k in ("accuracy_with_evidence", "accuracy_without_evidence")})
PY
