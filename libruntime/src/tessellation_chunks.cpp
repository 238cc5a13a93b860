#include "probeforge/runtime/tessellation_chunks.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <map>

namespace probeforge::runtime {
namespace {

// A vertex's attributes as bits, so merging is exact (and -0 stays apart from +0).
using VertexKey = std::array<std::uint32_t, 9>;

std::uint32_t bits(float f) {
  std::uint32_t b;
  std::memcpy(&b, &f, 4);
  return b;
}

constexpr double kTwoPi = 6.283185307179586;

// std::floor's value, inline: on baseline x86-64 (no SSE4.1) std::floor is a libm call,
// and the displacement takes two or three a vertex. Exact (the truncation is; checked
// against std::floor on 5e7 random doubles, -0, halves and the edges of the range).
double floor_inline(double x) {
  if (!(std::fabs(x) < 4.0e18) || x == 0) return std::floor(x);  // huge, infinite, NaN; -0 stays -0
  const double t = double(std::int64_t(x));
  return t > x ? t - 1.0 : t;
}

float sample_height_map(const TessellationBaseMesh& mesh, const formats::TessMaterial& m, float u, float v) {
  // Texel centres at (i + 0.5) / width; repeat wrapping. Work in double, wrap in 64 bits.
  const double x = double(u) * m.map_width - 0.5, y = double(v) * m.map_height - 0.5;
  const double fx = floor_inline(x), fy = floor_inline(y);
  const double tx = x - fx, ty = y - fy;
  auto wrap = [](double i, std::uint32_t n) {
    const double r = std::fmod(i, double(n));
    return std::uint32_t(r < 0 ? r + n : r) % n;
  };
  const std::uint32_t x0 = wrap(fx, m.map_width), x1 = (x0 + 1) % m.map_width;
  const std::uint32_t y0 = wrap(fy, m.map_height), y1 = (y0 + 1) % m.map_height;
  auto at = [&](std::uint32_t i, std::uint32_t j) {
    return double(mesh.heights[std::size_t(m.first_height) + std::size_t(j) * m.map_width + i]);
  };
  const double h = (at(x0, y0) * (1 - tx) + at(x1, y0) * tx) * (1 - ty) + (at(x0, y1) * (1 - tx) + at(x1, y1) * tx) * ty;
  return float(double(m.bias_m) + double(m.scale_m) * h / 65535.0);
}

std::array<double, 3> normalized(const std::array<double, 3>& v) {
  const double l = std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
  if (!(l > 0)) return {0, 0, 0};
  return {v[0] / l, v[1] / l, v[2] / l};
}

std::array<double, 3> cross(const std::array<double, 3>& a, const std::array<double, 3>& b) {
  return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}

}  // namespace

// sin(2 pi t) as a float: the whole turns taken off in double (exact), so points kilometres
// from the origin keep their phase; the rest folded onto [-1/4, 1/4] turn (sin(pi - x) =
// sin x) and evaluated as the odd Taylor polynomial to x^15 in double: under 1e-11 from the
// sine before the rounding to float (the first term left out, (pi/2)^17 / 17!, is 6e-12),
// so within half a float ulp of the true sine plus that. Inline arithmetic, the same bits
// on every machine, where the libm sinf it replaces was a call of 65 instructions, twice a
// displaced vertex (test: SineOfTurnsIsTheSineToHalfAFloatUlp).
float sine_of_turns(double t) {
  double r = t - floor_inline(t);  // [0, 1)
  if (r > 0.75) r -= 1.0;          // (-1/4, 3/4]: exact, r is a multiple of t's ulp
  if (r > 0.25) r = 0.5 - r;       // fold onto [-1/4, 1/4]
  const double x = kTwoPi * r, x2 = x * x;
  // 1 / (2k + 1)! for k = 1 .. 7, alternating signs.
  double p = -1.0 / 1307674368000.0;
  p = p * x2 + 1.0 / 6227020800.0;
  p = p * x2 - 1.0 / 39916800.0;
  p = p * x2 + 1.0 / 362880.0;
  p = p * x2 - 1.0 / 5040.0;
  p = p * x2 + 1.0 / 120.0;
  p = p * x2 - 1.0 / 6.0;
  return float(x + x * x2 * p);
}

TessellationBaseMesh gather_tessellation_base_mesh(std::span<const formats::ChunkView* const> chunks,
                                                   const std::array<std::int32_t, 3>& frame_chunk) {
  TessellationBaseMesh out;
  out.frame_chunk = frame_chunk;
  std::map<VertexKey, std::uint32_t> vertex_of;
  std::map<std::uint32_t, std::uint32_t> material_of;  // source_material -> index
  std::vector<std::uint32_t> local_vertex, local_material;
  for (const formats::ChunkView* c : chunks) {
    if (!c || c->tess_triangles.empty()) continue;
    out.chunks += 1;
    local_material.assign(c->tess_materials.size(), 0);
    for (std::size_t i = 0; i < c->tess_materials.size(); ++i) {
      const formats::TessMaterial& m = c->tess_materials[i];
      auto [it, inserted] = material_of.try_emplace(m.source_material, std::uint32_t(out.materials.size()));
      if (inserted) {
        formats::TessMaterial copy = m;
        if (m.kind == formats::kTessHeightMap) {
          copy.first_height = std::uint32_t(out.heights.size());
          const std::size_t n = std::size_t(m.map_width) * m.map_height;
          out.heights.insert(out.heights.end(), c->tess_heights.begin() + std::ptrdiff_t(m.first_height),
                             c->tess_heights.begin() + std::ptrdiff_t(m.first_height + n));
        }
        out.materials.push_back(copy);
      }
      local_material[i] = it->second;
    }
    float shift[3];
    for (int a = 0; a < 3; ++a) shift[a] = formats::kChunkSizeM * float(c->info.coord[a] - frame_chunk[std::size_t(a)]);
    local_vertex.assign(c->tess_vertices.size(), 0);
    for (std::size_t i = 0; i < c->tess_vertices.size(); ++i) {
      const formats::TessVertex& v = c->tess_vertices[i];
      const std::array<float, 3> p{v.position_m[0] + shift[0], v.position_m[1] + shift[1], v.position_m[2] + shift[2]};
      const VertexKey key{bits(p[0]),        bits(p[1]),        bits(p[2]),     bits(v.normal[0]),
                          bits(v.normal[1]), bits(v.normal[2]), bits(v.uv[0]),  bits(v.uv[1]),
                          bits(v.displacement_weight)};
      auto [it, inserted] = vertex_of.try_emplace(key, std::uint32_t(out.positions.size()));
      if (inserted) {
        out.positions.push_back(p);
        out.normals.push_back({v.normal[0], v.normal[1], v.normal[2]});
        out.uvs.push_back({v.uv[0], v.uv[1]});
        out.weights.push_back({v.displacement_weight});
      } else {
        out.merged_vertices += 1;
      }
      local_vertex[i] = it->second;
    }
    for (const formats::TessTriangle& t : c->tess_triangles) {
      for (std::uint32_t v : t.vertex) out.indices.push_back(local_vertex[v]);
      out.triangle_material.push_back(local_material[t.material]);
      out.triangle_flags.push_back(t.flags);
    }
  }
  // Sliver caps by edge, keyed by the ends' positions so every copy of an edge agrees.
  using Edge = std::pair<std::array<float, 3>, std::array<float, 3>>;
  auto edge_of = [&](std::size_t t, int k) {
    Edge e{out.positions[out.indices[3 * t + std::size_t(k)]], out.positions[out.indices[3 * t + std::size_t((k + 1) % 3)]]};
    if (e.second < e.first) std::swap(e.first, e.second);
    return e;
  };
  std::map<Edge, bool> capped;
  const std::size_t triangles = out.triangle_flags.size();
  for (std::size_t t = 0; t < triangles; ++t)
    if (out.triangle_flags[t] != 0)
      for (int k = 0; k < 3; ++k) capped[edge_of(t, k)] = true;
  out.capped_edges.assign(3 * triangles, 0);
  if (!capped.empty())
    for (std::size_t t = 0; t < triangles; ++t)
      for (int k = 0; k < 3; ++k) out.capped_edges[3 * t + std::size_t(k)] = capped.count(edge_of(t, k)) ? 1 : 0;
  return out;
}

std::array<float, 3> material_displacement(const TessellationBaseMesh& mesh, std::uint32_t triangle, float u,
                                           float v, const std::array<float, 3>& base_point) {
  const TessellationMesh view = mesh.view();
  const CornerBlend blend = corner_blend(view, triangle, u, v);
  if (blend.count == 0 || triangle >= mesh.triangle_material.size()) return {0, 0, 0};
  const formats::TessMaterial& m = mesh.materials[mesh.triangle_material[triangle]];
  const float weight = std::clamp(blend_values(blend, mesh.weights.data())[0], 0.0f, 1.0f);
  if (weight == 0.0f) return {0, 0, 0};
  float height = 0;
  if (m.kind == formats::kTessSine) {
    const double x = double(base_point[0]) + double(mesh.frame_chunk[0]) * formats::kChunkSizeM;
    const double z = double(base_point[2]) + double(mesh.frame_chunk[2]) * formats::kChunkSizeM;
    height = m.amplitude_m * sine_of_turns(x / m.wavelength_m) * sine_of_turns(z / m.wavelength_m);
  } else if (m.kind == formats::kTessHeightMap) {
    const std::array<float, 2> uv = blend_values(blend, mesh.uvs.data());
    height = sample_height_map(mesh, m, uv[0], uv[1]);
  }
  height = std::clamp(height, m.min_displacement_m, m.max_displacement_m) * weight;
  const std::array<float, 3> n = blend_values(blend, mesh.normals.data());
  const std::array<double, 3> unit = normalized({n[0], n[1], n[2]});
  return {float(unit[0] * height), float(unit[1] * height), float(unit[2] * height)};
}

std::vector<std::array<float, 3>> forced_min_displacement_positions(const TessellationBaseMesh& mesh) {
  std::vector<float> least(mesh.positions.size(), 0.0f);
  for (std::size_t t = 0; t < mesh.triangle_material.size() && 3 * t + 2 < mesh.indices.size(); ++t) {
    if (mesh.triangle_material[t] >= mesh.materials.size()) continue;
    const float m = mesh.materials[mesh.triangle_material[t]].min_displacement_m;
    for (int k = 0; k < 3; ++k) {
      const std::uint32_t v = mesh.indices[3 * t + std::size_t(k)];
      if (v < least.size()) least[v] = std::min(least[v], m);
    }
  }
  std::vector<std::array<float, 3>> out = mesh.positions;
  for (std::size_t v = 0; v < out.size(); ++v) {
    const float w = v < mesh.weights.size() ? std::clamp(mesh.weights[v][0], 0.0f, 1.0f) : 1.0f;
    const float d = least[v] * w;
    if (d == 0.0f || v >= mesh.normals.size()) continue;
    for (int a = 0; a < 3; ++a) out[v][std::size_t(a)] += d * mesh.normals[v][std::size_t(a)];
  }
  return out;
}

float max_material_displacement(const TessellationBaseMesh& mesh) {
  float most = 0;
  for (const formats::TessMaterial& m : mesh.materials)
    most = std::max({most, std::fabs(m.min_displacement_m), std::fabs(m.max_displacement_m)});
  return most;
}

TessellationCamera perspective_camera(const std::array<double, 3>& position, const std::array<double, 3>& look,
                                      double fov_deg, double aspect, double viewport_height_px) {
  TessellationCamera camera;
  camera.position = position;
  std::array<double, 3> f = normalized(look);
  if (f == std::array<double, 3>{0, 0, 0}) f = {0, 0, -1};
  std::array<double, 3> r = normalized(cross(f, {0, 1, 0}));
  if (r == std::array<double, 3>{0, 0, 0}) r = normalized(cross(f, {0, 0, 1}));  // looking straight up or down
  const std::array<double, 3> up = cross(r, f);
  const double fov = std::clamp(fov_deg, 1.0, 179.0) * kTwoPi / 360.0;
  const double tan_v = std::tan(fov / 2), tan_h = tan_v * std::max(aspect, 1e-3);
  const std::array<double, 3> normals[5] = {
      {tan_h * f[0] - r[0], tan_h * f[1] - r[1], tan_h * f[2] - r[2]},
      {tan_h * f[0] + r[0], tan_h * f[1] + r[1], tan_h * f[2] + r[2]},
      {tan_v * f[0] - up[0], tan_v * f[1] - up[1], tan_v * f[2] - up[2]},
      {tan_v * f[0] + up[0], tan_v * f[1] + up[1], tan_v * f[2] + up[2]},
      f};
  for (int i = 0; i < 5; ++i) {
    const std::array<double, 3> n = normalized(normals[i]);
    const double d = -(n[0] * position[0] + n[1] * position[1] + n[2] * position[2]) - (i == 4 ? 0.01 : 0.0);
    camera.frustum[std::size_t(i)] = {n[0], n[1], n[2], d};
  }
  camera.pixels_per_radian = viewport_height_px / fov;
  return camera;
}

}  // namespace probeforge::runtime
