#include "probeforge/bake/probe_capture.h"

#include <embree3/rtcore.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include "probeforge/bake/error.h"
#include "probeforge/bake/lamp_photons.h"
#include "probeforge/runtime/octahedral_projection.h"
#include "probeforge/formats/half.h"
#include "probeforge/formats/octahedral.h"
#include "parallel_for.h"
#include "transform.h"

namespace probeforge::bake {

namespace fmt = probeforge::formats;

struct RayScene::Impl {
  RTCDevice device = nullptr;
  RTCScene all = nullptr;     // every triangle
  RTCScene opaque = nullptr;  // without water (== all when the scene has no water)
  Vec3d origin{0, 0, 0};      // Embree coordinates are float, relative to this
  std::vector<Vec3f> normal;  // per triangle, unit, counter-clockwise front
  std::vector<std::uint32_t> material;
  std::vector<std::uint8_t> is_water;
  std::vector<std::uint32_t> opaque_to_triangle;  // primID in `opaque` -> triangle
  const Scene* scene = nullptr;
  Vec3f bounds_lo{0, 0, 0}, bounds_hi{0, 0, 0};  // the scene's box relative to origin, a little wider
};

namespace {

constexpr float kFarDepthM = 65504.0f;  // binary16 max: "no hit"
constexpr float kRayNearM = 1e-4f;

RTCScene build_bvh(RTCDevice device, const Scene& s, const Vec3d& origin, const std::vector<std::uint32_t>& tris) {
  RTCScene scene = rtcNewScene(device);
  rtcSetSceneFlags(scene, RTC_SCENE_FLAG_ROBUST);
  rtcSetSceneBuildQuality(scene, RTC_BUILD_QUALITY_HIGH);
  RTCGeometry g = rtcNewGeometry(device, RTC_GEOMETRY_TYPE_TRIANGLE);
  auto* vb = static_cast<float*>(
      rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, 3 * sizeof(float), tris.size() * 3));
  auto* ib = static_cast<unsigned*>(
      rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, 3 * sizeof(unsigned), tris.size()));
  if (!vb || !ib) throw Error("Embree could not allocate the scene buffers");
  for (std::size_t t = 0; t < tris.size(); ++t)
    for (int k = 0; k < 3; ++k) {
      const Vec3d& p = s.positions[s.triangles[tris[t]][k]];
      for (int a = 0; a < 3; ++a) vb[(t * 3 + k) * 3 + a] = float(p[a] - origin[a]);
      ib[t * 3 + k] = unsigned(t * 3 + k);
    }
  rtcCommitGeometry(g);
  rtcAttachGeometry(scene, g);
  rtcReleaseGeometry(g);
  rtcCommitScene(scene);
  if (rtcGetDeviceError(device) != RTC_ERROR_NONE) throw Error("Embree could not build the scene");
  return scene;
}

// splitmix64: a tiny, well-mixed generator; one stream per probe.
struct Rng {
  std::uint64_t state;
  std::uint64_t next() {
    std::uint64_t z = (state += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  }
  float uniform() { return float(next() >> 40) * (1.0f / 16777216.0f); }  // [0, 1)
};

struct RayHit {
  float t = 0;                 // distance; meaningful when hit
  std::uint32_t triangle = 0;  // scene triangle index
  float u = 0, v = 0;          // barycentrics of vertices 1 and 2
  bool hit = false;
};

// Lane k of a packet: an unbounded ray from org along dir.
void set_packet_ray(RTCRay16& r, std::size_t k, const Vec3f& org, const Vec3f& dir) {
  r.org_x[k] = org[0];
  r.org_y[k] = org[1];
  r.org_z[k] = org[2];
  r.dir_x[k] = dir[0];
  r.dir_y[k] = dir[1];
  r.dir_z[k] = dir[2];
  r.tnear[k] = kRayNearM;
  r.tfar[k] = std::numeric_limits<float>::infinity();
  r.time[k] = 0;
  r.mask[k] = 0xFFFFFFFFu;
  r.id[k] = unsigned(k);
  r.flags[k] = 0;
}

// The box around the ray segments one probe's capture casts (CapturedProbe::reach_min),
// kept per thread: capture_probes() runs each probe on one thread from start to end, and
// every ray goes through trace(), occluded() or the short lift rays, which add to it.
struct RayReach {
  bool on = false;
  Vec3f lo{0, 0, 0}, hi{0, 0, 0};
  Vec3f bounds_lo{0, 0, 0}, bounds_hi{0, 0, 0};
  void add(const Vec3f& p) {
    for (int a = 0; a < 3; ++a) {
      lo[a] = std::min(lo[a], p[a]);
      hi[a] = std::max(hi[a], p[a]);
    }
  }
  // The segment from o along unit d up to t, or to where it leaves the scene's bounds (no
  // geometry lies beyond them).
  void add_ray(const Vec3f& o, const Vec3f& d, float t) {
    if (!on) return;
    float exit = t;
    if (!(t < std::numeric_limits<float>::infinity()))  // a miss: to the bounds (a hit ends before them)
      for (int a = 0; a < 3; ++a) {
        if (d[a] > 0) exit = std::min(exit, (bounds_hi[a] - o[a]) / d[a]);
        else if (d[a] < 0) exit = std::min(exit, (bounds_lo[a] - o[a]) / d[a]);
      }
    exit = std::max(exit, 0.0f);
    add(o);
    add({o[0] + d[0] * exit, o[1] + d[1] * exit, o[2] + d[2] * exit});
  }
};
thread_local RayReach tls_reach;

// Traces dirs from one origin in packets of 16.
void trace(RTCScene scene, const std::vector<std::uint32_t>* prim_map, const Vec3f& org, const Vec3f* dirs,
           std::size_t count, RayHit* out) {
  RTCIntersectContext ctx;
  rtcInitIntersectContext(&ctx);
  alignas(64) RTCRayHit16 rh;
  alignas(64) int valid[16];
  for (std::size_t base = 0; base < count; base += 16) {
    const std::size_t n = std::min<std::size_t>(16, count - base);
    for (std::size_t k = 0; k < 16; ++k) {
      const bool on = k < n;
      valid[k] = on ? -1 : 0;
      set_packet_ray(rh.ray, k, org, on ? dirs[base + k] : Vec3f{0, 1, 0});
      rh.hit.geomID[k] = RTC_INVALID_GEOMETRY_ID;
      rh.hit.primID[k] = RTC_INVALID_GEOMETRY_ID;
    }
    rtcIntersect16(valid, scene, &ctx, &rh);
    for (std::size_t k = 0; k < n; ++k) {
      RayHit& h = out[base + k];
      h.hit = rh.hit.geomID[k] != RTC_INVALID_GEOMETRY_ID;
      tls_reach.add_ray(org, dirs[base + k], h.hit ? rh.ray.tfar[k] : std::numeric_limits<float>::infinity());
      if (!h.hit) continue;
      h.t = rh.ray.tfar[k];
      h.triangle = prim_map ? (*prim_map)[rh.hit.primID[k]] : rh.hit.primID[k];
      h.u = rh.hit.u[k];
      h.v = rh.hit.v[k];
    }
  }
}

// Shadow rays in packets of 16: ray i from orgs[i] along unit dirs[i * dir_step] (one
// direction for all with dir_step 0) up to tfars[i] (unbounded when tfars is null);
// visible[i] = 1 when nothing is in between.
void occluded(RTCScene scene, const Vec3f* orgs, const Vec3f* dirs, std::size_t dir_step, const float* tfars,
              std::size_t count, std::uint8_t* visible) {
  RTCIntersectContext ctx;
  rtcInitIntersectContext(&ctx);
  alignas(64) RTCRay16 r;
  alignas(64) int valid[16];
  for (std::size_t base = 0; base < count; base += 16) {
    const std::size_t n = std::min<std::size_t>(16, count - base);
    for (std::size_t k = 0; k < 16; ++k) {
      const bool on = k < n;
      valid[k] = on ? -1 : 0;
      set_packet_ray(r, k, on ? orgs[base + k] : Vec3f{0, 0, 0}, on ? dirs[(base + k) * dir_step] : Vec3f{0, 1, 0});
      if (on && tfars) r.tfar[k] = tfars[base + k];
      if (on)
        tls_reach.add_ray(orgs[base + k], dirs[(base + k) * dir_step],
                          tfars ? tfars[base + k] : std::numeric_limits<float>::infinity());
    }
    rtcOccluded16(valid, scene, &ctx, &r);
    for (std::size_t k = 0; k < n; ++k) visible[base + k] = r.tfar[k] >= 0.0f;  // -inf when occluded
  }
}

// Stratified directions for every texel of an n x n octahedral map, texel after texel.
void texel_directions(int n, int per_texel, Rng& rng, std::vector<Vec3f>& out) {
  const int side = int(std::lround(std::sqrt(double(per_texel))));
  out.resize(std::size_t(n) * std::size_t(n) * std::size_t(per_texel));
  std::size_t r = 0;
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i)
      for (int sy = 0; sy < side; ++sy)
        for (int sx = 0; sx < side; ++sx) {
          const float fu = float(i) + (float(sx) + rng.uniform()) / float(side);
          const float fv = float(j) + (float(sy) + rng.uniform()) / float(side);
          out[r++] = fmt::octahedral_decode(fmt::octahedral_coord(fu, fv, n));
        }
}

float srgb_to_linear(std::uint8_t c) {
  const float s = float(c) / 255.0f;
  return s <= 0.04045f ? s / 12.92f : std::pow((s + 0.055f) / 1.055f, 2.4f);
}

Vec3f albedo_at(const Scene& s, std::uint32_t tri, float u, float v) {
  const Material& m = s.materials[s.primitives[s.triangle_primitive[tri]].material];
  Vec3f c{m.base_color[0], m.base_color[1], m.base_color[2]};
  if (m.base_color_texture >= 0) {
    const Texture& tex = s.textures[std::size_t(m.base_color_texture)];
    const auto& t = s.triangles[tri];
    const float w = 1.0f - u - v;
    float tu = w * s.uvs[t[0]][0] + u * s.uvs[t[1]][0] + v * s.uvs[t[2]][0];
    float tv = w * s.uvs[t[0]][1] + u * s.uvs[t[1]][1] + v * s.uvs[t[2]][1];
    tu -= std::floor(tu);
    tv -= std::floor(tv);
    const int x = std::min(tex.width - 1, int(tu * float(tex.width)));
    const int y = std::min(tex.height - 1, int(tv * float(tex.height)));
    const std::uint8_t* px = &tex.rgba8[(std::size_t(y) * std::size_t(tex.width) + std::size_t(x)) * 4];
    for (int k = 0; k < 3; ++k) c[k] *= srgb_to_linear(px[k]);
  }
  for (float& x : c) x = std::clamp(x, 0.0f, 1.0f);
  return c;
}

bool double_sided(const Scene& s, std::uint32_t tri) {
  return s.materials[s.primitives[s.triangle_primitive[tri]].material].double_sided;
}

std::uint8_t unorm8(float x) { return std::uint8_t(std::lround(std::clamp(x, 0.0f, 1.0f) * 255.0f)); }

std::uint16_t rgb565(const Vec3f& c) {
  const auto q = [](float x, int bits) { return std::uint16_t(std::lround(std::clamp(x, 0.0f, 1.0f) * float((1 << bits) - 1))); };
  return std::uint16_t((q(c[0], 5) << 11) | (q(c[1], 6) << 5) | q(c[2], 5));
}

float dot3(const Vec3f& a, const Vec3f& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }

// Fraction of rays from `org` that hit a back face (of a single-sided material).
float backface_fraction(const RayScene::Impl& rs, const Vec3f& org, const std::vector<Vec3f>& dirs,
                        std::vector<RayHit>& hits) {
  hits.resize(dirs.size());
  trace(rs.all, nullptr, org, dirs.data(), dirs.size(), hits.data());
  std::size_t back = 0;
  for (std::size_t r = 0; r < dirs.size(); ++r)
    if (hits[r].hit && !double_sided(*rs.scene, hits[r].triangle) && dot3(dirs[r], rs.normal[hits[r].triangle]) > 0)
      ++back;
  return float(back) / float(dirs.size());
}

struct Scratch {
  std::vector<Vec3f> dirs, test_dirs, sun_orgs;
  std::vector<RayHit> hits, test_hits;
  std::vector<std::uint8_t> sun_visible;
  std::vector<std::size_t> sun_ray_of;
  // Local light shadow rays, and per (texel, light) the sum of the factors that got through.
  std::vector<Vec3f> shadow_orgs, shadow_dirs;
  std::vector<float> shadow_tfar;
  std::vector<std::uint32_t> shadow_slot;
  std::vector<float> shadow_factor;
  std::vector<std::uint8_t> shadow_visible;
  std::vector<double> light_sum;
  std::vector<std::uint32_t> texel_hits;
  std::vector<std::size_t> front;
  std::vector<Vec3f> front_points, front_normals;  // a texel's front hits, just off the surface
  std::vector<runtime::Vec3> front_world;          // and on it, in world coordinates
  std::vector<float> front_factor;                 // and one lamp's factor at each
  std::vector<double> front_eye_density;           // G-buffer rays per square metre at each
  std::vector<std::uint8_t> lamps_connected;       // per lamp: a photon of it got a shadow ray
};

// The G-buffer rays' density per square metre of a surface seen in direction w at squared
// distance d2 with cos_y at the surface, for the balance heuristic against lamp photons: the
// rays per unit of octahedral square area over |w|_1^3 (per steradian) times cos_y / d2.
// Both sides of the heuristic (the hits' weights and the photons') must use this one.
double gbuffer_ray_density(double rays_per_uv, const Vec3f& w, double cos_y, double d2) {
  const double l1 = double(std::fabs(w[0]) + std::fabs(w[1]) + std::fabs(w[2]));
  return rays_per_uv / (l1 * l1 * l1) * cos_y / d2;
}

// The light the probe at org sees from each lamp photon it can see, into the light sums of
// the texel holding the photon's direction, weighted against the G-buffer rays by the
// balance heuristic (lamp_photons.h); the shadow rays join the lamps' batch. A texel stores
// its light as (1 - sky) x albedo / pi x factor x intensity and enters the SH by its solid
// angle, so a photon seen at distance d with cos_y at its surface adds
//   weight x flux x (photon albedo / texel albedo) x cos_y / d^2 / ((1 - sky) x solid angle)
// to the texel's factor. Texels the G-buffer found empty, or black, cannot hold it.
//
// Every photon facing the probe casts its shadow ray, however far it lies beyond what the
// texel's rays hit: a texel spans metres at a distance, and the sliver of it that looks
// through a gap at a far wall is where a lamp's hot spot hides from its 16 rays. (A cutoff
// at 1.25 x the texel's farthest hit skipped those: oa_bases3's worst free-space point read
// 0.58 of the reference; README.)
void connect_lamp_photons(const RayScene::Impl& rs, const Vec3f& org, const LampPhotons& photons,
                          const fmt::ProbeGBuffer& gbuffer, double rays_per_uv, Scratch& s) {
  const int n = fmt::kGBufferSide;
  const std::size_t lights = photons.per_lamp.size();
  const runtime::OctahedralProjection& table = runtime::octahedral_projection(n);
  float holds[fmt::kGBufferSide * fmt::kGBufferSide];
  for (int t = 0; t < n * n; ++t) {
    // What one unit of photon light is in this texel's factor: 1 / ((1 - sky) albedo solid angle).
    const fmt::GBufferTexel& g = gbuffer.texel[t];
    const float covered = 1.0f - float(g.sky_visibility) / 255.0f;
    const float albedo = 0.2126f * float((g.albedo_rgb565 >> 11) & 31) / 31.0f + 0.7152f * float((g.albedo_rgb565 >> 5) & 63) / 63.0f +
                         0.0722f * float(g.albedo_rgb565 & 31) / 31.0f;
    const double denom = double(covered) * double(albedo) * table.solid_angle[std::size_t(t)];
    holds[t] = s.texel_hits[std::size_t(t)] > 0 && denom > 0 ? float(1.0 / denom) : 0.0f;
  }
  const Vec3d o{rs.origin[0] + double(org[0]), rs.origin[1] + double(org[1]), rs.origin[2] + double(org[2])};
  s.lamps_connected.assign(lights, 0);
  std::uint8_t* connected = s.lamps_connected.data();
  for (const LampPhoton& p : photons.photons) {
    const double d[3] = {p.position[0] - o[0], p.position[1] - o[1], p.position[2] - o[2]};
    const double d2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
    if (!(d2 > 1e-6)) continue;
    const double dist = std::sqrt(d2);
    const double cos_y = -(p.normal[0] * d[0] + p.normal[1] * d[1] + p.normal[2] * d[2]) / dist;
    if (!(cos_y > 0)) continue;  // the photon's surface faces away from the probe
    const Vec3f w{float(d[0] / dist), float(d[1] / dist), float(d[2] / dist)};
    const std::array<int, 2> ij = fmt::octahedral_texel(w, n);
    const int t = ij[1] * n + ij[0];
    if (!(holds[t] > 0)) continue;
    const double eye = gbuffer_ray_density(rays_per_uv, w, cos_y, d2), light = double(p.density);
    const double add = light / (eye + light) * double(p.flux) * double(p.albedo_luminance) * cos_y / d2 * double(holds[t]);
    if (!(add > 0) || !std::isfinite(add)) continue;
    s.shadow_orgs.push_back(org);
    s.shadow_dirs.push_back(w);
    s.shadow_tfar.push_back(float(dist * (1 - 1e-5)) - 2e-3f);
    s.shadow_slot.push_back(std::uint32_t(std::size_t(t) * lights + p.lamp));
    s.shadow_factor.push_back(float(add));
    if (!connected[p.lamp] && tls_reach.on) {
      connected[p.lamp] = 1;
      for (const Vec3d* corner : {&photons.reach_min[p.lamp], &photons.reach_max[p.lamp]})
        tls_reach.add({float((*corner)[0] - rs.origin[0]), float((*corner)[1] - rs.origin[1]), float((*corner)[2] - rs.origin[2])});
    }
  }
}

// The capture's light_factors for one probe at org (see CapturedProbe::light_factors).
void trace_light_factors(const RayScene::Impl& rs, const Vec3f& org, const CaptureOptions& opt, Rng& rng, Scratch& s,
                         CapturedProbe& out, CaptureStats& stats) {
  out.light_factors.clear();
  const std::size_t lights = opt.local_lights.size();
  if (lights == 0) return;
  const int n = fmt::kGBufferSide, per = opt.quality.gbuffer_rays_per_texel;
  const std::size_t want = std::size_t(std::max(1, opt.quality.light_shadow_rays_per_texel));
  const LampPhotons* photons = opt.lamp_photons && opt.lamp_photons->per_lamp.size() == lights ? opt.lamp_photons : nullptr;
  // G-buffer rays per unit of octahedral square area (the square is [-1, 1]^2, 4 in all):
  // the rays' density per steradian is this times |p|^3 = 1 / |w|_1^3, p the direction's
  // point on the octahedron (the map is linear onto each face; dp/du x dp/dv . p = 1).
  const double rays_per_uv = double(per) * double(n * n) / 4.0;
  s.shadow_orgs.clear();
  s.shadow_dirs.clear();
  s.shadow_tfar.clear();
  s.shadow_slot.clear();
  s.shadow_factor.clear();
  s.light_sum.assign(std::size_t(n * n) * lights, 0.0);
  s.texel_hits.assign(std::size_t(n * n), 0);
  // Each texel's light from a lamp is the mean over its front hits of the lamp's factor
  // times visibility. The factor is cheap and every hit gets it; only the shadow rays are
  // few: light_shadow_rays_per_texel of them go to hits picked in proportion to their
  // factors (systematic sampling along the running sum, one random offset per texel and
  // lamp), each counting (sum of factors) / rays if it gets through. Unbiased, and the
  // inverse-square hot spot of a lamp close to a wall, one hit in sixteen holding most of
  // the texel's light, no longer rests on whether a random pick found it (uniform picks read
  // oa_bases3's probes 7.0% off in the median, these 4.3% or less; README). A texel whose
  // lit hits are no more than the rays tests each of them once: the exact mean.
  for (int texel = 0; texel < n * n; ++texel) {
    s.front.clear();
    for (int r = texel * per; r < (texel + 1) * per; ++r) {
      const RayHit& h = s.hits[std::size_t(r)];
      if (h.hit && (double_sided(*rs.scene, h.triangle) || dot3(s.dirs[std::size_t(r)], rs.normal[h.triangle]) <= 0))
        s.front.push_back(std::size_t(r));
    }
    const std::size_t k_rays = s.front.size();
    s.texel_hits[std::size_t(texel)] = std::uint32_t(k_rays);
    s.front_points.resize(k_rays);
    s.front_normals.resize(k_rays);
    s.front_world.resize(k_rays);
    s.front_eye_density.resize(k_rays);
    for (std::size_t j = 0; j < k_rays; ++j) {
      const std::size_t r = s.front[j];
      const RayHit& h = s.hits[r];
      Vec3f nrm = rs.normal[h.triangle];
      if (dot3(s.dirs[r], nrm) > 0) nrm = {-nrm[0], -nrm[1], -nrm[2]};
      s.front_normals[j] = nrm;
      // The G-buffer rays' density at this hit, per square metre of surface (for the balance
      // heuristic against lamp photons): per steradian times cos / t^2.
      s.front_eye_density[j] =
          gbuffer_ray_density(rays_per_uv, s.dirs[r], std::fabs(double(dot3(s.dirs[r], nrm))), double(h.t) * double(h.t));
      s.front_points[j] = {org[0] + s.dirs[r][0] * h.t + nrm[0] * 1e-3f, org[1] + s.dirs[r][1] * h.t + nrm[1] * 1e-3f,
                           org[2] + s.dirs[r][2] * h.t + nrm[2] * 1e-3f};
      // The hit itself, where the lamps' factors are taken (once here, not once a lamp).
      const Vec3f& w = s.dirs[r];
      s.front_world[j] = {rs.origin[0] + double(org[0] + w[0] * h.t), rs.origin[1] + double(org[1] + w[1] * h.t),
                          rs.origin[2] + double(org[2] + w[2] * h.t)};
    }
    for (std::size_t l = 0; l < lights; ++l) {
      const float u = rng.uniform();  // drawn for every texel and lamp, so the stream does not depend on the hits
      if (k_rays == 0) continue;
      const runtime::LocalLight& light = opt.local_lights[l];
      s.front_factor.resize(k_rays);
      double total = 0;
      std::size_t lit = 0;
      for (std::size_t j = 0; j < k_rays; ++j) {
        // The factor at the hit itself, as the reference and the photons take it (the shadow
        // ray leaves 1 mm off it): for a lamp 3 cm above a floor the offset alone read the
        // floor's grazing light 3% dark.
        const Vec3f& nn = s.front_normals[j];
        const runtime::Vec3& world = s.front_world[j];
        float f = runtime::local_light_factor(light, world, nn);  // 0: out of range or cone, or facing away
        if (f > 0 && photons) {  // the balance heuristic against the lamp's photons
          // Without a range window or a cone the factor is cos / r^2, and so is the photon
          // density but for emitted / (4 pi).
          const double light_density = light.range_m <= 0 && !light.spot
                                           ? double(photons->per_lamp[l]) / (4 * 3.14159265358979323846) * double(f)
                                           : lamp_photon_density(light, world, s.front_normals[j], photons->per_lamp[l]);
          const double eye = s.front_eye_density[j];
          if (eye + light_density > 0) f = float(double(f) * eye / (eye + light_density));
        }
        s.front_factor[j] = f > 0 ? f : 0.0f;
        total += s.front_factor[j];
        lit += f > 0;
      }
      if (!(total > 0)) continue;
      const std::uint32_t slot = std::uint32_t(std::size_t(texel) * lights + l);
      const double per_hit = 1.0 / double(k_rays);
      auto shadow_ray = [&](std::size_t j, double weight) {
        const Vec3f& x = s.front_points[j];
        const Vec3f d{float(light.position[0] - (rs.origin[0] + double(x[0]))), float(light.position[1] - (rs.origin[1] + double(x[1]))),
                      float(light.position[2] - (rs.origin[2] + double(x[2])))};
        const float dist = std::sqrt(dot3(d, d));
        if (dist <= 2e-3f) {  // the light on the surface: nothing can be in between
          s.light_sum[slot] += weight;
          return;
        }
        s.shadow_orgs.push_back(x);
        s.shadow_dirs.push_back({d[0] / dist, d[1] / dist, d[2] / dist});
        s.shadow_tfar.push_back(dist - 2e-3f);
        s.shadow_slot.push_back(slot);
        s.shadow_factor.push_back(float(weight));
      };
      if (lit <= want) {
        for (std::size_t j = 0; j < k_rays; ++j)
          if (s.front_factor[j] > 0) shadow_ray(j, double(s.front_factor[j]) * per_hit);
        continue;
      }
      const double step = total / double(want), weight = step * per_hit;
      double next = (double(u) < 1.0 ? double(u) : 0.0) * step, running = 0;
      std::size_t j = 0;
      for (std::size_t m = 0; m < want; ++m, next += step) {
        while (j + 1 < k_rays && running + double(s.front_factor[j]) <= next) running += double(s.front_factor[j++]);
        std::size_t pick = j;  // unlit only at the end, past the sum by rounding: the last lit hit then
        while (s.front_factor[pick] == 0.0f && pick > 0) --pick;
        shadow_ray(pick, weight);
      }
    }
  }
  if (photons) connect_lamp_photons(rs, org, *photons, out.gbuffer, rays_per_uv, s);
  s.shadow_visible.resize(s.shadow_orgs.size());
  occluded(rs.opaque, s.shadow_orgs.data(), s.shadow_dirs.data(), 1, s.shadow_tfar.data(), s.shadow_orgs.size(),
           s.shadow_visible.data());
  stats.light_shadow_rays += s.shadow_orgs.size();
  // In ray order, so the sums (and the file) do not depend on anything but the probe.
  for (std::size_t i = 0; i < s.shadow_slot.size(); ++i)
    if (s.shadow_visible[i]) s.light_sum[s.shadow_slot[i]] += s.shadow_factor[i];
  for (std::size_t l = 0; l < lights; ++l) {
    double largest = 0;
    for (int texel = 0; texel < n * n; ++texel) {
      const std::uint32_t k = s.texel_hits[std::size_t(texel)];
      if (k > 0) largest = std::max(largest, s.light_sum[std::size_t(texel) * lights + l]);
    }
    const float scale = float(largest);
    if (!(scale > 0) || !std::isfinite(scale)) continue;
    fmt::ProbeLightFactors f{};
    f.light = std::uint32_t(l);
    f.scale = scale;
    bool any = false;
    for (int texel = 0; texel < n * n; ++texel) {
      const std::uint32_t k = s.texel_hits[std::size_t(texel)];
      if (k == 0) continue;
      const double v = s.light_sum[std::size_t(texel) * lights + l] / double(scale);
      f.code[texel] = std::uint8_t(std::lround(std::sqrt(std::clamp(v, 0.0, 1.0)) * 255.0));
      any |= f.code[texel] != 0;
    }
    if (any) out.light_factors.push_back(f);
  }
}

void capture_gbuffer(const RayScene::Impl& rs, const Vec3f& org, const CaptureOptions& opt, Rng rng, Scratch& s,
                     CapturedProbe& out, CaptureStats& stats) {
  const int n = fmt::kGBufferSide, per = opt.quality.gbuffer_rays_per_texel;
  texel_directions(n, per, rng, s.dirs);
  s.hits.resize(s.dirs.size());
  trace(rs.all, nullptr, org, s.dirs.data(), s.dirs.size(), s.hits.data());
  stats.gbuffer_rays += s.dirs.size();
  // Sun visibility: one shadow ray per front-face hit, only when there is a sun.
  s.sun_orgs.clear();
  s.sun_ray_of.assign(s.dirs.size(), SIZE_MAX);
  Vec3f sun{0, 0, 0};
  if (opt.sun_direction) {
    sun = {float((*opt.sun_direction)[0]), float((*opt.sun_direction)[1]), float((*opt.sun_direction)[2])};
    for (std::size_t r = 0; r < s.dirs.size(); ++r) {
      const RayHit& h = s.hits[r];
      if (!h.hit) continue;
      Vec3f nrm = rs.normal[h.triangle];
      const bool back = dot3(s.dirs[r], nrm) > 0;
      if (back && !double_sided(*rs.scene, h.triangle)) continue;
      if (back) nrm = {-nrm[0], -nrm[1], -nrm[2]};
      s.sun_ray_of[r] = s.sun_orgs.size();
      s.sun_orgs.push_back({org[0] + s.dirs[r][0] * h.t + nrm[0] * 1e-3f, org[1] + s.dirs[r][1] * h.t + nrm[1] * 1e-3f,
                            org[2] + s.dirs[r][2] * h.t + nrm[2] * 1e-3f});
    }
    s.sun_visible.resize(s.sun_orgs.size());
    occluded(rs.opaque, s.sun_orgs.data(), &sun, 0, nullptr, s.sun_orgs.size(), s.sun_visible.data());
    stats.sun_rays += s.sun_orgs.size();
  }
  std::size_t back_hits = 0;
  for (int texel = 0; texel < n * n; ++texel) {
    Vec3f albedo{0, 0, 0}, normal{0, 0, 0};
    double depth = 0, nearest = 0, farthest = 0;
    double mean_hit[3] = {0, 0, 0};  // summed first: the hits' positions from the probe
    int hits = 0, misses = 0, sun_lit = 0;
    double sun_light = 0;  // over the hits: sun visible x max(0, n . to_sun)
    for (int k = 0; k < per; ++k) {
      const std::size_t r = std::size_t(texel) * std::size_t(per) + std::size_t(k);
      const RayHit& h = s.hits[r];
      if (!h.hit) {
        ++misses;
        continue;
      }
      ++hits;
      Vec3f nrm = rs.normal[h.triangle];
      if (dot3(s.dirs[r], nrm) > 0) {
        if (double_sided(*rs.scene, h.triangle)) nrm = {-nrm[0], -nrm[1], -nrm[2]};
        else ++back_hits;
      }
      const Vec3f a = albedo_at(*rs.scene, h.triangle, h.u, h.v);
      for (int c = 0; c < 3; ++c) {
        albedo[c] += a[c];
        normal[c] += nrm[c];
      }
      depth += h.t;
      nearest = hits == 1 ? h.t : std::min(nearest, double(h.t));
      farthest = std::max(farthest, double(h.t));
      for (int c = 0; c < 3; ++c) mean_hit[c] += double(s.dirs[r][c]) * double(h.t);
      if (s.sun_ray_of[r] != SIZE_MAX && s.sun_visible[s.sun_ray_of[r]]) {
        ++sun_lit;
        sun_light += std::max(0.0f, dot3(nrm, sun));
      }
    }
    fmt::GBufferTexel& t = out.gbuffer.texel[texel];
    t.sky_visibility = unorm8(float(misses) / float(per));
    if (hits > 0) {
      for (int c = 0; c < 3; ++c) albedo[c] /= float(hits);
      t.albedo_rgb565 = rgb565(albedo);
      const fmt::OctCoord oc = fmt::octahedral_encode(normal);
      t.normal_oct[0] = unorm8(oc[0] * 0.5f + 0.5f);
      t.normal_oct[1] = unorm8(oc[1] * 0.5f + 0.5f);
      // The relighter lights the texel by the sun at its mean normal: sun x visibility x
      // max(0, n_mean . to_sun). Where the hits lie on surfaces facing the sun at other
      // angles (a corner, a shaft's walls and ceiling) that cosine is not their mean, so the
      // visibility stored is the hits' own mean sun light over the mean normal's cosine, which
      // the relighter then reproduces for the baked sun; the fraction of lit hits only where
      // the mean normal faces away (it lights nothing there).
      const float mean_cosine = dot3(fmt::gbuffer_texel_normal(t), sun);
      t.sun_visibility = mean_cosine > 1e-3f ? unorm8(std::min(1.0f, float(sun_light / hits) / mean_cosine))
                                             : unorm8(float(sun_lit) / float(hits));
      // That visibility loses light twice where a texel spans surfaces at several angles
      // (the floor and wall of a sunlit corner): above 1 it is clamped, and where the mean
      // normal faces away it lights nothing. On aggressor the probes of a building lit
      // through its windows read 0.67 of their sun-lit surfaces' light so. PROBE_SUN_LIGHT
      // keeps the hits' own mean, which relighters use where a chunk has it.
      out.sun_light.code[texel] = fmt::sun_light_code(sun_light / hits);
      // Readers place the texel's hit at its centre direction times the depth. The mean
      // distance put there lies off the surface where the texel meets it at a slant (the
      // mean of distances is not the distance to the mean point): behind a wall the probe
      // sees at a grazing angle, where bounce lookups then read the light outside it. So
      // the depth is where the centre ray meets the plane through the hits' mean point with
      // their mean normal (before its 8-bit code, whose half-degree steps would tilt the plane),
      // which for hits on one plane is on that plane; kept within the hits' own distances,
      // and the mean where the plane faces away.
      const fmt::OctDirection centre =
          fmt::octahedral_decode(fmt::octahedral_coord(float(texel % n) + 0.5f, float(texel / n) + 0.5f, n));
      double facing = 0, offset = 0, length = 0;  // over the summed normal
      for (int c = 0; c < 3; ++c) {
        facing += double(centre[std::size_t(c)]) * double(normal[c]);
        offset += mean_hit[c] / hits * double(normal[c]);
        length += double(normal[c]) * double(normal[c]);
      }
      const double on_plane =
          facing < -1e-3 * std::sqrt(length) ? std::clamp(offset / facing, nearest, farthest) : depth / hits;
      t.depth_half = fmt::float_to_half(std::min(float(on_plane), kFarDepthM));
    } else {
      t.albedo_rgb565 = 0;
      t.normal_oct[0] = t.normal_oct[1] = 128;
      t.sun_visibility = 0;
      out.sun_light.code[texel] = 0;
      t.depth_half = fmt::kHalfMax;
    }
  }
  out.backface_fraction = float(back_hits) / float(s.dirs.size());
  // Inside geometry the probe is pruned or captured again elsewhere: no light rays for it.
  if (out.backface_fraction <= opt.backface_threshold) trace_light_factors(rs, org, opt, rng, s, out, stats);
  else out.light_factors.clear();
}

void capture_depth(const RayScene::Impl& rs, const Vec3f& org, const CaptureOptions& opt, Rng rng, Scratch& s,
                   CapturedProbe& out, CaptureStats& stats) {
  const int n = fmt::kDepthSide, per = opt.quality.depth_rays_per_texel;
  texel_directions(n, per, rng, s.dirs);
  s.hits.resize(s.dirs.size());
  trace(rs.opaque, &rs.opaque_to_triangle, org, s.dirs.data(), s.dirs.size(), s.hits.data());
  stats.depth_rays += s.dirs.size();
  float map[fmt::kDepthSide * fmt::kDepthSide];
  for (int texel = 0; texel < n * n; ++texel) {
    double sum = 0;
    int hits = 0;
    for (int k = 0; k < per; ++k) {
      const RayHit& h = s.hits[std::size_t(texel) * std::size_t(per) + std::size_t(k)];
      if (h.hit) {
        sum += h.t;
        ++hits;
      }
    }
    map[texel] = hits ? std::min(float(sum / hits), kFarDepthM) : kFarDepthM;
  }
  for (int j = -1; j <= n; ++j)
    for (int i = -1; i <= n; ++i) {
      const auto w = fmt::octahedral_wrap(i, j, n);
      out.depth.depth_half[(j + 1) * fmt::kDepthStoredSide + (i + 1)] = fmt::float_to_half(map[w[1] * n + w[0]]);
    }
}

}  // namespace

CaptureQuality capture_quality(Quality q) {
  switch (q) {
    case Quality::draft: return {4, 1, 64, 1, 64, 0};
    case Quality::standard: return {16, 4, 256, 4, 256, 4};
    case Quality::high: return {64, 16, 256, 16, 1024, 9};
    case Quality::reference: return {256, 64, 1024, 64, 4096, 16};
  }
  return {};
}

RayScene::RayScene(const Scene& scene) : impl_(std::make_unique<Impl>()) {
  Impl& r = *impl_;
  r.scene = &scene;
#if PROBEFORGE_BAKE_STD_THREADS
  // The ThreadSanitizer build (parallel_for.h): Embree's BVH builders run on TBB workers TSan
  // cannot see synchronise, so memory they allocate and the caller frees reads as a race.
  // One thread: Embree builds on the caller.
  r.device = rtcNewDevice("threads=1");
#else
  r.device = rtcNewDevice("threads=0");
#endif
  if (!r.device) throw Error("Embree: cannot create a device");
  for (int a = 0; a < 3; ++a) r.origin[a] = std::round(0.5 * (scene.bounds_min[a] + scene.bounds_max[a]));
  // The box of the positions the BVH is built from (after any forced displacement), 1 cm
  // wider: a ray that misses leaves it without meeting anything.
  Vec3d lo{0, 0, 0}, hi{0, 0, 0};
  for (std::size_t v = 0; v < scene.positions.size(); ++v)
    for (int a = 0; a < 3; ++a) {
      lo[a] = v == 0 ? scene.positions[v][a] : std::min(lo[a], scene.positions[v][a]);
      hi[a] = v == 0 ? scene.positions[v][a] : std::max(hi[a], scene.positions[v][a]);
    }
  for (int a = 0; a < 3; ++a) {
    r.bounds_lo[a] = float(lo[a] - r.origin[a] - 0.01);
    r.bounds_hi[a] = float(hi[a] - r.origin[a] + 0.01);
  }
  const std::size_t nt = scene.triangles.size();
  r.normal.resize(nt);
  r.is_water.resize(nt);
  std::vector<std::uint32_t> every(nt), dry;
  for (std::uint32_t t = 0; t < nt; ++t) {
    every[t] = t;
    const auto& tri = scene.triangles[t];
    const Vec3d n = normalize(cross(sub(scene.positions[tri[1]], scene.positions[tri[0]]),
                                    sub(scene.positions[tri[2]], scene.positions[tri[0]])));
    r.normal[t] = {float(n[0]), float(n[1]), float(n[2])};
    r.is_water[t] = scene.materials[scene.primitives[scene.triangle_primitive[t]].material].water;
    if (!r.is_water[t]) dry.push_back(t);
  }
  r.all = build_bvh(r.device, scene, r.origin, every);
  if (dry.size() == nt) {
    r.opaque = r.all;
    rtcRetainScene(r.opaque);
    r.opaque_to_triangle = every;
  } else {
    r.opaque = build_bvh(r.device, scene, r.origin, dry);
    r.opaque_to_triangle = dry;
  }
}

RayScene::~RayScene() {
  if (impl_->opaque) rtcReleaseScene(impl_->opaque);
  if (impl_->all) rtcReleaseScene(impl_->all);
  if (impl_->device) rtcReleaseDevice(impl_->device);
}

bool RayScene::has_water() const { return impl_->opaque != impl_->all; }

RayScene::Hit RayScene::intersect(const Vec3d& origin, const Vec3f& direction) const {
  const Impl& r = *impl_;
  RTCIntersectContext ctx;
  rtcInitIntersectContext(&ctx);
  RTCRayHit rh{};
  rh.ray.org_x = float(origin[0] - r.origin[0]);
  rh.ray.org_y = float(origin[1] - r.origin[1]);
  rh.ray.org_z = float(origin[2] - r.origin[2]);
  rh.ray.dir_x = direction[0];
  rh.ray.dir_y = direction[1];
  rh.ray.dir_z = direction[2];
  rh.ray.tnear = kRayNearM;
  rh.ray.tfar = std::numeric_limits<float>::infinity();
  rh.ray.mask = 0xFFFFFFFFu;
  rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
  rtcIntersect1(r.opaque, &ctx, &rh);
  Hit h;
  h.hit = rh.hit.geomID != RTC_INVALID_GEOMETRY_ID;
  if (h.hit) {
    h.t = rh.ray.tfar;
    h.triangle = r.opaque_to_triangle[rh.hit.primID];
    h.u = rh.hit.u;
    h.v = rh.hit.v;
  }
  return h;
}

bool RayScene::occluded(const Vec3d& origin, const Vec3f& direction, float max_distance) const {
  const Impl& r = *impl_;
  RTCIntersectContext ctx;
  rtcInitIntersectContext(&ctx);
  RTCRay ray{};
  ray.org_x = float(origin[0] - r.origin[0]);
  ray.org_y = float(origin[1] - r.origin[1]);
  ray.org_z = float(origin[2] - r.origin[2]);
  ray.dir_x = direction[0];
  ray.dir_y = direction[1];
  ray.dir_z = direction[2];
  ray.tnear = kRayNearM;
  ray.tfar = max_distance;
  ray.mask = 0xFFFFFFFFu;
  rtcOccluded1(r.opaque, &ctx, &ray);
  return ray.tfar < 0;
}

Vec3f RayScene::normal(std::uint32_t triangle) const { return impl_->normal[triangle]; }
Vec3f RayScene::albedo(std::uint32_t triangle, float u, float v) const { return albedo_at(*impl_->scene, triangle, u, v); }
bool RayScene::double_sided(std::uint32_t triangle) const { return bake::double_sided(*impl_->scene, triangle); }

CaptureQuality capture_quality(const BakeSettings& settings) {
  CaptureQuality q = capture_quality(settings.quality);
  if (settings.gbuffer_rays_per_texel > 0) q.gbuffer_rays_per_texel = settings.gbuffer_rays_per_texel;
  if (settings.depth_rays_per_texel > 0) q.depth_rays_per_texel = settings.depth_rays_per_texel;
  if (settings.light_shadow_rays_per_texel > 0) q.light_shadow_rays_per_texel = settings.light_shadow_rays_per_texel;
  if (settings.lamp_photons >= 0) q.lamp_photons = settings.lamp_photons;
  if (settings.bounce_gather_rays_per_texel >= 0)
    q.bounce_gather_rays_per_texel = settings.bounce_gather_rays_per_texel;
  return q;
}

std::uint64_t probe_seed(const LatticeCoord& key) {
  Rng r{0x70726F6265666F72ull};  // "probefor"
  for (std::int64_t k : key) {
    r.state ^= std::uint64_t(k);
    r.next();
  }
  return r.next();
}

std::uint64_t cast_capture_rays_bare(const RayScene& rays, std::span<const ProbeToCapture> probes,
                                     const CaptureQuality& quality) {
  const RayScene::Impl& rs = rays.impl();
  std::atomic<std::uint64_t> cast{0};
  detail::parallel_for_each_index(probes.size(), [&](std::size_t i) {
    thread_local Scratch s;
    const ProbeToCapture& p = probes[i];
    const std::uint64_t seed = probe_seed(p.key);
    const Vec3f org{float(p.position[0] - rs.origin[0]), float(p.position[1] - rs.origin[1]),
                    float(p.position[2] - rs.origin[2])};
    Rng rng{seed};
    texel_directions(fmt::kGBufferSide, quality.gbuffer_rays_per_texel, rng, s.dirs);
    s.hits.resize(s.dirs.size());
    trace(rs.all, nullptr, org, s.dirs.data(), s.dirs.size(), s.hits.data());
    std::uint64_t n = s.dirs.size();
    Rng depth_rng{seed ^ 0x4445'5054'4800'0000ull};
    texel_directions(fmt::kDepthSide, quality.depth_rays_per_texel, depth_rng, s.dirs);
    s.hits.resize(s.dirs.size());
    trace(rs.opaque, &rs.opaque_to_triangle, org, s.dirs.data(), s.dirs.size(), s.hits.data());
    cast += n + s.dirs.size();
  });
  return cast;
}

namespace {

// A probe on a surface: the lattice sits on whole metres, and so do many floors and walls, so
// probes land exactly on them. Rays from a point on a surface start on both sides of it, and
// a single-sided floor is invisible from below: such a probe would see the sky under the
// floor. Any surface within kSurfaceWindowM of the probe (found by three axis segments
// through it, which every plane through the point crosses) lifts the probe to
// `clearance` on the surface's front side (double-sided: the side it is on), up to
// three times for corners. Returns the offset, zero when nothing is that close.
constexpr float kSurfaceWindowM = 0.01f;

// The triangle the axis segment of half-length kSurfaceWindowM through `at` meets; ~0u if
// none.
std::uint32_t surface_on_axis(const RayScene::Impl& rs, const Vec3f& at, int axis) {
  RTCIntersectContext ctx;
  rtcInitIntersectContext(&ctx);
  RTCRayHit rh{};
  rh.ray.org_x = at[0] - (axis == 0 ? kSurfaceWindowM : 0.0f);
  rh.ray.org_y = at[1] - (axis == 1 ? kSurfaceWindowM : 0.0f);
  rh.ray.org_z = at[2] - (axis == 2 ? kSurfaceWindowM : 0.0f);
  rh.ray.dir_x = axis == 0 ? 1.0f : 0.0f;
  rh.ray.dir_y = axis == 1 ? 1.0f : 0.0f;
  rh.ray.dir_z = axis == 2 ? 1.0f : 0.0f;
  rh.ray.tnear = 0;
  rh.ray.tfar = 2 * kSurfaceWindowM;
  rh.ray.mask = 0xFFFFFFFFu;
  rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
  tls_reach.add_ray({rh.ray.org_x, rh.ray.org_y, rh.ray.org_z}, {rh.ray.dir_x, rh.ray.dir_y, rh.ray.dir_z},
                    rh.ray.tfar);
  rtcIntersect1(rs.all, &ctx, &rh);
  return rh.hit.geomID == RTC_INVALID_GEOMETRY_ID ? ~0u : rh.hit.primID;
}

Vec3d lift_off_surfaces(const RayScene::Impl& rs, const Vec3f& org, double clearance) {
  Vec3d lift{0, 0, 0};
  for (int round = 0; round < 3; ++round) {
    const Vec3f at{org[0] + float(lift[0]), org[1] + float(lift[1]), org[2] + float(lift[2])};
    bool moved = false;
    for (int axis = 0; axis < 3 && !moved; ++axis) {
      const std::uint32_t t = surface_on_axis(rs, at, axis);
      if (t == ~0u) continue;
      Vec3d n{rs.normal[t][0], rs.normal[t][1], rs.normal[t][2]};
      if (n[0] == 0 && n[1] == 0 && n[2] == 0) continue;  // a degenerate triangle has no side to lift to
      const Vec3d& v0 = rs.scene->positions[rs.scene->triangles[t][0]];
      double d = 0;  // signed distance of the probe from the triangle's plane
      for (int a = 0; a < 3; ++a) d += (double(at[a]) + rs.origin[a] - v0[a]) * n[a];
      if (double_sided(*rs.scene, t) && d < 0) {
        for (double& c : n) c = -c;
        d = -d;
      }
      if (d >= clearance) continue;
      for (int a = 0; a < 3; ++a) lift[a] += (clearance - d) * n[a];
      moved = true;
    }
    if (!moved) break;
  }
  return lift;
}

// Whether a surface lies within kSurfaceWindowM of `at` (the three axis segments, as
// lift_off_surfaces() looks). Relocation steps are multiples of a third of
// max_relocation_m from a lifted lattice corner, so on a level built on whole metres a step
// can land back on the very wall the lift left, where the probe again sees both of its
// sides and passes the back-face test by the half that looks out.
bool on_a_surface(const RayScene::Impl& rs, const Vec3f& at) {
  for (int axis = 0; axis < 3; ++axis)
    if (surface_on_axis(rs, at, axis) != ~0u) return true;
  return false;
}

}  // namespace

void capture_probes(const RayScene& rays, const Scene& scene, std::span<const ProbeToCapture> probes,
                    const CaptureOptions& options, std::span<CapturedProbe> out, CaptureStats& stats,
                    const std::function<void(std::size_t)>& progress) {
  const RayScene::Impl& rs = rays.impl();
  std::atomic<std::size_t> done{0};
  detail::parallel_for_each_index(probes.size(), [&](std::size_t i) {
    thread_local Scratch s;
    const ProbeToCapture& p = probes[i];
    CapturedProbe& result = out[i];
    result = CapturedProbe{};
    const std::uint64_t seed = probe_seed(p.key);
    const Vec3f lattice_org{float(p.position[0] - rs.origin[0]), float(p.position[1] - rs.origin[1]),
                            float(p.position[2] - rs.origin[2])};
    tls_reach.on = options.record_reach;
    tls_reach.lo = tls_reach.hi = lattice_org;
    tls_reach.bounds_lo = rs.bounds_lo;
    tls_reach.bounds_hi = rs.bounds_hi;
    // Every way out of this probe's capture records the box (rays cast after this point
    // belong to no probe).
    struct ReachScope {
      CapturedProbe& result;
      const Vec3d& origin;
      ~ReachScope() {
        tls_reach.on = false;
        for (int a = 0; a < 3; ++a) {
          // Widened by a float step of the coordinates, so rounding never narrows it.
          const double slack = 1e-6 * (1.0 + std::fabs(double(tls_reach.lo[a])) + std::fabs(double(tls_reach.hi[a])));
          result.reach_min[std::size_t(a)] = origin[std::size_t(a)] + double(tls_reach.lo[a]) - slack;
          result.reach_max[std::size_t(a)] = origin[std::size_t(a)] + double(tls_reach.hi[a]) + slack;
        }
      }
    } reach_scope{result, rs.origin};
    // As far as the first step of the relocation below, which a probe on the top of a
    // closed floor box has always taken.
    const Vec3d lift = lift_off_surfaces(rs, lattice_org, p.max_relocation_m / 3);
    const Vec3f org{lattice_org[0] + float(lift[0]), lattice_org[1] + float(lift[1]), lattice_org[2] + float(lift[2])};
    if (lift[0] != 0 || lift[1] != 0 || lift[2] != 0) {
      result.offset = lift;
      result.relocated = true;
    }
    capture_gbuffer(rs, org, options, Rng{seed}, s, result, stats);
    if (result.backface_fraction > options.backface_threshold) {
      // Inside geometry: try a few positions toward free space, nearest first.
      Rng test_rng{seed ^ 0x5245'4C4F'4341'5445ull};
      const int side = int(std::lround(std::sqrt(double(options.quality.relocation_test_rays))));
      texel_directions(side, 1, test_rng, s.test_dirs);
      Vec3f free_dir{0, 0, 0};
      for (std::size_t r = 0; r < s.dirs.size(); ++r) {
        const RayHit& h = s.hits[r];
        const bool back = h.hit && !double_sided(scene, h.triangle) && dot3(s.dirs[r], rs.normal[h.triangle]) > 0;
        if (!back)
          for (int c = 0; c < 3; ++c) free_dir[c] += s.dirs[r][c];
      }
      std::vector<Vec3d> candidates;
      const double len = std::sqrt(double(dot3(free_dir, free_dir)));
      if (len > 1e-6) candidates.push_back({free_dir[0] / len, free_dir[1] / len, free_dir[2] / len});
      for (int a = 0; a < 3; ++a)
        for (double sgn : {1.0, -1.0}) {
          Vec3d d{0, 0, 0};
          d[a] = sgn;
          candidates.push_back(d);
        }
      bool moved = false;
      for (double step : {1.0 / 3.0, 2.0 / 3.0, 1.0}) {
        for (const Vec3d& d : candidates) {
          const Vec3d offset{d[0] * step * p.max_relocation_m, d[1] * step * p.max_relocation_m,
                             d[2] * step * p.max_relocation_m};
          const Vec3f o2{org[0] + float(offset[0]), org[1] + float(offset[1]), org[2] + float(offset[2])};
          stats.relocation_rays += 3;
          if (on_a_surface(rs, o2)) continue;
          stats.relocation_rays += s.test_dirs.size();
          if (backface_fraction(rs, o2, s.test_dirs, s.test_hits) <= options.backface_threshold) {
            capture_gbuffer(rs, o2, options, Rng{seed}, s, result, stats);
            if (result.backface_fraction <= options.backface_threshold) {
              result.offset = {lift[0] + offset[0], lift[1] + offset[1], lift[2] + offset[2]};
              result.relocated = true;
              moved = true;
              break;
            }
          }
        }
        if (moved) break;
      }
      if (!moved) {
        result.inside = true;
        if (progress) progress(++done);
        return;
      }
    }
    const Vec3f final_org{lattice_org[0] + float(result.offset[0]), lattice_org[1] + float(result.offset[1]),
                          lattice_org[2] + float(result.offset[2])};
    capture_depth(rs, final_org, options, Rng{seed ^ 0x4445'5054'4800'0000ull}, s, result, stats);
    if (progress) progress(++done);
  });
}

}  // namespace probeforge::bake
