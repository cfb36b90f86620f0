#!/usr/bin/env bash
# Two "hosts" on one machine: network namespaces atena_a (10.77.0.1) and atena_b (10.77.0.2)
# joined by a veth pair. The discovery server and the learner + oracle run in atena_a, the agent
# in atena_b, all with the atena_multihost profile — the README's multi-host setup, verified
# without a second machine. Needs root (ip netns); removes the namespaces on exit. With packet loss
# and delay, and measured: deploy/loss-test.sh.
# Usage: sudo deploy/multihost-netns.sh [--security] [episodes, default 30]
#   --security: every participant secured with the PKI in $ATENA_DATA_DIR/pki (made if missing),
#   and no discovery server: Fast DDS 2.9's server cannot relay secured discovery (a secured
#   participant's GUID prefix is derived from its certificate, so clients no longer find the
#   server's fixed prefix, and 2.9.1's server has no secure discovery endpoints; both came in
#   Fast DDS 2.10). The hosts announce to each other instead (--peers, unicast simple discovery).
set -euo pipefail
cd "$(dirname "$0")/.."
secure=0
if [ "${1:-}" = --security ]; then secure=1; shift; fi
n="${1:-30}"
data="${ATENA_DATA_DIR:-data}"
bin="$PWD/build/bin"
cleanup() {
  for ns in atena_a atena_b; do
    ip netns pids "$ns" 2>/dev/null | xargs -r kill -INT 2>/dev/null || true
  done
  sleep 1
  ip netns del atena_a 2>/dev/null || true
  ip netns del atena_b 2>/dev/null || true
}
trap cleanup EXIT
cleanup
ip netns add atena_a
ip netns add atena_b
ip link add atena_va type veth peer name atena_vb
ip link set atena_va netns atena_a
ip link set atena_vb netns atena_b
ip -n atena_a addr add 10.77.0.1/24 dev atena_va
ip -n atena_b addr add 10.77.0.2/24 dev atena_vb
for ns in atena_a atena_b; do ip -n "$ns" link set lo up; done
ip -n atena_a link set atena_va up
ip -n atena_b link set atena_vb up
# The R2R recipe for every process, with the multi-host participant.
mh=(--config "$PWD/deploy/config/r2r.textproto" --dds-profile atena_multihost --discovery-server 10.77.0.1:11811
  --log-level warn)
logs="$data/logs"
mkdir -p "$logs"
if [ "$secure" = 1 ]; then
  ./deploy/security/make-pki.sh "$data/pki" > /dev/null
  mh=(--config "$PWD/deploy/config/r2r.textproto" --dds-profile atena_multihost --peers 10.77.0.1,10.77.0.2
    --security "$data/pki" --log-level warn)
else
  # The server takes the profile's datagram limit too: clients receive no datagram larger than that.
  ip netns exec atena_a fastdds discovery -i 0 -l 10.77.0.1 -p 11811 \
    -x "atena_discovery_server@$PWD/deploy/dds/profiles.xml" > "$logs/netns_discovery.log" 2>&1 &
  sleep 1
fi
ip netns exec atena_a "$bin/atena-learner" --fresh --checkpoint "$data/r2r.ckpt" "${mh[@]}" > "$logs/netns_learner.log" 2>&1 &
ip netns exec atena_a "$bin/atena-oracle" --world "$data/world" "${mh[@]}" > "$logs/netns_oracle.log" 2>&1 &
ip netns exec atena_b "$bin/atena-agent" --fresh --checkpoint "$data/r2r.ckpt" --world "$data/world" --max-episodes "$n" \
  "${mh[@]}" --summary "$data/netns_agent.json"
