// The world's fixed chunk grid: chunk coordinate = floor(position / 64 m), on every axis.
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include "probeforge/bake/scene.h"

namespace probeforge::bake {

using ChunkCoord = std::array<std::int32_t, 3>;

ChunkCoord chunk_of_point(const Vec3d& p);

// Every chunk a box [lo, hi] overlaps with positive volume, sorted by (z, y, x). A box whose
// max lies exactly on a chunk border does not reach into the next chunk; a flat box (a
// single plane) still gets the chunk it lies in. Throws bake::Error when that is more than
// kMaxChunks chunks or the box is not finite.
std::vector<ChunkCoord> chunks_overlapping(const Vec3d& lo, const Vec3d& hi);

}  // namespace probeforge::bake
