#include <cstdio>
#include <fstream>
#include <iostream>
#include <sstream>

#include "commands.h"
#include "probeforge/bake/error.h"
#include "probeforge/runtime/irradiance_sampler.h"
#include "probeforge/runtime/probe_world.h"

namespace probeforge::cli {
namespace {

struct Point {
  std::array<double, 3> position;
  std::array<float, 3> normal;
};

// CSV (x,y,z,nx,ny,nz per line; '#' comments) or JSON ([{"position": [...], "normal": [...]}]).
std::vector<Point> read_points(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw bake::Error(path + ": cannot open the points file");
  std::stringstream text;
  text << in.rdbuf();
  const std::string s = text.str();
  std::vector<Point> points;
  const auto first = s.find_first_not_of(" \t\r\n");
  if (first != std::string::npos && (s[first] == '[' || s[first] == '{')) {
    const nlohmann::json j = nlohmann::json::parse(s, nullptr, false);
    if (j.is_discarded() || !j.is_array()) throw bake::Error(path + ": expected a JSON array of points");
    for (std::size_t i = 0; i < j.size(); ++i) {
      const auto& p = j[i];
      if (!p.is_object() || !p.contains("position") || !p["position"].is_array() || p["position"].size() != 3)
        throw bake::Error(path + ": point " + std::to_string(i) + ": needs \"position\": [x, y, z]");
      Point pt{{p["position"][0].get<double>(), p["position"][1].get<double>(), p["position"][2].get<double>()}, {0, 0, 0}};
      if (p.contains("normal")) pt.normal = {p["normal"][0].get<float>(), p["normal"][1].get<float>(), p["normal"][2].get<float>()};
      points.push_back(pt);
    }
    return points;
  }
  std::istringstream lines(s);
  std::string line;
  for (int number = 1; std::getline(lines, line); ++number) {
    if (line.find_first_not_of(" \t\r") == std::string::npos || line[line.find_first_not_of(" \t")] == '#') continue;
    for (char& c : line)
      if (c == ',') c = ' ';
    std::istringstream f(line);
    Point p{};
    if (!(f >> p.position[0] >> p.position[1] >> p.position[2] >> p.normal[0] >> p.normal[1] >> p.normal[2]))
      throw bake::Error(path + ": line " + std::to_string(number) + ": expected x,y,z,nx,ny,nz");
    points.push_back(p);
  }
  return points;
}

const char* status_name(runtime::SampleStatus s) {
  switch (s) {
    case runtime::SampleStatus::ok: return "ok";
    case runtime::SampleStatus::visibility_fallback: return "visibility_fallback";
    case runtime::SampleStatus::outside: return "outside";
  }
  return "?";
}

}  // namespace

Runner add_sample_command(CLI::App& app, const GlobalOptions& global) {
  auto dir = std::make_shared<std::string>();
  auto points_path = std::make_shared<std::string>();
  auto no_pcf = std::make_shared<bool>(false);
  auto no_direction = std::make_shared<bool>(false);
  auto irradiance_map = std::make_shared<bool>(false);
  auto no_band4 = std::make_shared<bool>(false);
  CLI::App* cmd = app.add_subcommand("sample", "Sample baked irradiance at points, through libruntime");
  cmd->footer("Prints one line per point: x,y,z,r,g,b,status (status: ok, visibility_fallback, outside),\n"
              "or with --json an array of {\"position\", \"normal\", \"irradiance_rgb\", \"status\"}.");
  cmd->add_option("DIR", *dir, "A baked folder")->required();
  cmd->add_option("--points", *points_path, "CSV x,y,z,nx,ny,nz per line, or a JSON array")->required();
  cmd->add_flag("--no-pcf", *no_pcf, "Weight probes without the PCF visibility test");
  cmd->add_flag("--no-direction-weight", *no_direction, "Weight probes without the direction term");
  cmd->add_flag("--irradiance-map", *irradiance_map,
                "Read the probes' irradiance maps (baked with \"irradiance_map\": true) instead of their SH");
  cmd->add_flag("--no-sh-band4", *no_band4,
                "Read the probes' SH alone, without the band 4 a bake with \"sh_band4\": true stores");
  return [=, &global]() {
    const std::vector<Point> points = read_points(*points_path);
    runtime::ProbeWorld world;
    if (formats::Status s = world.open(*dir); !s) throw bake::Error(s.message);
    const runtime::StreamResult r = world.stream_around({0, 0, 0}, 1e12);
    if (r.failed) throw bake::Error(r.first_error.message);
    runtime::ProbeWeightSettings settings;
    settings.pcf = !*no_pcf;
    settings.direction_weight = !*no_direction;
    settings.irradiance_map = *irradiance_map;
    settings.sh_band4 = !*no_band4;
    const auto snap = world.snapshot();
    if (*irradiance_map) {
      bool any = false;
      for (const auto& [key, chunk] : snap->chunks) any = any || !chunk->view.irradiance.empty();
      if (!any)
        std::fprintf(stderr, "probeforge sample: warning: %s has no irradiance maps (bake with \"irradiance_map\": "
                             "true); sampling the SH\n", dir->c_str());
    }
    nlohmann::json out = nlohmann::json::array();
    for (const Point& p : points) {
      const runtime::IrradianceSample s = runtime::sample_irradiance(*snap, p.position, p.normal, settings);
      if (global.json)
        out.push_back({{"position", p.position}, {"normal", p.normal}, {"irradiance_rgb", s.rgb}, {"status", status_name(s.status)}});
      else
        std::printf("%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%s\n", p.position[0], p.position[1], p.position[2], s.rgb[0], s.rgb[1],
                    s.rgb[2], status_name(s.status));
    }
    if (global.json) print_json(out);
    return kExitOk;
  };
}

}  // namespace probeforge::cli
