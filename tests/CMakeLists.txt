# tests/<folder>/*_test.cc mirror the tree: each is its own GoogleTest binary linking the libraries
# of the folder it tests (tests/system: the multi-process and all-role tests). ctest discovers
# every TEST.
include(GoogleTest)
set(ATENA_COMMON_LIBS atena_app atena_dds atena_service atena_ckpt atena_nav atena_world atena_data
  atena_model)
set(ATENA_TEST_LIBS_common ${ATENA_COMMON_LIBS})
set(ATENA_TEST_LIBS_agent atena_agent ${ATENA_COMMON_LIBS})
set(ATENA_TEST_LIBS_learner atena_learner ${ATENA_COMMON_LIBS})
set(ATENA_TEST_LIBS_oracle_console atena_console_ui atena_oracle_console ${ATENA_COMMON_LIBS})
set(ATENA_TEST_LIBS_system atena_agent atena_learner atena_oracle_console ${ATENA_COMMON_LIBS})
foreach(folder common agent learner oracle_console system)
  file(GLOB srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${folder}/*_test.cc)
  foreach(src ${srcs})
    get_filename_component(name ${src} NAME_WE)
    add_executable(${name} ${src})
    target_include_directories(${name} PRIVATE ${ATENA_INCLUDE_ROOTS}/tests)
    target_link_libraries(${name} PRIVATE ${ATENA_TEST_LIBS_${folder}} GTest::gtest_main atena_warnings)
    target_compile_definitions(${name} PRIVATE
      ATENA_SOURCE_DIR="${PROJECT_SOURCE_DIR}" ATENA_BIN_DIR="${ATENA_BIN_DIR}")
    set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
  endforeach()
endforeach()

# The layout rules on the source tree (deploy/check-layout.sh names every violation).
add_test(NAME Layout.DependencyRules COMMAND ${PROJECT_SOURCE_DIR}/deploy/check-layout.sh)

# deploy/adapt-experiment.sh (issue 12's experiment in one command), its smoke version: every step
# on the small embedded world, then every output a user is promised must be there and non-empty.
# No ';' in these scripts: CMake would split the argument there.
add_test(NAME Deploy.AdaptExperimentQuick COMMAND bash -c [=[
set -euo pipefail
out="$1"
rm -rf "$out"
plots=--no-plots
if command -v gnuplot >/dev/null
then plots=""
fi
"$2" --embedded --quick --out "$out" --bin "$3" $plots
need() {
  if ! grep -q -- "$1" "$2"
  then
    echo "$2 does not hold $1" >&2
    exit 1
  fi
}
files="world/connectivity/scans.txt summary.md"
for t in r2r reverie
do
  files="$files $t.ckpt ${t}_pretrain.json ${t}_head.ckpt ${t}_head.json"
  for run in table noise-0.1 noise-0.25 long budget lambda
  do
    files="$files $t/$run.json $t/$run.log"
    if [ -z "$plots" ]
    then files="$files $t/$run.plots/running_sr.png"
    fi
  done
  if [ -z "$plots" ]
  then files="$files $t/long.plots/per_pass.png $t/budget.plots/sweep_budget.png $t/lambda.plots/sweep_lambda.png"
  fi
  need '"label": "atena+ -anchor"' "$out/$t/table.json"
  need '"passes": 3' "$out/$t/long.json"
  need "^### $t: val_unseen split" "$out/summary.md"
done
for f in $files
do
  if [ ! -s "$out/$f" ]
  then
    echo "missing or empty: $out/$f" >&2
    exit 1
  fi
done
echo "all $(echo $files | wc -w) outputs present and non-empty"
]=] _ ${CMAKE_BINARY_DIR}/adapt-experiment-quick ${PROJECT_SOURCE_DIR}/deploy/adapt-experiment.sh ${ATENA_BIN_DIR})
set_tests_properties(Deploy.AdaptExperimentQuick PROPERTIES TIMEOUT 600)

# Bad invocations stop before any work with exit 2 and a message naming what is wrong.
add_test(NAME Deploy.AdaptExperimentBadFlags COMMAND bash -c [=[
set -uo pipefail
script="$1"
bin="$2"
out="$(mktemp -d)"
mkdir "$out/vln"
bad=0
check() {
  want="$1"
  shift
  msg="$("$script" --out "$out/o" --bin "$bin" --no-plots "$@" 2>&1)"
  rc=$?
  if [ $rc != 2 ] || [[ "$msg" != *"$want"* ]] || [ -e "$out/o" ]
  then
    echo "FAIL: $* exited $rc (want 2), said: $msg (want it to name '$want'), created --out: $([ -e "$out/o" ] && echo yes || echo no)"
    bad=1
  else
    echo "ok: $* -> $msg"
  fi
}
check "'--bogus'" --bogus
check "/nonexistent/vln" --vln /nonexistent/vln
check "$out/vln/matterport3d/connectivity/scans.txt" --vln "$out/vln"
check "--task 'foo'" --task foo
check "--seeds '1,x'" --seeds 1,x
check "--threads '0'" --threads 0
check "--holdout-scans" --holdout-scans 5
check "--task needs a value" --quick --task
check "no atena-world in $out" --bin "$out"
rm -rf "$out"
exit $bad
]=] _ ${PROJECT_SOURCE_DIR}/deploy/adapt-experiment.sh ${ATENA_BIN_DIR})
set_tests_properties(Deploy.AdaptExperimentBadFlags PROPERTIES TIMEOUT 60)
