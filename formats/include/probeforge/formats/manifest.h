// The manifest of a baked folder: which chunks exist, by integer chunk coordinate, and the
// size and CRC-32 of each chunk file, so a loader or validator can tell a stale or missing
// chunk from a good one. FORMAT.md, "Manifest file", is the spec.
//
// A chunk's file name is stored, but it must be a plain name inside the manifest's folder
// (no separators, no leading dot, [A-Za-z0-9_.-] only, ending in ".pfc"): a manifest entry
// that would resolve outside its folder is rejected when read.
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "probeforge/formats/container.h"

namespace probeforge::formats {

inline constexpr const char* kManifestFileName = "manifest.pfm";
inline constexpr std::uint32_t kMaxManifestChunks = 1u << 24;

enum ManifestSectionId : std::uint32_t {
  kSectionManifestInfo = 16,
  kSectionManifestChunks = 17,
  kSectionManifestNames = 18,
};

const char* manifest_section_name(std::uint32_t id);

struct ManifestEntry {
  std::int32_t coord[3] = {0, 0, 0};
  std::uint32_t channel_mask = 0;
  std::uint64_t file_size = 0;
  std::uint32_t file_crc32 = 0;  // CRC-32 of the whole chunk file
  std::string file_name;
};

struct Manifest {
  std::uint32_t lattice_depth = 0;
  std::uint32_t channel_mask = 0;  // union of the chunks' masks
  std::vector<ManifestEntry> chunks;  // sorted by (z, y, x) when written by the bake
};

// "chunk_<x>_<y>_<z>.pfc", e.g. "chunk_-1_0_156.pfc": how messages name a chunk.
std::string canonical_chunk_file_name(const std::int32_t coord[3]);

// The name the bake writes a chunk under: "chunk_<x>_<y>_<z>-<crc32 of the file, 8 lower-
// case hex digits>.pfc". Naming files by content means a new bake never overwrites a file
// the previous manifest names, so a bake killed at any moment leaves the previous bake
// readable (the manifest is written last and is the commit).
std::string chunk_file_name(const std::int32_t coord[3], std::uint32_t file_crc32);

// True for a plain file name inside the folder (see the header comment).
bool is_safe_chunk_file_name(std::string_view name);

// Checks the container and every entry: names safe and unique, coordinates unique.
Status read_manifest(std::span<const std::byte> file, Manifest& out);

// The caller's manifest must satisfy what read_manifest checks; encode does not re-check.
std::vector<std::byte> encode_manifest(const Manifest& manifest);

}  // namespace probeforge::formats
