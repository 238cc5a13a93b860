#include <cstring>
#include <string>
#include <vector>

#include "probeforge/formats/chunk.h"

namespace probeforge::formats {
namespace {

std::string label(std::uint32_t id) {
  return std::string("section ") + chunk_section_name(id) + " (id " + std::to_string(id) + ")";
}

template <class T>
Status typed_section(const ContainerView& c, std::uint32_t id, std::span<const T>& out) {
  const SectionView* s = c.find(id);
  if (!s) return Status::fail(ErrorCode::missing_section, label(id) + ": missing");
  if (s->entry.element_size != sizeof(T))
    return Status::fail(ErrorCode::bad_section_size,
                        label(id) + ": element_size " + std::to_string(s->entry.element_size) +
                            ", the spec says " + std::to_string(sizeof(T)));
  out = std::span<const T>(reinterpret_cast<const T*>(s->bytes.data()),
                           std::size_t(s->entry.element_count));
  return Status::success();
}

// The four TESS_ sections: all or none; every index and height map range inside its section.
Status read_tessellation(const ContainerView& c, ChunkView& out) {
  const int present = int(c.find(kSectionTessMaterials) != nullptr) + int(c.find(kSectionTessVertices) != nullptr) +
                      int(c.find(kSectionTessTriangles) != nullptr) + int(c.find(kSectionTessHeights) != nullptr);
  if (present == 0) return Status::success();
  if (Status s = typed_section(c, kSectionTessMaterials, out.tess_materials); !s) return s;
  if (Status s = typed_section(c, kSectionTessVertices, out.tess_vertices); !s) return s;
  if (Status s = typed_section(c, kSectionTessTriangles, out.tess_triangles); !s) return s;
  if (Status s = typed_section(c, kSectionTessHeights, out.tess_heights); !s) return s;
  if (out.tess_vertices.size() >= kInvalidIndex || out.tess_materials.size() > 0xFFFF)
    return Status::fail(ErrorCode::bad_section_size, "TESS_VERTICES or TESS_MATERIALS count exceeds its index type");
  for (std::size_t i = 0; i < out.tess_materials.size(); ++i) {
    const TessMaterial& m = out.tess_materials[i];
    const std::string at = label(kSectionTessMaterials) + ": material " + std::to_string(i);
    if (m.kind == kTessHeightMap) {
      if (m.map_width == 0 || m.map_height == 0 || m.map_width > kMaxHeightMapSide || m.map_height > kMaxHeightMapSide)
        return Status::fail(ErrorCode::bad_value, at + ": height map of " + std::to_string(m.map_width) + " x " +
                                                      std::to_string(m.map_height) + " texels (1 .. 16384 each)");
      const std::uint64_t end = std::uint64_t(m.first_height) + std::uint64_t(m.map_width) * m.map_height;
      if (end > out.tess_heights.size())
        return Status::fail(ErrorCode::bad_value, at + ": height map ends at element " + std::to_string(end) +
                                                      ", past TESS_HEIGHTS (" + std::to_string(out.tess_heights.size()) + ")");
    } else if (m.kind == kTessSine) {
      if (m.map_width != 0 || m.map_height != 0 || m.first_height != 0)
        return Status::fail(ErrorCode::bad_value, at + ": a sine material has no height map");
    } else {
      return Status::fail(ErrorCode::bad_value, at + ": unknown kind " + std::to_string(m.kind));
    }
  }
  const std::size_t vertex_count = out.tess_vertices.size();
  for (std::size_t i = 0; i < out.tess_triangles.size(); ++i) {
    const TessTriangle& t = out.tess_triangles[i];
    const std::string at = label(kSectionTessTriangles) + ": triangle " + std::to_string(i);
    for (std::uint32_t v : t.vertex)
      if (v >= vertex_count)
        return Status::fail(ErrorCode::bad_value, at + " names vertex " + std::to_string(v) + " (vertex count " +
                                                      std::to_string(vertex_count) + ")");
    if (t.material >= out.tess_materials.size())
      return Status::fail(ErrorCode::bad_value, at + " names material " + std::to_string(t.material) +
                                                    " (material count " + std::to_string(out.tess_materials.size()) + ")");
    if (t.flags & ~kTessKnownFlags) return Status::fail(ErrorCode::bad_value, at + " has unknown flags");
  }
  return Status::success();
}

// The three local light factor sections: all or none; one run per probe inside the masks, each
// run's lights ascending and inside LOCAL_LIGHTS.
Status read_light_visibility(const ContainerView& c, ChunkView& out) {
  const int present = int(c.find(kSectionLocalLights) != nullptr) + int(c.find(kSectionProbeLightLists) != nullptr) +
                      int(c.find(kSectionProbeLightFactors) != nullptr);
  if (present == 0) return Status::success();
  if (Status s = typed_section(c, kSectionLocalLights, out.local_lights); !s) return s;
  if (Status s = typed_section(c, kSectionProbeLightLists, out.probe_light_lists); !s) return s;
  if (Status s = typed_section(c, kSectionProbeLightFactors, out.probe_light_factors); !s) return s;
  if (out.probe_light_lists.size() != out.probes.size())
    return Status::fail(ErrorCode::bad_section_size, label(kSectionProbeLightLists) + ": " +
                                                         std::to_string(out.probe_light_lists.size()) + " elements for " +
                                                         std::to_string(out.probes.size()) + " probes");
  for (std::size_t i = 0; i < out.probe_light_lists.size(); ++i) {
    const ProbeLightList& run = out.probe_light_lists[i];
    const std::string at = label(kSectionProbeLightLists) + ": probe " + std::to_string(i);
    if (std::uint64_t(run.first) + run.count > out.probe_light_factors.size())
      return Status::fail(ErrorCode::bad_value, at + ": its factors end past PROBE_LIGHT_FACTORS (" +
                                                    std::to_string(out.probe_light_factors.size()) + ")");
    for (std::uint32_t k = 0; k < run.count; ++k) {
      const std::uint32_t light = out.probe_light_factors[run.first + k].light;
      if (light >= out.local_lights.size())
        return Status::fail(ErrorCode::bad_value, at + ": an element names light " + std::to_string(light) + " (light count " +
                                                      std::to_string(out.local_lights.size()) + ")");
      if (k > 0 && light <= out.probe_light_factors[run.first + k - 1].light)
        return Status::fail(ErrorCode::bad_value, at + ": its lights are not strictly ascending");
    }
  }
  return Status::success();
}

}  // namespace

const char* chunk_section_name(std::uint32_t id) {
  switch (id) {
    case kSectionChunkInfo: return "CHUNK_INFO";
    case kSectionCells: return "CELLS";
    case kSectionCellProbes: return "CELL_PROBES";
    case kSectionCellLut: return "CELL_LUT";
    case kSectionProbes: return "PROBES";
    case kSectionProbeGBuffer: return "PROBE_GBUFFER";
    case kSectionProbeDepth: return "PROBE_DEPTH";
    case kSectionPrunedProbes: return "PRUNED_PROBES";
    case kSectionProbeSh: return "PROBE_SH";
    case kSectionProbeIrradiance: return "PROBE_IRRADIANCE";
    case kSectionProbeDominantLight: return "PROBE_DOMINANT_LIGHT";
    case kSectionTessMaterials: return "TESS_MATERIALS";
    case kSectionTessVertices: return "TESS_VERTICES";
    case kSectionTessTriangles: return "TESS_TRIANGLES";
    case kSectionTessHeights: return "TESS_HEIGHTS";
    case kSectionLocalLights: return "LOCAL_LIGHTS";
    case kSectionProbeLightLists: return "PROBE_LIGHT_LISTS";
    case kSectionProbeLightFactors: return "PROBE_LIGHT_FACTORS";
    case kSectionProbeBounceScale: return "PROBE_BOUNCE_SCALE";
    case kSectionProbeShBand4: return "PROBE_SH_BAND4";
    case kSectionProbeSunLight: return "PROBE_SUN_LIGHT";
  }
  return nullptr;
}

const char* channel_name(std::uint32_t bit) {
  switch (bit) {
    case kChannelSky: return "sky";
    case kChannelSun: return "sun";
    case kChannelWater: return "water";
    case kChannelLocalLights: return "local_lights";
    case kChannelBounces: return "bounces";
    case kChannelSound: return "sound";
    case kChannelDisplacement: return "displacement";
    case kChannelIrradianceMap: return "irradiance_map";
    case kChannelDominantLight: return "dominant_light";
  }
  return nullptr;
}

Status read_chunk(std::span<const std::byte> file, const ChunkReadOptions& options,
                  ChunkView& out) {
  out = ChunkView{};
  ContainerView c;
  if (Status s = parse_container(file, FileKind::chunk, ParseOptions{options.verify_checksums}, c); !s)
    return s;
  out.header = c.header;
  if (c.header.channel_mask & ~kKnownChannels)
    return Status::fail(ErrorCode::bad_header, "header: channel_mask has unknown bits");

  std::span<const ChunkInfo> info;
  if (Status s = typed_section(c, kSectionChunkInfo, info); !s) return s;
  if (info.size() != 1)
    return Status::fail(ErrorCode::bad_section_size,
                        label(kSectionChunkInfo) + ": " + std::to_string(info.size()) +
                            " elements, the spec says 1");
  std::memcpy(&out.info, info.data(), sizeof(ChunkInfo));
  const ChunkInfo& ci = out.info;
  for (int a = 0; a < 3; ++a)
    if (ci.coord[a] != c.header.chunk_coord[a])
      return Status::fail(ErrorCode::bad_value,
                          label(kSectionChunkInfo) + ": coord disagrees with the header");
  if (ci.lattice_depth > kMaxLatticeDepth)
    return Status::fail(ErrorCode::bad_value, label(kSectionChunkInfo) + ": lattice_depth " +
                                                  std::to_string(ci.lattice_depth) +
                                                  " exceeds 16");
  if (ci.cell_lut_depth > ci.lattice_depth || ci.cell_lut_depth > kMaxCellLutDepth)
    return Status::fail(ErrorCode::bad_value, label(kSectionChunkInfo) + ": cell_lut_depth " +
                                                  std::to_string(ci.cell_lut_depth) +
                                                  " exceeds lattice_depth or 8");
  if (ci.chunk_size_m != kChunkSizeM)
    return Status::fail(ErrorCode::bad_value, label(kSectionChunkInfo) + ": chunk_size_m is not 64");

  if (Status s = typed_section(c, kSectionCells, out.cells); !s) return s;
  if (Status s = typed_section(c, kSectionCellProbes, out.cell_probes); !s) return s;
  if (Status s = typed_section(c, kSectionCellLut, out.cell_lut); !s) return s;
  if (Status s = typed_section(c, kSectionProbes, out.probes); !s) return s;
  if (Status s = typed_section(c, kSectionProbeGBuffer, out.gbuffers); !s) return s;
  if (Status s = typed_section(c, kSectionProbeDepth, out.depths); !s) return s;
  if (Status s = typed_section(c, kSectionPrunedProbes, out.pruned); !s) return s;
  if (c.find(kSectionProbeSh)) {
    if (Status s = typed_section(c, kSectionProbeSh, out.sh); !s) return s;
  }
  if (c.find(kSectionProbeIrradiance)) {
    if (Status s = typed_section(c, kSectionProbeIrradiance, out.irradiance); !s) return s;
  }
  if (c.find(kSectionProbeDominantLight)) {
    if (Status s = typed_section(c, kSectionProbeDominantLight, out.dominant_light); !s) return s;
  }
  if (c.find(kSectionProbeBounceScale)) {
    if (Status s = typed_section(c, kSectionProbeBounceScale, out.bounce_scale); !s) return s;
  }
  if (c.find(kSectionProbeShBand4)) {
    if (Status s = typed_section(c, kSectionProbeShBand4, out.sh_band4); !s) return s;
  }
  if (c.find(kSectionProbeSunLight)) {
    if (Status s = typed_section(c, kSectionProbeSunLight, out.sun_light); !s) return s;
  }
  for (auto [count, id] : {std::pair{out.irradiance.size(), kSectionProbeIrradiance},
                           std::pair{out.dominant_light.size(), kSectionProbeDominantLight},
                           std::pair{out.bounce_scale.size(), kSectionProbeBounceScale},
                           std::pair{out.sh_band4.size(), kSectionProbeShBand4},
                           std::pair{out.sun_light.size(), kSectionProbeSunLight}})
    if (count != 0 && count != out.probes.size())
      return Status::fail(ErrorCode::bad_section_size, label(id) + ": " + std::to_string(count) + " elements for " +
                                                           std::to_string(out.probes.size()) + " probes");

  const std::uint64_t cell_count = out.cells.size();
  const std::uint64_t probe_count = out.probes.size();
  if (cell_count >= kInvalidIndex || probe_count >= kInvalidIndex)
    return Status::fail(ErrorCode::bad_section_size, "cell or probe count exceeds 2^32 - 2");
  if (!out.sh.empty() && out.sh.size() != out.probes.size())
    return Status::fail(ErrorCode::bad_section_size, label(kSectionProbeSh) + ": " + std::to_string(out.sh.size()) +
                                                         " elements for " + std::to_string(out.probes.size()) + " probes");
  if (out.gbuffers.size() != probe_count || out.depths.size() != probe_count)
    return Status::fail(ErrorCode::bad_section_size,
                        "sections PROBE_GBUFFER and PROBE_DEPTH must hold one element per probe (" +
                            std::to_string(probe_count) + ")");
  const std::uint32_t lattice_extent = 1u << ci.lattice_depth;
  for (std::size_t i = 0; i < out.cells.size(); ++i) {
    const Cell& cell = out.cells[i];
    if (cell.level > ci.lattice_depth)
      return Status::fail(ErrorCode::bad_value, label(kSectionCells) + ": cell " + std::to_string(i) +
                                                    " has level " + std::to_string(cell.level) +
                                                    " beyond lattice_depth");
    const std::uint32_t edge = 1u << (ci.lattice_depth - cell.level);
    for (int a = 0; a < 3; ++a)
      if (cell.lattice_min[a] % edge != 0 || std::uint32_t(cell.lattice_min[a]) + edge > lattice_extent)
        return Status::fail(ErrorCode::bad_value, label(kSectionCells) + ": cell " +
                                                      std::to_string(i) +
                                                      " is not on its level's grid inside the chunk");
    if (cell.flags != 0)
      return Status::fail(ErrorCode::bad_value, label(kSectionCells) + ": cell " + std::to_string(i) +
                                                    " has unknown flags");
  }
  if (out.cell_probes.size() != cell_count)
    return Status::fail(ErrorCode::bad_section_size,
                        label(kSectionCellProbes) + ": " + std::to_string(out.cell_probes.size()) +
                            " elements for " + std::to_string(cell_count) + " cells");
  for (std::size_t i = 0; i < out.cell_probes.size(); ++i)
    for (int k = 0; k < 8; ++k) {
      const std::uint32_t p = out.cell_probes[i].probe[k];
      if (p != kInvalidIndex && p >= probe_count)
        return Status::fail(ErrorCode::bad_value,
                            label(kSectionCellProbes) + ": cell " + std::to_string(i) + " corner " +
                                std::to_string(k) + " names probe " + std::to_string(p) +
                                " (probe count " + std::to_string(probe_count) + ")");
    }
  const std::uint64_t lut_side = std::uint64_t(1) << ci.cell_lut_depth;
  if (out.cell_lut.size() != lut_side * lut_side * lut_side)
    return Status::fail(ErrorCode::bad_section_size,
                        label(kSectionCellLut) + ": " + std::to_string(out.cell_lut.size()) +
                            " entries, cell_lut_depth " + std::to_string(ci.cell_lut_depth) +
                            " needs " + std::to_string(lut_side * lut_side * lut_side));
  for (std::size_t i = 0; i < out.cell_lut.size(); ++i) {
    const std::uint32_t cell = out.cell_lut[i];
    if (cell != kInvalidIndex && cell >= cell_count)
      return Status::fail(ErrorCode::bad_value,
                          label(kSectionCellLut) + ": entry " + std::to_string(i) + " names cell " +
                              std::to_string(cell) + " (cell count " + std::to_string(cell_count) + ")");
  }
  if (Status s = read_tessellation(c, out); !s) return s;
  if (Status s = read_light_visibility(c, out); !s) return s;
  for (const SectionView& s : c.sections)
    if (!chunk_section_name(s.entry.id)) out.unknown_sections.push_back(s);
  return Status::success();
}

namespace {

template <typename T>
std::vector<T> copy_of(std::span<const T> s) {
  return std::vector<T>(s.begin(), s.end());
}

}  // namespace

ChunkData chunk_data_from_view(const ChunkView& view) {
  ChunkData d;
  d.info = view.info;
  d.channel_mask = view.header.channel_mask;
  d.cells = copy_of(view.cells);
  d.cell_probes = copy_of(view.cell_probes);
  d.cell_lut = copy_of(view.cell_lut);
  d.probes = copy_of(view.probes);
  d.gbuffers = copy_of(view.gbuffers);
  d.depths = copy_of(view.depths);
  d.pruned = copy_of(view.pruned);
  d.sh = copy_of(view.sh);
  d.irradiance = copy_of(view.irradiance);
  d.dominant_light = copy_of(view.dominant_light);
  d.bounce_scale = copy_of(view.bounce_scale);
  d.sh_band4 = copy_of(view.sh_band4);
  d.sun_light = copy_of(view.sun_light);
  d.tess_materials = copy_of(view.tess_materials);
  d.tess_vertices = copy_of(view.tess_vertices);
  d.tess_triangles = copy_of(view.tess_triangles);
  d.tess_heights = copy_of(view.tess_heights);
  d.local_lights = copy_of(view.local_lights);
  d.probe_light_lists = copy_of(view.probe_light_lists);
  d.probe_light_factors = copy_of(view.probe_light_factors);
  return d;
}

}  // namespace probeforge::formats
