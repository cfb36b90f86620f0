#!/usr/bin/env bash
# Runs fragment-bench (see fragment-bench.cc) between two network namespaces of its own
# (atena_fb_a 10.93.1.1, atena_fb_b 10.93.1.2, joined by a veth) with netem-nfq loss and delay on
# the ingress of both ends, and prints one line: write → ack times over ROUNDS rounds.
# Example (1.8 MB Weights as 1 sample, then as 6 samples of ≤ 256 fragments, 20 % + 50 ms):
#   sudo deploy/netdiag/fragment-bench.sh 20 50 20 1833316 1 1400
#   sudo deploy/netdiag/fragment-bench.sh 20 50 20 1833316 6 1400
# Needs root, iptables, libnetfilter-queue-dev, build/bin/fragment-bench. HB_MS: heartbeat period.
# Usage: sudo deploy/netdiag/fragment-bench.sh LOSS_PERCENT DELAY_MS ROUNDS TOTAL_BYTES K MAX_MESSAGE_SIZE
set -euo pipefail
[ $# -eq 6 ] || { sed -n '2,9p' "$0"; exit 2; }
here="$(cd "$(dirname "$0")" && pwd)"
bench="$(cd "$here/../.." && pwd)/build/bin/fragment-bench"
[ -x "$bench" ] || {
  echo "fragment-bench.sh: $bench is missing; build it (in the repository) with: cmake --build build/release --target fragment-bench" >&2
  exit 2
}
[ "$(id -u)" = 0 ] || { echo "fragment-bench.sh: needs root (ip netns, iptables)" >&2; exit 2; }
work="${FB_WORK:-/tmp/atena-fragment-bench}"
mkdir -p "$work"
nfq_src="${NETEM_NFQ_SRC:-$here/../../../shared/tools/netem-nfq/nfq-netem.c}"
[ -x "$work/nfq-netem" ] || cc -O2 -o "$work/nfq-netem" "$nfq_src" -lnetfilter_queue -lnfnetlink
L=$1 D=$2; shift 2
A=atena_fb_a B=atena_fb_b
pids=()
cleanup() {
  local p
  for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; wait "$p" 2>/dev/null || true; done
  ip netns del $A 2>/dev/null || true
  ip netns del $B 2>/dev/null || true
}
trap cleanup EXIT
cleanup
ip netns add $A
ip netns add $B
ip link add atena_fba type veth peer name atena_fbb
ip link set atena_fba netns $A
ip link set atena_fbb netns $B
ip -n $A addr add 10.93.1.1/24 dev atena_fba
ip -n $B addr add 10.93.1.2/24 dev atena_fbb
for ns in $A $B; do ip -n $ns link set lo up; done
ip -n $A link set atena_fba up
ip -n $B link set atena_fbb up
loss=$(awk -v p="$L" 'BEGIN { printf "%.4f", p / 100 }')
for side in "$A:atena_fba:1" "$B:atena_fbb:2"; do
  IFS=: read -r ns dev seed <<<"$side"
  ip netns exec "$ns" iptables -t mangle -A PREROUTING -i "$dev" -j NFQUEUE --queue-num 1
  ip netns exec "$ns" "$work/nfq-netem" 1 "$loss" "$D" "$seed" "$work/nfq_$ns.json" >/dev/null 2>&1 &
  pids+=($!)
done
sleep 0.3
ip netns exec $B "$bench" sub 10.93.1.1 "$@" &
pids+=($!)
timeout 600 ip netns exec $A "$bench" pub 10.93.1.2 "$@"
