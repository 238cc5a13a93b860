// The tessellator's base meshes, as the bake writes them into chunk files (formats/FORMAT.md,
// "Tessellation sections"): the triangles of displaced materials, each in the chunk holding
// its centroid, with their vertices (positions snapped to the 1/4096 m grid), normals, UVs,
// displacement weights (COLOR_0 red) and sliver flags, and each material's displacement.
//
// A material is displaced when its glTF extras carry "displacement" (SETTINGS.md,
// "Displaced materials"):
//   {"procedural": "sine", "amplitude_m": A, "wavelength_m": W}   A in (0, 1], W > 0
//   {"texture": T, "scale_m": S, "bias_m": B}   glTF texture T's first channel, 16 bits;
//                                               displacement B + S h / 65535 within [-1, 1] m
// The bake also gives shadows and GI the talk's "forced min displacement on base verts":
// displaced vertices move along their normal by the material's least displacement (times the
// vertex's weight) before the probes are captured.
#pragma once

#include <array>
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "probeforge/bake/chunk_grid.h"
#include "probeforge/bake/scene.h"
#include "probeforge/bake/sliver_metrics.h"
#include "probeforge/formats/chunk.h"

namespace probeforge::bake {

struct DisplacedMaterial {
  std::uint32_t scene_material = 0;
  formats::TessMaterial record{};      // first_height is set per chunk
  std::vector<std::uint16_t> heights;  // height map texels, row 0 first; empty for sine
};

// Every displaced material of the scene, in material order. Throws Error naming the file and
// the material for a bad description; unknown keys become warnings.
std::vector<DisplacedMaterial> displaced_materials(const Scene& scene, std::vector<std::string>& warnings);

// One chunk's TESS_ sections, ready for formats::ChunkData.
struct TessellationChunk {
  std::vector<formats::TessMaterial> materials;
  std::vector<formats::TessVertex> vertices;
  std::vector<formats::TessTriangle> triangles;
  std::vector<std::uint16_t> heights;
};

struct TessellationStats {
  std::size_t triangles = 0, vertices = 0;  // written, vertices counting each chunk's copy
  std::size_t needles = 0, caps = 0, degenerate = 0;
  std::size_t outside_baked_chunks = 0;  // centroid in a chunk the bake does not write
};

// The base meshes of every displaced triangle, by chunk coordinate; only chunks in
// `baked_chunks` get any (a triangle whose centroid lies elsewhere is counted, not written).
// Deterministic: chunks, triangles and vertices come in scene order.
std::map<ChunkCoord, TessellationChunk> build_tessellation_chunks(
    const Scene& scene, const std::vector<DisplacedMaterial>& materials, const SliverThresholds& thresholds,
    const std::vector<ChunkCoord>& baked_chunks, TessellationStats& stats);

// Moves every vertex of a displaced material along its normal by the material's least
// displacement times the vertex's weight; returns how many vertices moved.
std::size_t force_min_displacement(Scene& scene, const std::vector<DisplacedMaterial>& materials);

}  // namespace probeforge::bake
