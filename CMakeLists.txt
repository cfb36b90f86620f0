cmake_minimum_required(VERSION 3.20)
project(atena VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

# Every binary lands in build/bin (the sanitizer preset overrides this so it never clobbers Release).
set(ATENA_BIN_DIR "${CMAKE_SOURCE_DIR}/build/bin" CACHE PATH "Where executables are written")
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${ATENA_BIN_DIR})

option(ATENA_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(ATENA_BUILD_TESTS "Build the GoogleTest suites" ON)
option(ATENA_BUILD_BENCHMARKS "Build the Google Benchmark programs" ON)
option(ATENA_NATIVE "Optimise for the building machine's CPU (-march=native)" ON)
if(ATENA_NATIVE)
  add_compile_options(-march=native)
endif()

if(ATENA_SANITIZE)
  # ASan instrumentation makes GCC 12 flag Eigen's AVX-512 kernels with -Wuninitialized (false
  # positives inside the intrinsics headers); keep the warning visible but not fatal there.
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined
    -Wno-error=uninitialized)
  add_link_options(-fsanitize=address,undefined)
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
find_program(FASTDDSGEN fastddsgen REQUIRED)

add_subdirectory(idl)
add_subdirectory(common)
add_subdirectory(tools)

if(ATENA_BUILD_TESTS)
  find_package(GTest REQUIRED)
  enable_testing()
  add_subdirectory(tests)
endif()
if(ATENA_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
  add_subdirectory(bench)
endif()
