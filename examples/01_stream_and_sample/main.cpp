// Opens a baked folder through libruntime, loads every chunk the manifest names, and prints
// what it finds: what an engine does at level load, before streaming by camera position.
//
// Usage: stream_and_sample BAKED_DIR
#include <chrono>
#include <cstdio>

#include "probeforge/runtime/baked_folder.h"

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: stream_and_sample BAKED_DIR\n");
    return 2;
  }
  probeforge::runtime::BakedFolder folder;
  if (probeforge::formats::Status s = probeforge::runtime::open_baked_folder(argv[1], folder); !s) {
    std::fprintf(stderr, "error: %s\n", s.message.c_str());
    return 1;
  }
  std::printf("%s: %zu chunks, finest cell %.3f m\n", argv[1], folder.manifest.chunks.size(),
              64.0 / double(1u << folder.manifest.lattice_depth));
  std::size_t loaded = 0, cells = 0, probes = 0, bytes = 0;
  const auto start = std::chrono::steady_clock::now();
  for (const probeforge::formats::ManifestEntry& entry : folder.manifest.chunks) {
    probeforge::runtime::LoadedChunk chunk;
    if (probeforge::formats::Status s = probeforge::runtime::load_chunk(folder, entry.coord, {}, chunk); !s) {
      std::fprintf(stderr, "chunk %s: %s\n", entry.file_name.c_str(), s.message.c_str());
      continue;  // the rest of the world keeps working
    }
    ++loaded;
    cells += chunk.view.cells.size();
    probes += chunk.view.probes.size();
    bytes += chunk.bytes.size();
    std::printf("  chunk (%d, %d, %d): %zu cells, %zu probes, %zu bytes\n", entry.coord[0], entry.coord[1],
                entry.coord[2], chunk.view.cells.size(), chunk.view.probes.size(), chunk.bytes.size());
  }
  const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  std::printf("loaded %zu of %zu chunks: %zu cells, %zu probes, %zu bytes in %.3f ms\n", loaded,
              folder.manifest.chunks.size(), cells, probes, bytes, ms);
  return loaded == folder.manifest.chunks.size() ? 0 : 1;
}
