#include <algorithm>
#include <cctype>
#include <filesystem>
#include <cstdio>
#include <iostream>

#include "commands.h"
#include "probeforge/bake/bake_pictures.h"
#include "probeforge/bake/error.h"
#include "probeforge/bake/gltf_export.h"
#include "probeforge/bake/mesh_import.h"
#include "probeforge/bake/sliver_fix.h"
#include "probeforge/bake/sliver_metrics.h"
#include "probeforge/formats/file_io.h"

namespace probeforge::cli {
namespace {

struct SliversArgs {
  std::string mesh;
  std::string report;
  std::string fixed;
  std::string image;
  std::string obj_flags;
  bake::SliverThresholds thresholds;
  bake::SliverFixSettings fix;
  std::size_t list = 20;
};

// Histograms of the waste factor (powers of two from 1) and of the minimum angle.
nlohmann::json histograms(const std::vector<bake::TriangleQuality>& q) {
  std::vector<std::size_t> w(12, 0), angle(6, 0);
  static const double kAngleEdges[] = {1, 5, 10, 20, 30};
  std::size_t degenerate = 0;
  for (const bake::TriangleQuality& t : q) {
    if (t.cls == bake::SliverClass::degenerate) {
      ++degenerate;
      continue;
    }
    std::size_t bin = 0;
    while (bin + 1 < w.size() && t.waste_factor >= double(2u << bin)) ++bin;
    ++w[bin];
    std::size_t a = 0;
    while (a < 5 && t.min_angle_deg >= kAngleEdges[a]) ++a;
    ++angle[a];
  }
  nlohmann::json wj = nlohmann::json::array(), aj = nlohmann::json::array();
  for (std::size_t i = 0; i < w.size(); ++i)
    wj.push_back({{"from", double(1u << i)}, {"to", i + 1 < w.size() ? nlohmann::json(double(2u << i)) : nlohmann::json(nullptr)},
                  {"triangles", w[i]}});
  const double edges[] = {0, 1, 5, 10, 20, 30, 60};
  for (std::size_t i = 0; i < angle.size(); ++i)
    aj.push_back({{"from_deg", edges[i]}, {"to_deg", edges[i + 1]}, {"triangles", angle[i]}});
  return {{"waste_factor", wj}, {"min_angle", aj}, {"degenerate", degenerate}};
}

// OBJ with a colour per vertex ("v x y z r g b", which most viewers read), every triangle
// with vertices of its own so each can take its class's colour.
std::string flags_obj(const bake::Scene& scene, const std::vector<bake::TriangleQuality>& q) {
  std::string out = "# probeforge slivers: grey fine, red needle, yellow cap, magenta degenerate\n";
  char line[160];
  for (std::size_t t = 0; t < scene.triangles.size(); ++t) {
    const char* rgb = q[t].cls == bake::SliverClass::fine     ? "0.6 0.6 0.6"
                      : q[t].cls == bake::SliverClass::needle ? "0.95 0.2 0.15"
                      : q[t].cls == bake::SliverClass::cap    ? "0.98 0.82 0.15"
                                                              : "0.9 0.25 0.9";
    for (std::uint32_t v : scene.triangles[t]) {
      const bake::Vec3d& p = scene.positions[v];
      std::snprintf(line, sizeof line, "v %.9g %.9g %.9g %s\n", p[0], p[1], p[2], rgb);
      out += line;
    }
  }
  for (std::size_t t = 0; t < scene.triangles.size(); ++t) {
    std::snprintf(line, sizeof line, "f %zu %zu %zu\n", 3 * t + 1, 3 * t + 2, 3 * t + 3);
    out += line;
  }
  return out;
}

std::vector<bake::SliverClass> classes_of(const std::vector<bake::TriangleQuality>& q) {
  std::vector<bake::SliverClass> out;
  for (const auto& t : q) out.push_back(t.cls);
  return out;
}

std::string lower_extension(const std::string& path) {
  std::string ext = std::filesystem::path(path).extension().string();
  for (char& ch : ext) ch = char(std::tolower(static_cast<unsigned char>(ch)));
  return ext;
}

nlohmann::json metric(double v, bool defined) { return defined ? nlohmann::json(v) : nlohmann::json(nullptr); }

}  // namespace

Runner add_slivers_command(CLI::App& app, const GlobalOptions& global) {
  auto args = std::make_shared<SliversArgs>();
  CLI::App* cmd = app.add_subcommand("slivers", "Find the triangles that would over-tessellate (slivers)");
  cmd->footer(
      "Measure every triangle of MESH (glTF, OBJ, PLY, OFF or STL): waste factor, edge ratio,\n"
      "angles, radius ratio (libbake/include/probeforge/bake/sliver_metrics.h gives the\n"
      "formulas and their sources), classify it fine / needle / cap / degenerate, and say what\n"
      "the tessellator would spend on it at its ramp-in distance and at its finest LOD.\n"
      "Prints a summary and the worst triangles; --json or --report give every flagged one.\n"
      "-o FIXED also fixes them (libbake/include/probeforge/bake/sliver_fix.h): collapses the\n"
      "shortest edge of needles, flips (or splits) the long edge of caps, never moving\n"
      "boundaries, UV seams, material borders, sharp creases or vertex-colour displacement\n"
      "locks, and moving the surface by at most --tolerance; it writes FIXED in the input's\n"
      "format (a glTF keeps its nodes, materials, textures and vertex attributes; only the\n"
      "fixed geometry changes) and reports the counts and tessellation cost before and after.\n"
      "Exit 0 whether or not slivers are found; 1 if the mesh cannot be read or written.");
  cmd->add_option("MESH", args->mesh, "Mesh or scene file")->required();
  cmd->add_option("--report", args->report, "Also write the full JSON report to this file");
  cmd->add_option("--needle-edge-ratio", args->thresholds.needle_edge_ratio, "Needle: longest / shortest edge at least")
      ->check(CLI::Range(1.0, 1e12));
  cmd->add_option("--cap-angle", args->thresholds.cap_angle_deg, "Cap: largest angle at least (degrees)")
      ->check(CLI::Range(90.0, 180.0));
  cmd->add_option("--list", args->list, "How many of the worst triangles to print");
  cmd->add_option("-o,--output", args->fixed,
                  "Fix the slivers and write the fixed mesh here (same format as MESH; glTF keeps its nodes, "
                  "materials and attributes)");
  cmd->add_option("--crease-angle", args->fix.crease_angle_deg, "Fix: edges sharper than this (degrees) are locked")
      ->check(CLI::Range(0.0, 180.0));
  cmd->add_option("--tolerance", args->fix.tolerance_max_m, "Fix: how far the surface may move, metres")
      ->check(CLI::Range(0.0, 1e3));
  cmd->add_option("--image", args->image, "Write PREFIX_before.png (and PREFIX_after.png with -o): top-down, slivers drawn");
  cmd->add_option("--obj-flags", args->obj_flags, "Write the mesh as OBJ with vertex colours marking flagged triangles");
  return [args, &global]() {
    const bake::Scene scene = bake::import_scene_file(args->mesh);
    bake::SliverSummary s;
    const std::vector<bake::TriangleQuality> q = bake::scene_quality(scene, args->thresholds, s);
    nlohmann::json flagged = nlohmann::json::array();
    std::vector<std::size_t> order;
    for (std::size_t t = 0; t < q.size(); ++t)
      if (q[t].cls != bake::SliverClass::fine) order.push_back(t);
    // Worst first: degenerate, then by waste factor.
    std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
      const bool da = q[a].cls == bake::SliverClass::degenerate, db = q[b].cls == bake::SliverClass::degenerate;
      if (da != db) return da;
      return q[a].waste_factor > q[b].waste_factor;
    });
    for (std::size_t t : order) {
      const bake::TriangleQuality& x = q[t];
      const bool defined = x.cls != bake::SliverClass::degenerate;
      bake::Vec3d centroid{0, 0, 0};
      for (std::uint32_t v : scene.triangles[t])
        for (int a = 0; a < 3; ++a) centroid[std::size_t(a)] += scene.positions[v][std::size_t(a)] / 3;
      flagged.push_back({{"triangle", t},
                         {"centroid_m", centroid},
                         {"primitive", scene.primitives[scene.triangle_primitive[t]].name},
                         {"class", bake::sliver_class_name(x.cls)},
                         {"waste_factor", metric(x.waste_factor, defined)},
                         {"edge_ratio", metric(x.edge_ratio, defined)},
                         {"radius_ratio", metric(x.radius_ratio, defined)},
                         {"min_angle_deg", x.min_angle_deg},
                         {"max_angle_deg", x.max_angle_deg},
                         {"area_m2", x.area_m2},
                         {"longest_edge_m", x.longest_m},
                         {"shortest_edge_m", x.shortest_m},
                         {"lod_at_ramp_in", x.lod_at_ramp_in},
                         {"vertices_at_ramp_in", x.vertices_at_ramp_in},
                         {"indices_at_ramp_in", x.indices_at_ramp_in},
                         {"vertices_at_max_lod", x.vertices_at_max_lod},
                         {"indices_at_max_lod", x.indices_at_max_lod}});
    }
    const double share = s.vertices_at_ramp_in ? double(s.sliver_vertices_at_ramp_in) / double(s.vertices_at_ramp_in) : 0.0;
    nlohmann::json report = {
        {"mesh", args->mesh},
        {"thresholds",
         {{"needle_edge_ratio", args->thresholds.needle_edge_ratio},
          {"cap_angle_deg", args->thresholds.cap_angle_deg},
          {"degenerate_relative_area", args->thresholds.degenerate_relative_area},
          {"pixels_per_radian", args->thresholds.pixels_per_radian}}},
        {"summary", bake::sliver_summary_to_json(s)},
        {"histograms", histograms(q)},
        {"flagged", flagged}};
    report["summary"]["sliver_share_of_vertices_at_ramp_in"] = share;
    nlohmann::json full = report;
    bake::SliverFixReport fix;
    bake::SliverMesh fixed_mesh;
    if (!args->fixed.empty()) {
      const std::string in_ext = lower_extension(args->mesh), out_ext = lower_extension(args->fixed);
      const bool gltf_in = in_ext == ".gltf" || in_ext == ".glb", gltf_out = out_ext == ".gltf" || out_ext == ".glb";
      if (gltf_in ? !gltf_out : in_ext != out_ext)
        throw bake::Error(args->fixed + ": the fixed mesh is written in the input's format (" +
                          (gltf_in ? std::string(".glb or .gltf") : in_ext) + ")");
      args->fix.thresholds = args->thresholds;
      if (gltf_in) {
        // glTF: the scene fixed per primitive and written back into the source file's
        // structure (gltf_export.h: nodes, materials and attributes kept).
        bake::Scene fixed_scene = scene;
        fix = bake::fix_scene_slivers(fixed_scene, args->fix);
        std::vector<std::string> warnings;
        bake::export_fixed_gltf(args->mesh, scene, fixed_scene, args->fixed, warnings);
        for (const std::string& w : warnings) std::fprintf(stderr, "warning: %s\n", w.c_str());
        fixed_mesh = bake::sliver_mesh_from_scene(fixed_scene);
      } else {
        fixed_mesh = bake::sliver_mesh_from_scene(scene);
        fix = bake::fix_slivers(fixed_mesh, args->fix);
        bake::export_mesh_file(fixed_mesh, args->fixed);
      }
      full["fix"] = {{"output", args->fixed},
                     {"before", bake::sliver_summary_to_json(fix.before)},
                     {"after", bake::sliver_summary_to_json(fix.after)},
                     {"collapses", fix.collapses},
                     {"flips", fix.flips},
                     {"splits", fix.splits},
                     {"passes", fix.passes},
                     {"locked_vertices", fix.locked_vertices},
                     {"unfixable_triangles", fix.unfixable_triangles},
                     {"max_surface_distance_m", fix.max_surface_distance_m},
                     {"settings",
                      {{"crease_angle_deg", args->fix.crease_angle_deg},
                       {"tolerance_max_m", args->fix.tolerance_max_m},
                       {"tolerance_relative", args->fix.tolerance_relative}}}};
    }
    if (!args->image.empty()) {
      full["images"] = {bake::write_sliver_picture(args->image + "_before.png", scene.positions, scene.triangles, classes_of(q)).string()};
      if (!args->fixed.empty()) {
        // The fixed mesh as fix_slivers left it (what was written), measured again.
        bake::Scene fixed_scene;
        fixed_scene.positions = fixed_mesh.positions;
        fixed_scene.triangles = fixed_mesh.triangles;
        bake::SliverSummary unused;
        const auto fq = bake::scene_quality(fixed_scene, args->thresholds, unused);
        full["images"].push_back(
            bake::write_sliver_picture(args->image + "_after.png", fixed_scene.positions, fixed_scene.triangles, classes_of(fq)).string());
      }
    }
    if (!args->obj_flags.empty())
      if (formats::Status st = formats::write_text_atomic(args->obj_flags, flags_obj(scene, q)); !st) throw bake::Error(st.message);
    if (!args->report.empty())
      if (formats::Status st = formats::write_text_atomic(args->report, full.dump(2) + "\n"); !st) throw bake::Error(st.message);
    if (global.json) {
      print_json(full);
      return kExitOk;
    }
    if (global.quiet) return kExitOk;
    std::printf("%s: %zu triangles: %zu fine, %zu needles, %zu caps, %zu degenerate; worst waste factor %.4g\n",
                args->mesh.c_str(), s.triangles, s.fine, s.needles, s.caps, s.degenerate, s.worst_waste_factor);
    std::printf("tessellated at the ramp-in distance: %llu vertices, %llu of them (%.1f%%) for slivers\n",
                (unsigned long long)s.vertices_at_ramp_in, (unsigned long long)s.sliver_vertices_at_ramp_in, 100 * share);
    for (std::size_t i = 0; i < std::min(args->list, order.size()); ++i) {
      const bake::TriangleQuality& x = q[order[i]];
      std::printf("  triangle %zu (%s): %s, W %.4g, edges %.4g .. %.4g m, angles %.3g .. %.4g deg, LOD %u at 15 m\n", order[i],
                  scene.primitives[scene.triangle_primitive[order[i]]].name.c_str(), bake::sliver_class_name(x.cls),
                  x.waste_factor, x.shortest_m, x.longest_m, x.min_angle_deg, x.max_angle_deg, x.lod_at_ramp_in);
    }
    if (!args->fixed.empty()) {
      const auto slivers = [](const bake::SliverSummary& x) { return x.needles + x.caps + x.degenerate; };
      std::printf("fixed: %zu -> %zu slivers (%zu collapses, %zu flips, %zu locked vertices, %zu triangles left as they were),\n"
                  "  surface moved by at most %.3g m; sliver vertices at the ramp-in distance %llu -> %llu; wrote %s\n",
                  slivers(fix.before), slivers(fix.after), fix.collapses, fix.flips, fix.locked_vertices,
                  fix.unfixable_triangles, fix.max_surface_distance_m,
                  (unsigned long long)fix.before.sliver_vertices_at_ramp_in,
                  (unsigned long long)fix.after.sliver_vertices_at_ramp_in, args->fixed.c_str());
    }
    return kExitOk;
  };
}

}  // namespace probeforge::cli
