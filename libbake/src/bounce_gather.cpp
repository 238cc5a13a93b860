#include "probeforge/bake/bounce_gather.h"

#include "probeforge/formats/octahedral.h"

namespace probeforge::bake {

namespace {
constexpr double kOffSurfaceM = 0.005;  // clear of the surface for the probes' visibility weights
}

bool gather_bounce_irradiance(const RayScene& rays, const Vec3d& probe, int texel, int side, int k,
                              const runtime::GiIrradiance& irradiance, runtime::Rgb& out) {
  const int ti = texel % side, tj = texel / side;
  double sum[3] = {0, 0, 0};
  int hits = 0;
  for (int sy = 0; sy < k; ++sy)
    for (int sx = 0; sx < k; ++sx) {
      const formats::OctDirection d = formats::octahedral_decode(formats::octahedral_coord(
          float(ti) + (float(sx) + 0.5f) / float(k), float(tj) + (float(sy) + 0.5f) / float(k), side));
      const Vec3f w{d[0], d[1], d[2]};
      const RayScene::Hit h = rays.intersect(probe, w);
      if (!h.hit) continue;
      Vec3f n = rays.normal(h.triangle);
      if (n[0] * w[0] + n[1] * w[1] + n[2] * w[2] > 0) {
        if (!rays.double_sided(h.triangle)) continue;
        n = {-n[0], -n[1], -n[2]};
      }
      runtime::Vec3 y;
      for (int a = 0; a < 3; ++a)
        y[std::size_t(a)] = probe[a] + double(w[a]) * double(h.t) + double(n[a]) * kOffSurfaceM;
      const runtime::Rgb e = irradiance(y, {n[0], n[1], n[2]});
      for (int c = 0; c < 3; ++c) sum[c] += double(e[std::size_t(c)]);
      ++hits;
    }
  if (hits == 0) return false;
  for (int c = 0; c < 3; ++c) out[std::size_t(c)] = float(sum[c] / hits);
  return true;
}

}  // namespace probeforge::bake
