#include "probeforge/formats/file_io.h"

#include <gtest/gtest.h>

#include "../support/temp_dir.h"

using namespace probeforge::formats;
using probeforge::testing::files_in;
using probeforge::testing::TempDir;

TEST(FileIo, AtomicWriteReplacesAndLeavesNoTemporaryFile) {
  TempDir dir;
  const std::vector<std::byte> a(100, std::byte{1}), b(7, std::byte{2});
  ASSERT_TRUE(write_file_atomic(dir / "x.pfc", a));
  ASSERT_TRUE(write_file_atomic(dir / "x.pfc", b));
  std::vector<std::byte> back;
  ASSERT_TRUE(read_file(dir / "x.pfc", back));
  EXPECT_EQ(back, b);
  EXPECT_EQ(files_in(dir.path()), std::vector<std::string>{"x.pfc"});
}

TEST(FileIo, WriteIntoMissingFolderFailsCleanly) {
  TempDir dir;
  const std::vector<std::byte> a(10, std::byte{1});
  const Status s = write_file_atomic(dir / "no" / "such" / "x.pfc", a);
  EXPECT_EQ(s.code, ErrorCode::io_error);
  EXPECT_NE(s.message.find("no/such"), std::string::npos) << s.message;
  EXPECT_TRUE(files_in(dir.path()).empty());
}

TEST(FileIo, ReadErrorsNameTheFile) {
  TempDir dir;
  std::vector<std::byte> out;
  const Status missing = read_file(dir / "missing.pfc", out);
  EXPECT_EQ(missing.code, ErrorCode::io_error);
  EXPECT_NE(missing.message.find("missing.pfc"), std::string::npos);
  EXPECT_EQ(read_file(dir.path(), out).code, ErrorCode::io_error);  // a folder is not a file
}

TEST(FileIo, ReadBufferIsAlignedForInPlaceUse) {
  TempDir dir;
  const std::vector<std::byte> a(33, std::byte{3});
  ASSERT_TRUE(write_file_atomic(dir / "a", a));
  std::vector<std::byte> out;
  ASSERT_TRUE(read_file(dir / "a", out));
  EXPECT_EQ(reinterpret_cast<std::uintptr_t>(out.data()) % 16, 0u);
}
