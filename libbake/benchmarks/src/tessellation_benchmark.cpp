#include "probeforge/bake/tessellation_benchmark.h"

#include <opensubdiv/bfr/tessellation.h>
#include <tbb/parallel_for.h>

#include <OpenMesh/Core/Mesh/TriMesh_ArrayKernelT.hh>
#include <OpenMesh/Tools/Subdivider/Uniform/LoopT.hh>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <functional>
#include <map>
#include <vector>
#if defined(__GLIBC__)
#include <malloc.h>
#endif

#include "probeforge/bake/tessellation_threads.h"
#include "probeforge/formats/chunk.h"
#include "probeforge/formats/subd_vertex.h"
#include "probeforge/runtime/tessellate_triangles.h"
#include "probeforge/runtime/tessellation_allocate.h"
#include "probeforge/runtime/tessellation_chunks.h"
#include "probeforge/runtime/tessellation_morph.h"

namespace probeforge::bake {
namespace {

namespace rt = probeforge::runtime;
namespace osd = OpenSubdiv::OPENSUBDIV_VERSION;
using Clock = std::chrono::steady_clock;
using OmMesh = OpenMesh::TriMesh_ArrayKernelT<>;

constexpr double kTalkPoolMiB = 144;  // the talk's pools for 1.3M output triangles

// Best wall time of `repetitions` runs of `run` (after `prepare`, untimed, before each).
double best_seconds(int repetitions, const std::function<void()>& prepare, const std::function<void()>& run) {
  double best = 1e300;
  for (int r = 0; r < std::max(1, repetitions); ++r) {
    if (prepare) prepare();
    const auto t = Clock::now();
    run();
    best = std::min(best, std::chrono::duration<double>(Clock::now() - t).count());
  }
  return best;
}

// A rolling terrain of about `triangles` triangles on a 0.5 m grid (x, z from 0), with a
// sine displaced material of 5 cm, as the bake would write it.
rt::TessellationBaseMesh make_terrain(std::size_t triangles) {
  const int side = std::max(2, int(std::lround(std::sqrt(double(triangles) / 2))));
  rt::TessellationBaseMesh m;
  for (int j = 0; j <= side; ++j)
    for (int i = 0; i <= side; ++i) {
      const float x = 0.5f * float(i), z = 0.5f * float(j);
      const float y = 1.5f * std::sin(x * 0.07f) * std::cos(z * 0.05f);
      m.positions.push_back({x, std::round(y * 4096) / 4096, z});
      // Normal of y = 1.5 sin(0.07 x) cos(0.05 z).
      const double dx = 1.5 * 0.07 * std::cos(x * 0.07) * std::cos(z * 0.05);
      const double dz = -1.5 * 0.05 * std::sin(x * 0.07) * std::sin(z * 0.05);
      const double l = std::sqrt(dx * dx + 1 + dz * dz);
      m.normals.push_back({float(-dx / l), float(1 / l), float(-dz / l)});
      m.uvs.push_back({x / 8, z / 8});
      m.weights.push_back({1.0f});
    }
  for (int j = 0; j < side; ++j)
    for (int i = 0; i < side; ++i) {
      const std::uint32_t a = std::uint32_t(j * (side + 1) + i), b = a + 1, c = a + std::uint32_t(side + 1), d = c + 1;
      m.indices.insert(m.indices.end(), {a, c, b, b, c, d});
      m.triangle_material.insert(m.triangle_material.end(), {0, 0});
      m.triangle_flags.insert(m.triangle_flags.end(), {0, 0});
    }
  const formats::TessMaterial sine = formats::sine_tess_material(0.05f, 0.8f);
  m.materials = {sine};
  return m;
}

// The yardstick of write bandwidth: memset of 512 MiB (far past the last-level cache), on one
// thread, and on `threads` threads a slice each. A row times it between its own repetitions
// and sets its bytes against that row's best, so both sides of the share come from the same
// seconds of this shared machine, whose speed moves by up to 2x from one run to the next.
struct MemsetYardstick {
  std::vector<std::uint8_t> buffer = std::vector<std::uint8_t>(std::size_t(512) << 20, 1);  // faulted in
  std::uint32_t threads = 1;
  std::uint8_t value = 1;
  double best_one = 1e300, best_all = 1e300;  // seconds

  void reset() { best_one = best_all = 1e300; }
  double time_fill(std::uint32_t n) {
    ++value;
    const std::size_t slice = buffer.size() / n;
    const auto t = Clock::now();
    if (n == 1)
      std::memset(buffer.data(), value, buffer.size());
    else
      tbb::parallel_for(
          tbb::blocked_range<std::uint32_t>(0, n, 1),
          [&](const tbb::blocked_range<std::uint32_t>& r) {
            for (std::uint32_t k = r.begin(); k != r.end(); ++k) std::memset(buffer.data() + k * slice, value, slice);
          },
          tbb::simple_partitioner());
    return std::chrono::duration<double>(Clock::now() - t).count();
  }
  // One memset on one thread, and with `all` one on every thread too.
  void measure(bool all) {
    best_one = std::min(best_one, time_fill(1));
    if (all && threads > 1) best_all = std::min(best_all, time_fill(threads));
  }
  double one_thread_bytes_per_s() const { return double(buffer.size()) / best_one; }
  double all_threads_bytes_per_s() const { return double(buffer.size() / threads * threads) / best_all; }
  // The machine's: the better of one thread and every thread (two threads' has measured
  // less than one's here).
  double machine_bytes_per_s() const {
    return threads > 1 && best_all < 1e300 ? std::max(one_thread_bytes_per_s(), all_threads_bytes_per_s())
                                           : one_thread_bytes_per_s();
  }
};

// The tessellator's passes 2 to 5 (allocate, setup work, tessellate, morph) for given tallies.
struct PassTimes {
  double allocate = 0, setup = 0, tessellate = 0, morph = 0;
  std::uint32_t vertices = 0, indices = 0;
  std::uint64_t morph_vertices_written = 0;  // what morph rewrites of the vertex pool
  double total() const { return allocate + setup + tessellate + morph; }
};

// Tessellate and morph each run as split_tessellation's parts on `threads` threads (two
// dispatches, as the talk's; the split is timed with setup work; one thread runs the
// whole list itself).
PassTimes run_passes(const rt::TessellationMesh& mesh, const std::vector<rt::TriangleTally>& tallies,
                     const rt::Displacement& displace, int repetitions,
                     rt::TessellatePath path = rt::TessellatePath::fastest, std::uint32_t threads = 1,
                     MemsetYardstick* yardstick = nullptr,
                     rt::MorphingVertices morphing = rt::MorphingVertices::leave_to_morph) {
  PassTimes best;
  best.allocate = best.setup = best.tessellate = best.morph = 1e300;
  // What a frame loop keeps from frame to frame: the pools, the allocation and the work list
  // (the repetitions are frames: each reuses the previous one's memory).
  std::vector<formats::SubdVertex> vertices;
  std::vector<std::uint32_t> indices;
  rt::PoolAllocation a;
  std::vector<rt::TessellationWork> work;
  std::vector<rt::TessellationPart> parts;
  if (yardstick) yardstick->reset();
  for (int r = 0; r < std::max(1, repetitions); ++r) {
    if (yardstick) yardstick->measure(threads > 1);
    auto t = Clock::now();
    rt::allocate_pools(tallies, {0xFFFFFFFFu, 0xFFFFFFFFu}, a);
    best.allocate = std::min(best.allocate, std::chrono::duration<double>(Clock::now() - t).count());
    t = Clock::now();
    rt::setup_work(tallies, a, rt::kDefaultWorkersPerItem, work);
    parts = rt::split_tessellation(work, a, std::uint32_t(tallies.size()), threads);  // one part: the whole list
    best.setup = std::min(best.setup, std::chrono::duration<double>(Clock::now() - t).count());
    // The pools exist before the frame, as last frame's: not written again here, which
    // brought them into the cache untimed before tessellate (the yardstick's memset between
    // repetitions has evicted them, as a frame's other work would): 600K view tessellate
    // 0.28 -> 0.37 ms on one thread, 2 threads and uniform LOD 2 unchanged.
    vertices.resize(a.vertices_used);
    indices.resize(a.indices_used);
    t = Clock::now();
    tessellate_parts(mesh, tallies, a, work, parts, displace, vertices, indices, path, morphing);
    best.tessellate = std::min(best.tessellate, std::chrono::duration<double>(Clock::now() - t).count());
    t = Clock::now();
    best.morph_vertices_written = morph_parts(mesh, tallies, a, parts, displace, vertices, path);
    best.morph = std::min(best.morph, std::chrono::duration<double>(Clock::now() - t).count());
    best.vertices = a.vertices_used;
    best.indices = a.indices_used;
  }
  return best;
}

OmMesh to_openmesh(const rt::TessellationBaseMesh& m) {
  OmMesh om;
  std::vector<OmMesh::VertexHandle> vh;
  vh.reserve(m.positions.size());
  for (const auto& p : m.positions) vh.push_back(om.add_vertex(OmMesh::Point(p[0], p[1], p[2])));
  for (std::size_t i = 0; i + 2 < m.indices.size(); i += 3)
    om.add_face(vh[m.indices[i]], vh[m.indices[i + 1]], vh[m.indices[i + 2]]);
  return om;
}

}  // namespace

nlohmann::json benchmark_tessellation(const TessellationBenchmarkOptions& options) {
  nlohmann::json rows = nlohmann::json::array();
  const int reps = std::max(1, options.repetitions);
#if defined(__GLIBC__)
  // Every variant's repetitions on warm memory, as a frame loop would run them: ours keep
  // their pools from frame to frame, and a peer's freed arrays are reused by its next
  // repetition only if glibc keeps them in the heap instead of unmapping them (by default it
  // maps blocks above a threshold that moves with what was last freed, so OpenMesh's arrays
  // were mapped and faulted in afresh each repetition or not, by the order of the rows
  // before: measured 9.7 against 17.8 M triangles/s for OpenMesh at LOD 2, ours unchanged).
  mallopt(M_MMAP_THRESHOLD, 32 << 20);  // glibc's largest
  mallopt(M_TRIM_THRESHOLD, 1 << 30);
#endif
  // The machine's rows: memset alone, at the start.
  const std::uint32_t threads = tessellation_threads();
  const std::string threaded = "probeforge_" + std::to_string(threads) + "_threads";
  MemsetYardstick yardstick;
  yardstick.threads = threads;
  for (int r = 0; r < reps; ++r) yardstick.measure(true);
  const double opening_one = yardstick.one_thread_bytes_per_s(), opening_machine = yardstick.machine_bytes_per_s();
  rows.push_back({{"suite", "tessellate"},
                  {"scenario", "machine"},
                  {"variant", "memset_write"},
                  {"bytes_per_s", yardstick.one_thread_bytes_per_s()},
                  {"threads", 1}});
  if (threads > 1)
    rows.push_back({{"suite", "tessellate"},
                    {"scenario", "machine"},
                    {"variant", "memset_write_threads"},
                    {"bytes_per_s", yardstick.all_threads_bytes_per_s()},
                    {"threads", threads}});

  const rt::TessellationBaseMesh terrain = make_terrain(options.base_triangles);
  const rt::TessellationMesh mesh = terrain.view();
  const std::size_t base = mesh.triangle_count;
  const rt::Displacement displace = [&](std::uint32_t t, float u, float v, const std::array<float, 3>& p) {
    return rt::material_displacement(terrain, t, u, v, p);
  };
  auto pool_bytes = [](std::uint64_t vertices, std::uint64_t indices) {
    return vertices * sizeof(formats::SubdVertex) + indices * sizeof(std::uint32_t);
  };
  // A row's write rates: the pools' bytes once (the output) over tessellate + morph, and with
  // the bytes the morph pass writes again over them where tessellate wrote them first
  // (MorphingVertices::write; the passes' own traffic); against the
  // memset timed between the row's own repetitions (the yardstick as run_passes left it): one
  // thread's for one thread's rows, the machine's for threaded rows.
  auto write_rates = [&](nlohmann::json& row, const PassTimes& p, double bytes, std::uint32_t row_threads,
                         rt::MorphingVertices morphing) {
    const double seconds = p.tessellate + p.morph;
    const double rewritten =
        morphing == rt::MorphingVertices::write ? double(p.morph_vertices_written * sizeof(formats::SubdVertex)) : 0.0;
    const double against = row_threads > 1 ? yardstick.machine_bytes_per_s() : yardstick.one_thread_bytes_per_s();
    // And against the run's opening memset: the row's own has read up to 1.6x above or 0.54x
    // below it for a whole row, where the opening one read 33.9 - 42.0 GB/s over twelve runs.
    const double opening = row_threads > 1 ? opening_machine : opening_one;
    row["opening_memset_bytes_per_s"] = opening;
    row["fraction_of_opening_memset_bandwidth"] = bytes / seconds / opening;
    row["threads"] = row_threads;
    row["memset_bytes_per_s"] = against;
    row["bytes_written"] = bytes;
    row["write_bytes_per_s"] = bytes / seconds;
    row["fraction_of_memset_bandwidth"] = bytes / seconds / against;
    row["morph_rewritten_bytes"] = rewritten;
    row["fraction_of_memset_bandwidth_all_writes"] = (bytes + rewritten) / seconds / against;
  };

  // Uniform LOD 1 and 2: the same output as one and two 1-to-4 splits.
  for (std::uint32_t lod : {1u, 2u}) {
    const std::string scenario = "uniform_lod_" + std::to_string(lod);
    std::vector<rt::TriangleTally> tallies(base);
    const rt::TriangleGrid g = rt::make_triangle_grid(lod);
    for (rt::TriangleTally& t : tallies) {
      t.visible = true;
      t.lod = lod;
      t.edge_lods = {float(lod), float(lod), float(lod)};
      t.vertices = g.num_verts;
      t.indices = g.index_count;
    }
    double ours_rate = 0;
    // The fastest copies, the portable ones (what a processor without AVX2 runs; the same
    // bytes), displaced, and the fastest on every thread.
    std::vector<std::string> variants = {"probeforge", "probeforge_portable", "probeforge_displaced"};
    if (threads > 1) variants.push_back(threaded);
    for (const std::string& v : variants) {
      const bool displaced = v == "probeforge_displaced";
      const rt::TessellatePath path =
          v == "probeforge_portable" ? rt::TessellatePath::portable : rt::TessellatePath::fastest;
      const std::uint32_t row_threads = v == threaded ? threads : 1;
      const PassTimes p =
          run_passes(mesh, tallies, displaced ? displace : rt::Displacement{}, reps, path, row_threads, &yardstick);
      const double out = double(p.indices / 3);
      const double bytes = double(pool_bytes(p.vertices, p.indices));
      if (v == "probeforge") ours_rate = out / p.total();
      rows.push_back({{"suite", "tessellate"},
                      {"scenario", scenario},
                      {"variant", v},
                      {"base_triangles", base},
                      {"output_triangles", p.indices / 3},
                      {"seconds", p.total()},
                      {"allocate_seconds", p.allocate},
                      {"setup_work_seconds", p.setup},
                      {"tessellate_seconds", p.tessellate},
                      {"morph_seconds", p.morph},
                      {"output_triangles_per_s", out / p.total()}});
      write_rates(rows.back(), p, bytes, row_threads, rt::MorphingVertices::leave_to_morph);
    }
    // OpenMesh: `lod` Loop steps without moving the old points.
    OmMesh om;
    const OmMesh pristine = to_openmesh(terrain);
    std::size_t om_faces = 0;
    const double om_seconds = best_seconds(reps, [&] { om = pristine; }, [&] {
      OpenMesh::Subdivider::Uniform::LoopT<OmMesh> loop;
      loop.attach(om);
      loop(lod, false);
      loop.detach();
      om_faces = om.n_faces();
    });
    rows.push_back({{"suite", "tessellate"},
                    {"scenario", scenario},
                    {"variant", "openmesh_loop_no_update"},
                    {"base_triangles", base},
                    {"output_triangles", om_faces},
                    {"seconds", om_seconds},
                    {"output_triangles_per_s", double(om_faces) / om_seconds},
                    {"probeforge_speedup", ours_rate / (double(om_faces) / om_seconds)}});
    // OpenSubdiv Bfr: the triangle pattern at rate 2^lod, for every base face.
    const int rate = 1 << lod;
    std::vector<float> coords;
    std::vector<int> facets;
    std::size_t bfr_facets = 0;
    const double bfr_seconds = best_seconds(reps, nullptr, [&] {
      const osd::Bfr::Parameterization param(osd::Sdc::SCHEME_LOOP, 3);
      coords.clear();
      facets.clear();
      bfr_facets = 0;
      for (std::size_t f = 0; f < base; ++f) {
        osd::Bfr::Tessellation tess(param, rate);
        const std::size_t c0 = coords.size(), f0 = facets.size();
        coords.resize(c0 + 2 * std::size_t(tess.GetNumCoords()));
        facets.resize(f0 + 3 * std::size_t(tess.GetNumFacets()));
        tess.GetCoords(coords.data() + c0);
        tess.GetFacets(facets.data() + f0);
        tess.TransformFacetCoordIndices(facets.data() + f0, int(c0 / 2));
        bfr_facets += std::size_t(tess.GetNumFacets());
      }
    });
    rows.push_back({{"suite", "tessellate"},
                    {"scenario", scenario},
                    {"variant", "opensubdiv_bfr_pattern"},
                    {"base_triangles", base},
                    {"output_triangles", bfr_facets},
                    {"seconds", bfr_seconds},
                    {"output_triangles_per_s", double(bfr_facets) / bfr_seconds},
                    {"probeforge_speedup", ours_rate / (double(bfr_facets) / bfr_seconds)}});
  }

  // The talk's two scenarios, view-dependent: a camera 1.7 m above the terrain's middle,
  // everything visible, the edge target bisected to the output size.
  const double middle = 0.25 * std::sqrt(double(base) / 2);
  rt::TessellationCamera camera;
  camera.position = {middle, 3.2, middle};
  camera.pixels_per_radian = 1080 / 1.0471975511965976;  // 1080 lines, 60 degrees
  for (const double target : {600000.0, 1300000.0}) {
    rt::LodSettings lod;
    lod.max_displacement_m = 0.05f;
    std::vector<rt::TriangleTally> tallies;
    double lo = std::log(0.05), hi = std::log(1000.0);
    rt::TallyTotals totals;
    for (int i = 0; i < 40; ++i) {
      lod.target_edge_pixels = float(std::exp(0.5 * (lo + hi)));
      totals = rt::cull_and_tally(mesh, camera, lod, tallies);
      const double out = double(totals.indices / 3);
      if (std::fabs(out - target) < 0.01 * target) break;
      (out > target ? lo : hi) = std::log(lod.target_edge_pixels);
    }
    const double tally_one =
        best_seconds(reps, nullptr, [&] { totals = rt::cull_and_tally(mesh, camera, lod, tallies); });
    const double tally_all =
        threads > 1 ? best_seconds(reps, nullptr, [&] { totals = cull_and_tally_parts(mesh, camera, lod, tallies); })
                    : tally_one;
    std::map<std::uint32_t, std::size_t> per_lod;
    for (const auto& t : tallies) per_lod[t.lod] += 1;
    nlohmann::json lods = nlohmann::json::object();
    for (const auto& [l, n] : per_lod) lods[std::to_string(l)] = n;
    // Undisplaced too: the peers above displace nothing, so this is the like-for-like row;
    // and undisplaced on every thread (cull and tally too).
    // And the same with tessellate writing every grid vertex and morph writing over those of
    // the triangles that morph (MorphingVertices::write, the passes as the talk lists them):
    // what leaving them to morph saves, in the same run.
    // And the portable code (what a processor without AVX2 runs: the same bytes), whose
    // morph takes a triangle at a time where the fastest takes eight in lanes.
    struct Run {
      bool displaced;
      std::uint32_t threads;
      rt::MorphingVertices morphing;
      rt::TessellatePath path = rt::TessellatePath::fastest;
    };
    std::vector<Run> runs = {{false, 1, rt::MorphingVertices::leave_to_morph},
                             {false, 1, rt::MorphingVertices::write},
                             {false, 1, rt::MorphingVertices::leave_to_morph, rt::TessellatePath::portable},
                             {true, 1, rt::MorphingVertices::leave_to_morph}};
    if (threads > 1) runs.push_back({false, threads, rt::MorphingVertices::leave_to_morph});
    for (const auto& [displaced, row_threads, morphing, path] : runs) {
      const PassTimes p = run_passes(mesh, tallies, displaced ? displace : rt::Displacement{}, reps, path, row_threads,
                                     &yardstick, morphing);
      const double tally_seconds = row_threads > 1 ? tally_all : tally_one;
      const double out = double(p.indices / 3);
      const double bytes = double(pool_bytes(p.vertices, p.indices));
      rows.push_back({{"suite", "tessellate"},
                      {"scenario", "view_" + std::to_string(int(target / 1000)) + "k"},
                      {"variant", displaced                                 ? "probeforge_displaced"
                                  : row_threads > 1                         ? threaded
                                  : morphing == rt::MorphingVertices::write ? "probeforge_grid_then_morph"
                                  : path == rt::TessellatePath::portable    ? "probeforge_portable"
                                                                            : "probeforge"},
                      {"base_triangles", base},
                      {"target_edge_pixels", lod.target_edge_pixels},
                      {"output_triangles", p.indices / 3},
                      {"per_lod", lods},
                      {"seconds", tally_seconds + p.total()},
                      {"cull_and_tally_seconds", tally_seconds},
                      {"allocate_seconds", p.allocate},
                      {"setup_work_seconds", p.setup},
                      {"tessellate_seconds", p.tessellate},
                      {"morph_seconds", p.morph},
                      {"output_triangles_per_s", out / (tally_seconds + p.total())},
                      {"pool_bytes", bytes},
                      {"pool_mib", bytes / double(1 << 20)},
                      {"talk_pool_mib_for_1.3M", kTalkPoolMiB}});
      write_rates(rows.back(), p, bytes, row_threads, morphing);
    }
  }
  return rows;
}

}  // namespace probeforge::bake
