#include "probeforge/bake/chunk_grid.h"

#include <cmath>
#include <string>

#include "probeforge/bake/error.h"
#include "probeforge/bake/settings.h"

namespace probeforge::bake {
namespace {

constexpr double kChunkM = 64.0;
// Chunk coordinates must keep chunk * 64 m and the finest lattice inside int32.
constexpr double kMaxAbsCoordinateM = 64.0 * 32768.0;

}  // namespace

ChunkCoord chunk_of_point(const Vec3d& p) {
  return {std::int32_t(std::floor(p[0] / kChunkM)), std::int32_t(std::floor(p[1] / kChunkM)),
          std::int32_t(std::floor(p[2] / kChunkM))};
}

std::vector<ChunkCoord> chunks_overlapping(const Vec3d& lo, const Vec3d& hi) {
  std::int64_t first[3], last[3];
  std::uint64_t total = 1;
  for (int a = 0; a < 3; ++a) {
    if (!std::isfinite(lo[a]) || !std::isfinite(hi[a]) || hi[a] < lo[a])
      throw Error("bounds are not a finite box");
    if (std::fabs(lo[a]) > kMaxAbsCoordinateM || std::fabs(hi[a]) > kMaxAbsCoordinateM)
      throw Error("bounds reach more than 2,097 km from the origin, beyond the chunk grid");
    first[a] = std::int64_t(std::floor(lo[a] / kChunkM));
    last[a] = std::int64_t(std::ceil(hi[a] / kChunkM)) - 1;
    if (last[a] < first[a]) last[a] = first[a];
    total *= std::uint64_t(last[a] - first[a] + 1);
    if (total > kMaxChunks)
      throw Error("bounds span more than " + std::to_string(kMaxChunks) + " chunks of 64 m");
  }
  std::vector<ChunkCoord> out;
  out.reserve(std::size_t(total));
  for (std::int64_t z = first[2]; z <= last[2]; ++z)
    for (std::int64_t y = first[1]; y <= last[1]; ++y)
      for (std::int64_t x = first[0]; x <= last[0]; ++x)
        out.push_back({std::int32_t(x), std::int32_t(y), std::int32_t(z)});
  return out;
}

}  // namespace probeforge::bake
