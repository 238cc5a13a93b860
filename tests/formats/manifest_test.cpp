#include "probeforge/formats/manifest.h"

#include <gtest/gtest.h>

#include "format_test_util.h"

using namespace probeforge::formats;

namespace {

Manifest sample_manifest() {
  Manifest m;
  m.lattice_depth = 6;
  m.channel_mask = kChannelSky | kChannelWater;
  for (int i = 0; i < 3; ++i) {
    ManifestEntry e;
    e.coord[0] = i - 1;
    e.coord[1] = 0;
    e.coord[2] = 156;
    e.channel_mask = kChannelSky;
    e.file_size = 1000 + std::uint64_t(i);
    e.file_crc32 = 0xABCD0000u + std::uint32_t(i);
    e.file_name = canonical_chunk_file_name(e.coord);
    m.chunks.push_back(e);
  }
  return m;
}

}  // namespace

TEST(Manifest, RoundTrip) {
  const Manifest in = sample_manifest();
  Manifest out;
  ASSERT_TRUE(read_manifest(encode_manifest(in), out));
  EXPECT_EQ(out.lattice_depth, 6u);
  EXPECT_EQ(out.channel_mask, in.channel_mask);
  ASSERT_EQ(out.chunks.size(), 3u);
  for (std::size_t i = 0; i < 3; ++i) {
    EXPECT_EQ(out.chunks[i].file_name, in.chunks[i].file_name);
    EXPECT_EQ(out.chunks[i].coord[0], in.chunks[i].coord[0]);
    EXPECT_EQ(out.chunks[i].file_size, in.chunks[i].file_size);
    EXPECT_EQ(out.chunks[i].file_crc32, in.chunks[i].file_crc32);
  }
}

TEST(Manifest, CanonicalNames) {
  const std::int32_t c[3] = {-1, 0, 156};
  EXPECT_EQ(canonical_chunk_file_name(c), "chunk_-1_0_156.pfc");
  EXPECT_TRUE(is_safe_chunk_file_name(canonical_chunk_file_name(c)));
}

TEST(Manifest, EntriesThatWouldLeaveTheFolderAreRejected) {
  for (const char* name : {"../chunk_0_0_0.pfc", "/etc/chunk.pfc", "sub/chunk.pfc", "..pfc", ".hidden.pfc",
                           "chunk.txt", "chunk_0_0_0.pfc/", "a\\b.pfc", "", "c:chunk.pfc", "..\\x.pfc"}) {
    Manifest m = sample_manifest();
    m.chunks[1].file_name = name;
    Manifest out;
    const Status s = read_manifest(encode_manifest(m), out);
    EXPECT_EQ(s.code, ErrorCode::bad_name) << "accepted \"" << name << "\"";
    EXPECT_NE(s.message.find("entry 1"), std::string::npos) << s.message;
  }
}

TEST(Manifest, DuplicateCoordinatesAndNamesAreRejected) {
  Manifest m = sample_manifest();
  m.chunks[2].coord[0] = m.chunks[0].coord[0];
  Manifest out;
  EXPECT_EQ(read_manifest(encode_manifest(m), out).code, ErrorCode::bad_value);
  m = sample_manifest();
  m.chunks[2].file_name = m.chunks[0].file_name;
  EXPECT_EQ(read_manifest(encode_manifest(m), out).code, ErrorCode::bad_name);
}

TEST(Manifest, EveryTruncationAndBitFlipIsAnError) {
  const std::vector<std::byte> file = encode_manifest(sample_manifest());
  Manifest out;
  for (std::size_t n = 0; n < file.size(); ++n)
    EXPECT_FALSE(read_manifest(std::vector<std::byte>(file.begin(), file.begin() + std::ptrdiff_t(n)), out).ok()) << n;
  for (std::size_t byte = 0; byte < file.size(); ++byte)
    for (int bit = 0; bit < 8; ++bit) {
      std::vector<std::byte> bad = file;
      bad[byte] ^= std::byte(1u << bit);
      EXPECT_FALSE(read_manifest(bad, out).ok()) << "byte " << byte << " bit " << bit;
    }
}

TEST(Manifest, ChunkFileIsNotAManifest) {
  Manifest out;
  const Status s = read_manifest(encode_chunk(probeforge::testing::sample_chunk()), out);
  EXPECT_EQ(s.code, ErrorCode::bad_magic);
}
