#include "probeforge/bake/tessellation_base_mesh.h"

#include <gtest/gtest.h>

#include <cmath>
#include <map>

#include "../support/temp_dir.h"
#include "../support/test_scenes.h"
#include "probeforge/bake/bake.h"
#include "probeforge/bake/error.h"
#include "probeforge/bake/gltf_builder.h"
#include "probeforge/bake/gltf_import.h"
#include "probeforge/bake/settings.h"
#include "probeforge/formats/file_io.h"
#include "probeforge/formats/manifest.h"
#include "probeforge/formats/validate.h"

using namespace probeforge::bake;
namespace formats = probeforge::formats;
using probeforge::testing::TempDir;

namespace {

const nlohmann::json kSine = {{"displacement", {{"procedural", "sine"}, {"amplitude_m", 0.05}, {"wavelength_m", 0.5}}}};

// A floor of n x m quads from (x0, y, z0) with irregular spacing (so positions are not on the
// 1/4096 m grid until snapped), under `material`; UVs along x and z.
int add_floor(GltfDocument& doc, int material, float x0, float y, float z0, int n, int m, float step,
              const Vec3d& translation = {0, 0, 0}) {
  std::vector<Vec3f> p;
  std::vector<float> uv;
  std::vector<std::uint32_t> idx;
  for (int j = 0; j <= m; ++j)
    for (int i = 0; i <= n; ++i) {
      p.push_back({x0 + step * float(i), y, z0 + step * float(j)});
      uv.insert(uv.end(), {float(i) / float(n), float(j) / float(m)});
    }
  for (int j = 0; j < m; ++j)
    for (int i = 0; i < n; ++i) {
      const std::uint32_t a = std::uint32_t(j * (n + 1) + i), b = a + 1, c = a + std::uint32_t(n + 1), d = c + 1;
      idx.insert(idx.end(), {a, c, b, b, c, d});
    }
  const int mesh = add_triangle_mesh(doc, "floor", p, idx, material);
  add_float_attribute(doc, mesh, "TEXCOORD_0", uv, 2);
  add_node(doc, "floor", mesh, translation);
  return mesh;
}

struct Baked {
  BakeResult result;
  std::vector<std::vector<std::byte>> files;
  std::vector<formats::ChunkView> chunks;
  std::uint32_t manifest_mask = 0;
};

Baked bake_doc(const GltfDocument& doc, const TempDir& dir) {
  write_glb(doc, dir / "scene.glb");
  std::vector<std::string> warnings;
  const BakeSettings s = parse_settings({{"scene", (dir / "scene.glb").string()}, {"quality", "draft"}, {"bounces", 0}},
                                        "test", dir.path(), warnings);
  Baked b;
  b.result = run_bake(s, BakeOptions{dir / "out", {}, {}});
  std::vector<std::byte> mbytes;
  EXPECT_TRUE(formats::read_file(dir / "out" / formats::kManifestFileName, mbytes));
  formats::Manifest m;
  EXPECT_TRUE(formats::read_manifest(mbytes, m));
  b.manifest_mask = m.channel_mask;
  b.files.resize(m.chunks.size());
  b.chunks.resize(m.chunks.size());
  for (std::size_t i = 0; i < m.chunks.size(); ++i) {
    EXPECT_TRUE(formats::read_file(dir / "out" / m.chunks[i].file_name, b.files[i]));
    EXPECT_TRUE(formats::read_chunk(b.files[i], {true}, b.chunks[i]));
  }
  formats::ValidationReport v;
  formats::validate_folder(dir / "out", v);
  EXPECT_TRUE(v.ok()) << v.problems.front().file << ": " << v.problems.front().section << ": "
                      << v.problems.front().message;
  return b;
}

std::string import_error(const GltfDocument& doc, Scene* out = nullptr) {
  TempDir dir;
  write_glb(doc, dir / "s.glb");
  try {
    Scene s = import_gltf(dir / "s.glb");
    std::vector<std::string> warnings;
    (void)displaced_materials(s, warnings);
    if (out) *out = std::move(s);
    return "";
  } catch (const Error& e) {
    return e.what();
  }
}

}  // namespace

TEST(TessellationBaseMesh, EachDisplacedTriangleIsInOneChunkAndSharedVerticesAgreeBitForBit) {
  // 40 x 8 quads of 0.2137 m, placed 10 km out by a node translation (world positions are
  // then doubles no float holds), straddle the chunk border at x = 157 x 64 = 10048 m; a
  // plain box stands beside them.
  GltfDocument doc = make_gltf_document();
  add_floor(doc, add_material(doc, "displaced", {0.5f, 0.5f, 0.5f, 1}, kSine), 0, 0.5f, 2, 40, 8, 0.2137f,
            {10040.0123, 0, 0});
  std::vector<Vec3f> p;
  std::vector<std::uint32_t> idx;
  append_box(p, idx, {10041, 0, 1}, {10042, 1, 2});
  add_node(doc, "box", add_triangle_mesh(doc, "box", p, idx, add_material(doc, "plain", {0.7f, 0.7f, 0.7f, 1})));
  TempDir dir;
  const Baked b = bake_doc(doc, dir);
  EXPECT_TRUE(b.manifest_mask & formats::kChannelDisplacement);
  std::size_t triangles = 0, chunks_with_mesh = 0;
  // Each vertex in the frame of chunk 157 (what a runtime near the border would use, adding
  // multiples of 64 m in float) -> how many chunks store it there.
  std::map<std::array<float, 3>, int> stored_in;
  for (const formats::ChunkView& c : b.chunks) {
    triangles += c.tess_triangles.size();
    if (c.tess_triangles.empty()) continue;
    ++chunks_with_mesh;
    EXPECT_TRUE(c.header.channel_mask & formats::kChannelDisplacement);
    ASSERT_EQ(c.tess_materials.size(), 1u);
    EXPECT_EQ(c.tess_materials[0].kind, formats::kTessSine);
    EXPECT_EQ(c.tess_materials[0].min_displacement_m, -0.05f);
    for (const formats::TessTriangle& t : c.tess_triangles) {
      // The centroid lies in this chunk.
      float cx = 0;
      for (std::uint32_t v : t.vertex) cx += c.tess_vertices[v].position_m[0] / 3;
      EXPECT_GE(cx, 0.0f);
      EXPECT_LT(cx, 64.0f);
    }
    const std::int32_t frame[3] = {157, 0, 0};
    for (const formats::TessVertex& v : c.tess_vertices) {
      std::array<float, 3> here{};
      for (int a = 0; a < 3; ++a)
        here[std::size_t(a)] = v.position_m[a] + 64.0f * float(c.info.coord[a] - frame[a]);
      stored_in[here] += 1;
      EXPECT_EQ(v.normal[1], 1.0f);
    }
  }
  EXPECT_EQ(triangles, 40u * 8u * 2u);  // the box's 12 are not displaced
  EXPECT_EQ(chunks_with_mesh, 2u);
  // The vertices along the border are in both chunks and both give the same point (9 along
  // z, more where two columns straddle it); none is stored at two different points.
  std::size_t shared = 0;
  for (const auto& [point, count] : stored_in) shared += count == 2;
  EXPECT_GE(shared, 9u);
  EXPECT_EQ(stored_in.size(), 41u * 9u);
  EXPECT_EQ(b.result.report["tessellation"]["triangles"].get<std::size_t>(), 640u);
  EXPECT_TRUE(b.result.report["plan"]["displacement"]["stored"].get<bool>());
}

TEST(TessellationBaseMesh, SceneWithoutDisplacedMaterialsWritesNoTessellationData) {
  TempDir dir;
  const Baked b = bake_doc(probeforge::testing::box_scene(), dir);
  EXPECT_FALSE(b.manifest_mask & formats::kChannelDisplacement);
  for (const formats::ChunkView& c : b.chunks) {
    EXPECT_TRUE(c.tess_triangles.empty() && c.tess_vertices.empty() && c.tess_materials.empty());
    EXPECT_FALSE(c.header.channel_mask & formats::kChannelDisplacement);
  }
  EXPECT_EQ(b.result.report["tessellation"]["triangles"].get<std::size_t>(), 0u);
  EXPECT_EQ(b.result.report["tessellation"]["forced_min_displacement_vertices"].get<std::size_t>(), 0u);
}

TEST(TessellationBaseMesh, HeightMapKeepsSixteenBitsItsRangeUvsAndColourLocks) {
  GltfDocument doc = make_gltf_document();
  // Texel values that differ only in their low byte: an 8-bit path would merge them.
  const std::vector<std::uint16_t> texels = {1000, 1001, 1002, 1003, 40000, 40001, 40002, 40003};
  const int texture = add_grey16_texture(doc, 4, 2, texels);
  const int material = add_material(doc, "height", {0.5f, 0.5f, 0.5f, 1},
                                    {{"displacement", {{"texture", texture}, {"scale_m", 0.2}, {"bias_m", -0.1}}}});
  const int mesh = add_floor(doc, material, 1, 0.5f, 1, 2, 2, 0.5f);
  std::vector<float> colors;
  for (int v = 0; v < 9; ++v) colors.insert(colors.end(), {v % 3 == 0 ? 0.0f : 1.0f, 1, 1});
  add_float_attribute(doc, mesh, "COLOR_0", colors, 3);
  Scene scene;
  ASSERT_EQ(import_error(doc, &scene), "");
  std::vector<std::string> warnings;
  const std::vector<DisplacedMaterial> materials = displaced_materials(scene, warnings);
  ASSERT_EQ(materials.size(), 1u);
  EXPECT_EQ(materials[0].heights, texels);
  EXPECT_EQ(materials[0].record.kind, formats::kTessHeightMap);
  EXPECT_FLOAT_EQ(materials[0].record.min_displacement_m, float(-0.1 + 0.2 * 1000 / 65535.0));
  EXPECT_FLOAT_EQ(materials[0].record.max_displacement_m, float(-0.1 + 0.2 * 40003 / 65535.0));
  TessellationStats stats;
  const auto chunks = build_tessellation_chunks(scene, materials, {}, {{0, 0, 0}}, stats);
  ASSERT_EQ(chunks.size(), 1u);
  const TessellationChunk& c = chunks.begin()->second;
  EXPECT_EQ(c.heights, texels);
  ASSERT_EQ(c.vertices.size(), 9u);
  // Vertices come in the order triangles first use them: match weights and UVs to positions
  // (column i at x = 1 + 0.5 i has u = i / 2, and column 0 is painted 0).
  for (const formats::TessVertex& v : c.vertices) {
    EXPECT_EQ(v.uv[0], v.position_m[0] - 1.0f) << v.position_m[0];
    EXPECT_EQ(v.uv[1], v.position_m[2] - 1.0f) << v.position_m[2];
    EXPECT_EQ(v.displacement_weight, v.position_m[0] == 1.0f ? 0.0f : 1.0f) << v.position_m[0];
  }
  EXPECT_EQ(stats.triangles, 8u);
}

TEST(TessellationBaseMesh, SliversAreFlaggedAndOutsideTrianglesCounted) {
  Scene s;
  s.source = "test";
  s.materials.push_back(Material{});
  s.materials[0].extras = kSine;
  s.primitives.push_back(Primitive{});
  auto tri = [&](const Vec3d& a, const Vec3d& b, const Vec3d& c) {
    const std::uint32_t base = std::uint32_t(s.positions.size());
    for (const Vec3d& p : {a, b, c}) {
      s.positions.push_back(p);
      s.normals.push_back({0, 2, 0});  // not unit: stored unit
      s.uvs.push_back({0, 0});
      s.color_red.push_back(1);
    }
    s.triangles.push_back({base, base + 1, base + 2});
    s.triangle_primitive.push_back(0);
    s.primitives[0].vertex_count += 3;
    s.primitives[0].triangle_count += 1;
  };
  tri({0, 0, 0}, {0, 0, 1}, {1, 0, 0});         // fine
  tri({0, 0, 0}, {0, 0, 0.001}, {10, 0, 0});    // needle
  tri({0, 0, 0}, {0.5, 0, 0.001}, {1, 0, 0});   // cap
  tri({2, 0, 2}, {2, 0, 2}, {3, 0, 2});         // degenerate
  tri({70, 0, 0}, {71, 0, 0}, {70, 0, 1});      // in chunk 1, not baked
  std::vector<std::string> warnings;
  const std::vector<DisplacedMaterial> materials = displaced_materials(s, warnings);
  TessellationStats stats;
  const auto chunks = build_tessellation_chunks(s, materials, {}, {{0, 0, 0}}, stats);
  ASSERT_EQ(chunks.size(), 1u);
  const auto& t = chunks.begin()->second.triangles;
  ASSERT_EQ(t.size(), 4u);
  EXPECT_EQ(t[0].flags, 0);
  EXPECT_NEAR(t[0].waste_factor, std::sqrt(3.0) * 2 / (4 * 0.5), 1e-5);  // right isosceles: Lmax^2 = 2, area 1/2
  EXPECT_EQ(t[3].waste_factor, 0.0f);                                  // degenerate
  EXPECT_EQ(t[1].flags, formats::kTessNeedle);
  EXPECT_EQ(t[2].flags, formats::kTessCap);
  EXPECT_EQ(t[3].flags, formats::kTessDegenerate);
  EXPECT_EQ(stats.outside_baked_chunks, 1u);
  EXPECT_EQ(chunks.begin()->second.vertices[0].normal[1], 1.0f);
}

TEST(TessellationBaseMesh, ForcedMinDisplacementMovesDisplacedVerticesByTheirWeight) {
  Scene s;
  s.materials = {Material{}, Material{}};
  s.materials[0].extras = kSine;
  s.positions = {{0, 1, 0}, {1, 1, 0}, {0, 1, 1}, {5, 1, 5}, {6, 1, 5}, {5, 1, 6}};
  s.normals.assign(6, Vec3f{0, 1, 0});
  s.uvs.assign(6, Vec2f{0, 0});
  s.color_red = {1, 0.5f, 0, 1, 1, 1};
  s.triangles = {{0, 1, 2}, {3, 4, 5}};
  s.triangle_primitive = {0, 1};
  Primitive displaced, plain;
  displaced.material = 0, displaced.first_vertex = 0, displaced.vertex_count = 3, displaced.triangle_count = 1;
  plain.material = 1, plain.first_vertex = 3, plain.vertex_count = 3, plain.first_triangle = 1, plain.triangle_count = 1;
  s.primitives = {displaced, plain};
  std::vector<std::string> warnings;
  const std::vector<DisplacedMaterial> materials = displaced_materials(s, warnings);
  EXPECT_EQ(force_min_displacement(s, materials), 2u);  // the locked vertex stays
  EXPECT_DOUBLE_EQ(s.positions[0][1], 1 - double(0.05f));
  EXPECT_DOUBLE_EQ(s.positions[1][1], 1 - 0.5 * double(0.05f));
  EXPECT_DOUBLE_EQ(s.positions[2][1], 1.0);  // weight 0: locked
  for (std::size_t v = 3; v < 6; ++v) EXPECT_EQ(s.positions[v][1], 1.0);
}

TEST(TessellationBaseMesh, BadDescriptionsNameTheFileAndMaterial) {
  auto error_for = [](const nlohmann::json& displacement) {
    GltfDocument doc = make_gltf_document();
    add_floor(doc, add_material(doc, "ground", {1, 1, 1, 1}, {{"displacement", displacement}}), 0, 0, 0, 1, 1, 1);
    return import_error(doc);
  };
  const std::vector<std::pair<nlohmann::json, std::string>> cases = {
      {{{"procedural", "sine"}, {"texture", 0}}, "exactly one of"},
      {{{"amplitude_m", 0.1}}, "exactly one of"},
      {{{"procedural", "noise"}, {"amplitude_m", 0.1}, {"wavelength_m", 1}}, "must be \"sine\""},
      {{{"procedural", "sine"}, {"amplitude_m", 2}, {"wavelength_m", 1}}, "amplitude_m must lie in (0, 1]"},
      {{{"procedural", "sine"}, {"amplitude_m", 0.1}, {"wavelength_m", -1}}, "wavelength_m must be positive"},
      {{{"procedural", "sine"}, {"amplitude_m", "big"}, {"wavelength_m", 1}}, "amplitude_m must be a number"},
      {{{"procedural", "sine"}, {"wavelength_m", 1}}, "amplitude_m is missing"},
      {{{"texture", 3}, {"scale_m", 0.1}, {"bias_m", 0}}, "displacement.texture must be the index"},
      {"flat", "must be an object"},
  };
  for (const auto& [displacement, expected] : cases) {
    const std::string e = error_for(displacement);
    EXPECT_NE(e.find(expected), std::string::npos) << displacement.dump() << " -> " << e;
    EXPECT_NE(e.find("material 0"), std::string::npos) << e;
    EXPECT_NE(e.find("s.glb"), std::string::npos) << e;
  }
}
