#include <filesystem>
#include <iostream>

#include "commands.h"
#include "probeforge/formats/validate.h"

namespace probeforge::cli {
namespace {

nlohmann::json problem_json(const formats::Problem& p) {
  return {{"file", p.file},
          {"section", p.section},
          {"element", p.element},
          {"code", formats::error_code_name(p.code)},
          {"message", p.message}};
}

std::string problem_text(const formats::Problem& p) {
  std::string s = p.file;
  if (!p.section.empty()) s += ": " + p.section;
  if (!p.element.empty()) s += ": " + p.element;
  return s + ": " + p.message;
}

}  // namespace

Runner add_validate_command(CLI::App& app, const GlobalOptions& global) {
  auto path = std::make_shared<std::string>();
  CLI::App* cmd = app.add_subcommand("validate", "Check baked chunk files (the CI gate for baked data)");
  cmd->footer(
      "Check a chunk file, or a baked folder with its manifest: structure, section checksums,\n"
      "every count and index, no NaN or Inf, cell/LUT/probe invariants, and that each chunk\n"
      "matches its manifest entry. Prints every problem; exits 1 if there is any.");
  cmd->add_option("PATH", *path, "A .pfc chunk file, or a folder with manifest.pfm")->required();
  return [path, &global]() {
    formats::ValidationReport report;
    std::error_code ec;
    if (std::filesystem::is_directory(*path, ec)) formats::validate_folder(*path, report);
    else formats::validate_chunk_file(*path, report);
    if (global.json) {
      nlohmann::json j = {{"ok", report.ok()},
                          {"path", *path},
                          {"chunks_checked", report.chunks_checked},
                          {"cells_checked", report.cells_checked},
                          {"probes_checked", report.probes_checked},
                          {"problems", nlohmann::json::array()},
                          {"warnings", nlohmann::json::array()}};
      for (const auto& p : report.problems) j["problems"].push_back(problem_json(p));
      for (const auto& w : report.warnings) j["warnings"].push_back(problem_json(w));
      print_json(j);
    } else {
      for (const auto& p : report.problems) std::cout << "problem: " << problem_text(p) << "\n";
      for (const auto& w : report.warnings) print_warning(global, problem_text(w));
      if (!global.quiet)
        std::cout << (report.ok() ? "ok: " : "FAILED: ") << *path << ": " << report.chunks_checked << " chunks, "
                  << report.cells_checked << " cells, " << report.probes_checked << " probes checked, "
                  << report.problems.size() << " problems\n";
    }
    return report.ok() ? kExitOk : kExitFailed;
  };
}

}  // namespace probeforge::cli
