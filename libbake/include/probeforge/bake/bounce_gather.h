// Bounce light gathered at a G-buffer texel's own surface hits (settings
// `bounce_gather_rays_per_texel`), against the one mean hit its G-buffer keeps.
//
// A far texel spans metres of surface (a 16 x 16 map's texel is ~13 degrees: 7 m at 30 m),
// and the light those surfaces receive from their neighbours is heavy-tailed: a patch by a
// lamp is tens of times brighter than the rest. Read at the texel's mean hit (the centre
// direction at the mean depth, with the mean normal) it is the light of a typical point, not
// the mean: on oa_bases3 the second bounce of texels beyond 30 m read 0.43 of the mean over
// their hits, and where the mean hit falls inside a wall, 0. Gathering asks for the bounce
// light at k x k rays stratified in the texel, each at its own hit and normal, and averages.
//
// The runtime relighter has no scene to trace and reads the mean hit. So the bake gathers
// once, after lighting the probes at the mean hits: each texel's gathered over mean-hit
// bounce light (luminance) becomes a factor on its mean hit (PROBE_BOUNCE_SCALE,
// formats/FORMAT.md), and every pass is lit again with the factors, as the relighter lights
// it (probe_lighting.h, libruntime's probe_relighter.h).
#pragma once

#include "probeforge/bake/probe_capture.h"
#include "probeforge/runtime/probe_relight.h"

namespace probeforge::bake {

// The mean of `irradiance` over the hits of k x k rays from `probe`, stratified in octahedral
// texel `texel` of a side x side map (ray (sx, sy) through the point (i + (sx + 0.5) / k,
// j + (sy + 0.5) / k) of the texel's square): each ray that hits a front face, or either
// face of a double-sided triangle, asks at its hit moved 5 mm off the surface, with the
// normal facing the ray; rays that escape or meet a back face are left out, as the texel's
// sky fraction and the G-buffer's back-face rule already account for them. False when no ray
// hits (the caller keeps its mean-hit value).
bool gather_bounce_irradiance(const RayScene& rays, const Vec3d& probe, int texel, int side, int k,
                              const runtime::GiIrradiance& irradiance, runtime::Rgb& out);

}  // namespace probeforge::bake
