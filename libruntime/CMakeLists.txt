# probeforge::runtime: what an engine links. Standard library and probeforge::formats only.
add_library(probeforge_runtime STATIC
  src/area_light_sh.cpp
  src/baked_folder.cpp
  src/c_api.cpp
  src/cone_visibility.cpp
  src/depth_map_shadow.cpp
  src/displaced_surface_query.cpp
  src/environment_sky.cpp
  src/irradiance_map.cpp
  src/irradiance_sampler.cpp
  src/irradiance_sampler_x86.cpp
  src/octahedral_projection.cpp
  src/probe_relight.cpp
  src/probe_relighter.cpp
  src/probe_slots.cpp
  src/probe_weights.cpp
  src/probe_world.cpp
  src/sound_occlusion.cpp
  src/spherical_harmonics.cpp
  src/tessellate_triangles.cpp
  src/tessellation_allocate.cpp
  src/tessellation_chunks.cpp
  src/tessellation_lod.cpp
  src/tessellation_morph.cpp
  src/tessellation_morph_x86.cpp
  src/tessellation_split.cpp)
add_library(probeforge::runtime ALIAS probeforge_runtime)
set_target_properties(probeforge_runtime PROPERTIES EXPORT_NAME runtime OUTPUT_NAME probeforge_runtime
  POSITION_INDEPENDENT_CODE ON)
target_include_directories(probeforge_runtime PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(probeforge_runtime PUBLIC probeforge::formats Threads::Threads PRIVATE $<BUILD_INTERFACE:probeforge_warnings>)
# No implicit fused multiply-adds: the sampler's AVX2 path (irradiance_sampler.cpp) must
# round as its scalar fallback does where they share arithmetic, and shared bake code must
# give the same bits on every architecture (aarch64 compilers fuse by default).
target_compile_options(probeforge_runtime PRIVATE -fno-exceptions -ffp-contract=off)
