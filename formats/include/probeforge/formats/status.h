// Error reporting for formats/ and libruntime/: these layers never throw (engines build
// with exceptions off), so every fallible call returns a Status that names what failed.
#pragma once

#include <string>
#include <utility>

namespace probeforge::formats {

enum class ErrorCode {
  ok = 0,
  io_error,             // the file could not be opened, read or written
  truncated,            // the bytes end before a structure they must hold
  bad_magic,            // not a probeforge file, or the wrong kind of file
  unsupported_version,  // a format version this reader does not know
  bad_header,           // a header field is out of its documented range
  bad_section_table,    // duplicate ids, unsorted or overlapping sections, bad padding
  section_out_of_range, // a section's offset or size leaves the file
  checksum_mismatch,    // a CRC-32 does not match the bytes it covers
  missing_section,      // a section the file kind requires is absent
  bad_section_size,     // element size or count disagree with the spec
  bad_value,            // a value inside a section breaks an invariant (index, NaN, ...)
  bad_name,             // a manifest names a file that would leave its folder
  missing_channel,      // a query needs data the bake did not store (e.g. sound)
  not_resident,         // a query at a position no resident chunk covers
};

const char* error_code_name(ErrorCode code);

// ok() when code == ErrorCode::ok; otherwise message says where and what, e.g.
// "section CELL_PROBES (id 3): cell 12 corner 5 names probe 900 (probe count 640)".
struct Status {
  ErrorCode code = ErrorCode::ok;
  std::string message;

  bool ok() const { return code == ErrorCode::ok; }
  explicit operator bool() const { return ok(); }

  static Status success() { return {}; }
  static Status fail(ErrorCode c, std::string m) { return {c, std::move(m)}; }
};

}  // namespace probeforge::formats
