#include "probeforge/runtime/probe_world.h"

#include <cmath>

namespace probeforge::runtime {

Status ProbeWorld::open(const std::filesystem::path& folder, const LoadOptions& options) {
  std::lock_guard<std::mutex> lock(mutex_);
  BakedFolder f;
  if (Status s = open_baked_folder(folder, f); !s) return s;
  folder_ = std::move(f);
  options_ = options;
  auto snap = std::make_shared<WorldSnapshot>();
  snap->lattice_depth = folder_.manifest.lattice_depth;
  store_snapshot(std::move(snap));
  return Status::success();
}

void ProbeWorld::store_snapshot(std::shared_ptr<const WorldSnapshot> next) {
  {
    std::lock_guard<std::mutex> lock(snapshot_mutex_);
    snapshot_.swap(next);
  }
  // `next` now holds the old snapshot: it (and any chunk only it held) goes here, unlocked.
}

void ProbeWorld::publish(std::map<ChunkKey, std::shared_ptr<const LoadedChunk>> chunks,
                         const std::map<const LoadedChunk*, RelitSh>* relit,
                         const std::map<const LoadedChunk*, RelitBand4>* band4) {
  auto snap = std::make_shared<WorldSnapshot>();
  snap->lattice_depth = folder_.manifest.lattice_depth;
  snap->chunks = std::move(chunks);
  // Relit SH (and its band 4) carries over for chunks still resident (the same loaded
  // buffer); newly published SH replaces both.
  const auto current = snapshot();
  for (const auto& [key, chunk] : snap->chunks) {
    const std::size_t probes = chunk->view.probes.size();
    if (relit)
      if (auto it = relit->find(chunk.get()); it != relit->end() && it->second && it->second->size() == probes) {
        snap->relit_sh[chunk.get()] = it->second;
        if (band4)
          if (auto b = band4->find(chunk.get()); b != band4->end() && b->second && b->second->size() == probes)
            snap->relit_band4[chunk.get()] = b->second;
        continue;
      }
    if (auto it = current->relit_sh.find(chunk.get()); it != current->relit_sh.end()) snap->relit_sh[chunk.get()] = it->second;
    if (auto it = current->relit_band4.find(chunk.get()); it != current->relit_band4.end())
      snap->relit_band4[chunk.get()] = it->second;
  }
  store_snapshot(std::move(snap));
}

void ProbeWorld::publish_relit_sh(const std::map<const LoadedChunk*, RelitSh>& relit,
                                  const std::map<const LoadedChunk*, RelitBand4>& band4) {
  std::lock_guard<std::mutex> lock(mutex_);
  publish(snapshot()->chunks, &relit, &band4);
}

Status ProbeWorld::load(const ChunkKey& coord) {
  std::lock_guard<std::mutex> lock(mutex_);
  const auto current = snapshot();
  if (current->find(coord)) return Status::success();
  auto chunk = std::make_shared<LoadedChunk>();
  if (Status s = load_chunk(folder_, coord.data(), options_, *chunk); !s) return s;
  auto chunks = current->chunks;
  chunks[coord] = std::move(chunk);
  publish(std::move(chunks));
  return Status::success();
}

void ProbeWorld::unload(const ChunkKey& coord) {
  std::lock_guard<std::mutex> lock(mutex_);
  const auto current = snapshot();
  if (!current->find(coord)) return;
  auto chunks = current->chunks;
  chunks.erase(coord);
  publish(std::move(chunks));
}

StreamResult ProbeWorld::stream_around(const std::array<double, 3>& position, double radius_m) {
  std::lock_guard<std::mutex> lock(mutex_);
  StreamResult result;
  const auto current = snapshot();
  std::map<ChunkKey, std::shared_ptr<const LoadedChunk>> chunks;
  for (const formats::ManifestEntry& e : folder_.manifest.chunks) {
    double d2 = 0;  // distance from the position to the chunk's box
    for (int a = 0; a < 3; ++a) {
      const double lo = 64.0 * e.coord[a], hi = lo + 64.0;
      const double d = position[a] < lo ? lo - position[a] : (position[a] > hi ? position[a] - hi : 0.0);
      d2 += d * d;
    }
    const ChunkKey key{e.coord[0], e.coord[1], e.coord[2]};
    if (d2 > radius_m * radius_m) continue;
    if (auto it = current->chunks.find(key); it != current->chunks.end()) {
      chunks[key] = it->second;
      continue;
    }
    auto chunk = std::make_shared<LoadedChunk>();
    if (Status s = load_chunk(folder_, e.coord, options_, *chunk); !s) {
      if (result.first_error.ok()) result.first_error = s;
      ++result.failed;
      continue;
    }
    chunks[key] = std::move(chunk);
    ++result.loaded;
  }
  for (const auto& [key, chunk] : current->chunks)
    if (!chunks.count(key)) ++result.unloaded;
  result.resident = chunks.size();
  publish(std::move(chunks));
  return result;
}

}  // namespace probeforge::runtime
