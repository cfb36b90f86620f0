# The agent process: its role over the channel seam and its main. Depends on common/ only.
atena_add_lib(atena_agent ROOT agent DEPS atena_service atena_nav atena_config spdlog::spdlog GLOBS *.cc)
atena_add_mains(${CMAKE_CURRENT_SOURCE_DIR} atena_agent atena_app)
