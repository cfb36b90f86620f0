#!/usr/bin/env bash
# Starts one ATENA role by hand, in the foreground, with the quickstart's data and settings; stop
# it with Ctrl-C. Extra flags are passed on (see the binary's --help).
#   deploy/run-role.sh learner [--method atena ...]
#   deploy/run-role.sh oracle  [--latency-mean 2 --flip-rate 0.1 ...]
#   deploy/run-role.sh agent   [--mode async --id agent-2 ...]
# Environment: ATENA_DATA_DIR (default data: world/ and r2r.ckpt from quickstart.sh),
# ATENA_DOMAIN_ID (default 0). Several hosts: add --dds-profile atena_multihost
# --discovery-server IP:11811 (see the README's multi-host section).
set -euo pipefail
cd "$(dirname "$0")/.."
role="${1:-}"
[ -n "$role" ] || { sed -n '2,10p' "$0"; exit 2; }
shift
data="${ATENA_DATA_DIR:-data}"
case "$role" in
  learner) exec build/bin/atena-learner --checkpoint "$data/r2r.ckpt" --delta 0.3 --lambda 0.75 --gamma 0.1 "$@" ;;
  oracle) exec build/bin/atena-oracle --world "$data/world" "$@" ;;
  agent) exec build/bin/atena-agent --checkpoint "$data/r2r.ckpt" --world "$data/world" "$@" ;;
  *) echo "run-role.sh: unknown role '$role' (learner | oracle | agent)" >&2; exit 2 ;;
esac
