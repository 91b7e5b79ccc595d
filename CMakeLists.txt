cmake_minimum_required(VERSION 3.20)
project(aislib VERSION 0.1.0 LANGUAGES CXX)

option(AISLIB_BUILD_TESTS "Build the Catch2 test suite" ON)
option(AISLIB_BUILD_PYTHON "Build the pybind11 module" OFF)
option(AISLIB_BUILD_APPS "Build the ais command-line tool" ON)
option(AISLIB_BUILD_BENCH "Build the benchmarks in bench/" OFF)
option(AISLIB_SANITIZE "Build with AddressSanitizer and UBSan" OFF)
option(AISLIB_BUILD_FUZZ "Build only the libFuzzer targets (clang; see tests/fuzz, scripts/fuzz.sh)" OFF)
# <torch/torch.h> costs ~17 s per translation unit; a precompiled header makes the full rebuild
# that a sanitizer configuration needs affordable in CI (scripts/build.sh asan turns it on).
option(AISLIB_PCH "Precompile <torch/torch.h> for the library and the tool (not the tests)" OFF)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_CXX_COMPILER_LAUNCHER "${CCACHE_PROGRAM}")
endif()

find_package(Torch REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(spdlog REQUIRED)
find_package(fmt REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(Threads REQUIRED)
# at::parallel_for is a header template around `#pragma omp parallel`: without -fopenmp in our own
# translation units it silently runs on one thread. torch is built with OpenMP (libgomp).
find_package(OpenMP)

# Flags for our own targets only; never touch the global CMAKE_CXX_FLAGS.
add_library(aislib_warnings INTERFACE)
target_compile_options(aislib_warnings INTERFACE -Wall -Wextra -Wno-unused-parameter)
if(AISLIB_SANITIZE)
  target_compile_options(aislib_warnings INTERFACE -fsanitize=address,undefined -fno-omit-frame-pointer
                                                   -fno-sanitize-recover=undefined)
  target_link_options(aislib_warnings INTERFACE -fsanitize=address,undefined)
endif()

if(AISLIB_BUILD_FUZZ)
  add_subdirectory(tests/fuzz)
  return()
endif()
add_subdirectory(aislib)
if(AISLIB_BUILD_APPS)
  add_subdirectory(apps)
endif()
if(AISLIB_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(AISLIB_BUILD_PYTHON)
  add_subdirectory(bindings)
endif()
if(AISLIB_BUILD_BENCH)
  add_subdirectory(bench)
endif()
