#include "probeforge/bake/chunk_grid.h"

#include <gtest/gtest.h>

#include "probeforge/bake/error.h"

using namespace probeforge::bake;

TEST(ChunkGrid, ChunkOfPointFloorsOnEveryAxis) {
  EXPECT_EQ(chunk_of_point({0, 0, 0}), (ChunkCoord{0, 0, 0}));
  EXPECT_EQ(chunk_of_point({63.999, 64, -0.001}), (ChunkCoord{0, 1, -1}));
  EXPECT_EQ(chunk_of_point({-64, -64.0001, 9984}), (ChunkCoord{-1, -2, 156}));
}

TEST(ChunkGrid, BoxEndingOnABorderDoesNotReachTheNextChunk) {
  EXPECT_EQ(chunks_overlapping({0, 0, 0}, {64, 64, 64}).size(), 1u);
  EXPECT_EQ(chunks_overlapping({0, 0, 0}, {64.5, 64, 64}).size(), 2u);
  const auto flat = chunks_overlapping({64, 0, 0}, {64, 1, 1});  // a plane on the border
  ASSERT_EQ(flat.size(), 1u);
  EXPECT_EQ(flat[0], (ChunkCoord{1, 0, 0}));
}

TEST(ChunkGrid, SortedZThenYThenX) {
  const auto c = chunks_overlapping({-1, -1, -1}, {1, 1, 1});
  ASSERT_EQ(c.size(), 8u);
  EXPECT_EQ(c.front(), (ChunkCoord{-1, -1, -1}));
  EXPECT_EQ(c[1], (ChunkCoord{0, -1, -1}));
  EXPECT_EQ(c[2], (ChunkCoord{-1, 0, -1}));
  EXPECT_EQ(c.back(), (ChunkCoord{0, 0, 0}));
}

TEST(ChunkGrid, TenKilometresOutShiftsByWholeChunks) {
  const double shift = 156 * 64.0;
  const auto near = chunks_overlapping({1, 2, 3}, {70, 5, 6});
  const auto far = chunks_overlapping({1 + shift, 2, 3 + shift}, {70 + shift, 5, 6 + shift});
  ASSERT_EQ(near.size(), far.size());
  for (std::size_t i = 0; i < near.size(); ++i)
    EXPECT_EQ(far[i], (ChunkCoord{near[i][0] + 156, near[i][1], near[i][2] + 156}));
}

TEST(ChunkGrid, AbsurdBoundsFailEarly) {
  EXPECT_THROW(chunks_overlapping({0, 0, 0}, {1e6, 1e6, 1e6}), Error);  // 3.8e12 chunks
  EXPECT_THROW(chunks_overlapping({0, 0, 0}, {1e300, 1, 1}), Error);
  EXPECT_THROW(chunks_overlapping({0, 0, 0}, {std::nan(""), 1, 1}), Error);
}
