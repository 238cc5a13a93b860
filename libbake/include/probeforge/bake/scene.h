// The imported scene: flat arrays in world space, metres, +Y up, counter-clockwise front
// faces, whatever the file format. Positions are double so the octree's overlap tests stay
// exact for geometry 10 km from the origin.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace probeforge::bake {

using Vec2f = std::array<float, 2>;
using Vec3f = std::array<float, 3>;
using Vec3d = std::array<double, 3>;

struct Texture {
  std::string name;
  int width = 0;
  int height = 0;
  std::vector<std::uint8_t> rgba8;  // width * height * 4, sRGB as stored
  // The first channel at full precision (8-bit images scaled by 257), for textures a
  // material's displacement names as its height map; empty for the others.
  std::vector<std::uint16_t> height16;
};

struct Material {
  std::string name;
  std::array<float, 4> base_color{1, 1, 1, 1};  // linear, the glTF baseColorFactor
  int base_color_texture = -1;                  // index into Scene::textures, or -1
  int displacement_texture = -1;  // extras displacement.texture, imported with height16
  bool double_sided = false;
  bool water = false;  // from material extras {"water": true} or settings water_materials
  nlohmann::json extras = nlohmann::json::object();
};

enum class LightType { directional, point, spot };

// KHR_lights_punctual, with its node's world transform applied.
struct Light {
  std::string name;
  LightType type = LightType::point;
  Vec3f color{1, 1, 1};
  float intensity = 1;       // candela for point/spot, lux for directional (glTF units)
  float range_m = 0;         // 0 = infinite
  float inner_cone_rad = 0;  // spot only
  float outer_cone_rad = 0.785398163f;
  Vec3d position{0, 0, 0};
  Vec3d direction{0, 0, -1};  // the way the light travels (glTF: the node's -Z)
  int node = -1;
  nlohmann::json extras = nlohmann::json::object();
};

// One glTF primitive (or one OpenMesh file) placed in the world by one node.
struct Primitive {
  std::string name;  // "node 2 'Floor' mesh 1 primitive 0"
  int node = -1;
  int mesh = -1;
  int primitive = -1;
  std::uint32_t material = 0;  // index into Scene::materials
  std::uint32_t first_vertex = 0, vertex_count = 0;
  std::uint32_t first_triangle = 0, triangle_count = 0;
};

// A node with extras (kill volumes, water, ... ride on node extras).
struct NodeInfo {
  std::string name;
  int index = -1;
  std::array<double, 16> world_from_node{};  // column-major, as glTF
  nlohmann::json extras = nlohmann::json::object();
};

struct ImportStats {
  std::size_t degenerate_triangles = 0;  // zero area or repeated vertex: kept, counted
  std::size_t skipped_primitives = 0;    // points and lines
  std::vector<std::string> warnings;
};

struct Scene {
  std::string source;  // the file it came from
  std::vector<Vec3d> positions;
  std::vector<Vec3f> normals;  // one per position (computed from faces when the file has none)
  std::vector<Vec2f> uvs;      // one per position (0, 0 when the file has none)
  std::vector<float> color_red;  // COLOR_0's red channel per position (1 when the file has none)
  std::vector<std::array<std::uint32_t, 3>> triangles;
  std::vector<std::uint32_t> triangle_primitive;  // index into primitives
  std::vector<Primitive> primitives;
  std::vector<Material> materials;
  std::vector<Texture> textures;
  std::vector<Light> lights;
  std::vector<NodeInfo> nodes;  // every node, in file order
  Vec3d bounds_min{0, 0, 0}, bounds_max{0, 0, 0};
  ImportStats stats;
  nlohmann::json extras = nlohmann::json::object();  // scene-level extras
};

// True when the triangle has a repeated vertex or (numerically) zero area. Robust for
// collinear and coincident points, and for coordinates far from the origin: the test is
// relative to the triangle's own edge lengths.
bool is_degenerate_triangle(const Vec3d& a, const Vec3d& b, const Vec3d& c);

// Sets bounds_min/bounds_max to the box of every vertex a triangle uses.
void update_bounds(Scene& scene);

}  // namespace probeforge::bake
