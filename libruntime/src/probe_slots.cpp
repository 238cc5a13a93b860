#include "probeforge/runtime/probe_slots.h"

#include <cmath>
#include <map>

#include "probeforge/runtime/probe_weights.h"

namespace probeforge::runtime {

namespace fmt = probeforge::formats;

namespace {

// The weights of h's sources: each one's PCF visibility of the hanging probe, as the
// sampler weighs a corner (probe_weights.h, no normal; the sources lie on one face or edge
// around it, so their trilinear weights there are equal), times the hanging probe's own
// PCF visibility of the source, normalised. The second factor is for silhouettes: a
// bilinear tap that straddles a floor's edge sees past it, so a probe under a floor reads
// half visible a probe just above it, but the one above sees the floor in between. False
// when no source sees it.
bool hanging_weights(const std::vector<ProbeSlot>& slots, HangingProbe& h) {
  const ProbeSlot& target = slots[h.slot];
  const Vec3& to = target.position;
  const float depth_bias = ProbeWeightSettings{}.depth_bias_m;
  double total = 0;
  h.weight.resize(h.from.size());
  for (std::size_t i = 0; i < h.from.size(); ++i) {
    const ProbeSlot& source = slots[h.from[i]];
    const double d[3] = {to[0] - source.position[0], to[1] - source.position[1], to[2] - source.position[2]};
    const double distance = std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
    float v = 1;
    if (distance > 1e-6) {
      const std::array<float, 3> dir{float(d[0] / distance), float(d[1] / distance), float(d[2] / distance)};
      if (source.depth) v *= pcf_visibility(*source.depth, dir, float(distance), depth_bias);
      if (target.depth) v *= pcf_visibility(*target.depth, {-dir[0], -dir[1], -dir[2]}, float(distance), depth_bias);
    }
    h.weight[i] = v;
    total += v;
  }
  if (!(total > 0)) return false;
  for (float& w : h.weight) w = float(w / total);
  return true;
}

}  // namespace

ProbeSlots build_probe_slots(const WorldSnapshot& world) {
  ProbeSlots out;
  std::map<std::array<std::int32_t, 3>, std::uint32_t> slot_of;
  std::map<std::array<std::int32_t, 3>, const LoadedChunk*> any_chunk_of;
  const std::uint32_t depth = world.lattice_depth;
  const double cell_m = 64.0 / double(std::int64_t(1) << depth);
  for (const auto& [coord, chunk] : world.chunks) {
    const fmt::ChunkView& v = chunk->view;
    std::vector<std::uint32_t>& of = out.slot_of_probe[chunk.get()];
    of.reserve(v.probes.size());
    for (std::size_t i = 0; i < v.probes.size(); ++i) {
      const fmt::Probe& p = v.probes[i];
      const std::array<std::int32_t, 3> key{p.lattice[0], p.lattice[1], p.lattice[2]};
      auto [it, inserted] = slot_of.try_emplace(key, std::uint32_t(out.slots.size()));
      if (inserted) {
        out.slots.push_back({&v.gbuffers[i],
                             i < v.depths.size() ? &v.depths[i] : nullptr,
                             {cell_m * p.lattice[0] + p.offset_m[0], cell_m * p.lattice[1] + p.offset_m[1],
                              cell_m * p.lattice[2] + p.offset_m[2]},
                             key,
                             baked_light_factors(v, std::uint32_t(i)),
                             i < v.bounce_scale.size() ? &v.bounce_scale[i] : nullptr,
                             i < v.sun_light.size() ? &v.sun_light[i] : nullptr});
        any_chunk_of.emplace(key, chunk.get());
      }
      of.push_back(it->second);
    }
  }
  // Hanging probes: look up the cells just around each probe, in every chunk.
  for (const auto& [key, slot] : slot_of) {
    std::map<std::pair<const LoadedChunk*, std::uint32_t>, bool> seen;
    HangingProbe h{slot, {}, {}};
    for (int corner = 0; corner < 8 && h.from.empty(); ++corner) {
      const Vec3 probe_point{(key[0] + ((corner & 1) ? 0.25 : -0.25)) * cell_m, (key[1] + ((corner & 2) ? 0.25 : -0.25)) * cell_m,
                             (key[2] + ((corner & 4) ? 0.25 : -0.25)) * cell_m};
      CellLocation loc;
      if (!locate_cell(world, probe_point, loc)) continue;
      if (!seen.emplace(std::pair{loc.chunk, loc.cell}, true).second) continue;
      const fmt::ChunkView& v = loc.chunk->view;
      const fmt::Cell& cell = v.cells[loc.cell];
      const std::int64_t edge = std::int64_t(1) << (depth - cell.level);
      std::int64_t lo[3];
      bool is_corner = true;
      for (int a = 0; a < 3; ++a) {
        lo[a] = std::int64_t(v.info.coord[a]) * (std::int64_t(1) << depth) + cell.lattice_min[a];
        is_corner = is_corner && (key[std::size_t(a)] == lo[a] || key[std::size_t(a)] == lo[a] + edge);
      }
      if (is_corner) continue;
      // The corners of `cell` on the smallest face or edge that holds the probe.
      const std::vector<std::uint32_t>& of = out.slot_of_probe.at(loc.chunk);
      for (int k = 0; k < 8; ++k) {
        bool on = true;
        for (int a = 0; a < 3; ++a) {
          const bool high = (k >> a) & 1;
          if (key[std::size_t(a)] == lo[a] && high) on = false;
          if (key[std::size_t(a)] == lo[a] + edge && !high) on = false;
        }
        const std::uint32_t p = v.cell_probes[loc.cell].probe[k];
        if (on && p != fmt::kInvalidIndex) h.from.push_back(of[p]);
      }
    }
    if (hanging_weights(out.slots, h)) out.hanging.push_back(std::move(h));
  }
  return out;
}

namespace {

// Each hanging probe's value becomes its sources' weighted mean; coarse corners may hang on
// coarser cells in turn, so a few rounds settle the chain. `add(mean, source, w)` adds
// source x w.
template <typename T, typename AddShare>
void average_hanging(const ProbeSlots& slots, std::vector<T>& values, AddShare add) {
  for (int round = 0; round < 4; ++round)
    for (const HangingProbe& h : slots.hanging) {
      T mean{};
      for (std::size_t i = 0; i < h.from.size(); ++i) add(mean, values[h.from[i]], h.weight[i]);
      values[h.slot] = mean;
    }
}

}  // namespace

void apply_hanging_probes(const ProbeSlots& slots, std::vector<Sh9Rgb>& sh) {
  average_hanging(slots, sh, [](Sh9Rgb& mean, const Sh9Rgb& source, float w) {
    for (int i = 0; i < kShCoefficients; ++i)
      for (int k = 0; k < 3; ++k)
        mean.c[std::size_t(i)][std::size_t(k)] += source.c[std::size_t(i)][std::size_t(k)] * w;
  });
}

void apply_hanging_probes(const ProbeSlots& slots, std::vector<std::array<float, 768>>& maps) {
  average_hanging(slots, maps, [](std::array<float, 768>& mean, const std::array<float, 768>& source, float w) {
    for (std::size_t t = 0; t < 768; ++t) mean[t] += source[t] * w;
  });
}

void apply_hanging_probes(const ProbeSlots& slots, std::vector<std::array<float, 9>>& band4) {
  average_hanging(slots, band4, [](std::array<float, 9>& mean, const std::array<float, 9>& source, float w) {
    for (std::size_t i = 0; i < 9; ++i) mean[i] += source[i] * w;
  });
}

ProbeWeights gi_lookup_weights(const WorldSnapshot& world, const Vec3& x, const std::array<float, 3>& n) {
  ProbeWeightSettings settings;
  settings.surface_side_only = true;
  const ProbeWeights w = probe_weights(world, x, n, settings);
  if (w.status != SampleStatus::visibility_fallback) return w;
  const double len = std::sqrt(double(n[0]) * n[0] + double(n[1]) * n[1] + double(n[2]) * n[2]);
  if (!(len > 0)) return w;
  for (double step : kGiLookupRetriesM) {
    const double s = step / len;
    const ProbeWeights out = probe_weights(world, {x[0] + s * n[0], x[1] + s * n[1], x[2] + s * n[2]}, n, settings);
    if (out.status == SampleStatus::ok) return out;
  }
  return w;
}

Rgb slot_irradiance(const WorldSnapshot& world, const ProbeSlots& slots, const std::vector<Sh9Rgb>& sh, const Vec3& x,
                    const std::array<float, 3>& n) {
  const ProbeWeights w = gi_lookup_weights(world, x, n);
  Rgb e{0, 0, 0};
  for (int t = 0; t < w.count; ++t) {
    const ProbeTap& tap = w.taps[std::size_t(t)];
    const auto it = slots.slot_of_probe.find(tap.chunk);
    if (it == slots.slot_of_probe.end()) continue;
    const auto v = sh_irradiance_unclamped(sh[it->second[tap.probe]], n);
    for (int k = 0; k < 3; ++k) e[std::size_t(k)] += tap.weight * v[std::size_t(k)];
  }
  for (float& v : e) v = std::fmax(v, 0.0f);
  return e;
}

LightSet seen_directly(const LightSet& lights) {
  LightSet out;
  out.sky = lights.sky;
  out.areas = lights.areas;
  out.local_light_shadows = lights.local_light_shadows;
  return out;
}

}  // namespace probeforge::runtime
