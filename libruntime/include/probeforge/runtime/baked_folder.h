// Opening a baked folder and loading its chunks: the start of streaming. A chunk is read
// whole into one buffer, checked once by formats::read_chunk(), and then used in place
// through its ChunkView: no per-probe allocation, no copies.
//
// Never throws. Loading a chunk that is absent or invalid returns a Status and leaves the
// caller's other chunks untouched.
#pragma once

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <vector>

#include "probeforge/formats/chunk.h"
#include "probeforge/formats/manifest.h"
#include "probeforge/formats/status.h"

namespace probeforge::runtime {

using formats::Status;

struct BakedFolder {
  std::filesystem::path path;
  formats::Manifest manifest;
};

// Reads and checks `folder`/manifest.pfm.
Status open_baked_folder(const std::filesystem::path& folder, BakedFolder& out);

// The manifest entry of a chunk coordinate, or nullptr if the bake has no such chunk.
const formats::ManifestEntry* find_chunk(const BakedFolder& folder, const std::int32_t coord[3]);

// One resident chunk. Movable, not copyable: `view` points into `bytes`.
struct LoadedChunk {
  std::vector<std::byte> bytes;
  formats::ChunkView view;

  LoadedChunk() = default;
  LoadedChunk(LoadedChunk&&) = default;
  LoadedChunk& operator=(LoadedChunk&&) = default;
  LoadedChunk(const LoadedChunk&) = delete;
  LoadedChunk& operator=(const LoadedChunk&) = delete;
};

struct LoadOptions {
  // Section CRCs cost one pass over the bytes; `probeforge validate` always checks them.
  bool verify_checksums = true;
};

// Loads the chunk at `coord`: its file must match the manifest's size (and CRC, when
// checksums are verified) and parse as a valid chunk for that coordinate.
Status load_chunk(const BakedFolder& folder, const std::int32_t coord[3], const LoadOptions& options,
                  LoadedChunk& out);

}  // namespace probeforge::runtime
