#include "probeforge/bake/gltf_import.h"

#include <tiny_gltf.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <map>

#include "probeforge/bake/error.h"
#include "gltf_load.h"
#include "transform.h"

namespace probeforge::bake {
namespace {

constexpr int kMaxNodeDepth = 1024;
constexpr std::size_t kMaxZeroAccessorElements = 65536;  // an accessor without a bufferView

// Where an error happened, for messages: "scene.glb: mesh 3 primitive 0".
[[noreturn]] void fail(const std::string& file, const std::string& where, const std::string& what) {
  throw Error(file + ": " + (where.empty() ? "" : where + ": ") + what);
}

nlohmann::json to_json(const tinygltf::Value& v) {
  if (v.IsBool()) return v.Get<bool>();
  if (v.IsInt()) return v.Get<int>();
  if (v.IsNumber()) return v.GetNumberAsDouble();
  if (v.IsString()) return v.Get<std::string>();
  if (v.IsArray()) {
    nlohmann::json a = nlohmann::json::array();
    for (size_t i = 0; i < v.ArrayLen(); ++i) a.push_back(to_json(v.Get(int(i))));
    return a;
  }
  if (v.IsObject()) {
    nlohmann::json o = nlohmann::json::object();
    for (const std::string& k : v.Keys()) o[k] = to_json(v.Get(k));
    return o;
  }
  return nlohmann::json::object();  // null and binary extras carry nothing we use
}

// A checked view of an accessor's elements.
struct AccessorData {
  const unsigned char* base = nullptr;  // nullptr: no bufferView, every element is zero
  std::size_t stride = 0;
  std::size_t count = 0;
  int component_type = 0;
  int components = 0;
  bool normalized = false;
};

AccessorData resolve_accessor(const tinygltf::Model& m, int index, const std::string& file,
                              const std::string& where) {
  if (index < 0 || std::size_t(index) >= m.accessors.size())
    fail(file, where, "accessor " + std::to_string(index) + " does not exist (" +
                          std::to_string(m.accessors.size()) + " accessors)");
  const tinygltf::Accessor& a = m.accessors[index];
  const std::string at = where + ": accessor " + std::to_string(index);
  if (a.sparse.isSparse) fail(file, at, "sparse accessors are not supported");
  AccessorData d;
  d.count = a.count;
  d.component_type = a.componentType;
  d.components = tinygltf::GetNumComponentsInType(std::uint32_t(a.type));
  d.normalized = a.normalized;
  const int component_size = tinygltf::GetComponentSizeInBytes(std::uint32_t(a.componentType));
  if (d.components <= 0 || component_size <= 0)
    fail(file, at, "unknown type or componentType " + std::to_string(a.componentType));
  const std::size_t element_size = std::size_t(d.components) * std::size_t(component_size);
  if (a.bufferView < 0) {
    // All zeros (glTF 2.0, 3.6.2.3): its count is bounded by no bytes of the file, so a large
    // one would only allocate (2e9 zero positions took minutes and gigabytes; fuzzing found it).
    if (d.count > kMaxZeroAccessorElements)
      fail(file, at, "has no bufferView, so its " + std::to_string(d.count) +
                         " elements would all be zero; at most 65536 are accepted (and sparse accessors are not supported)");
    d.stride = element_size;
    return d;
  }
  if (std::size_t(a.bufferView) >= m.bufferViews.size())
    fail(file, at, "bufferView " + std::to_string(a.bufferView) + " does not exist");
  const tinygltf::BufferView& bv = m.bufferViews[a.bufferView];
  const std::string view_at = "bufferView " + std::to_string(a.bufferView);
  if (bv.buffer < 0 || std::size_t(bv.buffer) >= m.buffers.size())
    fail(file, view_at, "buffer " + std::to_string(bv.buffer) + " does not exist");
  const tinygltf::Buffer& buffer = m.buffers[bv.buffer];
  if (bv.byteOffset > buffer.data.size() || bv.byteLength > buffer.data.size() - bv.byteOffset)
    fail(file, view_at, "bytes " + std::to_string(bv.byteOffset) + ".." +
                            std::to_string(bv.byteOffset + bv.byteLength) + " run past the end of buffer " +
                            std::to_string(bv.buffer) + " (" + std::to_string(buffer.data.size()) +
                            " bytes: missing or short buffer)");
  d.stride = bv.byteStride ? bv.byteStride : element_size;
  if (d.stride < element_size)
    fail(file, view_at, "byteStride " + std::to_string(bv.byteStride) + " is smaller than an element (" +
                            std::to_string(element_size) + " bytes)");
  if (d.count > 0) {
    const std::size_t max = std::numeric_limits<std::size_t>::max();
    if (d.count - 1 > (max - element_size - a.byteOffset) / d.stride ||
        a.byteOffset + d.stride * (d.count - 1) + element_size > bv.byteLength)
      fail(file, at, std::to_string(d.count) + " elements at byteOffset " + std::to_string(a.byteOffset) +
                         " run past the end of " + view_at + " (" + std::to_string(bv.byteLength) + " bytes)");
  }
  d.base = buffer.data.data() + bv.byteOffset + a.byteOffset;
  return d;
}

// Component c of element i as a double (normalized integers mapped to [0, 1] / [-1, 1]).
double read_component(const AccessorData& d, std::size_t i, int c) {
  if (!d.base) return 0.0;
  const unsigned char* p = d.base + i * d.stride;
  switch (d.component_type) {
    case TINYGLTF_COMPONENT_TYPE_FLOAT: {
      float v;
      std::memcpy(&v, p + 4 * c, 4);
      return v;
    }
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE: {
      const double v = p[c];
      return d.normalized ? v / 255.0 : v;
    }
    case TINYGLTF_COMPONENT_TYPE_BYTE: {
      const double v = std::int8_t(p[c]);
      return d.normalized ? std::max(v / 127.0, -1.0) : v;
    }
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: {
      std::uint16_t v;
      std::memcpy(&v, p + 2 * c, 2);
      return d.normalized ? v / 65535.0 : v;
    }
    case TINYGLTF_COMPONENT_TYPE_SHORT: {
      std::int16_t v;
      std::memcpy(&v, p + 2 * c, 2);
      return d.normalized ? std::max(v / 32767.0, -1.0) : v;
    }
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT: {
      std::uint32_t v;
      std::memcpy(&v, p + 4 * c, 4);
      return v;
    }
  }
  return 0.0;
}

std::uint32_t read_index(const AccessorData& d, std::size_t i) {
  if (!d.base) return 0;
  const unsigned char* p = d.base + i * d.stride;
  switch (d.component_type) {
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE: return p[0];
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: {
      std::uint16_t v;
      std::memcpy(&v, p, 2);
      return v;
    }
    default: {
      std::uint32_t v;
      std::memcpy(&v, p, 4);
      return v;
    }
  }
}

const char* mode_name(int mode) {
  switch (mode) {
    case TINYGLTF_MODE_POINTS: return "POINTS";
    case TINYGLTF_MODE_LINE: return "LINES";
    case TINYGLTF_MODE_LINE_LOOP: return "LINE_LOOP";
    case TINYGLTF_MODE_LINE_STRIP: return "LINE_STRIP";
  }
  return "unknown";
}

class Importer {
 public:
  Importer(const tinygltf::Model& model, std::string file) : m_(model), file_(std::move(file)) {}

  Scene run() {
    scene_.source = file_;
    check_extensions();
    import_materials();
    std::vector<int> roots = root_nodes();
    scene_.nodes.resize(m_.nodes.size());
    state_.assign(m_.nodes.size(), 0);
    for (int r : roots) visit(r, identity_transform(), 0);
    if (scene_.triangles.empty())
      fail(file_, "", "the scene has no triangles to bake (empty scene, or only points and lines)");
    update_bounds(scene_);
    return std::move(scene_);
  }

 private:
  void check_extensions() {
    for (const std::string& ext : m_.extensionsRequired)
      if (!is_supported_gltf_extension(ext))
        fail(file_, "extensionsRequired", "extension " + ext +
                                              " is required by the file but not supported (supported: "
                                              "KHR_lights_punctual)");
  }

  void import_materials() {
    std::map<int, int> texture_of_image;
    for (std::size_t i = 0; i < m_.materials.size(); ++i) {
      const tinygltf::Material& src = m_.materials[i];
      const std::string where = "material " + std::to_string(i);
      Material mat;
      mat.name = src.name.empty() ? where : src.name;
      const auto& f = src.pbrMetallicRoughness.baseColorFactor;
      for (std::size_t c = 0; c < 4 && c < f.size(); ++c) {
        if (!std::isfinite(f[c])) fail(file_, where, "baseColorFactor is NaN or Inf");
        mat.base_color[c] = float(f[c]);
      }
      mat.double_sided = src.doubleSided;
      mat.extras = to_json(src.extras);
      if (mat.extras.is_object() && mat.extras.contains("water") && mat.extras["water"].is_boolean())
        mat.water = mat.extras["water"].get<bool>();
      const int tex = src.pbrMetallicRoughness.baseColorTexture.index;
      if (tex >= 0) mat.base_color_texture = import_texture(tex, where, "baseColorTexture", texture_of_image);
      // A height map for the tessellator (libbake/SETTINGS.md, "Displaced materials"): its
      // values are checked where the bake reads them; here only the texture itself.
      if (mat.extras.is_object() && mat.extras.contains("displacement") && mat.extras["displacement"].is_object() &&
          mat.extras["displacement"].contains("texture") && !mat.extras["displacement"].contains("procedural")) {
        const nlohmann::json& t = mat.extras["displacement"]["texture"];
        if (!t.is_number_integer() || t.get<long long>() < 0 || t.get<long long>() >= (long long)m_.textures.size())
          fail(file_, where, "extras displacement.texture must be the index of one of the file's " +
                                 std::to_string(m_.textures.size()) + " textures");
        mat.displacement_texture = import_texture(t.get<int>(), where, "displacement.texture", texture_of_image);
        if (mat.displacement_texture < 0)
          fail(file_, where, "displacement.texture " + std::to_string(t.get<int>()) + " has no decoded pixels");
        keep_height16(t.get<int>(), scene_.textures[std::size_t(mat.displacement_texture)]);
      }
      scene_.materials.push_back(std::move(mat));
    }
    default_material_ = std::uint32_t(scene_.materials.size());
    Material fallback;
    fallback.name = "default";
    scene_.materials.push_back(fallback);
  }

  // The first channel of texture `tex`'s image at 16 bits (tinygltf stores 16-bit images
  // little-endian), once.
  void keep_height16(int tex, Texture& t) {
    if (!t.height16.empty()) return;
    const tinygltf::Image& img = m_.images[std::size_t(m_.textures[std::size_t(tex)].source)];
    const std::size_t bytes_per_component = img.bits == 16 ? 2 : 1;
    const std::size_t texels = std::size_t(t.width) * std::size_t(t.height);
    t.height16.resize(texels);
    for (std::size_t p = 0; p < texels; ++p) {
      const std::size_t at = p * std::size_t(img.component) * bytes_per_component;
      t.height16[p] = bytes_per_component == 2 ? std::uint16_t(img.image[at] | (img.image[at + 1] << 8))
                                               : std::uint16_t(img.image[at] * 257);
    }
  }

  int import_texture(int tex, const std::string& where, const char* role, std::map<int, int>& texture_of_image) {
    if (std::size_t(tex) >= m_.textures.size())
      fail(file_, where, std::string(role) + " names texture " + std::to_string(tex) + ", which does not exist");
    const int source = m_.textures[tex].source;
    if (source < 0 || std::size_t(source) >= m_.images.size())
      fail(file_, "texture " + std::to_string(tex), "source image " + std::to_string(source) + " does not exist");
    if (auto it = texture_of_image.find(source); it != texture_of_image.end()) return it->second;
    const tinygltf::Image& img = m_.images[source];
    const std::string img_at = "image " + std::to_string(source);
    if (img.image.empty() || img.width <= 0 || img.height <= 0 || img.component < 1 || img.component > 4) {
      if (std::string(role) == "baseColorTexture")
        scene_.stats.warnings.push_back(file_ + ": " + img_at + ": no decoded pixels; " + where +
                                        " uses its baseColorFactor only");
      texture_of_image[source] = -1;
      return -1;
    }
    const std::size_t bytes_per_component = img.bits == 16 ? 2 : 1;
    const std::size_t texels = std::size_t(img.width) * std::size_t(img.height);
    if (img.image.size() < texels * std::size_t(img.component) * bytes_per_component)
      fail(file_, img_at, "decoded pixel data is shorter than width x height");
    Texture t;
    t.name = img.name.empty() ? img_at : img.name;
    t.width = img.width;
    t.height = img.height;
    t.rgba8.resize(texels * 4);
    for (std::size_t p = 0; p < texels; ++p) {
      std::uint8_t c[4] = {0, 0, 0, 255};
      for (int k = 0; k < img.component; ++k) {
        // 16-bit images keep their high byte (little-endian storage in tinygltf).
        const std::size_t at = (p * std::size_t(img.component) + std::size_t(k)) * bytes_per_component;
        c[k] = bytes_per_component == 2 ? img.image[at + 1] : img.image[at];
      }
      if (img.component == 1 || img.component == 2) {  // grey (+ alpha)
        c[3] = img.component == 2 ? c[1] : 255;
        c[1] = c[2] = c[0];
      }
      std::memcpy(&t.rgba8[p * 4], c, 4);
    }
    scene_.textures.push_back(std::move(t));
    const int index = int(scene_.textures.size() - 1);
    texture_of_image[source] = index;
    return index;
  }

  std::vector<int> root_nodes() {
    std::vector<int> roots;
    if (!m_.scenes.empty()) {
      const int s = m_.defaultScene >= 0 ? m_.defaultScene : 0;
      if (std::size_t(s) >= m_.scenes.size())
        fail(file_, "", "default scene " + std::to_string(s) + " does not exist");
      for (int n : m_.scenes[s].nodes) {
        if (n < 0 || std::size_t(n) >= m_.nodes.size())
          fail(file_, "scene " + std::to_string(s), "names node " + std::to_string(n) + ", which does not exist");
        roots.push_back(n);
      }
      scene_.extras = to_json(m_.scenes[s].extras);
      return roots;
    }
    // No scene: every node that is nobody's child is a root.
    std::vector<bool> is_child(m_.nodes.size(), false);
    for (const tinygltf::Node& n : m_.nodes)
      for (int c : n.children)
        if (c >= 0 && std::size_t(c) < m_.nodes.size()) is_child[c] = true;
    for (std::size_t i = 0; i < m_.nodes.size(); ++i)
      if (!is_child[i]) roots.push_back(int(i));
    return roots;
  }

  Transform node_transform(const tinygltf::Node& n, const std::string& where) {
    Transform local = identity_transform();
    if (n.matrix.size() == 16) {
      for (int i = 0; i < 16; ++i) local[i] = n.matrix[i];
    } else {
      if (!n.matrix.empty()) fail(file_, where, "matrix must have 16 numbers");
      const std::array<double, 3> t = n.translation.size() == 3
                                          ? std::array<double, 3>{n.translation[0], n.translation[1], n.translation[2]}
                                          : std::array<double, 3>{0, 0, 0};
      const std::array<double, 4> r = n.rotation.size() == 4
                                          ? std::array<double, 4>{n.rotation[0], n.rotation[1], n.rotation[2], n.rotation[3]}
                                          : std::array<double, 4>{0, 0, 0, 1};
      const std::array<double, 3> s = n.scale.size() == 3
                                          ? std::array<double, 3>{n.scale[0], n.scale[1], n.scale[2]}
                                          : std::array<double, 3>{1, 1, 1};
      local = trs_transform(t, r, s);
    }
    for (double v : local)
      if (!std::isfinite(v)) fail(file_, where, "transform has NaN or Inf");
    return local;
  }

  void visit(int index, const Transform& parent, int depth) {
    const std::string where = "node " + std::to_string(index);
    if (state_[index] == 1) fail(file_, where, "is its own ancestor (recursive node graph)");
    if (depth > kMaxNodeDepth) fail(file_, where, "node hierarchy is deeper than 1024 levels");
    state_[index] = 1;
    const tinygltf::Node& n = m_.nodes[index];
    const Transform world = multiply(parent, node_transform(n, where));
    for (double v : world)
      if (!std::isfinite(v)) fail(file_, where, "world transform overflows (NaN or Inf)");
    NodeInfo& info = scene_.nodes[index];
    info.index = index;
    info.name = n.name;
    info.world_from_node = world;
    info.extras = to_json(n.extras);
    // A kill-volume node marks a box for probe pruning, a box-light node the box a light
    // fills; the mesh of either is a proxy, not geometry.
    const bool kill_volume = info.extras.is_object() && info.extras.contains("kill_volume") &&
                             info.extras["kill_volume"] == true;
    const bool box_light = info.extras.is_object() && info.extras.contains("box_light");
    if (n.mesh >= 0 && !kill_volume && !box_light) {
      if (std::size_t(n.mesh) >= m_.meshes.size())
        fail(file_, where, "names mesh " + std::to_string(n.mesh) + ", which does not exist");
      const tinygltf::Mesh& mesh = m_.meshes[n.mesh];
      for (std::size_t p = 0; p < mesh.primitives.size(); ++p)
        import_primitive(index, n.mesh, int(p), world);
    }
    if (auto it = n.extensions.find("KHR_lights_punctual"); it != n.extensions.end())
      import_light(index, it->second, world);
    for (int c : n.children) {
      if (c < 0 || std::size_t(c) >= m_.nodes.size())
        fail(file_, where, "child " + std::to_string(c) + " does not exist");
      visit(c, world, depth + 1);
    }
    state_[index] = 2;
  }

  void import_light(int node, const tinygltf::Value& ext, const Transform& world) {
    const std::string where = "node " + std::to_string(node) + " KHR_lights_punctual";
    if (!ext.IsObject() || !ext.Has("light") || !ext.Get("light").IsInt())
      fail(file_, where, "needs an integer \"light\"");
    const int li = ext.Get("light").Get<int>();
    if (li < 0 || std::size_t(li) >= m_.lights.size())
      fail(file_, where, "light " + std::to_string(li) + " does not exist (" + std::to_string(m_.lights.size()) +
                             " lights)");
    const tinygltf::Light& src = m_.lights[li];
    const std::string at = "light " + std::to_string(li);
    Light l;
    l.name = src.name.empty() ? at : src.name;
    if (src.type == "directional") l.type = LightType::directional;
    else if (src.type == "point") l.type = LightType::point;
    else if (src.type == "spot") l.type = LightType::spot;
    else fail(file_, at, "unknown light type \"" + src.type + "\"");
    for (std::size_t c = 0; c < 3 && c < src.color.size(); ++c) l.color[c] = float(src.color[c]);
    l.intensity = float(src.intensity);
    l.range_m = float(src.range);
    if (l.type == LightType::spot) {
      l.inner_cone_rad = float(src.spot.innerConeAngle);
      l.outer_cone_rad = float(src.spot.outerConeAngle);
    }
    const bool finite = std::isfinite(l.intensity) && std::isfinite(l.range_m) && std::isfinite(l.color[0]) &&
                        std::isfinite(l.color[1]) && std::isfinite(l.color[2]) &&
                        std::isfinite(l.inner_cone_rad) && std::isfinite(l.outer_cone_rad);
    if (!finite) fail(file_, at, "has NaN or Inf");
    if (l.intensity < 0 || l.range_m < 0) fail(file_, at, "intensity and range must not be negative");
    l.position = transform_point(world, {0, 0, 0});
    l.direction = normalize(transform_vector(world, {0, 0, -1}));
    l.node = node;
    l.extras = to_json(src.extras);
    scene_.lights.push_back(std::move(l));
  }

  void import_primitive(int node, int mesh_index, int prim_index, const Transform& world) {
    const tinygltf::Primitive& prim = m_.meshes[mesh_index].primitives[prim_index];
    const std::string where = "mesh " + std::to_string(mesh_index) + " primitive " + std::to_string(prim_index);
    const int mode = prim.mode < 0 ? TINYGLTF_MODE_TRIANGLES : prim.mode;
    if (mode != TINYGLTF_MODE_TRIANGLES && mode != TINYGLTF_MODE_TRIANGLE_STRIP &&
        mode != TINYGLTF_MODE_TRIANGLE_FAN) {
      scene_.stats.skipped_primitives += 1;
      scene_.stats.warnings.push_back(file_ + ": " + where + ": mode " + mode_name(mode) +
                                      " is not triangles; skipped");
      return;
    }
    auto pos_it = prim.attributes.find("POSITION");
    if (pos_it == prim.attributes.end()) fail(file_, where, "has no POSITION attribute");
    const AccessorData pos = resolve_accessor(m_, pos_it->second, file_, where + " POSITION");
    if (pos.components != 3 || pos.component_type != TINYGLTF_COMPONENT_TYPE_FLOAT)
      fail(file_, where, "POSITION must be VEC3 of FLOAT");
    if (pos.count > std::numeric_limits<std::uint32_t>::max() / 2)
      fail(file_, where, "too many vertices");

    Primitive out;
    out.node = node;
    out.mesh = mesh_index;
    out.primitive = prim_index;
    out.name = "node " + std::to_string(node) + " mesh " + std::to_string(mesh_index) + " primitive " +
               std::to_string(prim_index);
    if (prim.material >= 0) {
      if (std::size_t(prim.material) >= default_material_)
        fail(file_, where, "material " + std::to_string(prim.material) + " does not exist");
      out.material = std::uint32_t(prim.material);
    } else {
      out.material = default_material_;
    }
    out.first_vertex = std::uint32_t(scene_.positions.size());
    out.vertex_count = std::uint32_t(pos.count);
    out.first_triangle = std::uint32_t(scene_.triangles.size());

    for (std::size_t i = 0; i < pos.count; ++i) {
      Vec3d p;
      for (int c = 0; c < 3; ++c) p[c] = read_component(pos, i, c);
      if (!std::isfinite(p[0]) || !std::isfinite(p[1]) || !std::isfinite(p[2]))
        fail(file_, where, "POSITION " + std::to_string(i) + " is NaN or Inf");
      const Vec3d w = transform_point(world, p);
      if (!std::isfinite(w[0]) || !std::isfinite(w[1]) || !std::isfinite(w[2]))
        fail(file_, where, "POSITION " + std::to_string(i) + " overflows under the node transform");
      scene_.positions.push_back(w);
    }

    // Connectivity: indices (any unsigned component type) or implicit 0..count-1.
    std::vector<std::uint32_t> idx;
    if (prim.indices >= 0) {
      const AccessorData ia = resolve_accessor(m_, prim.indices, file_, where + " indices");
      if (ia.components != 1 || (ia.component_type != TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE &&
                                 ia.component_type != TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT &&
                                 ia.component_type != TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT))
        fail(file_, where, "indices must be SCALAR of UNSIGNED_BYTE, UNSIGNED_SHORT or UNSIGNED_INT");
      idx.resize(ia.count);
      for (std::size_t i = 0; i < ia.count; ++i) {
        idx[i] = read_index(ia, i);
        if (idx[i] >= pos.count)
          fail(file_, where, "index " + std::to_string(idx[i]) + " out of range (vertex count " +
                                 std::to_string(pos.count) + ")");
      }
    } else {
      idx.resize(pos.count);
      for (std::size_t i = 0; i < pos.count; ++i) idx[i] = std::uint32_t(i);
    }
    // A mirroring transform turns counter-clockwise faces clockwise; swap to keep them front.
    const bool flip = determinant3(world) < 0;
    auto emit = [&](std::uint32_t a, std::uint32_t b, std::uint32_t c) {
      if (flip) std::swap(b, c);
      const std::uint32_t base = out.first_vertex;
      scene_.triangles.push_back({base + a, base + b, base + c});
      scene_.triangle_primitive.push_back(std::uint32_t(scene_.primitives.size()));
      if (is_degenerate_triangle(scene_.positions[base + a], scene_.positions[base + b], scene_.positions[base + c]))
        scene_.stats.degenerate_triangles += 1;
    };
    if (mode == TINYGLTF_MODE_TRIANGLES) {
      if (idx.size() % 3 != 0)
        scene_.stats.warnings.push_back(file_ + ": " + where + ": " + std::to_string(idx.size()) +
                                        " indices is not a multiple of 3; the last " +
                                        std::to_string(idx.size() % 3) + " ignored");
      for (std::size_t i = 0; i + 2 < idx.size(); i += 3) emit(idx[i], idx[i + 1], idx[i + 2]);
    } else if (mode == TINYGLTF_MODE_TRIANGLE_STRIP) {
      for (std::size_t i = 0; i + 2 < idx.size(); ++i)
        (i % 2 == 0) ? emit(idx[i], idx[i + 1], idx[i + 2]) : emit(idx[i + 1], idx[i], idx[i + 2]);
    } else {
      for (std::size_t i = 1; i + 1 < idx.size(); ++i) emit(idx[0], idx[i], idx[i + 1]);
    }
    out.triangle_count = std::uint32_t(scene_.triangles.size()) - out.first_triangle;

    import_normals_and_uvs(prim, where, world, out);
    scene_.primitives.push_back(out);
  }

  void import_normals_and_uvs(const tinygltf::Primitive& prim, const std::string& where, const Transform& world,
                              const Primitive& out) {
    const std::size_t n = out.vertex_count;
    scene_.normals.resize(out.first_vertex + n, Vec3f{0, 0, 0});
    scene_.uvs.resize(out.first_vertex + n, Vec2f{0, 0});
    scene_.color_red.resize(out.first_vertex + n, 1.0f);
    if (auto it = prim.attributes.find("COLOR_0"); it != prim.attributes.end()) {
      const AccessorData ca = resolve_accessor(m_, it->second, file_, where + " COLOR_0");
      const bool unit = ca.component_type == TINYGLTF_COMPONENT_TYPE_FLOAT || ca.normalized;
      if ((ca.components != 3 && ca.components != 4) || ca.count != n || !unit)
        fail(file_, where, "COLOR_0 must be VEC3 or VEC4 (float, or normalized unsigned byte or short) with one per vertex");
      for (std::size_t i = 0; i < n; ++i) {
        const double r = read_component(ca, i, 0);
        if (!std::isfinite(r)) fail(file_, where, "COLOR_0 " + std::to_string(i) + " is NaN or Inf");
        scene_.color_red[out.first_vertex + i] = float(std::clamp(r, 0.0, 1.0));
      }
    }
    if (auto it = prim.attributes.find("NORMAL"); it != prim.attributes.end()) {
      const AccessorData na = resolve_accessor(m_, it->second, file_, where + " NORMAL");
      if (na.components != 3 || na.count != n) fail(file_, where, "NORMAL must be VEC3 with one per vertex");
      const Transform normal_matrix = inverse_transpose3(world);
      for (std::size_t i = 0; i < n; ++i) {
        Vec3d v{read_component(na, i, 0), read_component(na, i, 1), read_component(na, i, 2)};
        if (!std::isfinite(v[0]) || !std::isfinite(v[1]) || !std::isfinite(v[2]))
          fail(file_, where, "NORMAL " + std::to_string(i) + " is NaN or Inf");
        const Vec3d w = normalize(transform_vector(normal_matrix, v));
        scene_.normals[out.first_vertex + i] = {float(w[0]), float(w[1]), float(w[2])};
      }
    } else {
      // Area-weighted vertex normals from the world-space faces.
      std::vector<Vec3d> acc(n, Vec3d{0, 0, 0});
      for (std::uint32_t t = out.first_triangle; t < out.first_triangle + out.triangle_count; ++t) {
        const auto& tri = scene_.triangles[t];
        const Vec3d face = cross(sub(scene_.positions[tri[1]], scene_.positions[tri[0]]),
                                 sub(scene_.positions[tri[2]], scene_.positions[tri[0]]));
        for (std::uint32_t v : tri)
          for (int c = 0; c < 3; ++c) acc[v - out.first_vertex][c] += face[c];
      }
      for (std::size_t i = 0; i < n; ++i) {
        const Vec3d w = normalize(acc[i]);
        scene_.normals[out.first_vertex + i] = {float(w[0]), float(w[1]), float(w[2])};
      }
    }
    if (auto it = prim.attributes.find("TEXCOORD_0"); it != prim.attributes.end()) {
      const AccessorData ua = resolve_accessor(m_, it->second, file_, where + " TEXCOORD_0");
      if (ua.components != 2 || ua.count != n) fail(file_, where, "TEXCOORD_0 must be VEC2 with one per vertex");
      for (std::size_t i = 0; i < n; ++i) {
        const float u = float(read_component(ua, i, 0)), v = float(read_component(ua, i, 1));
        if (!std::isfinite(u) || !std::isfinite(v))
          fail(file_, where, "TEXCOORD_0 " + std::to_string(i) + " is NaN or Inf");
        scene_.uvs[out.first_vertex + i] = {u, v};
      }
    }
  }

  const tinygltf::Model& m_;
  std::string file_;
  Scene scene_;
  std::vector<int> state_;  // 0 unvisited, 1 on the current path, 2 done
  std::uint32_t default_material_ = 0;
};

}  // namespace

bool is_supported_gltf_extension(const std::string& name) { return name == "KHR_lights_punctual"; }

Scene import_gltf(const std::filesystem::path& path) {
  const std::string file = path.string();
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) fail(file, "", "no such file");
  tinygltf::Model model;
  std::string err, warn;
  if (!detail::load_gltf_model(file, model, err, warn))
    fail(file, "", err.empty() ? "tinygltf could not read the file" : err);
  Importer importer(model, file);
  Scene scene = importer.run();
  if (!warn.empty()) scene.stats.warnings.push_back(file + ": " + warn);
  return scene;
}

}  // namespace probeforge::bake
