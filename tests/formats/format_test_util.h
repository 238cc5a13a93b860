// Builders for chunk files with real content, and a way to re-seal a file after a test
// has edited its table or header on purpose (so structural checks, not CRCs, must catch it).
#pragma once

#include <cstring>
#include <vector>

#include "probeforge/formats/chunk.h"
#include "probeforge/formats/crc32.h"
#include "probeforge/formats/half.h"
#include "probeforge/formats/octahedral.h"

namespace probeforge::testing {

// A depth-1 chunk: 8 cells of level 1, 27 probes on the 3x3x3 corner lattice, LUT depth 1.
inline formats::ChunkData sample_chunk(const std::int32_t coord[3] = nullptr) {
  const std::int32_t origin[3] = {0, 0, 0};
  formats::ChunkData c = formats::make_empty_chunk(coord ? coord : origin, 1);
  c.info.cell_lut_depth = 1;
  c.info.bounds_max_m[0] = c.info.bounds_max_m[1] = c.info.bounds_max_m[2] = 64;
  c.cell_lut.assign(8, formats::kInvalidIndex);
  for (int z = 0; z < 3; ++z)
    for (int y = 0; y < 3; ++y)
      for (int x = 0; x < 3; ++x) {
        formats::Probe p{};
        p.lattice[0] = c.info.coord[0] * 2 + x;
        p.lattice[1] = c.info.coord[1] * 2 + y;
        p.lattice[2] = c.info.coord[2] * 2 + z;
        c.probes.push_back(p);
        // Data that differs per probe and texel (a function of the world lattice key, so a
        // probe on a chunk border is the same in both chunks), with a wrapped depth border.
        formats::ProbeGBuffer g{};
        for (int t = 0; t < 256; ++t) {
          g.texel[t].albedo_rgb565 = std::uint16_t(t * 97 + p.lattice[0]);
          g.texel[t].sky_visibility = std::uint8_t(t);
          g.texel[t].depth_half = formats::float_to_half(1.0f + float(t) / 16.0f + float(p.lattice[1]));
        }
        c.gbuffers.push_back(g);
        formats::ProbeDepth d{};
        for (int j = -1; j <= 24; ++j)
          for (int i = -1; i <= 24; ++i) {
            const auto w = formats::octahedral_wrap(i, j, 24);
            d.depth_half[(j + 1) * 26 + (i + 1)] = formats::float_to_half(0.5f + float(w[0] + 24 * w[1]) / 64.0f + float(p.lattice[2] & 7));
          }
        c.depths.push_back(d);
      }
  for (int z = 0; z < 2; ++z)
    for (int y = 0; y < 2; ++y)
      for (int x = 0; x < 2; ++x) {
        formats::Cell cell{};
        cell.lattice_min[0] = std::uint16_t(x);
        cell.lattice_min[1] = std::uint16_t(y);
        cell.lattice_min[2] = std::uint16_t(z);
        cell.level = 1;
        formats::CellProbes cp{};
        for (int k = 0; k < 8; ++k)
          cp.probe[k] = std::uint32_t((x + (k & 1)) + 3 * (y + ((k >> 1) & 1)) + 9 * (z + ((k >> 2) & 1)));
        c.cell_lut[std::size_t(x + 2 * y + 4 * z)] = std::uint32_t(c.cells.size());
        c.cells.push_back(cell);
        c.cell_probes.push_back(cp);
      }
  return c;
}

// sample_chunk() with a displaced base mesh: a 2 x 2 quad grid (8 triangles, 9 vertices) on a
// 1/4096 m grid, one sine material and one 4 x 2 height map, channel bit displacement set.
inline formats::ChunkData sample_chunk_with_tessellation() {
  formats::ChunkData c = sample_chunk();
  c.channel_mask |= formats::kChannelDisplacement;
  const formats::TessMaterial sine = formats::sine_tess_material(0.05f, 0.5f);
  formats::TessMaterial map{};
  map.kind = formats::kTessHeightMap;
  map.map_width = 4;
  map.map_height = 2;
  map.scale_m = 0.1f;
  map.bias_m = -0.05f;
  map.min_displacement_m = -0.05f;
  map.max_displacement_m = 0.05f;
  map.source_material = 3;
  c.tess_materials = {sine, map};
  for (int i = 0; i < 8; ++i) c.tess_heights.push_back(std::uint16_t(i * 8191));
  for (int j = 0; j < 3; ++j)
    for (int i = 0; i < 3; ++i) {
      formats::TessVertex v{};
      v.position_m[0] = 10.0f + float(i) * 0.25f;
      v.position_m[1] = 1.0f;
      v.position_m[2] = 20.0f + float(j) * 0.25f;
      v.normal[1] = 1;
      v.uv[0] = float(i) / 2;
      v.uv[1] = float(j) / 2;
      v.displacement_weight = (i == 0) ? 0.0f : 1.0f;
      c.tess_vertices.push_back(v);
    }
  for (std::uint32_t j = 0; j < 2; ++j)
    for (std::uint32_t i = 0; i < 2; ++i) {
      const std::uint32_t a = j * 3 + i, b = a + 1, d = a + 3, e = d + 1;
      const std::uint16_t material = std::uint16_t(i);
      c.tess_triangles.push_back({{a, d, b}, material, 0, 1.732f});
      c.tess_triangles.push_back({{b, d, e}, material, formats::kTessNeedle, 1.732f});
    }
  return c;
}

// sample_chunk() with local light factors: two lights (a point light and a spot); probe i
// has an element for light 0 when i is even and for light 1 when i % 3 == 0, each lighting
// texels 0 to 9 (whose rays hit: the sample's texel t has sky_visibility t).
inline formats::ChunkData sample_chunk_with_light_factors() {
  formats::ChunkData c = sample_chunk();
  c.channel_mask |= formats::kChannelLocalLights;
  formats::BakedLocalLight point{}, spot{};
  point.position_m[0] = 12, point.position_m[1] = 3, point.position_m[2] = 40;
  point.cos_inner = 1;
  spot.position_m[0] = 30, spot.position_m[1] = 5, spot.position_m[2] = 2;
  spot.range_m = 10;
  spot.direction[1] = -1;
  spot.cos_inner = 0.9f, spot.cos_outer = 0.7f;
  spot.spot = 1;
  c.local_lights = {point, spot};
  for (std::uint32_t i = 0; i < c.probes.size(); ++i) {
    const std::uint32_t first = std::uint32_t(c.probe_light_factors.size());
    for (std::uint32_t light : {0u, 1u}) {
      if ((light == 0 && i % 2 != 0) || (light == 1 && i % 3 != 0)) continue;
      formats::ProbeLightFactors f{};
      f.light = light;
      f.scale = 0.5f + float(i);
      for (int t = 0; t < 10; ++t) f.code[t] = std::uint8_t(25 * t + 5);
      c.probe_light_factors.push_back(f);
    }
    c.probe_light_lists.push_back({first, std::uint32_t(c.probe_light_factors.size()) - first});
  }
  return c;
}

// Recomputes the section table's and the header's CRCs (FORMAT.md offsets 48 and 52).
inline void reseal(std::vector<std::byte>& file) {
  if (file.size() < 64) return;
  std::uint32_t count;
  std::memcpy(&count, file.data() + 16, 4);
  if (64 + std::uint64_t(count) * 32 > file.size()) count = 0;  // the parser rejects it anyway
  const std::uint32_t table = formats::crc32(std::span<const std::byte>(file.data() + 64, std::size_t(count) * 32));
  std::memcpy(file.data() + 48, &table, 4);
  const std::uint32_t header = formats::crc32(std::span<const std::byte>(file.data(), 52));
  std::memcpy(file.data() + 52, &header, 4);
}

// Byte offset of section table entry `i`, field at `field` (0 id, 4 element_size, 8 offset,
// 16 count, 24 crc).
inline std::size_t table_field(std::size_t i, std::size_t field) { return 64 + 32 * i + field; }

template <class T>
void poke(std::vector<std::byte>& file, std::size_t at, T value) {
  std::memcpy(file.data() + at, &value, sizeof(T));
}

}  // namespace probeforge::testing
