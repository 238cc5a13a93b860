// Small scenes the tests generate, so a fresh clone tests itself.
#pragma once

#include "probeforge/bake/gltf_builder.h"

namespace probeforge::testing {

// A unit-ish box room: one box mesh with one material, centred near `offset`.
inline bake::GltfDocument box_scene(const bake::Vec3f& lo = {1, 1, 1}, const bake::Vec3f& hi = {3, 2, 4}) {
  bake::GltfDocument doc = bake::make_gltf_document();
  std::vector<bake::Vec3f> p;
  std::vector<std::uint32_t> idx;
  bake::append_box(p, idx, lo, hi);
  const int mat = bake::add_material(doc, "grey", {0.5f, 0.5f, 0.5f, 1});
  bake::add_node(doc, "box", bake::add_triangle_mesh(doc, "box", p, idx, mat));
  return doc;
}

}  // namespace probeforge::testing
