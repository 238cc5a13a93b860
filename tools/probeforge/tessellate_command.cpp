#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>

#include "commands.h"
#include "probeforge/bake/error.h"
#include "probeforge/bake/mesh_import.h"
#include "probeforge/bake/tessellation_threads.h"
#include "probeforge/formats/file_io.h"
#include "probeforge/runtime/baked_folder.h"
#include "probeforge/runtime/tessellate_triangles.h"
#include "probeforge/runtime/tessellation_chunks.h"
#include "probeforge/runtime/tessellation_morph.h"

namespace probeforge::cli {
namespace {

struct TessellateArgs {
  std::string input;
  std::vector<double> camera{0, 1.7, 0};
  std::vector<double> look;
  double fov_deg = 60;
  double viewport_height = 1080;
  float target_pixels = 8;
  std::uint32_t pool_vertices = 1u << 20, pool_indices = 3u << 20;
  std::string obj;
  bool pn = false;
  int frames = 1;
};

using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

// The base mesh to tessellate: a baked folder's TESS_ sections (with their material
// displacement), or any mesh file's triangles (undisplaced).
struct Input {
  runtime::TessellationBaseMesh base;
  std::size_t chunks_loaded = 0;
  bool displaced = false;
};

Input load_folder(const std::filesystem::path& folder, const std::array<std::int32_t, 3>& frame) {
  runtime::BakedFolder baked;
  if (formats::Status s = runtime::open_baked_folder(folder, baked); !s)
    throw bake::Error(folder.string() + ": " + s.message);
  std::vector<runtime::LoadedChunk> chunks;
  for (const formats::ManifestEntry& e : baked.manifest.chunks) {
    runtime::LoadedChunk c;
    if (formats::Status s = runtime::load_chunk(baked, e.coord, {}, c); !s)
      throw bake::Error((folder / e.file_name).string() + ": " + s.message);
    if (!c.view.tess_triangles.empty()) chunks.push_back(std::move(c));
  }
  if (chunks.empty())
    throw bake::Error(folder.string() + ": no chunk holds tessellation data (the scene has no displaced material; "
                      "see libbake/SETTINGS.md, \"Displaced materials\")");
  std::vector<const formats::ChunkView*> views;
  for (const runtime::LoadedChunk& c : chunks) views.push_back(&c.view);
  Input in;
  in.base = runtime::gather_tessellation_base_mesh(views, frame);
  in.chunks_loaded = chunks.size();
  in.displaced = true;
  return in;
}

Input load_mesh(const std::string& path) {
  const bake::Scene scene = bake::import_scene_file(path);
  Input in;
  for (const auto& p : scene.positions) in.base.positions.push_back({float(p[0]), float(p[1]), float(p[2])});
  for (const auto& n : scene.normals) in.base.normals.push_back({n[0], n[1], n[2]});
  for (const auto& t : scene.triangles) in.base.indices.insert(in.base.indices.end(), t.begin(), t.end());
  return in;
}

}  // namespace

Runner add_tessellate_command(CLI::App& app, const GlobalOptions& global) {
  auto args = std::make_shared<TessellateArgs>();
  CLI::App* cmd = app.add_subcommand("tessellate", "Run the CPU reference tessellator from one camera");
  cmd->footer(
      "Run the tessellator's five passes (cull & tally, allocate, setup work, tessellate, morph;\n"
      "libruntime/include/probeforge/runtime/tessellation_*.h) from --camera and print what they\n"
      "did: time per pass, triangles kept and culled, the LOD histogram, pool use and what did\n"
      "not fit.\n"
      "  DIR (a baked folder): the base meshes of its displaced materials, from every chunk,\n"
      "      displaced as their materials say; positions relative to the camera's chunk.\n"
      "  MESH (glTF, OBJ, PLY, OFF, STL): every triangle, undisplaced.\n"
      "--look and --fov give a perspective frustum (16:9, --viewport pixels high); without --look\n"
      "nothing is frustum-culled. --obj writes the tessellated, morphed, displaced surface.\n"
      "Cull and tally, tessellate and morph run on every core (or --threads before the\n"
      "command), as parts; the output is the same bytes for any thread count.\n"
      "Times are of the passes alone: the pools exist before the frame, as in an engine. With\n"
      "--frames N the passes run N times on the same memory and each pass's best time is\n"
      "printed (a steady frame; the first also pays for touching new memory).");
  cmd->add_option("INPUT", args->input, "A baked folder, or a mesh or scene file")->required();
  cmd->add_option("--camera", args->camera, "Camera position X Y Z or X,Y,Z, world metres")
      ->delimiter(',')
      ->expected(3)
      ->capture_default_str();
  cmd->add_option("--look", args->look, "View direction X Y Z or X,Y,Z (enables frustum culling)")
      ->delimiter(',')
      ->expected(3);
  cmd->add_option("--fov", args->fov_deg, "Vertical field of view, degrees")
      ->check(CLI::Range(1.0, 179.0))
      ->capture_default_str();
  cmd->add_option("--viewport", args->viewport_height, "Viewport height in pixels")
      ->check(CLI::Range(1.0, 1e5))
      ->capture_default_str();
  cmd->add_option("--target-pixels", args->target_pixels, "Tessellated edges about this long on screen")
      ->check(CLI::Range(0.5f, 1000.0f))
      ->capture_default_str();
  cmd->add_option("--pool-vertices,--pool-verts", args->pool_vertices, "Vertex pool size (SubD vertices)")
      ->capture_default_str();
  cmd->add_option("--pool-indices", args->pool_indices, "Index pool size")->capture_default_str();
  cmd->add_option("--obj", args->obj, "Write the tessellated surface here (OBJ)");
  cmd->add_flag("--pn", args->pn, "Smooth the base surface with PN triangles (from its vertex normals) first");
  cmd->add_option("--frames", args->frames, "Run the passes this many times and report each one's best time")
      ->check(CLI::Range(1, 100000))
      ->capture_default_str();
  return [args, &global]() {
    for (double c : args->camera)
      if (!std::isfinite(c)) throw bake::Error("--camera must be finite");
    std::error_code ec;
    if (!std::filesystem::exists(args->input, ec)) throw bake::Error(args->input + ": no such file or folder");
    const bool folder = std::filesystem::is_directory(args->input);
    // The frame: the camera's chunk, so positions near it keep full float precision.
    std::array<std::int32_t, 3> frame{0, 0, 0};
    if (folder)
      for (int a = 0; a < 3; ++a) frame[std::size_t(a)] = std::int32_t(std::floor(args->camera[std::size_t(a)] / 64.0));
    auto t = Clock::now();
    Input in = folder ? load_folder(args->input, frame) : load_mesh(args->input);
    in.base.pn_triangles = args->pn;
    const double load_seconds = seconds_since(t);
    const runtime::TessellationBaseMesh& base = in.base;
    const runtime::TessellationMesh mesh = base.view();
    const std::array<double, 3> eye{args->camera[0] - 64.0 * frame[0], args->camera[1] - 64.0 * frame[1],
                                    args->camera[2] - 64.0 * frame[2]};
    runtime::TessellationCamera camera;
    camera.position = eye;
    const double fov_rad = args->fov_deg * 3.14159265358979323846 / 180.0;
    camera.pixels_per_radian = args->viewport_height / fov_rad;
    if (!args->look.empty())
      camera = runtime::perspective_camera(eye, {args->look[0], args->look[1], args->look[2]}, args->fov_deg, 16.0 / 9.0,
                                           args->viewport_height);
    runtime::LodSettings lod;
    lod.target_edge_pixels = args->target_pixels;
    lod.max_displacement_m = in.displaced ? runtime::max_material_displacement(base) : 0.0f;
    runtime::Displacement displace;
    if (in.displaced)
      displace = [&base](std::uint32_t tri, float u, float v, const std::array<float, 3>& p) {
        return runtime::material_displacement(base, tri, u, v, p);
      };

    // The frames: each reuses the previous one's tallies, allocation, work list and pools,
    // as an engine's frame loop would; each pass keeps its best time.
    std::vector<runtime::TriangleTally> tallies;
    runtime::TallyTotals totals;
    runtime::PoolAllocation allocation;
    std::vector<runtime::TessellationWork> work;
    std::vector<runtime::TessellationPart> parts;
    const std::uint32_t threads = bake::tessellation_threads();
    std::vector<formats::SubdVertex> vertices;
    std::vector<std::uint32_t> pool_indices;
    std::uint64_t morphed = 0;
    double best[5] = {1e300, 1e300, 1e300, 1e300, 1e300};
    for (int f = 0; f < args->frames; ++f) {
      t = Clock::now();
      totals = bake::cull_and_tally_parts(mesh, camera, lod, tallies);
      best[0] = std::min(best[0], seconds_since(t));
      t = Clock::now();
      runtime::allocate_pools(tallies, {args->pool_vertices, args->pool_indices}, allocation);
      best[1] = std::min(best[1], seconds_since(t));
      t = Clock::now();
      runtime::setup_work(tallies, allocation, runtime::kDefaultWorkersPerItem, work);
      parts = runtime::split_tessellation(work, allocation, std::uint32_t(tallies.size()), threads);
      best[2] = std::min(best[2], seconds_since(t));
      vertices.resize(allocation.vertices_used);  // the pools exist before the frame
      pool_indices.resize(allocation.indices_used);
      t = Clock::now();
      // Morph runs next and writes the morphing triangles' vertices itself.
      bake::tessellate_parts(mesh, tallies, allocation, work, parts, displace, vertices, pool_indices,
                             runtime::TessellatePath::fastest, runtime::MorphingVertices::leave_to_morph);
      best[3] = std::min(best[3], seconds_since(t));
      t = Clock::now();
      morphed = bake::morph_parts(mesh, tallies, allocation, parts, displace, vertices);
      best[4] = std::min(best[4], seconds_since(t));
    }
    nlohmann::json passes = nlohmann::json::array();
    const char* const pass_names[5] = {"cull_and_tally", "allocate", "setup_work", "tessellate", "morph"};
    for (int k = 0; k < 5; ++k) passes.push_back({{"name", pass_names[k]}, {"seconds", best[k]}});
    passes.back()["vertices_written"] = morphed;

    std::map<std::uint32_t, std::size_t> per_lod;
    for (const auto& tl : tallies)
      if (tl.visible) per_lod[tl.lod] += 1;
    nlohmann::json lods = nlohmann::json::object();
    for (const auto& [l, n] : per_lod) lods[std::to_string(l)] = n;
    std::size_t flagged = 0;
    for (std::uint16_t f : base.triangle_flags) flagged += f != 0;
    const std::size_t triangle_count = base.indices.size() / 3;
    const nlohmann::json report = {{"input", args->input},
                                   {"kind", folder ? "baked folder" : "mesh"},
                                   {"chunks", in.chunks_loaded},
                                   {"frame_chunk", frame},
                                   {"load_seconds", load_seconds},
                                   {"triangles", triangle_count},
                                   {"sliver_flagged_triangles", flagged},
                                   {"displaced_materials", base.materials.size()},
                                   {"pn_triangles", base.pn_triangles},
                                   {"visible", totals.visible},
                                   {"culled_frustum", totals.culled_frustum},
                                   {"culled_backface", totals.culled_backface},
                                   {"sliver_capped", totals.sliver_capped},
                                   {"per_lod", lods},
                                   {"allocated", allocation.allocated},
                                   {"dropped", allocation.dropped},
                                   {"dropped_vertices", allocation.dropped_vertices},
                                   {"vertices_used", allocation.vertices_used},
                                   {"indices_used", allocation.indices_used},
                                   {"pool_vertices", args->pool_vertices},
                                   {"pool_indices", args->pool_indices},
                                   {"work_items", work.size()},
                                   {"output_triangles", allocation.indices_used / 3},
                                   {"frames", args->frames},
                                   {"threads", threads},
                                   {"passes", passes}};
    if (!args->obj.empty()) {
      std::string text = "# probeforge tessellate " + args->input + "\n";
      if (folder)
        text += "# positions in metres from chunk (" + std::to_string(frame[0]) + ", " + std::to_string(frame[1]) + ", " +
                std::to_string(frame[2]) + ") x 64 m\n";
      char line[96];
      for (const auto& v : vertices) {
        const auto p = runtime::subd_position(mesh, v);
        std::snprintf(line, sizeof line, "v %.9g %.9g %.9g\n", p[0], p[1], p[2]);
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
    std::printf("%s: %zu base triangles%s: %zu visible, %zu culled by the frustum, %zu back-facing\n",
                args->input.c_str(), triangle_count,
                folder ? (" from " + std::to_string(in.chunks_loaded) + " chunks").c_str() : "", totals.visible,
                totals.culled_frustum, totals.culled_backface);
    if (totals.sliver_capped) std::printf("%zu flagged slivers capped at LOD %u\n", totals.sliver_capped, lod.sliver_max_lod);
    std::printf("LODs:");
    for (const auto& [l, n] : per_lod) std::printf(" %u: %zu", l, n);
    std::printf("\npools: %u of %u vertices, %u of %u indices (%u output triangles) in %zu work items; dropped %zu "
                "triangles (%llu vertices)\n",
                allocation.vertices_used, args->pool_vertices, allocation.indices_used, args->pool_indices,
                allocation.indices_used / 3, work.size(), allocation.dropped,
                (unsigned long long)allocation.dropped_vertices);
    std::printf("time (cull and tally, tessellate and morph on %u thread%s", threads, threads == 1 ? "" : "s");
    if (args->frames > 1) std::printf("; each pass's best of %d frames", args->frames);
    std::printf("):");
    for (const auto& p : passes) std::printf(" %s %.3f ms", p["name"].get<std::string>().c_str(), p["seconds"].get<double>() * 1e3);
    std::printf("\n");
    return kExitOk;
  };
}

}  // namespace probeforge::cli
