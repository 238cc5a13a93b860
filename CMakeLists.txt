# probeforge: one build for the chunk format, the bake library, the runtime library,
# the command line tool, the tests and the benchmarks.
#
# Layer graph (checked below, and by the test `layering`):
#   tools -> libbake, libruntime -> formats -> C++ standard library
# libruntime and formats must never include a third-party header.
cmake_minimum_required(VERSION 3.25)
project(probeforge VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(PROBEFORGE_BUILD_TESTS "Build the GoogleTest suite" ON)
option(PROBEFORGE_BUILD_BENCHMARKS "Build the Google Benchmark programs" ON)
option(PROBEFORGE_SANITIZE "Build everything with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(PROBEFORGE_FUZZ "Build the libFuzzer targets in tests/fuzz (needs clang)" OFF)
# Precompiled headers for the third-party headers that dominate compile time (CLI11,
# nlohmann-json, GoogleTest): the CI builds the tree three times on two cores. Measured on
# fresh clones: the clang ASan build 297 s with, 391 s without; the TSan build 59 s / 100 s;
# the g++ Release build about the same either way (291 s / 293 s).
option(PROBEFORGE_PCH "Precompile the heavy third-party headers" ON)
# ThreadSanitizer: the runtime's threading tests, run on a folder baked beforehand
# (PROBEFORGE_TSAN_BAKED), and the bake on two threads. TBB is not built with TSan, so in this
# build libbake's parallel loops run on std::threads (libbake/src/parallel_for.h).
option(PROBEFORGE_TSAN "Build libruntime, libbake and their threading tests with ThreadSanitizer" OFF)
set(PROBEFORGE_TSAN_BAKED "" CACHE PATH "PROBEFORGE_TSAN: a folder baked from examples/room.json")

include(GNUInstallDirs)
include(cmake/Sanitizers.cmake)
include(cmake/Layering.cmake)
probeforge_check_layering()

# Warnings for our own code only.
add_library(probeforge_warnings INTERFACE)
target_compile_options(probeforge_warnings INTERFACE -Wall -Wextra -Wpedantic
  $<$<CXX_COMPILER_ID:GNU>:-Wshadow=local>)

if(PROBEFORGE_TSAN)
  set(PROBEFORGE_BUILD_BENCHMARKS OFF)
  include(cmake/Dependencies.cmake)
  add_compile_options(-fsanitize=thread -fno-omit-frame-pointer -g1)
  add_link_options(-fsanitize=thread)
  add_subdirectory(formats)
  add_subdirectory(libruntime)
  add_subdirectory(libbake)
  target_compile_definitions(probeforge_bake PRIVATE PROBEFORGE_BAKE_STD_THREADS=1)
  enable_testing()
  add_subdirectory(tests/tsan)
  return()
endif()
include(cmake/Dependencies.cmake)

add_subdirectory(formats)
add_subdirectory(libruntime)
add_subdirectory(libbake)
add_subdirectory(tools)
add_subdirectory(examples)

if(PROBEFORGE_BUILD_TESTS OR PROBEFORGE_FUZZ)
  enable_testing()
  add_subdirectory(tests/fuzz)
endif()
if(PROBEFORGE_BUILD_TESTS)
  add_subdirectory(tests)
endif()

include(cmake/Install.cmake)
