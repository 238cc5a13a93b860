# An engine-style consumer of libruntime, built as an outside project against the
# installed package:
#   cmake -S examples/01_stream_and_sample -B build-example -DCMAKE_PREFIX_PATH=<prefix>
cmake_minimum_required(VERSION 3.25)
project(stream_and_sample LANGUAGES CXX)
find_package(probeforge 0.1 REQUIRED)
add_executable(stream_and_sample main.cpp)
target_link_libraries(stream_and_sample PRIVATE probeforge::runtime)
# Engines build without exceptions; libruntime's headers must allow it.
target_compile_options(stream_and_sample PRIVATE -fno-exceptions)
add_executable(engine_loop engine_loop.cpp)
target_link_libraries(engine_loop PRIVATE probeforge::runtime)
target_compile_options(engine_loop PRIVATE -fno-exceptions)
