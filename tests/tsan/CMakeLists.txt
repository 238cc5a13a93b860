# ThreadSanitizer targets (configure with -DPROBEFORGE_TSAN=ON -DPROBEFORGE_TSAN_BAKED=DIR).
# Any report fails the test.
#  - runtime_threads_tsan: the runtime's threading model, on a folder baked beforehand.
#  - bake_threads_tsan: the bake of examples/room.json on two threads against one.
if(NOT PROBEFORGE_TSAN_BAKED)
  message(FATAL_ERROR "PROBEFORGE_TSAN needs PROBEFORGE_TSAN_BAKED: a folder baked from examples/room.json")
endif()
set(probeforge_tsan_options "TSAN_OPTIONS=halt_on_error=1:exitcode=66:second_deadlock_stack=1")

add_executable(runtime_threads_tsan runtime_threads_test.cpp)
target_link_libraries(runtime_threads_tsan PRIVATE probeforge::runtime GTest::gtest probeforge_warnings)
add_test(NAME runtime_threads_tsan COMMAND runtime_threads_tsan ${PROBEFORGE_TSAN_BAKED})

add_executable(bake_threads_tsan bake_threads_test.cpp)
target_include_directories(bake_threads_tsan PRIVATE ${PROJECT_SOURCE_DIR}/tests)
target_link_libraries(bake_threads_tsan PRIVATE probeforge::bake TBB::tbb GTest::gtest probeforge_warnings)
add_test(NAME bake_threads_tsan COMMAND bake_threads_tsan ${PROJECT_SOURCE_DIR}/examples/room.json)

set_tests_properties(runtime_threads_tsan bake_threads_tsan PROPERTIES TIMEOUT 600
                     ENVIRONMENT "${probeforge_tsan_options}")
