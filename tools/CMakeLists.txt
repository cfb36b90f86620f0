# Every tools/atena_<name>.cc is a thin main that becomes build/bin/atena-<name>.
file(GLOB ATENA_TOOL_SRCS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/atena_*.cc)
foreach(src ${ATENA_TOOL_SRCS})
  get_filename_component(stem ${src} NAME_WE)
  string(REPLACE "_" "-" exe ${stem})
  add_executable(${exe} ${src})
  target_link_libraries(${exe} PRIVATE atena_console_ui atena_console atena_app atena_dds atena_service atena_ckpt atena_nav atena_world atena_data atena_model CLI11::CLI11 atena_warnings)
endforeach()
