# One harness per input path (<name>_fuzz.cc, each a LLVMFuzzerTestOneInput). With ATENA_FUZZ
# (the fuzz preset, clang) each becomes a libFuzzer binary in ${ATENA_BIN_DIR}; in the normal
# build each is linked with replay_main.cc into a ctest (Fuzz.<name>) that runs every file of
# corpus/<name>/ and crashes/<name>/ once, so a crash found once stays fixed.
set(ATENA_FUZZ_LIBS_wire atena_dds atena_learner)
set(ATENA_FUZZ_LIBS_weights atena_dds)
set(ATENA_FUZZ_LIBS_records atena_learner atena_agent)
set(ATENA_FUZZ_LIBS_console_journal atena_oracle_console)
set(ATENA_FUZZ_LIBS_checkpoint atena_learner)
set(ATENA_FUZZ_LIBS_json_loaders atena_data)
set(ATENA_FUZZ_LIBS_features atena_data)
set(ATENA_FUZZ_LIBS_config atena_learner atena_agent atena_oracle_console)
set(ATENA_FUZZ_LIBS_memory atena_dds)
file(GLOB harness_srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_fuzz.cc)
set(ATENA_FUZZ_HARNESSES)
foreach(src ${harness_srcs})
  get_filename_component(stem ${src} NAME_WE)
  string(REGEX REPLACE "_fuzz$" "" h ${stem})
  if(NOT DEFINED ATENA_FUZZ_LIBS_${h})
    message(FATAL_ERROR "tests/fuzz/${stem}.cc: set ATENA_FUZZ_LIBS_${h} (the libraries it links)")
  endif()
  list(APPEND ATENA_FUZZ_HARNESSES ${h})
endforeach()

if(ATENA_FUZZ)
  # Clang warns where GCC does not (generated code included from our headers among them); the
  # fuzz build must not stop on a warning the release build never sees.
  set_property(TARGET atena_warnings APPEND PROPERTY INTERFACE_COMPILE_OPTIONS -Wno-error)
endif()

foreach(h ${ATENA_FUZZ_HARNESSES})
  if(ATENA_FUZZ)
    add_executable(${h}_fuzz ${h}_fuzz.cc)
    target_link_options(${h}_fuzz PRIVATE -fsanitize=fuzzer)
    set(target ${h}_fuzz)
  else()
    add_executable(${h}_fuzz_replay ${h}_fuzz.cc replay_main.cc)
    set_target_properties(${h}_fuzz_replay PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
    add_test(NAME Fuzz.${h} COMMAND ${h}_fuzz_replay ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${h}
      ${CMAKE_CURRENT_SOURCE_DIR}/crashes/${h})
    set_tests_properties(Fuzz.${h} PROPERTIES TIMEOUT 120)
    # The loaders' scratch files (and the journals' fsyncs) in memory: 22 s on disk for the
    # records corpus, 2 s in /dev/shm.
    if(EXISTS /dev/shm)
      set_tests_properties(Fuzz.${h} PROPERTIES ENVIRONMENT TMPDIR=/dev/shm)
    endif()
    set(target ${h}_fuzz_replay)
  endif()
  target_include_directories(${target} PRIVATE ${ATENA_INCLUDE_ROOTS}/tests)
  target_link_libraries(${target} PRIVATE ${ATENA_FUZZ_LIBS_${h}} atena_warnings)
endforeach()

if(NOT ATENA_FUZZ)
  # deploy/fuzz.sh refuses bad arguments (exit 2, naming them) before building anything.
  add_test(NAME Deploy.FuzzBadArgs COMMAND ${PROJECT_SOURCE_DIR}/tests/deploy/fuzz_bad_args.sh
    ${PROJECT_SOURCE_DIR}/deploy/fuzz.sh)
  set_tests_properties(Deploy.FuzzBadArgs PROPERTIES TIMEOUT 30)
endif()

# The seed generator (fuzz_make_seeds OUT_DIR SOURCE_DIR): deploy/fuzz.sh runs it before fuzzing.
add_executable(fuzz_make_seeds make_seeds.cc)
target_include_directories(fuzz_make_seeds PRIVATE ${ATENA_INCLUDE_ROOTS}/tests)
target_link_libraries(fuzz_make_seeds PRIVATE atena_learner atena_agent atena_oracle_console atena_dds atena_world
  atena_warnings)
