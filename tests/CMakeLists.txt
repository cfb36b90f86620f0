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

# The feature-file tests write malformed HDF5 files themselves, with the C API.
target_include_directories(view_features_test SYSTEM PRIVATE ${ATENA_HDF5_INCLUDE_DIR})

# The layout rules on the source tree (deploy/check-layout.sh names every violation).
add_test(NAME Layout.DependencyRules COMMAND ${PROJECT_SOURCE_DIR}/deploy/check-layout.sh)
# README.md and docs/*.md: every binary, flag and deploy script they document still exists
# (--help of each binary, --print-config of each documented process command line).
add_test(NAME Deploy.DocsCommands COMMAND ${PROJECT_SOURCE_DIR}/tests/deploy/docs_commands.sh
  ${PROJECT_SOURCE_DIR} ${ATENA_BIN_DIR})
set_tests_properties(Deploy.DocsCommands PROPERTIES TIMEOUT 120)

# deploy/adapt-experiment.sh (the adaptation experiment in one command): its smoke version end to end,
# and bad flags refused before any work (the checks are scripts in tests/deploy).
add_test(NAME Deploy.AdaptExperimentQuick COMMAND ${PROJECT_SOURCE_DIR}/tests/deploy/adapt_experiment_quick.sh
  ${CMAKE_BINARY_DIR}/adapt-experiment-quick ${PROJECT_SOURCE_DIR}/deploy/adapt-experiment.sh ${ATENA_BIN_DIR})
set_tests_properties(Deploy.AdaptExperimentQuick PROPERTIES TIMEOUT 600)
add_test(NAME Deploy.AdaptExperimentBadFlags COMMAND ${PROJECT_SOURCE_DIR}/tests/deploy/adapt_experiment_bad_flags.sh
  ${PROJECT_SOURCE_DIR}/deploy/adapt-experiment.sh ${ATENA_BIN_DIR})
set_tests_properties(Deploy.AdaptExperimentBadFlags PROPERTIES TIMEOUT 60)
# deploy/memory-experiment.sh (the house-memory experiment in one command): the same two checks.
add_test(NAME Deploy.MemoryExperimentQuick COMMAND ${PROJECT_SOURCE_DIR}/tests/deploy/memory_experiment_quick.sh
  ${CMAKE_BINARY_DIR}/memory-experiment-quick ${PROJECT_SOURCE_DIR}/deploy/memory-experiment.sh ${ATENA_BIN_DIR})
set_tests_properties(Deploy.MemoryExperimentQuick PROPERTIES TIMEOUT 600)
add_test(NAME Deploy.MemoryExperimentBadFlags COMMAND ${PROJECT_SOURCE_DIR}/tests/deploy/memory_experiment_bad_flags.sh
  ${PROJECT_SOURCE_DIR}/deploy/memory-experiment.sh ${ATENA_BIN_DIR})
set_tests_properties(Deploy.MemoryExperimentBadFlags PROPERTIES TIMEOUT 60)

# deploy/console-typist.sh (can a person decide from the console's evidence?): 5 episodes decided
# by the scripted typist reading a console in tmux; skipped (77) where tmux is absent.
add_test(NAME Deploy.ConsoleTypist COMMAND ${PROJECT_SOURCE_DIR}/tests/deploy/console_typist_check.sh
  ${CMAKE_BINARY_DIR}/console-typist ${PROJECT_SOURCE_DIR}/deploy/console-typist.sh ${ATENA_BIN_DIR})
set_tests_properties(Deploy.ConsoleTypist PROPERTIES TIMEOUT 180 SKIP_RETURN_CODE 77)

# deploy/hostile-soak.sh (the hostile-participant test at length): bad arguments refused before any run.
add_test(NAME Deploy.HostileSoakBadArgs COMMAND ${PROJECT_SOURCE_DIR}/tests/deploy/hostile_soak_bad_args.sh
  ${PROJECT_SOURCE_DIR}/deploy/hostile-soak.sh)
set_tests_properties(Deploy.HostileSoakBadArgs PROPERTIES TIMEOUT 30)
