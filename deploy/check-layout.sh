#!/usr/bin/env bash
# The design's layout rules, checked on the source tree (ctest runs this; the include roots in
# CMakeLists.txt make the compiler refuse the same violations):
#   - the top level holds the design's eight entries (plus README, presets and dotfiles);
#   - agent/, learner/ and oracle_console/ include only common/, idl/ and themselves;
#   - common/ includes none of the three processes;
#   - the channel seam (common/service) includes no adaptation engine (common/nav, adapt, memory):
#     transports carry the roles' messages, they do not link what computes them;
#   - one namespace convention in common/ (README, Layout): the vocabulary folders, whose types every
#     layer names, are namespace atena; the subsystems behind a narrow interface are atena::<folder>;
#   - ncurses is included only by the console's front end (oracle_console/ui).
# Prints every violation; exit 1 if there is any.
set -uo pipefail
cd "$(dirname "$0")/.."
bad=0
say() { echo "check-layout: $*"; bad=1; }

allowed="CMakeLists.txt CMakePresets.json README.md agent common deploy docs idl learner oracle_console tests"
for entry in $(git ls-files | cut -d/ -f1 | sort -u); do
  case "$entry" in .*) continue ;; esac
  [[ " $allowed " == *" $entry "* ]] || say "top-level '$entry' is not in the design's layout"
done

includes() { git grep -n -E "^#include \"($2)/" -- "$1" ; }
for role in agent learner oracle_console; do
  others=$(echo "agent learner oracle_console" | tr ' ' '\n' | grep -v "^$role$" | paste -sd'|')
  hits=$(includes "$role/" "$others")
  [ -z "$hits" ] || say "$role/ includes another process:"$'\n'"$hits"
done
hits=$(includes "common/" "agent|learner|oracle_console")
[ -z "$hits" ] || say "common/ includes a process:"$'\n'"$hits"
hits=$(includes "common/service/" "common/nav|common/adapt|common/memory")
[ -z "$hits" ] || say "common/service/ includes the adaptation engine:"$'\n'"$hits"
vocabulary="baselines checkpoint core data graph metrics nav service"
subsystems="adapt app config dds memory model world"
for f in $(git ls-files common | cut -d/ -f2 | sort -u); do
  case " $vocabulary $subsystems proto tools CMakeLists.txt " in *" $f "*) ;; *)
    say "common/$f/ is in neither namespace list (vocabulary or subsystem) of deploy/check-layout.sh" ;;
  esac
done
for f in $vocabulary; do
  hits=$(git grep -n -E '^namespace atena::[a-z_]+ \{' -- "common/$f/" | grep -v 'namespace atena::internal {')
  [ -z "$hits" ] || say "common/$f/ is vocabulary (namespace atena):"$'\n'"$hits"
done
for f in $subsystems; do
  # Trajectory and Tokenizer are vocabulary that lives beside the model it is computed with.
  hits=$(git grep -n -E '^namespace atena(::[a-z_]+)? \{' -- "common/$f/" ':!common/model/trajectory.h' \
           ':!common/model/tokenizer.h' ':!common/model/tokenizer.cc' | grep -v "namespace atena::$f {")
  [ -z "$hits" ] || say "common/$f/ is a subsystem (namespace atena::$f):"$'\n'"$hits"
done
hits=$(git grep -n -E '^#include [<"](n?curses|ncursesw/)' -- ':!oracle_console/ui/')
[ -z "$hits" ] || say "ncurses outside oracle_console/ui:"$'\n'"$hits"
exit $bad
