// Writing glTF 2.0: the example-scene generator, the tests' generated scenes (valid and
// deliberately broken) and, later, the sliver tool's fixed meshes all build a document here.
// The document is plain data, JSON plus one binary buffer, so a test can break any field
// after building a valid file.
#pragma once

#include <array>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "probeforge/bake/scene.h"

namespace probeforge::bake {

struct GltfDocument {
  nlohmann::json json;            // asset, scenes, nodes, meshes, ... ("buffers" is added on write)
  std::vector<std::uint8_t> bin;  // buffer 0
};

GltfDocument make_gltf_document();

// Appends bytes to the buffer (4-byte aligned) as a new bufferView; returns its index.
int add_buffer_view(GltfDocument& doc, const void* data, std::size_t bytes, int target = 0);

// A material with baseColorFactor, metallic 0, roughness 1; returns its index.
int add_material(GltfDocument& doc, const std::string& name, const std::array<float, 4>& base_color,
                 const nlohmann::json& extras = nlohmann::json());

// A mesh of one indexed TRIANGLES primitive (float VEC3 positions with min/max, uint32
// indices); returns the mesh index.
int add_triangle_mesh(GltfDocument& doc, const std::string& name, const std::vector<Vec3f>& positions,
                      const std::vector<std::uint32_t>& indices, int material = -1);

// Adds a float vertex attribute to every primitive of `mesh`: "TEXCOORD_0" (2 components),
// "COLOR_0" (3 or 4), "NORMAL" (3); values holds components per vertex.
void add_float_attribute(GltfDocument& doc, int mesh, const std::string& attribute, const std::vector<float>& values,
                         int components);

// A texture whose image is a 16-bit greyscale PNG of `texels` (row 0 first), embedded in the
// buffer; returns the texture index (for a material's extras displacement.texture).
int add_grey16_texture(GltfDocument& doc, int width, int height, const std::vector<std::uint16_t>& texels);

// A node (mesh -1 for none) under the default scene's roots (or under `parent`); returns its index.
int add_node(GltfDocument& doc, const std::string& name, int mesh, const Vec3d& translation = {0, 0, 0},
             int parent = -1, const nlohmann::json& extras = nlohmann::json());

// A KHR_lights_punctual light ("point", "spot" or "directional") and a node carrying it.
// `rotation` is the node's quaternion (x, y, z, w): lights shine along the node's -Z.
int add_light(GltfDocument& doc, const std::string& name, const std::string& type, const Vec3f& color,
              float intensity, const Vec3d& position, const std::array<double, 4>& rotation = {0, 0, 0, 1},
              float range_m = 0);

// Appends an axis-aligned box's 12 triangles (outward faces) to a position/index list.
void append_box(std::vector<Vec3f>& positions, std::vector<std::uint32_t>& indices, const Vec3f& lo,
                const Vec3f& hi);

// Writes .glb (one binary chunk) or .gltf (buffer as a base64 data URI), atomically.
// Throws bake::Error when the file cannot be written.
void write_glb(const GltfDocument& doc, const std::filesystem::path& path);
void write_gltf(const GltfDocument& doc, const std::filesystem::path& path);

}  // namespace probeforge::bake
