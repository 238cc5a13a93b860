// Writes seed corpora for the fuzz targets into OUT/<target>/: real chunks and manifests,
// glTF files, and settings, so the fuzzers start from valid structure.
#include <filesystem>
#include <fstream>

#include "formats/format_test_util.h"
#include "probeforge/bake/gltf_builder.h"
#include "probeforge/formats/file_io.h"
#include "probeforge/formats/manifest.h"

using namespace probeforge;

int main(int argc, char** argv) {
  if (argc != 2) return 2;
  const std::filesystem::path out = argv[1];
  for (const char* d : {"chunk_reader_fuzz", "manifest_reader_fuzz", "gltf_import_fuzz", "settings_fuzz"})
    std::filesystem::create_directories(out / d);
  const std::int32_t a[3] = {0, 0, 0}, b[3] = {-3, 1, 156};
  (void)formats::write_file_atomic(out / "chunk_reader_fuzz/sample.pfc", formats::encode_chunk(testing::sample_chunk(a)));
  (void)formats::write_file_atomic(out / "chunk_reader_fuzz/empty.pfc", formats::encode_chunk(formats::make_empty_chunk(b, 6)));
  (void)formats::write_file_atomic(out / "chunk_reader_fuzz/tessellation.pfc",
                                   formats::encode_chunk(testing::sample_chunk_with_tessellation()));
  (void)formats::write_file_atomic(out / "chunk_reader_fuzz/light_factors.pfc",
                                   formats::encode_chunk(testing::sample_chunk_with_light_factors()));
  formats::Manifest m;
  m.lattice_depth = 6;
  for (int i = 0; i < 3; ++i) {
    formats::ManifestEntry e;
    e.coord[0] = i;
    e.file_size = 100;
    e.file_name = formats::canonical_chunk_file_name(e.coord);
    m.chunks.push_back(e);
  }
  (void)formats::write_file_atomic(out / "manifest_reader_fuzz/three.pfm", formats::encode_manifest(m));
  bake::GltfDocument doc = bake::make_gltf_document();
  std::vector<bake::Vec3f> p;
  std::vector<std::uint32_t> idx;
  bake::append_box(p, idx, {0, 0, 0}, {1, 2, 3});
  const int mat = bake::add_material(doc, "m", {0.5f, 0.5f, 0.5f, 1}, {{"water", true}});
  const int node = bake::add_node(doc, "box", bake::add_triangle_mesh(doc, "box", p, idx, mat), {1, 2, 3});
  bake::add_node(doc, "child", -1, {0, 1, 0}, node, {{"kill_volume", true}});
  bake::add_light(doc, "lamp", "point", {1, 1, 1}, 10, {0, 3, 0});
  bake::write_glb(doc, out / "gltf_import_fuzz/box.glb");
  bake::write_gltf(doc, out / "gltf_import_fuzz/box.gltf");
  std::ofstream(out / "settings_fuzz/full.json")
      << R"({"scene": "a.glb", "bounds": {"min": [0,0,0], "max": [10,5,10]}, "probes": {"min_spacing": 2,
  "max_depth": 4, "filler_spacing": 8, "backface_threshold": 0.3, "refine_near_lights": false},
  "kill_volumes": [{"min": [0,0,0], "max": [1,1,1]}, {"center": [1,2,3], "half_extents": [1,1,1],
  "rotation": [0,0,0,1]}], "water_materials": ["lake"], "quality": "high", "bounces": 3, "sound": true,
  "sun": {"direction": [0,1,0], "color": [1,1,1], "illuminance": 3}, "sky": {"zenith": [0,0,1], "horizon": [1,1,1]}})";
  std::ofstream(out / "settings_fuzz/minimal.json") << R"({"scene": "a.glb"})";
  return 0;
}
