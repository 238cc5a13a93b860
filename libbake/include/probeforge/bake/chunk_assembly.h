// Cutting the global octree and probe set into chunk files: per chunk its kept cells, the
// probes at their valid corners (a probe on a chunk border is stored in every chunk that
// has a cell touching it, bit for bit the same), the probe LUT (cell -> 8 corner probes),
// and the cell LUT at the chunk's finest cell level (LUT position -> cell).
//
// A cell with no valid corner probe is dropped (the talk's "Prune cells"); its LUT entries
// stay kInvalidIndex.
#pragma once

#include <span>
#include <vector>

#include "probeforge/bake/chunk_grid.h"
#include "probeforge/bake/octree.h"
#include "probeforge/bake/probe_lattice.h"
#include "probeforge/formats/chunk.h"
#include "probeforge/runtime/probe_relight.h"

namespace probeforge::bake {

struct ProbeOutcome {
  bool kept = false;
  std::uint32_t pruned_reason = 0;  // formats::kPruned*, when not kept
  bool relocated = false;
  Vec3d offset{0, 0, 0};
  const formats::ProbeGBuffer* gbuffer = nullptr;  // when kept
  const formats::ProbeDepth* depth = nullptr;
  const formats::ProbeSunLight* sun_light = nullptr;  // when kept and the bake has a sun
  // When the bake cast local light shadow rays: the probe's factors (may be empty), lights
  // numbered as in `lights` of assemble_chunks.
  const std::vector<formats::ProbeLightFactors>* light_factors = nullptr;
};

struct AssemblyStats {
  std::size_t cells_kept = 0, cells_removed = 0;
  std::size_t probe_records = 0;  // probes stored, counting border probes once per chunk
};

// One ChunkData per chunk in `chunks`, in that order. With `lights` non-empty and the
// outcomes' light_factors set, every chunk also gets LOCAL_LIGHTS (positions chunk-local)
// and its probes' factor runs.
std::vector<formats::ChunkData> assemble_chunks(const Octree& octree, const ProbeLattice& lattice,
                                                const std::vector<ProbeOutcome>& probes,
                                                const std::vector<ChunkCoord>& chunks, const Vec3d& bounds_min,
                                                const Vec3d& bounds_max, std::uint32_t channel_mask,
                                                AssemblyStats& stats, std::span<const runtime::LocalLight> lights = {});

}  // namespace probeforge::bake
