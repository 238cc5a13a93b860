// The base meshes of baked chunks as one tessellator mesh: a displaced floor straddling a
// chunk border 10 km out is gathered, tessellated from a camera above the border, morphed and
// displaced, and comes out watertight; the material displacement follows FORMAT.md.
#include "probeforge/runtime/tessellation_chunks.h"
#include "probeforge/runtime/displaced_surface_query.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <map>
#include <random>
#include <set>

#include "../support/temp_dir.h"
#include "probeforge/bake/bake.h"
#include "probeforge/bake/gltf_builder.h"
#include "probeforge/bake/settings.h"
#include "probeforge/formats/file_io.h"
#include "probeforge/formats/manifest.h"
#include "probeforge/runtime/tessellation_allocate.h"
#include "probeforge/runtime/tessellation_morph.h"

using namespace probeforge;
using namespace probeforge::runtime;
using probeforge::testing::TempDir;

namespace {

constexpr double kAmplitude = 0.05, kWavelength = 0.75;
constexpr double kX0 = 10040, kStep = 0.25;  // the floor: x in [10040, 10050], z in [2, 4]
constexpr int kNx = 40, kNz = 8;

// Bakes the floor (border vertices painted 0: locked) and returns every chunk file's bytes.
std::vector<std::vector<std::byte>> bake_floor(const TempDir& dir) {
  bake::GltfDocument doc = bake::make_gltf_document();
  const int material = bake::add_material(
      doc, "ground", {0.5f, 0.5f, 0.5f, 1},
      {{"displacement", {{"procedural", "sine"}, {"amplitude_m", kAmplitude}, {"wavelength_m", kWavelength}}}});
  std::vector<bake::Vec3f> p;
  std::vector<float> colors;
  std::vector<std::uint32_t> idx;
  for (int j = 0; j <= kNz; ++j)
    for (int i = 0; i <= kNx; ++i) {
      p.push_back({float(kStep * i), 0.5f, float(2 + kStep * j)});
      colors.insert(colors.end(), {(i == 0 || j == 0 || i == kNx || j == kNz) ? 0.0f : 1.0f, 1, 1});
    }
  for (int j = 0; j < kNz; ++j)
    for (int i = 0; i < kNx; ++i) {
      const std::uint32_t a = std::uint32_t(j * (kNx + 1) + i), b = a + 1, c = a + std::uint32_t(kNx + 1), d = c + 1;
      idx.insert(idx.end(), {a, c, b, b, c, d});
    }
  const int mesh = bake::add_triangle_mesh(doc, "floor", p, idx, material);
  bake::add_float_attribute(doc, mesh, "COLOR_0", colors, 3);
  bake::add_node(doc, "floor", mesh, {kX0, 0, 0});
  bake::write_glb(doc, dir / "scene.glb");
  std::vector<std::string> warnings;
  const bake::BakeSettings s = bake::parse_settings(
      {{"scene", (dir / "scene.glb").string()}, {"quality", "draft"}, {"bounces", 0}}, "test", dir.path(), warnings);
  bake::run_bake(s, bake::BakeOptions{dir / "out", {}, {}});
  std::vector<std::byte> mbytes;
  EXPECT_TRUE(formats::read_file(dir / "out" / formats::kManifestFileName, mbytes));
  formats::Manifest m;
  EXPECT_TRUE(formats::read_manifest(mbytes, m));
  std::vector<std::vector<std::byte>> files(m.chunks.size());
  for (std::size_t i = 0; i < m.chunks.size(); ++i)
    EXPECT_TRUE(formats::read_file(dir / "out" / m.chunks[i].file_name, files[i]));
  return files;
}

using Point = std::array<float, 3>;

// Per base edge (by merged vertex ids), per triangle holding it, the output points on it.
using EdgePoints = std::map<std::pair<std::uint32_t, std::uint32_t>, std::map<std::uint32_t, std::set<Point>>>;

EdgePoints points_on_base_edges(const TessellationBaseMesh& base, const std::vector<formats::SubdVertex>& vertices) {
  const TessellationMesh mesh = base.view();
  EdgePoints on_edge;
  for (const formats::SubdVertex& sv : vertices) {
    const formats::SubdVertexValue v = formats::decode_subd_vertex(sv);
    const float w[3] = {v.u, v.v, 1.0f - v.u - v.v};
    const Point q = subd_position(mesh, sv);
    for (int k = 0; k < 3; ++k) {
      if (w[(k + 2) % 3] != 0.0f) continue;  // on edge k (corner k to k + 1)?
      std::uint32_t a = base.indices[3 * v.base_triangle + std::uint32_t(k)];
      std::uint32_t b = base.indices[3 * v.base_triangle + std::uint32_t((k + 1) % 3)];
      if (b < a) std::swap(a, b);
      on_edge[{a, b}][v.base_triangle].insert(q);
    }
  }
  return on_edge;
}

// Runs the five passes; returns the pool's vertices.
std::vector<formats::SubdVertex> run_passes(const TessellationBaseMesh& base, const TessellationCamera& camera,
                                            const LodSettings& lod, std::vector<TriangleTally>& tallies,
                                            TallyTotals& totals, const TessellationMesh* override_mesh = nullptr) {
  const TessellationMesh mesh = override_mesh ? *override_mesh : base.view();
  const Displacement displace = [&](std::uint32_t t, float u, float v, const Point& p) {
    return material_displacement(base, t, u, v, p);
  };
  totals = cull_and_tally(mesh, camera, lod, tallies);
  const PoolAllocation a = allocate_pools(tallies, {1u << 22, 3u << 22});
  EXPECT_EQ(a.dropped, 0u);
  std::vector<formats::SubdVertex> vertices(a.vertices_used);
  std::vector<std::uint32_t> indices(a.indices_used);
  tessellate(mesh, tallies, a, setup_work(tallies, a), displace, vertices, indices);
  morph(mesh, tallies, a, displace, vertices);
  return vertices;
}

}  // namespace

TEST(TessellationChunks, AFloorAcrossAChunkBorderTessellatesWatertightAndDisplacedAsSpecified) {
  TempDir dir;
  const std::vector<std::vector<std::byte>> files = bake_floor(dir);
  std::vector<formats::ChunkView> views(files.size());
  std::vector<const formats::ChunkView*> pointers;
  for (std::size_t i = 0; i < files.size(); ++i) {
    ASSERT_TRUE(formats::read_chunk(files[i], {true}, views[i]));
    pointers.push_back(&views[i]);
  }
  const std::array<std::int32_t, 3> frame{157, 0, 0};  // the border is at x = 0 in this frame
  const TessellationBaseMesh base = gather_tessellation_base_mesh(pointers, frame);
  EXPECT_EQ(base.chunks, 2u);
  EXPECT_EQ(base.indices.size(), std::size_t(3 * 2 * kNx * kNz));
  EXPECT_EQ(base.positions.size(), std::size_t((kNx + 1) * (kNz + 1)));  // the border column merged
  EXPECT_EQ(base.merged_vertices, std::size_t(kNz + 1));
  ASSERT_EQ(base.materials.size(), 1u);

  const TessellationMesh mesh = base.view();
  // Above the border, looking along +x and down: LODs from 7 near to 0 far, all fractional.
  const TessellationCamera camera = perspective_camera({-0.3, 1.2, 3}, {1, -0.6, 0.05}, 90, 16.0 / 9.0, 1080);
  LodSettings lod;
  lod.max_displacement_m = max_material_displacement(base);
  std::vector<TriangleTally> tallies;
  TallyTotals totals;
  const std::vector<formats::SubdVertex> vertices = run_passes(base, camera, lod, tallies, totals);
  ASSERT_GT(totals.visible, 100u);

  // Watertight: on every base edge two visible triangles share, both put exactly the same
  // points (displaced and morphed, compared by bits); inside a triangle its own grid closes.
  // Base edges only one triangle has lie on the floor's border, locked: undisplaced.
  const EdgePoints on_edge = points_on_base_edges(base, vertices);
  const float x_lo = float(kX0 - 157 * 64.0), x_hi = float(kX0 + kStep * kNx - 157 * 64.0);
  auto on_border = [&](const Point& q) { return q[0] == x_lo || q[0] == x_hi || q[2] == 2.0f || q[2] == 4.0f; };
  std::size_t shared = 0, border = 0, across_chunks = 0;
  for (const auto& [edge, sides] : on_edge) {
    ASSERT_LE(sides.size(), 2u);
    if (sides.size() == 2) {
      ++shared;
      EXPECT_EQ(sides.begin()->second, std::next(sides.begin())->second)
          << "a crack on the edge " << edge.first << "-" << edge.second;
      across_chunks += base.positions[edge.first][0] == 0.0f && base.positions[edge.second][0] == 0.0f;
      continue;
    }
    ++border;
    for (const Point& q : sides.begin()->second) {
      EXPECT_EQ(q[1], 0.5f);  // locked border: not displaced
      EXPECT_TRUE(on_border(q) || totals.culled_frustum + totals.culled_backface > 0);
    }
  }
  EXPECT_GT(shared, 100u);
  EXPECT_GT(border, 0u);
  EXPECT_GT(across_chunks, 0u);  // edges along the chunk border, one triangle from each chunk

  // Displacement as FORMAT.md says: at base corners (exact vertex values) the sine of the
  // world x and z times the weight, along +Y.
  double largest = 0;
  std::size_t corners = 0;
  for (std::size_t i = 0; i < vertices.size(); ++i) {
    const formats::SubdVertexValue v = formats::decode_subd_vertex(vertices[i]);
    largest = std::max(largest, std::fabs(double(v.displacement_m[1])));
    EXPECT_EQ(v.displacement_m[0], 0.0f);
    EXPECT_EQ(v.displacement_m[2], 0.0f);
    if (v.u != 1.0f) continue;
    const Point p = base_position(mesh, v.base_triangle, v.u, v.v);
    const double x = double(p[0]) + 157 * 64.0, z = double(p[2]);
    const bool locked = on_border(p);
    const double expected = locked ? 0 : kAmplitude * std::sin(6.283185307179586 * x / kWavelength) *
                                             std::sin(6.283185307179586 * z / kWavelength);
    EXPECT_NEAR(v.displacement_m[1], expected, 2.0 / 32767) << x << " " << z;  // the SubD's 1/32767 m step
    ++corners;
  }
  EXPECT_GT(corners, 50u);
  EXPECT_GT(largest, 0.03);
  EXPECT_LE(largest, kAmplitude + 1e-4);
}

// A flagged sliver and its neighbours: without the cap the sliver takes its long edge's LOD;
// with it, its edges (shared ones included, from both sides) stop at sliver_max_lod, fewer
// vertices come out, and shared edges still agree bit for bit.
TEST(TessellationChunks, FlaggedSliversAreCappedAndStayCrackFree) {
  formats::ChunkData c = formats::make_empty_chunk(std::array<std::int32_t, 3>{0, 0, 0}.data(), 1);
  c.channel_mask = formats::kChannelDisplacement;
  const formats::TessMaterial sine = formats::sine_tess_material(0.02f, 0.3f);
  c.tess_materials = {sine};
  // A 4 x 1 strip of 1 m quads at z in [0, 1] plus a needle on top of its middle edge: the
  // needle's apex 2 mm above z = 1.
  for (int i = 0; i <= 4; ++i)
    for (int j = 0; j <= 1; ++j) {
      formats::TessVertex v{};
      v.position_m[0] = float(i);
      v.position_m[2] = float(j);
      v.normal[1] = 1;
      v.displacement_weight = 1;
      c.tess_vertices.push_back(v);
    }
  formats::TessVertex apex{};
  apex.position_m[0] = 2;
  apex.position_m[2] = 1 + 2.0f / 4096;
  apex.normal[1] = 1;
  apex.displacement_weight = 1;
  c.tess_vertices.push_back(apex);  // vertex 10
  for (std::uint32_t i = 0; i < 4; ++i) {
    const std::uint32_t a = 2 * i, b = a + 2, d = a + 1, e = b + 1;  // (i, 0), (i + 1, 0), (i, 1), (i + 1, 1)
    c.tess_triangles.push_back({{a, d, b}, 0, 0, 2});
    c.tess_triangles.push_back({{b, d, e}, 0, 0, 2});
  }
  // The needle: (1, 1), the apex, (2, 1); it shares the strip's edge (1, 1)-(2, 1).
  c.tess_triangles.push_back({{3, 10, 5}, 0, formats::kTessNeedle, 900});
  const std::vector<std::byte> file = formats::encode_chunk(c);
  formats::ChunkView view;
  ASSERT_TRUE(formats::read_chunk(file, {true}, view)) << formats::read_chunk(file, {true}, view).message;
  const formats::ChunkView* views[] = {&view};
  const TessellationBaseMesh base = gather_tessellation_base_mesh(views, {0, 0, 0});
  ASSERT_EQ(base.capped_edges.size(), 27u);
  // The needle's three edges, and the strip triangle sharing (1, 1)-(2, 1), are capped.
  std::size_t capped = 0;
  for (std::uint8_t e : base.capped_edges) capped += e;
  EXPECT_EQ(capped, 4u);

  const TessellationCamera camera = perspective_camera({2, 0.4, 1.2}, {0, -1, -0.2}, 90, 16.0 / 9.0, 1080);
  LodSettings lod;
  lod.max_displacement_m = 0.02f;
  std::vector<TriangleTally> capped_tallies, free_tallies;
  TallyTotals capped_totals, free_totals;
  const std::vector<formats::SubdVertex> with_cap = run_passes(base, camera, lod, capped_tallies, capped_totals);
  TessellationMesh uncapped = base.view();
  uncapped.capped_edges = nullptr;
  const std::vector<formats::SubdVertex> without = run_passes(base, camera, lod, free_tallies, free_totals, &uncapped);
  ASSERT_TRUE(capped_tallies[8].visible);
  EXPECT_GT(free_tallies[8].lod, lod.sliver_max_lod);
  EXPECT_LE(capped_tallies[8].lod, lod.sliver_max_lod);
  EXPECT_GT(capped_totals.sliver_capped, 0u);
  EXPECT_LT(with_cap.size(), without.size());
  for (const auto& [edge, sides] : points_on_base_edges(base, with_cap)) {
    if (sides.size() == 2) {
      EXPECT_EQ(sides.begin()->second, std::next(sides.begin())->second) << "a crack on " << edge.first << "-" << edge.second;
    }
  }
}

TEST(TessellationChunks, HeightMapsSampleTexelCentresExactlyAndRepeat) {
  TessellationBaseMesh m;
  m.positions = {{0, 0, 0}, {1, 0, 0}, {0, 0, 1}};
  m.normals = {{0, 1, 0}, {0, 1, 0}, {0, 1, 0}};
  m.weights = {{1}, {1}, {0.5f}};
  // Texel centres of a 4 x 2 map: (i + 0.5) / 4, (j + 0.5) / 2; the third vertex wraps by one
  // whole map in u (the same texel as u - 1).
  m.uvs = {{0.125f, 0.25f}, {0.625f, 0.75f}, {1.375f, 0.25f}};
  m.indices = {0, 1, 2};
  m.triangle_material = {0};
  m.triangle_flags = {0};
  formats::TessMaterial h{};
  h.kind = formats::kTessHeightMap;
  h.map_width = 4;
  h.map_height = 2;
  h.scale_m = 0.5f;
  h.bias_m = -0.25f;
  h.min_displacement_m = -0.25f;
  h.max_displacement_m = 0.25f;
  m.materials = {h};
  m.heights = {0, 13107, 26214, 39321, 52428, 65535, 100, 200};
  const TessellationMesh view = m.view();
  auto height_at_corner = [&](int k) {
    const float u = k == 0 ? 1.0f : 0.0f, v = k == 1 ? 1.0f : 0.0f;
    return material_displacement(m, 0, u, v, base_position(view, 0, u, v))[1];
  };
  EXPECT_FLOAT_EQ(height_at_corner(0), float(-0.25 + 0.5 * 0 / 65535.0));       // texel (0, 0)
  EXPECT_FLOAT_EQ(height_at_corner(1), float(-0.25 + 0.5 * 100 / 65535.0));     // texel (2, 1)
  EXPECT_FLOAT_EQ(height_at_corner(2), float(0.5 * (-0.25 + 0.5 * 13107 / 65535.0)));  // texel (1, 0), weight 0.5
  // Halfway between texels (0, 0) and (1, 0): their mean, bilinear.
  m.uvs[1] = {0.25f, 0.25f};
  EXPECT_NEAR(material_displacement(m, 0, 0.0f, 1.0f, base_position(view, 0, 0, 1))[1],
              -0.25 + 0.5 * 6553.5 / 65535.0, 1e-6);
  // Out of range: a bad triangle displaces nothing.
  EXPECT_EQ(material_displacement(m, 5, 0.3f, 0.3f, {0, 0, 0}), (Point{0, 0, 0}));
}

TEST(TessellationChunks, PerspectiveCameraPlanesKeepWhatIsInFrontAndCullWhatIsBehind) {
  const TessellationCamera c = perspective_camera({0, 0, 0}, {0, 0, -1}, 90, 1, 1000);
  auto inside = [&](double x, double y, double z) {
    for (const auto& p : c.frustum)
      if (p[0] * x + p[1] * y + p[2] * z + p[3] < 0) return false;
    return true;
  };
  EXPECT_TRUE(inside(0, 0, -5));
  EXPECT_TRUE(inside(4.9, 4.9, -5));   // inside the 45-degree half angles
  EXPECT_FALSE(inside(5.1, 0, -5));
  EXPECT_FALSE(inside(0, -5.1, -5));
  EXPECT_FALSE(inside(0, 0, 5));       // behind
  EXPECT_FALSE(inside(0, 0, -0.005));  // nearer than the 1 cm near plane
  EXPECT_NEAR(c.pixels_per_radian, 1000 / (3.14159265358979 / 2), 1e-6);
  // Straight down still gives a usable frame.
  const TessellationCamera down = perspective_camera({0, 10, 0}, {0, -1, 0}, 60, 1.5, 720);
  for (const auto& p : down.frustum)
    for (double x : p) EXPECT_TRUE(std::isfinite(x));
  EXPECT_GT(down.frustum[4][1] * 0 + down.frustum[4][3] + down.frustum[4][1] * 0.0, -100);  // near plane finite
}

// The collision query on a sine-displaced floor: the point is the displaced surface's, the
// normal the analytic one of y = A sin(kx) sin(kz); locked vertices keep the base surface;
// nonsense in gives ok = false, rounding just outside the triangle is clamped.
TEST(TessellationChunks, DisplacedSurfaceQueryGivesThePointAndTheAnalyticNormal) {
  TessellationBaseMesh m;
  m.positions = {{0, 0, 0}, {0, 0, 1}, {1, 0, 0}, {1, 0, 1}};
  m.normals.assign(4, {0, 1, 0});
  m.uvs.assign(4, {0, 0});
  m.weights.assign(4, {1});
  m.indices = {0, 1, 2, 2, 1, 3};  // counter-clockwise seen from +Y
  m.triangle_material = {0, 0};
  m.triangle_flags = {0, 0};
  const formats::TessMaterial sine = formats::sine_tess_material(0.05f, 0.75f);
  m.materials = {sine};
  const double k = 6.283185307179586 / 0.75, a = 0.05;
  for (std::uint32_t t = 0; t < 2; ++t)
    for (float u = 0.05f; u < 0.95f; u += 0.11f)
      for (float v = 0.05f; u + v < 0.95f; v += 0.13f) {
        const DisplacedSurfacePoint q = displaced_surface_point(m, t, u, v);
        ASSERT_TRUE(q.ok);
        const double x = q.position[0], z = q.position[2];
        EXPECT_NEAR(q.position[1], a * std::sin(k * x) * std::sin(k * z), 1e-6);
        const double gx = a * k * std::cos(k * x) * std::sin(k * z), gz = a * k * std::sin(k * x) * std::cos(k * z);
        const double l = std::sqrt(gx * gx + 1 + gz * gz);
        EXPECT_NEAR(q.normal[0], -gx / l, 2e-3) << x << " " << z;
        EXPECT_NEAR(q.normal[1], 1 / l, 2e-3);
        EXPECT_NEAR(q.normal[2], -gz / l, 2e-3);
      }
  // Just outside (a ray's rounding): clamped onto the edge, still a point of the surface.
  const DisplacedSurfacePoint edge = displaced_surface_point(m, 0, -1e-6f, 0.5f);
  EXPECT_TRUE(edge.ok);
  EXPECT_TRUE(std::isfinite(edge.normal[0]) && std::isfinite(edge.normal[1]) && std::isfinite(edge.normal[2]));
  EXPECT_FALSE(displaced_surface_point(m, 2, 0.3f, 0.3f).ok);
  EXPECT_FALSE(displaced_surface_point(m, 0, std::nanf(""), 0.3f).ok);
  // Locked everywhere: the base plane and its normal.
  m.weights.assign(4, {0});
  const DisplacedSurfacePoint flat = displaced_surface_point(m, 1, 0.2f, 0.3f);
  EXPECT_EQ(flat.position[1], 0.0f);
  EXPECT_NEAR(flat.normal[1], 1.0f, 1e-6);
}

// PN triangles: flat where the normals are the face's, closer to the sphere than the flat
// mesh on an octahedron with radial normals, and still crack-free under tessellation and
// morphing (every edge of the closed octahedron gets the same points from both sides).
TEST(TessellationChunks, PnTrianglesAreFlatOnFlatMeshesRoundOnSpheresAndCrackFree) {
  TessellationBaseMesh flat;
  flat.positions = {{0, 0, 0}, {0, 0, 1}, {1, 0, 0}};
  flat.normals.assign(3, {0, 1, 0});
  flat.indices = {0, 1, 2};
  flat.pn_triangles = true;
  TessellationMesh linear = flat.view();
  linear.pn_triangles = false;
  for (float u = 0.1f; u < 0.9f; u += 0.1f)
    for (float v = 0.05f; u + v < 0.95f; v += 0.1f) {
      const Point a = base_position(flat.view(), 0, u, v), b = base_position(linear, 0, u, v);
      for (int c = 0; c < 3; ++c) EXPECT_NEAR(a[std::size_t(c)], b[std::size_t(c)], 1e-6);
    }

  TessellationBaseMesh octa;
  octa.positions = {{1, 0, 0}, {-1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}, {0, 0, -1}};
  octa.normals = octa.positions;  // radial, unit
  octa.uvs.assign(6, {0, 0});
  octa.weights.assign(6, {0});  // no displacement: the base surface alone
  octa.indices = {0, 2, 4, 2, 1, 4, 1, 3, 4, 3, 0, 4, 2, 0, 5, 1, 2, 5, 3, 1, 5, 0, 3, 5};  // outward
  octa.triangle_material.assign(8, 0);
  octa.triangle_flags.assign(8, 0);
  formats::TessMaterial none{};
  none.kind = formats::kTessSine;
  none.wavelength_m = 1;
  octa.materials = {none};
  octa.pn_triangles = true;
  TessellationMesh plain = octa.view();
  plain.pn_triangles = false;
  double pn_error = 0, flat_error = 0;
  int samples = 0;
  for (std::uint32_t t = 0; t < 8; ++t)
    for (float u = 0.1f; u < 0.9f; u += 0.1f)
      for (float v = 0.1f; u + v < 0.9f; v += 0.1f) {
        auto radius = [](const Point& p) { return std::sqrt(double(p[0]) * p[0] + double(p[1]) * p[1] + double(p[2]) * p[2]); };
        pn_error += std::fabs(radius(base_position(octa.view(), t, u, v)) - 1);
        flat_error += std::fabs(radius(base_position(plain, t, u, v)) - 1);
        ++samples;
      }
  EXPECT_LT(pn_error, 0.5 * flat_error) << pn_error / samples << " vs " << flat_error / samples;

  const TessellationCamera camera = perspective_camera({0.3, 0.4, 3}, {0, 0, -1}, 90, 1, 1080);
  LodSettings lod;
  lod.max_displacement_m = 0;
  std::vector<TriangleTally> tallies;
  TallyTotals totals;
  const std::vector<formats::SubdVertex> vertices = run_passes(octa, camera, lod, tallies, totals);
  ASSERT_GT(totals.visible, 2u);
  std::size_t shared = 0;
  for (const auto& [edge, sides] : points_on_base_edges(octa, vertices))
    if (sides.size() == 2) {
      ++shared;
      EXPECT_EQ(sides.begin()->second, std::next(sides.begin())->second) << "a crack on " << edge.first << "-" << edge.second;
    }
  EXPECT_GT(shared, 2u);
  // The tessellated points do lie on the PN surface, off the flat one.
  float most_off_flat = 0, largest_radius = 0;
  for (const formats::SubdVertex& sv : vertices) {
    const Point p = subd_position(octa.view(), sv);
    most_off_flat = std::max(most_off_flat, std::fabs(p[0]) + std::fabs(p[1]) + std::fabs(p[2]));  // 1 on the faces
    largest_radius = std::max(largest_radius, std::sqrt(p[0] * p[0] + p[1] * p[1] + p[2] * p[2]));
  }
  EXPECT_GT(most_off_flat, 1.15f);
  EXPECT_LT(largest_radius, 1.05f);
}

// Shadow passes draw the base mesh at its least displacement, like the bake's probes see it.
TEST(TessellationChunks, ForcedMinDisplacementPositionsForShadowPasses) {
  TessellationBaseMesh m;
  m.positions = {{0, 1, 0}, {1, 1, 0}, {0, 1, 1}};
  m.normals.assign(3, {0, 1, 0});
  m.uvs.assign(3, {0, 0});
  m.weights = {{1}, {0.5f}, {0}};
  m.indices = {0, 2, 1};
  m.triangle_material = {0};
  const formats::TessMaterial sine = formats::sine_tess_material(0.05f, 1.0f);
  m.materials = {sine};
  const std::vector<Point> forced = forced_min_displacement_positions(m);
  ASSERT_EQ(forced.size(), 3u);
  EXPECT_FLOAT_EQ(forced[0][1], 1 - 0.05f);
  EXPECT_FLOAT_EQ(forced[1][1], 1 - 0.025f);
  EXPECT_EQ(forced[2][1], 1.0f);  // locked
  EXPECT_EQ(forced[0][0], 0.0f);
}

// The sine material's sine is a polynomial of its own (no libm sinf): it must be the sine
// rounded to float, give or take the polynomial's 1e-11, at every phase and far from the
// origin (t = x / wavelength for x kilometres out), and odd and periodic as the sine is.
TEST(TessellationChunks, SineOfTurnsIsTheSineToHalfAFloatUlp) {
  std::mt19937_64 rng(9);
  std::uniform_real_distribution<double> near(-3, 3), far(-5000, 5000);
  double worst_ulps = 0;
  auto check = [&](double t) {
    const double frac = t - std::floor(t);
    const double exact = std::sin(6.283185307179586 * frac);
    const float got = sine_of_turns(t);
    const double ulp = std::max(double(std::nextafter(float(std::fabs(exact)), 2.0f) - float(std::fabs(exact))), 1e-45);
    const double off = std::fabs(double(got) - exact);
    worst_ulps = std::max(worst_ulps, (off - 1e-11) / ulp);
    ASSERT_LE(off, 0.5 * ulp + 1e-11) << "t " << t << " got " << got << " sine " << exact;
  };
  for (int i = 0; i < 2000000; ++i) check(i % 2 ? near(rng) : far(rng));
  for (int q = -8; q <= 8; ++q)  // quarter turns and their neighbours
    for (double d : {0.0, 1e-12, -1e-12, 1e-7, -1e-7}) check(q * 0.25 + d);
  EXPECT_EQ(sine_of_turns(0.25), 1.0f);
  EXPECT_EQ(sine_of_turns(0.75), -1.0f);
  EXPECT_EQ(sine_of_turns(0.0), 0.0f);
  EXPECT_EQ(sine_of_turns(0.5), 0.0f);
  for (double t : {0.1, 0.37, 0.62, 0.9}) {
    EXPECT_EQ(sine_of_turns(-t), -sine_of_turns(t)) << t;
    EXPECT_EQ(sine_of_turns(t + 1024), sine_of_turns(t)) << t;
  }
  std::printf("sine_of_turns: worst %.3f float ulps past the polynomial's 1e-11\n", worst_ulps);
}
