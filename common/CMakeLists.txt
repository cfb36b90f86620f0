# Libraries, one per concern. Sources are globbed per folder so adding a file needs no CMake edit.
# atena_add_lib(name deps... SOURCES globs...) makes a static library (or an interface one while a
# folder is still header-only or empty).
function(atena_add_lib name)
  cmake_parse_arguments(A "" "" "DEPS;GLOBS" ${ARGN})
  file(GLOB srcs CONFIGURE_DEPENDS ${A_GLOBS})
  if(srcs)
    add_library(${name} STATIC ${srcs})
    target_include_directories(${name} PUBLIC ${PROJECT_SOURCE_DIR})
    target_link_libraries(${name} PUBLIC ${A_DEPS} PRIVATE atena_warnings)
  else()
    add_library(${name} INTERFACE)
    target_include_directories(${name} INTERFACE ${PROJECT_SOURCE_DIR})
    target_link_libraries(${name} INTERFACE ${A_DEPS})
  endif()
endfunction()

atena_add_lib(atena_data
  DEPS Eigen3::Eigen nlohmann_json::nlohmann_json Threads::Threads
  GLOBS core/*.cc graph/*.cc data/*.cc metrics/*.cc agents/*.cc)
atena_add_lib(atena_world DEPS atena_data GLOBS world/*.cc)
# Numerics: Eigen only — no DDS, no I/O, no logging.
atena_add_lib(atena_model DEPS Eigen3::Eigen GLOBS model/*.cc model/layers/*.cc)
# Test-time adaptation methods (ATENA, TENT, FSTTA): numerics only, like the model.
atena_add_lib(atena_adapt DEPS atena_model GLOBS adapt/*.cc)
# Environment side of the policy: observations, rollouts and training loops over graphs + objects.
atena_add_lib(atena_nav DEPS atena_adapt atena_model atena_data GLOBS nav/*.cc)

# Protobuf formats (checkpoints, later configs and journals). Generated code builds without our
# warning flags.
file(GLOB ATENA_PROTOS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/proto/*.proto)
add_library(atena_proto STATIC ${ATENA_PROTOS})
target_link_libraries(atena_proto PUBLIC protobuf::libprotobuf)
# Generated as <build>/gen/proto/*.pb.h: code includes "proto/x.pb.h".
file(MAKE_DIRECTORY ${PROJECT_BINARY_DIR}/gen)
target_include_directories(atena_proto PUBLIC ${PROJECT_BINARY_DIR}/gen)
protobuf_generate(TARGET atena_proto LANGUAGE cpp IMPORT_DIRS ${PROJECT_SOURCE_DIR}
  PROTOC_OUT_DIR ${PROJECT_BINARY_DIR}/gen)
atena_add_lib(atena_ckpt DEPS atena_model atena_proto atena_data GLOBS checkpoint/*.cc)

# The roles (agent, learner, scripted oracle) over the channel seam; no DDS here.
atena_add_lib(atena_service DEPS atena_nav spdlog::spdlog GLOBS service/*.cc)
# Fast DDS implementation of the channel seam, and the participant it runs on.
atena_add_lib(atena_dds DEPS atena_service atena_idl spdlog::spdlog GLOBS dds/*.cc)
target_compile_definitions(atena_dds PRIVATE ATENA_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
# What the process mains share: signal handling, logging, the common flags.
atena_add_lib(atena_app DEPS atena_dds atena_ckpt atena_world CLI11::CLI11 spdlog::spdlog GLOBS app/*.cc)
# The labeling model (queue, outbox, journal) and the scripted oracle that shares it; no ncurses.
atena_add_lib(atena_console DEPS atena_service atena_proto GLOBS console/*.cc)
# The console's ncurses front end.
set(CURSES_NEED_WIDE TRUE)
find_package(Curses REQUIRED)
atena_add_lib(atena_console_ui DEPS atena_console ${CURSES_LIBRARIES} GLOBS console_ui/*.cc)
target_include_directories(atena_console_ui PRIVATE ${CURSES_INCLUDE_DIRS})
