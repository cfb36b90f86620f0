#!/usr/bin/env bash
# Memory over a long stream (it must stay bounded): a durable atena-learner, the scripted
# atena-oracle and a scripted atena-console (two labelers competing for the same requests: one
# answers, the other sees the request closed or gets a kDuplicate LabelAck) serve AGENTS async
# agents that stream EPISODES episodes in total. The split (val_unseen of the embedded world) is
# shorter than that, so each agent streams it several times with --fresh: every run has a new run
# id, hence new episode uids, and the learner sees them all as new episodes.
# Every ~2 s VmRSS (and of it RssAnon, the heap, and RssShmem, Fast DDS shared-memory segments)
# of learner, oracle and console goes into $out/rss.tsv, beside the episodes the agents have
# finished so far (the sum of their summaries' episodes_done, written every 25 episodes). Once
# every agent is done (all its trajectories acknowledged) the roles are stopped with SIGINT and
# write their summaries. A stream that makes no progress for STALL s (default 120) is a stall:
# reported, and the run ends there.
# At the end: VmRSS after the warm-up (the first sample at >= WARMUP episodes) and at the end, the
# growth in MB and KB per episode, a least-squares slope, the RssAnon/RssShmem part of the growth,
# for each process; and the counters that show labels flowed (learner human_answered,
# oracle/console answered and confirmed). Verdict: every process's heap (RssAnon) grew < LIMIT_MB
# after the warm-up (VmRSS growth beyond that from shared-memory pages is noted, not judged: it
# stops at the segments' size), the learner received every episode, no agent was left with
# unacknowledged trajectories.
# Usage: deploy/memory-soak.sh [--episodes N] [--agents K] [--max-backlog N] [--warmup N] [--limit-mb MB]
#                              [--stall S] [--out DIR] [--no-console] [--no-oracle] [--profiles XML]
#                              [-- LEARNER FLAGS...]
#   defaults: 12000 episodes, 4 agents, warm-up 1000 episodes, limit 5 MB, out data/memory_soak.
#   --max-backlog (default 50) caps each agent's unacknowledged trajectories: agents navigate
#   faster than the learner adapts, and an unbounded backlog would put queue depth (DDS histories
#   holding thousands of trajectories) into the RSS instead of what the tables keep.
#   Flags after -- go to the learner (e.g. -- --durable=false, to compare without the journal);
#   --profiles: Fast DDS XML profiles for every process (default deploy/dds/profiles.xml).
# Needs build/bin and $ATENA_DATA_DIR/{world,r2r.ckpt} (deploy/quickstart.sh makes them). Domain:
# $ATENA_DOMAIN_ID (default 210); state (journals, outboxes): $out/state. Exit code 1 when the
# verdict fails or no label was answered; everything started is stopped on exit.
set -euo pipefail
cd "$(dirname "$0")/.."
episodes=12000 agents=4 warmup=1000 limit_mb=5 out="" console=1 oracle=1 backlog_max=50 stall_s=120
learner_extra=()
while [ $# -gt 0 ]; do
  case "$1" in
    --episodes) episodes="$2"; shift 2 ;;
    --agents) agents="$2"; shift 2 ;;
    --max-backlog) backlog_max="$2"; shift 2 ;;
    --stall) stall_s="$2"; shift 2 ;;
    --warmup) warmup="$2"; shift 2 ;;
    --limit-mb) limit_mb="$2"; shift 2 ;;
    --out) out="$2"; shift 2 ;;
    --no-console) console=0; shift ;;
    --no-oracle) oracle=0; shift ;;
    --profiles) export ATENA_DDS_PROFILES="$(realpath "$2")"; shift 2 ;;
    --) shift; learner_extra=("$@"); break ;;
    -h|--help) sed -n '2,32p' "$0"; exit 0 ;;
    *) echo "memory-soak.sh: unknown argument '$1' (see --help)" >&2; exit 2 ;;
  esac
done
data="${ATENA_DATA_DIR:-data}"
bin=build/bin
cfg=deploy/config/r2r.textproto
for f in "$bin/atena-learner" "$bin/atena-oracle" "$bin/atena-console" "$bin/atena-agent" "$data/r2r.ckpt" \
  "$data/world/R2R_val_unseen.json"; do
  [ -e "$f" ] || { echo "memory-soak.sh: $f is missing (deploy/quickstart.sh builds and makes it)" >&2; exit 2; }
done
out="${out:-$data/memory_soak}"
# Only a previous soak's directory (it has rss.tsv) or an empty one is replaced.
if [ -d "$out" ] && [ ! -f "$out/rss.tsv" ] && [ -n "$(ls -A "$out")" ]; then
  echo "memory-soak.sh: $out exists and is not a previous soak's output; choose another --out" >&2
  exit 2
fi
rm -rf "$out"
mkdir -p "$out/agents"
export ATENA_DOMAIN_ID="${ATENA_DOMAIN_ID:-210}"
export ATENA_STATE_DIR="$out/state"
export ATENA_LOG_DIR="$out/logs"
source deploy/service-lib.sh  # svc_*; and stop_pids, from the stop-lib.sh it sources

field() { { grep -o "\"$2\": *[-0-9.e+]*" "$1" 2>/dev/null || true; } | head -n 1 | sed 's/.*: *//'; }
# VmRSS, and of it RssAnon (the heap: tables, histories) and RssShmem (shared-memory segments of
# Fast DDS peers, mapped and touched), in KB; NA once the process is gone.
mem_kb() {
  local v=""
  [ -n "$1" ] && [ -r "/proc/$1/status" ] &&
    v=$(awk '/^VmRSS:/ {r = $2} /^RssAnon:/ {a = $2} /^RssShmem:/ {s = $2} END {if (r != "") print r "\t" a "\t" s}' \
      "/proc/$1/status" 2>/dev/null)
  printf '%b' "${v:-NA\tNA\tNA}"
}
now_s() { date +%s.%N; }
since() { awk -v a="$1" -v b="$(now_s)" 'BEGIN {printf "%.1f", b - a}'; }
sum_field() {  # the sum of a number field over the agents' summaries (0 when there are none)
  { cat "$out"/agents/*.json 2>/dev/null || true; } | { grep -o "\"$1\": *[0-9]*" || true; } |
    awk -F': *' '{s += $2} END {print s + 0}'
}
episodes_done() {  # the agents' own progress: each run's summary, replaced every 25 episodes
  sum_field episodes_done
}

sampler_pid="" agent_loops=()
agent_pid() {  # agent i's current process, if it is still that agent (pids are reused)
  local p
  p=$(cat "$out/agents/pid-$1" 2>/dev/null) || return 1
  { tr '\0' ' ' < "/proc/$p/cmdline"; } 2>/dev/null | grep -q -- "atena-agent .*--id soak-$1 " && echo "$p"
}
stop_agents() {  # every loop, then the agents (SIGINT to all; SIGKILL after 10 s)
  local i p agent_pids=()
  for i in "${!agent_loops[@]}"; do
    kill "${agent_loops[$i]}" 2>/dev/null || true
    if p=$(agent_pid "$i"); then agent_pids+=("$p"); fi
  done
  stop_pids 10 "${agent_pids[@]}"  # not our children (the loops'): nothing to reap
}
cleanup() {
  local rc=$?
  trap - EXIT INT TERM
  [ -n "$sampler_pid" ] && kill "$sampler_pid" 2>/dev/null || true
  stop_agents
  svc_stop_all
  wait 2>/dev/null || true
  exit "$rc"
}
trap cleanup EXIT INT TERM

common=(--config "$cfg" --log-level warn)
t_start=$(now_s)
svc_start learner "$bin/atena-learner" "${common[@]}" --checkpoint "$data/r2r.ckpt" --fresh \
  --summary "$out/learner.json" "${learner_extra[@]}"
[ "$oracle" = 1 ] && svc_start oracle "$bin/atena-oracle" "${common[@]}" --world "$data/world" --summary "$out/oracle.json"
[ "$console" = 1 ] && svc_start console "$bin/atena-console" --scripted "${common[@]}" --world "$data/world" --id console-soak
sleep 2

header="t_s\tepisodes"
for p in learner oracle console; do header+="\t${p}_rss_kb\t${p}_anon_kb\t${p}_shmem_kb"; done
echo -e "$header" > "$out/rss.tsv"
(
  while true; do
    printf '%s\t%s\t%s\t%s\t%s\n' "$(since "$t_start")" "$(episodes_done)" \
      "$(mem_kb "${SVC_PIDS[learner]:-}")" "$(mem_kb "${SVC_PIDS[oracle]:-}")" "$(mem_kb "${SVC_PIDS[console]:-}")" \
      >> "$out/rss.tsv"
    sleep 2
  done
) &
sampler_pid=$!

# Agent i streams its share in passes: --max-episodes larger than the split streams the whole
# split, so each pass subtracts what its summary says it did. Each pass has its own summary file.
for i in $(seq "$agents"); do
  share=$((episodes / agents + (i <= episodes % agents ? 1 : 0)))
  (
    pass=0 left=$share
    while [ "$left" -gt 0 ]; do
      s="$out/agents/soak-$i-$pass.json"
      "$bin/atena-agent" "${common[@]}" --checkpoint "$data/r2r.ckpt" --world "$data/world" --fresh --mode async \
        --id "soak-$i" --seed "$((i * 100 + pass))" --max-episodes "$left" --max-backlog "$backlog_max" --summary "$s" \
        >> "$ATENA_LOG_DIR/agent-$i.log" 2>&1 &
      echo $! > "$out/agents/pid-$i"
      rc=0
      wait $! || rc=$?
      d=$(field "$s" episodes_done)
      if [ "$rc" != 0 ] || [ "${d:-0}" -le 0 ]; then
        echo "agent soak-$i pass $pass: exit code $rc, ${d:-0} episodes; this agent stops" >> "$ATENA_LOG_DIR/agent-$i.log"
        break
      fi
      left=$((left - d)) pass=$((pass + 1))
    done
  ) &
  agent_loops[$i]=$!
done
# Until every agent loop is done; a stream that makes no progress for stall_s (longer than any
# healthy pause: an agent's final drain takes seconds) is a stall: reported, and the agents stopped.
stalled=0 last=-1 last_t=$SECONDS
while :; do
  running=0
  for i in "${!agent_loops[@]}"; do kill -0 "${agent_loops[$i]}" 2>/dev/null && running=$((running + 1)); done
  [ "$running" = 0 ] && break
  now_done=$(episodes_done)
  if [ "$now_done" != "$last" ]; then
    last=$now_done last_t=$SECONDS
  elif [ $((SECONDS - last_t)) -ge "$stall_s" ]; then
    echo "STALL: no episode finished for $stall_s s at $now_done episodes ($running agents still running)" >&2
    stalled=1
    break
  fi
  sleep 2
done
t_agents=$(since "$t_start")
[ "$stalled" = 1 ] && stop_agents
agent_loops=()
backlog=$(sum_field backlog_left)
sleep 5  # the labels of the last human-routed episodes
kill "$sampler_pid" 2>/dev/null || true
wait "$sampler_pid" 2>/dev/null || true
sampler_pid=""
svc_stop learner
svc_stop oracle
svc_stop console
t_end=$(since "$t_start")

total_done=$(episodes_done)
printf '== memory soak: %d episodes streamed by %d async agents (passes of val_unseen with --fresh), %s s\n' \
  "$total_done" "$agents" "$t_end"
printf 'agents finished after %s s; samples: %s in %s\n' "$t_agents" \
  "$(($(wc -l < "$out/rss.tsv") - 1))" "$out/rss.tsv"
# Warm-up row: the first with >= warmup episodes; end row: the last with the process alive. The
# fit is a least-squares slope of VmRSS against episodes over the rows after the warm-up; anon
# and shmem are the growth of RssAnon and RssShmem over the same rows.
verdict=0 notes=()
grow() {  # column → "warm end growth_mb kb_per_episode fit" in MB / KB, or NA
  awk -F'\t' -v c="$1" -v w="$warmup" 'NR > 1 && $c != "NA" {
      if (!have && $2 >= w) { have = 1; e0 = $2; r0 = $c }
      if (have) { n++; sx += $2; sy += $c; sxx += $2 * $2; sxy += $2 * $c; e1 = $2; r1 = $c } }
    END {
      if (!have || e1 <= e0) { print "NA"; exit }
      d = n * sxx - sx * sx; slope = d > 0 ? (n * sxy - sx * sy) / d : 0
      printf "%.1f %.1f %.2f %.3f %.3f\n", r0 / 1024, r1 / 1024, (r1 - r0) / 1024, (r1 - r0) / (e1 - e0), slope }' \
    "$out/rss.tsv"
}
printf '%-8s %10s %8s %10s %11s %9s %9s %10s\n' process "warm-up MB" "end MB" "growth MB" "KB/episode" "fit KB/ep" \
  "anon MB" "shmem MB"
col=3
for name in learner oracle console; do
  line=$(grow "$col")
  if [ "$line" = NA ]; then
    printf '%-8s %s\n' "$name" "not running, or no sample after the warm-up"
  else
    read -r r0 r1 g kbe fit <<< "$line"
    read -r _ _ ga _ _ <<< "$(grow $((col + 1)))"
    read -r _ _ gs _ _ <<< "$(grow $((col + 2)))"
    printf '%-8s %10s %8s %10s %11s %9s %9s %10s\n' "$name" "$r0" "$r1" "$g" "$kbe" "$fit" "$ga" "$gs"
    # The verdict is on the private heap: RssShmem counts each page of a peer's segment this
    # process has touched (the same physical page the owner already holds), so it climbs up to
    # segment_size per mapped segment and then stops; it is shown, not judged.
    if awk -v g="$ga" -v l="$limit_mb" 'BEGIN {exit !(g >= l)}'; then
      verdict=1
    elif awk -v g="$g" -v l="$limit_mb" 'BEGIN {exit !(g >= l)}'; then
      notes+=("$name: VmRSS grew $g MB, of it $gs MB shared-memory pages (bounded by the segments' size)")
    fi
  fi
  col=$((col + 3))
done

l="$out/learner.json"
printf 'learner: received %s, self %s, human requested %s, answered %s, still waiting %s, timeouts %s, duplicates %s, updates %s\n' \
  "$(field "$l" received)" "$(field "$l" self_labeled)" "$(field "$l" human_requested)" "$(field "$l" human_answered)" \
  "$(field "$l" pending_human)" "$(field "$l" timeouts_self)" "$(field "$l" duplicate_trajectories)" "$(field "$l" updates)"
[ "$oracle" = 1 ] && printf 'oracle:  requests %s, answered %s, confirmed %s (kDuplicate %s, kUnknown %s), withdrawn %s\n' \
  "$(field "$out/oracle.json" requests)" "$(field "$out/oracle.json" answered)" "$(field "$out/oracle.json" confirmed)" \
  "$(field "$out/oracle.json" ack_duplicate)" "$(field "$out/oracle.json" ack_unknown)" "$(field "$out/oracle.json" withdrawn)"
[ "$console" = 1 ] && echo "console: $(grep -h 'requests,' "$ATENA_LOG_DIR/console.log" | tail -n 1)"
received=$(field "$l" received)
if [ "$stalled" = 1 ] || [ "${received:-0}" -lt "$episodes" ]; then
  echo "the learner received ${received:-0} of $episodes episodes" >&2
  verdict=1
fi
if [ "$backlog" -gt 0 ]; then
  echo "agents exited with $backlog trajectories the learner never acknowledged (kept in their outboxes)" >&2
  verdict=1
fi
answered=$(field "$l" human_answered)
if [ "${answered:-0}" -le 0 ] 2>/dev/null || [ -z "$answered" ]; then
  echo "no label was answered: the soak did not exercise the label path" >&2
  verdict=1
fi
for n in "${notes[@]}"; do echo "note: $n"; done
[ "$verdict" = 0 ] && echo "PASS: every process's heap (RssAnon) grew < $limit_mb MB after $warmup episodes" ||
  echo "FAIL: see the table above ($out)"
exit "$verdict"
