#include "probeforge/bake/tessellation_base_mesh.h"

#include <algorithm>
#include <cmath>
#include <set>

#include "probeforge/bake/error.h"

namespace probeforge::bake {
namespace {

// A finite number from a displacement description, or an error naming the key.
double number(const nlohmann::json& d, const char* key, const std::string& where) {
  if (!d.contains(key)) throw Error(where + ": extras displacement." + key + " is missing");
  if (!d[key].is_number()) throw Error(where + ": extras displacement." + key + " must be a number");
  const double v = d[key].get<double>();
  if (!std::isfinite(v)) throw Error(where + ": extras displacement." + key + " is not finite");
  return v;
}

DisplacedMaterial parse_displacement(const Scene& scene, std::uint32_t index, std::vector<std::string>& warnings) {
  const Material& m = scene.materials[index];
  const std::string where = scene.source + ": material " + std::to_string(index) + " '" + m.name + "'";
  const nlohmann::json& d = m.extras["displacement"];
  if (!d.is_object()) throw Error(where + ": extras displacement must be an object");
  DisplacedMaterial out;
  out.scene_material = index;
  out.record.source_material = index;
  const bool procedural = d.contains("procedural"), texture = d.contains("texture");
  if (procedural == texture)
    throw Error(where + ": extras displacement needs exactly one of \"procedural\" and \"texture\"");
  std::set<std::string> known;
  if (procedural) {
    known = {"procedural", "amplitude_m", "wavelength_m"};
    if (!d["procedural"].is_string() || d["procedural"].get<std::string>() != "sine")
      throw Error(where + ": extras displacement.procedural must be \"sine\" (the one documented function)");
    const double amplitude = number(d, "amplitude_m", where), wavelength = number(d, "wavelength_m", where);
    if (!(amplitude > 0 && amplitude <= 1))
      throw Error(where + ": extras displacement.amplitude_m must lie in (0, 1] m, the SubD vertex's range");
    if (!(wavelength > 0)) throw Error(where + ": extras displacement.wavelength_m must be positive");
    out.record = formats::sine_tess_material(float(amplitude), float(wavelength), index);
  } else {
    known = {"texture", "scale_m", "bias_m"};
    const double scale = number(d, "scale_m", where), bias = number(d, "bias_m", where);
    const double lo = std::min(bias, bias + scale), hi = std::max(bias, bias + scale);
    if (lo < -1 || hi > 1)
      throw Error(where + ": extras displacement bias_m .. bias_m + scale_m spans [" + std::to_string(lo) + ", " +
                  std::to_string(hi) + "] m, outside the SubD vertex's [-1, 1] m");
    if (m.displacement_texture < 0 || std::size_t(m.displacement_texture) >= scene.textures.size())
      throw Error(where + ": extras displacement.texture was not imported");
    const Texture& t = scene.textures[std::size_t(m.displacement_texture)];
    if (t.width <= 0 || t.height <= 0 || std::uint32_t(t.width) > formats::kMaxHeightMapSide ||
        std::uint32_t(t.height) > formats::kMaxHeightMapSide ||
        t.height16.size() != std::size_t(t.width) * std::size_t(t.height))
      throw Error(where + ": the displacement texture '" + t.name + "' must be 1 .. 16384 texels a side");
    out.record.kind = formats::kTessHeightMap;
    out.record.map_width = std::uint32_t(t.width);
    out.record.map_height = std::uint32_t(t.height);
    out.record.scale_m = float(scale);
    out.record.bias_m = float(bias);
    // The range the texels really reach, not the format's: tighter culling bounds.
    const auto [mn, mx] = std::minmax_element(t.height16.begin(), t.height16.end());
    const float a = float(bias + scale * *mn / 65535.0), b = float(bias + scale * *mx / 65535.0);
    out.record.min_displacement_m = std::min(a, b);
    out.record.max_displacement_m = std::max(a, b);
    out.heights = t.height16;
  }
  for (const auto& [key, value] : d.items())
    if (!known.count(key)) warnings.push_back(where + ": extras displacement." + key + " is not a known key; ignored");
  return out;
}

// Chunk-local coordinate on the 1/4096 m grid, exactly (formats::kTessPositionQuantumM): the
// world point is snapped first, so every chunk holding the vertex stores the same point.
float snapped_local(double world, std::int32_t chunk) {
  const double snapped = std::nearbyint(world * 4096.0) / 4096.0;
  return float(snapped - double(chunk) * double(formats::kChunkSizeM));
}

std::array<float, 3> unit_or_up(const Vec3f& n) {
  const double l = std::sqrt(double(n[0]) * n[0] + double(n[1]) * n[1] + double(n[2]) * n[2]);
  if (!(l > 1e-12) || !std::isfinite(l)) return {0, 1, 0};
  return {float(n[0] / l), float(n[1] / l), float(n[2] / l)};
}

}  // namespace

std::vector<DisplacedMaterial> displaced_materials(const Scene& scene, std::vector<std::string>& warnings) {
  std::vector<DisplacedMaterial> out;
  for (std::uint32_t i = 0; i < scene.materials.size(); ++i) {
    const nlohmann::json& extras = scene.materials[i].extras;
    if (extras.is_object() && extras.contains("displacement")) out.push_back(parse_displacement(scene, i, warnings));
  }
  return out;
}

std::map<ChunkCoord, TessellationChunk> build_tessellation_chunks(const Scene& scene,
                                                                  const std::vector<DisplacedMaterial>& materials,
                                                                  const SliverThresholds& thresholds,
                                                                  const std::vector<ChunkCoord>& baked_chunks,
                                                                  TessellationStats& stats) {
  std::map<std::uint32_t, std::size_t> displaced;  // scene material -> index into materials
  for (std::size_t i = 0; i < materials.size(); ++i) displaced[materials[i].scene_material] = i;
  const std::set<ChunkCoord> baked(baked_chunks.begin(), baked_chunks.end());
  std::map<ChunkCoord, TessellationChunk> out;
  // Per chunk: scene vertex -> chunk vertex, material -> chunk material.
  std::map<ChunkCoord, std::map<std::uint32_t, std::uint32_t>> vertex_of;
  std::map<ChunkCoord, std::map<std::size_t, std::uint16_t>> material_of;
  for (std::size_t t = 0; t < scene.triangles.size(); ++t) {
    const std::uint32_t scene_material = scene.primitives[scene.triangle_primitive[t]].material;
    const auto found = displaced.find(scene_material);
    if (found == displaced.end()) continue;
    const auto& tri = scene.triangles[t];
    const Vec3d& a = scene.positions[tri[0]];
    const Vec3d& b = scene.positions[tri[1]];
    const Vec3d& c = scene.positions[tri[2]];
    const ChunkCoord chunk = chunk_of_point({(a[0] + b[0] + c[0]) / 3, (a[1] + b[1] + c[1]) / 3, (a[2] + b[2] + c[2]) / 3});
    if (!baked.count(chunk)) {
      stats.outside_baked_chunks += 1;
      continue;
    }
    TessellationChunk& tc = out[chunk];
    auto [mat_it, new_material] = material_of[chunk].try_emplace(found->second, std::uint16_t(tc.materials.size()));
    if (new_material) {
      if (tc.materials.size() >= 0xFFFF) throw Error(scene.source + ": more than 65535 displaced materials in one chunk");
      const DisplacedMaterial& dm = materials[found->second];
      formats::TessMaterial record = dm.record;
      if (record.kind == formats::kTessHeightMap) {
        record.first_height = std::uint32_t(tc.heights.size());
        tc.heights.insert(tc.heights.end(), dm.heights.begin(), dm.heights.end());
      }
      tc.materials.push_back(record);
    }
    formats::TessTriangle out_tri{};
    for (int k = 0; k < 3; ++k) {
      const std::uint32_t v = tri[std::size_t(k)];
      auto [it, inserted] = vertex_of[chunk].try_emplace(v, std::uint32_t(tc.vertices.size()));
      if (inserted) {
        formats::TessVertex tv{};
        for (int ax = 0; ax < 3; ++ax) tv.position_m[ax] = snapped_local(scene.positions[v][std::size_t(ax)], chunk[std::size_t(ax)]);
        const auto n = unit_or_up(v < scene.normals.size() ? scene.normals[v] : Vec3f{0, 1, 0});
        std::copy(n.begin(), n.end(), tv.normal);
        const Vec2f uv = v < scene.uvs.size() ? scene.uvs[v] : Vec2f{0, 0};
        tv.uv[0] = uv[0];
        tv.uv[1] = uv[1];
        tv.displacement_weight = v < scene.color_red.size() ? std::clamp(scene.color_red[v], 0.0f, 1.0f) : 1.0f;
        tc.vertices.push_back(tv);
        stats.vertices += 1;
      }
      out_tri.vertex[k] = it->second;
    }
    out_tri.material = mat_it->second;
    const TriangleQuality quality = triangle_quality(a, b, c, thresholds);
    out_tri.waste_factor = std::isfinite(quality.waste_factor) ? float(quality.waste_factor) : 0.0f;
    switch (quality.cls) {
      case SliverClass::needle: out_tri.flags = formats::kTessNeedle, stats.needles += 1; break;
      case SliverClass::cap: out_tri.flags = formats::kTessCap, stats.caps += 1; break;
      case SliverClass::degenerate: out_tri.flags = formats::kTessDegenerate, stats.degenerate += 1; break;
      case SliverClass::fine: break;
    }
    tc.triangles.push_back(out_tri);
    stats.triangles += 1;
  }
  return out;
}

std::size_t force_min_displacement(Scene& scene, const std::vector<DisplacedMaterial>& materials) {
  std::map<std::uint32_t, float> least;
  for (const DisplacedMaterial& m : materials) least[m.scene_material] = m.record.min_displacement_m;
  std::vector<std::uint8_t> moved(scene.positions.size(), 0);
  std::size_t count = 0;
  for (const Primitive& p : scene.primitives) {
    const auto it = least.find(p.material);
    if (it == least.end() || it->second == 0.0f) continue;
    for (std::uint32_t v = p.first_vertex; v < p.first_vertex + p.vertex_count && v < scene.positions.size(); ++v) {
      if (moved[v]) continue;
      moved[v] = 1;
      const auto n = unit_or_up(v < scene.normals.size() ? scene.normals[v] : Vec3f{0, 1, 0});
      const double w = v < scene.color_red.size() ? std::clamp(scene.color_red[v], 0.0f, 1.0f) : 1.0f;
      if (w == 0) continue;  // locked
      for (int a = 0; a < 3; ++a) scene.positions[v][std::size_t(a)] += double(it->second) * w * double(n[std::size_t(a)]);
      count += 1;
    }
  }
  if (count > 0) update_bounds(scene);
  return count;
}

}  // namespace probeforge::bake
