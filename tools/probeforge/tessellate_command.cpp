#include <cmath>
#include <cstdio>
#include <map>

#include "commands.h"
#include "probeforge/bake/error.h"
#include "probeforge/bake/mesh_import.h"
#include "probeforge/formats/file_io.h"
#include "probeforge/runtime/tessellate_triangles.h"
#include "probeforge/runtime/tessellation_morph.h"

namespace probeforge::cli {
namespace {

struct TessellateArgs {
  std::string mesh;
  std::vector<double> camera{0, 1.7, 0};
  float target_pixels = 8;
  double pixels_per_radian = 1000;
  std::uint32_t pool_vertices = 1u << 20, pool_indices = 3u << 20;
  std::string obj;
};

}  // namespace

Runner add_tessellate_command(CLI::App& app, const GlobalOptions& global) {
  auto args = std::make_shared<TessellateArgs>();
  CLI::App* cmd = app.add_subcommand("tessellate", "Run the CPU reference tessellator on a mesh from one camera");
  cmd->footer(
      "Run the tessellator's five passes (cull & tally, allocate, setup work, tessellate, morph;\n"
      "libruntime/include/probeforge/runtime/tessellation_*.h) on every triangle of MESH seen\n"
      "from --camera, and print what they did: triangles kept and culled, the LOD histogram,\n"
      "pool use and what did not fit. --obj writes the tessellated, morphed surface (no\n"
      "displacement) as OBJ, to look at.");
  cmd->add_option("MESH", args->mesh, "Mesh or scene file (glTF, OBJ, PLY, OFF, STL)")->required();
  cmd->add_option("--camera", args->camera, "Camera position x y z, metres")->expected(3);
  cmd->add_option("--target-pixels", args->target_pixels, "Tessellated edges about this long on screen")
      ->check(CLI::Range(0.5f, 1000.0f));
  cmd->add_option("--pixels-per-radian", args->pixels_per_radian, "Viewport height / vertical field of view")
      ->check(CLI::Range(1.0, 1e6));
  cmd->add_option("--pool-vertices", args->pool_vertices, "Vertex pool size");
  cmd->add_option("--pool-indices", args->pool_indices, "Index pool size");
  cmd->add_option("--obj", args->obj, "Write the tessellated surface here (OBJ)");
  return [args, &global]() {
    const bake::Scene scene = bake::import_scene_file(args->mesh);
    std::vector<std::array<float, 3>> positions;
    for (const auto& p : scene.positions) positions.push_back({float(p[0]), float(p[1]), float(p[2])});
    std::vector<std::uint32_t> indices;
    for (const auto& t : scene.triangles) indices.insert(indices.end(), t.begin(), t.end());
    const runtime::TessellationMesh mesh{positions.data(), positions.size(), indices.data(), scene.triangles.size()};
    runtime::TessellationCamera camera;
    camera.position = {args->camera[0], args->camera[1], args->camera[2]};
    camera.pixels_per_radian = args->pixels_per_radian;
    runtime::LodSettings lod;
    lod.target_edge_pixels = args->target_pixels;
    std::vector<runtime::TriangleTally> tallies;
    const runtime::TallyTotals totals = runtime::cull_and_tally(mesh, camera, lod, tallies);
    const runtime::PoolAllocation allocation = runtime::allocate_pools(tallies, {args->pool_vertices, args->pool_indices});
    const std::vector<runtime::TessellationWork> work = runtime::setup_work(tallies, allocation);
    std::vector<formats::SubdVertex> vertices(allocation.vertices_used);
    std::vector<std::uint32_t> pool_indices(allocation.indices_used);
    runtime::tessellate(mesh, tallies, allocation, work, {}, vertices, pool_indices);
    runtime::morph(mesh, tallies, allocation, {}, vertices);
    std::map<std::uint32_t, std::size_t> per_lod;
    for (const auto& t : tallies)
      if (t.visible) per_lod[t.lod] += 1;
    nlohmann::json lods = nlohmann::json::object();
    for (const auto& [l, n] : per_lod) lods[std::to_string(l)] = n;
    const nlohmann::json report = {{"mesh", args->mesh},
                                   {"triangles", scene.triangles.size()},
                                   {"visible", totals.visible},
                                   {"culled_frustum", totals.culled_frustum},
                                   {"culled_backface", totals.culled_backface},
                                   {"per_lod", lods},
                                   {"allocated", allocation.allocated},
                                   {"dropped", allocation.dropped},
                                   {"dropped_vertices", allocation.dropped_vertices},
                                   {"vertices_used", allocation.vertices_used},
                                   {"indices_used", allocation.indices_used},
                                   {"work_items", work.size()},
                                   {"output_triangles", allocation.indices_used / 3}};
    if (!args->obj.empty()) {
      std::string text = "# probeforge tessellate " + args->mesh + "\n";
      char line[96];
      for (const auto& v : vertices) {
        const auto p = runtime::subd_position(mesh, v);
        std::snprintf(line, sizeof line, "v %.6g %.6g %.6g\n", p[0], p[1], p[2]);
        text += line;
      }
      for (std::size_t i = 0; i + 2 < pool_indices.size(); i += 3) {
        std::snprintf(line, sizeof line, "f %u %u %u\n", pool_indices[i] + 1, pool_indices[i + 1] + 1, pool_indices[i + 2] + 1);
        text += line;
      }
      if (formats::Status s = formats::write_text_atomic(args->obj, text); !s) throw bake::Error(s.message);
    }
    if (global.json) {
      print_json(report);
      return kExitOk;
    }
    if (global.quiet) return kExitOk;
    std::printf("%s: %zu triangles: %zu visible, %zu culled by the frustum, %zu back-facing\n", args->mesh.c_str(),
                scene.triangles.size(), totals.visible, totals.culled_frustum, totals.culled_backface);
    std::printf("LODs:");
    for (const auto& [l, n] : per_lod) std::printf(" %u: %zu", l, n);
    std::printf("\npools: %u vertices, %u indices (%u output triangles) in %zu work items; dropped %zu triangles (%llu vertices)\n",
                allocation.vertices_used, allocation.indices_used, allocation.indices_used / 3, work.size(),
                allocation.dropped, (unsigned long long)allocation.dropped_vertices);
    return kExitOk;
  };
}

}  // namespace probeforge::cli
