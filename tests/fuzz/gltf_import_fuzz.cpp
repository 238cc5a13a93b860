// The glTF import (tinygltf and our checks): any input is either a Scene or a bake::Error.
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <string>

#include "probeforge/bake/error.h"
#include "probeforge/bake/gltf_import.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  // tinygltf reads files; a per-process scratch file keeps parallel fuzz jobs apart.
  static const std::string path = "/tmp/probeforge_gltf_fuzz_" + std::to_string(::getpid()) + ".glb";
  FILE* f = std::fopen(path.c_str(), "wb");
  if (!f) return 0;
  std::fwrite(data, 1, size, f);
  std::fclose(f);
  try {
    const probeforge::bake::Scene s = probeforge::bake::import_gltf(path);
    for (const auto& t : s.triangles)
      for (std::uint32_t v : t)
        if (v >= s.positions.size()) __builtin_trap();  // the import vouches for every index
  } catch (const probeforge::bake::Error&) {
  }
  return 0;
}
