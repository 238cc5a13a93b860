// Whole-file reads into a buffer fit for in-place use, and atomic writes.
#pragma once

#include <cstddef>
#include <filesystem>
#include <span>
#include <string_view>
#include <vector>

#include "probeforge/formats/status.h"

namespace probeforge::formats {

// Reads the whole file. The vector's storage is 16-byte aligned (operator new), as
// parse_container() needs. Files over 1 TiB are refused before any allocation.
Status read_file(const std::filesystem::path& path, std::vector<std::byte>& out);

// Writes `bytes` to `path` so that a reader (or a crash) sees the old file or the new one,
// never a mix: write to a temporary file in the same folder, fsync it, rename it over
// `path`, fsync the folder. On failure the temporary file is removed and `path` untouched.
Status write_file_atomic(const std::filesystem::path& path, std::span<const std::byte> bytes);

// The same for text (reports, CSV, SVG, glTF JSON).
Status write_text_atomic(const std::filesystem::path& path, std::string_view text);

// Where an atomic write of `path` stages its bytes: ".<name>.tmp.<pid>" beside it (a bake
// removes those of writers no longer running).
std::filesystem::path temporary_path_for(const std::filesystem::path& path);

}  // namespace probeforge::formats
