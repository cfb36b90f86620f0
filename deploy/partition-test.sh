#!/usr/bin/env bash
# A network partition in the middle of an async run (the requirement: "a 60 s partition in an
# async run loses nothing"; the bug it guards against: a 30 s partition made an async agent exit 1
# with no output).
# Two fresh network namespaces joined by a veth: the discovery server, the learner and the
# scripted oracle in atena_pt_a (10.79.0.1), one ASYNC agent in atena_pt_b (10.79.0.2), all with
# the atena_multihost profile, --fresh, each process with its own ATENA_STATE_DIR, on a domain of
# their own. The agent streams EPISODES episodes; once the learner has acknowledged AFTER of them
# (as the agent reports it), every packet on the veth is dropped, both ways, in both namespaces,
# for PARTITION seconds; then the link is given back. The agent is never touched.
#
# How the link is cut (--cut):
#   drop  (default) iptables DROP on the veth, INPUT and OUTPUT, in both namespaces: interfaces,
#         addresses and routes stay, every send "succeeds" and nothing arrives — what hosts see
#         when a switch, a router or a cable between them fails, the common partition.
#   link  `ip link set down` on both veth ends: sends fail at once (no route), which is a host's
#         own NIC going away rather than a partition of the network between hosts.
#
# Reported (one table): episodes navigated, trajectories the learner received (unique) and
# finished, acknowledged / left unacknowledged at the agent, resends and duplicates, labels
# requested / applied / lost, updates applied twice, the agent's exit code, wall time, the longest
# navigation stall (the agent's max_stall_ms: time an episode spent outside navigation) and the
# longest gap between two finished episodes seen from outside, and how many episodes the agent
# finished while the link was cut (async never blocks: its outbox holds the trajectories).
# Exit status 0 only when nothing was lost (every navigated episode received and finished by the
# learner, none left unacknowledged, no label lost), nothing was applied twice, and the agent
# exited 0 (it exits 1 exactly when it gives up on unacknowledged trajectories). The stall is
# compared with the async stall bound (100 ms) and marked "over", but does not fail the run: a
# loaded 2-core machine alone exceeds it now and then.
#
# Usage: sudo deploy/partition-test.sh [--episodes N] [--partition S] [--after K] [--cut drop|link]
#                                      [--timeout S] [--domain D] [--out DIR] [-- AGENT-FLAGS...]
#   --episodes 300  --partition 60 (seconds)  --after 50 (acknowledged episodes before the cut)
#   --cut drop  --timeout 900 (seconds for the whole run; longer is reported as hung)
#   --domain 79  --out: a new /tmp/atena-partition.XXXXXX
#   AGENT-FLAGS: passed to atena-agent as they are (e.g. -- --drain-timeout 300); by default the
#   agent runs with its own defaults (--drain-timeout 120, --wait-learner 30).
# Binaries: $ATENA_BIN_DIR (default build/bin); data: $ATENA_DATA_DIR (default data: world and
# r2r.ckpt, made by deploy/quickstart.sh). Needs root (ip netns), iptables and fastdds-tools
# (deploy/install-deps.sh). Everything it starts is stopped and the namespaces removed on exit or
# Ctrl-C. One run at a time: the namespaces have fixed names.
set -euo pipefail
cd "$(dirname "$0")/.."
repo="$PWD"
me=partition-test.sh
. "$repo/deploy/netns-lib.sh"  # die, netns_up, start_discovery, pids, stop_pid, teardown
usage() { sed -n '2,/^set -euo/p' "$0" | sed '$d; s/^# \{0,1\}//'; }

episodes=300 partition_s=60 after=50 cut=drop timeout_s=900 domain=79 out=""
agent_extra=()
while [ $# -gt 0 ]; do
  case "$1" in
    --episodes|--partition|--after|--cut|--timeout|--domain|--out)
      [ $# -ge 2 ] || die "$1 needs a value (see --help)"
      case "$1" in
        --episodes) episodes="$2" ;; --partition) partition_s="$2" ;; --after) after="$2" ;;
        --cut) cut="$2" ;; --timeout) timeout_s="$2" ;; --domain) domain="$2" ;; --out) out="$2" ;;
      esac
      shift 2 ;;
    --) shift; agent_extra=("$@"); break ;;
    -h|--help) usage; exit 0 ;;
    *) die "unknown argument '$1' (see --help)" ;;
  esac
done
for v in episodes partition_s after timeout_s domain; do
  [[ "${!v}" =~ ^[0-9]+$ ]] || die "--${v%_s} must be a whole number, got '${!v}'"
done
[ "$episodes" -ge 1 ] || die "--episodes must be at least 1"
[ "$partition_s" -ge 1 ] || die "--partition must be at least 1 second"
[ "$after" -lt "$episodes" ] || die "--after ($after) must be below --episodes ($episodes): the cut must come mid-run"
[ "$domain" -le 232 ] || die "--domain must be in 0..232, got $domain"
[ "$timeout_s" -gt "$partition_s" ] || die "--timeout ($timeout_s s) must exceed --partition ($partition_s s)"
case "$cut" in drop|link) ;; *) die "--cut must be drop or link, got '$cut'" ;; esac
[ "$(id -u)" = 0 ] || die "needs root (ip netns, iptables)"
command -v ip >/dev/null || die "ip (iproute2) not found"
[ "$cut" != drop ] || command -v iptables >/dev/null || die "iptables not found (deploy/install-deps.sh installs it)"
command -v python3 >/dev/null || die "python3 is needed to read the JSON summaries"
find_discovery_server
bin="$(realpath -m "${ATENA_BIN_DIR:-build/bin}")"
data="$(realpath -m "${ATENA_DATA_DIR:-data}")"
profiles="$repo/deploy/dds/profiles.xml"
for f in "$bin/atena-learner" "$bin/atena-oracle" "$bin/atena-agent" "$data/r2r.ckpt" "$data/world" "$profiles"; do
  [ -e "$f" ] || die "$f is missing (deploy/build.sh release; deploy/quickstart.sh makes the data)"
done
out="${out:-$(mktemp -d /tmp/atena-partition.XXXXXX)}"
mkdir -p "$out"
out="$(realpath "$out")"

A=atena_pt_a B=atena_pt_b VA=atena_pta VB=atena_ptb IPA=10.79.0.1 IPB=10.79.0.2
for ns in "$A" "$B"; do
  ! ip netns list | grep -qw "$ns" || die "namespace $ns exists: another partition-test.sh is running (or: ip netns del $ns)"
done
# A domain of its own: the namespaces share /dev/shm with the host, and Fast DDS names its
# shared-memory ports after the domain (the profile uses none, but a copy given by hand may).
export ATENA_DOMAIN_ID="$domain"

trap teardown EXIT
trap 'echo "$me: interrupted" >&2; exit 130' INT TERM

netns_up

set_link() {  # cut|restore: the DROP rules inserted (-I) or deleted (-D), or the veth ends down or up
  local rule=-I state=down side ns dev
  [ "$1" = cut ] || rule=-D state=up
  for side in "$A:$VA" "$B:$VB"; do
    IFS=: read -r ns dev <<<"$side"
    if [ "$cut" = drop ]; then
      ip netns exec "$ns" iptables "$rule" INPUT -i "$dev" -j DROP
      ip netns exec "$ns" iptables "$rule" OUTPUT -o "$dev" -j DROP
    else
      ip -n "$ns" link set "$dev" "$state"
    fi
  done
}
restore_link() {
  [ "$cut" != drop ] || drops=$(dropped_packets)  # the counters go with the rules
  set_link restore
}
drops=-
dropped_packets() {  # packets the DROP rules counted so far, both namespaces
  local n=0 ns c
  for ns in "$A" "$B"; do
    for c in INPUT OUTPUT; do
      n=$((n + $(ip netns exec "$ns" iptables -L "$c" -v -x -n | awk '$3 == "DROP" { s += $1 } END { printf "%d", s }')))
    done
  done
  echo "$n"
}

# ---- the run -------------------------------------------------------------------------------
mh=(--config "$repo/deploy/config/r2r.textproto" --dds-profiles "$profiles" --dds-profile atena_multihost
  --discovery-server "$IPA:$discovery_port" --log-level info)
for role in learner oracle agent; do mkdir -p "$out/state-$role"; done
preds="$out/state-agent/agent-agent-1/predictions.jsonl"
start_discovery "$profiles" "$out/discovery.log"
ATENA_STATE_DIR="$out/state-learner" ip netns exec "$A" "$bin/atena-learner" "${mh[@]}" --fresh \
  --checkpoint "$data/r2r.ckpt" --summary "$out/learner.json" >"$out/learner.log" 2>&1 &
pids+=($!)
ATENA_STATE_DIR="$out/state-oracle" ip netns exec "$A" "$bin/atena-oracle" "${mh[@]}" --world "$data/world" \
  --summary "$out/oracle.json" >"$out/oracle.log" 2>&1 &
pids+=($!)
sleep 1
for i in 1 2; do  # a learner or oracle that cannot start would make every number below meaningless
  role=oracle; [ "$i" = 2 ] || role=learner
  kill -0 "${pids[$i]}" 2>/dev/null || { tail -n 3 "$out/$role.log" >&2; die "the $role exited at start (its log above)"; }
done
t0=$(date +%s.%N)
ATENA_STATE_DIR="$out/state-agent" ip netns exec "$B" "$bin/atena-agent" "${mh[@]}" --mode async --fresh \
  --checkpoint "$data/r2r.ckpt" --world "$data/world" --max-episodes "$episodes" \
  --predictions "$out/predictions.json" --summary "$out/agent.json" "${agent_extra[@]}" >"$out/agent.log" 2>&1 &
agent=$!
pids+=($agent)

now() { date +%s.%N; }
since() { awk -v a="$(now)" -v b="$1" 'BEGIN { printf "%.1f", a - b }'; }
lines() { [ -f "$preds" ] && wc -l <"$preds" || echo 0; }
# Acknowledged episodes as the agent reports them: its summary (rewritten every 25 episodes while
# navigating, then once at exit) says how many are done and how many are still unacknowledged.
# Pure bash: this runs in the polling loop, and a python3 start costs ~0.3 s on a loaded machine.
jfield() {  # TEXT KEY: the integer value of "KEY" in a flat JSON text, or ""
  [[ "$1" =~ \"$2\":\ *([0-9]+) ]] && echo "${BASH_REMATCH[1]}" || true
}
acked() {
  local j="" done left
  [ -f "$out/agent.json" ] && j="$(<"$out/agent.json")"
  done=$(jfield "$j" episodes_done)
  left=$(jfield "$j" unacknowledged)
  [ -n "$left" ] || left=$(jfield "$j" backlog_left)
  echo $(( ${done:-0} - ${left:-0} ))
}
log() { echo "  [$(since "$t0") s] $*"; }

echo "$me: $episodes async episodes, $partition_s s partition ($cut) after $after acknowledged; artefacts in $out"
phase=before t_cut="" t_restore="" n_cut=- n_restore=- acked_cut=- last_n=0 t_last="" max_gap=0 gap_cut=0 hung=0
deadline=$(awk -v a="$t0" -v t="$timeout_s" 'BEGIN { printf "%.3f", a + t }')
while kill -0 "$agent" 2>/dev/null; do
  t=$(now)
  n=$(lines)
  # The longest time between two finished episodes while navigating (start and drain excluded).
  if [ "$n" -gt "$last_n" ]; then
    if [ -n "$t_last" ]; then
      max_gap=$(awk -v g="$max_gap" -v a="$t" -v b="$t_last" 'BEGIN { d = a - b; print (d > g) ? d : g }')
    fi
    last_n=$n t_last=$t
  fi
  a=$(acked)
  if [ "$phase" = before ] && [ "$a" -ge "$after" ]; then
    set_link cut
    t_cut=$t n_cut=$n acked_cut=$a phase=cut
    log "link cut: $n episodes navigated, $acked_cut acknowledged"
  elif [ "$phase" = cut ] && awk -v a="$t" -v b="$t_cut" -v p="$partition_s" 'BEGIN { exit !(a - b >= p) }'; then
    restore_link
    t_restore=$t n_restore=$n phase=restored
    log "link restored after $(awk -v a="$t" -v b="$t_cut" 'BEGIN { printf "%.1f", a - b }') s: $n episodes navigated" \
      "($((n - n_cut)) during the partition)"
  fi
  if awk -v a="$t" -v d="$deadline" 'BEGIN { exit !(a > d) }'; then
    hung=1
    log "the agent did not finish within $timeout_s s: stopping it"
    break
  fi
  sleep 0.1
done
[ "$phase" != cut ] || { restore_link; n_restore=$(lines); t_restore=$(now); log "agent gone during the partition; link restored"; }
agent_rc=0
stop_pid "$agent" "$stop_grace_s" || agent_rc=$?
wall=$(since "$t0")
log "agent exited with $agent_rc"
# The last human labels of an async run may still be on their way (the agent's drain ends at the
# learner's "pending" acks).
sleep 3
oracle_rc=0 learner_rc=0
stop_pid "${pids[2]}" "$stop_grace_s" || oracle_rc=$?
stop_pid "${pids[1]}" "$stop_grace_s" || learner_rc=$?
teardown

# ---- the table -----------------------------------------------------------------------------
num() {  # FILE KEY: the number, or "-"
  python3 -c 'import json,sys
v = json.load(open(sys.argv[1])).get(sys.argv[2])
print("-" if v is None else (int(v) if isinstance(v, (bool, int)) or float(v).is_integer() else round(float(v), 1)))' "$1" "$2" 2>/dev/null || echo -
}
A_() { num "$out/agent.json" "$1"; }
L_() { num "$out/learner.json" "$1"; }
navigated=$(lines)
received=$(L_ received)
fails=0
row() {  # NAME VALUE [EXPECTED]: a check when EXPECTED is given ("=X" or "<X")
  local ok=""
  case "${3:-}" in
    =*) ok=ok; [ "$2" = "${3#=}" ] || ok=FAIL ;;
    \<*) ok=ok; awk -v v="$2" -v m="${3#<}" 'BEGIN { exit !(v != "-" && v + 0 < m + 0) }' || ok=over ;;
  esac
  [ "$ok" != FAIL ] || fails=$((fails + 1))
  printf '  %-52s %12s  %-8s %s\n' "$1" "$2" "${3:-}" "$ok"
}
if [ "$received" = - ]; then
  finished=- labels_lost=- applied_twice=-
else
  finished=$(($(L_ self_labeled) + $(L_ human_answered) + $(L_ timeouts_self) + $(L_ timeouts_skipped)))
  labels_lost=$(($(L_ human_requested) - $(L_ human_answered) - $(L_ timeouts_self) - $(L_ timeouts_skipped) - $(L_ pending_human)))
  # One update per episode routed to a label (self, human, or self after a timeout); more is twice.
  applied_twice=$(($(L_ updates) - $(L_ self_labeled) - $(L_ human_answered) - $(L_ timeouts_self)))
  [ "$applied_twice" -ge 0 ] || applied_twice=0
fi
backlog=$(A_ backlog_left)
acked_final=-
[ "$backlog" = - ] || acked_final=$((navigated - backlog))
echo
echo "== partition test: $episodes async episodes, $partition_s s cut ($cut) after $acked_cut acknowledged"
printf '  %-52s %12s  %-8s %s\n' "" value expected ""
row "episodes navigated (predictions.jsonl)" "$navigated" "=$episodes"
row "learner: trajectories received (unique)" "$received" "=$navigated"
row "learner: finished (self + human + timed out)" "$finished" "=$navigated"
row "agent: acknowledged" "$acked_final" "=$navigated"
row "agent: left unacknowledged (backlog_left)" "$backlog" "=0"
row "agent: trajectories resent" "$(A_ resent)"
row "agent: duplicate acks" "$(A_ duplicate_acks)"
row "learner: duplicate trajectories (not applied again)" "$(L_ duplicate_trajectories)"
row "learner: labels requested" "$(L_ human_requested)"
row "learner: labels applied" "$(L_ human_answered)"
row "learner: labels timed out" "$(($(L_ timeouts_self) + $(L_ timeouts_skipped)))"
row "learner: labels still waiting" "$(L_ pending_human)"
row "labels lost (requested - applied - timed out - waiting)" "$labels_lost" "=0"
row "learner: updates" "$(L_ updates)"
row "learner: updates applied twice" "$applied_twice" "=0"
row "agent exit code" "$agent_rc" "=0"
row "learner / oracle exit codes (SIGINT)" "$learner_rc/$oracle_rc"
row "agent: max_stall_ms (time outside navigation)" "$(A_ max_stall_ms)" "<100"
row "longest gap between two finished episodes, s" "$(awk -v g="$max_gap" 'BEGIN { printf "%.2f", g }')"
row "episodes navigated before the cut / during it" "$n_cut/$([ "$n_restore" = - ] || [ "$n_cut" = - ] && echo - || echo $((n_restore - n_cut)))"
kept=-
if [ "$n_cut" != - ] && [ "$n_restore" != - ]; then
  if [ "$n_cut" -ge "$episodes" ]; then kept="n/a (done before the cut)"; elif [ "$n_restore" -gt "$n_cut" ]; then kept=yes; else kept=no; fi
fi
case "$kept" in yes|no) row "agent kept navigating during the partition" "$kept" "=yes" ;;
  *) row "agent kept navigating during the partition" "$kept" ;; esac
row "packets dropped by the partition" "$drops"
row "agent: wall s (start to exit)" "$wall"
row "agent: weights applied / final version" "$(A_ weights_applied)/$(A_ final_version)"
[ "$hung" = 0 ] || { echo "  hung: the agent was stopped after $timeout_s s"; fails=$((fails + 1)); }
[ "$phase" != before ] || { echo "  the link was never cut: fewer than $after episodes were acknowledged"; fails=$((fails + 1)); }
if [ "$agent_rc" != 0 ]; then
  echo "  agent's last log lines:"
  tail -n 5 "$out/agent.log" | sed 's/^/    /'
fi
echo "$me: $fails failed check(s); logs and summaries in $out"
[ "$fails" = 0 ]
