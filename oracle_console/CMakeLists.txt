# The labeling process: the model a person or a script labels through (queue, outbox, journal),
# the scripted oracle, and the ncurses front end. Depends on common/ only; the front end is the
# only ncurses user.
add_library(atena_journal_proto STATIC ${CMAKE_CURRENT_SOURCE_DIR}/proto/journal.proto)
target_link_libraries(atena_journal_proto PUBLIC protobuf::libprotobuf)
target_include_directories(atena_journal_proto PUBLIC ${PROJECT_BINARY_DIR}/gen)
protobuf_generate(TARGET atena_journal_proto LANGUAGE cpp IMPORT_DIRS ${PROJECT_SOURCE_DIR}
  PROTOC_OUT_DIR ${PROJECT_BINARY_DIR}/gen)
atena_add_lib(atena_oracle_console ROOT oracle_console
  DEPS atena_service atena_nav atena_config atena_world atena_journal_proto spdlog::spdlog GLOBS *.cc)

set(CURSES_NEED_WIDE TRUE)
find_package(Curses REQUIRED)
atena_add_lib(atena_console_ui ROOT oracle_console DEPS atena_oracle_console GLOBS ui/*.cc)
target_link_libraries(atena_console_ui PRIVATE ${CURSES_LIBRARIES})
target_include_directories(atena_console_ui PRIVATE ${CURSES_INCLUDE_DIRS})

# Two mains with different needs: only the interactive console links the ncurses front end.
add_executable(atena-console ${CMAKE_CURRENT_SOURCE_DIR}/atena_console.cc)
target_link_libraries(atena-console PRIVATE atena_console_ui atena_oracle_console atena_app atena_warnings)
add_executable(atena-oracle ${CMAKE_CURRENT_SOURCE_DIR}/atena_oracle.cc)
target_link_libraries(atena-oracle PRIVATE atena_oracle_console atena_app atena_warnings)
