#!/usr/bin/env bash
# The main job, one command on a fresh Debian 12 machine: install, build, generate the embedded
# synthetic world, pre-train the base policy if no checkpoint exists, evaluate the reference
# agents, then run the distributed service — learner, scripted oracle and agent as separate
# processes over Fast DDS (loopback only) — on the unseen houses, with the base policy (no
# adaptation), with the base policy and a house memory (a policy pre-trained with --memory; the
# agent remembers what it observed in each building, --memory local) and with ATENA, and print
# the comparison. Every process it starts is
# stopped before it exits. Logs: $ATENA_DATA_DIR/logs. DDS domain: $ATENA_DOMAIN_ID (default 0).
# The method's settings are deploy/config/r2r.textproto's (every process reads it with --config);
# the data paths come from $ATENA_DATA_DIR, by flag.
# Secured by default (DDS-Security: authenticated, access-controlled, encrypted; the PKI is
# $ATENA_DATA_DIR/pki, made by deploy/security/make-pki.sh when missing); --no-security runs
# the same processes unsecured. --image runs the policy on the world's per-view image features
# (features/views.h5, the HDF5 layout real VLN features come in) instead of its object boxes.
set -euo pipefail
cd "$(dirname "$0")/.."
security=1
image=0
for arg in "$@"; do
  case "$arg" in
    --no-security) security=0 ;;
    --image) image=1 ;;
    *) echo "quickstart.sh: unknown argument '$arg' (only --no-security, --image)" >&2; exit 2 ;;
  esac
done
./deploy/install-deps.sh
./deploy/build.sh release  # incremental: rebuilds only what changed
bin=build/bin
data="${ATENA_DATA_DIR:-data}"
world="$data/world"
ckpt="$data/r2r.ckpt"
mem_ckpt="$data/r2r-memory.ckpt"
feat=()
if [ "$image" = 1 ]; then
  ckpt="$data/r2r-image.ckpt"
  mem_ckpt="$data/r2r-image-memory.ckpt"
  feat=(--features "$world/features/views.h5")
fi
mkdir -p "$data"
export ATENA_DATA_DIR="$data"
export ATENA_STATE_DIR="${ATENA_STATE_DIR:-$data/state}"  # default summaries, journals, learner state
cfg=deploy/config/r2r.textproto
source deploy/service-lib.sh
sec=()
if [ "$security" = 1 ]; then
  # Idempotent: keeps the CA and identities that exist, signs the documents again.
  ./deploy/security/make-pki.sh "$data/pki" > /dev/null
  sec=(--security "$data/pki")
fi
if [ ! -f "$world/connectivity/scans.txt" ]; then
  echo "== generating the embedded world in $world"
  "$bin/atena-world" --out "$world" --seed 1
fi
if [ "$image" = 1 ] && [ ! -f "$world/features/views.h5" ]; then
  echo "quickstart.sh: $world has no features/views.h5 (it was made before atena-world wrote image" \
    "features): remove $world, or run $bin/atena-world --out $world --seed 1 --overwrite" >&2
  exit 1
fi
eval_preds() {
  "$bin/atena-eval" --connectivity "$world/connectivity" --episodes "$world/R2R_val_unseen.json" --predictions "$1" --line
}
echo "== reference agents on val_unseen (R2R)"
for agent in reference random heuristic; do
  preds="$data/preds_r2r_${agent}.json"
  "$bin/atena-predict" --connectivity "$world/connectivity" --episodes "$world/R2R_val_unseen.json" \
    --bbox "$world/BBox" --agent "$agent" --out "$preds" 2>/dev/null
  printf '%-10s %s\n' "$agent" "$(eval_preds "$preds")"
done
if [ ! -f "$ckpt" ]; then
  echo "== pre-training the base policy$([ "$image" = 1 ] && echo " on image features") (about 1-3 minutes on 2 cores)"
  "$bin/atena-pretrain" --world "$world" --task r2r --epochs 8 "${feat[@]}" --out "$ckpt" \
    > "$data/pretrain_r2r$([ "$image" = 1 ] && echo _image).json"
fi
if [ ! -f "$mem_ckpt" ]; then
  # Memories built from the policy's own rollouts of earlier batches of each training house.
  echo "== pre-training the house-memory policy (about 3-6 minutes on 2 cores)"
  "$bin/atena-pretrain" --world "$world" --task r2r --epochs 24 --memory "${feat[@]}" --out "$mem_ckpt" \
    > "$data/pretrain_r2r_memory$([ "$image" = 1 ] && echo _image).json"
fi

# One streamed run over DDS: learner (METHOD) + scripted oracle + a sync agent, with the seed,
# split and mode of $cfg. NAME labels the run; further arguments go to the agent.
run_service() {
  local name="$1" method="$2" policy="$3"
  shift 3
  echo "== $name: atena-learner + atena-oracle + atena-agent over DDS (domain ${ATENA_DOMAIN_ID:-0}, $([ "$security" = 1 ] && echo "secured: $data/pki" || echo unsecured))"
  svc_start "learner_$name" "$bin/atena-learner" --config "$cfg" "${sec[@]}" --checkpoint "$policy" --method "$method" --fresh \
    --summary "$data/quickstart_learner_$name.json"
  svc_start "oracle_$name" "$bin/atena-oracle" --config "$cfg" "${sec[@]}" --world "$world" \
    --summary "$data/quickstart_oracle_$name.json"
  "$bin/atena-agent" --config "$cfg" "${sec[@]}" --checkpoint "$policy" --world "$world" "${feat[@]}" --fresh "$@" \
    --predictions "$data/quickstart_preds_$name.json" --summary "$data/quickstart_agent_$name.json" \
    2>"$ATENA_LOG_DIR/agent_$name.log"
  svc_stop "learner_$name"
  svc_stop "oracle_$name"
  tail -n 1 "$ATENA_LOG_DIR/learner_$name.log"
}
run_service base base "$ckpt"
run_service memory base "$mem_ckpt" --memory local
run_service atena atena "$ckpt"
echo "== base, base + house memory and ATENA on val_unseen (R2R, severity 3), seed 1, over DDS"
for name in base memory atena; do
  printf '%-10s %s\n' "$name" "$(eval_preds "$data/quickstart_preds_$name.json")"
done
echo "(memory: each building's episodes in the stream order with what the agent observed there kept;"
echo " a path's later instructions find that path remembered, so the README's headline numbers are on"
echo " one instruction per path: deploy/memory-experiment.sh)"
