// The runtime relighter (the talk's "Probe Relight Prioritization" and "Probe Relighting"):
// when lights change, the resident probes are relit from their stored G-buffers with the
// bake's own lighting code, a budget of probes per update, oldest first, and the new SH is
// blended in over time.
//
// - Ages: every probe has an age; each area of interest adds age_per_second * dt to the
//   probes it covers (camera and region: within radius_m of its centre; background: every
//   resident probe). With none given, one background at 1 per second. update() relights the
//   probes_per_update oldest (ties by slot order, so runs are deterministic) and resets
//   their age.
// - Bounces: a probe keeps its SH after each bounce pass (0 .. bounces). Relighting it
//   recomputes every pass from the other probes' previous pass as they stood before this
//   update (the bake's pass k reads pass k - 1), and hanging probes take their coarse
//   face's mean after every update (probe_slots.h). So once every probe has been relit
//   bounces + 1 times with the same lights, the SH equals a fresh bake with those lights
//   (up to float rounding; the test asks for 1e-3 relative). Probes start from the baked SH
//   at every pass.
// - Blending: a probe's published SH moves linearly from what was published to its new
//   SH over blend_seconds of update() time (0: at once).
// - Publishing: each update publishes the SH of the chunks whose probes changed through
//   ProbeWorld::publish_relit_sh, so samplers on any thread see it with their next snapshot;
//   for chunks baked with band 4 (settings sh_band4), their band 4 with it, projected from
//   the last pass's texels and windowed as the bake does, blended as the SH is.
// - Streaming: chunks loaded since the last update join (their probes start at the age
//   new_chunk_age, so with changed lights they are relit first); chunks gone are dropped.
//
// What relighting cannot change: the G-buffer's sun visibility and PROBE_SUN_LIGHT (each
// texel's sun light, which the relighter uses where a chunk has it) are for the baked sun
// direction, so a new sun direction needs a rebake (a new colour or irradiance does not);
// lights are the runtime LightSet (probe_relight.h). Bounce light is read at each texel's
// mean hit, times the texel's PROBE_BOUNCE_SCALE factor where the bake measured one (with
// `bounce_gather_rays_per_texel`, libbake's bounce_gather.h, from rays the relighter cannot
// trace): the factors stay as the bake's lights left them, so with new lights they are an
// estimate, and with the baked lights the relighter reproduces the bake.
//
// Threading: update() and the setters from one thread at a time; sampling from any thread.
#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <vector>

#include "probeforge/runtime/probe_relight.h"
#include "probeforge/runtime/probe_slots.h"
#include "probeforge/runtime/probe_world.h"

namespace probeforge::runtime {

struct AreaOfInterest {
  enum class Kind : std::uint8_t { camera, region, background };
  Kind kind = Kind::background;
  Vec3 center{0, 0, 0};
  double radius_m = 32;
  float age_per_second = 1;
};

struct RelighterSettings {
  int probes_per_update = 256;
  float blend_seconds = 0.25f;
  int bounces = 2;              // as the bake's settings: the passes a probe keeps
  float new_chunk_age = 1e6f;   // the age probes of a newly resident chunk start with
  int threads = 1;              // for the relight of one update's probes (results do not depend on it)
};

struct RelightUpdate {
  std::size_t relit = 0;       // probes relit by this update
  std::size_t blending = 0;    // probes whose published SH is still moving
  std::size_t probes = 0;      // distinct resident probes
  std::size_t published_chunks = 0;
  std::vector<Vec3> relit_positions;  // where the relit probes are, oldest first
};

class ProbeRelighter {
 public:
  explicit ProbeRelighter(ProbeWorld& world, RelighterSettings settings = {});

  void set_lights(const LightSet& lights);
  void set_areas_of_interest(std::vector<AreaOfInterest> areas);
  RelightUpdate update(double dt_seconds);

  // Relight counts so far per probe, the smallest over resident relightable probes (so a
  // caller knows when every probe has been relit bounces + 1 times).
  std::uint32_t min_relight_count() const;

 private:
  void sync_with_world();

  ProbeWorld& world_;
  RelighterSettings settings_;
  LightSet lights_;
  std::vector<AreaOfInterest> areas_;
  std::shared_ptr<const WorldSnapshot> seen_;  // the snapshot slots_ describes
  ProbeSlots slots_;
  std::vector<bool> relightable_;                // not a hanging probe
  std::vector<std::vector<Sh9Rgb>> pass_sh_;     // [pass][slot]
  std::vector<float> age_;
  std::vector<std::uint32_t> relight_count_;
  std::vector<Sh9Rgb> from_, to_, shown_;
  std::vector<float> blend_;                     // 1 when settled
  // Band 4 (PROBE_SH_BAND4), for probes of chunks that have it: the last pass's, and its
  // blend alongside the SH's.
  using Band4 = std::array<float, 9>;
  std::vector<bool> has_band4_;
  std::vector<Band4> band4_, from4_, to4_, shown4_;
};

}  // namespace probeforge::runtime
