// The capture's local light factors (FORMAT.md, "Local light factors"): summed over the
// texels with their exact solid angles they are the lamp's unshadowed factor integrated over
// the probe's sphere of directions (quadrature on the wall). Shadowing is the corner and
// wall tests' subject (probe_lighting_test.cpp).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <vector>

#include "../support/temp_dir.h"
#include "probeforge/bake/gltf_builder.h"
#include "probeforge/bake/mesh_import.h"
#include "probeforge/bake/probe_capture.h"
#include "probeforge/formats/half.h"
#include "probeforge/formats/octahedral.h"
#include "probeforge/runtime/octahedral_projection.h"

using namespace probeforge;
using namespace probeforge::bake;
using probeforge::testing::TempDir;

namespace {

constexpr double kPi = 3.14159265358979323846;

// Integral over the probe's sphere of directions of the lamp's unshadowed factor h / r^3 at
// the point of the wall z = 0 each direction meets (the wall's normal +Z faces the probe):
// the same quantity as sum over texels of factor x solid angle. By quadrature on polar rings
// around the lamp's foot, fine where the spot is.
double exact_factor_integral(const Vec3d& probe, const Vec3d& lamp, double wall_half) {
  const double h = lamp[2];
  double sum = 0;
  const int rings = 4000, sectors = 720;
  const double r_max = wall_half * 1.5;
  for (int i = 0; i < rings; ++i) {
    // Rings spaced so that each holds a similar share of the spot: r = h * sinh(u).
    const double u0 = std::asinh(r_max / h) * i / rings, u1 = std::asinh(r_max / h) * (i + 1) / rings;
    const double r0 = h * std::sinh(u0), r1 = h * std::sinh(u1), rm = 0.5 * (r0 + r1);
    for (int j = 0; j < sectors; ++j) {
      const double a = 2 * kPi * (j + 0.5) / sectors;
      const double x = lamp[0] + rm * std::cos(a), y = lamp[1] + rm * std::sin(a);
      if (std::fabs(x) > wall_half || std::fabs(y) > wall_half) continue;
      const double area = 0.5 * (r1 * r1 - r0 * r0) * 2 * kPi / sectors;
      const double dx = x - probe[0], dy = y - probe[1], dz = -probe[2];
      const double d2 = dx * dx + dy * dy + dz * dz;
      const double solid_angle = area * probe[2] / (d2 * std::sqrt(d2));  // cos at the wall / d^2
      const double lr2 = rm * rm + h * h;
      sum += solid_angle * h / (lr2 * std::sqrt(lr2));
    }
  }
  return sum;
}

}  // namespace

namespace {

struct FactorSums {
  double by_factors = 0;     // sum over texels of factor x solid angle
  std::size_t elements = 0;  // lights with factors
};

// Captures one probe at `probe` before the wall z = 0 (20 x 20 m, facing +Z) lit by one lamp.
FactorSums capture_wall(const Vec3d& probe, const Vec3d& lamp, std::int64_t key = 2) {
  TempDir dir;
  GltfDocument doc = make_gltf_document();
  std::vector<Vec3f> p{{-10, -10, 0}, {10, -10, 0}, {10, 10, 0}, {-10, 10, 0}};
  std::vector<std::uint32_t> idx{0, 1, 2, 0, 2, 3};
  add_node(doc, "wall", add_triangle_mesh(doc, "wall", p, idx, add_material(doc, "m", {0.5f, 0.5f, 0.5f, 1})));
  write_glb(doc, dir / "wall.glb");
  const Scene scene = import_scene_file(dir / "wall.glb");
  const RayScene rays(scene);
  runtime::LocalLight light;
  light.position = lamp;
  light.intensity = {1, 1, 1};
  CaptureOptions options;
  options.quality = capture_quality(Quality::standard);
  options.local_lights = {light};
  const std::vector<ProbeToCapture> probes{{probe, {0, 0, key}, 0.45}};  // the key seeds its random numbers
  std::vector<CapturedProbe> out(1);
  CaptureStats stats;
  capture_probes(rays, scene, probes, options, out, stats);
  FactorSums sums;
  sums.elements = out[0].light_factors.size();
  const runtime::OctahedralProjection& proj = runtime::octahedral_projection(16);
  for (const formats::ProbeLightFactors& f : out[0].light_factors)
    for (int t = 0; t < 256; ++t) sums.by_factors += formats::light_factor(f, t) * proj.solid_angle[std::size_t(t)];
  return sums;
}

}  // namespace

// Each probe's sum is a random estimate (its shadow-rayed hits are picked at random within
// strata, seeded by its lattice key, and a lamp 0.3 m from the wall puts most of its light
// in a texel or two), so the test takes the mean over probes with their own keys: an
// unbiased pick averages out. Measured: 1.045 (lamp 0.3 m from the wall) and 1.017 (1 m);
// shadow-raying every hit gives 1.020 and 1.008 (the G-buffer's own quadrature), so the
// random picks add about 2% of noise to twelve probes' mean at the hot spot.
TEST(LightFactors, TheirSumIsTheLampsIntegralOverTheProbesSphere) {
  for (double h : {0.3, 1.0}) {
    double ratio_sum = 0;
    int probes = 0;
    for (int i = 0; i < 12; ++i) {
      const Vec3d probe{-1.0 + 0.17 * i, 0.7 - 0.11 * i, 1.5 + 0.07 * i};
      const Vec3d lamp{0.6, 0.3, h};
      const FactorSums sums = capture_wall(probe, lamp, 2 + i);
      const double exact = exact_factor_integral(probe, lamp, 10);
      EXPECT_EQ(sums.elements, 1u);
      EXPECT_NEAR(sums.by_factors, exact, 0.15 * exact) << h;  // one probe: a hot spot in a texel or two
      ratio_sum += sums.by_factors / exact;
      ++probes;
    }
    std::printf("lamp %.1f m from the wall: mean factors / quadrature over %d probes %.4f\n", h, probes, ratio_sum / probes);
    EXPECT_NEAR(ratio_sum / probes, 1.0, 0.06) << h;
  }
}
