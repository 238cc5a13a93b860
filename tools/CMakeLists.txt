# The probeforge command line: argument parsing and reporting only; the work is in the
# libraries.
add_executable(probeforge
  probeforge/main.cpp
  probeforge/bake_command.cpp
  probeforge/bench_command.cpp
  probeforge/cli_output.cpp
  probeforge/inspect_command.cpp
  probeforge/sample_command.cpp
  probeforge/validate_command.cpp)
target_link_libraries(probeforge PRIVATE probeforge::bake probeforge::runtime probeforge::formats
  CLI11::CLI11 nlohmann_json::nlohmann_json TBB::tbb probeforge_warnings)
