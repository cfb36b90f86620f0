#!/usr/bin/env bash
# The design's layout rules, checked on the source tree (ctest runs this; the include roots in
# CMakeLists.txt make the compiler refuse the same violations):
#   - the top level holds the design's eight entries (plus README, presets and dotfiles);
#   - agent/, learner/ and oracle_console/ include only common/, idl/ and themselves;
#   - common/ includes none of the three processes;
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
hits=$(git grep -n -E '^#include [<"](n?curses|ncursesw/)' -- ':!oracle_console/ui/')
[ -z "$hits" ] || say "ncurses outside oracle_console/ui:"$'\n'"$hits"
exit $bad
