#!/usr/bin/env bash
# Fuzzes every input path (tests/fuzz/*_fuzz.cc) with libFuzzer under ASan + UBSan.
#   deploy/fuzz.sh [--update-corpus] [SECONDS] [HARNESS...]  (default: 60 s each, every harness)
# Builds the fuzz preset (clang; build/fuzz, never build/bin), writes fresh seeds with the
# project's own writers, runs each harness for SECONDS (one at a time, one worker), then merges
# seeds, the committed corpus and what the run found into a minimal corpus, and copies every
# crash, leak, timeout or out-of-memory input into tests/fuzz/crashes/<harness>/.
# The minimal corpus goes to build/fuzz/corpus/<harness>/, a scratch copy: a run leaves the
# committed tests/fuzz/corpus/ as it is. --update-corpus: fuzz and merge in tests/fuzz/corpus/
# itself, so that the minimal corpus replaces the committed one (to commit it).
# Prints per harness: executions, executions/s, coverage (cov/ft), corpus size, findings.
# Exit: 0 nothing found; 1 something crashed (or the build failed); 2 bad arguments.
# Environment: ATENA_JOBS (build parallelism, default 2), ATENA_FUZZ_RSS_MB (default 2048),
# ATENA_FUZZ_TIMEOUT_S (one input, default 10), ATENA_FUZZ_MAX_LEN (default libFuzzer's).
set -uo pipefail
cd "$(dirname "$0")/.."
root="$PWD"

usage() {
  echo "usage: deploy/fuzz.sh [--update-corpus] [SECONDS] [HARNESS...]  (harnesses: $(harnesses | paste -sd' '))"
}
harnesses() { for f in tests/fuzz/*_fuzz.cc; do basename "$f" _fuzz.cc; done; }
die2() { echo "fuzz.sh: $*" >&2; usage >&2; exit 2; }

# Flags may come anywhere; the rest is [SECONDS] [HARNESS...] (a "-5" is a bad SECONDS, said so).
update_corpus=0
args=()
for a in "$@"; do
  case "$a" in
    --update-corpus) update_corpus=1 ;;
    -h|--help) usage; exit 0 ;;
    --*) die2 "unknown flag '$a' (flags: --update-corpus, --help)" ;;
    *) args+=("$a") ;;
  esac
done
set -- "${args[@]}"
seconds=60
if [ $# -gt 0 ]; then
  [[ "$1" =~ ^[0-9]+$ ]] || die2 "SECONDS must be a whole number of seconds, not '$1'"
  [ "$1" -ge 1 ] || die2 "SECONDS must be at least 1, not '$1'"
  seconds="$1"
  shift
fi
selected=()
for h in "$@"; do
  [[ "$h" =~ ^[a-z_]+$ ]] || die2 "no harness '$h' (harness names are lowercase words)"
  [ -f "tests/fuzz/${h}_fuzz.cc" ] || die2 "no harness '$h' (tests/fuzz/${h}_fuzz.cc)"
  selected+=("$h")
done
[ ${#selected[@]} -gt 0 ] || mapfile -t selected < <(harnesses)

# clang and its runtime (libFuzzer, sanitizers): only this script needs them.
need=()
command -v clang++ >/dev/null || need+=(clang)
ls /usr/lib/llvm-*/lib/clang/*/lib/linux/libclang_rt.fuzzer-x86_64.a >/dev/null 2>&1 || need+=(libclang-rt-dev)
if [ ${#need[@]} -gt 0 ]; then
  echo "fuzz.sh: installing ${need[*]}"
  SUDO=""
  [ "$(id -u)" -ne 0 ] && SUDO="sudo"
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${need[@]}" >/dev/null ||
    { echo "fuzz.sh: could not install ${need[*]}" >&2; exit 1; }
fi

build=build/fuzz
[ -f "$build/CMakeCache.txt" ] || cmake --preset fuzz >/dev/null || exit 1
targets=(fuzz_make_seeds)
for h in "${selected[@]}"; do targets+=("${h}_fuzz"); done
cmake --build "$build" -j "${ATENA_JOBS:-2}" --target "${targets[@]}" >"$build/fuzz-build.log" 2>&1 ||
  { tail -30 "$build/fuzz-build.log"; echo "fuzz.sh: build failed (log: $build/fuzz-build.log)" >&2; exit 1; }

rm -rf "$build/seeds"
"$build/bin/fuzz_make_seeds" "$build/seeds" "$root" >/dev/null || { echo "fuzz.sh: seed generation failed" >&2; exit 1; }

# Loaders that need a path write to a per-process scratch directory: keep it in memory.
export TMPDIR="${TMPDIR:-/dev/shm}"
export UBSAN_OPTIONS="halt_on_error=1:print_stacktrace=1${UBSAN_OPTIONS:+:$UBSAN_OPTIONS}"
found=0
printf '%-16s %12s %7s %9s %8s %8s %7s %s\n' harness execs seconds exec/s cov ft corpus findings
for h in "${selected[@]}"; do
  bin="$build/bin/${h}_fuzz"
  work="$build/work/$h"
  art="$build/artifacts/$h/"
  corpus="tests/fuzz/corpus/$h"
  if [ "$update_corpus" = 0 ]; then
    corpus="$build/corpus/$h"
    rm -rf "$corpus"
    mkdir -p "$corpus"
    [ -d "tests/fuzz/corpus/$h" ] && cp -R "tests/fuzz/corpus/$h/." "$corpus/"
  fi
  rm -rf "$work" "$art"
  mkdir -p "$work" "$art" "$corpus" "$build/seeds/$h"
  dict=()
  [ -f "tests/fuzz/$h.dict" ] && dict=(-dict="tests/fuzz/$h.dict")
  maxlen=()
  [ -n "${ATENA_FUZZ_MAX_LEN:-}" ] && maxlen=(-max_len="$ATENA_FUZZ_MAX_LEN")
  log="$build/$h.log"
  # tests/fuzz/<harness>.lsan: leaks of a system library the harness drives (not ours to fix) are
  # suppressed by name there, so that what is reported is the project's.
  # tests/fuzz/<harness>.asan: ASan options for that harness, one per line (# comments).
  lsan=()
  [ -f "tests/fuzz/$h.lsan" ] && lsan=("LSAN_OPTIONS=suppressions=$root/tests/fuzz/$h.lsan${LSAN_OPTIONS:+:$LSAN_OPTIONS}")
  if [ -f "tests/fuzz/$h.asan" ]; then
    opts=$(grep -v '^#' "tests/fuzz/$h.asan" | grep -v '^$' | paste -sd:)
    lsan+=("ASAN_OPTIONS=$opts${ASAN_OPTIONS:+:$ASAN_OPTIONS}")
  fi
  # New inputs go to $work (the first directory); the others are read. Fork mode with one job
  # keeps fuzzing after a finding (each is saved under $art), so a run lasts its SECONDS.
  env "${lsan[@]}" "$bin" "$work" "$corpus" "$build/seeds/$h" "${dict[@]}" "${maxlen[@]}" -max_total_time="$seconds" \
    -fork=1 -ignore_crashes=1 -ignore_timeouts=1 -ignore_ooms=1 \
    -rss_limit_mb="${ATENA_FUZZ_RSS_MB:-2048}" -timeout="${ATENA_FUZZ_TIMEOUT_S:-10}" \
    -artifact_prefix="$art" -print_final_stats=1 -close_fd_mask=1 >"$log" 2>&1
  # The last status line: "#EXECS: cov: C ft: F corp: N exec/s R ..." (fork mode).
  last=$(grep -E '^#[0-9]+:? .*cov: ' "$log" | tail -1)
  execs=$(echo "$last" | sed -E 's/^#([0-9]+).*/\1/')
  # exec/s over the whole run (the status line's own is the last job's).
  secs=$(echo "$last" | sed -nE 's/.* time: ([0-9]+)s.*/\1/p')
  rate=""
  [ -n "$execs" ] && [ -n "$secs" ] && [ "$secs" -gt 0 ] && rate=$((execs / secs))
  cov=$(echo "$last" | grep -oE 'cov: [0-9]+' | grep -oE '[0-9]+$')
  ft=$(echo "$last" | grep -oE 'ft: [0-9]+' | grep -oE '[0-9]+$')
  # Minimise: a fresh merge of everything into an empty directory replaces the corpus.
  merged="$build/merged/$h"
  rm -rf "$merged"
  mkdir -p "$merged"
  "$bin" -merge=1 "$merged" "$corpus" "$build/seeds/$h" "$work" -rss_limit_mb="${ATENA_FUZZ_RSS_MB:-2048}" \
    -timeout="${ATENA_FUZZ_TIMEOUT_S:-10}" -artifact_prefix="$art" -close_fd_mask=1 >"$build/$h.merge.log" 2>&1
  if [ -n "$(ls -A "$merged")" ]; then
    rm -rf "$corpus"
    mv "$merged" "$corpus"
  fi
  findings=()
  for f in "$art"*; do
    [ -f "$f" ] || continue
    mkdir -p "tests/fuzz/crashes/$h"
    cp "$f" "tests/fuzz/crashes/$h/"
    findings+=("$(basename "$f")")
  done
  [ ${#findings[@]} -gt 0 ] && found=1
  printf '%-16s %12s %7s %9s %8s %8s %7s %s\n' "$h" "${execs:-?}" "${secs:-?}" "${rate:-?}" "${cov:-?}" "${ft:-?}" \
    "$(ls "$corpus" | wc -l)" "${findings[*]:-none}"
  [ ${#findings[@]} -gt 0 ] && echo "  log: $log; reproducers in tests/fuzz/crashes/$h/"
done
[ "$update_corpus" = 1 ] ||
  echo "minimal corpora in $build/corpus/ (tests/fuzz/corpus/ untouched; --update-corpus replaces it)"
exit $found
