#include "probeforge/runtime/tessellate_triangles.h"

#include <algorithm>
#include <cstring>

namespace probeforge::runtime {
namespace {

// Everything about a LOD's grid that does not depend on the base triangle, computed once:
// which slot each vertex worker writes and the SubD vertex it writes there (base triangle 0,
// no displacement; a triangle only patches in its index), and the grid's own triangle
// indices in slot order. Tessellating is then copying, at memory speed.
struct LodTemplate {
  std::vector<std::uint32_t> slot_of_worker;
  std::vector<formats::SubdVertex> vertex_of_worker;
  std::vector<formats::SubdVertex> vertex_of_slot;  // the same vertices in slot order
  std::vector<std::array<float, 2>> uv_of_worker;  // (u, v) exactly: multiples of 2^-lod
  std::vector<std::uint32_t> local_indices;         // 3 per triangle, by triangle_index slot
  std::vector<std::uint32_t> row_first_index;       // local_indices offset of row y, y = 0 .. N
};

std::array<LodTemplate, kMaxTessellationLod + 1> build_templates() {
  std::array<LodTemplate, kMaxTessellationLod + 1> all;
  for (std::uint32_t lod = 0; lod <= kMaxTessellationLod; ++lod) {
    const TriangleGrid g = make_triangle_grid(lod);
    LodTemplate& t = all[lod];
    for (std::uint32_t i = 0; i < g.num_verts; ++i) {
      const auto c = worker_grid_coord(g, i);
      const float u = float(g.num_edges - c[0] - c[1]) / float(g.num_edges), v = float(c[0]) / float(g.num_edges);
      t.slot_of_worker.push_back(vertex_index(g, c[0], c[1]));
      t.vertex_of_worker.push_back(formats::encode_subd_vertex({0, u, v, {}}));
      t.uv_of_worker.push_back({u, v});
    }
    t.vertex_of_slot.resize(g.num_verts);
    for (std::uint32_t i = 0; i < g.num_verts; ++i) t.vertex_of_slot[t.slot_of_worker[i]] = t.vertex_of_worker[i];
    t.local_indices.resize(g.index_count);
    for (std::uint32_t y = 0; y < g.num_edges; ++y) {
      t.row_first_index.push_back(3 * triangle_index(g, 0, y));
      for (std::uint32_t x = 0; x < triangles_in_row(g, y); ++x) {
        const auto corners = triangle_vertices(x, y);
        for (int k = 0; k < 3; ++k)
          t.local_indices[3 * triangle_index(g, x, y) + std::uint32_t(k)] =
              vertex_index(g, corners[std::size_t(k)][0], corners[std::size_t(k)][1]);
      }
    }
    t.row_first_index.push_back(g.index_count);
  }
  return all;
}

const std::array<LodTemplate, kMaxTessellationLod + 1>& lod_templates() {
  static const std::array<LodTemplate, kMaxTessellationLod + 1> templates = build_templates();
  return templates;
}

// A template vertex for `triangle`: its first 8 bytes with the triangle in bits 0 .. 23
// (the template's bits there are zero), then its last 4.
inline void copy_template_vertex(const formats::SubdVertex& from, std::uint32_t triangle, formats::SubdVertex& to) {
  std::uint64_t low;
  std::memcpy(&low, from.bytes, 8);
  low |= triangle;
  std::memcpy(to.bytes, &low, 8);
  std::memcpy(to.bytes + 8, from.bytes + 8, 4);
}

// An undisplaced triangle of LOD L in one item: the template's vertices and indices with
// their counts known when compiling, so both copies unroll and the index offsets vectorize
// (most of a view is triangles at LOD 1 to 4, a few dozen bytes each).
template <std::uint32_t L>
void write_whole_triangle(const LodTemplate& t, std::uint32_t triangle, std::uint32_t vbase,
                          formats::SubdVertex* vertices, std::uint32_t* indices) {
  constexpr std::uint32_t n = 1u << L, edge_verts = n + 1;
  constexpr std::uint32_t vertex_count = (edge_verts * edge_verts + edge_verts) >> 1, index_count = 3u << (2 * L);
  const formats::SubdVertex* src = t.vertex_of_slot.data();
  for (std::uint32_t j = 0; j < vertex_count; ++j) copy_template_vertex(src[j], triangle, vertices[j]);
  const std::uint32_t* local = t.local_indices.data();
  for (std::uint32_t j = 0; j < index_count; ++j) indices[j] = vbase + local[j];
}

using WholeTriangleWriter = void (*)(const LodTemplate&, std::uint32_t, std::uint32_t, formats::SubdVertex*,
                                     std::uint32_t*);
constexpr WholeTriangleWriter kWholeTriangleWriters[] = {&write_whole_triangle<0>, &write_whole_triangle<1>,
                                                         &write_whole_triangle<2>, &write_whole_triangle<3>,
                                                         &write_whole_triangle<4>};

}  // namespace

std::vector<TessellationWork> setup_work(const std::vector<TriangleTally>& tallies, const PoolAllocation& allocation,
                                         std::uint32_t workers_per_item) {
  std::vector<TessellationWork> work;
  setup_work(tallies, allocation, workers_per_item, work);
  return work;
}

void setup_work(const std::vector<TriangleTally>& tallies, const PoolAllocation& allocation,
                std::uint32_t workers_per_item, std::vector<TessellationWork>& work) {
  work.clear();
  const std::uint32_t per = std::max(1u, workers_per_item);
  work.reserve(std::size_t(allocation.allocated));  // one whole-triangle item each, mostly
  for (std::uint32_t t = 0; t < tallies.size(); ++t) {
    if (allocation.first_vertex[t] == kNotAllocated) continue;
    const TriangleGrid g = make_triangle_grid(tallies[t].lod);
    // One item where one worker group would run both parts anyway: half the items for the
    // small triangles most of a view is made of.
    if (g.num_verts <= per && g.index_count / 3 <= per) {
      work.push_back({t, WorkPart::whole, 0, g.num_verts});
      continue;
    }
    for (std::uint32_t first = 0; first < g.num_verts; first += per)
      work.push_back({t, WorkPart::vertices, first, std::min(per, g.num_verts - first)});
    // Rows hold 2 (N - y) - 1 triangles: group rows until about `per` triangles.
    std::uint32_t y = 0;
    while (y < g.num_edges) {
      std::uint32_t rows = 0, tris = 0;
      while (y + rows < g.num_edges && (rows == 0 || tris + triangles_in_row(g, y + rows) <= per))
        tris += triangles_in_row(g, y + rows++);
      work.push_back({t, WorkPart::rows, y, rows});
      y += rows;
    }
  }
}

void tessellate(const TessellationMesh& mesh, const std::vector<TriangleTally>& tallies, const PoolAllocation& allocation,
                const std::vector<TessellationWork>& work, const Displacement& displace,
                std::vector<formats::SubdVertex>& vertex_pool, std::vector<std::uint32_t>& index_pool) {
  // Locals for everything the loop reads: the vertex writes are byte stores, which may alias
  // any object, so fields read through references would be reloaded after each one.
  formats::SubdVertex* const vertices = vertex_pool.data();
  std::uint32_t* const indices = index_pool.data();
  const TessellationWork* const items = work.data();
  const std::size_t item_count = work.size();
  const LodTemplate* const templates = lod_templates().data();
  const bool undisplaced = !displace;
  for (std::size_t k = 0; k < item_count; ++k) {
    const TessellationWork w = items[k];
    const std::uint32_t lod = std::min(tallies[w.triangle].lod, kMaxTessellationLod);
    const LodTemplate& t = templates[lod];
    const std::uint32_t vbase = allocation.first_vertex[w.triangle], ibase = allocation.first_index[w.triangle];
    if (undisplaced && w.part == WorkPart::whole && lod < std::size(kWholeTriangleWriters)) {
      kWholeTriangleWriters[lod](t, w.triangle & formats::kSubdMaxBaseTriangle, vbase, vertices + vbase, indices + ibase);
      continue;
    }
    if (w.part != WorkPart::rows) {
      formats::SubdVertex* out = vertices + vbase;
      const std::uint32_t tri = w.triangle & formats::kSubdMaxBaseTriangle;
      if (displace) {
        for (std::uint32_t i = w.first; i < w.first + w.count; ++i) {
          const auto& uv = t.uv_of_worker[i];
          out[t.slot_of_worker[i]] = formats::encode_subd_vertex(
              {tri, uv[0], uv[1], displace(w.triangle, uv[0], uv[1], base_position(mesh, w.triangle, uv[0], uv[1]))});
        }
      } else if (w.first == 0 && w.count == t.vertex_of_slot.size()) {
        // The whole triangle in one item (every LOD up to 4 at the default item size): the
        // template in slot order, one contiguous run of writes.
        const formats::SubdVertex* src = t.vertex_of_slot.data();
        for (std::uint32_t j = 0; j < w.count; ++j) copy_template_vertex(src[j], tri, out[j]);
      } else {
        for (std::uint32_t i = w.first; i < w.first + w.count; ++i)
          copy_template_vertex(t.vertex_of_worker[i], tri, out[t.slot_of_worker[i]]);
      }
    }
    if (w.part != WorkPart::vertices) {
      const bool whole = w.part == WorkPart::whole;
      const std::uint32_t begin = whole ? 0 : t.row_first_index[w.first];
      const std::uint32_t end = whole ? std::uint32_t(t.local_indices.size()) : t.row_first_index[w.first + w.count];
      std::uint32_t* out = indices + ibase;
      const std::uint32_t* local = t.local_indices.data();
      for (std::uint32_t j = begin; j < end; ++j) out[j] = vbase + local[j];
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

namespace {

using D3 = std::array<double, 3>;

D3 to_d(const std::array<float, 3>& a) { return {a[0], a[1], a[2]}; }

// The PN edge control point next to `a` on the edge a -> b: (2a + b - ((b - a) . na) na) / 3.
D3 pn_edge_point(const D3& a, const D3& na, const D3& b) {
  const double w = (b[0] - a[0]) * na[0] + (b[1] - a[1]) * na[1] + (b[2] - a[2]) * na[2];
  return {(2 * a[0] + b[0] - w * na[0]) / 3, (2 * a[1] + b[1] - w * na[1]) / 3, (2 * a[2] + b[2] - w * na[2]) / 3};
}

std::array<float, 3> pn_position(const TessellationMesh& mesh, const CornerBlend& b) {
  if (b.count == 1) return mesh.positions[b.vertex[0]];
  if (b.count == 2) {
    // The edge's cubic from its start (vertex[0]) by t = weight[1].
    const D3 p0 = to_d(mesh.positions[b.vertex[0]]), p1 = to_d(mesh.positions[b.vertex[1]]);
    const D3 c0 = pn_edge_point(p0, to_d(mesh.normals[b.vertex[0]]), p1);
    const D3 c1 = pn_edge_point(p1, to_d(mesh.normals[b.vertex[1]]), p0);
    const double t = b.weight[1], s = 1 - t;
    std::array<float, 3> out{};
    for (int c = 0; c < 3; ++c)
      out[std::size_t(c)] = float(s * s * s * p0[std::size_t(c)] + 3 * s * s * t * c0[std::size_t(c)] +
                                  3 * s * t * t * c1[std::size_t(c)] + t * t * t * p1[std::size_t(c)]);
    return out;
  }
  // Inside: b300 = P0, b030 = P1, b003 = P2 with weights (w0, w1, w2).
  const D3 p[3] = {to_d(mesh.positions[b.vertex[0]]), to_d(mesh.positions[b.vertex[1]]), to_d(mesh.positions[b.vertex[2]])};
  const D3 n[3] = {to_d(mesh.normals[b.vertex[0]]), to_d(mesh.normals[b.vertex[1]]), to_d(mesh.normals[b.vertex[2]])};
  const D3 b210 = pn_edge_point(p[0], n[0], p[1]), b120 = pn_edge_point(p[1], n[1], p[0]);
  const D3 b021 = pn_edge_point(p[1], n[1], p[2]), b012 = pn_edge_point(p[2], n[2], p[1]);
  const D3 b102 = pn_edge_point(p[2], n[2], p[0]), b201 = pn_edge_point(p[0], n[0], p[2]);
  const double w0 = b.weight[0], w1 = b.weight[1], w2 = b.weight[2];
  std::array<float, 3> out{};
  for (std::size_t c = 0; c < 3; ++c) {
    const double e = (b210[c] + b120[c] + b021[c] + b012[c] + b102[c] + b201[c]) / 6;
    const double centre = (p[0][c] + p[1][c] + p[2][c]) / 3;
    const double b111 = e + (e - centre) / 2;
    out[c] = float(w0 * w0 * w0 * p[0][c] + w1 * w1 * w1 * p[1][c] + w2 * w2 * w2 * p[2][c] +
                   3 * w0 * w0 * w1 * b210[c] + 3 * w0 * w1 * w1 * b120[c] + 3 * w1 * w1 * w2 * b021[c] +
                   3 * w1 * w2 * w2 * b012[c] + 3 * w0 * w2 * w2 * b102[c] + 3 * w0 * w0 * w2 * b201[c] +
                   6 * w0 * w1 * w2 * b111);
  }
  return out;
}

}  // namespace

std::array<float, 3> base_position(const TessellationMesh& mesh, std::uint32_t triangle, float u, float v) {
  const CornerBlend b = corner_blend(mesh, triangle, u, v);
  if (mesh.pn_triangles && mesh.normals && b.count > 0) return pn_position(mesh, b);
  return blend_values(b, mesh.positions);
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
