// Lamp photons: where each point and spot light's light first lands, for the capture's
// second way of finding a lamp's light in a probe's texels (probe_capture.h).
//
// Why: a probe sees a lamp's light as the surfaces it lights, and a lamp close to a wall
// lights a small hot spot far brighter than the rest (inverse square). A probe's G-buffer
// rays find such a spot rarely when it is far away, and count it thousands of times over
// when they do: unbiased, but heavy-tailed, so most probes read the lamp too dark and a
// few far too bright (oa_bases3's open arena, 40 m from its lamps: 0.5 to 0.8 of the
// reference, and single probes 2 to 6 times it; README). Photons sample the same light
// from the lamp's side, in proportion to where it lands. The capture connects each probe
// to the photons it can see (one shadow ray each) and weights both estimates by the
// balance heuristic, from the densities below, so that each covers what it samples well:
// photons the hot spots, G-buffer rays the surfaces close to the probe.
//
// Photons leave each lamp in directions stratified over the sphere (uniform density
// 1 / (4 pi) per photon), with a seed of their own: the same for every probe, chunk and
// thread count.
#pragma once

#include <cmath>
#include <cstdint>
#include <vector>

#include "probeforge/bake/probe_capture.h"
#include "probeforge/bake/scene.h"

namespace probeforge::bake {

struct LampPhoton {
  Vec3d position{0, 0, 0};  // world, on the surface
  Vec3f normal{0, 0, 0};    // unit, facing the lamp
  float albedo_luminance = 0;
  std::uint32_t lamp = 0;   // index into the lamps traced
  // The photon's share of its lamp's reflected light per unit intensity:
  // local_light_factor() at the position over lamp_photon_density() there (m^2 W/m^2 per W/sr).
  float flux = 0;
  float density = 0;        // lamp_photon_density() at the position
};

struct LampPhotons {
  std::vector<LampPhoton> photons;
  std::vector<std::uint32_t> per_lamp;  // photons emitted per lamp, hits and misses
  // Per lamp, the box of every photon ray, lamp to hit (or to where a miss leaves the
  // scene's bounds): a probe that casts a shadow ray to any of a lamp's photons (every
  // photon whose surface faces it and whose direction holds a texel with hits, near or far)
  // depends on the geometry there (CapturedProbe::reach_min); one that faces none does not.
  std::vector<Vec3d> reach_min, reach_max;
};

// Photons per square metre of surface at y (normal n facing the lamp) when `emitted`
// photons leave the lamp uniformly over the sphere: emitted cos / (4 pi r^2); 0 behind.
inline double lamp_photon_density(const runtime::LocalLight& l, const Vec3d& y, const Vec3f& n, std::uint32_t emitted) {
  const double d[3] = {l.position[0] - y[0], l.position[1] - y[1], l.position[2] - y[2]};
  const double d2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
  if (!(d2 > 0)) return 0;
  const double c = (n[0] * d[0] + n[1] * d[1] + n[2] * d[2]) / std::sqrt(d2);
  return c > 0 ? double(emitted) * c / (4 * 3.14159265358979323846 * d2) : 0;
}

// `per_lamp` photons from each lamp (0: none at all).
LampPhotons trace_lamp_photons(const RayScene& rays, const Scene& scene, const std::vector<runtime::LocalLight>& lamps,
                               int per_lamp);

}  // namespace probeforge::bake
