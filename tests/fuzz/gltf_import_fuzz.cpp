// The glTF import (tinygltf and our checks): any input is either a Scene or a bake::Error.
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "probeforge/bake/error.h"
#include "probeforge/bake/gltf_import.h"

namespace {

// tinygltf reads files: one scratch file a process (parallel fuzz jobs stay apart) in
// $TMPDIR, removed when the process ends normally (a crash leaves it beside the artifact).
struct ScratchFile {
  std::string path;
  ScratchFile() {
    const char* dir = std::getenv("TMPDIR");
    path = std::string(dir && *dir ? dir : "/tmp") + "/probeforge_gltf_fuzz_" + std::to_string(::getpid()) + ".glb";
  }
  ~ScratchFile() { std::remove(path.c_str()); }
};

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const ScratchFile scratch;
  const std::string& path = scratch.path;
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
