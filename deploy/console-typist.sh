#!/usr/bin/env bash
# Is the evidence the console shows enough for a person to decide a label? A scripted typist reads
# ONE interactive atena-console in a tmux session of its own — only the screen, with its ANSI
# attributes — and types keys like a person: Enter on the selected episode, read the detail, s or
# f, until N episodes are decided. Its rule, from what the screen shows only: success iff the
# instruction's goal (its last sentence) contains a highlighted word (a word naming an object
# visible at the stop). The truth is atena-eval --per-episode on the agent's predictions; the
# report compares the typist's accuracy with the same rule on the old view (no evidence: it never
# fires, always failure) and gives the confusion matrix and the typist's throughput.
#   learner: --sampling all (every episode goes to a person), a label timeout longer than the run
#   agent:   embedded world, --split val_unseen, --max-episodes N, async (the queue fills while
#            the typist works), --predictions
#   console: tmux -L <socket of its own>, 150x50, LANG=C.UTF-8, --grace 0 (the typist never
#            undoes; its labels leave at once, which the latency round trip needs)
# Everything runs in a DDS domain and a state dir of its own (OUT/state), so nothing meets another
# run; processes and the tmux server are stopped on exit (also on failure or Ctrl-C).
# Without --world/--checkpoint it makes both in OUT: atena-world with the quickstart's settings
# and a small policy (atena-pretrain, D=32, 2 epochs: about a minute on 2 cores).
# Usage: deploy/console-typist.sh [--episodes 200] [--out DIR] [--world DIR --checkpoint CKPT]
#                                 [--bin DIR (default build/bin)] [--split val_unseen|val_seen|train]
#   --split val_seen/train: where the rule may be calibrated (never from val_unseen's results)
#                                 [--cpu]   (also: console CPU idle and with a 1,000-request queue)
#                                 [--latency K]  (a sync agent, K+1 requests answered at once: key
#                                                 to the next request on the screen, p50/p99; an
#                                                 upper bound of publication-to-screen)
# Output: OUT/report.json (and printed), OUT/decisions.json, OUT/screens.txt (every detail screen
# decided on, as text), OUT/eval.json, OUT/logs/. Exit status non-zero names the failed step.
set -euo pipefail
cd "$(dirname "$0")/.."
repo="$PWD"
bin="$repo/build/bin"
episodes=200 out="" world="" ckpt="" cpu=0 split=val_unseen latency=0
die() { echo "console-typist.sh: $*" >&2; exit 1; }
while [ $# -gt 0 ]; do
  case "$1" in
    --episodes) episodes="${2:-}"; shift 2 ;;
    --out) out="${2:-}"; shift 2 ;;
    --world) world="${2:-}"; shift 2 ;;
    --checkpoint) ckpt="${2:-}"; shift 2 ;;
    --bin) bin="$(realpath "${2:-}")"; shift 2 ;;
    --split) split="${2:-}"; shift 2 ;;
    --cpu) cpu=1; shift ;;
    --latency) latency="${2:-}"; shift 2 ;;
    -h|--help) sed -n '2,27p' "$0"; exit 0 ;;
    *) die "unknown argument '$1' (see --help)" ;;
  esac
done
case "$split" in val_unseen|val_seen|train) ;; *) die "--split expects val_unseen, val_seen or train, got '$split'" ;; esac
[[ "$episodes" =~ ^[1-9][0-9]*$ ]] || die "--episodes expects a positive integer, got '$episodes'"
[[ "$latency" =~ ^[0-9]+$ ]] || die "--latency expects a count, got '$latency'"
{ [ -n "$world" ] && [ -z "$ckpt" ]; } || { [ -z "$world" ] && [ -n "$ckpt" ]; } &&
  die "--world and --checkpoint go together (neither: both are made in OUT)"
command -v tmux >/dev/null || die "tmux is not installed"
command -v python3 >/dev/null || die "python3 is not installed"
for b in atena-learner atena-agent atena-console atena-eval atena-world atena-pretrain; do
  [ -x "$bin/$b" ] || die "$bin/$b is missing (cmake --build build/release --target $b)"
done
out="${out:-$(mktemp -d /tmp/atena-typist.XXXXXX)}"
mkdir -p "$out/logs" "$out/state"
out="$(realpath "$out")"
export ATENA_STATE_DIR="$out/state"
# A domain of its own: the pid spreads concurrent runs over 150..229.
export ATENA_DOMAIN_ID="${ATENA_DOMAIN_ID:-$((150 + $$ % 80))}"
sock="atena-typist-$$"
tm() { tmux -L "$sock" "$@"; }
source "$repo/deploy/stop-lib.sh"  # stop_pids
declare -A PIDS=()
stop_all() {
  stop_pids 10 "${PIDS[@]}"  # SIGINT to all, then SIGKILL what is left after 10 s
  PIDS=()
  tm kill-server 2>/dev/null || true
  rm -f "${TMUX_TMPDIR:-/tmp}/tmux-$(id -u)/$sock"  # the server leaves its socket file behind
}
trap stop_all EXIT
trap 'exit 130' INT TERM
step() { echo "== $*"; }
fail() { echo "console-typist.sh: step '$1' failed${2:+: $2}" >&2; exit 1; }

if [ -z "$world" ]; then
  world="$out/world" ckpt="$out/r2r.ckpt"
  step "world: atena-world --seed 1 (the quickstart's) into $world"
  "$bin/atena-world" --out "$world" --seed 1 --overwrite --quiet >"$out/logs/world.log" 2>&1 ||
    fail world "see $out/logs/world.log"
  step "policy: atena-pretrain D=32, 2 epochs into $ckpt"
  "$bin/atena-pretrain" --world "$world" --task r2r --epochs 2 --dim 32 --heads 2 --ffn 64 \
    --val-episodes 100 --out "$ckpt" >"$out/pretrain.json" 2>"$out/logs/pretrain.log" ||
    fail pretrain "see $out/logs/pretrain.log"
fi
world="$(realpath "$world")" ckpt="$(realpath "$ckpt")"
[ -f "$world/R2R_$split.json" ] || fail world "$world/R2R_$split.json is missing"
cfg="$repo/deploy/config/r2r.textproto"

start_learner() {  # $1 tag
  "$bin/atena-learner" --config "$cfg" --checkpoint "$ckpt" --sampling all --label-timeout 86400 --fresh \
    --id "typist-learner" --summary "$out/learner_$1.json" >"$out/logs/learner_$1.log" 2>&1 &
  PIDS[learner]=$!
}
start_console() {  # $1 tag: one interactive console, 150x50, in the tmux server of this run only
  tm new-session -d -s typist -x 150 -y 50 \
    "cd '$out' && env LANG=C.UTF-8 LC_ALL=C.UTF-8 TERM=screen-256color ATENA_STATE_DIR='$ATENA_STATE_DIR' \
     ATENA_DOMAIN_ID=$ATENA_DOMAIN_ID '$bin/atena-console' --world '$world' --split $split --id typist --grace 0 \
     --log-file '$out/logs/console_$1.log'; echo \$? > '$out/console_$1.rc'; sleep 600" ||
    fail console "tmux new-session"
  local pid=""
  for _ in $(seq 100); do
    pid="$(pgrep -P "$(tm display-message -p -t typist '#{pane_pid}')" -x atena-console || true)"
    [ -n "$pid" ] && break
    sleep 0.1
  done
  [ -n "$pid" ] || fail console "atena-console did not start (see $out/logs/console_$1.log)"
  CONSOLE_PID=$pid
  # Ready once the learner is seen (the screen leaves "waiting for learner").
  for _ in $(seq 300); do
    tm capture-pane -p -t typist | grep -q "learner: typist-learner" && return 0
    sleep 0.1
  done
  tm capture-pane -p -t typist >&2
  fail console "the console did not see the learner within 30 s"
}
start_agent() {  # $1 tag, $2 episodes, $3 mode (default async)
  "$bin/atena-agent" --config "$cfg" --checkpoint "$ckpt" --world "$world" --split "$split" --fresh \
    --mode "${3:-async}" --sync-timeout 30 --max-episodes "$2" --wait-learner 60 --drain-timeout 120 --id "ta-$1" \
    --predictions "$out/preds_$1.json" --summary "$out/agent_$1.json" >"$out/logs/agent_$1.log" 2>&1 &
  PIDS[agent]=$!
}

step "learner (sampling all), console in tmux -L $sock (150x50), DDS domain $ATENA_DOMAIN_ID, state $out/state"
start_learner run
start_console run
step "agent: $episodes $split episodes (async); the typist reads the screen and types"
start_agent run "$episodes"
python3 "$repo/deploy/console_typist.py" type --socket "$sock" --target typist --episodes "$episodes" \
  --out "$out" --timeout 180 || fail typist "see the screen above and $out/logs"
wait "${PIDS[agent]}" || fail agent "atena-agent exited $? (see $out/logs/agent_run.log)"
unset "PIDS[agent]"
[ -f "$out/preds_run.json" ] || fail agent "no predictions in $out/preds_run.json"

extra="$out/extra.json"
echo "{\"split\": \"$split\"}" >"$extra"
merge_extra() {  # $1 JSON object: merged into $extra
  python3 -c 'import json,sys; e=json.load(open(sys.argv[1])); e.update(json.loads(sys.argv[2])); json.dump(e, open(sys.argv[1], "w"))' "$extra" "$1"
}
if [ "$latency" -gt 0 ]; then
  # The whole round trip a person feels: a sync agent's next request follows our label's update,
  # so key-to-next-request adds the learner's update and the agent's episode to the
  # publication → screen time the console measures itself (request_to_screen_ms_*).
  step "latency: a sync agent, $((latency + 1)) requests answered at once; key to the next request on the screen"
  start_agent lat "$((latency + 1))" sync
  python3 "$repo/deploy/console_typist.py" appear --socket "$sock" --target typist --agent ta-lat \
    --count "$((latency + 1))" >"$out/latency_ms.txt" || fail latency "see $out/logs/agent_lat.log"
  wait "${PIDS[agent]}" || fail latency "atena-agent exited $? (see $out/logs/agent_lat.log)"
  unset "PIDS[agent]"
  merge_extra "$(python3 -c 'import json,sys; x=sorted(float(l) for l in open(sys.argv[1])); q=lambda p: x[min(len(x)-1, round(p*(len(x)-1)))]; print(json.dumps(dict(key_to_next_request_ms_p50=q(0.5), key_to_next_request_ms_p99=q(0.99), key_to_next_request_ms_max=x[-1], key_to_next_request_samples=len(x))))' "$out/latency_ms.txt")"
fi
if [ "$cpu" = 1 ]; then
  # The console's CPU from /proc/<pid>/stat (utime+stime, clock ticks), per wall second over
  # 10 s: idle (queue empty, learner up, nobody typing), then with a 1,000-request queue that
  # nobody works on (a second agent streams 1,000 more episodes; the typist does not type).
  cpu_share() {  # $1 pid, $2 seconds
    local a b
    a=$(awk '{print $14+$15}' "/proc/$1/stat") || return 1
    sleep "$2"
    b=$(awk '{print $14+$15}' "/proc/$1/stat") || return 1
    python3 -c "import os; print(round(($b - $a) / os.sysconf('SC_CLK_TCK') / $2, 4))"
  }
  step "console CPU at idle (10 s)"
  cpu_idle=$(cpu_share "$CONSOLE_PID" 10) || fail cpu "the console (pid $CONSOLE_PID) is gone"
  step "console CPU with a 1,000-request queue: a second agent streams 1,000 episodes, nobody types"
  start_agent queue 1000
  t0=$(date +%s)
  until tm capture-pane -p -t typist | grep -q "queue 1000 "; do
    [ $(( $(date +%s) - t0 )) -lt 600 ] || fail cpu "the queue did not reach 1,000 within 600 s"
    kill -0 "${PIDS[agent]}" 2>/dev/null || tm capture-pane -p -t typist | grep -q "queue 1000 " ||
      fail cpu "the second agent exited before the queue reached 1,000 (see $out/logs/agent_queue.log)"
    sleep 1
  done
  fill_s=$(( $(date +%s) - t0 ))
  cpu_queue=$(cpu_share "$CONSOLE_PID" 10) || fail cpu "the console (pid $CONSOLE_PID) is gone"
  rss_kb=$(awk '/^VmRSS/ {print $2}' "/proc/$CONSOLE_PID/status")
  wait "${PIDS[agent]}" || fail cpu "the second agent exited $? (see $out/logs/agent_queue.log)"
  unset "PIDS[agent]"
  merge_extra "{\"console_cpu_idle\": $cpu_idle, \"console_cpu_queue_1000\": $cpu_queue, \"queue_1000_fill_s\": $fill_s, \"console_rss_kb_queue_1000\": $rss_kb}"
fi
# q asks first while a decision is unconfirmed (the latency runs answer theirs): wait them out.
for _ in $(seq 300); do
  tm capture-pane -p -t typist | grep -q "pending 0 | waiting 0 " && break
  sleep 0.1
done
tm send-keys -t typist q
for _ in $(seq 100); do [ -f "$out/console_run.rc" ] && break; sleep 0.1; done
[ "$(cat "$out/console_run.rc" 2>/dev/null)" = 0 ] || fail console "atena-console did not quit cleanly on q"
# The console times every request from the learner's publication stamp to the first frame that
# shows it (labeler summary, written at exit): the whole session's arrivals.
summary="$out/state/atena-console-typist.labeler.json"
[ -f "$summary" ] || fail console "no labeler summary at $summary"
merge_extra "$(python3 -c 'import json,sys; a=json.load(open(sys.argv[1]))["request_to_screen_ms"]; print(json.dumps(dict(request_to_screen_ms_p50=a["p50"], request_to_screen_ms_p99=a["p99"], request_to_screen_ms_max=a["max"], request_to_screen_samples=a["n"])))' "$summary")"

step "truth: atena-eval --per-episode"
"$bin/atena-eval" --connectivity "$world/connectivity" --episodes "$world/R2R_$split.json" \
  --predictions "$out/preds_run.json" --per-episode >"$out/eval.json" 2>"$out/logs/eval.log" ||
  fail eval "see $out/logs/eval.log"
step "report: $out/report.json"
python3 "$repo/deploy/console_typist.py" report --decisions "$out/decisions.json" --eval "$out/eval.json" \
  --extra "$extra" --out "$out/report.json" || fail report
