// ProbeWorld: the chunks of a baked folder that are resident, streamed in and out by chunk
// coordinate as a camera moves, and looked up by world position.
//
// Threading model: sampling reads an immutable WorldSnapshot (a set of immutable loaded
// chunks, each held by shared_ptr). load(), unload() and stream_around() build a new
// snapshot and publish it atomically; a sampler that took the old snapshot keeps using it,
// safely, until it lets go. So any number of threads may sample while one thread streams;
// calls that change the world are serialised by an internal mutex. No per-probe allocation:
// a chunk is one buffer, checked once at load, then used in place.
//
// Never throws. A chunk that is absent or invalid is an error value; the rest keeps working.
#pragma once

#include <array>
#include <atomic>
#include <cstdint>
#include <filesystem>
#include <map>
#include <memory>
#include <mutex>
#include <vector>

#include "probeforge/runtime/baked_folder.h"

namespace probeforge::runtime {

using ChunkKey = std::array<std::int32_t, 3>;

struct WorldSnapshot {
  std::uint32_t lattice_depth = 0;
  std::map<ChunkKey, std::shared_ptr<const LoadedChunk>> chunks;

  const LoadedChunk* find(const ChunkKey& key) const {
    auto it = chunks.find(key);
    return it == chunks.end() ? nullptr : it->second.get();
  }
};

struct StreamResult {
  std::size_t loaded = 0, unloaded = 0, failed = 0, resident = 0;
  Status first_error;  // ok() unless a chunk failed to load
};

class ProbeWorld {
 public:
  // Reads the folder's manifest; no chunk is loaded yet.
  Status open(const std::filesystem::path& folder, const LoadOptions& options = {});

  Status load(const ChunkKey& coord);
  void unload(const ChunkKey& coord);
  // Keeps resident exactly the chunks of the manifest whose box lies within `radius_m` of
  // `position` (world metres), loading and unloading as needed.
  StreamResult stream_around(const std::array<double, 3>& position, double radius_m);

  // What samplers read; never null after open().
  std::shared_ptr<const WorldSnapshot> snapshot() const { return snapshot_.load(); }
  const BakedFolder& folder() const { return folder_; }

 private:
  void publish(std::map<ChunkKey, std::shared_ptr<const LoadedChunk>> chunks);

  BakedFolder folder_;
  LoadOptions options_;
  std::mutex mutex_;  // serialises changes
  std::atomic<std::shared_ptr<const WorldSnapshot>> snapshot_{std::make_shared<const WorldSnapshot>()};
};

}  // namespace probeforge::runtime
