#include "probeforge/formats/chunk.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <random>

#include "format_test_util.h"

using namespace probeforge::formats;
using probeforge::testing::poke;
using probeforge::testing::reseal;
using probeforge::testing::sample_chunk;
using probeforge::testing::table_field;

namespace {

Status parse(const std::vector<std::byte>& file, ChunkView& view) { return read_chunk(file, {true}, view); }

// The chunk's file with section `id` left out (the rest as encode_chunk writes them).
std::vector<std::byte> encode_without(const ChunkData& c, std::uint32_t id) {
  const std::vector<std::byte> file = encode_chunk(c);
  ContainerView container;
  EXPECT_TRUE(parse_container(file, FileKind::chunk, ParseOptions{true}, container));
  std::vector<SectionData> sections;
  for (const SectionView& sv : container.sections)
    if (sv.entry.id != id) sections.push_back({sv.entry.id, sv.entry.element_size, sv.entry.element_count, sv.bytes.data()});
  return encode_container(FileKind::chunk, c.info.coord, c.channel_mask, sections);
}

}  // namespace

TEST(ChunkFormat, RoundTripsEverySection) {
  const std::int32_t coord[3] = {-3, 0, 156};
  ChunkData in = sample_chunk(coord);
  in.channel_mask = kChannelSky | kChannelSun;
  in.probes[5].flags = kProbeRelocated;
  const std::vector<std::byte> file = encode_chunk(in);
  ChunkView v;
  ASSERT_TRUE(parse(file, v)) << parse(file, v).message;
  EXPECT_EQ(v.header.channel_mask, in.channel_mask);
  EXPECT_EQ(std::memcmp(&v.info, &in.info, sizeof(ChunkInfo)), 0);
  ASSERT_EQ(v.cells.size(), in.cells.size());
  EXPECT_EQ(std::memcmp(v.cells.data(), in.cells.data(), in.cells.size() * sizeof(Cell)), 0);
  ASSERT_EQ(v.cell_probes.size(), in.cell_probes.size());
  EXPECT_EQ(std::memcmp(v.cell_probes.data(), in.cell_probes.data(), in.cell_probes.size() * sizeof(CellProbes)), 0);
  ASSERT_EQ(v.cell_lut.size(), in.cell_lut.size());
  EXPECT_TRUE(std::equal(v.cell_lut.begin(), v.cell_lut.end(), in.cell_lut.begin()));
  ASSERT_EQ(v.probes.size(), in.probes.size());
  EXPECT_EQ(std::memcmp(v.probes.data(), in.probes.data(), in.probes.size() * sizeof(Probe)), 0);
  ASSERT_EQ(v.gbuffers.size(), in.gbuffers.size());
  EXPECT_EQ(std::memcmp(v.gbuffers.data(), in.gbuffers.data(), in.gbuffers.size() * sizeof(ProbeGBuffer)), 0);
  ASSERT_EQ(v.depths.size(), in.depths.size());
  EXPECT_EQ(std::memcmp(v.depths.data(), in.depths.data(), in.depths.size() * sizeof(ProbeDepth)), 0);
  EXPECT_EQ(v.header.chunk_coord[2], 156);
}

TEST(ChunkFormat, SpansPointIntoTheBufferAligned) {
  const std::vector<std::byte> file = encode_chunk(sample_chunk());
  ChunkView v;
  ASSERT_TRUE(parse(file, v));
  const auto* lo = file.data();
  EXPECT_GE(reinterpret_cast<const std::byte*>(v.probes.data()), lo);
  EXPECT_LT(reinterpret_cast<const std::byte*>(v.probes.data()), lo + file.size());
  EXPECT_EQ(reinterpret_cast<std::uintptr_t>(v.probes.data()) % 16, 0u);
  EXPECT_EQ(reinterpret_cast<std::uintptr_t>(v.cells.data()) % 16, 0u);
}

TEST(ChunkFormat, EncodingIsDeterministic) {
  EXPECT_EQ(encode_chunk(sample_chunk()), encode_chunk(sample_chunk()));
}

TEST(ChunkFormat, EmptyChunkIsValid) {
  const std::int32_t coord[3] = {1, 2, 3};
  ChunkView v;
  ASSERT_TRUE(parse(encode_chunk(make_empty_chunk(coord, 6)), v));
  EXPECT_EQ(v.cells.size(), 0u);
  EXPECT_EQ(v.cell_lut.size(), 1u);
  EXPECT_EQ(v.info.lattice_depth, 6u);
}

TEST(ChunkFormat, EveryTruncationIsAnErrorNeverACrash) {
  const std::vector<std::byte> file = encode_chunk(sample_chunk());
  for (std::size_t n = 0; n < file.size(); ++n) {
    ChunkView v;
    const Status s = read_chunk(std::span<const std::byte>(file.data(), n), {true}, v);
    EXPECT_FALSE(s.ok()) << "truncated to " << n << " bytes was accepted";
    EXPECT_FALSE(s.message.empty());
  }
}

TEST(ChunkFormat, EverySingleBitFlipIsDetected) {
  const std::vector<std::byte> file = encode_chunk(sample_chunk());
  // Every bit of the header, the table, the small sections and the padding; every 61st byte
  // of the large per-probe sections (their CRC covers every byte alike).
  std::uint64_t big_begin, big_end, end_of_depth_count;
  std::memcpy(&big_begin, file.data() + table_field(5, 8), 8);
  std::memcpy(&end_of_depth_count, file.data() + table_field(6, 16), 8);
  std::memcpy(&big_end, file.data() + table_field(6, 8), 8);
  big_end += end_of_depth_count * sizeof(ProbeDepth);
  std::size_t tried = 0, detected = 0;
  for (std::size_t byte = 0; byte < file.size(); ++byte) {
    if (byte >= big_begin && byte < big_end && byte % 61 != 0) continue;
    for (int bit = 0; bit < 8; ++bit) {
      ++tried;
      std::vector<std::byte> bad = file;
      bad[byte] ^= std::byte(1u << bit);
      ChunkView v;
      if (!parse(bad, v).ok()) ++detected;
      else ADD_FAILURE() << "flip of byte " << byte << " bit " << bit << " went unnoticed";
    }
  }
  EXPECT_EQ(detected, tried);
  EXPECT_GT(tried, 8000u);
}

TEST(ChunkFormat, RandomMultiByteCorruptionNeverCrashes) {
  const std::vector<std::byte> file = encode_chunk(sample_chunk());
  std::mt19937 rng(1234);
  for (int trial = 0; trial < 2000; ++trial) {
    std::vector<std::byte> bad = file;
    const int flips = 1 + int(rng() % 8);
    for (int f = 0; f < flips; ++f) bad[rng() % bad.size()] = std::byte(rng() & 0xFF);
    if (trial % 2) reseal(bad);  // half with valid header/table CRCs: structure checks must hold
    ChunkView v;
    const Status s = read_chunk(bad, {trial % 3 != 0}, v);
    if (s.ok()) {  // whatever was accepted must be safe to index
      for (const CellProbes& cp : v.cell_probes)
        for (std::uint32_t p : cp.probe) EXPECT_TRUE(p == kInvalidIndex || p < v.probes.size());
      for (std::uint32_t c : v.cell_lut) EXPECT_TRUE(c == kInvalidIndex || c < v.cells.size());
    }
  }
}

TEST(ChunkFormat, WrongMagicKindAndVersion) {
  std::vector<std::byte> file = encode_chunk(sample_chunk());
  ChunkView v;
  std::vector<std::byte> bad = file;
  bad[0] = std::byte('X');
  EXPECT_EQ(parse(bad, v).code, ErrorCode::bad_magic);
  bad = file;
  std::memcpy(bad.data(), "PFMANIF", 7);
  reseal(bad);
  const Status kind = parse(bad, v);
  EXPECT_EQ(kind.code, ErrorCode::bad_magic);
  EXPECT_NE(kind.message.find("manifest"), std::string::npos) << kind.message;
  bad = file;
  poke<std::uint32_t>(bad, 8, 2);
  reseal(bad);
  const Status version = parse(bad, v);
  EXPECT_EQ(version.code, ErrorCode::unsupported_version);
  EXPECT_NE(version.message.find("version 2"), std::string::npos) << version.message;
}

TEST(ChunkFormat, OverlappingSectionsAreRejected) {
  std::vector<std::byte> file = encode_chunk(sample_chunk());
  std::uint64_t first_offset;
  std::memcpy(&first_offset, file.data() + table_field(0, 8), 8);
  poke<std::uint64_t>(file, table_field(1, 8), first_offset);  // section 1 starts on section 0
  reseal(file);
  ChunkView v;
  const Status s = parse(file, v);
  EXPECT_EQ(s.code, ErrorCode::bad_section_table);
  EXPECT_NE(s.message.find("overlaps"), std::string::npos) << s.message;
}

TEST(ChunkFormat, SectionPastTheEndIsRejected) {
  std::vector<std::byte> file = encode_chunk(sample_chunk());
  poke<std::uint64_t>(file, table_field(6, 8), file.size() + 16);
  reseal(file);
  ChunkView v;
  EXPECT_EQ(parse(file, v).code, ErrorCode::section_out_of_range);
}

TEST(ChunkFormat, CountsThatOverflowSizeArithmeticAreRejected) {
  std::vector<std::byte> file = encode_chunk(sample_chunk());
  // 2^61 elements of 8 bytes: the byte size wraps a 64-bit integer to 0.
  poke<std::uint64_t>(file, table_field(1, 16), std::uint64_t(1) << 61);
  reseal(file);
  ChunkView v;
  EXPECT_EQ(parse(file, v).code, ErrorCode::section_out_of_range);
  file = encode_chunk(sample_chunk());
  poke<std::uint64_t>(file, table_field(1, 16), std::numeric_limits<std::uint64_t>::max());
  reseal(file);
  EXPECT_EQ(parse(file, v).code, ErrorCode::section_out_of_range);
  file = encode_chunk(sample_chunk());
  poke<std::uint32_t>(file, 16, 0x7FFFFFFFu);  // section_count
  reseal(file);
  EXPECT_EQ(parse(file, v).code, ErrorCode::bad_header);
}

TEST(ChunkFormat, UnknownSectionsAreSkipped) {
  ChunkData c = sample_chunk();
  const std::uint32_t extra[4] = {1, 2, 3, 4};
  const std::array<SectionData, 9> sections = {
      section_of(kSectionChunkInfo, std::span<const ChunkInfo>(&c.info, 1)),
      section_of(kSectionCells, std::span<const Cell>(c.cells)),
      section_of(kSectionCellProbes, std::span<const CellProbes>(c.cell_probes)),
      section_of(kSectionCellLut, std::span<const std::uint32_t>(c.cell_lut)),
      section_of(kSectionProbes, std::span<const Probe>(c.probes)),
      section_of(kSectionProbeGBuffer, std::span<const ProbeGBuffer>(c.gbuffers)),
      section_of(kSectionProbeDepth, std::span<const ProbeDepth>(c.depths)),
      section_of(kSectionPrunedProbes, std::span<const PrunedProbe>(c.pruned)),
      section_of(999u, std::span<const std::uint32_t>(extra, 4)),
  };
  const std::vector<std::byte> file = encode_container(FileKind::chunk, c.info.coord, 0, sections);
  ChunkView v;
  ASSERT_TRUE(parse(file, v));
  ASSERT_EQ(v.unknown_sections.size(), 1u);
  EXPECT_EQ(v.unknown_sections[0].entry.id, 999u);
  EXPECT_EQ(v.probes.size(), 27u);
}

TEST(ChunkFormat, PerProbeSectionsMustMatchTheProbeCount) {
  ChunkData c = sample_chunk();
  c.depths.pop_back();
  ChunkView v;
  EXPECT_EQ(parse(encode_chunk(c), v).code, ErrorCode::bad_section_size);
  c = sample_chunk();
  c.gbuffers.push_back(c.gbuffers[0]);
  EXPECT_EQ(parse(encode_chunk(c), v).code, ErrorCode::bad_section_size);
}

TEST(ChunkFormat, MissingSectionIsNamed) {
  ChunkData c = sample_chunk();
  const std::array<SectionData, 1> sections = {section_of(kSectionChunkInfo, std::span<const ChunkInfo>(&c.info, 1))};
  ChunkView v;
  const Status s = parse(encode_container(FileKind::chunk, c.info.coord, 0, sections), v);
  EXPECT_EQ(s.code, ErrorCode::missing_section);
  EXPECT_NE(s.message.find("CELLS"), std::string::npos) << s.message;
}

TEST(ChunkFormat, IndicesOutOfRangeAreRejected) {
  ChunkView v;
  ChunkData c = sample_chunk();
  c.cell_probes[3].probe[5] = 27;  // one past the last probe
  Status s = parse(encode_chunk(c), v);
  EXPECT_EQ(s.code, ErrorCode::bad_value);
  EXPECT_NE(s.message.find("cell 3 corner 5 names probe 27 (probe count 27)"), std::string::npos) << s.message;

  c = sample_chunk();
  c.cell_lut[2] = 8;
  EXPECT_EQ(parse(encode_chunk(c), v).code, ErrorCode::bad_value);

  c = sample_chunk();
  c.cells[0].level = 2;  // deeper than lattice_depth 1
  EXPECT_EQ(parse(encode_chunk(c), v).code, ErrorCode::bad_value);

  c = sample_chunk();
  c.cells[1].level = 0;  // a whole-chunk cell cannot start at lattice 1
  EXPECT_EQ(parse(encode_chunk(c), v).code, ErrorCode::bad_value);

  c = sample_chunk();
  c.cell_lut.pop_back();  // LUT depth 1 needs 8 entries
  EXPECT_EQ(parse(encode_chunk(c), v).code, ErrorCode::bad_section_size);

  c = sample_chunk();
  c.cell_probes.pop_back();
  EXPECT_EQ(parse(encode_chunk(c), v).code, ErrorCode::bad_section_size);

  c = sample_chunk();
  c.info.lattice_depth = 17;
  EXPECT_EQ(parse(encode_chunk(c), v).code, ErrorCode::bad_value);
}

TEST(ChunkFormat, TessellationSectionsRoundTrip) {
  const ChunkData in = probeforge::testing::sample_chunk_with_tessellation();
  const std::vector<std::byte> file = encode_chunk(in);
  ChunkView v;
  ASSERT_TRUE(parse(file, v)) << parse(file, v).message;
  ASSERT_EQ(v.tess_materials.size(), 2u);
  ASSERT_EQ(v.tess_vertices.size(), 9u);
  ASSERT_EQ(v.tess_triangles.size(), 8u);
  ASSERT_EQ(v.tess_heights.size(), 8u);
  EXPECT_EQ(std::memcmp(v.tess_materials.data(), in.tess_materials.data(), 2 * sizeof(TessMaterial)), 0);
  EXPECT_EQ(std::memcmp(v.tess_vertices.data(), in.tess_vertices.data(), 9 * sizeof(TessVertex)), 0);
  EXPECT_EQ(std::memcmp(v.tess_triangles.data(), in.tess_triangles.data(), 8 * sizeof(TessTriangle)), 0);
  EXPECT_TRUE(std::equal(v.tess_heights.begin(), v.tess_heights.end(), in.tess_heights.begin()));
  EXPECT_TRUE(v.unknown_sections.empty());
  // A chunk without displaced triangles writes none of the four.
  ChunkView plain;
  ASSERT_TRUE(parse(encode_chunk(sample_chunk()), plain));
  EXPECT_TRUE(plain.tess_triangles.empty() && plain.tess_vertices.empty() && plain.tess_materials.empty());
}

TEST(ChunkFormat, TessellationIndicesAndRangesAreChecked) {
  using probeforge::testing::sample_chunk_with_tessellation;
  ChunkView v;
  ChunkData c = sample_chunk_with_tessellation();
  c.tess_triangles[5].vertex[2] = 9;  // one past the last vertex
  Status s = parse(encode_chunk(c), v);
  EXPECT_EQ(s.code, ErrorCode::bad_value);
  EXPECT_NE(s.message.find("triangle 5 names vertex 9 (vertex count 9)"), std::string::npos) << s.message;

  c = sample_chunk_with_tessellation();
  c.tess_triangles[0].material = 2;
  s = parse(encode_chunk(c), v);
  EXPECT_NE(s.message.find("triangle 0 names material 2"), std::string::npos) << s.message;

  c = sample_chunk_with_tessellation();
  c.tess_triangles[1].flags = 8;
  EXPECT_EQ(parse(encode_chunk(c), v).code, ErrorCode::bad_value);

  c = sample_chunk_with_tessellation();
  c.tess_heights.pop_back();  // the 4 x 2 map now ends past the section
  s = parse(encode_chunk(c), v);
  EXPECT_NE(s.message.find("material 1: height map ends at element 8, past TESS_HEIGHTS (7)"), std::string::npos)
      << s.message;

  c = sample_chunk_with_tessellation();
  c.tess_materials[1].first_height = 0xFFFFFFFFu;  // would wrap in 32 bits
  EXPECT_EQ(parse(encode_chunk(c), v).code, ErrorCode::bad_value);

  c = sample_chunk_with_tessellation();
  c.tess_materials[1].map_width = 0x80000000u;
  EXPECT_EQ(parse(encode_chunk(c), v).code, ErrorCode::bad_value);

  c = sample_chunk_with_tessellation();
  c.tess_materials[0].kind = 7;
  s = parse(encode_chunk(c), v);
  EXPECT_NE(s.message.find("material 0: unknown kind 7"), std::string::npos) << s.message;

  c = sample_chunk_with_tessellation();
  c.tess_materials[0].map_width = 4;  // a sine has no map
  EXPECT_EQ(parse(encode_chunk(c), v).code, ErrorCode::bad_value);

  // One of the four missing: the others name it.
  s = parse(encode_without(sample_chunk_with_tessellation(), kSectionTessHeights), v);
  EXPECT_EQ(s.code, ErrorCode::missing_section);
  EXPECT_NE(s.message.find("TESS_HEIGHTS"), std::string::npos) << s.message;
}

TEST(ChunkFormat, LightFactorSectionsRoundTrip) {
  const ChunkData in = probeforge::testing::sample_chunk_with_light_factors();
  ChunkView v;
  const std::vector<std::byte> file = encode_chunk(in);
  ASSERT_TRUE(parse(file, v)) << parse(file, v).message;
  ASSERT_EQ(v.local_lights.size(), 2u);
  ASSERT_EQ(v.probe_light_lists.size(), 27u);
  ASSERT_EQ(v.probe_light_factors.size(), in.probe_light_factors.size());
  EXPECT_EQ(std::memcmp(v.local_lights.data(), in.local_lights.data(), 2 * sizeof(BakedLocalLight)), 0);
  EXPECT_EQ(std::memcmp(v.probe_light_factors.data(), in.probe_light_factors.data(),
                        in.probe_light_factors.size() * sizeof(ProbeLightFactors)),
            0);
  EXPECT_EQ(v.probe_light_lists[6].count, 2u);  // even and a multiple of 3
  EXPECT_FLOAT_EQ(light_factor(v.probe_light_factors[v.probe_light_lists[6].first], 9), 6.5f * (230.0f / 255) * (230.0f / 255));
  EXPECT_EQ(light_factor(v.probe_light_factors[0], 10), 0.0f);
  ChunkView plain;
  ASSERT_TRUE(parse(encode_chunk(sample_chunk()), plain));
  EXPECT_TRUE(plain.local_lights.empty() && plain.probe_light_lists.empty() && plain.probe_light_factors.empty());
}

TEST(ChunkFormat, LightFactorRunsAndLightsAreChecked) {
  using probeforge::testing::sample_chunk_with_light_factors;
  ChunkView v;
  ChunkData c = sample_chunk_with_light_factors();
  c.probe_light_lists[26].count += 1;  // one past the last element
  Status s = parse(encode_chunk(c), v);
  EXPECT_EQ(s.code, ErrorCode::bad_value);
  EXPECT_NE(s.message.find("probe 26: its factors end past PROBE_LIGHT_FACTORS"), std::string::npos) << s.message;

  c = sample_chunk_with_light_factors();
  c.probe_light_lists[3].first = 0xFFFFFFFFu;  // would wrap in 32 bits
  EXPECT_EQ(parse(encode_chunk(c), v).code, ErrorCode::bad_value);

  c = sample_chunk_with_light_factors();
  c.probe_light_factors[1].light = 2;
  s = parse(encode_chunk(c), v);
  EXPECT_NE(s.message.find("names light 2 (light count 2)"), std::string::npos) << s.message;

  c = sample_chunk_with_light_factors();
  std::swap(c.probe_light_factors[0], c.probe_light_factors[1]);  // probe 0's run: lights 1, 0
  s = parse(encode_chunk(c), v);
  EXPECT_NE(s.message.find("probe 0: its lights are not strictly ascending"), std::string::npos) << s.message;

  c = sample_chunk_with_light_factors();
  c.probe_light_lists.pop_back();
  s = parse(encode_chunk(c), v);
  EXPECT_EQ(s.code, ErrorCode::bad_section_size);
  EXPECT_NE(s.message.find("26 elements for 27 probes"), std::string::npos) << s.message;

  // One of the three missing: the reader names it.
  s = parse(encode_without(sample_chunk_with_light_factors(), kSectionLocalLights), v);
  EXPECT_EQ(s.code, ErrorCode::missing_section);
  EXPECT_NE(s.message.find("LOCAL_LIGHTS"), std::string::npos) << s.message;
}

// A bake farm's merge reads chunk jobs' parts back into ChunkData and writes them again:
// the bytes must come back exactly, every section included.
TEST(ChunkFormat, ChunkDataFromAViewEncodesToTheSameBytes) {
  ChunkData lit = sample_chunk();
  lit.channel_mask = kChannelSky | kChannelIrradianceMap | kChannelDominantLight;
  for (std::size_t i = 0; i < lit.probes.size(); ++i) {
    ProbeSh sh{};
    for (int k = 0; k < 27; ++k) sh.coeff[k] = float(i) * 0.25f - float(k);
    lit.sh.push_back(sh);
    ProbeIrradiance map{};
    for (int t = 0; t < 768; ++t) map.rgb_half[t] = std::uint16_t(i * 768 + std::size_t(t));
    lit.irradiance.push_back(map);
    lit.dominant_light.push_back({{0, 1, 0}, {float(i), 2, 3}});
    ProbeBounceScale scale{};
    for (int t = 0; t < 256; ++t) scale.code[t] = std::uint8_t(i * 7 + std::size_t(t));
    lit.bounce_scale.push_back(scale);
    ProbeShBand4 band4{};
    for (int k = 0; k < 9; ++k) band4.luminance_coeff[k] = float(i) - 0.125f * float(k);
    lit.sh_band4.push_back(band4);
    ProbeSunLight sun{};
    for (int t = 0; t < 256; ++t) sun.code[t] = std::uint8_t(i * 5 + std::size_t(t) * 3);
    lit.sun_light.push_back(sun);
  }
  for (const ChunkData& in : {sample_chunk(), lit, probeforge::testing::sample_chunk_with_tessellation(),
                              probeforge::testing::sample_chunk_with_light_factors()}) {
    const std::vector<std::byte> file = encode_chunk(in);
    ChunkView v;
    ASSERT_TRUE(parse(file, v)) << parse(file, v).message;
    EXPECT_EQ(encode_chunk(chunk_data_from_view(v)), file);
  }
}

TEST(ChunkFormat, ChecksumsCanBeSkippedAtLoad) {
  std::vector<std::byte> file = encode_chunk(sample_chunk());
  std::uint64_t probes_offset;
  std::memcpy(&probes_offset, file.data() + table_field(4, 8), 8);
  file[probes_offset] ^= std::byte(0x01);  // a float bit inside a probe offset
  ChunkView v;
  EXPECT_EQ(read_chunk(file, {true}, v).code, ErrorCode::checksum_mismatch);
  EXPECT_TRUE(read_chunk(file, {false}, v).ok());
}

// An optional per-probe section (PROBE_BOUNCE_SCALE, PROBE_SH_BAND4, PROBE_SUN_LIGHT): one
// element per probe read back as written, absent when not written, and a chunk with another
// count refused at load, naming the section.
template <typename T>
void expect_one_element_per_probe(std::vector<T> ChunkData::*written, std::span<const T> ChunkView::*read,
                                  ChunkSectionId id, const char* name, void (*mark)(T&), bool (*marked)(const T&)) {
  ChunkData c = sample_chunk();
  ASSERT_GE(c.probes.size(), 2u);
  (c.*written).resize(c.probes.size());
  mark((c.*written)[1]);
  ChunkView v;
  std::vector<std::byte> file = encode_chunk(c);
  ASSERT_TRUE(parse(file, v));
  ASSERT_EQ((v.*read).size(), c.probes.size());
  EXPECT_TRUE(marked((v.*read)[1]));
  EXPECT_FALSE(marked((v.*read)[0]));
  EXPECT_STREQ(chunk_section_name(id), name);
  (c.*written).pop_back();
  file = encode_chunk(c);
  const Status s = parse(file, v);
  EXPECT_EQ(s.code, ErrorCode::bad_section_size);
  EXPECT_NE(s.message.find(name), std::string::npos) << s.message;
  EXPECT_TRUE(parse(encode_chunk(sample_chunk()), v));
  EXPECT_TRUE((v.*read).empty());
}

TEST(ChunkFormat, BounceScaleHasOneElementPerProbe) {
  expect_one_element_per_probe<ProbeBounceScale>(
      &ChunkData::bounce_scale, &ChunkView::bounce_scale, kSectionProbeBounceScale, "PROBE_BOUNCE_SCALE",
      [](ProbeBounceScale& e) { e.code[17] = 123; }, [](const ProbeBounceScale& e) { return e.code[17] == 123; });
}

TEST(ChunkFormat, ShBand4HasOneElementPerProbe) {
  expect_one_element_per_probe<ProbeShBand4>(
      &ChunkData::sh_band4, &ChunkView::sh_band4, kSectionProbeShBand4, "PROBE_SH_BAND4",
      [](ProbeShBand4& e) { e.luminance_coeff[7] = -2.5f; },
      [](const ProbeShBand4& e) { return e.luminance_coeff[7] == -2.5f; });
}

TEST(ChunkFormat, SunLightHasOneElementPerProbe) {
  expect_one_element_per_probe<ProbeSunLight>(
      &ChunkData::sun_light, &ChunkView::sun_light, kSectionProbeSunLight, "PROBE_SUN_LIGHT",
      [](ProbeSunLight& e) { e.code[200] = 77; }, [](const ProbeSunLight& e) { return e.code[200] == 77; });
}

// Sun light codes: c stands for (c / 255)^2, so 0 and 1 are exact, every code maps back to
// itself, and the nearest code to any fraction is within half a step of the square root.
TEST(ChunkFormat, SunLightCodesAreSquareRootSteps) {
  EXPECT_EQ(sun_light_fraction(0), 0.0f);
  EXPECT_EQ(sun_light_fraction(255), 1.0f);
  for (int c = 0; c < 256; ++c) {
    const std::uint8_t code = std::uint8_t(c);
    EXPECT_EQ(sun_light_code(sun_light_fraction(code)), code);
    if (c > 0) EXPECT_GT(sun_light_fraction(code), sun_light_fraction(std::uint8_t(c - 1)));
  }
  for (double f = 1e-5; f <= 1; f *= 1.031) {
    const double back = sun_light_fraction(sun_light_code(f));
    EXPECT_LE(std::fabs(std::sqrt(back) - std::sqrt(f)), 0.5 / 255 + 1e-7) << f;
  }
  EXPECT_EQ(sun_light_code(2.0), 255);
  EXPECT_EQ(sun_light_code(-1.0), 0);
  EXPECT_EQ(sun_light_code(std::nan("")), 0);
}

// The factor codes: 80 is exactly 1 (a texel the bake left alone relights bit for bit as
// without the section), every code maps back to itself, factors rise with the code in
// steps of 1/20 stop, and the nearest code to any factor in range is within half a step.
TEST(ChunkFormat, BounceScaleCodesAreTwentiethsOfAStop) {
  EXPECT_EQ(bounce_scale_factor(kBounceScaleOne), 1.0f);
  EXPECT_EQ(bounce_scale_code(1.0), kBounceScaleOne);
  for (int c = 0; c < 256; ++c) {
    const std::uint8_t code = std::uint8_t(c);
    EXPECT_EQ(bounce_scale_code(bounce_scale_factor(code)), code);
    if (c > 0) EXPECT_NEAR(bounce_scale_factor(code) / bounce_scale_factor(std::uint8_t(c - 1)), std::exp2(0.05), 1e-5);
  }
  EXPECT_NEAR(bounce_scale_factor(0), 1.0 / 16, 1e-7);
  for (double f = 1.0 / 16; f <= 430; f *= 1.0137) {
    const double back = bounce_scale_factor(bounce_scale_code(f));
    EXPECT_LE(std::fabs(std::log2(back / f)), 0.025 + 1e-6) << f;
  }
  EXPECT_EQ(bounce_scale_code(1e9), 255);
  EXPECT_EQ(bounce_scale_code(1e-9), 0);
  EXPECT_EQ(bounce_scale_code(0.0), kBounceScaleOne);
  EXPECT_EQ(bounce_scale_code(std::nan("")), kBounceScaleOne);
}
