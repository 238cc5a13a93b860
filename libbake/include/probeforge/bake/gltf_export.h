// Writing a changed scene back as glTF: the sliver fix-up's output for glTF input. The source
// file is kept whole (nodes, materials, textures, lights, extras, extensions) and only the
// geometry of each primitive the fix changed is replaced: POSITION and NORMAL (brought back
// into the node's space), TEXCOORD_0 (as the fix left it), every other attribute (COLOR_0,
// TANGENT, TEXCOORD_1, ...) copied from the source vertex at the same position and UV (a
// vertex the fix added copies its nearest source vertex's), and uint32 TRIANGLES indices.
// A mesh several nodes instance is fixed per instance, so the second and later nodes get
// copies. Morph targets cannot follow a topology change and are dropped, with a warning.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "probeforge/bake/scene.h"

namespace probeforge::bake {

// `original` is import_gltf(source); `fixed` is the same scene after fix_scene_slivers (its
// primitives list unchanged). Writes .glb or .gltf (buffers and images embedded) by `out`'s
// extension, atomically. Throws Error naming the file and the element on failure.
void export_fixed_gltf(const std::filesystem::path& source, const Scene& original, const Scene& fixed,
                       const std::filesystem::path& out, std::vector<std::string>& warnings);

}  // namespace probeforge::bake
