#!/usr/bin/env bash
# Soak under kill -9 (what a crash of any role costs, measured): the distributed service — atena-learner,
# atena-oracle and one atena-agent on deploy/config/r2r.textproto, data from $ATENA_DATA_DIR
# (world + r2r.ckpt, made by deploy/quickstart.sh) — runs N episodes twice per mode:
#   ref   uninterrupted;
#   kill  the same commands, with kill -9 of the learner, the agent and the oracle at seeded random
#         points, each killed process restarted at once with the same command (the agent always
#         runs with --resume, so its first start and every restart are the same command).
# Then it compares the two and prints one table per mode: trajectories lost, labels lost, updates
# applied twice, final metrics and weights (the learner's final snapshot), wall time. Sync runs must
# be identical to the last byte; async runs cannot be (weights arrive when they arrive), so there
# only nothing may be lost or applied twice, and no navigation step may stall >= 100 ms.
#
# Kill points (never before the process killed last serves again): sync — after the agent's K-th
# finished episode (its outbox predictions.jsonl), plus a random 0-19 ms so that kills land in
# every phase of an episode; async — the agent the same way, the learner and the oracle at random
# gaps of 0-2 s (the async agent finishes navigating long before the learner has caught up, and
# the learner is what has to survive).
#
# Usage: deploy/soak.sh [--episodes N] [--kills-learner N] [--kills-agent N] [--kills-oracle N]
#                       [--seed S] [--mode sync|async|both] [--out DIR] [--domain D] [--timeout S]
#                       [--report-only]
#   --episodes 1000  --kills-learner 10 --kills-agent 3 --kills-oracle 3  --seed 1 (kill schedule)
#   --mode both  --out $ATENA_DATA_DIR/soak  --domain 200 (ref: D, kill: D+1; async: D+2, D+3)
#   --timeout 1800 (seconds per run; a run that takes longer is reported as hung)
#   --report-only: print the tables of the runs already in --out (same --episodes and --mode)
# Exit status 0 when every check passes. Processes, logs and summaries: <out>/<mode>/<ref|kill>/.
set -euo pipefail
cd "$(dirname "$0")/.."

episodes=1000 kills_learner=10 kills_agent=3 kills_oracle=3 seed=1 mode=both domain=200 timeout_s=1800
report_only=0
data="${ATENA_DATA_DIR:-data}"
out=""
usage() { sed -n '2,/^set -euo/p' "$0" | sed '$d; s/^# \{0,1\}//'; }
while [ $# -gt 0 ]; do
  case "$1" in
    --episodes) episodes="$2"; shift 2 ;;
    --kills-learner) kills_learner="$2"; shift 2 ;;
    --kills-agent) kills_agent="$2"; shift 2 ;;
    --kills-oracle) kills_oracle="$2"; shift 2 ;;
    --seed) seed="$2"; shift 2 ;;
    --mode) mode="$2"; shift 2 ;;
    --out) out="$2"; shift 2 ;;
    --domain) domain="$2"; shift 2 ;;
    --timeout) timeout_s="$2"; shift 2 ;;
    --report-only) report_only=1; shift ;;
    --udp-only) echo "soak: --udp-only is the default now (deploy/dds/profiles.xml has no shared memory)" >&2; shift ;;
    -h|--help) usage; exit 0 ;;
    *) echo "soak: unknown argument '$1' (--help lists them)" >&2; exit 2 ;;
  esac
done
for v in episodes kills_learner kills_agent kills_oracle seed domain timeout_s; do
  [[ "${!v}" =~ ^[0-9]+$ ]] || { echo "soak: --${v//_/-} must be a whole number, got '${!v}'" >&2; exit 2; }
done
case "$mode" in sync|async|both) ;; *) echo "soak: --mode must be sync, async or both, got '$mode'" >&2; exit 2 ;; esac
kills_total=$((kills_learner + kills_agent + kills_oracle))
if [ "$episodes" -lt $((2 * kills_total + 20)) ]; then
  echo "soak: $episodes episodes are too few for $kills_total kills (need >= $((2 * kills_total + 20)))" >&2
  exit 2
fi
bin="${ATENA_BIN_DIR:-build/bin}"
cfg=deploy/config/r2r.textproto
world="$data/world"
ckpt="$data/r2r.ckpt"
out="${out:-$data/soak}"
for f in "$bin/atena-learner" "$bin/atena-agent" "$bin/atena-oracle" "$ckpt" "$world/connectivity/scans.txt"; do
  [ -e "$f" ] || { echo "soak: $f is missing (deploy/build.sh release; deploy/quickstart.sh makes the data)" >&2; exit 2; }
done
command -v protoc > /dev/null || { echo "soak: protoc is needed to read the learner's snapshot" >&2; exit 2; }
mkdir -p "$out"

# ---- processes ------------------------------------------------------------------------------
# One background process per role; every incarnation logs to its own file (<role>.<n>.log).
source deploy/stop-lib.sh  # stop_pid
declare -A PID=() INCARNATION=()
declare -a CMD_learner=() CMD_oracle=() CMD_agent=()
run_dir=""
start_role() {
  local role="$1" n=$((${INCARNATION[$1]:-0} + 1))
  INCARNATION[$role]=$n
  local -n cmd="CMD_$role"
  "${cmd[@]}" > "$run_dir/logs/$role.$n.log" 2>&1 &
  PID[$role]=$!
}
alive() { [ -n "${PID[$1]:-}" ] && kill -0 "${PID[$1]}" 2>/dev/null; }
kill9_role() {
  local pid="${PID[$1]}"
  kill -KILL "$pid" 2>/dev/null || true
  wait "$pid" 2>/dev/null || true
  unset "PID[$1]"
}
# SIGINT, then SIGKILL after 30 s; returns the exit code.
stop_role() {
  local role="$1" pid="${PID[$1]:-}" rc=0
  [ -n "$pid" ] || return 0
  stop_pid "$pid" 30 "soak: $role did not stop within 30 s of SIGINT; killing it" || rc=$?
  unset "PID[$role]"
  return "$rc"
}
cleanup() {
  local role
  for role in "${!PID[@]}"; do stop_role "$role" || true; done
}
trap cleanup EXIT
trap 'echo "soak: interrupted" >&2; exit 130' INT TERM

# ---- summaries ------------------------------------------------------------------------------
# field FILE KEY: the first number or literal for "KEY" in a JSON file ("" when absent).
field() { [ -f "$1" ] && grep -o "\"$2\": *[-0-9.e+a-z]*" "$1" | head -n 1 | sed 's/.*: *//' || true; }
# block FILE OBJECT KEY: KEY inside the (flat) object OBJECT.
block() { [ -f "$1" ] && sed -n "/\"$2\"/,/}/p" "$1" | grep -o "\"$3\": *[-0-9.e+]*" | head -n 1 | sed 's/.*: *//' || true; }
# The learner's adapted weights: the models of its final snapshot (policy tensors, self head and
# version), without the run-specific rest (epoch, episode uids, clock).
weights_sum() {
  local snap="$1/state/learner-learner/snapshot.pb"
  [ -f "$snap" ] || { echo "none"; return; }
  protoc --decode=atena.proto.LearnerSnapshot -I learner/proto learner/proto/learner_state.proto < "$snap" \
    | awk '/^models \{/{on=1} on{print} on&&/^\}/{on=0}' | sha256sum | cut -c1-16
}
lines() { [ -f "$1" ] && wc -l < "$1" || echo 0; }

# ---- one run --------------------------------------------------------------------------------
# run MODE KIND DOMAIN: KIND ref (no kills) or kill (the schedule in EVENTS). Writes
# <dir>/run.env: wall time, kills done, the longest time without a finished episode, problems.
declare -a EVENTS=()  # "role trigger value jitter": lines (agent progress) or time (s after the last restart)
# What each role logs once it serves (the log level of the config is info).
declare -A READY=([learner]="waiting for trajectories" [oracle]="answering" [agent]="starting at weights")
run() {
  local m="$1" kind="$2" dom="$3"
  run_dir="$out/$m/$kind"
  rm -rf "$run_dir"
  mkdir -p "$run_dir/logs"
  PID=() INCARNATION=()
  export ATENA_STATE_DIR="$run_dir/state" ATENA_DOMAIN_ID="$dom"
  CMD_learner=("$bin/atena-learner" --config "$cfg" --checkpoint "$ckpt" --summary "$run_dir/learner.json")
  CMD_oracle=("$bin/atena-oracle" --config "$cfg" --world "$world" --summary "$run_dir/oracle.json")
  CMD_agent=("$bin/atena-agent" --config "$cfg" --checkpoint "$ckpt" --world "$world" --mode "$m" --resume
             --max-episodes "$episodes" --predictions "$run_dir/predictions.json" --summary "$run_dir/agent.json")
  local preds="$run_dir/state/agent-agent-1/predictions.jsonl"
  local t0 now last_kill last_role=learner last_progress max_gap=0 n=0 prev=0 next=0 problems="" agent_rc=0
  local -A killed=([learner]=0 [agent]=0 [oracle]=0)
  t0=$(date +%s.%N)
  start_role learner
  start_role oracle
  start_role agent
  last_kill=$t0 last_progress=$t0
  echo "   $m/$kind: domain $dom, $episodes episodes$([ "$kind" = kill ] && echo ", ${#EVENTS[@]} kills scheduled")"
  while :; do
    now=$(date +%s.%N)
    n=$(lines "$preds")
    # The longest wait between two finished episodes (the start and the final drain excluded).
    if [ "$n" -gt "$prev" ]; then prev=$n last_progress=$now; fi
    if [ "$n" -gt 0 ] && [ "$n" -lt "$episodes" ]; then
      max_gap=$(awk -v a="$max_gap" -v b="$now" -v c="$last_progress" 'BEGIN{g=b-c; print (g>a)?g:a}')
    fi
    if awk -v a="$now" -v b="$t0" -v t="$timeout_s" 'BEGIN{exit !(a-b>t)}'; then
      problems+="hung: not done after ${timeout_s} s at $n episodes; "
      stop_role agent || agent_rc=$?
      break
    fi
    if [ "$kind" = kill ] && [ "$next" -lt "${#EVENTS[@]}" ]; then
      read -r role trig val jitter <<< "${EVENTS[$next]}"
      local due=0
      # No kill before the process killed last serves again (its log says so): every incarnation
      # gets to work. Timed kills count from that moment.
      if [ -z "$last_kill" ] && grep -qs "${READY[$last_role]}" "$run_dir/logs/$last_role.${INCARNATION[$last_role]}.log"; then
        last_kill=$now
      fi
      if [ -z "$last_kill" ]; then
        :
      elif [ "$trig" = lines ]; then
        [ "$n" -ge "$val" ] && due=1
      else
        awk -v a="$now" -v b="$last_kill" -v v="$val" 'BEGIN{exit !(a-b>=v)}' && due=1
      fi
      # An async agent may be done before its kill point: what remains of the schedule is
      # reported as not fired.
      if [ "$due" = 1 ] && [ "$role" = agent ] && ! alive agent; then due=0; fi
      if [ "$due" = 1 ]; then
        sleep "$(printf "0.%03d" "$jitter")"
        printf '     kill -9 %-7s at %4d episodes, %6.1f s\n' "$role" "$(lines "$preds")" \
          "$(awk -v a="$(date +%s.%N)" -v b="$t0" 'BEGIN{print a-b}')"
        kill9_role "$role"
        killed[$role]=$((killed[$role] + 1))
        start_role "$role"
        last_kill="" last_role=$role
        next=$((next + 1))
      fi
    fi
    if ! alive agent; then
      wait "${PID[agent]}" 2>/dev/null || agent_rc=$?
      unset "PID[agent]"
      break
    fi
    sleep 0.01
  done
  local t_agent
  t_agent=$(date +%s.%N)
  [ "$agent_rc" = 0 ] || problems+="agent exited with $agent_rc (logs/agent.${INCARNATION[agent]}.log); "
  # The last human labels of an async run may still be on their way (the agent's drain ends at the
  # learner's 'pending' acks); the learner keeps what is still open in its final snapshot.
  [ "$m" = async ] && sleep 3
  stop_role oracle || problems+="oracle exited with $? on SIGINT; "
  stop_role learner || problems+="learner exited with $? on SIGINT; "
  local wall planned=0
  wall=$(awk -v a="$t_agent" -v b="$t0" 'BEGIN{printf "%.1f", a-b}')
  [ "$kind" = kill ] && planned=${#EVENTS[@]}
  {
    echo "wall=$wall"
    echo "gap=$(awk -v g="$max_gap" 'BEGIN{printf "%.1f", g}')"
    echo "killed_learner=${killed[learner]}"
    echo "killed_agent=${killed[agent]}"
    echo "killed_oracle=${killed[oracle]}"
    echo "not_fired=$((planned - next))"
    echo "problems=\"$problems\""
  } > "$run_dir/run.env"
  echo "   $m/$kind: ${wall} s, longest wait between two episodes $(awk -v g="$max_gap" 'BEGIN{printf "%.1f", g}') s${problems:+; $problems}"
}

# ---- the kill schedule ----------------------------------------------------------------------
# Seeded (bash's RANDOM): the same --seed gives the same points.
schedule() {
  local m="$1" k role
  RANDOM="$seed"
  EVENTS=()
  local -a pts=()
  local lo=5 hi=$((episodes - 5))
  if [ "$m" = sync ]; then
    # Distinct agent-progress points for every kill, roles shuffled among them.
    local -a roles=()
    for _ in $(seq "$kills_learner"); do roles+=(learner); done
    for _ in $(seq "$kills_agent"); do roles+=(agent); done
    for _ in $(seq "$kills_oracle"); do roles+=(oracle); done
    local -A used=()
    while [ "${#pts[@]}" -lt "$kills_total" ]; do
      k=$((lo + (RANDOM * 32768 + RANDOM) % (hi - lo)))
      [ -n "${used[$k]:-}" ] || [ -n "${used[$((k - 1))]:-}" ] || [ -n "${used[$((k + 1))]:-}" ] && continue
      used[$k]=1
      pts+=("$k")
    done
    mapfile -t pts < <(printf '%s\n' "${pts[@]}" | sort -n)
    for i in "${!roles[@]}"; do  # Fisher-Yates
      k=$((RANDOM % (i + 1)))
      role="${roles[$i]}" roles[$i]="${roles[$k]}" roles[$k]="$role"
    done
    for i in "${!pts[@]}"; do EVENTS+=("${roles[$i]} lines ${pts[$i]} $((RANDOM % 20))"); done
  else
    # Agent kills at progress points in the first 90 % of its navigation; learner and oracle kills
    # at 0-2 s gaps, interleaved at random.
    local -a timed=()
    for _ in $(seq "$kills_learner"); do timed+=(learner); done
    for _ in $(seq "$kills_oracle"); do timed+=(oracle); done
    for i in "${!timed[@]}"; do
      k=$((RANDOM % (i + 1)))
      role="${timed[$i]}" timed[$i]="${timed[$k]}" timed[$k]="$role"
    done
    for _ in $(seq "$kills_agent"); do pts+=($((lo + RANDOM % (episodes * 9 / 10 - lo)))); done
    mapfile -t pts < <(printf '%s\n' "${pts[@]}" | sort -n)
    # The agent's kills come first (it is done navigating within seconds), then the timed ones.
    for p in "${pts[@]}"; do EVENTS+=("agent lines $p $((RANDOM % 20))"); done
    for role in "${timed[@]}"; do EVENTS+=("$role time $((RANDOM % 2)).$((RANDOM % 10)) $((RANDOM % 20))"); done
  fi
}

# ---- the comparison -------------------------------------------------------------------------
fails=0
# row NAME REF KILL CHECK — CHECK: "same" (the killed run must equal the uninterrupted one),
# "=X" (both must be X), or "info" (a count to read, no check).
row() {
  local ok="-"
  case "$4" in
    same) ok="ok"; [ "$2" = "$3" ] || ok="FAIL" ;;
    =*) ok="ok"; [ "$2" = "${4#=}" ] && [ "$3" = "${4#=}" ] || ok="FAIL" ;;
  esac
  [ "$ok" = FAIL ] && fails=$((fails + 1))
  printf '  %-46s %18s %18s  %s\n' "$1" "$2" "$3" "$ok"
}
# Sums over every process of a run (killed processes write no summary, but their logs stay).
log_sum() { cat "$1"/logs/"$2".*.log | grep -o "$3" | grep -o '^[a-z ]*[0-9]*' | grep -o '[0-9]*$' | awk '{s+=$1} END{print s+0}'; }
log_count() { cat "$1"/logs/"$2".*.log | grep -c "$3" || true; }
finished() { echo $(( $(field "$1" self_labeled) + $(field "$1" human_answered) + $(field "$1" timeouts_self) + $(field "$1" timeouts_skipped) )); }
# Labels requested and never applied, timed out or still waiting: lost.
labels_lost() { echo $(( $(field "$1" human_requested) - $(field "$1" human_answered) - $(field "$1" timeouts_self) - $(field "$1" timeouts_skipped) - $(field "$1" pending_human) )); }
stall_ok() { awk -v s="$(field "$1" max_stall_ms)" 'BEGIN{print (s != "" && s < 100) ? "yes" : "no"}'; }
report() {
  local m="$1" r="$out/$1/ref" k="$out/$1/kill"
  local rl="$r/learner.json" kl="$k/learner.json" ra="$r/agent.json" ka="$k/agent.json"
  local r_wall r_gap r_problems r_killed_learner r_killed_agent r_killed_oracle r_not_fired
  local k_wall k_gap k_problems k_killed_learner k_killed_agent k_killed_oracle k_not_fired
  eval "$(sed 's/^/r_/' "$r/run.env")"
  eval "$(sed 's/^/k_/' "$k/run.env")"
  local same=same
  [ "$m" = async ] && same=info  # async results depend on when weights arrived
  echo
  echo "== $m: $episodes episodes; kill -9: learner $k_killed_learner, agent $k_killed_agent, oracle $k_killed_oracle" \
    "(seed $seed; scheduled but not fired: $k_not_fired)"
  printf '  %-46s %18s %18s  %s\n' "" "uninterrupted" "with kills" ""
  echo "  -- trajectories lost"
  row "episodes in the predictions" "$(grep -o '"instr_id"' "$r/predictions.json" 2>/dev/null | wc -l)" \
    "$(grep -o '"instr_id"' "$k/predictions.json" 2>/dev/null | wc -l)" "=$episodes"
  row "learner: trajectories received (unique)" "$(field "$rl" received)" "$(field "$kl" received)" "=$episodes"
  row "learner: finished (self + human + timeout)" "$(finished "$rl")" "$(finished "$kl")" "=$episodes"
  row "agent: left unacknowledged" "$(field "$ra" backlog_left)" "$(field "$ka" backlog_left)" "=0"
  row "agent: trajectories resent (all processes)" "$(log_sum "$r" agent 'sending [0-9]* unacknowledged')" \
    "$(log_sum "$k" agent 'sending [0-9]* unacknowledged')" info
  row "learner: resends answered as duplicates" "$(field "$rl" duplicate_trajectories)" \
    "$(field "$kl" duplicate_trajectories)" info
  row "learner: log records replayed (all starts)" "$(log_sum "$r" learner '[0-9]* log records replayed')" \
    "$(log_sum "$k" learner '[0-9]* log records replayed')" info
  echo "  -- labels lost"
  row "learner: human requests" "$(field "$rl" human_requested)" "$(field "$kl" human_requested)" "$same"
  row "learner: labels applied (human_answered)" "$(field "$rl" human_answered)" "$(field "$kl" human_answered)" "$same"
  row "learner: labels timed out" "$(( $(field "$rl" timeouts_self) + $(field "$rl" timeouts_skipped) ))" \
    "$(( $(field "$kl" timeouts_self) + $(field "$kl" timeouts_skipped) ))" "=0"
  row "learner: still waiting for a label" "$(field "$rl" pending_human)" "$(field "$kl" pending_human)" "=0"
  row "labels lost = requested-applied-timeouts-open" "$(labels_lost "$rl")" "$(labels_lost "$kl")" "=0"
  row "learner: duplicate labels, not applied" "$(field "$rl" duplicate_labels)" "$(field "$kl" duplicate_labels)" info
  row "learner: labels for no pending episode" "$(field "$rl" labels_unmatched)" "$(field "$kl" labels_unmatched)" info
  row "oracle (last process): confirmed / answered" "$(field "$r/oracle.json" confirmed)/$(field "$r/oracle.json" answered)" \
    "$(field "$k/oracle.json" confirmed)/$(field "$k/oracle.json" answered)" info
  echo "  -- applied twice"
  row "learner: updates" "$(field "$rl" updates)" "$(field "$kl" updates)" "=$episodes"
  row "learner: weights version" "$(field "$rl" version)" "$(field "$kl" version)" "=$episodes"
  if [ "$m" = sync ]; then
    echo "  -- final result"
    local same_preds=no
    cmp -s "$r/predictions.json" "$k/predictions.json" && same_preds=yes
    row "predictions JSON byte-identical (cmp)" "yes" "$same_preds" "=yes"
    row "learner: final weights (snapshot sha256)" "$(weights_sum "$r")" "$(weights_sum "$k")" same
    for met in sr spl ne; do row "agent: metrics $met" "$(block "$ra" metrics "$met")" "$(block "$ka" metrics "$met")" same; done
    row "agent: sync waits timed out (all processes)" "$(log_count "$r" agent 'no update for episode')" \
      "$(log_count "$k" agent 'no update for episode')" "=0"
  else
    echo "  -- never blocked (async: the result differs by design)"
    row "agent: max_stall_ms < 100 (last process)" "$(stall_ok "$ra")" "$(stall_ok "$ka")" "=yes"
    row "agent: max_stall_ms (last process)" "$(field "$ra" max_stall_ms)" "$(field "$ka" max_stall_ms)" info
    for met in sr spl; do row "agent: metrics $met" "$(block "$ra" metrics "$met")" "$(block "$ka" metrics "$met")" info; done
  fi
  echo "  -- time"
  row "wall s (start to the agent's exit)" "$r_wall" "$k_wall" info
  row "longest wait between two episodes, s" "$r_gap" "$k_gap" info
  row "problems" "${r_problems:-none}" "${k_problems:-none}" "=none"
}

modes=()
case "$mode" in both) modes=(sync async) ;; *) modes=("$mode") ;; esac
t_all=$(date +%s)
d="$domain"
for m in "${modes[@]}"; do
  [ "$report_only" = 1 ] && break
  echo "== $m"
  EVENTS=()
  run "$m" ref "$d"
  schedule "$m"
  run "$m" kill $((d + 1))
  d=$((d + 2))
done
for m in "${modes[@]}"; do report "$m"; done
echo
echo "soak: $fails failed check(s) in $(( $(date +%s) - t_all )) s; logs and summaries in $out"
[ "$fails" = 0 ]
