#include "probeforge/runtime/baked_folder.h"

#include <gtest/gtest.h>

#include "../formats/format_test_util.h"
#include "../support/temp_dir.h"
#include "probeforge/formats/crc32.h"
#include "probeforge/formats/file_io.h"

using namespace probeforge;
using probeforge::testing::TempDir;

namespace {

// A folder with chunks (0,0,0) and (1,0,0), each the sample chunk at its coordinate.
void write_two_chunks(const std::filesystem::path& dir) {
  formats::Manifest m;
  m.lattice_depth = 1;
  for (int x = 0; x < 2; ++x) {
    const std::int32_t coord[3] = {x, 0, 0};
    const std::vector<std::byte> bytes = formats::encode_chunk(probeforge::testing::sample_chunk(coord));
    formats::ManifestEntry e;
    std::copy(coord, coord + 3, e.coord);
    e.file_size = bytes.size();
    e.file_crc32 = formats::crc32(bytes);
    e.file_name = formats::canonical_chunk_file_name(coord);
    ASSERT_TRUE(formats::write_file_atomic(dir / e.file_name, bytes));
    m.chunks.push_back(e);
  }
  ASSERT_TRUE(formats::write_file_atomic(dir / formats::kManifestFileName, formats::encode_manifest(m)));
}

}  // namespace

TEST(BakedFolder, OpensAndLoadsChunksInPlace) {
  TempDir dir;
  write_two_chunks(dir.path());
  runtime::BakedFolder folder;
  ASSERT_TRUE(runtime::open_baked_folder(dir.path(), folder));
  EXPECT_EQ(folder.manifest.chunks.size(), 2u);
  const std::int32_t c1[3] = {1, 0, 0};
  runtime::LoadedChunk chunk;
  ASSERT_TRUE(runtime::load_chunk(folder, c1, {}, chunk));
  EXPECT_EQ(chunk.view.info.coord[0], 1);
  EXPECT_EQ(chunk.view.probes.size(), 27u);
  const auto* data = reinterpret_cast<const std::byte*>(chunk.view.probes.data());
  EXPECT_TRUE(data >= chunk.bytes.data() && data < chunk.bytes.data() + chunk.bytes.size());
  runtime::LoadedChunk moved = std::move(chunk);  // the view survives a move
  EXPECT_EQ(moved.view.probes[26].lattice[0], 4);
}

TEST(BakedFolder, AbsentOrCorruptChunksAreErrorsAndOthersStillLoad) {
  TempDir dir;
  write_two_chunks(dir.path());
  runtime::BakedFolder folder;
  ASSERT_TRUE(runtime::open_baked_folder(dir.path(), folder));
  const std::int32_t absent[3] = {5, 0, 0}, c0[3] = {0, 0, 0}, c1[3] = {1, 0, 0};
  runtime::LoadedChunk chunk;
  EXPECT_FALSE(runtime::load_chunk(folder, absent, {}, chunk).ok());
  // Corrupt chunk 0 on disk after the manifest was written.
  std::vector<std::byte> bytes = probeforge::testing::read_bytes(dir / "chunk_0_0_0.pfc");
  bytes[bytes.size() / 2] ^= std::byte{0x40};
  ASSERT_TRUE(formats::write_file_atomic(dir / "chunk_0_0_0.pfc", bytes));
  const formats::Status s = runtime::load_chunk(folder, c0, {}, chunk);
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message.find("chunk_0_0_0.pfc"), std::string::npos) << s.message;
  EXPECT_TRUE(runtime::load_chunk(folder, c1, {}, chunk).ok());
  std::filesystem::remove(dir / "chunk_1_0_0.pfc");
  EXPECT_EQ(runtime::load_chunk(folder, c1, {}, chunk).code, formats::ErrorCode::io_error);
}

TEST(BakedFolder, MissingManifest) {
  TempDir dir;
  runtime::BakedFolder folder;
  const formats::Status s = runtime::open_baked_folder(dir.path(), folder);
  EXPECT_EQ(s.code, formats::ErrorCode::io_error);
  EXPECT_NE(s.message.find("manifest.pfm"), std::string::npos);
}
