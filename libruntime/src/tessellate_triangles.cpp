#include "probeforge/runtime/tessellate_triangles.h"

#include <algorithm>
#include <cstring>

namespace probeforge::runtime {
namespace {

// Everything about a LOD's grid that does not depend on the base triangle, computed once:
// the SubD vertex of each slot (base triangle 0, no displacement; a triangle only patches in
// its index) and its (u, v), placed by walking the vertex workers in the talk's GetUV order
// (worker_grid_coord) to the slots vertex_index gives them, and the grid's own triangle
// indices in slot order. Tessellating is then copying, at memory speed.
struct LodTemplate {
  std::vector<std::uint32_t> vertex_words;       // the SubD vertices in slot order, three words each
  std::vector<std::array<float, 2>> uv_of_slot;  // (u, v) exactly: multiples of 2^-lod
  std::vector<std::uint32_t> local_indices;      // 3 per triangle, by triangle_index slot
  std::vector<std::uint32_t> row_first_index;    // local_indices offset of row y, y = 0 .. N
};

std::array<LodTemplate, kMaxTessellationLod + 1> build_templates() {
  std::array<LodTemplate, kMaxTessellationLod + 1> all;
  for (std::uint32_t lod = 0; lod <= kMaxTessellationLod; ++lod) {
    const TriangleGrid g = make_triangle_grid(lod);
    LodTemplate& t = all[lod];
    t.vertex_words.resize(3 * std::size_t(g.num_verts));
    t.uv_of_slot.resize(g.num_verts);
    for (std::uint32_t i = 0; i < g.num_verts; ++i) {
      const auto c = worker_grid_coord(g, i);
      const float u = float(g.num_edges - c[0] - c[1]) / float(g.num_edges), v = float(c[0]) / float(g.num_edges);
      const std::uint32_t slot = vertex_index(g, c[0], c[1]);
      const formats::SubdVertex vertex = formats::encode_subd_vertex({0, u, v, {}});
      std::memcpy(&t.vertex_words[3 * std::size_t(slot)], vertex.bytes, sizeof vertex.bytes);
      t.uv_of_slot[slot] = {u, v};
    }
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

// The two copies undisplaced tessellation is made of, W words at a time in vectors of GCC's
// and Clang's vector extensions (W = 4: SSE2, in every x86-64 build; W = 8: AVX2, in the
// loop compiled for it below; W = 1, word by word, where the extensions are missing). Storing
// 12-byte vertices one by one was store-bound (two or three stores a vertex, measured 23 - 26
// GB/s at uniform LOD 2 against 36 GB/s for plain stores on this machine). A run shorter than
// a vector goes word by word; a longer one ends with a vector that overlaps the one before
// it, writing some words again with the same values, never past the run.
#if defined(__GNUC__) || defined(__clang__)
#define PROBEFORGE_WORD_VECTORS 1
template <std::uint32_t W>
struct WordVector;
template <>
struct WordVector<4> {
  typedef std::uint32_t Type __attribute__((vector_size(16)));
};
template <>
struct WordVector<8> {
  typedef std::uint32_t Type __attribute__((vector_size(32)));
};
#endif

// dst = src for `words` words of SubD vertices (three words each, src and dst starting at a
// vertex), with `triangle` (< 2^24) or'ed into each vertex's first word: its bits 0 .. 23
// are the base triangle, zero in the template (subd_vertex.h).
template <std::uint32_t W>
inline void patch_vertex_words(const std::uint32_t* src, std::uint32_t words, std::uint32_t triangle,
                               std::uint32_t* dst) {
  if (W == 1 || words < W) {
    for (std::uint32_t i = 0; i < words; ++i) {
      const std::uint32_t word = src[i] | (i % 3 == 0 ? triangle : 0);
      std::memcpy(dst + i, &word, sizeof word);  // dst is a pool of byte arrays: no word stores
    }
    return;
  }
#if PROBEFORGE_WORD_VECTORS
  if constexpr (W > 1) {
    using V = typename WordVector<W>::Type;
    // kVertexStart[p]: all ones in the lanes that start a vertex, for a vector starting p
    // words past a vertex's first.
    static constexpr std::uint32_t kOn = ~0u;
    alignas(32) static constexpr std::uint32_t kVertexStart[3][8] = {
        {kOn, 0, 0, kOn, 0, 0, kOn, 0}, {0, 0, kOn, 0, 0, kOn, 0, 0}, {0, kOn, 0, 0, kOn, 0, 0, kOn}};
    const V broadcast = V{} + triangle;
    V p0, p1, p2;  // pN: for a vector starting N words past a vertex's first
    std::memcpy(&p0, kVertexStart[0], sizeof(V));
    std::memcpy(&p1, kVertexStart[1], sizeof(V));
    std::memcpy(&p2, kVertexStart[2], sizeof(V));
    p0 &= broadcast;
    p1 &= broadcast;
    p2 &= broadcast;
    const auto patch_at = [&](std::uint32_t i) {
      V v;
      std::memcpy(&v, src + i, sizeof v);
      const std::uint32_t phase = i % 3;
      v |= phase == 0 ? p0 : phase == 1 ? p1 : p2;
      std::memcpy(dst + i, &v, sizeof v);
    };
    // Three vectors a step: the pattern's period, so each has a fixed phase.
    std::uint32_t i = 0;
    for (; i + 3 * W <= words; i += 3 * W) {
      patch_at(i);
      patch_at(i + W);
      patch_at(i + 2 * W);
    }
    for (; i + W <= words; i += W) patch_at(i);
    if (i < words) patch_at(words - W);
  }
#else
  static_assert(W == 1, "vectors of W words need GCC's or Clang's vector extensions");
#endif
}

// dst = base + local for `count` indices.
template <std::uint32_t W>
inline void offset_indices(const std::uint32_t* local, std::uint32_t count, std::uint32_t base, std::uint32_t* dst) {
  if (W == 1 || count < W) {
    for (std::uint32_t i = 0; i < count; ++i) dst[i] = base + local[i];
    return;
  }
#if PROBEFORGE_WORD_VECTORS
  if constexpr (W > 1) {
    using V = typename WordVector<W>::Type;
    const V b = V{} + base;
    std::uint32_t i = 0;
    for (; i + W <= count; i += W) {
      V v;
      std::memcpy(&v, local + i, sizeof v);
      v += b;
      std::memcpy(dst + i, &v, sizeof v);
    }
    if (i < count) {
      V v;
      std::memcpy(&v, local + count - W, sizeof v);
      v += b;
      std::memcpy(dst + count - W, &v, sizeof v);
    }
  }
#else
  static_assert(W == 1, "vectors of W words need GCC's or Clang's vector extensions");
#endif
}

// What an item covers of its triangle's template: vertex slots [first, first + count) and
// local indices [begin, end) (an empty range for the part it does not cover).
struct ItemSpan {
  std::uint32_t first = 0, count = 0, begin = 0, end = 0;
};

inline ItemSpan item_span(const TessellationWork& w, const LodTemplate& t) {
  ItemSpan s;
  if (w.part == WorkPart::whole) {
    s.count = std::uint32_t(t.uv_of_slot.size());
    s.end = std::uint32_t(t.local_indices.size());
  } else if (w.part == WorkPart::vertices) {
    s.first = w.first;
    s.count = w.count;
  } else {
    s.begin = t.row_first_index[w.first];
    s.end = t.row_first_index[w.first + w.count];
  }
  return s;
}

// Whether an item may run: its span lies inside its LOD's template (setup_work made it for
// that LOD) and what it writes inside the pools the allocation placed. An item from another
// allocation or from tallies that changed since setup_work fails this and is skipped, rather
// than read or written past an end.
inline bool item_in_bounds(const TessellationWork& w, const LodTemplate& t, std::uint32_t vbase, std::uint32_t ibase,
                           const PoolAllocation& allocation, ItemSpan& span) {
  const std::uint32_t verts = std::uint32_t(t.uv_of_slot.size()), rows = std::uint32_t(t.row_first_index.size() - 1);
  if (w.part == WorkPart::vertices && (w.first > verts || w.count > verts - w.first)) return false;
  if (w.part == WorkPart::rows && (w.first > rows || w.count > rows - w.first)) return false;
  span = item_span(w, t);
  return std::uint64_t(vbase) + span.first + span.count <= allocation.vertices_used &&
         std::uint64_t(ibase) + span.end <= allocation.indices_used;
}

// An undisplaced triangle of LOD L in one item, its sizes known when compiling (most of a
// view is triangles at LOD 0 to 4, a few dozen to a few thousand bytes each); its indices
// alone where vertex_words is null; nothing where it needs more room than the pools have
// left past vbase and its first index.
template <std::uint32_t W, std::uint32_t L>
inline void write_whole_triangle(const LodTemplate& t, std::uint32_t triangle, std::uint32_t vbase,
                                 std::uint64_t vertices_left, std::uint64_t indices_left, std::uint32_t* vertex_words,
                                 std::uint32_t* indices) {
  constexpr std::uint32_t vertex_count = make_triangle_grid(L).num_verts,
                          index_count = make_triangle_grid(L).index_count;
  if (vertex_count > vertices_left || index_count > indices_left) return;
  if (vertex_words) patch_vertex_words<W>(t.vertex_words.data(), 3 * vertex_count, triangle, vertex_words);
  offset_indices<W>(t.local_indices.data(), index_count, vbase, indices);
}

// Undisplaced LOD 0 triangles t, t + 1, ... placed back to back: everything past the ramp,
// most of a view's triangles. Their vertices are the LOD 0 template's 9 words with t + j
// patched into words 0, 3 and 6 of triangle j, and their indices count up from vbase, so W
// triangles are 9 vectors of vertex words and 3 of indices, written without a pass through
// the item loop each (measured 3.6 ns an item, one at a time).
template <std::uint32_t W>
inline void write_lod0_run(const LodTemplate& t, std::uint32_t triangle, std::uint32_t count, std::uint32_t vbase,
                           std::uint32_t* vertex_words, std::uint32_t* indices) {
  std::uint32_t done = 0;
#if PROBEFORGE_WORD_VECTORS
  if constexpr (W > 1) {
    using V = typename WordVector<W>::Type;
    // Word w of a block of W triangles (9 W words): the template's word w % 9; triangle
    // w / 9 of the block in bits 0 .. 23 where w % 3 == 0.
    V words[9], offsets[9], masks[9];
    for (std::uint32_t q = 0; q < 9; ++q) {
      std::uint32_t word[W], offset[W], mask[W];
      for (std::uint32_t lane = 0; lane < W; ++lane) {
        const std::uint32_t w = q * W + lane;
        word[lane] = t.vertex_words[w % 9];
        offset[lane] = w / 9;
        mask[lane] = w % 3 == 0 ? formats::kSubdMaxBaseTriangle : 0;
      }
      std::memcpy(&words[q], word, sizeof(V));
      std::memcpy(&offsets[q], offset, sizeof(V));
      std::memcpy(&masks[q], mask, sizeof(V));
    }
    V lanes;
    {
      std::uint32_t lane_index[W];
      for (std::uint32_t lane = 0; lane < W; ++lane) lane_index[lane] = lane;
      std::memcpy(&lanes, lane_index, sizeof(V));
    }
    for (; done + W <= count; done += W) {
      const V first = V{} + (triangle + done);
      std::uint32_t* const out = vertex_words + 9 * std::size_t(done);
      for (std::uint32_t q = 0; q < 9; ++q) {
        const V v = words[q] | ((first + offsets[q]) & masks[q]);
        std::memcpy(out + q * W, &v, sizeof v);
      }
      const V index = lanes + (vbase + 3 * done);
      for (std::uint32_t q = 0; q < 3; ++q) {
        const V v = index + q * W;
        std::memcpy(indices + 3 * std::size_t(done) + q * W, &v, sizeof v);
      }
    }
  }
#else
  static_assert(W == 1, "vectors of W words need GCC's or Clang's vector extensions");
#endif
  for (; done < count; ++done)
    write_whole_triangle<W, 0>(t, (triangle + done) & formats::kSubdMaxBaseTriangle, vbase + 3 * done, 3, 3,
                               vertex_words + 9 * std::size_t(done), indices + 3 * std::size_t(done));  // run checked
}

}  // namespace

std::vector<TessellationWork> setup_work(const std::vector<TriangleTally>& tallies, const PoolAllocation& allocation,
                                         std::uint32_t workers_per_item) {
  std::vector<TessellationWork> work;
  setup_work(tallies, allocation, workers_per_item, work);
  return work;
}

void setup_work(const std::vector<TriangleTally>& tallies, const PoolAllocation& allocation,
                std::uint32_t workers_per_item, std::vector<TessellationWork>& work) {
  const std::uint32_t per = std::max(1u, workers_per_item);
  // Per LOD: its vertex count, and whether one item holds a triangle (where one worker group
  // would run both parts anyway: half the items for the small triangles most of a view is).
  std::uint32_t verts_at[kMaxTessellationLod + 1];
  bool whole_at[kMaxTessellationLod + 1];
  for (std::uint32_t lod = 0; lod <= kMaxTessellationLod; ++lod) {
    const TriangleGrid g = make_triangle_grid(lod);
    verts_at[lod] = g.num_verts;
    whole_at[lod] = g.num_verts <= per && g.index_count / 3 <= per;
  }
  // One whole-triangle item each, mostly: written through a pointer, grown only for the
  // split ones.
  work.resize(allocation.allocated);
  std::size_t n = 0;
  const TriangleTally* const all = tallies.data();
  const std::uint32_t* const first_vertex = allocation.first_vertex.data();
  const std::uint32_t count = std::uint32_t(tallies.size());
  const auto add = [&](const TessellationWork& item) {
    if (n == work.size()) work.resize(2 * n + 16);
    work[n++] = item;
  };
  for (std::uint32_t t = 0; t < count; ++t) {
    if (first_vertex[t] == kNotAllocated) continue;
    const std::uint32_t lod = std::min(all[t].lod, kMaxTessellationLod);
    if (whole_at[lod]) {
      add({t, WorkPart::whole, 0, verts_at[lod]});
      continue;
    }
    const TriangleGrid g = make_triangle_grid(lod);
    for (std::uint32_t first = 0; first < g.num_verts; first += per)
      add({t, WorkPart::vertices, first, std::min(per, g.num_verts - first)});
    // Rows hold 2 (N - y) - 1 triangles: group rows until about `per` triangles.
    std::uint32_t y = 0;
    while (y < g.num_edges) {
      std::uint32_t rows = 0, tris = 0;
      while (y + rows < g.num_edges && (rows == 0 || tris + triangles_in_row(g, y + rows) <= per))
        tris += triangles_in_row(g, y + rows++);
      add({t, WorkPart::rows, y, rows});
      y += rows;
    }
  }
  work.resize(n);
}

namespace {

// How many of items[0 .. limit) (items[0] a whole LOD 0 item) are whole LOD 0 items for
// triangles items[0].triangle, + 1, ... placed back to back from its place (first_vertex and
// first_index point at its triangle's). Apart from the item loop, whose live values left
// this loop reloading five of them from the stack each item: a 600K view's tessellate 0.28 -
// 0.31 -> 0.25 - 0.30 ms (six runs each, medians 0.305 -> 0.258). Checking four items at a
// time in vectors gained nothing more: what is left is reading the work list and the places.
[[gnu::noinline]] std::uint32_t lod0_run_length(const TessellationWork* items, std::uint32_t limit,
                                                const std::uint32_t* first_vertex, const std::uint32_t* first_index) {
  const std::uint32_t triangle = items[0].triangle, vbase = first_vertex[0], ibase = first_index[0];
  std::uint32_t run = 1;
  while (run < limit) {
    const TessellationWork& next = items[run];
    if (next.part != WorkPart::whole || next.count != 3 || next.triangle != triangle + run ||
        first_vertex[run] != vbase + 3 * run || first_index[run] != ibase + 3 * run)
      break;
    ++run;
  }
  return run;
}

// The undisplaced items: template copies only. Inline, so that each caller below compiles it
// for its own instruction set.
template <std::uint32_t W>
inline void run_undisplaced_items(const std::vector<TriangleTally>& tallies, const PoolAllocation& allocation,
                                  std::span<const TessellationWork> work, std::uint32_t* vertex_words,
                                  std::uint32_t* indices, MorphingVertices morphing) {
  const LodTemplate* const templates = lod_templates().data();
  const TessellationWork* const items = work.data();
  const std::size_t item_count = work.size();
  const std::uint32_t* const first_vertex = allocation.first_vertex.data();
  const std::uint32_t* const first_index = allocation.first_index.data();
  // With leave_to_morph, whether morph() writes a triangle's vertices: whether it is on the
  // morph list. Items come in triangle order (setup_work's), so a cursor walks the list
  // forward beside them; a list out of that order is searched again where it steps back.
  const bool leave = morphing == MorphingVertices::leave_to_morph && !allocation.morphing.empty();
  const std::uint32_t* const listed = allocation.morphing.data();
  const std::uint32_t* const listed_end = listed + allocation.morphing.size();
  const std::uint32_t* cursor =
      leave && item_count != 0 ? std::lower_bound(listed, listed_end, items[0].triangle) : listed;
  const auto left_to_morph = [&](std::uint32_t t) {
    if (!leave) return false;
    if (cursor != listed && cursor[-1] >= t) cursor = std::lower_bound(listed, cursor, t);
    while (cursor != listed_end && *cursor < t) ++cursor;
    return cursor != listed_end && *cursor == t;
  };
  const std::size_t placed = std::min(allocation.first_vertex.size(), allocation.first_index.size());
  const std::uint64_t vertices_used = allocation.vertices_used, indices_used = allocation.indices_used;
  for (std::size_t k = 0; k < item_count; ++k) {
    const TessellationWork& w = items[k];
    if (w.triangle >= placed) continue;  // a work list from another allocation
    const std::uint32_t vbase = first_vertex[w.triangle], ibase = first_index[w.triangle];
    if (vbase == kNotAllocated || ibase == kNotAllocated) continue;
    const std::uint32_t tri = w.triangle & formats::kSubdMaxBaseTriangle;
    std::uint32_t* const vout = vertex_words + 3 * std::size_t(vbase);
    std::uint32_t* const iout = indices + ibase;
    if (w.part == WorkPart::whole && w.count == 3) {
      // LOD 0: the run of whole LOD 0 items that follow for the next triangles, placed
      // right after this one (as allocate_pools places them).
      const std::size_t limit = std::min<std::size_t>(item_count - k, placed - w.triangle);
      const std::uint32_t run = lod0_run_length(items + k, std::uint32_t(std::min<std::size_t>(limit, 1u << 30)),
                                                first_vertex + w.triangle, first_index + w.triangle);
      if (vbase + 3 * std::uint64_t(run) <= vertices_used && ibase + 3 * std::uint64_t(run) <= indices_used)
        write_lod0_run<W>(templates[0], tri, run, vbase, vout, iout);
      k += run - 1;
      continue;
    }
    const bool write_vertices = !left_to_morph(w.triangle);
    if (w.part == WorkPart::whole) {
      // A whole item's count is its triangle's vertex count, which names its LOD: the
      // tallies are not read (28 bytes a triangle, for 4 bytes of LOD).
      std::uint32_t* const v = write_vertices ? vout : nullptr;
      const std::uint64_t vleft = vbase < vertices_used ? vertices_used - vbase : 0;
      const std::uint64_t ileft = ibase < indices_used ? indices_used - ibase : 0;
      switch (w.count) {
        case 6:
          write_whole_triangle<W, 1>(templates[1], tri, vbase, vleft, ileft, v, iout);
          continue;
        case 15:
          write_whole_triangle<W, 2>(templates[2], tri, vbase, vleft, ileft, v, iout);
          continue;
        case 45:
          write_whole_triangle<W, 3>(templates[3], tri, vbase, vleft, ileft, v, iout);
          continue;
        case 153:
          write_whole_triangle<W, 4>(templates[4], tri, vbase, vleft, ileft, v, iout);
          continue;
        default:
          break;
      }
    }
    if (w.triangle >= tallies.size()) continue;
    const LodTemplate& t = templates[std::min(tallies[w.triangle].lod, kMaxTessellationLod)];
    ItemSpan span;
    if (!item_in_bounds(w, t, vbase, ibase, allocation, span)) continue;
    if (write_vertices)
      patch_vertex_words<W>(t.vertex_words.data() + 3 * std::size_t(span.first), 3 * span.count, tri,
                            vout + 3 * std::size_t(span.first));
    offset_indices<W>(t.local_indices.data() + span.begin, span.end - span.begin, vbase, iout + span.begin);
  }
}

void run_undisplaced_items_portable(const std::vector<TriangleTally>& tallies, const PoolAllocation& allocation,
                                    std::span<const TessellationWork> work, std::uint32_t* vertex_words,
                                    std::uint32_t* indices, MorphingVertices morphing) {
#if PROBEFORGE_WORD_VECTORS
  run_undisplaced_items<4>(tallies, allocation, work, vertex_words, indices, morphing);
#else
  run_undisplaced_items<1>(tallies, allocation, work, vertex_words, indices, morphing);
#endif
}

#if (defined(__GNUC__) || defined(__clang__)) && defined(__x86_64__)
#define PROBEFORGE_TESSELLATE_AVX2 1
// The same loop with every copy inlined (flatten) and compiled for AVX2: one 32-byte store a
// vector instead of two. Chosen at run time where the processor has AVX2.
__attribute__((target("avx2"), flatten)) void run_undisplaced_items_avx2(
    const std::vector<TriangleTally>& tallies, const PoolAllocation& allocation, std::span<const TessellationWork> work,
    std::uint32_t* vertex_words, std::uint32_t* indices, MorphingVertices morphing) {
  run_undisplaced_items<8>(tallies, allocation, work, vertex_words, indices, morphing);
}
#endif

}  // namespace

bool tessellate(const TessellationMesh& mesh, const std::vector<TriangleTally>& tallies,
                const PoolAllocation& allocation, const std::vector<TessellationWork>& work,
                const Displacement& displace, std::vector<formats::SubdVertex>& vertex_pool,
                std::vector<std::uint32_t>& index_pool, TessellatePath path, MorphingVertices morphing) {
  return tessellate_items(mesh, tallies, allocation, work, displace, vertex_pool, index_pool, path, morphing);
}

bool tessellate_items(const TessellationMesh& mesh, const std::vector<TriangleTally>& tallies,
                      const PoolAllocation& allocation, std::span<const TessellationWork> work,
                      const Displacement& displace, std::vector<formats::SubdVertex>& vertex_pool,
                      std::vector<std::uint32_t>& index_pool, TessellatePath path, MorphingVertices morphing) {
  static_assert(sizeof(formats::SubdVertex) == 3 * sizeof(std::uint32_t));
  // Pools smaller than the allocation placed (not resized for this frame): nothing written.
  if (vertex_pool.size() < allocation.vertices_used || index_pool.size() < allocation.indices_used) return false;
  // SubdVertex is bytes: the copies address the pool in words and write it with memcpy.
  std::uint32_t* const vertex_words = reinterpret_cast<std::uint32_t*>(vertex_pool.data());
  std::uint32_t* const indices = index_pool.data();
  if (!displace) {
#if PROBEFORGE_TESSELLATE_AVX2
    static const bool avx2 = __builtin_cpu_supports("avx2");
    if (avx2 && path == TessellatePath::fastest) {
      run_undisplaced_items_avx2(tallies, allocation, work, vertex_words, indices, morphing);
      return true;
    }
#endif
    run_undisplaced_items_portable(tallies, allocation, work, vertex_words, indices, morphing);
    return true;
  }
  formats::SubdVertex* const vertices = vertex_pool.data();
  const LodTemplate* const templates = lod_templates().data();
  const std::size_t placed = std::min(allocation.first_vertex.size(), allocation.first_index.size());
  for (const TessellationWork& w : work) {
    if (w.triangle >= placed || w.triangle >= tallies.size()) continue;
    const LodTemplate& t = templates[std::min(tallies[w.triangle].lod, kMaxTessellationLod)];
    const std::uint32_t vbase = allocation.first_vertex[w.triangle], ibase = allocation.first_index[w.triangle];
    if (vbase == kNotAllocated || ibase == kNotAllocated) continue;
    ItemSpan span;
    if (!item_in_bounds(w, t, vbase, ibase, allocation, span)) continue;
    const std::uint32_t tri = w.triangle & formats::kSubdMaxBaseTriangle;
    for (std::uint32_t i = span.first; i < span.first + span.count; ++i) {
      const auto& uv = t.uv_of_slot[i];
      vertices[vbase + i] = formats::encode_subd_vertex(
          {tri, uv[0], uv[1], displace(w.triangle, uv[0], uv[1], base_position(mesh, w.triangle, uv[0], uv[1]))});
    }
    offset_indices<1>(t.local_indices.data() + span.begin, span.end - span.begin, vbase,
                      indices + ibase + span.begin);
  }
  return true;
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
