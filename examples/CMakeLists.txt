# The example scene's generator. The consumer in 01_stream_and_sample/ is a separate,
# out-of-tree project built against the installed package (see tests/CMakeLists.txt).
add_executable(make_example_scene make_example_scene.cpp)
target_link_libraries(make_example_scene PRIVATE probeforge::bake probeforge_warnings)
