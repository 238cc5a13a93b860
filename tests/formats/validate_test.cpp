#include "probeforge/formats/validate.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "../support/temp_dir.h"
#include "format_test_util.h"
#include "probeforge/formats/crc32.h"
#include "probeforge/formats/file_io.h"
#include "probeforge/formats/manifest.h"

using namespace probeforge::formats;
using probeforge::testing::sample_chunk;
using probeforge::testing::TempDir;

namespace {

ValidationReport validate(const ChunkData& c) {
  const std::vector<std::byte> file = encode_chunk(c);
  ChunkView v;
  EXPECT_TRUE(read_chunk(file, {true}, v).ok());
  ValidationReport r;
  validate_chunk(v, "test.pfc", r);
  return r;
}

bool mentions(const ValidationReport& r, const std::string& section, const std::string& text) {
  for (const Problem& p : r.problems)
    if (p.section == section && (p.message + " " + p.element).find(text) != std::string::npos) return true;
  return false;
}

// Writes a baked folder of `chunks` with a matching manifest.
void write_folder(const std::filesystem::path& dir, const std::vector<ChunkData>& chunks) {
  Manifest m;
  m.lattice_depth = chunks.empty() ? 0 : chunks[0].info.lattice_depth;
  for (const ChunkData& c : chunks) {
    const std::vector<std::byte> bytes = encode_chunk(c);
    ManifestEntry e;
    std::copy(c.info.coord, c.info.coord + 3, e.coord);
    e.file_size = bytes.size();
    e.file_crc32 = crc32(bytes);
    e.file_name = canonical_chunk_file_name(c.info.coord);
    ASSERT_TRUE(write_file_atomic(dir / e.file_name, bytes));
    m.chunks.push_back(e);
  }
  ASSERT_TRUE(write_file_atomic(dir / kManifestFileName, encode_manifest(m)));
}

}  // namespace

TEST(Validate, SampleChunkIsClean) {
  const ValidationReport r = validate(sample_chunk());
  EXPECT_TRUE(r.ok()) << r.problems.front().message;
  EXPECT_EQ(r.probes_checked, 27u);
  EXPECT_EQ(r.cells_checked, 8u);
}

TEST(Validate, TessellationValuesAreChecked) {
  using probeforge::testing::sample_chunk_with_tessellation;
  EXPECT_TRUE(validate(sample_chunk_with_tessellation()).ok());
  ChunkData c = sample_chunk_with_tessellation();
  c.tess_vertices[3].uv[1] = std::numeric_limits<float>::quiet_NaN();
  EXPECT_TRUE(mentions(validate(c), "TESS_VERTICES", "vertex 3"));
  c = sample_chunk_with_tessellation();
  c.tess_vertices[2].position_m[0] += 1e-5f;  // off the 1/4096 m grid
  EXPECT_TRUE(mentions(validate(c), "TESS_VERTICES", "1/4096 m grid"));
  c = sample_chunk_with_tessellation();
  c.tess_vertices[4].normal[1] = 0.9f;
  EXPECT_TRUE(mentions(validate(c), "TESS_VERTICES", "unit length"));
  c = sample_chunk_with_tessellation();
  c.tess_vertices[5].displacement_weight = 1.5f;
  EXPECT_TRUE(mentions(validate(c), "TESS_VERTICES", "outside [0, 1]"));
  c = sample_chunk_with_tessellation();
  c.tess_materials[1].max_displacement_m = 1.25f;  // past the SubD vertex's +/- 1 m
  EXPECT_TRUE(mentions(validate(c), "TESS_MATERIALS", "material 1"));
  c = sample_chunk_with_tessellation();
  c.tess_materials[0].wavelength_m = 0;
  EXPECT_TRUE(mentions(validate(c), "TESS_MATERIALS", "wavelength"));
  c = sample_chunk_with_tessellation();
  c.tess_materials[0].scale_m = std::numeric_limits<float>::infinity();
  EXPECT_TRUE(mentions(validate(c), "TESS_MATERIALS", "NaN or Inf"));
  c = sample_chunk_with_tessellation();
  c.tess_triangles[6].waste_factor = 0.5f;  // no triangle wastes less than an equilateral one
  EXPECT_TRUE(mentions(validate(c), "TESS_TRIANGLES", "triangle 6"));
  c = sample_chunk_with_tessellation();
  c.channel_mask &= ~kChannelDisplacement;
  EXPECT_TRUE(mentions(validate(c), "header", "without the displacement channel bit"));
  c = sample_chunk();
  c.channel_mask |= kChannelDisplacement;
  EXPECT_TRUE(mentions(validate(c), "header", "without TESS_ sections"));
}

TEST(Validate, LightFactorValuesAreChecked) {
  using probeforge::testing::sample_chunk_with_light_factors;
  EXPECT_TRUE(validate(sample_chunk_with_light_factors()).ok());
  ChunkData c = sample_chunk_with_light_factors();
  c.probe_light_factors[2].scale = std::numeric_limits<float>::quiet_NaN();
  EXPECT_TRUE(mentions(validate(c), "PROBE_LIGHT_FACTORS", "scale"));
  c = sample_chunk_with_light_factors();
  c.probe_light_factors[2].scale = 0;
  EXPECT_TRUE(mentions(validate(c), "PROBE_LIGHT_FACTORS", "scale"));
  c = sample_chunk_with_light_factors();
  std::fill(std::begin(c.probe_light_factors[3].code), std::end(c.probe_light_factors[3].code), std::uint8_t(0));
  EXPECT_TRUE(mentions(validate(c), "PROBE_LIGHT_FACTORS", "every texel's factor is zero"));
  c = sample_chunk_with_light_factors();
  c.probe_light_factors[0].code[255] = 7;  // texel 255's rays all escaped (sky_visibility 255)
  EXPECT_TRUE(mentions(validate(c), "PROBE_LIGHT_FACTORS", "probe 0 light 0"));
  c = sample_chunk_with_light_factors();
  c.local_lights[1].direction[2] = std::numeric_limits<float>::infinity();
  EXPECT_TRUE(mentions(validate(c), "LOCAL_LIGHTS", "light 1"));
  c = sample_chunk_with_light_factors();
  c.local_lights[0].spot = 2;
  EXPECT_TRUE(mentions(validate(c), "LOCAL_LIGHTS", "spot"));
  c = sample_chunk_with_light_factors();
  c.channel_mask &= ~kChannelLocalLights;
  EXPECT_TRUE(mentions(validate(c), "LOCAL_LIGHTS", "channel bit local_lights"));
}

TEST(Validate, NaNAndInfAreReported) {
  ChunkData c = sample_chunk();
  c.probes[4].offset_m[1] = std::numeric_limits<float>::quiet_NaN();
  c.probes[7].offset_m[0] = std::numeric_limits<float>::infinity();
  const ValidationReport r = validate(c);
  EXPECT_TRUE(mentions(r, "PROBES", "probe 4"));
  EXPECT_TRUE(mentions(r, "PROBES", "probe 7"));
  c = sample_chunk();
  c.info.bounds_max_m[2] = std::numeric_limits<float>::quiet_NaN();
  EXPECT_TRUE(mentions(validate(c), "CHUNK_INFO", "not finite"));
  c = sample_chunk();
  c.sh_band4.resize(c.probes.size());
  EXPECT_FALSE(mentions(validate(c), "PROBE_SH_BAND4", "NaN or Inf"));
  c.sh_band4[3].luminance_coeff[8] = -std::numeric_limits<float>::infinity();
  EXPECT_TRUE(mentions(validate(c), "PROBE_SH_BAND4", "probe 3"));
}

TEST(Validate, CornerProbeMustSitOnItsCorner) {
  ChunkData c = sample_chunk();
  std::swap(c.cell_probes[0].probe[0], c.cell_probes[0].probe[7]);
  EXPECT_TRUE(mentions(validate(c), "CELL_PROBES", "cell 0"));
}

TEST(Validate, CellWithoutProbesIsReported) {
  ChunkData c = sample_chunk();
  for (std::uint32_t& p : c.cell_probes[6].probe) p = kInvalidIndex;
  EXPECT_TRUE(mentions(validate(c), "CELL_PROBES", "no valid corner probe"));
}

TEST(Validate, LutEntryMustPointAtAContainingCell) {
  ChunkData c = sample_chunk();
  std::swap(c.cell_lut[0], c.cell_lut[7]);
  const ValidationReport r = validate(c);
  EXPECT_TRUE(mentions(r, "CELL_LUT", "entry 0"));
  EXPECT_TRUE(mentions(r, "CELL_LUT", "entry 7"));
}

TEST(Validate, BadDepthsAndBordersAreReported) {
  ChunkData c = sample_chunk();
  c.depths[3].depth_half[0] ^= 1;  // a border texel no longer repeats its wrapped twin
  c.depths[5].depth_half[100] = 0x7E00;  // NaN
  c.gbuffers[6].texel[9].depth_half = 0xBC00;  // -1
  const ValidationReport r = validate(c);
  EXPECT_TRUE(mentions(r, "PROBE_DEPTH", "probe 3"));
  EXPECT_TRUE(mentions(r, "PROBE_DEPTH", "NaN"));
  EXPECT_TRUE(mentions(r, "PROBE_GBUFFER", "probe 6"));
}

TEST(Validate, ProbeLatticeOutsideTheChunkIsReported) {
  ChunkData c = sample_chunk();
  c.probes[26].lattice[0] = 100;
  EXPECT_TRUE(mentions(validate(c), "PROBES", "outside the chunk"));
}

TEST(Validate, ProblemsAreCappedPerSection) {
  ChunkData c = sample_chunk();
  for (Probe& p : c.probes) p.offset_m[0] = std::numeric_limits<float>::quiet_NaN();
  const ValidationReport r = validate(c);
  EXPECT_EQ(r.problems.size(), 21u);  // 20 listed and one "7 more problems"
  EXPECT_TRUE(mentions(r, "PROBES", "7 more problems"));
}

// A file the reader refuses is one problem whose section and element say where it stopped.
TEST(Validate, ReaderFailuresNameTheirSectionAndElement) {
  TempDir dir;
  ChunkData c = sample_chunk();
  c.cell_probes[3].probe[5] = 27;  // one past the last probe
  ASSERT_TRUE(write_file_atomic(dir / "bad.pfc", encode_chunk(c)));
  ValidationReport r;
  validate_chunk_file(dir / "bad.pfc", r);
  ASSERT_EQ(r.problems.size(), 1u);
  EXPECT_EQ(r.problems[0].section, "CELL_PROBES");
  EXPECT_EQ(r.problems[0].element, "cell 3");
  EXPECT_EQ(r.problems[0].code, ErrorCode::bad_value);

  std::vector<std::byte> file = encode_chunk(sample_chunk());
  file[64 + 8] = std::byte{0xFF};  // section 0's offset, no longer aligned: a table problem
  probeforge::testing::reseal(file);
  ASSERT_TRUE(write_file_atomic(dir / "table.pfc", file));
  r = {};
  validate_chunk_file(dir / "table.pfc", r);
  ASSERT_EQ(r.problems.size(), 1u);
  std::uint32_t id;
  std::memcpy(&id, file.data() + 64, 4);
  EXPECT_EQ(r.problems[0].section, chunk_section_name(id)) << r.problems[0].message;
  EXPECT_EQ(r.problems[0].element, "");
}

TEST(ValidateFolder, CleanFolder) {
  TempDir dir;
  const std::int32_t a[3] = {0, 0, 0}, b[3] = {1, 0, 0};
  write_folder(dir.path(), {sample_chunk(a), sample_chunk(b)});
  ValidationReport r;
  validate_folder(dir.path(), r);
  EXPECT_TRUE(r.ok()) << r.problems.front().message;
  EXPECT_EQ(r.chunks_checked, 2u);
}

TEST(ValidateFolder, MissingStaleAndOrphanChunks) {
  TempDir dir;
  const std::int32_t a[3] = {0, 0, 0}, b[3] = {1, 0, 0}, c[3] = {2, 0, 0};
  write_folder(dir.path(), {sample_chunk(a), sample_chunk(b)});
  std::filesystem::remove(dir / "chunk_0_0_0.pfc");
  ChunkData changed = sample_chunk(b);
  changed.probes[0].offset_m[0] = 0.5f;  // same size, other bytes
  ASSERT_TRUE(write_file_atomic(dir / "chunk_1_0_0.pfc", encode_chunk(changed)));
  ASSERT_TRUE(write_file_atomic(dir / "chunk_2_0_0.pfc", encode_chunk(sample_chunk(c))));
  ValidationReport r;
  validate_folder(dir.path(), r);
  ASSERT_EQ(r.problems.size(), 2u);
  EXPECT_NE(r.problems[0].element.find("chunk_0_0_0.pfc"), std::string::npos);
  EXPECT_NE(r.problems[1].message.find("stale"), std::string::npos);
  ASSERT_EQ(r.warnings.size(), 1u);
  EXPECT_NE(r.warnings[0].file.find("chunk_2_0_0.pfc"), std::string::npos);
}

TEST(ValidateFolder, MissingManifest) {
  TempDir dir;
  ValidationReport r;
  validate_folder(dir.path(), r);
  ASSERT_EQ(r.problems.size(), 1u);
  EXPECT_EQ(r.problems[0].code, ErrorCode::io_error);
}

TEST(ValidateFolder, BorderProbesMustAgreeBetweenChunks) {
  TempDir dir;
  const std::int32_t a[3] = {0, 0, 0}, b[3] = {1, 0, 0};
  ChunkData left = sample_chunk(a), right = sample_chunk(b);
  // Both sample chunks hold the probes on the plane x = 64 m (lattice x = 2): the left
  // chunk's x = 2 column and the right chunk's x = 0 column.
  write_folder(dir.path(), {left, right});
  ValidationReport r;
  validate_folder(dir.path(), r);
  EXPECT_TRUE(r.ok()) << r.problems.front().message;
  // Same lattice keys, different G-buffer: the right chunk's copy of a shared probe differs.
  right.gbuffers[0].texel[3].sky_visibility ^= 0x10;  // probe 0 of the right chunk: lattice (2, 0, 0)
  TempDir dir2;
  write_folder(dir2.path(), {left, right});
  ValidationReport r2;
  validate_folder(dir2.path(), r2);
  ASSERT_FALSE(r2.ok());
  EXPECT_NE(r2.problems[0].message.find("border probe at lattice (2, 0, 0) differs"), std::string::npos)
      << r2.problems[0].message;
}
