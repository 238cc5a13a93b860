# The probeforge command line: argument parsing and reporting only; the work is in the
# libraries.
add_executable(probeforge
  probeforge/main.cpp
  probeforge/bake_command.cpp
  probeforge/bake_input.cpp
  probeforge/merge_command.cpp
  probeforge/plan_command.cpp
  probeforge/cli_output.cpp
  probeforge/farm_command.cpp
  probeforge/inspect_command.cpp
  probeforge/sample_command.cpp
  probeforge/slivers_command.cpp
  probeforge/tessellate_command.cpp
  probeforge/validate_command.cpp)
target_link_libraries(probeforge PRIVATE probeforge::bake probeforge::runtime probeforge::formats
  CLI11::CLI11 nlohmann_json::nlohmann_json TBB::tbb probeforge_warnings)
# Commands compiled in batches of four: CLI11 and nlohmann-json templates dominate each file's
# compile time, and the CI builds this target twice on two cores.
set_target_properties(probeforge PROPERTIES UNITY_BUILD ON UNITY_BUILD_BATCH_SIZE 4)
if(PROBEFORGE_PCH)
  target_precompile_headers(probeforge PRIVATE <CLI/CLI.hpp> <nlohmann/json.hpp> <filesystem>
                            <iostream> <string> <vector>)
endif()
# bench runs on libbake/benchmarks and (--suite sampler) Google Benchmark; a build without
# them (the sanitizer builds) has a bench command that says so.
if(PROBEFORGE_BUILD_BENCHMARKS)
  target_sources(probeforge PRIVATE probeforge/bench_command.cpp probeforge/sampler_bench.cpp)
  target_link_libraries(probeforge PRIVATE probeforge_bake_benchmarks benchmark::benchmark)
  target_compile_definitions(probeforge PRIVATE PROBEFORGE_HAVE_BENCHMARK)
else()
  target_sources(probeforge PRIVATE probeforge/bench_unavailable.cpp)
endif()
