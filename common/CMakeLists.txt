# What the three processes and the offline tools share. Nothing here includes agent/, learner/ or
# oracle_console/ (their include roots are not visible to these targets).
# Status, hashes, checks and files: what every other library builds on.
atena_add_lib(atena_core ROOT common DEPS nlohmann_json::nlohmann_json GLOBS core/*.cc)
atena_add_lib(atena_data ROOT common
  DEPS atena_core Eigen3::Eigen nlohmann_json::nlohmann_json Threads::Threads
  GLOBS graph/*.cc data/*.cc metrics/*.cc baselines/*.cc)
# hdf5.h is the feature reader's own business: private include path, public link.
target_include_directories(atena_data SYSTEM PRIVATE ${ATENA_HDF5_INCLUDE_DIR})
target_link_libraries(atena_data PUBLIC ${ATENA_HDF5_LIBRARY})
atena_add_lib(atena_world ROOT common DEPS atena_data GLOBS world/*.cc)
# Numerics: Eigen only — no DDS, no I/O, no logging (atena_core for Status and ATENA_CHECK).
atena_add_lib(atena_model ROOT common DEPS atena_core Eigen3::Eigen GLOBS model/*.cc model/layers/*.cc)
# Test-time adaptation methods (ATENA, TENT, FSTTA): numerics only, like the model.
atena_add_lib(atena_adapt ROOT common DEPS atena_model GLOBS adapt/*.cc)
# The house memory: what agents observed per building, its bounded merge and the policy's memory
# features. No I/O, no DDS (atena_world for the phrasing table instructions are matched with).
atena_add_lib(atena_memory ROOT common DEPS atena_core atena_world Eigen3::Eigen GLOBS memory/*.cc)
# Environment side of the policy: observations, rollouts, training loops, the role cores
# (AgentCore, LearnerCore) and the in-process experiment.
atena_add_lib(atena_nav ROOT common DEPS atena_adapt atena_model atena_data atena_memory atena_service
  GLOBS nav/*.cc)

# Protobuf formats (checkpoints, configuration, learner state). Generated code builds without our
# warning flags, as <build>/gen/proto/*.pb.h: code includes "proto/x.pb.h".
file(GLOB ATENA_PROTOS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/proto/*.proto)
add_library(atena_proto STATIC ${ATENA_PROTOS})
target_link_libraries(atena_proto PUBLIC protobuf::libprotobuf)
file(MAKE_DIRECTORY ${PROJECT_BINARY_DIR}/gen)
target_include_directories(atena_proto PUBLIC ${PROJECT_BINARY_DIR}/gen)
# config.proto extends google/protobuf/descriptor.proto (its range options): protoc needs the
# protobuf headers' directory on its import path.
protobuf_generate(TARGET atena_proto LANGUAGE cpp IMPORT_DIRS ${PROJECT_SOURCE_DIR} ${Protobuf_INCLUDE_DIRS}
  PROTOC_OUT_DIR ${PROJECT_BINARY_DIR}/gen)
atena_add_lib(atena_ckpt ROOT common DEPS atena_model atena_adapt atena_proto atena_data GLOBS checkpoint/*.cc)

# The deployment configuration: the text-proto file, its range validator, the flags over it, the
# state directory and the conversion into the shared option structs.
atena_add_lib(atena_config ROOT common DEPS atena_proto atena_nav CLI11::CLI11 GLOBS config/*.cc)
target_compile_definitions(atena_config PRIVATE ATENA_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# The channel seam (Writer/Reader, messages, in-process implementation); no DDS here, and not
# the adaptation engine either: the role cores (atena_nav) build on these messages, not the reverse.
atena_add_lib(atena_service ROOT common DEPS atena_model atena_data atena_proto spdlog::spdlog GLOBS service/*.cc)
# Fast DDS implementation of the channel seam, and the participant it runs on.
# (atena_memory: a HouseMemory sample is validated with the memory codec as it is converted.)
atena_add_lib(atena_dds ROOT common DEPS atena_service atena_memory atena_idl spdlog::spdlog GLOBS dds/*.cc)
target_compile_definitions(atena_dds PRIVATE ATENA_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
# What the process mains share: signal handling, logging, the command line and exit codes.
atena_add_lib(atena_app ROOT common DEPS atena_config atena_dds atena_ckpt atena_world CLI11::CLI11 spdlog::spdlog
  GLOBS app/*.cc)

# The offline tools: atena-world, atena-eval, atena-predict, atena-pretrain, atena-bench.
atena_add_mains(${CMAKE_CURRENT_SOURCE_DIR}/tools atena_app atena_ckpt atena_nav atena_world atena_data
  CLI11::CLI11)
# atena-bench's chart writer (--plots) is its own file beside the main.
target_sources(atena-bench PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/tools/bench_plots.cc)
