#include "bake_input.h"

#include <filesystem>
#include <vector>

#include "probeforge/bake/error.h"
#include "probeforge/formats/file_io.h"

namespace probeforge::cli {

void add_input_options(CLI::App& cmd, std::string& input, std::string& quality, const char* quality_help) {
  cmd.add_option("INPUT", input, "Scene (.gltf, .glb, .obj, .ply, .off, .stl) or settings (.json)")->required();
  cmd.add_option("--quality", quality, quality_help)->check(CLI::IsMember({"draft", "default", "high", "reference"}));
}

bake::BakeSettings load_bake_input(const std::string& input, const std::string& quality,
                                   const GlobalOptions& global, std::vector<std::string>& warnings) {
  const std::filesystem::path path(input);
  bake::BakeSettings settings =
      path.extension() == ".json" ? bake::load_settings_file(path, warnings) : bake::default_settings(path);
  if (!quality.empty()) bake::parse_quality(quality, settings.quality);  // CLI11 checked the name
  for (const std::string& w : warnings) print_warning(global, w);
  return settings;
}

void finish_report(bake::BakeResult& result, const std::vector<std::string>& settings_warnings,
                   const GlobalOptions& global, const std::string& report_path) {
  nlohmann::json all = settings_warnings;
  for (const std::string& w : result.warnings) all.push_back(w);
  result.report["warnings"] = all;
  for (const std::string& w : result.warnings) print_warning(global, w);
  if (report_path.empty()) return;
  if (formats::Status s = formats::write_text_atomic(report_path, result.report.dump(2) + "\n"); !s)
    throw bake::Error(s.message);
}

}  // namespace probeforge::cli
