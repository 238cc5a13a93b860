// What bake, plan and merge share: the INPUT argument (a scene or a settings file) read
// into settings, and the optional --report file.
#pragma once

#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "cli_output.h"
#include "probeforge/bake/bake.h"
#include "probeforge/bake/settings.h"

namespace probeforge::cli {

// The INPUT positional (a scene or a settings file) and --quality, as bake, plan, merge and
// farm take them.
void add_input_options(CLI::App& cmd, std::string& input, std::string& quality,
                       const char* quality_help = "Quality preset, overriding the settings");

// A glTF (or other mesh) scene with the default settings, or a settings JSON; `quality`,
// when not empty, overrides the preset. Prints the settings' warnings and adds them to
// `warnings`. Throws bake::Error.
bake::BakeSettings load_bake_input(const std::string& input, const std::string& quality,
                                   const GlobalOptions& global, std::vector<std::string>& warnings);

// The report's "warnings" become the settings' and the bake's, the bake's are printed, and
// the report goes to `report_path` (atomically) when that is not empty. Throws bake::Error.
void finish_report(bake::BakeResult& result, const std::vector<std::string>& settings_warnings,
                   const GlobalOptions& global, const std::string& report_path);

}  // namespace probeforge::cli
