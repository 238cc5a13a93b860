// glTF 2.0 import (.gltf with external or embedded buffers, .glb) through tinygltf.
//
// Imports every triangle primitive (TRIANGLES, TRIANGLE_STRIP, TRIANGLE_FAN; indexed or
// not, any index component type) of the default scene (or of every root node when the
// file has no scene), with node transforms down the hierarchy; materials
// (baseColorFactor, baseColorTexture decoded to RGBA8); KHR_lights_punctual lights with
// their node transforms; and extras of nodes, materials and the scene.
//
// Throws bake::Error naming the file and the element for: unreadable or malformed files,
// missing or short buffers, accessors or buffer views out of range, indices out of range,
// NaN/Inf positions or transforms, recursive node graphs, unknown required extensions,
// and scenes with no triangles. Points and lines are skipped with a warning; degenerate
// triangles are kept and counted.
#pragma once

#include <filesystem>

#include "probeforge/bake/scene.h"

namespace probeforge::bake {

// Extensions the import understands; a file that requires any other is refused.
bool is_supported_gltf_extension(const std::string& name);

Scene import_gltf(const std::filesystem::path& path);

}  // namespace probeforge::bake
