// OBJ, PLY, OFF and STL through OpenMesh, for the mesh tools (slivers): one primitive, one
// default material, polygons triangulated. Throws bake::Error naming the file.
#pragma once

#include <filesystem>

#include "probeforge/bake/scene.h"

namespace probeforge::bake {

Scene import_mesh_file(const std::filesystem::path& path);

// Writes positions and triangles as OBJ, PLY, OFF or STL (by the path's extension) through
// OpenMesh, atomically (a temporary file renamed into place). Throws bake::Error naming the
// file. UVs and materials are not written: those formats, as import_mesh_file reads them,
// carry positions only.
struct SliverMesh;
void export_mesh_file(const SliverMesh& mesh, const std::filesystem::path& path);

// Any scene file: .gltf/.glb through import_gltf, .obj/.ply/.off/.stl through
// import_mesh_file; anything else is an Error that lists what is accepted.
Scene import_scene_file(const std::filesystem::path& path);

}  // namespace probeforge::bake
