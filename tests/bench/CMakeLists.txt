# Every tests/bench/*_bench.cc is a Google Benchmark program, build/bin/atena-<name>-bench.
file(GLOB ATENA_BENCH_SRCS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_bench.cc)
foreach(src ${ATENA_BENCH_SRCS})
  get_filename_component(name ${src} NAME_WE)
  string(REPLACE "_" "-" exe "atena-${name}")
  add_executable(${exe} ${src})
  target_link_libraries(${exe} PRIVATE atena_dds atena_service atena_ckpt atena_nav atena_world atena_data
    atena_model benchmark::benchmark atena_warnings)
  target_compile_definitions(${exe} PRIVATE ATENA_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endforeach()
