#include <cstddef>
#include <cstdint>
#include <cstring>
#include <vector>

#include "probeforge/formats/manifest.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  std::vector<std::byte> file(size);
  if (size) std::memcpy(file.data(), data, size);
  probeforge::formats::Manifest m;
  if (probeforge::formats::read_manifest(file, m).ok())
    for (const auto& e : m.chunks)
      if (!probeforge::formats::is_safe_chunk_file_name(e.file_name)) __builtin_trap();  // must never pass
  return 0;
}
