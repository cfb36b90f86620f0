#!/usr/bin/env bash
# The house-memory experiment end to end, from the tools in build/bin: pre-train a plain policy
# and a memory policy (atena-pretrain --memory) per pre-training seed, then run atena-bench on the
# unseen buildings in the persistent-environment protocol (one building's episodes in the seeded
# stream order, memory carried over) beside the standard per-episode numbers, on one instruction
# per path (the headline: later instructions of a path would find the path itself remembered) and
# on every instruction; prints a Markdown summary and draws SR against the episodes already run
# in the building.
#
# Each policy gets a trained self head (atena-train-head; a memory policy's head data is rolled
# out with each training building's memory carried over), and every run reads the task's shipped
# configuration (deploy/config/<T>.textproto), as deploy/adapt-experiment.sh does.
# Rows (each over the stream seeds, for each pre-training seed):
#   base               the plain policy, no memory: base, tent, atena+
#   memory/episode     the memory policy, memory emptied before every episode (standard protocol)
#   memory/local       the memory policy, its own memory per building: base, tent, atena+
#   memory/shared x4   4 agents on disjoint parts of each building sharing one memory
#   memory/local x4    the same 4 agents, each with only its own memory
#
# Usage: deploy/memory-experiment.sh [--embedded | --vln DIR] [options]
#   --embedded          the synthetic world (atena-world --seed 1, shift severity 3, 120 R2R and 90
#                       REVERIE paths per unseen house so a building has a long stream) into
#                       OUT/world; the default. Streams val_unseen.
#   --vln DIR           real data laid out as ../shared/vln; streams the held-out scans
#   --task T            r2r | reverie | both (default both)
#   --holdout-scans N   real data: train scans held out (default 10; the same scans for every
#                       pre-training seed: --holdout-seed 1)
#   --seeds LIST        stream seeds (default 1,2,3)
#   --pretrain-seeds L  pre-training seeds (default 1,2)
#   --quick             a smoke run: 1 stream and 1 pre-training seed, 1 + 3 epochs, 60 episodes
#   --out DIR           results (default data/memory-experiment)
#   --threads N         worker threads of every tool (default 2)
#   --force             redo every step
#   --no-plots          no chart (it needs gnuplot)
#   --bin DIR           where the tools are (default build/bin)
#   -h, --help          this text
# A step is skipped when its output exists and it finished with the same command before
# (OUT/logs/<step>.done). Outputs: OUT/<T>_{base,mem}_p<P>.ckpt, OUT/<T>/p<P>/<row>[.first].json
# (atena-bench --json), OUT/by_building_rank_gain_<T>.png (each memory row's SR minus base's on the
# same episodes), OUT/by_building_rank_metrics_<T>.png (SR, SPL, TL, NE, RGS on the rank bins), OUT/<T>_{base,mem}_p<P>.head.ckpt and .head.json (the self heads and their
# reports), OUT/logs/, OUT/summary.md, OUT/by_building_rank_<T>.png.
# Exit codes: 0 done, 1 a step failed (its log named), 2 usage error.
set -euo pipefail
me=memory-experiment
usage_error() {
  echo "$me: $*" >&2
  echo "$me: see deploy/memory-experiment.sh --help" >&2
  exit 2
}
fail() {
  echo "$me: $*" >&2
  exit 1
}

mode="" vln="" task=both holdout="" seeds=1,2,3 pseeds=1,2 quick=0 out=data/memory-experiment threads=2 force=0
plots=1 bin=""
need_value() { [ $# -ge 2 ] && [ -n "$2" ] && [[ "$2" != --* ]] || usage_error "$1 needs a value"; }
while [ $# -gt 0 ]; do
  arg="$1"
  if [[ "$arg" == --*=* ]]; then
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
    --pretrain-seeds) need_value "$@"; pseeds="$2"; shift 2 ;;
    --quick) quick=1; shift ;;
    --out) need_value "$@"; out="$2"; shift 2 ;;
    --threads) need_value "$@"; threads="$2"; shift 2 ;;
    --force) force=1; shift ;;
    --no-plots) plots=0; shift ;;
    --bin) need_value "$@"; bin="$2"; shift 2 ;;
    *) usage_error "unknown argument '$arg'" ;;
  esac
done
[ -n "$mode" ] || mode=embedded
case "$task" in
  r2r | reverie) tasks=("$task") ;;
  both) tasks=(r2r reverie) ;;
  *) usage_error "--task '$task': give r2r, reverie or both" ;;
esac
if [ -n "$holdout" ]; then
  [ "$mode" = vln ] || usage_error "--holdout-scans: only real data (--vln) has scans to hold out"
  [[ "$holdout" =~ ^[0-9]+$ ]] && [ "$holdout" -ge 1 ] || usage_error "--holdout-scans '$holdout': give a whole number, at least 1"
fi
holdout="${holdout:-10}"
[ $quick = 0 ] || { seeds=1 pseeds=1; }
for pair in "--seeds:$seeds" "--pretrain-seeds:$pseeds"; do
  [[ "${pair#*:}" =~ ^[0-9]+(,[0-9]+)*$ ]] || usage_error "${pair%%:*} '${pair#*:}': give comma-separated whole numbers"
done
[[ "$threads" =~ ^[0-9]+$ ]] && [ "$threads" -ge 1 ] && [ "$threads" -le 256 ] ||
  usage_error "--threads '$threads': give a whole number from 1 to 256"
out="$(realpath -m -- "$out")"
[ ! -e "$out" ] || [ -d "$out" ] || usage_error "--out $out exists and is not a directory"
[ -z "$vln" ] || vln="$(realpath -m -- "$vln")"
[ -z "$bin" ] || bin="$(realpath -m -- "$bin")"
cd "$(dirname "$0")/.."
bin="${bin:-$PWD/build/bin}"
for tool in atena-world atena-pretrain atena-train-head atena-bench; do
  [ -x "$bin/$tool" ] || usage_error "$bin/$tool is missing: build first (./deploy/build.sh)"
done
if [ "$mode" = vln ]; then
  for f in matterport3d/connectivity r2r/R2R_train.json r2r/R2R_val_seen.json reverie/data_v2/REVERIE_train.json \
    reverie/data_v2/REVERIE_val_seen.json reverie/BBox; do
    [ -e "$vln/$f" ] || usage_error "--vln $vln: $f is missing"
  done
fi
command -v python3 >/dev/null || usage_error "python3 is needed for the summary"
if [ $plots = 1 ] && ! command -v gnuplot >/dev/null; then
  echo "$me: gnuplot not found: no chart (deploy/install-deps.sh installs it)" >&2
  plots=0
fi
mkdir -p "$out/logs"

# step NAME OUTPUT -- COMMAND...: runs COMMAND (its output into OUT/logs/NAME.log) unless OUTPUT
# exists and the same command finished before.
step() {
  local name=$1 output=$2
  shift 3
  local done_file="$out/logs/$name.done" cmd="$*"
  if [ $force = 0 ] && [ -e "$output" ] && [ -f "$done_file" ] && [ "$(cat "$done_file")" = "$cmd" ]; then
    return 0
  fi
  echo "$me: $name" >&2
  { echo "# $cmd"; "$@"; } >"$out/logs/$name.log" 2>&1 || fail "$name failed: see $out/logs/$name.log"
  echo "$cmd" >"$done_file"
}

if [ "$mode" = embedded ]; then
  world="$out/world"
  step world "$world/R2R_val_unseen.json" -- "$bin/atena-world" --out "$world" --seed 1 --shift-severity 3 \
    --r2r-val-unseen 120 --reverie-val-unseen 90 --threads "$threads" --overwrite --quiet
fi
base_epochs=8 mem_epochs=24 max_eps=()
[ $quick = 0 ] || { base_epochs=1 mem_epochs=3 max_eps=(--max-episodes 60); }

for t in "${tasks[@]}"; do
  if [ "$mode" = embedded ]; then
    data=(--world "$world") split=val_unseen
    train_data=(--world "$world")
  else
    case "$t" in
      r2r) train="$vln/r2r/R2R_train.json" val="$vln/r2r/R2R_val_seen.json" ;;
      reverie) train="$vln/reverie/data_v2/REVERIE_train.json" val="$vln/reverie/data_v2/REVERIE_val_seen.json" ;;
    esac
    common=(--connectivity "$vln/matterport3d/connectivity" --bbox "$vln/reverie/BBox" --holdout-scans "$holdout")
    train_data=("${common[@]}" --train "$train" --val "$val" --holdout-seed 1)
    data=("${common[@]}" --train "$train") split=holdout
  fi
  for p in ${pseeds//,/ }; do
    b="$out/${t}_base_p$p.ckpt" m="$out/${t}_mem_p$p.ckpt"
    step "${t}_pretrain_base_p$p" "$b" -- "$bin/atena-pretrain" "${train_data[@]}" --task "$t" --seed "$p" \
      --epochs $base_epochs --threads "$threads" --out "$b"
    step "${t}_pretrain_mem_p$p" "$m" -- "$bin/atena-pretrain" "${train_data[@]}" --task "$t" --seed "$p" \
      --epochs $mem_epochs --memory --threads "$threads" --out "$m"
    head_data=("${train_data[@]}")
    [ "$mode" = embedded ] || head_data=("${common[@]}" --train "$train" --val "$val")  # holds out with seed 1
    for kind in base mem; do
      c="$out/${t}_${kind}_p$p.ckpt"
      th=("$bin/atena-train-head" "${head_data[@]}" --task "$t" --checkpoint "$c" --out "${c%.ckpt}.head.ckpt"
        --report "${c%.ckpt}.head.json" --threads "$threads")
      [ $quick = 0 ] || th+=(--epochs 2 --sampled-rollouts 0 --max-episodes 600)
      step "${t}_head_${kind}_p$p" "${c%.ckpt}.head.ckpt" -- "${th[@]}"
    done
    b="${b%.ckpt}.head.ckpt" m="${m%.ckpt}.head.ckpt"
    dir="$out/$t/p$p"
    mkdir -p "$dir"
    bench=("$bin/atena-bench" --config "$PWD/deploy/config/$t.textproto" "${data[@]}" --task "$t" --split "$split"
      --seeds "$seeds" --threads "$threads" "${max_eps[@]}")
    for first in "" .first; do
      ff=()
      [ -z "$first" ] || ff=(--first-instruction)
      run() {  # row ckpt args...
        local row=$1 ckpt=$2
        shift 2
        step "${t}_p${p}_${row}${first}" "$dir/$row$first.json" -- "${bench[@]}" --checkpoint "$ckpt" "${ff[@]}" \
          "$@" --json "$dir/$row$first.json"
      }
      run base "$b" --methods base,tent,atena+
      run mem-episode "$m" --methods base --memory episode
      run mem-local "$m" --methods base,tent,atena+ --memory local
      run mem-shared4 "$m" --methods base --memory shared --memory-agents 4
      run mem-local4 "$m" --methods base --memory local --memory-agents 4
    done
  done
done

python3 - "$out" "$plots" "${tasks[@]}" <<'EOF'
import glob, json, math, os, subprocess, sys
out, plots, tasks = sys.argv[1], sys.argv[2] == "1", sys.argv[3:]
rows = [("base", "base"), ("mem-episode", "memory, emptied every episode"), ("mem-local", "memory (local)"),
        ("mem-shared4", "memory shared by 4 agents"), ("mem-local4", "4 agents, own memory each")]
bins = ["r0-9", "r10-24", "r25-49", "r50+"]
def stat(v):
    v = [x for x in v if x is not None]
    if not v: return None, None
    m = sum(v) / len(v)
    sd = math.sqrt(sum((x - m) ** 2 for x in v) / (len(v) - 1)) if len(v) > 1 else 0.0
    return m, sd
def fmt(ms, d=2):
    m, sd = ms
    return "–" if m is None else f"{m:.{d}f} ± {sd:.{d}f}"
lines = []
for t in tasks:
    metrics = ["sr", "spl", "tl", "ne"] + (["rgs"] if t == "reverie" else [])
    for first, title in ((".first", "one instruction per path (headline)"), ("", "every instruction")):
        lines += [f"\n### {t.upper()}, {title}\n"]
        head = ["row", "method"] + [m.upper() for m in metrics] + [f"SR@{b}" for b in bins] + ["episodes @r50+", "memory KB", "nav ms"]
        lines += ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
        chart, panels = {}, {}
        for row, name in rows:
            runs = []
            for f in sorted(glob.glob(f"{out}/{t}/p*/{row}{first}.json")):
                runs += json.load(open(f))["runs"]
            for method in dict.fromkeys(r["method"] for r in runs):
                rs = [r for r in runs if r["method"] == method]
                cells = [name, method] + [fmt(stat([r.get(m) for r in rs])) for m in metrics]
                cells += [fmt(stat([r.get("sr_" + b) for r in rs])) for b in bins]
                cells += [str(rs[0].get("r50+_episodes", 0)), fmt(stat([r.get("memory_kb") for r in rs]), 1),
                          fmt(stat([r.get("nav_ms") for r in rs]), 3)]
                lines.append("| " + " | ".join(cells) + " |")
                if first and method == "base" and row in ("base", "mem-local"):
                    panels[name] = {m: [stat([r.get(f"{m}_{b}") for r in rs])[0] for b in bins] for m in metrics}
                if first and method == "base":
                    # SR against episodes already run in the building, bins of 10, runs pooled.
                    acc = {}
                    for r in rs:
                        for ok, k in zip(r["success"], r["building_rank"]):
                            a = acc.setdefault(k // 10, [0, 0]); a[0] += ok == "1"; a[1] += 1
                    chart[name] = sorted((10 * k, 100.0 * a[0] / a[1], a[1]) for k, a in acc.items())
        lines.append(f"\n({len(glob.glob(f'{out}/{t}/p*/base{first}.json'))} pre-training seed(s); mean ± sd over "
                     "every run: pre-training seeds × stream seeds)")
        if first and plots and panels:
            # Every metric on the rank bins, base against memory (local), runs averaged (REVERIE's
            # evaluation has no NE).
            pm = [m for m in metrics if not (t == "reverie" and m == "ne")]
            pdat = f"{out}/by_building_rank_metrics_{t}.dat"
            with open(pdat, "w") as d:
                for name, per in panels.items():
                    d.write(f"# {name}\n")
                    for i, b in enumerate(bins):
                        d.write(f"{i} " + " ".join(f"{per[m][i]:.3f}" if per[m][i] is not None else "NaN" for m in pm) + "\n")
                    d.write("\n\n")
            gp = (f"set terminal pngcairo size {300 * len(pm)},360\nset output '{out}/by_building_rank_metrics_{t}.png'\n"
                  f"set multiplot layout 1,{len(pm)} title '{t.upper()} unseen buildings, one instruction per path, by episodes already run in the building'\n"
                  "set xtics (" + ", ".join(f"'{b[1:]}' {i}" for i, b in enumerate(bins)) + ")\nset xrange [-0.3:3.3]\nset grid\nset key below font ',8'\n")
            for j, m in enumerate(pm):
                gp += f"set title '{m.upper()}'\nplot " + ", ".join(
                    f"'{pdat}' index {i} using 1:{j + 2} with linespoints lw 2 dt {1 + i} title '{n}'" for i, n in enumerate(panels)) + "\n"
            gp += "unset multiplot\n"
            subprocess.run(["gnuplot"], input=gp, text=True, check=False)
        if first and plots and chart and "base" in chart:
            # The same episodes in every row (one stream order per seed), so the gain over base in a
            # bin is free of which buildings still have episodes that far into their stream.
            base_pts = {x: (y, n) for x, y, n in chart["base"]}
            gdat = f"{out}/by_building_rank_gain_{t}.dat"
            gains = [(n, [(x, y - base_pts[x][0], c) for x, y, c in pts if x in base_pts]) for n, pts in chart.items() if n != "base"]
            with open(gdat, "w") as d:
                for name, pts in gains:
                    d.write(f"# {name}\n" + "".join(f"{x} {y:.3f} {c}\n" for x, y, c in pts) + "\n\n")
            gp = (f"set terminal pngcairo size 1000,560\nset output '{out}/by_building_rank_gain_{t}.png'\n"
                  f"set title '{t.upper()} unseen buildings, one instruction per path: SR gain over base on the same episodes'\n"
                  "set xlabel 'episodes of the building run before (bin of 10)'\nset ylabel 'SR - SR of base (points)'\n"
                  "set grid\nset key top left\nset xzeroaxis lt -1\nplot ")
            gp += ", ".join(f"'{gdat}' index {i} using 1:2 with linespoints lw 2 dt {1 + i % 4} title '{n}'" for i, (n, _) in enumerate(gains))
            subprocess.run(["gnuplot"], input=gp + "\n", text=True, check=False)
        if first and plots and chart:
            dat = f"{out}/by_building_rank_{t}.dat"
            with open(dat, "w") as d:
                for name, pts in chart.items():
                    d.write(f"# {name}\n" + "".join(f"{x} {y:.3f} {n}\n" for x, y, n in pts) + "\n\n")
            gp = (f"set terminal pngcairo size 1000,560\nset output '{out}/by_building_rank_{t}.png'\n"
                  f"set title '{t.upper()} unseen buildings, one instruction per path: SR against the episodes already run in the building'\n"
                  "set xlabel 'episodes of the building run before (bin of 10)'\nset ylabel 'SR (%)'\nset grid\nset key bottom right\nplot ")
            gp += ", ".join(f"'{dat}' index {i} using 1:2 with linespoints lw 2 dt {1 + i % 4} title '{n}'" for i, n in enumerate(chart))
            subprocess.run(["gnuplot"], input=gp + "\n", text=True, check=False)
summary = "\n".join(lines) + "\n"
open(f"{out}/summary.md", "w").write(summary)
print(summary)
EOF
