#include "probeforge/bake/gltf_export.h"

#include <tiny_gltf.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <map>
#include <sstream>

#include "probeforge/bake/error.h"
#include "probeforge/formats/file_io.h"
#include "gltf_load.h"
#include "transform.h"

namespace probeforge::bake {
namespace {

tinygltf::Model load_model(const std::filesystem::path& source) {
  tinygltf::Model model;
  std::string err, warn;
  if (!detail::load_gltf_model(source.string(), model, err, warn))
    throw Error(source.string() + ": " + (err.empty() ? std::string("tinygltf could not read the file") : err));
  return model;
}

// The inverse of an affine node transform (column-major), or false when it is singular.
bool invert_affine(const Transform& m, Transform& out) {
  const double det = determinant3(m);
  if (!(std::fabs(det) > 1e-300) || !std::isfinite(det)) return false;
  const Transform cof = inverse_transpose3(m);  // sign(det) x cofactors, as (M^-1)^T up to |det|
  const double scale = (det < 0 ? -1.0 : 1.0) / det;
  out = identity_transform();
  for (int row = 0; row < 3; ++row)
    for (int col = 0; col < 3; ++col) out[std::size_t(col * 4 + row)] = cof[std::size_t(row * 4 + col)] * scale;
  for (int row = 0; row < 3; ++row)
    out[std::size_t(12 + row)] = -(out[std::size_t(row)] * m[12] + out[std::size_t(4 + row)] * m[13] + out[std::size_t(8 + row)] * m[14]);
  return true;
}

// Raw bytes of element i of a plain (non-sparse, buffer-backed) accessor, or nullptr.
const unsigned char* element(const tinygltf::Model& m, const tinygltf::Accessor& a, std::size_t i, std::size_t& size) {
  if (a.bufferView < 0 || std::size_t(a.bufferView) >= m.bufferViews.size() || a.sparse.isSparse) return nullptr;
  const tinygltf::BufferView& v = m.bufferViews[std::size_t(a.bufferView)];
  if (v.buffer < 0 || std::size_t(v.buffer) >= m.buffers.size()) return nullptr;
  const int comp = tinygltf::GetComponentSizeInBytes(std::uint32_t(a.componentType));
  const int n = tinygltf::GetNumComponentsInType(std::uint32_t(a.type));
  if (comp <= 0 || n <= 0) return nullptr;
  size = std::size_t(comp) * std::size_t(n);
  const std::size_t stride = v.byteStride ? v.byteStride : size;
  const std::size_t at = v.byteOffset + a.byteOffset + i * stride;
  const std::vector<unsigned char>& data = m.buffers[std::size_t(v.buffer)].data;
  if (i >= a.count || at + size > data.size()) return nullptr;
  return data.data() + at;
}

struct NewBuffer {
  tinygltf::Model& model;
  int buffer;
  int add(const void* data, std::size_t bytes, int target) {
    std::vector<unsigned char>& b = model.buffers[std::size_t(buffer)].data;
    while (b.size() % 4) b.push_back(0);
    tinygltf::BufferView view;
    view.buffer = buffer;
    view.byteOffset = b.size();
    view.byteLength = bytes;
    view.target = target;
    const auto* p = static_cast<const unsigned char*>(data);
    b.insert(b.end(), p, p + bytes);
    model.bufferViews.push_back(view);
    return int(model.bufferViews.size() - 1);
  }
  int accessor(const void* data, std::size_t count, int component_type, int type, std::size_t element_bytes, int target) {
    tinygltf::Accessor a;
    a.bufferView = add(data, count * element_bytes, target);
    a.componentType = component_type;
    a.type = type;
    a.count = count;
    model.accessors.push_back(a);
    return int(model.accessors.size() - 1);
  }
};

// Drops the accessors nothing uses any more (the replaced geometry) and the buffer views
// only they used, and packs what is left into one buffer, so the output is not the input
// plus the fixed geometry.
void compact(tinygltf::Model& m) {
  std::vector<int> accessor_map(m.accessors.size(), -1);
  auto use_accessor = [&](int& a) {
    if (a < 0 || std::size_t(a) >= m.accessors.size()) return;
    if (accessor_map[std::size_t(a)] < 0) accessor_map[std::size_t(a)] = 0;  // mark
  };
  for (tinygltf::Mesh& mesh : m.meshes)
    for (tinygltf::Primitive& p : mesh.primitives) {
      for (auto& [name, a] : p.attributes) use_accessor(a);
      use_accessor(p.indices);
      for (auto& target : p.targets)
        for (auto& [name, a] : target) use_accessor(a);
    }
  for (tinygltf::Skin& skin : m.skins) use_accessor(skin.inverseBindMatrices);
  for (tinygltf::Animation& anim : m.animations)
    for (tinygltf::AnimationSampler& sampler : anim.samplers) use_accessor(sampler.input), use_accessor(sampler.output);
  std::vector<tinygltf::Accessor> accessors;
  for (std::size_t i = 0; i < m.accessors.size(); ++i)
    if (accessor_map[i] == 0) {
      accessor_map[i] = int(accessors.size());
      accessors.push_back(m.accessors[i]);
    }
  auto remap_accessor = [&](int& a) {
    if (a >= 0 && std::size_t(a) < accessor_map.size()) a = accessor_map[std::size_t(a)];
  };
  for (tinygltf::Mesh& mesh : m.meshes)
    for (tinygltf::Primitive& p : mesh.primitives) {
      for (auto& [name, a] : p.attributes) remap_accessor(a);
      remap_accessor(p.indices);
      for (auto& target : p.targets)
        for (auto& [name, a] : target) remap_accessor(a);
    }
  for (tinygltf::Skin& skin : m.skins) remap_accessor(skin.inverseBindMatrices);
  for (tinygltf::Animation& anim : m.animations)
    for (tinygltf::AnimationSampler& sampler : anim.samplers) remap_accessor(sampler.input), remap_accessor(sampler.output);
  m.accessors = std::move(accessors);
  // Buffer views still used, copied into one new buffer.
  std::vector<int> view_map(m.bufferViews.size(), -1);
  std::vector<int*> view_refs;
  for (tinygltf::Accessor& a : m.accessors) {
    view_refs.push_back(&a.bufferView);
    if (a.sparse.isSparse) view_refs.push_back(&a.sparse.indices.bufferView), view_refs.push_back(&a.sparse.values.bufferView);
  }
  for (tinygltf::Image& image : m.images) view_refs.push_back(&image.bufferView);
  tinygltf::Buffer packed;
  std::vector<tinygltf::BufferView> views;
  for (int* ref : view_refs) {
    const int v = *ref;
    if (v < 0 || std::size_t(v) >= view_map.size()) continue;
    if (view_map[std::size_t(v)] < 0) {
      tinygltf::BufferView view = m.bufferViews[std::size_t(v)];
      const std::vector<unsigned char>& from = m.buffers[std::size_t(view.buffer)].data;
      while (packed.data.size() % 16) packed.data.push_back(0);
      const std::size_t begin = std::min(view.byteOffset, from.size());
      const std::size_t end = std::min(view.byteOffset + view.byteLength, from.size());
      view.byteOffset = packed.data.size();
      view.buffer = 0;
      packed.data.insert(packed.data.end(), from.begin() + std::ptrdiff_t(begin), from.begin() + std::ptrdiff_t(end));
      view_map[std::size_t(v)] = int(views.size());
      views.push_back(view);
    }
    *ref = view_map[std::size_t(v)];
  }
  m.bufferViews = std::move(views);
  m.buffers.assign(1, std::move(packed));
}

}  // namespace

void export_fixed_gltf(const std::filesystem::path& source, const Scene& original, const Scene& fixed,
                       const std::filesystem::path& out, std::vector<std::string>& warnings) {
  const std::string file = source.string();
  if (original.primitives.size() != fixed.primitives.size())
    throw Error(out.string() + ": the fixed scene's primitives do not match the source's");
  tinygltf::Model model = load_model(source);
  const std::vector<tinygltf::Mesh> source_meshes = model.meshes;  // as read, before any change
  const std::size_t source_accessors = model.accessors.size();
  model.buffers.emplace_back();
  NewBuffer buffer{model, int(model.buffers.size() - 1)};
  std::map<int, int> mesh_of_node;    // node -> the mesh it draws in the output
  std::map<int, int> first_node_of;   // source mesh -> the first node that kept it
  for (std::size_t pi = 0; pi < fixed.primitives.size(); ++pi) {
    const Primitive& fp = fixed.primitives[pi];
    const Primitive& op = original.primitives[pi];
    if (fp.mesh < 0 || std::size_t(fp.mesh) >= model.meshes.size() || fp.node < 0 ||
        std::size_t(fp.node) >= model.nodes.size())
      continue;  // not from a glTF mesh (cannot happen for import_gltf scenes)
    const std::string where = file + ": " + fp.name;
    // One output mesh per drawing node: the first node keeps the source mesh, later ones copy it.
    int mesh = fp.mesh;
    if (auto it = mesh_of_node.find(fp.node); it != mesh_of_node.end()) {
      mesh = it->second;
    } else {
      auto [first, inserted] = first_node_of.try_emplace(fp.mesh, fp.node);
      if (!inserted && first->second != fp.node) {
        model.meshes.push_back(source_meshes[std::size_t(fp.mesh)]);
        mesh = int(model.meshes.size() - 1);
        model.nodes[std::size_t(fp.node)].mesh = mesh;
      }
      mesh_of_node[fp.node] = mesh;
    }
    if (fp.primitive < 0 || std::size_t(fp.primitive) >= model.meshes[std::size_t(mesh)].primitives.size()) continue;
    tinygltf::Primitive& prim = model.meshes[std::size_t(mesh)].primitives[std::size_t(fp.primitive)];
    const tinygltf::Primitive& source_prim = source_meshes[std::size_t(fp.mesh)].primitives[std::size_t(fp.primitive)];
    Transform world = identity_transform(), local;
    for (const NodeInfo& n : fixed.nodes)
      if (n.index == fp.node) world = n.world_from_node;
    if (!invert_affine(world, local))
      throw Error(where + ": the node's transform is singular, so its fixed geometry cannot be written back");
    if (!prim.targets.empty()) {
      warnings.push_back(where + ": morph targets dropped (they cannot follow the fix's new topology)");
      prim.targets.clear();
    }
    // Source vertex of each fixed vertex: same world position and UV, else the nearest.
    std::map<std::pair<Vec3d, Vec2f>, std::uint32_t> source_of;
    for (std::uint32_t v = 0; v < op.vertex_count; ++v)
      source_of.try_emplace({original.positions[op.first_vertex + v], original.uvs[op.first_vertex + v]}, v);
    std::vector<std::uint32_t> source_vertex(fp.vertex_count, 0);
    for (std::uint32_t v = 0; v < fp.vertex_count; ++v) {
      const Vec3d& p = fixed.positions[fp.first_vertex + v];
      if (auto it = source_of.find({p, fixed.uvs[fp.first_vertex + v]}); it != source_of.end()) {
        source_vertex[v] = it->second;
        continue;
      }
      double best = std::numeric_limits<double>::infinity();
      for (std::uint32_t s = 0; s < op.vertex_count; ++s) {
        const Vec3d d = sub(original.positions[op.first_vertex + s], p);
        if (dot(d, d) < best) best = dot(d, d), source_vertex[v] = s;
      }
    }
    std::map<std::string, int> attributes;
    for (const auto& [name, accessor_index] : source_prim.attributes) {
      if (name == "POSITION") {
        std::vector<float> xyz;
        std::vector<double> lo(3, std::numeric_limits<double>::infinity()), hi(3, -std::numeric_limits<double>::infinity());
        for (std::uint32_t v = 0; v < fp.vertex_count; ++v) {
          const Vec3d q = transform_point(local, fixed.positions[fp.first_vertex + v]);
          for (int a = 0; a < 3; ++a) {
            xyz.push_back(float(q[std::size_t(a)]));
            lo[std::size_t(a)] = std::min(lo[std::size_t(a)], double(xyz.back()));
            hi[std::size_t(a)] = std::max(hi[std::size_t(a)], double(xyz.back()));
          }
        }
        const int a = buffer.accessor(xyz.data(), fp.vertex_count, TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC3, 12,
                                      TINYGLTF_TARGET_ARRAY_BUFFER);
        if (fp.vertex_count) model.accessors[std::size_t(a)].minValues = lo, model.accessors[std::size_t(a)].maxValues = hi;
        attributes[name] = a;
      } else if (name == "NORMAL") {
        // n_world is (M^-1)^T n_local normalised, so n_local is M^T n_world normalised.
        std::vector<float> n3;
        for (std::uint32_t v = 0; v < fp.vertex_count; ++v) {
          const Vec3f& n = fixed.normals[fp.first_vertex + v];
          const Vec3d l = normalize({world[0] * n[0] + world[1] * n[1] + world[2] * n[2],
                                     world[4] * n[0] + world[5] * n[1] + world[6] * n[2],
                                     world[8] * n[0] + world[9] * n[1] + world[10] * n[2]});
          n3.insert(n3.end(), {float(l[0]), float(l[1]), float(l[2])});
        }
        attributes[name] = buffer.accessor(n3.data(), fp.vertex_count, TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC3,
                                           12, TINYGLTF_TARGET_ARRAY_BUFFER);
      } else if (name == "TEXCOORD_0") {
        std::vector<float> uv;
        for (std::uint32_t v = 0; v < fp.vertex_count; ++v) {
          const Vec2f& t = fixed.uvs[fp.first_vertex + v];
          uv.insert(uv.end(), {t[0], t[1]});
        }
        attributes[name] = buffer.accessor(uv.data(), fp.vertex_count, TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC2, 8,
                                           TINYGLTF_TARGET_ARRAY_BUFFER);
      } else {
        if (accessor_index < 0 || std::size_t(accessor_index) >= source_accessors) continue;
        const tinygltf::Accessor src = model.accessors[std::size_t(accessor_index)];
        std::size_t size = 0;
        std::vector<unsigned char> bytes;
        bool ok = true;
        for (std::uint32_t v = 0; v < fp.vertex_count && ok; ++v) {
          const unsigned char* e = element(model, src, source_vertex[v], size);
          ok = e != nullptr;
          if (ok) bytes.insert(bytes.end(), e, e + size);
        }
        if (!ok || fp.vertex_count == 0) {
          warnings.push_back(where + ": attribute " + name + " dropped (sparse or not in a buffer)");
          continue;
        }
        const int a = buffer.accessor(bytes.data(), fp.vertex_count, src.componentType, src.type, size,
                                      TINYGLTF_TARGET_ARRAY_BUFFER);
        model.accessors[std::size_t(a)].normalized = src.normalized;
        attributes[name] = a;
      }
    }
    std::vector<std::uint32_t> indices;
    for (std::uint32_t t = fp.first_triangle; t < fp.first_triangle + fp.triangle_count; ++t)
      for (std::uint32_t v : fixed.triangles[t]) indices.push_back(v - fp.first_vertex);
    prim.attributes = attributes;
    prim.indices = buffer.accessor(indices.data(), indices.size(), TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT,
                                   TINYGLTF_TYPE_SCALAR, 4, TINYGLTF_TARGET_ELEMENT_ARRAY_BUFFER);
    prim.mode = TINYGLTF_MODE_TRIANGLES;
  }
  std::string ext = out.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return char(std::tolower(c)); });
  const bool binary = ext == ".glb";
  compact(model);
  std::ostringstream stream;
  tinygltf::TinyGLTF writer;
  if (!writer.WriteGltfSceneToStream(&model, stream, !binary, binary))
    throw Error(out.string() + ": tinygltf could not write the fixed scene");
  if (formats::Status s = formats::write_text_atomic(out, stream.str()); !s) throw Error(s.message);
}

}  // namespace probeforge::bake
