#include "probeforge/bake/mesh_import.h"

#include <OpenMesh/Core/IO/MeshIO.hh>
#include <OpenMesh/Core/Mesh/TriMesh_ArrayKernelT.hh>

#include <cmath>
#include <limits>

#include "probeforge/bake/error.h"
#include "probeforge/bake/gltf_import.h"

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
  if (!OpenMesh::IO::read_mesh(mesh, file, options))
    throw Error(file + ": OpenMesh could not read the mesh (malformed, or not OBJ/PLY/OFF/STL)");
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
  Primitive prim;
  prim.name = path.filename().string();
  prim.vertex_count = std::uint32_t(scene.positions.size());
  prim.triangle_count = std::uint32_t(scene.triangles.size());
  scene.primitives.push_back(prim);
  update_bounds(scene);
  return scene;
}

Scene import_scene_file(const std::filesystem::path& path) {
  const std::string ext = lower_extension(path);
  if (ext == ".gltf" || ext == ".glb") return import_gltf(path);
  if (ext == ".obj" || ext == ".ply" || ext == ".off" || ext == ".stl") return import_mesh_file(path);
  throw Error(path.string() + ": unknown scene format \"" + ext +
              "\" (accepted: .gltf, .glb, .obj, .ply, .off, .stl)");
}

}  // namespace probeforge::bake
