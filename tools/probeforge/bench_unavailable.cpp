// `bench` in a build without the benchmarks (PROBEFORGE_BUILD_BENCHMARKS off, as in the
// sanitizer builds): the command exists and says how to get it.
#include <iostream>
#include <memory>

#include "commands.h"

namespace probeforge::cli {

Runner add_bench_command(CLI::App& app, const GlobalOptions&) {
  CLI::App* cmd = app.add_subcommand("bench", "Measure speed (not in this build)");
  cmd->fallthrough(false);  // whatever follows is the benchmark options this build lacks
  cmd->allow_extras();
  return [] {
    std::cerr << "probeforge bench: this build has no benchmarks; configure with "
                 "-DPROBEFORGE_BUILD_BENCHMARKS=ON\n";
    return 2;
  };
}

}  // namespace probeforge::cli
