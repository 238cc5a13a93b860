#include "probeforge/bake/gltf_import.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "../support/temp_dir.h"
#include "../support/test_scenes.h"
#include "probeforge/bake/error.h"
#include "probeforge/bake/gltf_builder.h"

using namespace probeforge::bake;
using probeforge::testing::box_scene;
using probeforge::testing::TempDir;

namespace {

// Imports `doc` written as .glb; returns the error message, or "" when it imported.
std::string import_error(const GltfDocument& doc, Scene* out = nullptr, const char* name = "scene.glb") {
  TempDir dir;
  write_glb(doc, dir / name);
  try {
    Scene s = import_gltf(dir / name);
    if (out) *out = std::move(s);
    return "";
  } catch (const Error& e) {
    return e.what();
  }
}

void expect_error(const GltfDocument& doc, const std::string& fragment) {
  const std::string message = import_error(doc);
  EXPECT_NE(message.find("scene.glb: "), std::string::npos) << "no file name in: " << message;
  EXPECT_NE(message.find(fragment), std::string::npos) << "expected \"" << fragment << "\" in: " << message;
}

// A document whose one mesh has explicit raw indices of a given component type.
GltfDocument indexed_triangle(int component_type, const std::vector<std::uint32_t>& indices) {
  GltfDocument doc = make_gltf_document();
  const std::vector<Vec3f> p = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {1, 1, 0}};
  const int mesh = add_triangle_mesh(doc, "quad", p, {0, 1, 2, 2, 1, 3});
  std::vector<std::uint8_t> raw;
  for (std::uint32_t i : indices) {
    const int bytes = component_type == 5121 ? 1 : component_type == 5123 ? 2 : 4;
    for (int b = 0; b < bytes; ++b) raw.push_back(std::uint8_t(i >> (8 * b)));
  }
  const int view = add_buffer_view(doc, raw.data(), raw.size());
  doc.json["accessors"].push_back({{"bufferView", view}, {"componentType", component_type},
                                   {"count", indices.size()}, {"type", "SCALAR"}});
  doc.json["meshes"][mesh]["primitives"][0]["indices"] = doc.json["accessors"].size() - 1;
  add_node(doc, "quad", mesh);
  return doc;
}

}  // namespace

TEST(GltfImport, BoxScene) {
  Scene s;
  ASSERT_EQ(import_error(box_scene(), &s), "");
  EXPECT_EQ(s.triangles.size(), 12u);
  EXPECT_EQ(s.positions.size(), 8u);
  EXPECT_EQ(s.normals.size(), 8u);
  EXPECT_EQ(s.uvs.size(), 8u);
  EXPECT_EQ(s.stats.degenerate_triangles, 0u);
  EXPECT_EQ(s.bounds_min, (Vec3d{1, 1, 1}));
  EXPECT_EQ(s.bounds_max, (Vec3d{3, 2, 4}));
  ASSERT_EQ(s.materials.size(), 2u);  // "grey" and the default material
  EXPECT_EQ(s.materials[0].name, "grey");
  EXPECT_FLOAT_EQ(s.materials[0].base_color[0], 0.5f);
}

TEST(GltfImport, EveryIndexComponentType) {
  for (int type : {5121, 5123, 5125}) {
    Scene s;
    ASSERT_EQ(import_error(indexed_triangle(type, {0, 1, 2, 2, 1, 3}), &s), "") << type;
    ASSERT_EQ(s.triangles.size(), 2u);
    EXPECT_EQ(s.triangles[1], (std::array<std::uint32_t, 3>{2, 1, 3}));
  }
}

TEST(GltfImport, NonIndexedStripAndFan) {
  GltfDocument doc = make_gltf_document();
  const std::vector<Vec3f> p = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {1, 1, 0}, {2, 1, 0}};
  const int mesh = add_triangle_mesh(doc, "m", p, {});
  {
    auto& prim = doc.json["meshes"][mesh]["primitives"][0];
    prim.erase("indices");
    prim["mode"] = 5;  // TRIANGLE_STRIP: 5 vertices make 3 triangles
  }
  add_node(doc, "n", mesh);
  Scene s;
  ASSERT_EQ(import_error(doc, &s), "");
  ASSERT_EQ(s.triangles.size(), 3u);
  EXPECT_EQ(s.triangles[1], (std::array<std::uint32_t, 3>{2, 1, 3}));  // odd strip triangles keep their winding
  doc.json["meshes"][mesh]["primitives"][0]["mode"] = 6;  // TRIANGLE_FAN
  ASSERT_EQ(import_error(doc, &s), "");
  ASSERT_EQ(s.triangles.size(), 3u);
  EXPECT_EQ(s.triangles[2], (std::array<std::uint32_t, 3>{0, 3, 4}));
  doc.json["meshes"][mesh]["primitives"][0]["mode"] = 4;  // TRIANGLES: 5 vertices, 1 triangle, warning
  ASSERT_EQ(import_error(doc, &s), "");
  EXPECT_EQ(s.triangles.size(), 1u);
  EXPECT_EQ(s.stats.warnings.size(), 1u);
}

TEST(GltfImport, NodeHierarchyTransformsAndMirroring) {
  GltfDocument doc = make_gltf_document();
  std::vector<Vec3f> p;
  std::vector<std::uint32_t> idx;
  append_box(p, idx, {0, 0, 0}, {1, 1, 1});
  const int mesh = add_triangle_mesh(doc, "box", p, idx);
  const int parent = add_node(doc, "parent", -1, {10, 0, 0});
  doc.json["nodes"][parent]["scale"] = {2, 2, 2};
  const int child = add_node(doc, "child", mesh, {0, 5, 0}, parent);
  doc.json["nodes"][child]["rotation"] = {0, 0.70710678118654752, 0, 0.70710678118654752};  // 90 deg about +Y
  const int mirror = add_node(doc, "mirror", mesh, {0, 0, 0});
  doc.json["nodes"][mirror]["scale"] = {-1, 1, 1};
  Scene s;
  ASSERT_EQ(import_error(doc, &s), "");
  // Child corner (1, 0, 0): rotate about Y -> (0, 0, -1); + (0, 5, 0); scale 2; + (10, 0, 0).
  const Vec3d corner = s.positions[1];
  EXPECT_NEAR(corner[0], 10, 1e-12);
  EXPECT_NEAR(corner[1], 10, 1e-12);
  EXPECT_NEAR(corner[2], -2, 1e-12);
  // The mirrored copy keeps outward faces: every face normal points away from the box centre.
  for (std::uint32_t t = s.primitives[1].first_triangle; t < s.primitives[1].first_triangle + 12; ++t) {
    const auto& tri = s.triangles[t];
    const Vec3d& a = s.positions[tri[0]];
    const Vec3d& b = s.positions[tri[1]];
    const Vec3d& c = s.positions[tri[2]];
    const Vec3d e1{b[0] - a[0], b[1] - a[1], b[2] - a[2]}, e2{c[0] - a[0], c[1] - a[1], c[2] - a[2]};
    const Vec3d n{e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2], e1[0] * e2[1] - e1[1] * e2[0]};
    const Vec3d centre{-0.5, 0.5, 0.5};
    const Vec3d out{(a[0] + b[0] + c[0]) / 3 - centre[0], (a[1] + b[1] + c[1]) / 3 - centre[1],
                    (a[2] + b[2] + c[2]) / 3 - centre[2]};
    EXPECT_GT(n[0] * out[0] + n[1] * out[1] + n[2] * out[2], 0) << "triangle " << t;
  }
}

TEST(GltfImport, LightsMaterialsAndExtras) {
  GltfDocument doc = box_scene();
  add_light(doc, "lamp", "point", {1, 0.5f, 0.25f}, 40, {1, 2, 3}, {0, 0, 0, 1}, 12);
  add_light(doc, "sun", "directional", {1, 1, 1}, 3, {0, 0, 0}, {-0.70710678118654752, 0, 0, 0.70710678118654752});
  add_light(doc, "spot", "spot", {1, 1, 1}, 5, {0, 3, 0});
  doc.json["materials"][0]["extras"] = {{"water", true}, {"note", "pool"}};
  doc.json["nodes"][0]["extras"] = {{"lod_bias", 2}};
  Scene s;
  ASSERT_EQ(import_error(doc, &s), "");
  ASSERT_EQ(s.lights.size(), 3u);
  EXPECT_EQ(s.lights[0].type, LightType::point);
  EXPECT_FLOAT_EQ(s.lights[0].intensity, 40);
  EXPECT_FLOAT_EQ(s.lights[0].range_m, 12);
  EXPECT_FLOAT_EQ(s.lights[0].color[1], 0.5f);
  EXPECT_EQ(s.lights[0].position, (Vec3d{1, 2, 3}));
  EXPECT_EQ(s.lights[1].type, LightType::directional);
  // -90 degrees about X turns -Z into -Y: the sun shines straight down.
  EXPECT_NEAR(s.lights[1].direction[1], -1, 1e-12);
  EXPECT_EQ(s.lights[2].type, LightType::spot);
  EXPECT_FLOAT_EQ(s.lights[2].outer_cone_rad, 0.6f);
  EXPECT_TRUE(s.materials[0].water);
  EXPECT_EQ(s.materials[0].extras["note"], "pool");
  EXPECT_EQ(s.nodes[0].extras["lod_bias"], 2);
}

TEST(GltfImport, KillVolumeNodesAreNotGeometry) {
  GltfDocument doc = box_scene();
  std::vector<Vec3f> p;
  std::vector<std::uint32_t> idx;
  append_box(p, idx, {-1, -1, -1}, {1, 1, 1});
  const int proxy = add_triangle_mesh(doc, "proxy", p, idx);
  add_node(doc, "kill", proxy, {10, 0, 0}, -1, {{"kill_volume", true}});
  Scene s;
  ASSERT_EQ(import_error(doc, &s), "");
  EXPECT_EQ(s.triangles.size(), 12u);  // the proxy cube is not baked
  ASSERT_EQ(s.nodes.size(), 2u);
  EXPECT_EQ(s.nodes[1].world_from_node[12], 10.0);
}

TEST(GltfImport, GltfWithEmbeddedBuffer) {
  TempDir dir;
  write_gltf(box_scene(), dir / "scene.gltf");
  const Scene s = import_gltf(dir / "scene.gltf");
  EXPECT_EQ(s.triangles.size(), 12u);
}

TEST(GltfImport, BaseColorTextureIsDecoded) {
  GltfDocument doc = box_scene();
  // A 1x1 PNG, red, stored in the buffer as the material's baseColorTexture.
  static const std::uint8_t png[] = {
      0x89, 0x50, 0x4E, 0x47, 0x0D, 0x0A, 0x1A, 0x0A, 0x00, 0x00, 0x00, 0x0D, 0x49, 0x48, 0x44, 0x52, 0x00, 0x00,
      0x00, 0x01, 0x00, 0x00, 0x00, 0x01, 0x08, 0x02, 0x00, 0x00, 0x00, 0x90, 0x77, 0x53, 0xDE, 0x00, 0x00, 0x00,
      0x0C, 0x49, 0x44, 0x41, 0x54, 0x08, 0xD7, 0x63, 0xF8, 0xCF, 0xC0, 0x00, 0x00, 0x03, 0x01, 0x01, 0x00, 0x18,
      0xDD, 0x8D, 0xB0, 0x00, 0x00, 0x00, 0x00, 0x49, 0x45, 0x4E, 0x44, 0xAE, 0x42, 0x60, 0x82};
  const int view = add_buffer_view(doc, png, sizeof png);
  doc.json["images"] = {{{"bufferView", view}, {"mimeType", "image/png"}}};
  doc.json["textures"] = {{{"source", 0}}};
  doc.json["materials"][0]["pbrMetallicRoughness"]["baseColorTexture"] = {{"index", 0}};
  Scene s;
  ASSERT_EQ(import_error(doc, &s), "");
  ASSERT_EQ(s.textures.size(), 1u);
  EXPECT_EQ(s.materials[0].base_color_texture, 0);
  EXPECT_EQ(s.textures[0].width, 1);
  EXPECT_EQ(s.textures[0].rgba8[0], 255);
  EXPECT_EQ(s.textures[0].rgba8[1], 0);
}

TEST(GltfImport, DegenerateTrianglesAreCountedNotFatal) {
  GltfDocument doc = make_gltf_document();
  const std::vector<Vec3f> p = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {2, 0, 0}, {1e4f, 0, 0}};
  add_node(doc, "m", add_triangle_mesh(doc, "m", p, {0, 1, 2, 0, 1, 3, 0, 0, 2, 1, 3, 4}));
  Scene s;
  ASSERT_EQ(import_error(doc, &s), "");
  EXPECT_EQ(s.triangles.size(), 4u);
  EXPECT_EQ(s.stats.degenerate_triangles, 3u);  // collinear, repeated vertex, collinear far out
}

TEST(GltfImportErrors, IndexOutOfRange) {
  expect_error(indexed_triangle(5123, {0, 1, 2, 2, 1, 812}), "mesh 0 primitive 0: index 812 out of range (vertex count 4)");
}

TEST(GltfImportErrors, ShortBuffer) {
  GltfDocument doc = box_scene();
  doc.json["bufferViews"][0]["byteLength"] = 4096;  // runs past the buffer
  const std::string message = import_error(doc);
  EXPECT_NE(message.find("scene.glb"), std::string::npos) << message;
  EXPECT_FALSE(message.empty());
}

TEST(GltfImportErrors, AccessorPastItsBufferView) {
  GltfDocument doc = box_scene();
  doc.json["accessors"][0]["count"] = 9;  // 9 positions in a view that holds 8
  expect_error(doc, "accessor 0: 9 elements at byteOffset 0 run past the end of bufferView 0");
}

TEST(GltfImportErrors, AHugeAccessorWithoutABufferViewIsRefusedNotAllocated) {
  // Found by fuzzing: 2e9 all-zero positions took minutes and gigabytes before failing.
  GltfDocument doc = box_scene();
  doc.json["accessors"][0].erase("bufferView");
  doc.json["accessors"][0]["count"] = 2144387648;
  expect_error(doc, "accessor 0: has no bufferView, so its 2144387648 elements would all be zero");
}

TEST(GltfImportErrors, MissingExternalBuffer) {
  TempDir dir;
  GltfDocument doc = box_scene();
  nlohmann::json j = doc.json;
  j["buffers"] = {{{"byteLength", doc.bin.size()}, {"uri", "missing.bin"}}};
  probeforge::testing::write_text(dir / "scene.gltf", j.dump());
  try {
    import_gltf(dir / "scene.gltf");
    FAIL() << "a missing buffer file was accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("scene.gltf"), std::string::npos) << e.what();
  }
}

TEST(GltfImportErrors, NaNAndInfPositions) {
  GltfDocument doc = make_gltf_document();
  const float nan = std::numeric_limits<float>::quiet_NaN();
  add_node(doc, "m", add_triangle_mesh(doc, "m", {{0, 0, 0}, {1, 0, 0}, {0, nan, 0}}, {0, 1, 2}));
  doc.json["accessors"][0].erase("min");
  doc.json["accessors"][0].erase("max");
  expect_error(doc, "mesh 0 primitive 0: POSITION 2 is NaN or Inf");
}

TEST(GltfImportErrors, NaNTransform) {
  // JSON cannot spell NaN, but two scales of 1e200 multiply to Inf in the world transform.
  GltfDocument doc = box_scene();
  doc.json["nodes"][0]["scale"] = {1, 1e200, 1};
  const int child = add_node(doc, "child", 0, {0, 0, 0}, 0);
  doc.json["nodes"][child]["scale"] = {1, 1e200, 1};
  expect_error(doc, "node 1: world transform overflows (NaN or Inf)");
}

TEST(GltfImportErrors, PointsAndLinesAreSkippedWithAWarning) {
  GltfDocument doc = box_scene();
  const std::vector<Vec3f> p = {{0, 0, 0}, {1, 0, 0}};
  const int lines = add_triangle_mesh(doc, "lines", p, {0, 1});
  doc.json["meshes"][lines]["primitives"][0]["mode"] = 1;
  add_node(doc, "lines", lines);
  Scene s;
  ASSERT_EQ(import_error(doc, &s), "");
  EXPECT_EQ(s.stats.skipped_primitives, 1u);
  ASSERT_EQ(s.stats.warnings.size(), 1u);
  EXPECT_NE(s.stats.warnings[0].find("mesh 1 primitive 0: mode LINES is not triangles; skipped"), std::string::npos)
      << s.stats.warnings[0];
}

TEST(GltfImportErrors, OnlyLinesIsAnEmptyScene) {
  GltfDocument doc = make_gltf_document();
  const int lines = add_triangle_mesh(doc, "lines", {{0, 0, 0}, {1, 0, 0}}, {0, 1});
  doc.json["meshes"][lines]["primitives"][0]["mode"] = 1;
  add_node(doc, "lines", lines);
  expect_error(doc, "no triangles");
}

TEST(GltfImportErrors, EmptyScene) { expect_error(make_gltf_document(), "no triangles"); }

TEST(GltfImportErrors, RecursiveNodeGraph) {
  GltfDocument doc = box_scene();
  const int child = add_node(doc, "child", -1, {0, 0, 0}, 0);
  doc.json["nodes"][child]["children"] = {0};
  expect_error(doc, "node 0: is its own ancestor (recursive node graph)");
}

TEST(GltfImportErrors, UnknownRequiredExtension) {
  GltfDocument doc = box_scene();
  doc.json["extensionsUsed"] = {"EXT_made_up"};
  doc.json["extensionsRequired"] = {"EXT_made_up"};
  expect_error(doc, "extension EXT_made_up is required");
}

TEST(GltfImportErrors, ReferencesToMissingObjects) {
  GltfDocument doc = box_scene();
  doc.json["nodes"][0]["mesh"] = 7;
  expect_error(doc, "node 0: names mesh 7");
  doc = box_scene();
  doc.json["meshes"][0]["primitives"][0]["material"] = 3;
  expect_error(doc, "material 3 does not exist");
  doc = box_scene();
  doc.json["meshes"][0]["primitives"][0]["attributes"]["POSITION"] = 9;
  expect_error(doc, "accessor 9 does not exist");
}

TEST(GltfImportErrors, NotAGltfFile) {
  TempDir dir;
  probeforge::testing::write_text(dir / "scene.glb", "glTF this is not");
  EXPECT_THROW(import_gltf(dir / "scene.glb"), Error);
  probeforge::testing::write_text(dir / "scene.gltf", "{ not json");
  EXPECT_THROW(import_gltf(dir / "scene.gltf"), Error);
  EXPECT_THROW(import_gltf(dir / "missing.glb"), Error);
}
