# fragment-bench.cc: a diagnostic of Fast DDS alone (no project library), build/bin/fragment-bench;
# deploy/netdiag/fragment-bench.sh runs it between two network namespaces.
add_executable(fragment-bench fragment-bench.cc)
target_link_libraries(fragment-bench PRIVATE fastrtps fastcdr atena_warnings)
