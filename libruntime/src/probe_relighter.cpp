#include "probeforge/runtime/probe_relighter.h"

#include <algorithm>
#include <cstring>
#include <map>
#include <numeric>
#include <thread>

#include "probeforge/formats/octahedral.h"
#include "probeforge/runtime/octahedral_projection.h"

namespace probeforge::runtime {
namespace {

bool same_sh(const Sh9Rgb& a, const Sh9Rgb& b) { return std::memcmp(&a, &b, sizeof(Sh9Rgb)) == 0; }
bool same_band4(const std::array<float, 9>& a, const std::array<float, 9>& b) {
  return std::memcmp(&a, &b, sizeof a) == 0;
}

}  // namespace

ProbeRelighter::ProbeRelighter(ProbeWorld& world, RelighterSettings settings) : world_(world), settings_(settings) {
  settings_.bounces = std::clamp(settings_.bounces, 0, 16);
  settings_.probes_per_update = std::max(0, settings_.probes_per_update);
  settings_.threads = std::clamp(settings_.threads, 1, 64);
}

void ProbeRelighter::set_lights(const LightSet& lights) { lights_ = lights; }

void ProbeRelighter::set_areas_of_interest(std::vector<AreaOfInterest> areas) { areas_ = std::move(areas); }

std::uint32_t ProbeRelighter::min_relight_count() const {
  std::uint32_t m = ~0u;
  for (std::size_t s = 0; s < relight_count_.size(); ++s)
    if (relightable_[s]) m = std::min(m, relight_count_[s]);
  return m == ~0u ? 0 : m;
}

void ProbeRelighter::sync_with_world() {
  const std::shared_ptr<const WorldSnapshot> now = world_.snapshot();
  if (seen_) {
    bool same = now->chunks.size() == seen_->chunks.size();
    for (auto a = now->chunks.begin(), b = seen_->chunks.begin(); same && a != now->chunks.end(); ++a, ++b)
      same = a->second == b->second;
    if (same) return;
  }
  // Carry every probe still resident over by its lattice key; new probes start as published.
  std::map<std::array<std::int32_t, 3>, std::uint32_t> old_slot;
  for (std::uint32_t s = 0; s < slots_.slots.size(); ++s) old_slot.emplace(slots_.slots[s].lattice, s);
  ProbeSlots slots = build_probe_slots(*now);
  const std::size_t n = slots.slots.size(), passes = std::size_t(settings_.bounces) + 1;
  std::vector<std::vector<Sh9Rgb>> pass_sh(passes, std::vector<Sh9Rgb>(n));
  std::vector<float> age(n, settings_.new_chunk_age), blend(n, 1.0f);
  std::vector<std::uint32_t> count(n, 0);
  std::vector<Sh9Rgb> from(n), to(n), shown(n);
  std::vector<Band4> band4(n, Band4{}), from4(n, Band4{}), to4(n, Band4{}), shown4(n, Band4{});
  std::vector<bool> filled(n, false), relightable(n, true), has_band4(n, false);
  for (const HangingProbe& h : slots.hanging) relightable[h.slot] = false;
  for (const auto& [coord, chunk] : now->chunks) {
    const std::vector<std::uint32_t>& of = slots.slot_of_probe.at(chunk.get());
    const std::span<const formats::ProbeShBand4> rows = now->chunk_band4(chunk.get());
    const bool chunk_band4 = chunk->view.sh_band4.size() == of.size() && !of.empty();
    for (std::uint32_t i = 0; i < of.size(); ++i) {
      const std::uint32_t s = of[i];
      if (chunk_band4 && !has_band4[s]) {  // a probe shared with a chunk without it gets it too
        has_band4[s] = true;
        if (i < rows.size())
          std::copy(std::begin(rows[i].luminance_coeff), std::end(rows[i].luminance_coeff), band4[s].begin());
        from4[s] = to4[s] = shown4[s] = band4[s];
      }
      if (filled[s]) continue;
      filled[s] = true;
      if (auto it = old_slot.find(slots.slots[s].lattice); it != old_slot.end()) {
        const std::uint32_t o = it->second;
        if (has_band4_[o]) band4[s] = band4_[o], from4[s] = from4_[o], to4[s] = to4_[o], shown4[s] = shown4_[o];
        for (std::size_t k = 0; k < passes; ++k) pass_sh[k][s] = pass_sh_[k][o];
        age[s] = age_[o];
        count[s] = relight_count_[o];
        from[s] = from_[o], to[s] = to_[o], shown[s] = shown_[o], blend[s] = blend_[o];
        continue;
      }
      const formats::ProbeSh* stored = now->probe_sh(chunk.get(), i);
      const Sh9Rgb sh = stored ? decode_sh(*stored) : Sh9Rgb{};
      for (std::size_t k = 0; k < passes; ++k) pass_sh[k][s] = sh;
      from[s] = to[s] = shown[s] = sh;
    }
  }
  seen_ = now;
  slots_ = std::move(slots);
  pass_sh_ = std::move(pass_sh);
  age_ = std::move(age);
  relight_count_ = std::move(count);
  from_ = std::move(from), to_ = std::move(to), shown_ = std::move(shown), blend_ = std::move(blend);
  relightable_ = std::move(relightable);
  has_band4_ = std::move(has_band4);
  band4_ = std::move(band4), from4_ = std::move(from4), to4_ = std::move(to4), shown4_ = std::move(shown4);
}

RelightUpdate ProbeRelighter::update(double dt) {
  sync_with_world();
  RelightUpdate out;
  const std::size_t n = slots_.slots.size();
  out.probes = n;
  if (!(dt >= 0)) dt = 0;
  // 1. Age.
  const std::vector<AreaOfInterest> fallback{AreaOfInterest{}};
  const std::vector<AreaOfInterest>& areas = areas_.empty() ? fallback : areas_;
  for (std::size_t s = 0; s < n; ++s)
    for (const AreaOfInterest& a : areas) {
      if (a.kind != AreaOfInterest::Kind::background) {
        const Vec3& p = slots_.slots[s].position;
        const double d2 = (p[0] - a.center[0]) * (p[0] - a.center[0]) + (p[1] - a.center[1]) * (p[1] - a.center[1]) +
                          (p[2] - a.center[2]) * (p[2] - a.center[2]);
        if (!(d2 <= a.radius_m * a.radius_m)) continue;
      }
      age_[s] += float(double(a.age_per_second) * dt);
    }
  // 2. The oldest relightable probes.
  std::vector<std::uint32_t> order;
  for (std::uint32_t s = 0; s < n; ++s)
    if (relightable_[s]) order.push_back(s);
  const std::size_t take = std::min(order.size(), std::size_t(settings_.probes_per_update));
  std::partial_sort(order.begin(), order.begin() + std::ptrdiff_t(take), order.end(),
                    [&](std::uint32_t a, std::uint32_t b) { return age_[a] > age_[b] || (age_[a] == age_[b] && a < b); });
  order.resize(take);
  // 3. Relight them from the passes as they stood before this update.
  const std::size_t passes = std::size_t(settings_.bounces) + 1;
  std::vector<std::vector<Sh9Rgb>> fresh(take, std::vector<Sh9Rgb>(passes));
  std::vector<Band4> fresh4(take, Band4{});
  const LightSet first_pass = seen_directly(lights_);
  auto relight = [&](std::size_t i) {
    const ProbeSlot& slot = slots_.slots[order[i]];
    RelightStats stats;
    // The last pass's texels, where band 4 is wanted (as the bake projects it).
    std::vector<float> radiance;
    std::vector<float>* last_texels = has_band4_[order[i]] ? &radiance : nullptr;
    fresh[i][0] = relight_probe(*slot.gbuffer, slot.position, first_pass, {}, stats,
                                passes == 1 ? last_texels : nullptr, slot.baked_lights);
    for (std::size_t k = 1; k < passes; ++k) {
      const std::vector<Sh9Rgb>& previous = pass_sh_[k - 1];
      const GiIrradiance gi = [&](const Vec3& x, const std::array<float, 3>& nrm) {
        return slot_irradiance(*seen_, slots_, previous, x, nrm);
      };
      fresh[i][k] =
          relight_probe(*slot.gbuffer, slot.position, lights_, gi, stats, k + 1 == passes ? last_texels : nullptr,
                        slot.baked_lights, slot.bounce_scale, slot.sun_light);
    }
    if (last_texels) {
      project_texels_band4(octahedral_projection(formats::kGBufferSide), radiance.data(), fresh4[i].data());
      sh_band4_window(fresh[i][passes - 1], fresh4[i].data());
    }
  };
  if (settings_.threads <= 1 || take < 2) {
    for (std::size_t i = 0; i < take; ++i) relight(i);
  } else {
    std::vector<std::thread> workers;
    for (int t = 0; t < settings_.threads; ++t)
      workers.emplace_back([&, t] {
        for (std::size_t i = std::size_t(t); i < take; i += std::size_t(settings_.threads)) relight(i);
      });
    for (std::thread& w : workers) w.join();
  }
  for (std::size_t i = 0; i < take; ++i) {
    for (std::size_t k = 0; k < passes; ++k) pass_sh_[k][order[i]] = fresh[i][k];
    if (has_band4_[order[i]]) band4_[order[i]] = fresh4[i];
    age_[order[i]] = 0;
    relight_count_[order[i]] += 1;
    out.relit_positions.push_back(slots_.slots[order[i]].position);
  }
  out.relit = take;
  for (std::size_t k = 0; k < passes; ++k) apply_hanging_probes(slots_, pass_sh_[k]);
  apply_hanging_probes(slots_, band4_);
  // 4. Blend towards the last pass, and publish what moved.
  std::vector<bool> moved(n, false);
  const float step = settings_.blend_seconds > 0 ? float(dt / double(settings_.blend_seconds)) : 1.0f;
  for (std::size_t s = 0; s < n; ++s) {
    const Sh9Rgb& target = pass_sh_[passes - 1][s];
    if (!same_sh(target, to_[s]) || !same_band4(band4_[s], to4_[s])) {
      from_[s] = shown_[s];
      to_[s] = target;
      from4_[s] = shown4_[s];
      to4_[s] = band4_[s];
      blend_[s] = 0;
    }
    if (blend_[s] >= 1) continue;
    blend_[s] = std::min(1.0f, blend_[s] + step);
    Sh9Rgb next;
    Band4 next4;
    if (blend_[s] >= 1) {
      next = to_[s];
      next4 = to4_[s];
    } else {
      for (int c = 0; c < kShCoefficients; ++c)
        for (int k = 0; k < 3; ++k)
          next.c[std::size_t(c)][std::size_t(k)] = from_[s].c[std::size_t(c)][std::size_t(k)] +
                                                  (to_[s].c[std::size_t(c)][std::size_t(k)] - from_[s].c[std::size_t(c)][std::size_t(k)]) * blend_[s];
      for (std::size_t c = 0; c < next4.size(); ++c) next4[c] = from4_[s][c] + (to4_[s][c] - from4_[s][c]) * blend_[s];
    }
    moved[s] = !same_sh(next, shown_[s]) || !same_band4(next4, shown4_[s]);
    shown_[s] = next;
    shown4_[s] = next4;
    if (blend_[s] < 1) ++out.blending;
  }
  std::map<const LoadedChunk*, RelitSh> publish;
  std::map<const LoadedChunk*, RelitBand4> publish4;
  for (const auto& [coord, chunk] : seen_->chunks) {
    const std::vector<std::uint32_t>& of = slots_.slot_of_probe.at(chunk.get());
    if (std::none_of(of.begin(), of.end(), [&](std::uint32_t s) { return bool(moved[s]); })) continue;
    auto sh = std::make_shared<std::vector<formats::ProbeSh>>(of.size());
    for (std::size_t i = 0; i < of.size(); ++i) (*sh)[i] = encode_sh(shown_[of[i]]);
    publish[chunk.get()] = std::move(sh);
    if (chunk->view.sh_band4.size() == of.size() && !of.empty()) {
      auto rows = std::make_shared<std::vector<formats::ProbeShBand4>>(of.size());
      for (std::size_t i = 0; i < of.size(); ++i)
        std::copy(shown4_[of[i]].begin(), shown4_[of[i]].end(), (*rows)[i].luminance_coeff);
      publish4[chunk.get()] = std::move(rows);
    }
  }
  out.published_chunks = publish.size();
  if (!publish.empty()) world_.publish_relit_sh(publish, publish4);
  return out;
}

}  // namespace probeforge::runtime
