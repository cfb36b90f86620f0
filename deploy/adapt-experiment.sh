#!/usr/bin/env bash
# ATENA's adaptation experiment, end to end, from the tools in build/bin: pre-train the policy,
# train its self-prediction head, then run atena-bench for the table (every method, atena+ and one
# row per ablated safeguard, human time at a 15 s mean answer delay), label noise (10 % and 25 %
# flipped labels), the long stream (the split streamed again and again through one model, about
# 12,000 episodes), and the human-budget and λ sweeps; prints a Markdown summary per task.
#
# Usage: deploy/adapt-experiment.sh [--embedded | --vln DIR] [options]
#   --embedded          the synthetic world (atena-world, shift severity 3) into OUT/world; the
#                       default when no real data is named. Streams val_unseen (unseen houses).
#   --vln DIR           real data laid out as ../shared/vln (README.md there): DIR/matterport3d/
#                       connectivity, DIR/r2r/R2R_{train,val_seen}.json, DIR/reverie/data_v2/
#                       REVERIE_{train,val_seen}.json, DIR/reverie/BBox. Streams the held-out scans.
#   --task T            r2r | reverie | both (default both)
#   --holdout-scans N   real data: train scans held out of pre-training, of the head and streamed
#                       by the bench (--split holdout); default 10
#   --seeds LIST        experiment seeds, comma-separated (default 1,2,3; --quick: 1)
#   --quick             a smoke run: 1 seed, 40 episodes per pass, 3 passes, 3-point sweeps,
#                       pre-training 1 epoch, a 2-epoch head; --embedded: a small world (10 + 2 houses)
#   --out DIR           results (default data/adapt-experiment)
#   --threads N         worker threads of every tool (default 2); pre-training's weights depend on
#                       it, so a re-run with another N pre-trains again (the other steps do not)
#   --force             redo every step, even those already done
#   --no-plots          no --plots charts (they need gnuplot: deploy/install-deps.sh)
#   --bin DIR           where the tools are (default build/bin)
#   -h, --help          this text
# Each step is skipped when it finished before with the same command (OUT/logs/<step>.done) and
# its outputs exist, so a re-run resumes where an interrupted one stopped; a step that runs again
# makes the steps that read its output run again too. Outputs, per task T:
#   OUT/T.ckpt, OUT/T_pretrain.json           policy (atena-pretrain) and its per-epoch log
#   OUT/T_head.ckpt, OUT/T_head.json          the policy with its trained head, the head's report
#   OUT/T/<run>.json, .log, .plots/           bench runs: table, noise-0.1, noise-0.25, long,
#                                             budget, lambda
#   OUT/logs/<step>.log                       the other steps' logs (each starts with its command)
#   OUT/logs/<step>.done                      the command of each finished step
#   OUT/summary.md                            the summary printed at the end
# Exit codes: 0 done, 1 a step failed (its log named), 2 usage error (a flag, a missing file).
set -euo pipefail
me=adapt-experiment
usage_error() {
  echo "$me: $*" >&2
  echo "$me: see deploy/adapt-experiment.sh --help" >&2
  exit 2
}
fail() {
  echo "$me: $*" >&2
  exit 1
}

mode="" vln="" task=both holdout="" seeds="" quick=0 out=data/adapt-experiment threads=2 force=0 plots=1 bin=""
need_value() { [ $# -ge 2 ] && [ -n "$2" ] && [[ "$2" != --* ]] || usage_error "$1 needs a value"; }
while [ $# -gt 0 ]; do
  arg="$1"
  if [[ "$arg" == --*=* ]]; then  # --flag=value: split it and parse again
    shift
    set -- "${arg%%=*}" "${arg#*=}" "$@"
    continue
  fi
  case "$arg" in
    -h | --help) sed -n '2,/^set -euo/p' "$0" | sed '$d' | sed 's/^# \{0,1\}//'; exit 0 ;;
    --embedded) [ "$mode" != vln ] || usage_error "--embedded and --vln: give one"; mode=embedded; shift ;;
    --vln) need_value "$@"; [ "$mode" != embedded ] || usage_error "--embedded and --vln: give one"
      mode=vln vln="$2"; shift 2 ;;
    --task) need_value "$@"; task="$2"; shift 2 ;;
    --holdout-scans) need_value "$@"; holdout="$2"; shift 2 ;;
    --seeds) need_value "$@"; seeds="$2"; shift 2 ;;
    --quick) quick=1; shift ;;
    --out) need_value "$@"; out="$2"; shift 2 ;;
    --threads) need_value "$@"; threads="$2"; shift 2 ;;
    --force) force=1; shift ;;
    --no-plots) plots=0; shift ;;
    --bin) need_value "$@"; bin="$2"; shift 2 ;;
    *) usage_error "unknown argument '$arg'" ;;
  esac
done

# Every flag is checked before any work: a typo must not cost an hour of pre-training.
[ -n "$mode" ] || mode=embedded
case "$task" in
  r2r | reverie) tasks=("$task") ;;
  both) tasks=(r2r reverie) ;;
  *) usage_error "--task '$task': give r2r, reverie or both" ;;
esac
if [ -n "$holdout" ]; then
  [ "$mode" = vln ] || usage_error "--holdout-scans $holdout: only real data (--vln) has scans to hold out; the embedded world streams its unseen houses"
  [[ "$holdout" =~ ^[0-9]+$ ]] && [ "$holdout" -ge 1 ] || usage_error "--holdout-scans '$holdout': give a whole number of scans, at least 1"
fi
holdout="${holdout:-10}"
[ -n "$seeds" ] || { [ $quick = 1 ] && seeds=1 || seeds=1,2,3; }
[[ "$seeds" =~ ^[0-9]+(,[0-9]+)*$ ]] || usage_error "--seeds '$seeds': give comma-separated whole numbers, e.g. 1,2,3"
[[ "$threads" =~ ^[0-9]+$ ]] && [ "$threads" -ge 1 ] && [ "$threads" -le 256 ] ||
  usage_error "--threads '$threads': give a whole number from 1 to 256"
# User paths are relative to where the script was started; everything below runs from the repo.
out="$(realpath -m -- "$out")"
[ ! -e "$out" ] || [ -d "$out" ] || usage_error "--out $out exists and is not a directory"
[ -z "$vln" ] || vln="$(realpath -m -- "$vln")"
[ -z "$bin" ] || bin="$(realpath -m -- "$bin")"
cd "$(dirname "$0")/.."
repo="$PWD"
bin="${bin:-$repo/build/bin}"
for tool in atena-world atena-pretrain atena-train-head atena-bench; do
  [ -x "$bin/$tool" ] || usage_error "no $tool in $bin: build the tools first (deploy/build.sh) or give --bin DIR"
done
command -v python3 >/dev/null || usage_error "python3 is needed to read the bench JSON (apt-get install python3)"
[ $plots = 0 ] || command -v gnuplot >/dev/null ||
  usage_error "gnuplot is not installed (deploy/install-deps.sh installs gnuplot-nox): install it or give --no-plots"
if [ "$mode" = vln ]; then
  [ -d "$vln" ] || usage_error "--vln $vln: no such directory"
  need=("$vln/matterport3d/connectivity/scans.txt" "$vln/reverie/BBox")
  for t in "${tasks[@]}"; do
    case "$t" in
      r2r) need+=("$vln/r2r/R2R_train.json" "$vln/r2r/R2R_val_seen.json") ;;
      reverie) need+=("$vln/reverie/data_v2/REVERIE_train.json" "$vln/reverie/data_v2/REVERIE_val_seen.json") ;;
    esac
  done
  for f in "${need[@]}"; do
    [ -e "$f" ] || usage_error "--vln $vln: $f is missing (--help shows the layout)"
  done
fi

mkdir -p "$out/logs" "$out/state"
world="$out/world"
trap 'echo "$me: interrupted; the same command resumes from the unfinished step" >&2; exit 130' INT TERM
now_us() { echo "${EPOCHREALTIME//[!0-9]/}"; }
t_start=$(now_us)
secs() { local us=$(($(now_us) - $1)); printf '%d.%d s' $((us / 1000000)) $((us / 100000 % 10)); }

# step NAME STDOUT LOG OUTPUT... -- COMMAND...: runs COMMAND (stdout to STDOUT, stderr to LOG after
# the command line; the same file may take both) unless it finished before with the same command
# and every OUTPUT is there. The command compared leaves out --threads unless $threads_matter is 1:
# only atena-pretrain's result depends on it (same seed, --threads 1 and 2: different weights).
# Sets `ran`.
ran=0
stale=0  # an earlier step of this chain ran again: what follows must, too
step() {
  local name="$1" stdout="$2" log="$3"
  shift 3
  local outputs=()
  while [ "$1" != -- ]; do outputs+=("$1"); shift; done
  shift
  local key=() skip=0 a
  for a in "$@"; do
    if [ $skip = 1 ]; then skip=0; continue; fi
    if [ "$a" = --threads ] && [ "${threads_matter:-0}" = 0 ]; then skip=1; continue; fi
    key+=("$a")
  done
  local stamp="$out/logs/$name.done" cmd
  cmd="$(printf '%q ' "$@")"
  ran=0
  if [ $force = 0 ] && [ "$stale" = 0 ] && [ -f "$stamp" ] && [ "$(cat "$stamp")" = "$(printf '%q ' "${key[@]}")" ]; then
    local all=1 f
    for f in "${outputs[@]}"; do [ -s "$f" ] || all=0; done
    if [ $all = 1 ]; then
      echo "== $name: done before, skipped (--force redoes it)"
      return 0
    fi
  fi
  rm -f "$stamp"
  echo "== $name"
  echo "\$ $cmd"
  local t0
  t0=$(now_us)
  local rc=0
  echo "\$ $cmd" >"$log"
  if [ "$stdout" = "$log" ]; then
    "$@" >>"$log" 2>&1 || rc=$?
  else
    "$@" >"$stdout" 2>>"$log" || rc=$?
  fi
  if [ $rc != 0 ]; then
    tail -n 20 "$log" >&2
    fail "$name failed (exit $rc) after $(secs "$t0"); log: $log"
  fi
  local f
  for f in "${outputs[@]}"; do
    [ -s "$f" ] || fail "$name exited 0 but did not write $f; log: $log"
  done
  printf '%q ' "${key[@]}" >"$stamp"
  ran=1
  echo "   $name: $(secs "$t0"), log $log"
}

if [ "$mode" = embedded ]; then
  # Severity 3 is the quickstart's and the README results' setting (atena-world's default).
  world_cmd=("$bin/atena-world" --out "$world" --seed 1 --shift-severity 3 --threads "$threads" --overwrite)
  # The small world keeps the smoke run well under a minute: a full-size pre-training epoch alone
  # takes about one on 2 cores.
  [ $quick = 0 ] || world_cmd+=(--train-houses 10 --unseen-houses 2 --r2r-train 30 --r2r-val-seen 4
    --r2r-val-unseen 20 --reverie-train 30 --reverie-val-seen 4 --reverie-val-unseen 20)
  step world "$out/logs/world.log" "$out/logs/world.log" "$world/connectivity/scans.txt" -- "${world_cmd[@]}"
  world_ran=$ran
fi

for t in "${tasks[@]}"; do
  stale=${world_ran:-0}
  if [ "$mode" = embedded ]; then
    data=(--world "$world")
    split=val_unseen
  else
    case "$t" in
      r2r) train="$vln/r2r/R2R_train.json" val="$vln/r2r/R2R_val_seen.json" ;;
      reverie) train="$vln/reverie/data_v2/REVERIE_train.json" val="$vln/reverie/data_v2/REVERIE_val_seen.json" ;;
    esac
    data=(--connectivity "$vln/matterport3d/connectivity" --train "$train" --val "$val" --bbox "$vln/reverie/BBox"
      --holdout-scans "$holdout")
    split=holdout
  fi
  ckpt="$out/$t.ckpt" head="$out/${t}_head.ckpt"

  pre=("$bin/atena-pretrain" "${data[@]}" --task "$t" --threads "$threads" --out "$ckpt")
  [ $quick = 0 ] || pre+=(--epochs 1)
  threads_matter=1 step "${t}_pretrain" "$out/${t}_pretrain.json" "$out/logs/${t}_pretrain.log" "$ckpt" "$out/${t}_pretrain.json" -- "${pre[@]}"
  [ $ran = 0 ] || stale=1

  th=("$bin/atena-train-head" "${data[@]}" --task "$t" --checkpoint "$ckpt" --out "$head" --report "$out/${t}_head.json"
    --threads "$threads" --state-dir "$out/state")
  # 600 episodes, not fewer: the head picks its epoch on a tenth of them, and a tenth of 200 from
  # a one-epoch policy can be all failures, which a class-balanced loss cannot score.
  [ $quick = 0 ] || th+=(--epochs 2 --sampled-rollouts 0 --max-episodes 600)
  step "${t}_head" "$out/logs/${t}_head.log" "$out/logs/${t}_head.log" "$head" "$out/${t}_head.json" -- "${th[@]}"
  [ $ran = 0 ] || stale=1
  if [ "$mode" = vln ]; then
    # The held-out scans must be the same in both tools (each picks them from its own seed).
    python3 - "$out/logs/${t}_pretrain.log" "$out/${t}_head.json" <<'EOF' || fail "$t: atena-pretrain and atena-train-head held out different scans"
import json, re, sys
m = re.search(r"held-out scans \(never trained on\):(.*)", open(sys.argv[1]).read())
pre = sorted(m.group(1).split()) if m else []
head = sorted(json.load(open(sys.argv[2])).get("holdout_scans", []))
if pre != head:
    print(f"pretrain {pre}\ntrain-head {head}", file=sys.stderr)
    sys.exit(1)
EOF
  fi

  mkdir -p "$out/$t"
  common=("$bin/atena-bench" --config "$repo/deploy/config/$t.textproto" --checkpoint "$head" "${data[@]}"
    --task "$t" --split "$split" --seeds "$seeds" --threads "$threads" --state-dir "$out/state")
  [ $quick = 0 ] || common+=(--max-episodes 40)
  bench() {  # bench RUN FLAGS...
    local run="$1"
    shift
    local cmd=("${common[@]}" --json "$out/$t/$run.json" "$@") outs=("$out/$t/$run.json" "$out/$t/$run.log")
    if [ $plots = 1 ]; then
      cmd+=(--plots "$out/$t/$run.plots")
      outs+=("$out/$t/$run.plots/running_sr.png")
    fi
    step "${t}_$run" "$out/$t/$run.log" "$out/$t/$run.log" "${outs[@]}" -- "${cmd[@]}"
  }
  bench table --methods base,tent,fstta,tent-al,fstta-al,meo-al,atena,atena+ --ablations --latency-mean 15
  bench noise-0.1 --methods atena,atena+ --flip-rate 0.1
  bench noise-0.25 --methods atena,atena+ --flip-rate 0.25
  if [ $quick = 1 ]; then
    passes=3
  else
    # Passes from the stream the table run measured, so that the long stream is about 12,000 episodes.
    passes=$(python3 -c 'import json,sys; n=json.load(open(sys.argv[1]))["runs"][0]["episodes"]; print(max(1, round(12000 / n)))' \
      "$out/$t/table.json")
  fi
  bench long --methods base,atena,atena+ --passes "$passes"
  if [ $quick = 1 ]; then budgets=0.1,0.3,0.5 lambdas=0,0.5,1; else budgets=0.1,0.2,0.3,0.4,0.5 lambdas=0,0.25,0.5,0.75,1; fi
  bench budget --methods atena,atena+ --sweep-budget "$budgets"
  bench lambda --methods atena,atena+ --sweep-lambda "$lambdas"
done

echo
python3 - "$out" "$mode" "$seeds" "${tasks[@]}" <<'EOF' | tee "$out/summary.md"
import json, os, sys

out, mode, seeds, tasks = sys.argv[1], sys.argv[2], sys.argv[3], sys.argv[4:]


def cell(s, key):
    v = s.get(key)
    if v is None:
        return "-"
    return f"{v['mean']:.1f} ± {v['std']:.1f}" if v["std"] else f"{v['mean']:.1f}"


cols = [("SR", "sr"), ("SPL", "spl"), ("TL", "tl"), ("human %", "active_episodes_pct"), ("rollbacks", "rollbacks"),
        ("self acc %", "self_acc_all"), ("self used acc %", "self_acc_routed")]
for t in tasks:
    d = os.path.join(out, t)
    load = lambda run: json.load(open(os.path.join(d, run + ".json")))
    table = load("table")
    print(f"### {t}: {table['split']} split, seeds {seeds} ({mode})\n")
    print("| run | method | " + " | ".join(c for c, _ in cols) + " |")
    print("|---|---|" + "---|" * len(cols))
    for run, name in [("table", "table"), ("noise-0.1", "10 % flipped"), ("noise-0.25", "25 % flipped")]:
        for s in load(run)["summary"]:
            print(f"| {name} | {s['label']} | " + " | ".join(cell(s, k) for _, k in cols) + " |")
    long = load("long")
    n = long["runs"][0]["episodes"]  # every pass's
    for s in long["summary"]:
        print(f"| long, {n} episodes | {s['label']} | " + " | ".join(cell(s, k) for _, k in cols) + " |")
    print()
    for s in long["summary"]:
        per = [p["sr"]["mean"] for p in s["per_pass"]]
        print(f"- long stream, SR per pass of {s['label']}: " + ", ".join(f"{x:.1f}" for x in per) +
              f" (worst {min(per):.1f})")
    for run, what in [("budget", "human budget"), ("lambda", "λ")]:
        for series in dict.fromkeys(s["series"] for s in load(run)["summary"]):
            pts = [s for s in load(run)["summary"] if s["series"] == series]
            print(f"- {what} sweep, {series}: " + ", ".join(
                f"{s['value']:g} → SR {s['sr']['mean']:.1f} ({s['active_episodes_pct']['mean']:.0f} % to people)"
                for s in pts))
    rep = json.load(open(os.path.join(out, t + "_head.json")))
    for split in ("holdout", "val_unseen", "val_seen"):
        m = rep["splits"].get(split)
        if m:
            auc = "-" if m.get("auc") is None else f"{m['auc']:.2f}"  # one class only: no AUC
            print(f"- trained self head on {split} (atena-train-head): accuracy {100 * m['accuracy']:.1f} %, "
                  f"AUC {auc}, Brier {m['brier']:.3f}, {m['count']} episodes")
    print(f"- charts: {d}/<run>.plots/, tables as printed by atena-bench: {d}/<run>.log\n")
EOF
echo "$me: done in $(secs "$t_start"); summary in $out/summary.md"
