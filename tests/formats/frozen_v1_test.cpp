// Frozen version-1 files: the bytes a v1 writer produces for a fixed input. A change that
// alters them is a format change: bump the version (FORMAT.md, "Versioning") and freeze new
// files beside these, keeping the old ones readable or rejected with a clear message.
#include <gtest/gtest.h>

#include "../support/temp_dir.h"
#include "format_test_util.h"
#include "probeforge/formats/manifest.h"

using namespace probeforge::formats;

namespace {

const std::filesystem::path kData = PROBEFORGE_TEST_DATA_DIR;

Manifest frozen_manifest() {
  Manifest m;
  m.lattice_depth = 1;
  m.channel_mask = kChannelSky;
  ManifestEntry e;
  e.coord[0] = -2;
  e.coord[1] = 0;
  e.coord[2] = 156;
  e.channel_mask = kChannelSky;
  e.file_size = 4096;
  e.file_crc32 = 0x12345678u;
  e.file_name = canonical_chunk_file_name(e.coord);
  m.chunks.push_back(e);
  return m;
}

}  // namespace

TEST(FrozenV1, ChunkBytesAreUnchanged) {
  const std::int32_t coord[3] = {-2, 0, 156};
  ChunkData c = probeforge::testing::sample_chunk(coord);
  c.channel_mask = kChannelSky;
  const std::vector<std::byte> frozen = probeforge::testing::read_bytes(kData / "sample_chunk_v1.pfc");
  ASSERT_FALSE(frozen.empty());
  EXPECT_EQ(encode_chunk(c), frozen);
  ChunkView v;
  ASSERT_TRUE(read_chunk(frozen, {true}, v));
  EXPECT_EQ(v.probes.size(), 27u);
  EXPECT_EQ(v.info.coord[2], 156);
}

TEST(FrozenV1, ManifestBytesAreUnchanged) {
  const std::vector<std::byte> frozen = probeforge::testing::read_bytes(kData / "manifest_v1.pfm");
  ASSERT_FALSE(frozen.empty());
  EXPECT_EQ(encode_manifest(frozen_manifest()), frozen);
  Manifest m;
  ASSERT_TRUE(read_manifest(frozen, m));
  EXPECT_EQ(m.chunks.at(0).file_name, "chunk_-2_0_156.pfc");
}
