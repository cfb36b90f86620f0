cmake_minimum_required(VERSION 3.20)
project(atena VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

# Every binary lands in build/bin (the sanitizer presets override this so they never clobber Release).
set(ATENA_BIN_DIR "${CMAKE_SOURCE_DIR}/build/bin" CACHE PATH "Where executables are written")
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${ATENA_BIN_DIR})

option(ATENA_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(ATENA_TSAN "Build with ThreadSanitizer" OFF)
option(ATENA_BUILD_TESTS "Build the GoogleTest suites" ON)
option(ATENA_BUILD_BENCHMARKS "Build the Google Benchmark programs" ON)
# libFuzzer harnesses (tests/fuzz; clang only): the project's code gets coverage, ASan and UBSan.
option(ATENA_FUZZ "Build the libFuzzer harnesses of tests/fuzz (needs clang)" OFF)
option(ATENA_NATIVE "Optimise for the building machine's CPU (-march=native)" ON)
if(ATENA_NATIVE)
  add_compile_options(-march=native)
endif()
if(ATENA_SANITIZE AND ATENA_TSAN)
  message(FATAL_ERROR "ATENA_SANITIZE (ASan) and ATENA_TSAN cannot be combined")
endif()

if(ATENA_SANITIZE)
  # ASan instrumentation makes GCC 12 flag Eigen's AVX-512 kernels with -Wuninitialized (false
  # positives inside the intrinsics headers); keep the warning visible but not fatal there.
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined
    -Wno-error=uninitialized)
  add_link_options(-fsanitize=address,undefined)
endif()
if(ATENA_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "ATENA_FUZZ needs clang (libFuzzer): configure with the fuzz preset")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer
    -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()
if(ATENA_TSAN)
  # Same GCC 12 false positive under instrumentation as with ASan (see above).
  add_compile_options(-fsanitize=thread -fno-omit-frame-pointer -Wno-error=uninitialized)
  add_link_options(-fsanitize=thread)
endif()

# Warnings apply to project code only (not to generated protobuf/IDL sources).
add_library(atena_warnings INTERFACE)
# -Wrestrict is off: GCC 12 reports false positives inside libstdc++'s std::string at -O2/-O3
# (GCC bug 105651), which -Werror would turn into build failures in correct code.
# -Wmaybe-uninitialized likewise fires inside GCC's AVX-512 intrinsics when Eigen kernels inline.
target_compile_options(atena_warnings INTERFACE -Wall -Wextra -Werror -Wno-restrict -Wno-maybe-uninitialized)

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(nlohmann_json REQUIRED)
find_package(CLI11 REQUIRED)
find_package(Threads REQUIRED)
find_package(Protobuf REQUIRED)
# Fast DDS 2.9 (Debian: libfastrtps-dev, libfastcdr-dev, fastddsgen); spdlog for process logs.
find_package(fastcdr REQUIRED)
find_package(fastrtps 2.9 REQUIRED)
find_package(spdlog REQUIRED)
# Per-view image features in HDF5 (libhdf5-dev): the C library only, found directly because
# FindHDF5 try-compiles C and this project enables only CXX. Debian puts the serial build under
# hdf5/serial/.
find_path(ATENA_HDF5_INCLUDE_DIR hdf5.h PATH_SUFFIXES hdf5/serial REQUIRED)
find_library(ATENA_HDF5_LIBRARY NAMES hdf5_serial hdf5 PATH_SUFFIXES hdf5/serial REQUIRED)
find_program(FASTDDSGEN fastddsgen REQUIRED)

# The dependency rules are the compiler's, not a convention: each top-level folder is reachable
# only through its own include root, <build>/include_roots/<folder>/<folder> -> the sources. A
# target sees the roots of what it links, so `#include "learner/..."` in agent/ (or a role's
# header in common/) fails to compile instead of silently coupling two processes.
set(ATENA_INCLUDE_ROOTS ${PROJECT_BINARY_DIR}/include_roots)
foreach(folder common agent learner oracle_console tests)
  file(MAKE_DIRECTORY ${ATENA_INCLUDE_ROOTS}/${folder})
  if(NOT EXISTS ${ATENA_INCLUDE_ROOTS}/${folder}/${folder})
    file(CREATE_LINK ${PROJECT_SOURCE_DIR}/${folder} ${ATENA_INCLUDE_ROOTS}/${folder}/${folder} SYMBOLIC)
  endif()
endforeach()

# atena_add_lib(name ROOT folder DEPS deps... GLOBS globs...): a static library of the globbed
# sources but the mains (an interface one while a folder is header-only), exposing only `folder`'s
# include root.
# Adding a file needs no CMake edit.
function(atena_add_lib name)
  cmake_parse_arguments(A "" "ROOT" "DEPS;GLOBS" ${ARGN})
  file(GLOB srcs CONFIGURE_DEPENDS ${A_GLOBS})
  list(FILTER srcs EXCLUDE REGEX "/atena_[a-z_]+\\.cc$")  # process mains are not library code
  if(srcs)
    add_library(${name} STATIC ${srcs})
    target_include_directories(${name} PUBLIC ${ATENA_INCLUDE_ROOTS}/${A_ROOT})
    target_link_libraries(${name} PUBLIC ${A_DEPS} PRIVATE atena_warnings)
  else()
    add_library(${name} INTERFACE)
    target_include_directories(${name} INTERFACE ${ATENA_INCLUDE_ROOTS}/${A_ROOT})
    target_link_libraries(${name} INTERFACE ${A_DEPS})
  endif()
endfunction()

# atena_add_mains(dir libs...): every <dir>/atena_<name>.cc is a thin main, build/bin/atena-<name>.
function(atena_add_mains dir)
  file(GLOB mains CONFIGURE_DEPENDS ${dir}/atena_*.cc)
  foreach(src ${mains})
    get_filename_component(stem ${src} NAME_WE)
    string(REPLACE "_" "-" exe ${stem})
    add_executable(${exe} ${src})
    target_link_libraries(${exe} PRIVATE ${ARGN} atena_warnings)
  endforeach()
endfunction()

add_subdirectory(idl)
add_subdirectory(common)
add_subdirectory(agent)
add_subdirectory(learner)
add_subdirectory(oracle_console)
add_subdirectory(deploy/netdiag)  # fragment-bench, a Fast DDS diagnostic

if(ATENA_BUILD_TESTS)
  find_package(GTest REQUIRED)
  enable_testing()
  add_subdirectory(tests)
endif()
# The fuzz harnesses: libFuzzer binaries with ATENA_FUZZ, else a ctest replaying their corpora.
if(ATENA_FUZZ OR ATENA_BUILD_TESTS)
  add_subdirectory(tests/fuzz)
endif()
if(ATENA_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
  add_subdirectory(tests/bench)
endif()
