# shellcheck shell=bash disable=SC2154,SC2034  # the caller sets me, A, B, ... and reads what is set here
# Sourced (not run) by deploy/loss-test.sh and deploy/partition-test.sh: two network namespaces
# joined by a veth, the Fast DDS discovery server in the first, and stopping everything a test
# started. Bash (arrays); the caller runs under `set -euo pipefail` and sets
#   me                   its own name, the prefix of every message
#   A B, VA VB, IPA IPB  the namespaces, their veth ends and those ends' addresses (a /24)
# before calling anything here. Every process a test starts goes into `pids`: teardown stops them
# newest first, then removes the namespaces; the caller installs it (trap teardown EXIT).

die() { echo "$me: $*" >&2; exit 2; }
source "$(dirname "${BASH_SOURCE[0]}")/stop-lib.sh"  # stop_pid

pids=()
stop_grace_s=30  # between SIGINT and SIGKILL, in teardown and in the tests' own stop_pid calls
discovery_port=11811

teardown() {
  local i
  for ((i = ${#pids[@]} - 1; i >= 0; i--)); do stop_pid "${pids[$i]}" "$stop_grace_s" || true; done
  pids=()
  ip netns del "$A" 2>/dev/null || true
  ip netns del "$B" 2>/dev/null || true
}

netns_up() {  # $A and $B with loopback, joined by the veth $VA (at $IPA) – $VB (at $IPB)
  ip netns add "$A"
  ip netns add "$B"
  ip link add "$VA" type veth peer name "$VB"
  ip link set "$VA" netns "$A"
  ip link set "$VB" netns "$B"
  ip -n "$A" addr add "$IPA/24" dev "$VA"
  ip -n "$B" addr add "$IPB/24" dev "$VB"
  for ns in "$A" "$B"; do ip -n "$ns" link set lo up; done
  ip -n "$A" link set "$VA" up
  ip -n "$B" link set "$VB" up
}

# The server binary itself: the `fastdds discovery` wrapper is a Python process that ignores the
# SIGINT of a background job and, killed, leaves the server running in the deleted namespace.
find_discovery_server() {  # sets $server
  server="$(command -v fast-discovery-server || true)"
  [ -n "$server" ] || die "fast-discovery-server not found (apt-get install fastdds-tools)"
}

start_discovery() {  # PROFILES LOG: the server in $A on $IPA:$discovery_port, given a second to start
  # The server gets the profile's datagram limit too: it relays discovery data to the clients,
  # whose receive buffers are only that large.
  local xml=()
  grep -q 'profile_name="atena_discovery_server"' "$1" && xml=(-x "atena_discovery_server@$1")
  ip netns exec "$A" "$server" -i 0 -l "$IPA" -p "$discovery_port" "${xml[@]}" >"$2" 2>&1 &
  pids+=($!)
  sleep 1
}
