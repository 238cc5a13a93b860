# probeforge_bake_benchmarks: what `probeforge bench` measures with, built only with
# PROBEFORGE_BUILD_BENCHMARKS (never in the sanitizer or TSan builds, never installed).
add_library(probeforge_bake_benchmarks STATIC
  src/accuracy_benchmark.cpp
  src/capture_benchmark.cpp
  src/tessellation_benchmark.cpp)
target_include_directories(probeforge_bake_benchmarks PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(probeforge_bake_benchmarks
  PUBLIC probeforge::bake
  PRIVATE probeforge_warnings embree OpenMeshCore OpenMeshTools ${OPENSUBDIV_CPU_LIBRARY} TBB::tbb)
target_include_directories(probeforge_bake_benchmarks SYSTEM PRIVATE ${OPENSUBDIV_INCLUDE_DIR})
