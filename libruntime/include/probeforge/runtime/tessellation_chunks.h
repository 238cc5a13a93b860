// The base meshes of loaded chunks (their TESS_ sections, formats/FORMAT.md) as one mesh for
// the tessellator, and the material displacement FORMAT.md defines, evaluated on it.
//
// Positions are moved into the frame of one chunk (frame_chunk * 64 m is the origin) by
// adding multiples of 64 m, exact on the bake's 1/4096 m grid within 4 km; vertices equal in
// every attribute then merge, so the two chunks' copies of a border vertex become one and
// the triangles on either side of a chunk border share it like any other edge.
#pragma once

#include <array>
#include <cstdint>
#include <span>
#include <vector>

#include "probeforge/formats/chunk.h"
#include "probeforge/runtime/tessellate_triangles.h"
#include "probeforge/runtime/tessellation_lod.h"

namespace probeforge::runtime {

struct TessellationBaseMesh {
  std::array<std::int32_t, 3> frame_chunk{0, 0, 0};
  std::vector<std::array<float, 3>> positions;  // metres from frame_chunk * 64 m
  std::vector<std::array<float, 3>> normals;    // unit
  std::vector<std::array<float, 2>> uvs;
  std::vector<std::array<float, 1>> weights;    // displacement weight, [0, 1]
  std::vector<std::uint32_t> indices;           // three per triangle
  std::vector<std::uint32_t> triangle_material;  // index into materials
  std::vector<std::uint16_t> triangle_flags;     // formats::kTessNeedle, ...
  std::vector<std::uint8_t> capped_edges;        // 3 per triangle: the edge touches a flagged one
  std::vector<formats::TessMaterial> materials;  // first_height indexes `heights`
  std::vector<std::uint16_t> heights;
  bool pn_triangles = false;         // smooth the base surface (TessellationMesh::pn_triangles)
  std::size_t chunks = 0;            // chunks that contributed triangles
  std::size_t merged_vertices = 0;   // chunk vertices that merged into another's

  TessellationMesh view() const {
    return {positions.data(), positions.size(), indices.data(), indices.size() / 3,
            capped_edges.size() == indices.size() ? capped_edges.data() : nullptr,
            normals.size() == positions.size() ? normals.data() : nullptr, pn_triangles};
  }
};

// Gathers every chunk's base mesh (chunks without TESS_ sections add nothing). Materials
// with the same source_material merge. An edge is capped (TessellationMesh::capped_edges)
// when any triangle with the same two end positions is flagged needle, cap or degenerate.
// Views must have passed read_chunk.
TessellationBaseMesh gather_tessellation_base_mesh(std::span<const formats::ChunkView* const> chunks,
                                                   const std::array<std::int32_t, 3>& frame_chunk);

// FORMAT.md's displacement at the point (u, v) of `triangle` whose undisplaced point is
// `base_point` (frame metres): interpolated weight x the material's height (sine of the world
// x and z, or the height map bilinear at the interpolated UV) along the interpolated normal,
// each blended by corner_blend so shared edges agree bit for bit. Clamped to the material's
// range. {0, 0, 0} for a bad triangle.
std::array<float, 3> material_displacement(const TessellationBaseMesh& mesh, std::uint32_t triangle, float u,
                                           float v, const std::array<float, 3>& base_point);

// The sine material's sin(2 pi t), as a float: within half a float ulp (plus 1e-11) of the
// true sine for any t whose fraction double holds, with the same bits on every machine (no
// libm: a GPU port can evaluate the same polynomial).
float sine_of_turns(double t);

// The base vertices for shadow and GI passes that draw the untessellated mesh: each moved
// along its normal by its material's least displacement times its weight (the talk's
// "forced min displacement on base verts"; the bake captures probes against the same). A
// vertex of triangles of several materials takes the least of them.
std::vector<std::array<float, 3>> forced_min_displacement_positions(const TessellationBaseMesh& mesh);

// The largest |displacement| any material of the mesh can give (for culling bounds).
float max_material_displacement(const TessellationBaseMesh& mesh);

// A perspective camera for cull_and_tally: at `position` (frame metres), looking along
// `look`, +Y up, vertical field of view `fov_deg`, width / height `aspect`, and a viewport
// `viewport_height_px` pixels high (pixels_per_radian = height / fov). Four side planes and
// a near plane at 1 cm. Falls back to looking along -Z when `look` is zero or vertical.
TessellationCamera perspective_camera(const std::array<double, 3>& position, const std::array<double, 3>& look,
                                      double fov_deg, double aspect, double viewport_height_px);

}  // namespace probeforge::runtime
