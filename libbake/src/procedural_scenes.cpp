#include "probeforge/bake/procedural_scenes.h"

#include <cmath>

namespace probeforge::bake {

Scene make_terrain_scene(std::size_t triangles, double size_m) {
  Scene s;
  s.source = "generated terrain";
  Material ground;
  ground.name = "ground";
  ground.base_color = {0.4f, 0.5f, 0.3f, 1};
  s.materials.push_back(ground);
  const std::size_t n = std::max<std::size_t>(2, std::size_t(std::sqrt(double(triangles) / 2.0)));
  auto height = [&](double x, double z) {
    return 2.0 + 1.5 * std::sin(x * 0.21) * std::cos(z * 0.17) + 0.4 * std::sin(x * 0.93 + z * 0.71);
  };
  for (std::size_t j = 0; j <= n; ++j)
    for (std::size_t i = 0; i <= n; ++i) {
      const double x = size_m * double(i) / double(n), z = size_m * double(j) / double(n);
      s.positions.push_back({x, height(x, z), z});
    }
  for (std::size_t j = 0; j < n; ++j)
    for (std::size_t i = 0; i < n; ++i) {
      const std::uint32_t a = std::uint32_t(j * (n + 1) + i), b = a + 1, c = a + std::uint32_t(n + 1), d = c + 1;
      s.triangles.push_back({a, c, b});
      s.triangles.push_back({b, c, d});
    }
  // Boxes on the terrain, on a coarse grid.
  const double step = size_m / 6.0;
  for (int bz = 1; bz < 6; bz += 2)
    for (int bx = 1; bx < 6; bx += 2) {
      const double x0 = bx * step, z0 = bz * step, w = step * 0.4, h = 6.0 + bx + bz;
      const std::uint32_t base = std::uint32_t(s.positions.size());
      for (int k = 0; k < 8; ++k)
        s.positions.push_back({x0 + ((k & 1) ? w : 0), (k & 2) ? h : 0.0, z0 + ((k & 4) ? w : 0)});
      static const std::uint32_t faces[12][3] = {{0, 4, 6}, {0, 6, 2}, {1, 3, 7}, {1, 7, 5}, {0, 1, 5}, {0, 5, 4},
                                                 {2, 6, 7}, {2, 7, 3}, {0, 2, 3}, {0, 3, 1}, {4, 5, 7}, {4, 7, 6}};
      for (const auto& f : faces) s.triangles.push_back({base + f[0], base + f[1], base + f[2]});
    }
  s.normals.assign(s.positions.size(), Vec3f{0, 1, 0});
  s.uvs.assign(s.positions.size(), Vec2f{0, 0});
  s.color_red.assign(s.positions.size(), 1.0f);
  s.triangle_primitive.assign(s.triangles.size(), 0);
  Primitive prim;
  prim.name = "terrain";
  prim.vertex_count = std::uint32_t(s.positions.size());
  prim.triangle_count = std::uint32_t(s.triangles.size());
  s.primitives.push_back(prim);
  for (const auto& t : s.triangles)
    if (is_degenerate_triangle(s.positions[t[0]], s.positions[t[1]], s.positions[t[2]])) ++s.stats.degenerate_triangles;
  update_bounds(s);
  return s;
}

SliverMesh make_sliver_benchmark_mesh(std::size_t triangles, double sliver_fraction) {
  const std::size_t n = std::max<std::size_t>(3, std::size_t(std::sqrt(double(triangles) / 2.0)) + 1);
  SliverMesh m;
  auto height = [](double x, double z) { return 0.5 * std::sin(x * 0.11) * std::cos(z * 0.07); };
  for (std::size_t z = 0; z < n; ++z)
    for (std::size_t x = 0; x < n; ++x) m.positions.push_back({double(x), height(double(x), double(z)), double(z)});
  for (std::size_t z = 0; z + 1 < n; ++z)
    for (std::size_t x = 0; x + 1 < n; ++x) {
      const std::uint32_t a = std::uint32_t(z * n + x), b = a + 1, c = a + std::uint32_t(n), d = c + 1;
      m.triangles.push_back({a, c, b});
      m.triangles.push_back({b, c, d});
    }
  m.corner_uvs.assign(m.triangles.size(), {});
  m.group.assign(m.triangles.size(), 0);
  // A pulled vertex makes two or three slivers of the 2 n^2 triangles, and no two pulled
  // vertices are neighbours: pulling with probability 1.55 x sliver_fraction lands near it (measured).
  std::uint64_t state = 0x9E3779B97F4A7C15ull;
  auto next = [&]() {
    state ^= state << 13;
    state ^= state >> 7;
    state ^= state << 17;
    return state;
  };
  const double p = std::min(0.5, sliver_fraction * 1.55);
  std::vector<std::uint8_t> pulled(m.positions.size(), 0);
  for (std::size_t z = 1; z + 1 < n; ++z)
    for (std::size_t x = 1; x + 1 < n; ++x) {
      const std::size_t v = z * n + x;
      if (double(next() % 1000000) / 1e6 >= p || pulled[v - 1] || pulled[v - n] || pulled[v + 1] || pulled[v + n]) continue;
      pulled[v] = 1;
      const std::size_t to = (next() & 1) ? v + 1 : v + n;  // towards +x or +z
      const Vec3d& q = m.positions[to];
      Vec3d& pv = m.positions[v];
      pv = {q[0] - (to == v + 1 ? 0.001 : 0.0), q[1], q[2] - (to == v + n ? 0.001 : 0.0)};
      pulled[to] = 1;
    }
  return m;
}

}  // namespace probeforge::bake
