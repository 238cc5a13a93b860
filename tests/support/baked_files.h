// Where a bake put a chunk: the bake names chunk files by content (formats/manifest.h,
// chunk_file_name), so tests look the name up in the manifest.
#pragma once

#include <array>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "probeforge/formats/file_io.h"
#include "probeforge/formats/manifest.h"

namespace probeforge::testing {

inline std::filesystem::path chunk_file(const std::filesystem::path& folder, const std::array<std::int32_t, 3>& coord) {
  std::vector<std::byte> bytes;
  formats::Manifest m;
  if (!formats::read_file(folder / formats::kManifestFileName, bytes) || !formats::read_manifest(bytes, m)) return {};
  for (const formats::ManifestEntry& e : m.chunks)
    if (e.coord[0] == coord[0] && e.coord[1] == coord[1] && e.coord[2] == coord[2]) return folder / e.file_name;
  return {};
}

// A file name with the bake's content hash taken out: "chunk_0_0_0-1a2b3c4d.pfc" ->
// "chunk_0_0_0.pfc"; other names as they are.
inline std::string without_content_hash(const std::string& name) {
  const std::size_t dash = name.rfind('-');
  if (name.rfind("chunk_", 0) != 0 || dash == std::string::npos || name.size() != dash + 13) return name;
  return name.substr(0, dash) + ".pfc";
}

}  // namespace probeforge::testing
