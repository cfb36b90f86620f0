# The learner process: its role over the channel seam, the validation of what it receives, its
# typed state file, and its main. Depends on common/ only.
add_library(atena_learner_proto STATIC ${CMAKE_CURRENT_SOURCE_DIR}/proto/learner_state.proto)
target_link_libraries(atena_learner_proto PUBLIC protobuf::libprotobuf)
target_include_directories(atena_learner_proto PUBLIC ${PROJECT_BINARY_DIR}/gen)
protobuf_generate(TARGET atena_learner_proto LANGUAGE cpp IMPORT_DIRS ${PROJECT_SOURCE_DIR}
  PROTOC_OUT_DIR ${PROJECT_BINARY_DIR}/gen)
atena_add_lib(atena_learner ROOT learner
  DEPS atena_service atena_ckpt atena_nav atena_config atena_learner_proto spdlog::spdlog GLOBS *.cc)
atena_add_mains(${CMAKE_CURRENT_SOURCE_DIR} atena_learner atena_app)
