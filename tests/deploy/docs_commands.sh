#!/usr/bin/env bash
# ctest Deploy.DocsCommands: every command README.md and docs/*.md document still works, so the docs
# cannot keep a binary, a flag or a script that is gone. Checks, each failure listed with its file
# and line:
#  1. every atena-* binary the docs name is in BIN_DIR, and `BIN --help` exits 0 with output (only
#     atena-* names are looked for: fuzz_make_seeds, named in docs/security.md, is deploy/fuzz.sh's
#     seed writer, has no --help and is never run by hand);
#  2. every command line of atena-agent, atena-learner, atena-oracle, atena-console and atena-bench
#     in a fenced code block (lines ending in \ joined) runs, from SOURCE_DIR, with --print-config
#     appended (the effective configuration is printed and the process exits without running) and
#     must exit 0 and print "# BIN: effective configuration": an option that no longer exists, or a
#     value no longer accepted, fails. Before running, the line is made runnable: variables are
#     those the same block sets (V=..., C=..., export ATENA_DOMAIN_ID=5: substituted, and passed in
#     the environment), `#` comments are dropped, `…` (the docs' "the usual flags") becomes the
#     flags of docs/service.md's by-hand commands that the line does not give (--config
#     deploy/config/r2r.textproto, --checkpoint data/r2r.ckpt, --world data/world, as the binary
#     takes them), the brackets of optional parts are dropped and the options in them kept, FILE /
#     DIR / PATH / CKPT placeholders become paths in a scratch directory (print-config opens no
#     file). A line left with another placeholder, a variable its block does not set or a shell
#     operator is skipped and listed as skipped; lines of other programs (fastdds, deploy
#     scripts) are not run, nor lines of diagrams (box-drawing characters);
#  3. every --flag of a documented atena-* command line (the fenced ones, inline `atena-X --flag …`
#     spans, and the other cells' `--flag`s of a table row led by such a span: the tools table)
#     is an option in that binary's --help;
#  4. every deploy/ path the docs name exists (a <placeholder> in it matches any name).
# It prints how many of each it ran and fails when it found no --help or no --print-config
# command, so that it cannot pass on docs it failed to read.
# Usage: docs_commands.sh SOURCE_DIR BIN_DIR (exit 0 all good, 1 failures, 2 bad arguments)
set -uo pipefail
me="$(basename "$0")"
if [ $# != 2 ]; then
  echo "usage: $me SOURCE_DIR BIN_DIR" >&2
  exit 2
fi
if [ ! -f "$1/README.md" ] || [ ! -d "$1/docs" ]; then
  echo "$me: SOURCE_DIR '$1' has no README.md and docs/" >&2
  exit 2
fi
if [ ! -d "$2" ]; then
  echo "$me: BIN_DIR '$2' is not a directory" >&2
  exit 2
fi
if ! command -v python3 >/dev/null; then
  echo "$me: python3 is needed to read the docs" >&2
  exit 2
fi
src="$(cd "$1" && pwd)"
bin="$(cd "$2" && pwd)"
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
mkdir "$tmp/state" "$tmp/help" "$tmp/scratch"
# Nothing of the user's environment or of the source tree's data/state is used or written.
export ATENA_STATE_DIR="$tmp/state"
unset ATENA_DDS_PROFILES ATENA_DOMAIN_ID

# The docs, read into records (tab-separated, one a line):
#   HELP  FILE:LINE  BIN                 a binary named (first mention)
#   RUN   FILE:LINE  [NAME=VALUE…] BIN ARG…   a fenced command line to run with --print-config
#   FLAGS FILE:LINE  BIN FLAG…           documented flags of one command line
#   PATH  FILE:LINE  deploy/…            a deploy path named
#   SKIP  FILE:LINE  REASON              a fenced command line that cannot run as written
if ! python3 - "$src" >"$tmp/records" <<'PY'
import os, re, shlex, sys

src = sys.argv[1]
files = ["README.md"] + sorted("docs/" + f for f in os.listdir(os.path.join(src, "docs")) if f.endswith(".md"))
NAME = r"atena-[a-z0-9]+(?:-[a-z0-9]+)*"
BIN_RE = re.compile(r"(?<![\w.-])" + NAME)
CMD_RE = re.compile(r"^(?:\./)?(?:build/bin/)?(" + NAME + r")$")
DEPLOY_RE = re.compile(r"(?<![\w/.-])deploy/[A-Za-z0-9_./<>-]+")
FLAG_RE = re.compile(r"(?<![\w-])--[a-z][a-z0-9]*(?:-[a-z0-9]+)*")
ASSIGN_RE = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*=")
PRINT_CONFIG = {"atena-agent", "atena-learner", "atena-oracle", "atena-console", "atena-bench"}
PATH_PLACEHOLDERS = {"FILE", "DIR", "PATH", "CKPT"}
# What `…` stands for: the flags of the by-hand commands (docs/service.md), those the line lacks.
R2R = ["--config", "deploy/config/r2r.textproto"]
ELLIPSIS = {
    "atena-learner": R2R + ["--checkpoint", "data/r2r.ckpt"],
    "atena-agent": R2R + ["--checkpoint", "data/r2r.ckpt", "--world", "data/world"],
    "atena-oracle": R2R + ["--world", "data/world"],
    "atena-console": R2R + ["--world", "data/world"],
    "atena-bench": R2R + ["--checkpoint", "data/r2r.ckpt", "--world", "data/world"],
}
PICTURE_RE = re.compile("[\u2500-\u257f\u25b2-\u25c0]")  # box drawing, arrows: a diagram
seen = set()


def emit(*fields):
    print("\t".join(fields))


def substitute(token, env):
    def var(m):
        name = m.group(1) or m.group(2)
        if name not in env:
            raise KeyError(name)
        return env[name]
    return re.sub(r"\$\{([A-Za-z_][A-Za-z0-9_]*)\}|\$([A-Za-z_][A-Za-z0-9_]*)", var, token)


def fenced_command(where, text, env):
    text = re.sub(r"(^|\s)#.*$", "", text).strip()
    if not text or PICTURE_RE.search(text):
        return
    try:
        tokens = shlex.split(text)
    except ValueError as e:
        emit("SKIP", where, f"cannot split '{text}': {e}")
        return
    body = tokens[1:] if tokens[0] == "export" else tokens
    if body and all(ASSIGN_RE.match(t) for t in body):
        for t in body:
            k, v = t.split("=", 1)
            try:
                env[k] = substitute(v, env)
            except KeyError as e:
                emit("SKIP", where, f"assignment '{t}' uses ${e.args[0]}, which its block does not set")
        return
    lead = []
    while tokens and ASSIGN_RE.match(tokens[0]):
        lead.append(tokens.pop(0))
    m = CMD_RE.match(tokens[0]) if tokens else None
    if not m:
        return  # another program (fastdds, a deploy script: its path is checked as a PATH)
    name = m.group(1)
    flags = FLAG_RE.findall(" ".join(tokens[1:]))
    if flags:
        emit("FLAGS", where, name, *flags)
    if name not in PRINT_CONFIG:
        return
    args, ellipsis = [], False
    for t in tokens[1:]:
        if t in ("…", "..."):
            ellipsis = True
            continue
        t = t.strip("[]")
        if not t:
            continue
        if re.search(r"[|;&<>`]|\$\(", t):
            emit("SKIP", where, f"shell operator in '{t}'")
            return
        if re.fullmatch(r"[A-Z][A-Z0-9_]*", t):
            if t not in PATH_PLACEHOLDERS:
                emit("SKIP", where, f"placeholder '{t}' has no runnable value")
                return
            t = "@SCRATCH@/" + t
        try:
            t = substitute(t, env)
        except KeyError as e:
            emit("SKIP", where, f"uses ${e.args[0]}, which its block does not set")
            return
        args.append(t)
    if ellipsis:
        more = ELLIPSIS[name]
        for j in range(0, len(more), 2):
            if more[j] not in args:
                args += more[j:j + 2]
    envs = [f"{k}={v}" for k, v in env.items()] + lead
    emit("RUN", where, *envs, name, *args)


for rel in files:
    lines = open(os.path.join(src, rel), encoding="utf-8").read().split("\n")
    for n, line in enumerate(lines, 1):
        for m in BIN_RE.finditer(line):
            if m.group(0) not in seen:
                seen.add(m.group(0))
                emit("HELP", f"{rel}:{n}", m.group(0))
        for m in DEPLOY_RE.finditer(line):
            emit("PATH", f"{rel}:{n}", m.group(0).rstrip(".,:;"))
    in_block, env, para = False, {}, []

    def inline_spans():
        text = "\n".join(l for _, l in para)
        for m in re.finditer(r"`([^`]+)`", text):
            span = m.group(1).replace("\\|", "|")
            words = span.split()
            c = CMD_RE.match(words[0]) if len(words) > 1 else None
            flags = FLAG_RE.findall(span)
            if c and flags:
                emit("FLAGS", f"{rel}:{para[0][0] + text.count(chr(10), 0, m.start())}", c.group(1), *flags)
        # A table row led by a command (the tools table): the flags in its other cells are that
        # binary's too.
        for n, line in para:
            spans = [x.replace("\\|", "|") for x in re.findall(r"`([^`]+)`", line)]
            if line.startswith("|") and spans and len(spans[0].split()) > 1:
                c = CMD_RE.match(spans[0].split()[0])
                flags = [f for x in spans[1:] for f in FLAG_RE.findall(x)]
                if c and flags:
                    emit("FLAGS", f"{rel}:{n}", c.group(1), *flags)
        para.clear()

    i = 0
    while i < len(lines):
        line = lines[i]
        if line.lstrip().startswith("```"):
            inline_spans()
            in_block, env = not in_block, {}
            i += 1
            continue
        if not in_block:
            if line.strip():
                para.append((i + 1, line))
            else:
                inline_spans()
            i += 1
            continue
        start, text = i + 1, line
        while text.rstrip().endswith("\\") and i + 1 < len(lines):
            i += 1
            text = text.rstrip()[:-1] + " " + lines[i]
        i += 1
        fenced_command(f"{rel}:{start}", text, env)
    inline_spans()
PY
then
  echo "FAIL: could not read the docs in $src"
  exit 1
fi

failures=()
fail() {
  echo "FAIL: $*"
  failures+=("$*")
}
helps=0
runs=0
flag_lines=0
flags=0
paths=0
skips=0

# 1. --help of every binary named.
while IFS=$'\t' read -r kind where name; do
  [ "$kind" = HELP ] || continue
  if [ ! -x "$bin/$name" ]; then
    fail "$where names $name, which is not in $bin"
    continue
  fi
  timeout 30 "$bin/$name" --help >"$tmp/help/$name" 2>"$tmp/help/$name.err"
  rc=$?
  helps=$((helps + 1))
  if [ $rc != 0 ] || [ ! -s "$tmp/help/$name" ]; then
    fail "$where: $name --help exited $rc (want 0) with $(wc -c <"$tmp/help/$name") bytes of output: $(head -c 300 "$tmp/help/$name.err")"
    rm -f "$tmp/help/$name"
  else
    echo "ok: $name --help"
  fi
done <"$tmp/records"

# The documented flags of ARGS… (BIN FLAG…) missing from BIN's --help, space-separated.
unknown_flags() {
  local name="$1" f out=""
  shift
  [ -f "$tmp/help/$name" ] || return 0
  for f in "$@"; do
    grep -qE -- "(^|[ ,])$f([ =,]|$)" "$tmp/help/$name" || out="$out $f"
  done
  echo "${out# }"
}

# 3. Every documented flag is one of the binary's options.
while IFS=$'\t' read -r -a rec; do
  [ "${rec[0]}" = FLAGS ] || continue
  where="${rec[1]}"
  name="${rec[2]}"
  [ -f "$tmp/help/$name" ] || continue  # the binary is missing or has no --help: failed above
  flag_lines=$((flag_lines + 1))
  flags=$((flags + ${#rec[@]} - 3))
  for f in $(unknown_flags "$name" "${rec[@]:3}"); do
    fail "$where: $name $f: no such option (not in $name --help)"
  done
done <"$tmp/records"

# 2. Each fenced command line of a process, with --print-config.
while IFS=$'\t' read -r -a rec; do
  case "${rec[0]}" in
    SKIP)
      skips=$((skips + 1))
      echo "skipped: ${rec[1]}: ${rec[*]:2}"
      continue
      ;;
    RUN) ;;
    *) continue ;;
  esac
  where="${rec[1]}"
  envs=()
  k=2
  while [[ "${rec[$k]}" == *=* ]]; do
    envs+=("${rec[$k]}")
    k=$((k + 1))
  done
  name="${rec[$k]}"
  args=()
  for a in "${rec[@]:$((k + 1))}"; do
    args+=("${a//@SCRATCH@/$tmp/scratch}")
  done
  shown="$name ${args[*]} --print-config"
  if [ ! -x "$bin/$name" ]; then
    fail "$where: $shown: $name is not in $bin"
    continue
  fi
  (cd "$src" && timeout 30 env "${envs[@]}" "$bin/$name" "${args[@]}" --print-config) >"$tmp/out" 2>"$tmp/err"
  rc=$?
  runs=$((runs + 1))
  if [ $rc != 0 ] || ! head -1 "$tmp/out" | grep -q "^# $name: effective configuration"; then
    mapfile -t given < <(printf '%s\n' "${args[@]}" | grep -E -- '^--[a-z]' | sed 's/=.*//')
    bad_flags="$(unknown_flags "$name" "${given[@]}")"
    fail "$where: $shown exited $rc (want 0 and the effective configuration)${bad_flags:+; not in $name --help: $bad_flags}: $(head -c 400 "$tmp/err" | tr '\n' ' ')"
  else
    echo "ok: $where: $shown"
  fi
done <"$tmp/records"
if [ -n "$(find "$tmp/state" -mindepth 1 | head -1)" ]; then
  fail "--print-config wrote into the state directory: $(find "$tmp/state" -mindepth 1 | head -5 | tr '\n' ' ')"
fi

# 4. Every deploy/ path named exists.
while IFS=$'\t' read -r kind where path; do
  [ "$kind" = PATH ] || continue
  paths=$((paths + 1))
  # shellcheck disable=SC2001  # each <placeholder> alone, not from the first < to the last >
  pattern="$(echo "$path" | sed 's/<[^>]*>/*/g')"
  found=0
  for f in "$src"/$pattern; do
    if [ -e "$f" ]; then
      found=1
      break
    fi
  done
  if [ $found = 0 ]; then
    fail "$where names $path, which does not exist in $src"
  fi
done <"$tmp/records"

echo "$me: $helps --help, $runs --print-config commands, $flags documented flags in $flag_lines command lines and table rows, $paths deploy paths checked; $skips command lines skipped; ${#failures[@]} failures"
if [ $helps = 0 ] || [ $runs = 0 ]; then
  failures+=("ran no --help or no --print-config command: nothing was checked")
fi
if [ ${#failures[@]} != 0 ]; then
  echo "failures:"
  printf '  %s\n' "${failures[@]}"
  exit 1
fi
exit 0
