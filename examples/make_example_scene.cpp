// Writes examples/room.glb, the scene that ships with the repository:
//
//   a closed room (12 x 4 x 8 m, 20 cm walls) that straddles the chunk border at x = 64 m;
//   a window in its +Z wall, open to the sky, with a sun shining in through it;
//   a thin interior wall (5 cm) that splits it into a lit room (window, point light, water)
//   and a dark room, for light-leak tests;
//   a water plane (material extras {"water": true}) in the lit room;
//   three boxes; and a floor whose material is displaced (material extras "displacement": the
//   documented sine, 5 cm), its border vertices locked by vertex colour (COLOR_0 red 0).
//
// Usage: make_example_scene OUT.glb
#include <cmath>
#include <cstdio>
#include <exception>

#include "probeforge/bake/gltf_builder.h"

using namespace probeforge::bake;

namespace {

// The quaternion (x, y, z, w) that turns the glTF light axis -Z into `dir`.
std::array<double, 4> rotation_from_minus_z(Vec3d dir) {
  const double len = std::sqrt(dir[0] * dir[0] + dir[1] * dir[1] + dir[2] * dir[2]);
  for (double& d : dir) d /= len;
  const Vec3d from{0, 0, -1};
  const Vec3d axis{from[1] * dir[2] - from[2] * dir[1], from[2] * dir[0] - from[0] * dir[2],
                   from[0] * dir[1] - from[1] * dir[0]};
  const double c = from[0] * dir[0] + from[1] * dir[1] + from[2] * dir[2];
  const double w = std::sqrt(0.5 * (1 + c));  // cos(angle / 2)
  const double s = 1.0 / (2 * w);             // |axis| = sin(angle) = 2 sin cos
  return {axis[0] * s, axis[1] * s, axis[2] * s, w};
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: make_example_scene OUT.glb\n");
    return 2;
  }
  try {
    GltfDocument doc = make_gltf_document();
    const float x0 = 58, y0 = 0, z0 = 2;        // room min corner (outer)
    const float sx = 12, sy = 4, sz = 8, t = 0.2f;  // outer size, wall thickness
    const float x1 = x0 + sx, y1 = y0 + sy, z1 = z0 + sz;

    const int wall_mat = add_material(doc, "plaster", {0.7f, 0.7f, 0.7f, 1});
    const int floor_mat = add_material(doc, "displaced_stone", {0.5f, 0.45f, 0.4f, 1},
                                       {{"displacement", {{"procedural", "sine"}, {"amplitude_m", 0.05},
                                                          {"wavelength_m", 0.5}}}});
    const int water_mat = add_material(doc, "water", {0.1f, 0.2f, 0.3f, 1}, {{"water", true}});
    const int box_mat = add_material(doc, "crate", {0.6f, 0.4f, 0.2f, 1});
    const int thin_mat = add_material(doc, "thin_wall", {0.8f, 0.8f, 0.8f, 1});

    // Shell: ceiling, four walls, the +Z wall built around a 3 x 2 m window in the lit room.
    std::vector<Vec3f> p;
    std::vector<std::uint32_t> idx;
    append_box(p, idx, {x0, y1 - t, z0}, {x1, y1, z1});               // ceiling
    append_box(p, idx, {x0, y0, z0}, {x0 + t, y1, z1});               // -X wall
    append_box(p, idx, {x1 - t, y0, z0}, {x1, y1, z1});               // +X wall
    append_box(p, idx, {x0, y0, z0}, {x1, y1, z0 + t});               // -Z wall
    const float wx0 = x0 + 2, wx1 = x0 + 5, wy0 = y0 + 1, wy1 = y0 + 3;  // window
    append_box(p, idx, {x0, y0, z1 - t}, {wx0, y1, z1});              // +Z wall, left of window
    append_box(p, idx, {wx1, y0, z1 - t}, {x1, y1, z1});              // right of window
    append_box(p, idx, {wx0, y0, z1 - t}, {wx1, wy0, z1});            // below
    append_box(p, idx, {wx0, wy1, z1 - t}, {wx1, y1, z1});            // above
    add_node(doc, "shell", add_triangle_mesh(doc, "shell", p, idx, wall_mat));

    // Floor: a grid of quads (so displacement has vertices to work with), 20 cm thick slab.
    p.clear();
    idx.clear();
    const int n = 24;
    for (int j = 0; j <= n; ++j)
      for (int i = 0; i <= n; ++i) p.push_back({x0 + sx * float(i) / n, y0 + t, z0 + sz * float(j) / n});
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i) {
        const std::uint32_t a = std::uint32_t(j * (n + 1) + i), b = a + 1, c = a + std::uint32_t(n + 1), d = c + 1;
        idx.insert(idx.end(), {a, c, b, b, c, d});  // counter-clockwise seen from +Y
      }
    const int floor_mesh = add_triangle_mesh(doc, "floor_surface", p, idx, floor_mat);
    // Vertex colours: red 0 locks the border vertices (where the floor meets the walls) so
    // the displaced floor opens no gap there; UVs span the floor once.
    std::vector<float> colors, uvs;
    for (int j = 0; j <= n; ++j)
      for (int i = 0; i <= n; ++i) {
        const bool border = i == 0 || j == 0 || i == n || j == n;
        colors.insert(colors.end(), {border ? 0.0f : 1.0f, 1, 1});
        uvs.insert(uvs.end(), {float(i) / n, float(j) / n});
      }
    add_float_attribute(doc, floor_mesh, "COLOR_0", colors, 3);
    add_float_attribute(doc, floor_mesh, "TEXCOORD_0", uvs, 2);
    add_node(doc, "floor_surface", floor_mesh);
    // The slab under it stays below the floor's deepest displacement (5 cm), which is where
    // the bake puts the floor for shadows and GI (forced min displacement).
    p.clear();
    idx.clear();
    append_box(p, idx, {x0, y0, z0}, {x1, y0 + t - 0.06f, z1});
    add_node(doc, "floor_slab", add_triangle_mesh(doc, "floor_slab", p, idx, wall_mat));

    // The 5 cm interior wall at x = 66 m (2 m into chunk 1), floor to ceiling, no door.
    p.clear();
    idx.clear();
    append_box(p, idx, {x0 + 8, y0 + t, z0 + t}, {x0 + 8.05f, y1 - t, z1 - t});
    add_node(doc, "thin_wall", add_triangle_mesh(doc, "thin_wall", p, idx, thin_mat));

    // Water: a 3 x 2 m plane 30 cm above the floor in the lit room.
    p = {{x0 + 1, y0 + 0.5f, z0 + 1}, {x0 + 4, y0 + 0.5f, z0 + 1}, {x0 + 1, y0 + 0.5f, z0 + 3}, {x0 + 4, y0 + 0.5f, z0 + 3}};
    idx = {0, 2, 1, 1, 2, 3};
    add_node(doc, "water", add_triangle_mesh(doc, "water", p, idx, water_mat));

    // Three boxes: two in the lit room, one in the dark room.
    p.clear();
    idx.clear();
    append_box(p, idx, {x0 + 5, y0 + t, z0 + 2}, {x0 + 6, y0 + t + 1, z0 + 3});
    append_box(p, idx, {x0 + 6, y0 + t, z0 + 5}, {x0 + 7.5f, y0 + t + 0.6f, z0 + 6});
    append_box(p, idx, {x0 + 9.5f, y0 + t, z0 + 4}, {x0 + 10.5f, y0 + t + 1.5f, z0 + 5});
    add_node(doc, "boxes", add_triangle_mesh(doc, "boxes", p, idx, box_mat));

    // A point light in the lit room and a sun shining down through the window (-Z, downward).
    add_light(doc, "lamp", "point", {1.0f, 0.9f, 0.7f}, 40.0f, {x0 + 3, y0 + 3, z0 + 4});
    add_light(doc, "sun", "directional", {1.0f, 0.95f, 0.9f}, 3.0f, {x0 + 3, y1 + 10, z1 + 10},
              rotation_from_minus_z({0.0, -0.6, -0.8}));

    write_glb(doc, argv[1]);
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 1;
  }
}
