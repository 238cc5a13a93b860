#include "probeforge/bake/mesh_import.h"

#include <OpenMesh/Core/IO/MeshIO.hh>
#include <OpenMesh/Core/Mesh/TriMesh_ArrayKernelT.hh>

#include <cmath>
#include <limits>

#include "probeforge/bake/error.h"
#include "probeforge/bake/gltf_import.h"
#include "probeforge/bake/sliver_fix.h"
#include "probeforge/formats/file_io.h"

#include <unistd.h>

namespace probeforge::bake {
namespace {

struct DoubleTraits : public OpenMesh::DefaultTraits {
  using Point = OpenMesh::Vec3d;
  using Normal = OpenMesh::Vec3d;
};
using TriMesh = OpenMesh::TriMesh_ArrayKernelT<DoubleTraits>;

std::string lower_extension(const std::filesystem::path& path) {
  std::string ext = path.extension().string();
  for (char& ch : ext) ch = char(std::tolower(static_cast<unsigned char>(ch)));
  return ext;
}

}  // namespace

Scene import_mesh_file(const std::filesystem::path& path) {
  const std::string file = path.string();
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) throw Error(file + ": no such file");
  TriMesh mesh;
  OpenMesh::IO::Options options;
  // OpenMesh prints its complaints to its own log; the result tells us whether it worked.
  // (Its complaints about faces it had to give vertices of their own go nowhere: the mesh
  // keeps those faces either way.)
  omerr().disable();
  omlog().disable();
  const bool read = OpenMesh::IO::read_mesh(mesh, file, options);
  omerr().enable();
  omlog().enable();
  if (!read) throw Error(file + ": OpenMesh could not read the mesh (malformed, or not OBJ/PLY/OFF/STL)");
  Scene scene;
  scene.source = file;
  Material mat;
  mat.name = "default";
  scene.materials.push_back(mat);
  scene.positions.reserve(mesh.n_vertices());
  for (const auto v : mesh.vertices()) {
    const OpenMesh::Vec3d p = mesh.point(v);
    if (!std::isfinite(p[0]) || !std::isfinite(p[1]) || !std::isfinite(p[2]))
      throw Error(file + ": vertex " + std::to_string(v.idx()) + " is NaN or Inf");
    scene.positions.push_back({p[0], p[1], p[2]});
  }
  for (const auto f : mesh.faces()) {
    std::array<std::uint32_t, 3> tri{};
    int k = 0;
    for (const auto v : mesh.fv_range(f)) tri[k++ % 3] = std::uint32_t(v.idx());
    scene.triangles.push_back(tri);
    scene.triangle_primitive.push_back(0);
    if (is_degenerate_triangle(scene.positions[tri[0]], scene.positions[tri[1]], scene.positions[tri[2]]))
      scene.stats.degenerate_triangles += 1;
  }
  if (scene.triangles.empty()) throw Error(file + ": the mesh has no triangles");
  mesh.request_face_normals();
  mesh.request_vertex_normals();
  mesh.update_normals();
  scene.normals.reserve(mesh.n_vertices());
  for (const auto v : mesh.vertices()) {
    const OpenMesh::Vec3d n = mesh.normal(v);
    scene.normals.push_back({float(n[0]), float(n[1]), float(n[2])});
  }
  scene.uvs.assign(scene.positions.size(), Vec2f{0, 0});
  scene.color_red.assign(scene.positions.size(), 1.0f);
  Primitive prim;
  prim.name = path.filename().string();
  prim.vertex_count = std::uint32_t(scene.positions.size());
  prim.triangle_count = std::uint32_t(scene.triangles.size());
  scene.primitives.push_back(prim);
  update_bounds(scene);
  return scene;
}

void export_mesh_file(const SliverMesh& mesh, const std::filesystem::path& path) {
  const std::string ext = lower_extension(path);
  if (ext != ".obj" && ext != ".ply" && ext != ".off" && ext != ".stl")
    throw Error(path.string() + ": cannot write this format (OBJ, PLY, OFF or STL; glTF output is not written yet)");
  TriMesh out;
  std::vector<TriMesh::VertexHandle> vh;
  vh.reserve(mesh.positions.size());
  for (const Vec3d& p : mesh.positions) vh.push_back(out.add_vertex(OpenMesh::Vec3d(p[0], p[1], p[2])));
  // A triangle OpenMesh cannot connect (a third one on an edge, a repeated vertex) is written
  // with vertices of its own, as OpenMesh's readers do: same geometry, unshared corners.
  omerr().disable();
  for (const auto& t : mesh.triangles)
    if (!out.add_face(vh[t[0]], vh[t[1]], vh[t[2]]).is_valid()) {
      std::array<TriMesh::VertexHandle, 3> own;
      for (int k = 0; k < 3; ++k) own[std::size_t(k)] = out.add_vertex(out.point(vh[t[std::size_t(k)]]));
      out.add_face(own[0], own[1], own[2]);
    }
  omerr().enable();
  // OpenMesh picks the writer by extension: the temporary file keeps it.
  const std::filesystem::path tmp =
      path.parent_path() / ("." + path.stem().string() + ".tmp." + std::to_string(::getpid()) + ext);
  OpenMesh::IO::Options options;
  if (ext == ".stl") {
    options += OpenMesh::IO::Options::Binary;
    out.request_face_normals();
    out.update_face_normals();
  }
  omlog().disable();
  const bool written = OpenMesh::IO::write_mesh(out, tmp.string(), options);
  omlog().enable();
  if (!written) {
    std::error_code ec;
    std::filesystem::remove(tmp, ec);
    throw Error(path.string() + ": cannot write the mesh");
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) {
    std::filesystem::remove(tmp, ec);
    throw Error(path.string() + ": cannot move the written mesh into place");
  }
}

Scene import_scene_file(const std::filesystem::path& path) {
  const std::string ext = lower_extension(path);
  if (ext == ".gltf" || ext == ".glb") return import_gltf(path);
  if (ext == ".obj" || ext == ".ply" || ext == ".off" || ext == ".stl") return import_mesh_file(path);
  throw Error(path.string() + ": unknown scene format \"" + ext +
              "\" (accepted: .gltf, .glb, .obj, .ply, .off, .stl)");
}

}  // namespace probeforge::bake
