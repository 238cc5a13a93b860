# The test suite: one GoogleTest program per library, mirroring its headers, plus CLI tests
# of the real binary, the layering check and the installed-package consumer.
include(GoogleTest)

function(probeforge_test name)
  add_executable(${name} ${ARGN})
  target_link_libraries(${name} PRIVATE GTest::gtest GTest::gtest_main probeforge_warnings)
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300)
  # Test files compiled in batches of four (each pays for GoogleTest's templates and the
  # libraries' headers); test helpers stay in unnamed namespaces with distinct names.
  set_target_properties(${name} PROPERTIES UNITY_BUILD ON UNITY_BUILD_BATCH_SIZE 4)
  if(PROBEFORGE_PCH)
    target_precompile_headers(${name} PRIVATE <gtest/gtest.h> <string> <vector>)
  endif()
endfunction()

probeforge_test(formats_tests
  formats/chunk_test.cpp
  formats/crc32_test.cpp
  formats/file_io_test.cpp
  formats/frozen_v1_test.cpp
  formats/half_test.cpp
  formats/manifest_test.cpp
  formats/octahedral_test.cpp
  formats/subd_vertex_test.cpp
  formats/validate_test.cpp)
target_link_libraries(formats_tests PRIVATE probeforge::formats)
target_compile_definitions(formats_tests PRIVATE PROBEFORGE_TEST_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/formats/data")

probeforge_test(runtime_tests
  runtime/area_and_box_lights_test.cpp
  runtime/baked_folder_test.cpp
  runtime/baked_light_factors_test.cpp
  runtime/cone_visibility_test.cpp
  runtime/depth_map_shadow_test.cpp
  runtime/environment_sky_test.cpp
  runtime/irradiance_map_test.cpp
  runtime/irradiance_sampler_test.cpp
  runtime/probe_relighter_test.cpp
  runtime/probe_slots_test.cpp
  runtime/probe_world_test.cpp
  runtime/sound_occlusion_test.cpp
  runtime/spherical_harmonics_test.cpp
  runtime/tessellation_chunks_test.cpp
  runtime/tessellation_grid_test.cpp
  runtime/tessellation_morph_test.cpp
  runtime/tessellation_split_test.cpp
  runtime/tessellation_watertight_test.cpp
  runtime/tessellator_test.cpp)
# The runtime itself links formats only; its tests bake real scenes to sample.
target_link_libraries(runtime_tests PRIVATE probeforge::runtime probeforge::bake Threads::Threads)

probeforge_test(bake_tests
  bake/bake_test.cpp
  bake/bounce_gather_test.cpp
  bake/chunk_grid_test.cpp
  bake/chunk_jobs_test.cpp
  bake/gltf_import_test.cpp
  bake/light_factors_test.cpp
  bake/mesh_import_test.cpp
  bake/octree_test.cpp
  bake/probe_bake_test.cpp
  bake/probe_lighting_test.cpp
  bake/reference_irradiance_test.cpp
  bake/settings_test.cpp
  bake/sliver_fix_test.cpp
  bake/sliver_metrics_test.cpp
  bake/slurm_farm_test.cpp
  bake/tessellation_base_mesh_test.cpp)
target_link_libraries(bake_tests PRIVATE probeforge::bake probeforge::formats TBB::tbb OpenEXR::OpenEXR)

probeforge_test(cli_tests tools/cli_test.cpp)
target_link_libraries(cli_tests PRIVATE probeforge::bake probeforge::runtime nlohmann_json::nlohmann_json OpenEXR::OpenEXR)
target_compile_definitions(cli_tests PRIVATE PROBEFORGE_EXE="$<TARGET_FILE:probeforge>"
                           PROBEFORGE_EXAMPLES_DIR="${PROJECT_SOURCE_DIR}/examples")
add_dependencies(cli_tests probeforge)
if(PROBEFORGE_PCH)
  target_precompile_headers(bake_tests PRIVATE <nlohmann/json.hpp>)
  target_precompile_headers(cli_tests PRIVATE <nlohmann/json.hpp>)
endif()

# The C interface, compiled as C99 against a bake of the example scene.
add_executable(c_api_test runtime/c_api_test.c)
set_target_properties(c_api_test PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON C_EXTENSIONS OFF LINKER_LANGUAGE CXX)
target_compile_options(c_api_test PRIVATE -Wall -Wextra -pedantic)
target_link_libraries(c_api_test PRIVATE probeforge::runtime m)
add_test(NAME c_api_bake_example COMMAND probeforge bake -q ${PROJECT_SOURCE_DIR}/examples/room.json
         -o ${CMAKE_CURRENT_BINARY_DIR}/c_api_bake)
set_tests_properties(c_api_bake_example PROPERTIES FIXTURES_SETUP c_api_baked)
add_test(NAME c_api COMMAND c_api_test ${CMAKE_CURRENT_BINARY_DIR}/c_api_bake)
set_tests_properties(c_api PROPERTIES FIXTURES_REQUIRED c_api_baked PASS_REGULAR_EXPRESSION "c api: ok")

# The farm on a real single-node Slurm (tests/farm/): run.sh test installs Debian's slurmctld,
# slurmd, slurm-client and munge; without them, or without root, the script exits 77 and the
# test shows as skipped, never as passed.
add_test(NAME slurm_farm COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/farm/slurm_farm_test.sh $<TARGET_FILE:probeforge>
         ${PROJECT_SOURCE_DIR}/examples ${CMAKE_CURRENT_BINARY_DIR}/slurm_farm)
set_tests_properties(slurm_farm PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 300)

# The layer rule holds for the tree (the same script also runs at configure time)...
add_test(NAME layering COMMAND ${CMAKE_COMMAND} -DPROBEFORGE_ROOT=${PROJECT_SOURCE_DIR}
         -P ${PROJECT_SOURCE_DIR}/cmake/check_layering.cmake)
# ...and the check does catch a violation: a tree whose libruntime includes Embree fails.
add_test(NAME layering_catches_violation COMMAND ${CMAKE_COMMAND}
         -DSCRIPT=${PROJECT_SOURCE_DIR}/cmake/check_layering.cmake -DWORK=${CMAKE_CURRENT_BINARY_DIR}/layering_bad
         -P ${CMAKE_CURRENT_SOURCE_DIR}/layering_violation.cmake)

# The example scene in the repo is what its generator writes today.
add_test(NAME example_scene_is_current COMMAND ${CMAKE_COMMAND}
         -DGENERATOR=$<TARGET_FILE:make_example_scene> -DCOMMITTED=${PROJECT_SOURCE_DIR}/examples/room.glb
         -DOUT=${CMAKE_CURRENT_BINARY_DIR}/room_regenerated.glb -P ${CMAKE_CURRENT_SOURCE_DIR}/compare_generated.cmake)

# Install into a scratch prefix, build examples/01_stream_and_sample against it as an
# outside project would (find_package(probeforge)), bake the example scene and run it.
set(prefix ${CMAKE_CURRENT_BINARY_DIR}/install_prefix)
add_test(NAME install_package COMMAND ${CMAKE_COMMAND} --install ${PROJECT_BINARY_DIR} --prefix ${prefix})
set_tests_properties(install_package PROPERTIES FIXTURES_SETUP installed)
add_test(NAME consumer_configure COMMAND ${CMAKE_COMMAND} -S ${PROJECT_SOURCE_DIR}/examples/01_stream_and_sample
         -B ${CMAKE_CURRENT_BINARY_DIR}/consumer -G ${CMAKE_GENERATOR} -DCMAKE_PREFIX_PATH=${prefix}
         -DCMAKE_BUILD_TYPE=Release)
set_tests_properties(consumer_configure PROPERTIES FIXTURES_REQUIRED installed FIXTURES_SETUP consumer_configured)
add_test(NAME consumer_build COMMAND ${CMAKE_COMMAND} --build ${CMAKE_CURRENT_BINARY_DIR}/consumer -j 2)
set_tests_properties(consumer_build PROPERTIES FIXTURES_REQUIRED consumer_configured FIXTURES_SETUP consumer_built)
add_test(NAME consumer_bake_example COMMAND ${prefix}/bin/probeforge bake -q ${PROJECT_SOURCE_DIR}/examples/room.json
         -o ${CMAKE_CURRENT_BINARY_DIR}/consumer_bake)
set_tests_properties(consumer_bake_example PROPERTIES FIXTURES_REQUIRED installed FIXTURES_SETUP consumer_baked)
add_test(NAME consumer_run COMMAND ${CMAKE_CURRENT_BINARY_DIR}/consumer/stream_and_sample
         ${CMAKE_CURRENT_BINARY_DIR}/consumer_bake)
set_tests_properties(consumer_run PROPERTIES FIXTURES_REQUIRED "consumer_built;consumer_baked"
                     PASS_REGULAR_EXPRESSION "loaded 2 of 2 chunks")
add_test(NAME consumer_engine_loop COMMAND ${CMAKE_CURRENT_BINARY_DIR}/consumer/engine_loop
         ${CMAKE_CURRENT_BINARY_DIR}/consumer_bake ${CMAKE_CURRENT_BINARY_DIR}/engine_loop_slice.png)
set_tests_properties(consumer_engine_loop PROPERTIES FIXTURES_REQUIRED "consumer_built;consumer_baked"
                     PASS_REGULAR_EXPRESSION "engine loop: ok")
