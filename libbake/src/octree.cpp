#include "probeforge/bake/octree.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <unordered_map>

#include "probeforge/bake/error.h"
#include "probeforge/bake/triangle_box_overlap.h"
#include "parallel_for.h"

namespace probeforge::bake {
namespace {

struct LeafKey {
  std::int64_t x, y, z;
  std::uint32_t level;
  bool operator==(const LeafKey&) const = default;
};

struct LeafKeyHash {
  std::size_t operator()(const LeafKey& k) const {
    std::uint64_t h = std::uint64_t(k.x) * 0x9E3779B97F4A7C15ull;
    h ^= std::uint64_t(k.y) * 0xC2B2AE3D27D4EB4Full + (h << 6) + (h >> 2);
    h ^= std::uint64_t(k.z) * 0x165667B19E3779F9ull + (h << 6) + (h >> 2);
    h ^= std::uint64_t(k.level) + (h << 6) + (h >> 2);
    return std::size_t(h);
  }
};

using LeafIndex = std::unordered_map<LeafKey, std::size_t, LeafKeyHash>;

struct Box {
  Vec3d lo, hi;
};

Box leaf_box(const OctreeLeaf& leaf, std::uint32_t depth) {
  const double cell_m = 64.0 / double(std::int64_t(1) << depth);
  const double edge_m = cell_m * double(leaf_edge(depth, leaf.level));
  Box b;
  for (int a = 0; a < 3; ++a) {
    b.lo[a] = double(leaf.min[a]) * cell_m;
    b.hi[a] = b.lo[a] + edge_m;
  }
  return b;
}

bool boxes_overlap(const Box& b, const Vec3d& lo, const Vec3d& hi) {
  for (int a = 0; a < 3; ++a)
    if (b.hi[a] < lo[a] || b.lo[a] > hi[a]) return false;
  return true;
}

double distance_to_box(const Vec3d& p, const Box& b) {
  double d2 = 0;
  for (int a = 0; a < 3; ++a) {
    const double d = p[a] < b.lo[a] ? b.lo[a] - p[a] : (p[a] > b.hi[a] ? p[a] - b.hi[a] : 0.0);
    d2 += d * d;
  }
  return std::sqrt(d2);
}

// The box grown by m on every side.
Box grown(const Box& b, double m) {
  Box g = b;
  for (int a = 0; a < 3; ++a) {
    g.lo[a] -= m;
    g.hi[a] += m;
  }
  return g;
}

bool tri_overlaps(const Scene& s, std::uint32_t t, const Box& b) {
  const auto& tri = s.triangles[t];
  return triangle_overlaps_box(s.positions[tri[0]], s.positions[tri[1]], s.positions[tri[2]], b.lo, b.hi);
}

LeafIndex index_leaves(const std::vector<OctreeLeaf>& leaves) {
  LeafIndex index;
  index.reserve(leaves.size() * 2);
  for (std::size_t i = 0; i < leaves.size(); ++i)
    index.emplace(LeafKey{leaves[i].min[0], leaves[i].min[1], leaves[i].min[2], leaves[i].level}, i);
  return index;
}

// The leaf at a level coarser than `below_level` that contains finest lattice cell p, if any.
const std::size_t* coarse_leaf_containing(const LeafIndex& index, const LatticeCoord& p, std::uint32_t depth,
                                          std::uint32_t below_level) {
  for (std::uint32_t lev = 0; lev < below_level; ++lev) {
    const int shift = int(depth - lev);
    const LeafKey key{(p[0] >> shift) << shift, (p[1] >> shift) << shift, (p[2] >> shift) << shift, lev};
    if (auto it = index.find(key); it != index.end()) return &it->second;
  }
  return nullptr;
}

// For each face of `leaf`, one finest lattice cell just outside that face.
std::array<LatticeCoord, 6> face_probe_cells(const OctreeLeaf& leaf, std::uint32_t depth) {
  const std::int64_t e = leaf_edge(depth, leaf.level);
  std::array<LatticeCoord, 6> out;
  for (int a = 0; a < 3; ++a) {
    LatticeCoord lo = leaf.min, hi = leaf.min;
    lo[a] -= 1;
    hi[a] += e;
    out[2 * a] = lo;
    out[2 * a + 1] = hi;
  }
  return out;
}

}  // namespace

ChunkCoord chunk_of_leaf(const OctreeLeaf& leaf, std::uint32_t depth) {
  return {std::int32_t(leaf.min[0] >> depth), std::int32_t(leaf.min[1] >> depth), std::int32_t(leaf.min[2] >> depth)};
}

Octree build_octree(const OctreeInput& in) {
  const Scene& scene = *in.scene;
  const std::uint32_t D = in.depth;
  std::vector<OctreeLeaf> leaves;
  std::vector<std::vector<std::uint32_t>> tris;
  std::map<ChunkCoord, std::size_t> root_of;
  for (const ChunkCoord& c : in.chunks) {
    root_of[c] = leaves.size();
    leaves.push_back({{std::int64_t(c[0]) << D, std::int64_t(c[1]) << D, std::int64_t(c[2]) << D}, 0});
    tris.emplace_back();
  }
  // Bin triangles into the roots their bounding box (grown by the margin) reaches, then test
  // exactly. A leaf keeps the triangles within the margin of it.
  const double margin = in.geometry_margin_m;
  for (std::uint32_t t = 0; t < scene.triangles.size(); ++t) {
    Vec3d lo = scene.positions[scene.triangles[t][0]], hi = lo;
    for (std::uint32_t v : scene.triangles[t])
      for (int a = 0; a < 3; ++a) {
        lo[a] = std::min(lo[a], scene.positions[v][a]);
        hi[a] = std::max(hi[a], scene.positions[v][a]);
      }
    for (int a = 0; a < 3; ++a) {
      lo[a] -= margin;
      hi[a] += margin;
    }
    const ChunkCoord c0 = chunk_of_point(lo), c1 = chunk_of_point(hi);
    for (std::int32_t z = c0[2] - (std::fmod(lo[2], 64.0) == 0 ? 1 : 0); z <= c1[2]; ++z)
      for (std::int32_t y = c0[1] - (std::fmod(lo[1], 64.0) == 0 ? 1 : 0); y <= c1[1]; ++y)
        for (std::int32_t x = c0[0] - (std::fmod(lo[0], 64.0) == 0 ? 1 : 0); x <= c1[0]; ++x) {
          auto it = root_of.find({x, y, z});
          if (it == root_of.end()) continue;
          if (tri_overlaps(scene, t, grown(leaf_box(leaves[it->second], D), margin))) tris[it->second].push_back(t);
        }
  }

  Octree out;
  out.depth = D;
  for (;;) {
    const LeafIndex index = index_leaves(leaves);
    std::vector<std::uint8_t> marked(leaves.size(), 0);
    // Refinement marks: each leaf decides alone, so this is parallel and deterministic.
    detail::parallel_for_each_index(leaves.size(), [&](std::size_t i) {
      const OctreeLeaf& leaf = leaves[i];
      if (leaf.level >= D) return;
      const Box box = leaf_box(leaf, D);
      if (!boxes_overlap(box, in.bounds_min, in.bounds_max)) return;
      if (in.filler_level >= 0 && leaf.level < std::uint32_t(in.filler_level)) {
        marked[i] = 1;
        return;
      }
      // Geometry counts only where it lies inside the bounds, within the margin of the leaf.
      Box clipped = grown(box, margin);
      for (int a = 0; a < 3; ++a) {
        clipped.lo[a] = std::max(clipped.lo[a], in.bounds_min[a]);
        clipped.hi[a] = std::min(clipped.hi[a], in.bounds_max[a]);
      }
      for (std::uint32_t t : tris[i])
        if (tri_overlaps(scene, t, clipped)) {
          marked[i] = 1;
          return;
        }
      const double edge_m = box.hi[0] - box.lo[0];
      for (const Vec3d& p : in.refine_points)
        if (distance_to_box(p, box) <= edge_m) {
          marked[i] = 1;
          return;
        }
    });
    // Balance marks: a leaf two or more levels finer than a face neighbour splits that
    // neighbour. Written as flags (idempotent), so the order of discovery does not matter.
    std::vector<std::uint8_t> balance(leaves.size(), 0);
    detail::parallel_for_each_index(leaves.size(), [&](std::size_t i) {
      const OctreeLeaf& leaf = leaves[i];
      if (leaf.level < 2) return;
      for (const LatticeCoord& p : face_probe_cells(leaf, D))
        if (const std::size_t* n = coarse_leaf_containing(index, p, D, leaf.level - 1))
          __atomic_store_n(&balance[*n], std::uint8_t(1), __ATOMIC_RELAXED);
    });
    std::size_t count = 0;
    for (std::size_t i = 0; i < leaves.size(); ++i) {
      marked[i] |= balance[i];
      count += marked[i];
    }
    out.sweeps += 1;
    if (count == 0) break;
    // Sweep: split every marked leaf; children inherit the triangles that overlap them.
    std::vector<std::size_t> split;
    for (std::size_t i = 0; i < leaves.size(); ++i)
      if (marked[i]) split.push_back(i);
    if (leaves.size() + 7 * split.size() > in.max_leaves)
      throw Error("the probe octree would grow past " + std::to_string(in.max_leaves) + " cells (" +
                  std::to_string(leaves.size() + 7 * split.size()) +
                  " after this sweep): raise probes.min_spacing or probes.filler_spacing, shrink bounds, or "
                  "add kill volumes");
    std::vector<std::array<std::vector<std::uint32_t>, 8>> child_tris(split.size());
    detail::parallel_for_each_index(split.size(), [&](std::size_t s) {
      const OctreeLeaf& leaf = leaves[split[s]];
      const std::int64_t half = leaf_edge(D, leaf.level) / 2;
      for (int c = 0; c < 8; ++c) {
        const OctreeLeaf child{{leaf.min[0] + (c & 1) * half, leaf.min[1] + ((c >> 1) & 1) * half,
                                leaf.min[2] + ((c >> 2) & 1) * half},
                               std::uint8_t(leaf.level + 1)};
        const Box box = leaf_box(child, D);
        for (std::uint32_t t : tris[split[s]])
          if (tri_overlaps(scene, t, grown(box, margin))) child_tris[s][c].push_back(t);
      }
    });
    std::vector<OctreeLeaf> next;
    std::vector<std::vector<std::uint32_t>> next_tris;
    next.reserve(leaves.size() + 7 * split.size());
    std::size_t s = 0;
    for (std::size_t i = 0; i < leaves.size(); ++i) {
      if (!marked[i]) {
        next.push_back(leaves[i]);
        next_tris.push_back(std::move(tris[i]));
        continue;
      }
      const OctreeLeaf& leaf = leaves[i];
      const std::int64_t half = leaf_edge(D, leaf.level) / 2;
      for (int c = 0; c < 8; ++c) {
        next.push_back({{leaf.min[0] + (c & 1) * half, leaf.min[1] + ((c >> 1) & 1) * half,
                         leaf.min[2] + ((c >> 2) & 1) * half},
                        std::uint8_t(leaf.level + 1)});
        next_tris.push_back(std::move(child_tris[s][c]));
      }
      ++s;
    }
    leaves = std::move(next);
    tris = std::move(next_tris);
  }

  std::sort(leaves.begin(), leaves.end(), [D](const OctreeLeaf& a, const OctreeLeaf& b) {
    const ChunkCoord ca = chunk_of_leaf(a, D), cb = chunk_of_leaf(b, D);
    if (ca != cb) return std::tie(ca[2], ca[1], ca[0]) < std::tie(cb[2], cb[1], cb[0]);
    return std::tie(a.min[2], a.min[1], a.min[0], a.level) < std::tie(b.min[2], b.min[1], b.min[0], b.level);
  });
  out.leaves_per_level.assign(D + 1, 0);
  for (const OctreeLeaf& l : leaves) out.leaves_per_level[l.level] += 1;
  out.leaves = std::move(leaves);
  return out;
}

std::size_t count_balance_violations(const Octree& octree) {
  const LeafIndex index = index_leaves(octree.leaves);
  std::size_t violations = 0;
  for (const OctreeLeaf& leaf : octree.leaves) {
    if (leaf.level < 2) continue;
    for (const LatticeCoord& p : face_probe_cells(leaf, octree.depth))
      if (coarse_leaf_containing(index, p, octree.depth, leaf.level - 1)) ++violations;
  }
  return violations;
}

}  // namespace probeforge::bake
