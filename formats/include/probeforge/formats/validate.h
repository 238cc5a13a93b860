// Deep validation of baked data: what `probeforge validate` and a studio's CI run.
// read_chunk() checks what is needed to use a file safely; these check every value too,
// and report every problem found rather than stopping at the first.
#pragma once

#include <filesystem>
#include <span>
#include <string>
#include <vector>

#include "probeforge/formats/chunk.h"
#include "probeforge/formats/status.h"

namespace probeforge::formats {

struct Problem {
  std::string file;     // path as given
  std::string section;  // "CELLS", "header", "" for the folder
  std::string element;  // "cell 12", "entry 3", "" when the whole section or file
  ErrorCode code = ErrorCode::bad_value;
  std::string message;
};

struct ValidationReport {
  std::vector<Problem> problems;
  std::vector<Problem> warnings;  // not errors: e.g. a .pfc file the manifest does not list
  std::size_t chunks_checked = 0;
  std::size_t cells_checked = 0;
  std::size_t probes_checked = 0;
  bool ok() const { return problems.empty(); }
};

// Value checks on a chunk read_chunk() accepted: every float finite; probes within the
// chunk (relocation moves a probe by less than a cell, so by less than the chunk edge);
// each probe's lattice key on its level's grid; every cell has a valid corner probe whose
// lattice key is that corner; every cell LUT entry points at a cell containing it.
void validate_chunk(const ChunkView& chunk, const std::string& file, ValidationReport& report);

// Reads, parses (with checksums) and validates one chunk file.
void validate_chunk_file(const std::filesystem::path& path, ValidationReport& report);

// A folder: its manifest, every chunk it names (present, same size and CRC as recorded,
// coordinate, lattice depth and channel mask as the manifest says), probes on chunk
// borders identical (record, G-buffer, depth) in every chunk that stores them, and
// warnings for .pfc files it does not name.
void validate_folder(const std::filesystem::path& folder, ValidationReport& report);

}  // namespace probeforge::formats
