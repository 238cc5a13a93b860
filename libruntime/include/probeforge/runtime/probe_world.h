// ProbeWorld: the chunks of a baked folder that are resident, streamed in and out by chunk
// coordinate as a camera moves, and looked up by world position.
//
// Threading model: sampling reads an immutable WorldSnapshot (a set of immutable loaded
// chunks, each held by shared_ptr). load(), unload() and stream_around() build a new
// snapshot and publish it (swapping one pointer under a short lock that snapshot() also
// takes); a sampler that took the old snapshot keeps using it,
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
#include <span>
#include <vector>

#include "probeforge/runtime/baked_folder.h"

namespace probeforge::runtime {

using ChunkKey = std::array<std::int32_t, 3>;

using RelitSh = std::shared_ptr<const std::vector<formats::ProbeSh>>;
using RelitBand4 = std::shared_ptr<const std::vector<formats::ProbeShBand4>>;

struct WorldSnapshot {
  std::uint32_t lattice_depth = 0;
  std::map<ChunkKey, std::shared_ptr<const LoadedChunk>> chunks;
  // SH a relighter (probe_relighter.h) published for a resident chunk, one per probe; it
  // replaces the chunk's PROBE_SH. Absent: the SH as baked.
  std::map<const LoadedChunk*, RelitSh> relit_sh;
  // Band 4 the relighter published with a chunk's relit SH (for chunks with PROBE_SH_BAND4).
  std::map<const LoadedChunk*, RelitBand4> relit_band4;

  const LoadedChunk* find(const ChunkKey& key) const {
    auto it = chunks.find(key);
    return it == chunks.end() ? nullptr : it->second.get();
  }
  // The SH samplers read for a chunk's probes: relit if published, else baked (either one
  // element per probe), else empty.
  std::span<const formats::ProbeSh> chunk_sh(const LoadedChunk* chunk) const {
    if (!relit_sh.empty())
      if (auto it = relit_sh.find(chunk); it != relit_sh.end()) return *it->second;
    return chunk->view.sh;
  }
  // The band 4 samplers read for a chunk's probes (with ProbeWeightSettings::sh_band4): with
  // relit SH, what the relighter published beside it (empty if nothing); else as baked
  // (empty without PROBE_SH_BAND4).
  std::span<const formats::ProbeShBand4> chunk_band4(const LoadedChunk* chunk) const {
    if (!relit_sh.empty() && relit_sh.count(chunk)) {
      auto it = relit_band4.find(chunk);
      return it == relit_band4.end() ? std::span<const formats::ProbeShBand4>{} : *it->second;
    }
    return chunk->view.sh_band4;
  }
  // The SH samplers read for a probe: relit if published, else baked; null if neither.
  const formats::ProbeSh* probe_sh(const LoadedChunk* chunk, std::uint32_t probe) const {
    const std::span<const formats::ProbeSh> sh = chunk_sh(chunk);
    return probe < sh.size() ? &sh[probe] : nullptr;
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
  std::shared_ptr<const WorldSnapshot> snapshot() const {
    std::lock_guard<std::mutex> lock(snapshot_mutex_);
    return snapshot_;
  }

  // Publishes relit SH for resident chunks (the relighter's output), keeping what was
  // published for other chunks; entries for chunks no longer resident are dropped. Relit SH
  // stays published while its chunk is resident; a chunk loaded again starts as baked.
  // `band4` (optional) goes with it: a chunk's relit band 4, one element per probe.
  void publish_relit_sh(const std::map<const LoadedChunk*, RelitSh>& relit,
                        const std::map<const LoadedChunk*, RelitBand4>& band4 = {});
  const BakedFolder& folder() const { return folder_; }

 private:
  void publish(std::map<ChunkKey, std::shared_ptr<const LoadedChunk>> chunks,
               const std::map<const LoadedChunk*, RelitSh>* relit = nullptr,
               const std::map<const LoadedChunk*, RelitBand4>* band4 = nullptr);

  BakedFolder folder_;
  LoadOptions options_;
  std::mutex mutex_;  // serialises changes
  // A plain shared_ptr behind a mutex held only to copy or swap it: libstdc++ 12's
  // std::atomic<std::shared_ptr> releases its internal lock with a relaxed store after a
  // load, which ThreadSanitizer (rightly, by the memory model) reports as a race.
  mutable std::mutex snapshot_mutex_;
  std::shared_ptr<const WorldSnapshot> snapshot_{std::make_shared<const WorldSnapshot>()};
  void store_snapshot(std::shared_ptr<const WorldSnapshot> next);
};

}  // namespace probeforge::runtime
