# Every tests/*_test.cc is its own GoogleTest binary; ctest discovers each TEST.
include(GoogleTest)
file(GLOB ATENA_TEST_SRCS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cc)
foreach(src ${ATENA_TEST_SRCS})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE atena_console_ui atena_console atena_app atena_dds atena_service atena_ckpt atena_nav atena_world atena_data atena_model GTest::gtest_main atena_warnings)
  target_compile_definitions(${name} PRIVATE
    ATENA_SOURCE_DIR="${PROJECT_SOURCE_DIR}" ATENA_BIN_DIR="${ATENA_BIN_DIR}")
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
endforeach()
