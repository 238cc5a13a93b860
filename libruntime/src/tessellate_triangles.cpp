#include "probeforge/runtime/tessellate_triangles.h"

#include <algorithm>

namespace probeforge::runtime {

std::vector<TessellationWork> setup_work(const std::vector<TriangleTally>& tallies, const PoolAllocation& allocation,
                                         std::uint32_t workers_per_item) {
  std::vector<TessellationWork> work;
  const std::uint32_t per = std::max(1u, workers_per_item);
  for (std::uint32_t t = 0; t < tallies.size(); ++t) {
    if (allocation.first_vertex[t] == kNotAllocated) continue;
    const TriangleGrid g = make_triangle_grid(tallies[t].lod);
    for (std::uint32_t first = 0; first < g.num_verts; first += per)
      work.push_back({t, false, first, std::min(per, g.num_verts - first)});
    // Rows hold 2 (N - y) - 1 triangles: group rows until about `per` triangles.
    std::uint32_t y = 0;
    while (y < g.num_edges) {
      std::uint32_t rows = 0, tris = 0;
      while (y + rows < g.num_edges && (rows == 0 || tris + triangles_in_row(g, y + rows) <= per))
        tris += triangles_in_row(g, y + rows++);
      work.push_back({t, true, y, rows});
      y += rows;
    }
  }
  return work;
}

void tessellate(const TessellationMesh& mesh, const std::vector<TriangleTally>& tallies, const PoolAllocation& allocation,
                const std::vector<TessellationWork>& work, const Displacement& displace,
                std::vector<formats::SubdVertex>& vertex_pool, std::vector<std::uint32_t>& index_pool) {
  for (const TessellationWork& w : work) {
    const TriangleGrid g = make_triangle_grid(tallies[w.triangle].lod);
    const std::uint32_t vbase = allocation.first_vertex[w.triangle], ibase = allocation.first_index[w.triangle];
    if (!w.rows) {
      for (std::uint32_t i = w.first; i < w.first + w.count; ++i) {
        const auto c = worker_grid_coord(g, i);
        vertex_pool[vbase + vertex_index(g, c[0], c[1])] =
            make_subd_vertex(mesh, w.triangle, float(g.num_edges - c[0] - c[1]) / float(g.num_edges),
                             float(c[0]) / float(g.num_edges), displace);
      }
    } else {
      for (std::uint32_t y = w.first; y < w.first + w.count; ++y)
        for (std::uint32_t t = 0; t < triangles_in_row(g, y); ++t) {
          const auto corners = triangle_vertices(t, y);
          const std::uint32_t slot = ibase + 3 * triangle_index(g, t, y);
          for (int k = 0; k < 3; ++k)
            index_pool[slot + std::uint32_t(k)] = vbase + vertex_index(g, corners[std::size_t(k)][0], corners[std::size_t(k)][1]);
        }
    }
  }
}

CornerBlend corner_blend(const TessellationMesh& mesh, std::uint32_t triangle, float u, float v) {
  CornerBlend b;
  if (triangle >= mesh.triangle_count) return b;
  std::uint32_t id[3];
  for (int k = 0; k < 3; ++k) {
    id[k] = mesh.indices[3 * std::size_t(triangle) + std::size_t(k)];
    if (id[k] >= mesh.vertex_count) return b;
  }
  const float w[3] = {u, v, 1.0f - u - v};
  for (int k = 0; k < 3; ++k)
    if (w[k] == 1.0f) {  // a corner is the base vertex itself, exactly
      b.vertex[0] = id[k];
      b.weight[0] = 1;
      b.count = 1;
      return b;
    }
  for (int zero = 0; zero < 3; ++zero)
    if (w[zero] == 0.0f) {
      // On the edge opposite corner `zero`: from the end whose position is smaller (x, then
      // y, then z; ties by index) toward the other. By position rather than index, so two
      // copies of an edge (a UV seam, two chunks' vertices) run the same way too.
      int a = (zero + 1) % 3, c = (zero + 2) % 3;
      if (!edge_starts_at(mesh, id[a], id[c])) std::swap(a, c);
      b.vertex[0] = id[a];
      b.vertex[1] = id[c];
      b.weight[0] = w[a];
      b.weight[1] = w[c];
      b.count = 2;
      return b;
    }
  for (int k = 0; k < 3; ++k) {
    b.vertex[k] = id[k];
    b.weight[k] = w[k];
  }
  b.count = 3;
  return b;
}

std::array<float, 3> base_position(const TessellationMesh& mesh, std::uint32_t triangle, float u, float v) {
  return blend_values(corner_blend(mesh, triangle, u, v), mesh.positions);
}

std::array<float, 3> subd_position(const TessellationMesh& mesh, const formats::SubdVertex& s) {
  const formats::SubdVertexValue v = formats::decode_subd_vertex(s);
  std::array<float, 3> p = base_position(mesh, v.base_triangle, v.u, v.v);
  for (int c = 0; c < 3; ++c) p[std::size_t(c)] += v.displacement_m[std::size_t(c)];
  return p;
}

formats::SubdVertex make_subd_vertex(const TessellationMesh& mesh, std::uint32_t triangle, float u, float v,
                                     const Displacement& displace) {
  formats::SubdVertexValue value;
  value.base_triangle = triangle;
  value.u = u;
  value.v = v;
  if (!displace) return formats::encode_subd_vertex(value);
  const formats::SubdVertexValue q = formats::decode_subd_vertex(formats::encode_subd_vertex(value));
  value.displacement_m = displace(triangle, q.u, q.v, base_position(mesh, triangle, q.u, q.v));
  return formats::encode_subd_vertex(value);
}

}  // namespace probeforge::runtime
