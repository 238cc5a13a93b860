#include <array>
#include <vector>

#include "probeforge/formats/chunk.h"

namespace probeforge::formats {

ChunkData make_empty_chunk(const std::int32_t coord[3], std::uint32_t lattice_depth) {
  ChunkData chunk;
  for (int a = 0; a < 3; ++a) chunk.info.coord[a] = coord[a];
  chunk.info.lattice_depth = lattice_depth;
  chunk.info.chunk_size_m = kChunkSizeM;
  chunk.info.cell_lut_depth = 0;
  chunk.cell_lut.assign(1, kInvalidIndex);
  return chunk;
}

std::vector<std::byte> encode_chunk(const ChunkData& chunk) {
  std::vector<SectionData> sections = {
      section_of(kSectionChunkInfo, std::span<const ChunkInfo>(&chunk.info, 1)),
      section_of(kSectionCells, std::span<const Cell>(chunk.cells)),
      section_of(kSectionCellProbes, std::span<const CellProbes>(chunk.cell_probes)),
      section_of(kSectionCellLut, std::span<const std::uint32_t>(chunk.cell_lut)),
      section_of(kSectionProbes, std::span<const Probe>(chunk.probes)),
      section_of(kSectionProbeGBuffer, std::span<const ProbeGBuffer>(chunk.gbuffers)),
      section_of(kSectionProbeDepth, std::span<const ProbeDepth>(chunk.depths)),
      section_of(kSectionPrunedProbes, std::span<const PrunedProbe>(chunk.pruned)),
  };
  if (!chunk.sh.empty()) sections.push_back(section_of(kSectionProbeSh, std::span<const ProbeSh>(chunk.sh)));
  if (!chunk.irradiance.empty())
    sections.push_back(section_of(kSectionProbeIrradiance, std::span<const ProbeIrradiance>(chunk.irradiance)));
  if (!chunk.dominant_light.empty())
    sections.push_back(section_of(kSectionProbeDominantLight, std::span<const ProbeDominantLight>(chunk.dominant_light)));
  if (!chunk.tess_triangles.empty()) {
    sections.push_back(section_of(kSectionTessMaterials, std::span<const TessMaterial>(chunk.tess_materials)));
    sections.push_back(section_of(kSectionTessVertices, std::span<const TessVertex>(chunk.tess_vertices)));
    sections.push_back(section_of(kSectionTessTriangles, std::span<const TessTriangle>(chunk.tess_triangles)));
    sections.push_back(section_of(kSectionTessHeights, std::span<const std::uint16_t>(chunk.tess_heights)));
  }
  if (!chunk.probe_light_lists.empty()) {
    sections.push_back(section_of(kSectionLocalLights, std::span<const BakedLocalLight>(chunk.local_lights)));
    sections.push_back(section_of(kSectionProbeLightLists, std::span<const ProbeLightList>(chunk.probe_light_lists)));
    sections.push_back(section_of(kSectionProbeLightFactors, std::span<const ProbeLightFactors>(chunk.probe_light_factors)));
  }
  if (!chunk.bounce_scale.empty())
    sections.push_back(section_of(kSectionProbeBounceScale, std::span<const ProbeBounceScale>(chunk.bounce_scale)));
  if (!chunk.sh_band4.empty())
    sections.push_back(section_of(kSectionProbeShBand4, std::span<const ProbeShBand4>(chunk.sh_band4)));
  if (!chunk.sun_light.empty())
    sections.push_back(section_of(kSectionProbeSunLight, std::span<const ProbeSunLight>(chunk.sun_light)));
  return encode_container(FileKind::chunk, chunk.info.coord, chunk.channel_mask, sections);
}

}  // namespace probeforge::formats
