#!/usr/bin/env bash
# Starts one ATENA role by hand, in the foreground, with the quickstart's data and settings
# (deploy/config/r2r.textproto, or $ATENA_CONFIG); stop it with Ctrl-C. Extra flags are passed on
# and override the file (see the binary's --help; --print-config shows the result).
#   deploy/run-role.sh learner [--method atena ...]
#   deploy/run-role.sh oracle  [--latency-mean 2 --flip-rate 0.1 ...]
#   deploy/run-role.sh agent   [--mode async --id agent-2 ...]
# Environment: ATENA_DATA_DIR (default data: world/ and r2r.ckpt from quickstart.sh),
# ATENA_CONFIG (default deploy/config/r2r.textproto), ATENA_DOMAIN_ID (default 0). Several
# hosts: add --dds-profile atena_multihost --discovery-server IP:11811 (see the README's
# multi-host section).
set -euo pipefail
cd "$(dirname "$0")/.."
role="${1:-}"
[ -n "$role" ] || { sed -n '2,12p' "$0"; exit 2; }
shift
data="${ATENA_DATA_DIR:-data}"
cfg="${ATENA_CONFIG:-deploy/config/r2r.textproto}"
export ATENA_STATE_DIR="${ATENA_STATE_DIR:-$data/state}"
case "$role" in
  learner) exec build/bin/atena-learner --config "$cfg" --checkpoint "$data/r2r.ckpt" "$@" ;;
  oracle) exec build/bin/atena-oracle --config "$cfg" --world "$data/world" "$@" ;;
  agent) exec build/bin/atena-agent --config "$cfg" --checkpoint "$data/r2r.ckpt" --world "$data/world" "$@" ;;
  *) echo "run-role.sh: unknown role '$role' (learner | oracle | agent)" >&2; exit 2 ;;
esac
