// Exact solid angles of octahedral map texels, and the integrals of the SH basis over each
// texel, for projecting a probe's per-texel radiance onto SH.
//
// Why exact: the octahedral map is not equal-area (texels near the square's centre and
// corners cover up to ~3x the solid angle of others), so weighting texels by 4 pi / N^2 would
// bias every probe.
//
// How: within one octant the map is linear onto a face of the octahedron, and a central
// projection of a plane maps straight lines to great circles, so each texel (split along the
// diagonal parallel to the octant's fold, when it crosses one) is one or two spherical
// triangles, whose area is exact by Van Oosterom and Strackee's formula
//   Omega = 2 atan2(|a . (b x c)|, 1 + a.b + b.c + c.a).
// The basis integrals subdivide each texel into 8 x 8 such triangle pairs and weight the
// basis at each piece's centre by its exact solid angle.
#pragma once

#include <array>
#include <vector>

#include "probeforge/runtime/spherical_harmonics.h"

namespace probeforge::runtime {

// Solid angle of the spherical triangle with unit vertices a, b, c.
double spherical_triangle_area(const std::array<double, 3>& a, const std::array<double, 3>& b,
                               const std::array<double, 3>& c);

// Solid angle of the region [u0, u1] x [v0, v1] of the octahedral square; the region must
// not cross u = 0 or v = 0 (texel boundaries always fall on them for even N).
double octahedral_rect_solid_angle(double u0, double u1, double v0, double v1);

struct OctahedralProjection {
  int side = 0;
  std::vector<double> solid_angle;  // side * side, row by row
  std::vector<std::array<double, kShCoefficients>> basis_integral;  // per texel: integral of Y_i
  std::vector<std::array<double, kShBand4Coefficients>> band4_integral;  // and of band 4's
};

// Computed once per size and cached; thread-safe.
const OctahedralProjection& octahedral_projection(int side);

// Radiance per texel (row by row, side * side RGB) to SH radiance coefficients.
Sh9Rgb project_texels(const OctahedralProjection& table, const float* radiance_rgb);

// The band 4 coefficients of the radiance's luminance (0.2126 R + 0.7152 G + 0.0722 B).
void project_texels_band4(const OctahedralProjection& table, const float* radiance_rgb,
                          float band4[kShBand4Coefficients]);

}  // namespace probeforge::runtime
