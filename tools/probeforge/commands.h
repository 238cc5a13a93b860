// Each subcommand registers its options on the app and runs when selected.
#pragma once

#include <functional>

#include <CLI/CLI.hpp>

#include "cli_output.h"

namespace probeforge::cli {

// Returns the function that runs the subcommand once parsing has succeeded.
using Runner = std::function<int()>;

Runner add_bake_command(CLI::App& app, const GlobalOptions& global);
Runner add_plan_command(CLI::App& app, const GlobalOptions& global);
Runner add_merge_command(CLI::App& app, const GlobalOptions& global);
Runner add_farm_command(CLI::App& app, const GlobalOptions& global);
Runner add_validate_command(CLI::App& app, const GlobalOptions& global);
Runner add_inspect_command(CLI::App& app, const GlobalOptions& global);
Runner add_bench_command(CLI::App& app, const GlobalOptions& global);
Runner add_sample_command(CLI::App& app, const GlobalOptions& global);
Runner add_slivers_command(CLI::App& app, const GlobalOptions& global);
Runner add_tessellate_command(CLI::App& app, const GlobalOptions& global);

}  // namespace probeforge::cli
