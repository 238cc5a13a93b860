#include "probeforge/bake/mesh_import.h"

#include <gtest/gtest.h>

#include "../support/temp_dir.h"
#include "probeforge/bake/error.h"

using namespace probeforge::bake;
using probeforge::testing::TempDir;
using probeforge::testing::write_text;

namespace {
// One quad (two triangles) in each text format OpenMesh reads.
const char* kObj = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\n";
const char* kOff = "OFF\n4 1 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n4 0 1 2 3\n";
const char* kPly =
    "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\n"
    "element face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n4 0 1 2 3\n";
const char* kStl =
    "solid quad\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 1 1 0\nendloop\nendfacet\n"
    "facet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 1 0\nvertex 0 1 0\nendloop\nendfacet\nendsolid quad\n";
}  // namespace

TEST(MeshImport, ObjOffPlyStl) {
  TempDir dir;
  for (auto [name, text] : {std::pair{"q.obj", kObj}, std::pair{"q.off", kOff}, std::pair{"q.ply", kPly},
                            std::pair{"q.stl", kStl}}) {
    write_text(dir / name, text);
    const Scene s = import_scene_file(dir / name);
    EXPECT_EQ(s.triangles.size(), 2u) << name;
    EXPECT_EQ(s.positions.size(), 4u) << name;
    EXPECT_EQ(s.normals.size(), s.positions.size()) << name;
    EXPECT_EQ(s.bounds_max, (Vec3d{1, 1, 0})) << name;
    EXPECT_EQ(s.primitives.size(), 1u);
  }
}

TEST(MeshImport, BadFilesAreErrorsNamingTheFile) {
  TempDir dir;
  write_text(dir / "empty.obj", "# nothing\n");
  write_text(dir / "garbage.off", "OFF\n4 1\nnot numbers\n");
  write_text(dir / "scene.fbx", "whatever");
  for (const char* name : {"empty.obj", "garbage.off", "scene.fbx", "missing.stl"}) {
    try {
      import_scene_file(dir / name);
      ADD_FAILURE() << name << " was accepted";
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(name), std::string::npos) << e.what();
    }
  }
}
