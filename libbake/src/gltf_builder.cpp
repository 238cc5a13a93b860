#include "probeforge/bake/gltf_builder.h"

#include <algorithm>
#include <cstring>
#include <limits>

#include <png.h>

#include "probeforge/bake/error.h"
#include "probeforge/formats/file_io.h"

namespace probeforge::bake {
namespace {

using json = nlohmann::json;

void append_array(json& doc, const char* key, json value) {
  if (!doc.contains(key)) doc[key] = json::array();
  doc[key].push_back(std::move(value));
}

std::string base64(const std::vector<std::uint8_t>& data) {
  static const char* table = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((data.size() + 2) / 3 * 4);
  for (std::size_t i = 0; i < data.size(); i += 3) {
    const std::uint32_t n = (std::uint32_t(data[i]) << 16) | (i + 1 < data.size() ? std::uint32_t(data[i + 1]) << 8 : 0) |
                            (i + 2 < data.size() ? std::uint32_t(data[i + 2]) : 0);
    out += table[(n >> 18) & 63];
    out += table[(n >> 12) & 63];
    out += i + 1 < data.size() ? table[(n >> 6) & 63] : '=';
    out += i + 2 < data.size() ? table[n & 63] : '=';
  }
  return out;
}

json with_buffer(const GltfDocument& doc, const json& buffer) {
  json j = doc.json;
  if (!doc.bin.empty()) j["buffers"] = json::array({buffer});  // glTF buffers must not be empty
  return j;
}

void write_bytes(const std::filesystem::path& path, const std::string& bytes) {
  if (formats::Status s = formats::write_text_atomic(path, bytes); !s) throw Error(s.message);
}

}  // namespace

GltfDocument make_gltf_document() {
  GltfDocument doc;
  doc.json = {{"asset", {{"version", "2.0"}, {"generator", "probeforge gltf_builder"}}},
              {"scene", 0},
              {"scenes", json::array({{{"nodes", json::array()}}})}};
  return doc;
}

int add_buffer_view(GltfDocument& doc, const void* data, std::size_t bytes, int target) {
  while (doc.bin.size() % 4) doc.bin.push_back(0);
  const std::size_t offset = doc.bin.size();
  doc.bin.resize(offset + bytes);
  if (bytes) std::memcpy(doc.bin.data() + offset, data, bytes);
  json view = {{"buffer", 0}, {"byteOffset", offset}, {"byteLength", bytes}};
  if (target) view["target"] = target;
  append_array(doc.json, "bufferViews", view);
  return int(doc.json["bufferViews"].size() - 1);
}

int add_material(GltfDocument& doc, const std::string& name, const std::array<float, 4>& base_color,
                 const json& extras) {
  json m = {{"name", name},
            {"pbrMetallicRoughness", {{"baseColorFactor", base_color}, {"metallicFactor", 0.0}, {"roughnessFactor", 1.0}}}};
  if (!extras.is_null()) m["extras"] = extras;
  append_array(doc.json, "materials", m);
  return int(doc.json["materials"].size() - 1);
}

void add_float_attribute(GltfDocument& doc, int mesh, const std::string& attribute, const std::vector<float>& values,
                         int components) {
  static const char* const kTypes[] = {"", "SCALAR", "VEC2", "VEC3", "VEC4"};
  if (components < 1 || components > 4 || values.size() % std::size_t(components) != 0)
    throw Error("add_float_attribute: " + attribute + " needs a whole number of 1 .. 4 component vertices");
  const int view = add_buffer_view(doc, values.data(), values.size() * sizeof(float), 34962);
  append_array(doc.json, "accessors",
               {{"bufferView", view}, {"componentType", 5126}, {"count", values.size() / std::size_t(components)},
                {"type", kTypes[components]}});
  const int accessor = int(doc.json["accessors"].size() - 1);
  for (json& prim : doc.json["meshes"][std::size_t(mesh)]["primitives"]) prim["attributes"][attribute] = accessor;
}

int add_grey16_texture(GltfDocument& doc, int width, int height, const std::vector<std::uint16_t>& texels) {
  if (width <= 0 || height <= 0 || texels.size() != std::size_t(width) * std::size_t(height))
    throw Error("add_grey16_texture: texels must be width x height");
  png_image image{};
  image.version = PNG_IMAGE_VERSION;
  image.width = png_uint_32(width);
  image.height = png_uint_32(height);
  image.format = PNG_FORMAT_LINEAR_Y;  // 16-bit samples, written as a 16-bit greyscale PNG
  png_alloc_size_t size = 0;
  if (!png_image_write_to_memory(&image, nullptr, &size, 0, texels.data(), 0, nullptr))
    throw Error(std::string("add_grey16_texture: libpng: ") + image.message);
  std::vector<std::uint8_t> png(size);
  if (!png_image_write_to_memory(&image, png.data(), &size, 0, texels.data(), 0, nullptr))
    throw Error(std::string("add_grey16_texture: libpng: ") + image.message);
  const int view = add_buffer_view(doc, png.data(), size);
  append_array(doc.json, "images", {{"bufferView", view}, {"mimeType", "image/png"}});
  append_array(doc.json, "textures", {{"source", int(doc.json["images"].size() - 1)}});
  return int(doc.json["textures"].size() - 1);
}

int add_triangle_mesh(GltfDocument& doc, const std::string& name, const std::vector<Vec3f>& positions,
                      const std::vector<std::uint32_t>& indices, int material) {
  Vec3f lo{std::numeric_limits<float>::max(), std::numeric_limits<float>::max(), std::numeric_limits<float>::max()};
  Vec3f hi{-lo[0], -lo[1], -lo[2]};
  for (const Vec3f& p : positions)
    for (int a = 0; a < 3; ++a) {
      lo[a] = std::min(lo[a], p[a]);
      hi[a] = std::max(hi[a], p[a]);
    }
  const int pos_view = add_buffer_view(doc, positions.data(), positions.size() * sizeof(Vec3f), 34962);
  append_array(doc.json, "accessors",
               {{"bufferView", pos_view}, {"componentType", 5126}, {"count", positions.size()}, {"type", "VEC3"},
                {"min", lo}, {"max", hi}});
  const int pos_accessor = int(doc.json["accessors"].size() - 1);
  const int idx_view = add_buffer_view(doc, indices.data(), indices.size() * sizeof(std::uint32_t), 34963);
  append_array(doc.json, "accessors",
               {{"bufferView", idx_view}, {"componentType", 5125}, {"count", indices.size()}, {"type", "SCALAR"}});
  const int idx_accessor = int(doc.json["accessors"].size() - 1);
  json prim = {{"attributes", {{"POSITION", pos_accessor}}}, {"indices", idx_accessor}, {"mode", 4}};
  if (material >= 0) prim["material"] = material;
  append_array(doc.json, "meshes", {{"name", name}, {"primitives", json::array({prim})}});
  return int(doc.json["meshes"].size() - 1);
}

int add_node(GltfDocument& doc, const std::string& name, int mesh, const Vec3d& translation, int parent,
             const json& extras) {
  json n = {{"name", name}};
  if (mesh >= 0) n["mesh"] = mesh;
  if (translation != Vec3d{0, 0, 0}) n["translation"] = translation;
  if (!extras.is_null()) n["extras"] = extras;
  append_array(doc.json, "nodes", n);
  const int index = int(doc.json["nodes"].size() - 1);
  if (parent >= 0) {
    json& p = doc.json["nodes"][parent];
    if (!p.contains("children")) p["children"] = json::array();
    p["children"].push_back(index);
  } else {
    doc.json["scenes"][0]["nodes"].push_back(index);
  }
  return index;
}

int add_light(GltfDocument& doc, const std::string& name, const std::string& type, const Vec3f& color,
              float intensity, const Vec3d& position, const std::array<double, 4>& rotation, float range_m) {
  json& ext = doc.json["extensions"]["KHR_lights_punctual"];
  if (!ext.contains("lights")) ext["lights"] = json::array();
  json light = {{"name", name}, {"type", type}, {"color", color}, {"intensity", intensity}};
  if (range_m > 0) light["range"] = range_m;
  if (type == "spot") light["spot"] = {{"innerConeAngle", 0.3}, {"outerConeAngle", 0.6}};
  ext["lights"].push_back(light);
  const int light_index = int(ext["lights"].size() - 1);
  if (!doc.json.contains("extensionsUsed")) doc.json["extensionsUsed"] = json::array();
  if (std::find(doc.json["extensionsUsed"].begin(), doc.json["extensionsUsed"].end(), "KHR_lights_punctual") ==
      doc.json["extensionsUsed"].end())
    doc.json["extensionsUsed"].push_back("KHR_lights_punctual");
  const int node = add_node(doc, name, -1, position);
  json& n = doc.json["nodes"][node];
  if (rotation != std::array<double, 4>{0, 0, 0, 1}) n["rotation"] = rotation;
  n["extensions"]["KHR_lights_punctual"]["light"] = light_index;
  return node;
}

void append_box(std::vector<Vec3f>& positions, std::vector<std::uint32_t>& indices, const Vec3f& lo, const Vec3f& hi) {
  const std::uint32_t base = std::uint32_t(positions.size());
  for (int i = 0; i < 8; ++i)
    positions.push_back({(i & 1) ? hi[0] : lo[0], (i & 2) ? hi[1] : lo[1], (i & 4) ? hi[2] : lo[2]});
  // Corner index = x + 2y + 4z; each face counter-clockwise seen from outside.
  static const std::uint32_t faces[12][3] = {{0, 4, 6}, {0, 6, 2}, {1, 3, 7}, {1, 7, 5},   // -x, +x
                                             {0, 1, 5}, {0, 5, 4}, {2, 6, 7}, {2, 7, 3},   // -y, +y
                                             {0, 2, 3}, {0, 3, 1}, {4, 5, 7}, {4, 7, 6}};  // -z, +z
  for (const auto& f : faces)
    for (std::uint32_t v : f) indices.push_back(base + v);
}

void write_glb(const GltfDocument& doc, const std::filesystem::path& path) {
  std::vector<std::uint8_t> bin = doc.bin;
  while (bin.size() % 4) bin.push_back(0);
  std::string text = with_buffer(doc, {{"byteLength", doc.bin.size()}}).dump();
  while (text.size() % 4) text.push_back(' ');
  const std::uint32_t total = std::uint32_t(12 + 8 + text.size() + (bin.empty() ? 0 : 8 + bin.size()));
  std::string out;
  auto put32 = [&](std::uint32_t v) { out.append(reinterpret_cast<const char*>(&v), 4); };
  out.append("glTF", 4);
  put32(2);
  put32(total);
  put32(std::uint32_t(text.size()));
  put32(0x4E4F534Au);  // "JSON"
  out += text;
  if (!bin.empty()) {
    put32(std::uint32_t(bin.size()));
    put32(0x004E4942u);  // "BIN\0"
    out.append(reinterpret_cast<const char*>(bin.data()), bin.size());
  }
  write_bytes(path, out);
}

void write_gltf(const GltfDocument& doc, const std::filesystem::path& path) {
  const json buffer = {{"byteLength", doc.bin.size()},
                       {"uri", "data:application/octet-stream;base64," + base64(doc.bin)}};
  write_bytes(path, with_buffer(doc, buffer).dump(1) + "\n");
}

}  // namespace probeforge::bake
