# probeforge::bake: the offline side. Heavy dependencies are PRIVATE, except nlohmann-json,
# which appears in the public headers (settings, reports, extras).
add_library(probeforge_bake STATIC
  src/bake.cpp
  src/bake_memory.cpp
  src/bake_pictures.cpp
  src/bake_plan.cpp
  src/bounce_gather.cpp
  src/chunk_assembly.cpp
  src/chunk_grid.cpp
  src/chunk_jobs.cpp
  src/environment_import.cpp
  src/gltf_builder.cpp
  src/gltf_export.cpp
  src/gltf_import.cpp
  src/kill_volumes.cpp
  src/mesh_import.cpp
  src/octree.cpp
  src/lamp_photons.cpp
  src/probe_capture.cpp
  src/probe_lattice.cpp
  src/probe_lighting.cpp
  src/probe_placement.cpp
  src/procedural_scenes.cpp
  src/reference_irradiance.cpp
  src/scene.cpp
  src/settings.cpp
  src/slurm_farm.cpp
  src/sliver_fix.cpp
  src/sliver_metrics.cpp
  src/tessellation_base_mesh.cpp
  src/tessellation_threads.cpp
  src/triangle_box_overlap.cpp)
add_library(probeforge::bake ALIAS probeforge_bake)
set_target_properties(probeforge_bake PROPERTIES EXPORT_NAME bake OUTPUT_NAME probeforge_bake
  POSITION_INDEPENDENT_CODE ON)
target_include_directories(probeforge_bake PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(probeforge_bake
  PUBLIC probeforge::formats probeforge::runtime nlohmann_json::nlohmann_json
  PRIVATE $<BUILD_INTERFACE:probeforge_warnings> embree TinyGLTF::TinyGLTF OpenMeshCore OpenMeshTools TBB::tbb
          OpenEXR::OpenEXR PNG::PNG Threads::Threads)
if(PROBEFORGE_PCH)
  target_precompile_headers(probeforge_bake PRIVATE <nlohmann/json.hpp> <filesystem> <string>
                            <vector>)
endif()

# The benchmarks' library code (accuracy against the path-traced reference, capture against
# Embree's bare loop, the tessellator against OpenMesh and OpenSubdiv) apart from the bake:
# the sanitizer and TSan builds skip it, and no consumer of the package links OpenSubdiv.
if(PROBEFORGE_BUILD_BENCHMARKS)
  add_subdirectory(benchmarks)
endif()
