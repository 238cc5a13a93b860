#include "probeforge/bake/sliver_fix.h"

#include <OpenMesh/Core/Mesh/TriMesh_ArrayKernelT.hh>

#include <algorithm>
#include <cmath>
#include <map>
#include <tuple>

namespace probeforge::bake {
namespace {

struct FixTraits : public OpenMesh::DefaultTraits {
  using Point = OpenMesh::Vec3d;
  using Normal = OpenMesh::Vec3d;
  VertexAttributes(OpenMesh::Attributes::Status);
  EdgeAttributes(OpenMesh::Attributes::Status);
  FaceAttributes(OpenMesh::Attributes::Status);
  HalfedgeAttributes(OpenMesh::Attributes::Status | OpenMesh::Attributes::PrevHalfedge);
};
using Mesh = OpenMesh::TriMesh_ArrayKernelT<FixTraits>;
using P = OpenMesh::Vec3d;

constexpr double kPi = 3.14159265358979323846;
constexpr double kMinNormalCos = 0.5;  // a move may turn no triangle's normal by more than 60 degrees

Vec3d vec(const P& p) { return {p[0], p[1], p[2]}; }

// Closest distance from p to triangle (a, b, c) (Ericson, Real-Time Collision Detection 5.1.5).
double point_triangle_distance(const P& p, const P& a, const P& b, const P& c) {
  const P ab = b - a, ac = c - a, ap = p - a;
  const double d1 = OpenMesh::dot(ab, ap), d2 = OpenMesh::dot(ac, ap);
  P closest;
  if (d1 <= 0 && d2 <= 0) {
    closest = a;
  } else {
    const P bp = p - b;
    const double d3 = OpenMesh::dot(ab, bp), d4 = OpenMesh::dot(ac, bp);
    const P cp = p - c;
    const double d5 = OpenMesh::dot(ab, cp), d6 = OpenMesh::dot(ac, cp);
    const double vc = d1 * d4 - d3 * d2, vb = d5 * d2 - d1 * d6, va = d3 * d6 - d5 * d4;
    if (d3 >= 0 && d4 <= d3) {
      closest = b;
    } else if (vc <= 0 && d1 >= 0 && d3 <= 0) {
      closest = a + ab * (d1 / (d1 - d3));
    } else if (d6 >= 0 && d5 <= d6) {
      closest = c;
    } else if (vb <= 0 && d2 >= 0 && d6 <= 0) {
      closest = a + ac * (d2 / (d2 - d6));
    } else if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) {
      closest = b + (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6)));
    } else {
      const double denom = va + vb + vc;
      if (!(std::fabs(denom) > 0)) {  // degenerate triangle: nearest of its edges' ends
        return std::min({(p - a).norm(), (p - b).norm(), (p - c).norm()});
      }
      closest = a + ab * (vb / denom) + ac * (vc / denom);
    }
  }
  return (p - closest).norm();
}

P unit_normal(const P& a, const P& b, const P& c) {
  const P n = OpenMesh::cross(b - a, c - a);
  const double l = n.norm();
  return l > 0 ? n / l : P(0, 0, 0);
}

struct Fixer {
  Mesh& m;
  const SliverFixSettings& s;
  OpenMesh::VPropHandleT<bool> locked;
  OpenMesh::EPropHandleT<bool> feature;
  OpenMesh::HPropHandleT<OpenMesh::Vec2f> uv;  // UV of to_vertex(h) in face(h)
  OpenMesh::VPropHandleT<std::uint32_t> source_vertex;  // the input vertex, or kNewVertex
  SliverFixReport& report;
  static constexpr std::uint32_t kNewVertex = 0xFFFFFFFFu;

  TriangleQuality quality(const P& a, const P& b, const P& c) const {
    return triangle_quality(vec(a), vec(b), vec(c), s.thresholds);
  }
  std::array<P, 3> corners(Mesh::FaceHandle f) const {
    std::array<P, 3> out;
    int k = 0;
    for (auto v : m.fv_range(f)) out[std::size_t(k++)] = m.point(v);
    return out;
  }
  double tolerance(double longest) const { return std::min(s.tolerance_max_m, s.tolerance_relative * longest); }

  // Collapse h (from -> to): `from` goes, its faces take `to`.
  bool try_collapse(Mesh::HalfedgeHandle h, double tol) {
    const auto from = m.from_vertex_handle(h), to = m.to_vertex_handle(h);
    if (m.property(locked, from) || !m.is_collapse_ok(h)) return false;
    const P moved = m.point(to), old = m.point(from);
    int slivers_before = 0, slivers_after = 0;
    // How far the surface moves: the removed vertex from the new triangles around `to`.
    double distance = std::numeric_limits<double>::infinity();
    std::vector<Mesh::HalfedgeHandle> incoming;  // in surviving faces, pointing to `from`
    for (auto f : m.vf_range(from)) {
      const auto c = corners(f);
      const TriangleQuality q0 = quality(c[0], c[1], c[2]);
      slivers_before += q0.cls != SliverClass::fine;
      bool has_to = false;
      for (auto v : m.fv_range(f)) has_to |= v == to;
      if (has_to) continue;  // removed with the edge
      std::array<P, 3> n = c;
      for (P& p : n)
        if (p == old) p = moved;
      const TriangleQuality q1 = quality(n[0], n[1], n[2]);
      if (q0.cls == SliverClass::fine && q1.cls != SliverClass::fine) return false;
      slivers_after += q1.cls != SliverClass::fine;
      const P n0 = unit_normal(c[0], c[1], c[2]), n1 = unit_normal(n[0], n[1], n[2]);
      if (n0.norm() > 0 && OpenMesh::dot(n0, n1) < kMinNormalCos) return false;
      distance = std::min(distance, point_triangle_distance(old, n[0], n[1], n[2]));
      for (auto hh : m.fh_range(f))
        if (m.to_vertex_handle(hh) == from) incoming.push_back(hh);
    }
    if (slivers_after >= slivers_before) return false;
    if (!std::isfinite(distance)) distance = (old - moved).norm();
    if (distance > tol) return false;
    const OpenMesh::Vec2f uv_to = m.property(uv, h);
    m.collapse(h);
    for (auto hh : incoming) m.property(uv, hh) = uv_to;
    report.collapses += 1;
    report.max_surface_distance_m = std::max(report.max_surface_distance_m, distance);
    return true;
  }

  // Flip the edge of `e` (opposite a cap's largest angle).
  bool try_flip(Mesh::EdgeHandle e, double tol) {
    if (m.property(feature, e) || m.is_boundary(e) || !m.is_flip_ok(e)) return false;
    const auto h0 = m.halfedge_handle(e, 0), h1 = m.halfedge_handle(e, 1);
    const auto a = m.to_vertex_handle(h0), b = m.to_vertex_handle(h1);
    const auto c = m.to_vertex_handle(m.next_halfedge_handle(h0)), d = m.to_vertex_handle(m.next_halfedge_handle(h1));
    const P pa = m.point(a), pb = m.point(b), pc = m.point(c), pd = m.point(d);
    // Delaunay: the angles facing the edge, at c and d, sum past 180 degrees.
    auto angle = [](const P& at, const P& p, const P& q) {
      const P u = p - at, v = q - at;
      return std::atan2(OpenMesh::cross(u, v).norm(), OpenMesh::dot(u, v));
    };
    if (angle(pc, pa, pb) + angle(pd, pa, pb) <= kPi) return false;
    // Before: h0 runs b -> a with c after it, face (b, a, c); h1 runs a -> b with d after it,
    // face (a, b, d). Their outline is a -> c -> b -> d, so the flipped pair, in the same
    // orientation, is (a, c, d) and (c, b, d).
    const auto f0 = m.face_handle(h0), f1 = m.face_handle(h1);
    const auto c0 = corners(f0), c1 = corners(f1);
    const TriangleQuality q0 = quality(c0[0], c0[1], c0[2]), q1 = quality(c1[0], c1[1], c1[2]);
    const P n_old = unit_normal(c0[0], c0[1], c0[2]) + unit_normal(c1[0], c1[1], c1[2]);
    const std::array<P, 3> t0{pb, pd, pc}, t1{pa, pc, pd};  // (c, b, d) from b, and (a, c, d)
    const TriangleQuality r0 = quality(t0[0], t0[1], t0[2]), r1 = quality(t1[0], t1[1], t1[2]);
    const int before = (q0.cls != SliverClass::fine) + (q1.cls != SliverClass::fine);
    const int after = (r0.cls != SliverClass::fine) + (r1.cls != SliverClass::fine);
    const int fine_before = 2 - before, fine_after = 2 - after;
    if (after >= before || fine_after < fine_before) return false;
    const P nn = n_old.norm() > 0 ? n_old / n_old.norm() : P(0, 0, 0);
    for (const auto& t : {t0, t1}) {
      const P n1 = unit_normal(t[0], t[1], t[2]);
      if (nn.norm() > 0 && OpenMesh::dot(nn, n1) < kMinNormalCos) return false;
    }
    // The two triangulations of the quad differ most where their diagonals cross.
    const P mid_ab = (pa + pb) * 0.5, mid_cd = (pc + pd) * 0.5;
    const double distance =
        std::max(std::min(point_triangle_distance(mid_ab, t0[0], t0[1], t0[2]), point_triangle_distance(mid_ab, t1[0], t1[1], t1[2])),
                 std::min(point_triangle_distance(mid_cd, c0[0], c0[1], c0[2]), point_triangle_distance(mid_cd, c1[0], c1[1], c1[2])));
    if (distance > tol) return false;
    // Corner UVs per vertex (the edge is not a seam, so a and b agree on both sides).
    std::map<int, OpenMesh::Vec2f> uv_of;
    for (auto f : {f0, f1})
      for (auto hh : m.fh_range(f)) uv_of[m.to_vertex_handle(hh).idx()] = m.property(uv, hh);
    m.flip(e);
    for (auto f : {m.face_handle(m.halfedge_handle(e, 0)), m.face_handle(m.halfedge_handle(e, 1))})
      for (auto hh : m.fh_range(f)) m.property(uv, hh) = uv_of[m.to_vertex_handle(hh).idx()];
    report.flips += 1;
    report.max_surface_distance_m = std::max(report.max_surface_distance_m, distance);
    return true;
  }

  // A cap whose long edge cannot flip: split that edge at the foot of the apex and collapse
  // the apex onto the foot (the apex moves by the cap's height). Undone when the collapse
  // is refused, so the mesh is as it was.
  bool try_split_and_collapse(Mesh::HalfedgeHandle long_edge, double tol) {
    const auto a = m.from_vertex_handle(long_edge), b = m.to_vertex_handle(long_edge);
    const auto apex = m.to_vertex_handle(m.next_halfedge_handle(long_edge));
    if (m.property(locked, apex)) return false;
    const P pa = m.point(a), pb = m.point(b), pc = m.point(apex);
    const P ab = pb - pa;
    const double t = OpenMesh::dot(pc - pa, ab) / OpenMesh::dot(ab, ab);
    if (!(t > 0.02 && t < 0.98)) return false;
    const P foot = pa + ab * t;
    if ((pc - foot).norm() > tol) return false;
    // The triangle across the edge is split in two: a fine one must stay fine.
    const auto across = m.opposite_halfedge_handle(long_edge);
    Mesh::VertexHandle d;
    if (!m.is_boundary(across)) {
      d = m.to_vertex_handle(m.next_halfedge_handle(across));
      const P pd = m.point(d);
      if (quality(pb, pa, pd).cls == SliverClass::fine &&
          (quality(pb, foot, pd).cls != SliverClass::fine || quality(foot, pa, pd).cls != SliverClass::fine))
        return false;
    }
    // UVs per side, the new vertex's interpolated on each.
    std::map<int, OpenMesh::Vec2f> cap_side, other_side;
    for (auto hh : m.fh_range(m.face_handle(long_edge))) cap_side[m.to_vertex_handle(hh).idx()] = m.property(uv, hh);
    if (d.is_valid())
      for (auto hh : m.fh_range(m.face_handle(across))) other_side[m.to_vertex_handle(hh).idx()] = m.property(uv, hh);
    const Mesh::EdgeHandle e = m.edge_handle(long_edge);
    const bool was_feature = m.property(feature, e);
    const auto vf = m.split_copy(e, foot);
    m.property(locked, vf) = was_feature;
    m.property(source_vertex, vf) = kNewVertex;
    auto mix = [&](std::map<int, OpenMesh::Vec2f>& side) {
      side[vf.idx()] = side[a.idx()] * float(1 - t) + side[b.idx()] * float(t);
    };
    mix(cap_side);
    if (d.is_valid()) mix(other_side);
    for (auto f : m.vf_range(vf)) {
      bool on_cap_side = false;
      for (auto v : m.fv_range(f)) on_cap_side |= v == apex;
      auto& side = on_cap_side ? cap_side : other_side;
      for (auto hh : m.fh_range(f)) m.property(uv, hh) = side[m.to_vertex_handle(hh).idx()];
    }
    for (auto ve : m.ve_range(vf)) {
      const auto h = m.halfedge_handle(ve, 0);
      const auto other = m.from_vertex_handle(h) == vf ? m.to_vertex_handle(h) : m.from_vertex_handle(h);
      m.property(feature, ve) = (other == a || other == b) && was_feature;
    }
    const std::size_t collapses = report.collapses;
    if (try_collapse(m.find_halfedge(apex, vf), tol)) {
      report.collapses = collapses;  // counted as the split it completes
      report.splits += 1;
      return true;
    }
    // Undo: collapsing the new vertex into a gives back the two triangles as they were.
    const auto back = m.find_halfedge(vf, a);
    if (back.is_valid() && m.is_collapse_ok(back)) {
      std::vector<std::pair<Mesh::HalfedgeHandle, OpenMesh::Vec2f>> incoming;
      for (auto f : m.vf_range(vf)) {
        bool has_a = false, on_cap_side = false;
        for (auto v : m.fv_range(f)) has_a |= v == a, on_cap_side |= v == apex;
        if (has_a) continue;
        for (auto hh : m.fh_range(f))
          if (m.to_vertex_handle(hh) == vf) incoming.push_back({hh, (on_cap_side ? cap_side : other_side)[a.idx()]});
      }
      m.collapse(back);
      for (const auto& [hh, u] : incoming) m.property(uv, hh) = u;
    }
    return false;
  }

  bool fix_face(Mesh::FaceHandle f) {
    const auto c = corners(f);
    const TriangleQuality q = quality(c[0], c[1], c[2]);
    if (q.cls == SliverClass::fine) return false;
    const double tol = tolerance(q.longest_m);
    if (q.cls == SliverClass::cap) {
      // The edge opposite the largest angle.
      Mesh::HalfedgeHandle best;
      double best_len = -1;
      for (auto hh : m.fh_range(f)) {
        const double len = m.calc_edge_length(hh);
        if (len > best_len) best_len = len, best = hh;
      }
      if (try_flip(m.edge_handle(best), tol) || try_split_and_collapse(best, tol)) return true;
    }
    // Needles, degenerate triangles, and caps that cannot flip: collapse the shortest edge
    // that may go, shortest first, either way round.
    std::vector<std::pair<double, Mesh::HalfedgeHandle>> edges;
    for (auto hh : m.fh_range(f)) edges.push_back({m.calc_edge_length(hh), hh});
    std::sort(edges.begin(), edges.end(), [](const auto& x, const auto& y) { return x.first < y.first; });
    for (const auto& [len, hh] : edges) {
      if (try_collapse(hh, tol) || try_collapse(m.opposite_halfedge_handle(hh), tol)) return true;
    }
    return false;
  }
};

}  // namespace

SliverMesh sliver_mesh_from_scene(const Scene& scene) {
  SliverMesh out;
  std::map<Vec3d, std::uint32_t> welded;
  std::vector<std::uint32_t> remap(scene.positions.size());
  for (std::size_t i = 0; i < scene.positions.size(); ++i) {
    auto [it, inserted] = welded.try_emplace(scene.positions[i], std::uint32_t(out.positions.size()));
    if (inserted) {
      out.positions.push_back(scene.positions[i]);
      out.locked.push_back(0);
    }
    remap[i] = it->second;
    // The talk's vertex-colour displacement lock: a vertex painted below full displacement
    // marks a seam or hard edge the displaced surface must keep, so the fix-up leaves it.
    if (i < scene.color_red.size() && scene.color_red[i] < 1.0f) out.locked[it->second] = 1;
  }
  for (std::size_t t = 0; t < scene.triangles.size(); ++t) {
    const auto& tri = scene.triangles[t];
    out.triangles.push_back({remap[tri[0]], remap[tri[1]], remap[tri[2]]});
    std::array<Vec2f, 3> uv{};
    for (int k = 0; k < 3; ++k) uv[std::size_t(k)] = tri[std::size_t(k)] < scene.uvs.size() ? scene.uvs[tri[std::size_t(k)]] : Vec2f{0, 0};
    out.corner_uvs.push_back(uv);
    out.group.push_back(scene.triangle_primitive[t]);
  }
  return out;
}

SliverSummary summarize_slivers(const SliverMesh& mesh, const SliverThresholds& t) {
  Scene s;
  s.positions = mesh.positions;
  s.triangles = mesh.triangles;
  SliverSummary summary;
  (void)scene_quality(s, t, summary);
  return summary;
}

SliverFixReport fix_slivers(SliverMesh& mesh, const SliverFixSettings& settings) {
  SliverFixReport report;
  report.before = summarize_slivers(mesh, settings.thresholds);
  Mesh m;
  std::vector<Mesh::VertexHandle> vh;
  vh.reserve(mesh.positions.size());
  for (const Vec3d& p : mesh.positions) vh.push_back(m.add_vertex(P(p[0], p[1], p[2])));
  OpenMesh::FPropHandleT<std::uint32_t> group;
  m.add_property(group);
  Fixer fx{m, settings, OpenMesh::VPropHandleT<bool>(), OpenMesh::EPropHandleT<bool>(),
           OpenMesh::HPropHandleT<OpenMesh::Vec2f>(), OpenMesh::VPropHandleT<std::uint32_t>(), report};
  m.add_property(fx.locked);
  m.add_property(fx.feature);
  m.add_property(fx.uv);
  m.add_property(fx.source_vertex);  // survives garbage collection
  for (auto v : m.vertices()) m.property(fx.source_vertex, v) = std::uint32_t(v.idx());
  for (auto v : m.vertices()) m.property(fx.locked, v) = !mesh.locked.empty() && mesh.locked[std::size_t(v.idx())];
  // Triangles OpenMesh cannot take (a repeated vertex, a third face on an edge) stay as they
  // are, and so do their vertices.
  std::vector<std::size_t> unfixable;
  omerr().disable();  // OpenMesh logs every face it refuses; the report counts them instead
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
    const auto& tri = mesh.triangles[t];
    Mesh::FaceHandle f;
    if (tri[0] != tri[1] && tri[1] != tri[2] && tri[0] != tri[2]) f = m.add_face(vh[tri[0]], vh[tri[1]], vh[tri[2]]);
    if (!f.is_valid()) {
      unfixable.push_back(t);
      for (std::uint32_t v : tri) m.property(fx.locked, vh[v]) = true;
      continue;
    }
    m.property(group, f) = mesh.group.empty() ? 0 : mesh.group[t];
    for (auto hh : m.fh_range(f)) {
      const auto to = m.to_vertex_handle(hh);
      for (int k = 0; k < 3; ++k)
        if (vh[tri[std::size_t(k)]] == to) {
          const Vec2f& u = mesh.corner_uvs.empty() ? Vec2f{0, 0} : mesh.corner_uvs[t][std::size_t(k)];
          m.property(fx.uv, hh) = OpenMesh::Vec2f(u[0], u[1]);
        }
    }
  }
  omerr().enable();
  report.unfixable_triangles = unfixable.size();
  // Features and locks.
  const double crease_cos = std::cos(settings.crease_angle_deg * kPi / 180.0);
  for (auto e : m.edges()) {
    bool feature = m.is_boundary(e);
    if (!feature) {
      const auto h0 = m.halfedge_handle(e, 0), h1 = m.halfedge_handle(e, 1);
      const auto f0 = m.face_handle(h0), f1 = m.face_handle(h1);
      const auto c0 = fx.corners(f0), c1 = fx.corners(f1);
      const P n0 = unit_normal(c0[0], c0[1], c0[2]), n1 = unit_normal(c1[0], c1[1], c1[2]);
      feature = m.property(group, f0) != m.property(group, f1) ||
                (n0.norm() > 0 && n1.norm() > 0 && OpenMesh::dot(n0, n1) < crease_cos);
      // A UV seam: either end has a different UV on the two sides.
      // h0 points to a in f0; in f1 the halfedge before h1 points to a.
      const OpenMesh::Vec2f a0 = m.property(fx.uv, h0), b1 = m.property(fx.uv, h1);
      const OpenMesh::Vec2f a1 = m.property(fx.uv, m.prev_halfedge_handle(h1));
      const OpenMesh::Vec2f b0 = m.property(fx.uv, m.prev_halfedge_handle(h0));
      feature = feature || a0 != a1 || b0 != b1;
    }
    m.property(fx.feature, e) = feature;
    if (feature) {
      m.property(fx.locked, m.to_vertex_handle(m.halfedge_handle(e, 0))) = true;
      m.property(fx.locked, m.to_vertex_handle(m.halfedge_handle(e, 1))) = true;
    }
  }
  for (auto v : m.vertices()) {
    if (m.is_boundary(v)) m.property(fx.locked, v) = true;
    report.locked_vertices += m.property(fx.locked, v);
  }
  // Passes in face order (deterministic), until nothing changes.
  for (int pass = 0; pass < settings.max_passes; ++pass) {
    std::size_t moves = 0;
    for (std::size_t i = 0; i < m.n_faces(); ++i) {
      const Mesh::FaceHandle f{int(i)};
      if (m.status(f).deleted()) continue;
      moves += fx.fix_face(f);
    }
    report.passes += 1;
    if (moves == 0) break;
  }
  m.garbage_collection();
  // Back to plain arrays: OpenMesh's vertices (collapsed ones gone), then the unfixable
  // triangles with the vertices they had.
  SliverMesh out;
  std::map<int, std::uint32_t> index_of;
  std::map<std::uint32_t, std::uint32_t> from_source;  // input vertex -> output vertex
  for (auto v : m.vertices()) {
    if (m.property(fx.source_vertex, v) != Fixer::kNewVertex)
      from_source[m.property(fx.source_vertex, v)] = std::uint32_t(out.positions.size());
    index_of[v.idx()] = std::uint32_t(out.positions.size());
    out.positions.push_back(vec(m.point(v)));
    out.locked.push_back(m.property(fx.locked, v) ? 1 : 0);
  }
  for (auto f : m.faces()) {
    std::array<std::uint32_t, 3> tri{};
    std::array<Vec2f, 3> uv{};
    int k = 0;
    for (auto hh : m.fh_range(f)) {
      tri[std::size_t(k)] = index_of[m.to_vertex_handle(hh).idx()];
      const OpenMesh::Vec2f u = m.property(fx.uv, hh);
      uv[std::size_t(k)] = {u[0], u[1]};
      ++k;
    }
    out.triangles.push_back(tri);
    out.corner_uvs.push_back(uv);
    out.group.push_back(m.property(group, f));
  }
  for (std::size_t t : unfixable) {
    std::array<std::uint32_t, 3> tri{};  // their vertices are locked, so all still there
    for (int k = 0; k < 3; ++k) tri[std::size_t(k)] = from_source.at(mesh.triangles[t][std::size_t(k)]);
    out.triangles.push_back(tri);
    out.corner_uvs.push_back(mesh.corner_uvs.empty() ? std::array<Vec2f, 3>{} : mesh.corner_uvs[t]);
    out.group.push_back(mesh.group.empty() ? 0 : mesh.group[t]);
  }
  mesh = std::move(out);
  report.after = summarize_slivers(mesh, settings.thresholds);
  return report;
}

SliverFixReport fix_scene_slivers(Scene& scene, const SliverFixSettings& settings) {
  // Normals as the input had them at each (position, UV): collapses move a vertex onto
  // another and flips move none; a split's new vertex takes its first triangle's normal.
  // Colours likewise; locked vertices (painted below 1) are never moved, so only a split's
  // new vertex lacks one, and it takes its first triangle's lowest (the safer: less motion).
  std::map<std::pair<Vec3d, Vec2f>, std::pair<Vec3f, float>> normal_at;
  for (std::size_t v = 0; v < scene.positions.size(); ++v)
    normal_at.try_emplace({scene.positions[v], v < scene.uvs.size() ? scene.uvs[v] : Vec2f{0, 0}},
                          v < scene.normals.size() ? scene.normals[v] : Vec3f{0, 1, 0},
                          v < scene.color_red.size() ? scene.color_red[v] : 1.0f);
  SliverMesh m = sliver_mesh_from_scene(scene);
  const SliverFixReport report = fix_slivers(m, settings);
  std::vector<std::size_t> order(m.triangles.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return m.group[a] < m.group[b]; });
  Scene& s = scene;
  s.positions.clear();
  s.normals.clear();
  s.uvs.clear();
  s.color_red.clear();
  s.triangles.clear();
  s.triangle_primitive.clear();
  for (Primitive& p : s.primitives) p.first_vertex = p.vertex_count = p.first_triangle = p.triangle_count = 0;
  std::map<std::tuple<std::uint32_t, Vec3d, Vec2f>, std::uint32_t> vertex_of;
  s.stats.degenerate_triangles = 0;
  for (std::size_t t : order) {
    const std::uint32_t prim = m.group[t];
    Primitive& p = s.primitives[prim];
    if (p.triangle_count == 0) {
      p.first_triangle = std::uint32_t(s.triangles.size());
      p.first_vertex = std::uint32_t(s.positions.size());
    }
    std::array<std::uint32_t, 3> tri{};
    for (int k = 0; k < 3; ++k) {
      const Vec3d& pos = m.positions[m.triangles[t][std::size_t(k)]];
      const Vec2f uv = m.corner_uvs[t][std::size_t(k)];
      auto [it, inserted] = vertex_of.try_emplace({prim, pos, uv}, std::uint32_t(s.positions.size()));
      if (inserted) {
        s.positions.push_back(pos);
        s.uvs.push_back(uv);
        const auto n = normal_at.find({pos, uv});
        if (n != normal_at.end()) {
          s.normals.push_back(n->second.first);
          s.color_red.push_back(n->second.second);
        } else {
          const auto& tr = m.triangles[t];
          const P g = unit_normal(P(m.positions[tr[0]].data()), P(m.positions[tr[1]].data()), P(m.positions[tr[2]].data()));
          s.normals.push_back({float(g[0]), float(g[1]), float(g[2])});
          float lowest = 1.0f;
          for (int c = 0; c < 3; ++c) {
            const auto corner = normal_at.find({m.positions[tr[std::size_t(c)]], m.corner_uvs[t][std::size_t(c)]});
            if (corner != normal_at.end()) lowest = std::min(lowest, corner->second.second);
          }
          s.color_red.push_back(lowest);
        }
        p.vertex_count += 1;
      }
      tri[std::size_t(k)] = it->second;
    }
    s.triangles.push_back(tri);
    s.triangle_primitive.push_back(prim);
    p.triangle_count += 1;
    if (is_degenerate_triangle(s.positions[tri[0]], s.positions[tri[1]], s.positions[tri[2]])) s.stats.degenerate_triangles += 1;
  }
  update_bounds(s);
  return report;
}

}  // namespace probeforge::bake
