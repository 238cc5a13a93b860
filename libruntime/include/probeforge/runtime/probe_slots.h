// The lighting state of a set of resident chunks, shared by the bake's bounce loop and the
// runtime relighter so both compute the same thing:
//
// - one slot per distinct probe (lattice key): a probe on a chunk border, stored in both
//   chunks, is lit once and so stored bit for bit alike;
// - hanging probes (a corner of a fine cell on a face or edge of a coarser neighbour, in the
//   same chunk or the next): after every lighting pass each takes the mean of the coarse
//   cell's valid corners on that face or edge, each weighted by its PCF visibility of the
//   hanging probe (probe_weights.h, no normal), which is what the coarse side interpolates
//   there, so irradiance is continuous across every 2:1 transition and chunk border. A
//   corner behind a wall or floor from the hanging probe (a probe outside a building, whose
//   fine neighbour was relocated into a room) drops out, as it does from the sampler's
//   blend, instead of carrying its light through; a hanging probe no corner sees keeps its
//   own light;
// - bounce light at a G-buffer hit: the slots' irradiance sampled with the runtime's weights
//   (probe_weights.h) from the probes on the surface's side, clamped at zero.
#pragma once

#include <array>
#include <cstdint>
#include <unordered_map>
#include <vector>

#include "probeforge/runtime/probe_relight.h"
#include "probeforge/runtime/probe_weights.h"
#include "probeforge/runtime/probe_world.h"
#include "probeforge/runtime/spherical_harmonics.h"

namespace probeforge::runtime {

struct ProbeSlot {
  const formats::ProbeGBuffer* gbuffer = nullptr;
  const formats::ProbeDepth* depth = nullptr;  // its radial depth map, for hanging weights
  Vec3 position{0, 0, 0};
  std::array<std::int32_t, 3> lattice{0, 0, 0};  // world lattice key
  BakedLightFactors baked_lights;                // its chunk's light factors, if baked
  const formats::ProbeBounceScale* bounce_scale = nullptr;  // its PROBE_BOUNCE_SCALE, if baked
  const formats::ProbeSunLight* sun_light = nullptr;        // its PROBE_SUN_LIGHT, if baked
};

struct HangingProbe {
  std::uint32_t slot = 0;
  std::vector<std::uint32_t> from;  // slots whose weighted mean it takes
  std::vector<float> weight;        // one per slot in `from`, summing to 1
};

struct ProbeSlots {
  std::vector<ProbeSlot> slots;
  std::unordered_map<const LoadedChunk*, std::vector<std::uint32_t>> slot_of_probe;  // per chunk, per probe index
  std::vector<HangingProbe> hanging;
};

// Slots in the snapshot's chunk order (by coordinate), then probe order.
ProbeSlots build_probe_slots(const WorldSnapshot& world);

// Sets every hanging probe's SH to its coarse face's weighted mean (4 rounds, for chains of
// them).
void apply_hanging_probes(const ProbeSlots& slots, std::vector<Sh9Rgb>& sh);
// The same for per-slot irradiance maps (irradiance_map.h: 256 texels x RGB).
void apply_hanging_probes(const ProbeSlots& slots, std::vector<std::array<float, 768>>& maps);
// And for band 4 (PROBE_SH_BAND4: 9 luminance coefficients).
void apply_hanging_probes(const ProbeSlots& slots, std::vector<std::array<float, 9>>& band4);

// The probe weights of a bounce lookup at a G-buffer hit x with normal n: probe_weights()
// with surface_side_only (a probe behind the surface's plane has no say in the light that
// reaches its front: under a single-sided floor, whose back it sees, its PCF test passes or
// fails by the normal bias alone, and bilinear taps by the floor's edge see past it), and
// a lookup every corner probe sees as occluded (status visibility_fallback,
// whose trilinear fallback blends probes behind the surface) is tried again the distances of
// kGiLookupRetriesM out along n, taking the first whose status is ok; if none is, the
// fallback at x.
inline constexpr double kGiLookupRetriesM[] = {0.1, 0.3};
ProbeWeights gi_lookup_weights(const WorldSnapshot& world, const Vec3& x, const std::array<float, 3>& n);

// Irradiance at x with normal n from the slots' SH with gi_lookup_weights(): the bounce
// lookup of the bake and of the relighter.
Rgb slot_irradiance(const WorldSnapshot& world, const ProbeSlots& slots, const std::vector<Sh9Rgb>& sh, const Vec3& x,
                    const std::array<float, 3>& n);

// What a probe sees without any surface lit: the sky and the GI-only area lights (the
// lights of bounce pass 0).
LightSet seen_directly(const LightSet& lights);

}  // namespace probeforge::runtime
