#!/usr/bin/env bash
# Measures the distributed service on this machine (loopback, UDPv4 127.0.0.1):
#   1. episode end → updated weights applied at the agent: one sync agent, every episode
#      self-labeled (--sampling none), N episodes; p50 / p90 / p99 from the agent's own clock;
#   2. learner throughput (episodes/s, first trajectory to last update) with 1, 4 and 8 async
#      agents, each streaming the same number of episodes;
#   3. bytes per Weights message (tensor payload) per parameter group.
# Usage: deploy/bench-service.sh [--security plain|secure|both] [episodes per agent, default 500]
#   --security: steps 1 and 2 unsecured (plain, the default), with DDS-Security (secure: the PKI
#   in $ATENA_DATA_DIR/pki, made by deploy/security/make-pki.sh if missing), or both, one after
#   the other in this run (what the cost of security is measured with).
# Needs build/bin and $ATENA_DATA_DIR/{world,r2r.ckpt} (deploy/quickstart.sh makes them). Every
# process runs the R2R recipe, deploy/config/r2r.textproto; the flags below set what each step varies.
set -euo pipefail
cd "$(dirname "$0")/.."
modes=(plain)
if [ "${1:-}" = --security ]; then
  case "${2:-}" in
    plain|secure) modes=("$2") ;;
    both) modes=(plain secure) ;;
    *) echo "bench-service.sh: --security takes plain, secure or both" >&2; exit 2 ;;
  esac
  shift 2
fi
n="${1:-500}"
[[ "$n" =~ ^[1-9][0-9]*$ ]] || { echo "bench-service.sh: episodes per agent must be a positive whole number" >&2; exit 2; }
data="${ATENA_DATA_DIR:-data}"
bin=build/bin
export ATENA_DATA_DIR="$data"
export ATENA_DOMAIN_ID="${ATENA_DOMAIN_ID:-77}"
export ATENA_STATE_DIR="${ATENA_STATE_DIR:-$data/state}"
out="$data/bench_service"
mkdir -p "$out"
source deploy/service-lib.sh
common=(--config deploy/config/r2r.textproto --checkpoint "$data/r2r.ckpt")
field() { grep -o "\"$2\": *[-0-9.e+]*" "$1" | head -n 1 | sed 's/.*: *//'; }
block() { sed -n "/\"$2\"/,/}/p" "$1" | grep -o "\"$3\": *[-0-9.e+]*" | sed 's/.*: *//'; }

run_mode() {
  local mode="$1"
  local sec=()
  if [ "$mode" = secure ]; then
    # Every id this script starts: the learner, the oracle, agent-1..agent-8.
    ./deploy/security/make-pki.sh "$data/pki" learner oracle $(printf 'agent-%d ' $(seq 8)) > /dev/null
    sec=(--security "$data/pki")
  fi
  echo "== 1. [$mode] sync, self-labeled: episode end -> updated weights applied ($n episodes)"
  svc_start bench_learner "$bin/atena-learner" "${common[@]}" "${sec[@]}" --fresh --sampling none \
    --summary "$out/latency_learner_$mode.json" --log-level warn
  "$bin/atena-agent" "${common[@]}" "${sec[@]}" --fresh --world "$data/world" --max-episodes "$n" --mode sync \
    --summary "$out/latency_agent_$mode.json" --log-level warn > /dev/null
  svc_stop bench_learner
  a="$out/latency_agent_$mode.json"
  printf 'update latency ms: p50 %s  p90 %s  p99 %s  max %s  (n=%s)\n' "$(block "$a" update_ms p50)" \
    "$(block "$a" update_ms p90)" "$(block "$a" update_ms p99)" "$(block "$a" update_ms max)" "$(block "$a" update_ms n)"
  printf 'navigation ms per episode: p50 %s  p99 %s\n' "$(block "$a" nav_ms p50)" "$(block "$a" nav_ms p99)"
  printf 'Weights payload: %s bytes per message (group all)\n' "$(field "$out/latency_learner_$mode.json" weights_bytes)"

  echo "== 2. [$mode] learner throughput, async agents, $n episodes each (uncertainty routing + scripted oracle)"
  for agents in 1 4 8; do
    total=$((agents * n))
    svc_start bench_learner "$bin/atena-learner" "${common[@]}" "${sec[@]}" --fresh --exit-after "$total" \
      --summary "$out/tput_learner_${mode}_$agents.json" --log-level warn
    svc_start bench_oracle "$bin/atena-oracle" --config deploy/config/r2r.textproto "${sec[@]}" --world "$data/world" \
      --log-level warn
    sleep 1
    pids=()
    for i in $(seq "$agents"); do
      "$bin/atena-agent" "${common[@]}" "${sec[@]}" --fresh --world "$data/world" --max-episodes "$n" --mode async --id "agent-$i" \
        --seed "$i" --summary "$out/tput_agent_${mode}_${agents}_$i.json" --log-level warn > /dev/null &
      pids+=($!)
    done
    for p in "${pids[@]}"; do wait "$p"; done
    wait "${SVC_PIDS[bench_learner]}" || true  # exits once all $total are finished
    unset "SVC_PIDS[bench_learner]"
    svc_stop bench_oracle
    l="$out/tput_learner_${mode}_$agents.json"
    printf '%d agent(s): learner received %s of %d, %s episodes/s, %s updates, %s%% to the oracle\n' "$agents" \
      "$(field "$l" received)" "$total" "$(field "$l" episodes_per_s)" "$(field "$l" updates)" \
      "$(awk -v s="$(field "$l" human_share)" 'BEGIN{printf "%.1f", 100*s}')"
  done
}
for mode in "${modes[@]}"; do run_mode "$mode"; done

echo "== 3. Weights payload per adapted group (one self-labeled episode each)"
for group in all body head norm; do
  svc_start bench_learner "$bin/atena-learner" "${common[@]}" --fresh --sampling none --group "$group" \
    --summary "$out/size_$group.json" --log-level warn
  "$bin/atena-agent" "${common[@]}" --fresh --world "$data/world" --max-episodes 20 --mode sync --log-level warn > /dev/null
  svc_stop bench_learner
  printf '%-5s %s bytes\n' "$group" "$(field "$out/size_$group.json" weights_bytes)"
done
