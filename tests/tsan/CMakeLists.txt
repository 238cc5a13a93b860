# ThreadSanitizer target (configure with -DPROBEFORGE_TSAN=ON -DPROBEFORGE_TSAN_BAKED=DIR):
# the runtime's threading model under TSan, on a folder baked beforehand. Any report fails.
if(NOT PROBEFORGE_TSAN_BAKED)
  message(FATAL_ERROR "PROBEFORGE_TSAN needs PROBEFORGE_TSAN_BAKED: a folder baked from examples/room.json")
endif()
add_executable(runtime_threads_tsan runtime_threads_test.cpp)
target_link_libraries(runtime_threads_tsan PRIVATE probeforge::runtime GTest::gtest probeforge_warnings)
add_test(NAME runtime_threads_tsan COMMAND runtime_threads_tsan ${PROBEFORGE_TSAN_BAKED})
set_tests_properties(runtime_threads_tsan PROPERTIES TIMEOUT 600
                     ENVIRONMENT "TSAN_OPTIONS=halt_on_error=1:exitcode=66:second_deadlock_stack=1")
