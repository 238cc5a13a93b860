#include "probeforge/formats/status.h"

namespace probeforge::formats {

const char* error_code_name(ErrorCode code) {
  switch (code) {
    case ErrorCode::ok: return "ok";
    case ErrorCode::io_error: return "io_error";
    case ErrorCode::truncated: return "truncated";
    case ErrorCode::bad_magic: return "bad_magic";
    case ErrorCode::unsupported_version: return "unsupported_version";
    case ErrorCode::bad_header: return "bad_header";
    case ErrorCode::bad_section_table: return "bad_section_table";
    case ErrorCode::section_out_of_range: return "section_out_of_range";
    case ErrorCode::checksum_mismatch: return "checksum_mismatch";
    case ErrorCode::missing_section: return "missing_section";
    case ErrorCode::bad_section_size: return "bad_section_size";
    case ErrorCode::bad_value: return "bad_value";
    case ErrorCode::bad_name: return "bad_name";
    case ErrorCode::missing_channel: return "missing_channel";
    case ErrorCode::not_resident: return "not_resident";
  }
  return "unknown";
}

}  // namespace probeforge::formats
