#include "probeforge/formats/crc32.h"

#include <gtest/gtest.h>

#include <string>

using probeforge::formats::crc32;

namespace {
std::span<const std::byte> bytes_of(const std::string& s) {
  return {reinterpret_cast<const std::byte*>(s.data()), s.size()};
}

// Bit-at-a-time reference, to check the sliced tables against.
std::uint32_t crc32_reference(std::span<const std::byte> b) {
  std::uint32_t c = 0xFFFFFFFFu;
  for (std::byte x : b) {
    c ^= std::uint32_t(x);
    for (int k = 0; k < 8; ++k) c = (c & 1) ? (0xEDB88320u ^ (c >> 1)) : (c >> 1);
  }
  return ~c;
}
}  // namespace

TEST(Crc32, CheckValue) { EXPECT_EQ(crc32(bytes_of("123456789")), 0xCBF43926u); }

TEST(Crc32, EmptyIsZero) { EXPECT_EQ(crc32({}), 0u); }

TEST(Crc32, MatchesBitwiseReferenceForEveryLengthUpTo100) {
  std::string s;
  for (int i = 0; i < 100; ++i) {
    EXPECT_EQ(crc32(bytes_of(s)), crc32_reference(bytes_of(s))) << "length " << i;
    s.push_back(char(i * 37 + 11));
  }
}

TEST(Crc32, RunningEqualsWhole) {
  const std::string a = "probe octree ", b = "chunk streaming with sections";
  EXPECT_EQ(crc32(bytes_of(b), crc32(bytes_of(a))), crc32(bytes_of(a + b)));
}
