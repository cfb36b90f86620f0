#!/usr/bin/env bash
# The service over a lossy, slow network, measured: for each setting LOSS:DELAY (percent of
# packets dropped, milliseconds of delay, each way), two fresh network namespaces joined by a
# veth — the discovery server, the learner and the scripted oracle in one, a sync agent in the
# other, all with the atena_multihost profile — run EPISODES episodes, and one table row says
#   wall_s    seconds from the agent's start to its exit (discovery included)
#   episodes  episodes the agent completed; applied  weights updates it applied
#   timeouts  sync waits that gave up (the agent then went on with older weights)
#   MB a>b / MB b>a   bytes sent on the veth (learner side → agent side, and back)
#   dropped   packets the loss emulation dropped (both directions)
#   ipfrag    IP fragments sent (a datagram larger than the path MTU is split; one lost fragment
#             loses the datagram); rcvbuf  datagrams a full socket receive buffer discarded
#   qdrop     packets the emulation lost beyond the configured loss (NFQUEUE full, netlink
#             overflow): must be 0, else the run measured the emulator
#   preds     whether the predictions equal the fault-free run's, byte for byte
# The fault-free setting 0:0 always runs first: it is the reference. Loss and delay come from
# netem-nfq (../shared/tools/netem-nfq: this kernel has no sch_netem) on the ingress of both veth
# ends, where IP fragments are still separate packets. Needs root, iptables and
# libnetfilter-queue-dev. Everything it starts is stopped, and the namespaces removed, on exit or
# Ctrl-C. Artefacts (logs, predictions, summaries): the --out directory. One run at a time: the
# namespaces (atena_lt_a, atena_lt_b) have fixed names. With NETEM_NFQ_LOG=1 and
# NETEM_NFQ_SRC=deploy/netdiag/nfq-netem-rtpslog.c the emulators also log every packet's RTPS
# submessages (pkt_* in the run directory; deploy/netdiag/rtps_breakdown.py reads them).
# Usage: sudo deploy/loss-test.sh [--episodes N] [--timeout S] [--profiles XML] [--out DIR]
#                                 [--checkpoint CKPT] [--features FILE]
#                                 [LOSS:DELAY ...]      (default: 0:0 0:50 20:50 2:0)
# --checkpoint (default $ATENA_DATA_DIR/r2r.ckpt) and --features (the agent's, for a checkpoint
# trained on image features) measure the larger trajectories of an image-feature agent.
set -euo pipefail
cd "$(dirname "$0")/.."
repo="$PWD"
me="loss-test.sh"
. "$repo/deploy/netns-lib.sh"  # die, netns_up, start_discovery, pids, stop_pid, teardown
stop_grace_s=15
episodes=100
timeout_s=1200
profiles="$repo/deploy/dds/profiles.xml"
ckpt=""
features=()
out=""
settings=()
while [ $# -gt 0 ]; do
  case "$1" in
    --episodes) episodes="$2"; shift 2 ;;
    --timeout) timeout_s="$2"; shift 2 ;;
    --profiles) profiles="$(realpath "$2")"; shift 2 ;;
    --checkpoint) ckpt="$(realpath "$2")"; shift 2 ;;
    --features) [ -f "$2" ] || die "--features $2: no such file"; features=(--features "$(realpath "$2")"); shift 2 ;;
    --out) out="$2"; shift 2 ;;
    -h|--help) sed -n '2,28p' "$0"; exit 0 ;;
    [0-9]*:[0-9]*) settings+=("$1"); shift ;;
    *) die "unknown argument '$1' (see --help)" ;;
  esac
done
[ ${#settings[@]} -gt 0 ] || settings=(0:0 0:50 20:50 2:0)
[ "${settings[0]}" = 0:0 ] || settings=(0:0 "${settings[@]}")
[ "$(id -u)" = 0 ] || die "needs root (ip netns, iptables)"
command -v iptables >/dev/null || die "apt-get install iptables"
data="$(realpath "${ATENA_DATA_DIR:-data}")"
bin="$repo/build/bin"
ckpt="${ckpt:-$data/r2r.ckpt}"
for f in "$bin/atena-learner" "$bin/atena-oracle" "$bin/atena-agent" "$ckpt" "$data/world"; do
  [ -e "$f" ] || die "$f is missing (deploy/quickstart.sh builds and makes it)"
done
out="${out:-$(mktemp -d /tmp/atena-loss.XXXXXX)}"
mkdir -p "$out"
out="$(realpath "$out")"

nfq_src="${NETEM_NFQ_SRC:-$repo/../shared/tools/netem-nfq/nfq-netem.c}"
nfq="$out/nfq-netem"
if [ ! -x "$nfq" ]; then
  [ -f "$nfq_src" ] || die "$nfq_src not found (set NETEM_NFQ_SRC)"
  cc -O2 -o "$nfq" "$nfq_src" -lnetfilter_queue -lnfnetlink ||
    die "building nfq-netem failed (apt-get install libnetfilter-queue-dev)"
fi

find_discovery_server

A=atena_lt_a B=atena_lt_b VA=atena_lta VB=atena_ltb IPA=10.78.0.1 IPB=10.78.0.2
# A domain of its own: the namespaces share /dev/shm with the host, and Fast DDS names its
# shared-memory ports after the domain.
export ATENA_DOMAIN_ID="${ATENA_DOMAIN_ID:-77}"
trap teardown EXIT
trap 'exit 130' INT TERM

setup() {  # $1 loss percent, $2 delay ms, $3 run directory
  teardown
  netns_up
  if [ "$1" != 0 ] || [ "$2" != 0 ]; then
    local loss
    loss="$(awk -v p="$1" 'BEGIN { printf "%.4f", p / 100 }')"
    for side in "$A:$VA:1" "$B:$VB:2"; do
      IFS=: read -r ns dev seed <<<"$side"
      ip netns exec "$ns" iptables -t mangle -A PREROUTING -i "$dev" -j NFQUEUE --queue-num 1
      NFQ_LOG="${NETEM_NFQ_LOG:+$3/pkt_$ns}" \
        ip netns exec "$ns" "$nfq" 1 "$loss" "$2" "$seed" "$3/nfq_$ns.json" >"$3/nfq_$ns.log" 2>&1 &
      pids+=($!)
    done
  fi
}

tx_bytes() {  # $1 namespace, $2 device
  ip netns exec "$1" awk -v d="$2:" '$1 == d { print $10 }' /proc/net/dev
}
snmp() {  # $1 namespace, $2 protocol ("Ip:", "Udp:"), $3 counter name
  ip netns exec "$1" awk -v p="$2" -v k="$3" \
    '$1 == p && !h { for (i = 2; i <= NF; i++) if ($i == k) c = i; h = 1; next } $1 == p && h { print $c }' /proc/net/snmp
}

json_num() {  # $1 file, $2 key: the number, or "-"
  [ -f "$1" ] || { echo -; return; }
  python3 -c 'import json,sys; v=json.load(open(sys.argv[1])).get(sys.argv[2]); print("-" if v is None else int(v))' "$1" "$2" \
    2>/dev/null || echo -
}

ref_preds=""
printf '%-8s %8s %8s %8s %8s %8s %8s %8s %8s %8s %6s %6s\n' setting wall_s episodes applied timeouts "MB a>b" "MB b>a" \
  dropped ipfrag rcvbuf qdrop preds
for setting in "${settings[@]}"; do
  loss="${setting%%:*}" delay="${setting##*:}"
  run="$out/loss${loss}_delay${delay}"
  rm -rf "$run"
  mkdir -p "$run/state"
  setup "$loss" "$delay" "$run"
  mh=(--config "$repo/deploy/config/r2r.textproto" --dds-profiles "$profiles" --dds-profile atena_multihost
    --discovery-server "$IPA:$discovery_port" --state-dir "$run/state" --log-level warn)
  start_discovery "$profiles" "$run/discovery.log"
  ip netns exec "$A" "$bin/atena-learner" "${mh[@]}" --fresh --checkpoint "$ckpt" \
    --summary "$run/learner.json" >"$run/learner.log" 2>&1 &
  pids+=($!)
  ip netns exec "$A" "$bin/atena-oracle" "${mh[@]}" --world "$data/world" \
    --summary "$run/oracle.json" >"$run/oracle.log" 2>&1 &
  pids+=($!)
  t0=$(date +%s.%N)
  ip netns exec "$B" "$bin/atena-agent" "${mh[@]}" --fresh --checkpoint "$ckpt" --world "$data/world" "${features[@]}" \
    --max-episodes "$episodes" --predictions "$run/preds.json" --summary "$run/agent.json" \
    >"$run/agent.log" 2>&1 &
  agent=$!
  pids+=($agent)
  deadline=$(($(date +%s) + timeout_s))
  while kill -0 "$agent" 2>/dev/null && [ "$(date +%s)" -lt "$deadline" ]; do sleep 0.2; done
  if kill -0 "$agent" 2>/dev/null; then
    echo "($setting: the agent did not finish in $timeout_s s; stopped, its partial summary is kept)" >&2
  fi
  stop_pid "$agent" "$stop_grace_s" || true
  wall=$(awk -v a="$t0" -v b="$(date +%s.%N)" 'BEGIN { printf "%.1f", b - a }')
  ab=$(tx_bytes "$A" "$VA") ba=$(tx_bytes "$B" "$VB")
  ipfrag=$(($(snmp "$A" Ip: FragCreates) + $(snmp "$B" Ip: FragCreates)))
  rcvbuf=$(($(snmp "$A" Udp: RcvbufErrors) + $(snmp "$B" Udp: RcvbufErrors)))
  dropped=0 qdrop=0
  for ns in "$A" "$B"; do  # queue 1: fields 6 and 7 are queue_dropped and user_dropped
    q=$(ip netns exec "$ns" awk '$1 == 1 { print $6 + $7 }' /proc/net/netfilter/nfnetlink_queue 2>/dev/null || true)
    qdrop=$((qdrop + ${q:-0}))
  done
  teardown  # stops the learner, oracle and emulation (which writes its final counts)
  for ns in "$A" "$B"; do
    d=$(json_num "$run/nfq_$ns.json" dropped)
    [ "$d" = - ] || dropped=$((dropped + d))
    o=$(json_num "$run/nfq_$ns.json" overflow)
    [ "$o" = - ] || qdrop=$((qdrop + o))
  done
  if [ "$setting" = 0:0 ] && [ -z "$ref_preds" ]; then ref_preds="$run/preds.json"; fi
  same=no
  if [ -f "$run/preds.json" ] && cmp -s "$run/preds.json" "$ref_preds"; then same=yes; fi
  printf '%-8s %8s %8s %8s %8s %8.1f %8.1f %8s %8s %8s %6s %6s\n' "$setting" "$wall" \
    "$(json_num "$run/agent.json" episodes)" "$(json_num "$run/agent.json" weights_applied)" \
    "$(json_num "$run/agent.json" sync_timeouts)" \
    "$(awk -v b="$ab" 'BEGIN { print b / 1e6 }')" "$(awk -v b="$ba" 'BEGIN { print b / 1e6 }')" \
    "$dropped" "$ipfrag" "$rcvbuf" "$qdrop" "$same"
done
echo "(artefacts: $out)"
