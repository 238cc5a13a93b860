#include <filesystem>
#include <iostream>

#include "commands.h"
#include "probeforge/formats/chunk.h"
#include "probeforge/formats/crc32.h"
#include "probeforge/formats/file_io.h"
#include "probeforge/formats/manifest.h"
#include "probeforge/bake/bake_pictures.h"
#include "probeforge/bake/error.h"
#include "probeforge/bake/mesh_import.h"
#include "probeforge/runtime/baked_folder.h"

namespace probeforge::cli {
namespace {

nlohmann::json channels_json(std::uint32_t mask) {
  nlohmann::json names = nlohmann::json::array();
  for (std::uint32_t bit = 1; bit != 0 && bit <= formats::kKnownChannels; bit <<= 1)
    if (mask & bit) names.push_back(formats::channel_name(bit));
  return names;
}

nlohmann::json sections_json(const formats::ContainerView& c, const char* (*name_of)(std::uint32_t)) {
  nlohmann::json list = nlohmann::json::array();
  for (const formats::SectionView& s : c.sections) {
    const char* name = name_of(s.entry.id);
    list.push_back({{"id", s.entry.id},
                    {"name", name ? name : "unknown"},
                    {"offset_bytes", s.entry.offset},
                    {"element_size_bytes", s.entry.element_size},
                    {"element_count", s.entry.element_count},
                    {"bytes", s.entry.byte_size()},
                    {"crc32", s.entry.crc32}});
  }
  return list;
}

// Inspects one file; throws nothing, returns the JSON or an error message.
bool inspect_file(const std::filesystem::path& path, nlohmann::json& out, std::string& error) {
  std::vector<std::byte> bytes;
  if (formats::Status s = formats::read_file(path, bytes); !s) {
    error = s.message;
    return false;
  }
  formats::ContainerView c;
  const bool is_manifest = bytes.size() >= 8 && bytes[2] == std::byte('M');  // "PFMANIF" vs "PFCHUNK"
  const formats::FileKind kind = is_manifest ? formats::FileKind::manifest : formats::FileKind::chunk;
  if (formats::Status s = formats::parse_container(bytes, kind, {true}, c); !s) {
    error = path.string() + ": " + s.message;
    return false;
  }
  out = {{"file", path.string()},
         {"kind", is_manifest ? "manifest" : "chunk"},
         {"format_version", c.header.version},
         {"bytes", bytes.size()},
         {"crc32", formats::crc32(bytes)},
         {"channel_mask", c.header.channel_mask},
         {"channels", channels_json(c.header.channel_mask)}};
  if (is_manifest) {
    out["sections"] = sections_json(c, formats::manifest_section_name);
    formats::Manifest m;
    if (formats::Status s = formats::read_manifest(bytes, m); !s) {
      error = path.string() + ": " + s.message;
      return false;
    }
    out["lattice_depth"] = m.lattice_depth;
    out["chunks"] = nlohmann::json::array();
    for (const auto& e : m.chunks)
      out["chunks"].push_back({{"coord", e.coord}, {"file", e.file_name}, {"bytes", e.file_size},
                               {"channels", channels_json(e.channel_mask)}});
    return true;
  }
  out["chunk_coord"] = c.header.chunk_coord;
  out["sections"] = sections_json(c, formats::chunk_section_name);
  formats::ChunkView v;
  if (formats::Status s = formats::read_chunk(bytes, {true}, v); !s) {
    error = path.string() + ": " + s.message;
    return false;
  }
  out["lattice_depth"] = v.info.lattice_depth;
  out["finest_cell_m"] = formats::kChunkSizeM / float(1u << v.info.lattice_depth);
  out["cell_lut_depth"] = v.info.cell_lut_depth;
  out["cells"] = v.cells.size();
  out["probes"] = v.probes.size();
  out["bounds_min_m"] = v.info.bounds_min_m;
  out["bounds_max_m"] = v.info.bounds_max_m;
  return true;
}

void print_text(const nlohmann::json& j) {
  std::cout << j["file"].get<std::string>() << ": probeforge " << j["kind"].get<std::string>() << ", format version "
            << j["format_version"] << ", " << j["bytes"] << " bytes\n";
  std::cout << "  channels: " << (j["channels"].empty() ? "none" : "");
  for (const auto& c : j["channels"]) std::cout << c.get<std::string>() << " ";
  std::cout << "\n";
  if (j["kind"] == "chunk")
    std::cout << "  chunk " << j["chunk_coord"].dump() << ", lattice depth " << j["lattice_depth"] << " (finest cell "
              << j["finest_cell_m"] << " m), cell LUT depth " << j["cell_lut_depth"] << ", " << j["cells"]
              << " cells, " << j["probes"] << " probes\n";
  else
    std::cout << "  " << j["chunks"].size() << " chunks, lattice depth " << j["lattice_depth"] << "\n";
  std::cout << "  sections:\n";
  for (const auto& s : j["sections"])
    std::cout << "    " << s["name"].get<std::string>() << " (id " << s["id"] << "): " << s["element_count"] << " x "
              << s["element_size_bytes"] << " bytes at offset " << s["offset_bytes"] << "\n";
  if (j["kind"] == "manifest")
    for (const auto& e : j["chunks"])
      std::cout << "    chunk " << e["coord"].dump() << " -> " << e["file"].get<std::string>() << " (" << e["bytes"]
                << " bytes)\n";
}

struct ImageArgs {
  std::string prefix;
  std::vector<std::size_t> probe_indices;
  std::vector<std::vector<double>> near_points;
  std::string scene;
};

// Every chunk of a folder (or the one chunk file), loaded and kept for the pictures.
std::vector<runtime::LoadedChunk> load_for_pictures(const std::filesystem::path& path) {
  std::vector<runtime::LoadedChunk> chunks;
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) {
    runtime::BakedFolder folder;
    if (formats::Status s = runtime::open_baked_folder(path, folder); !s) throw bake::Error(s.message);
    for (const formats::ManifestEntry& e : folder.manifest.chunks) {
      runtime::LoadedChunk c;
      if (formats::Status s = runtime::load_chunk(folder, e.coord, {}, c); !s) throw bake::Error(s.message);
      chunks.push_back(std::move(c));
    }
  } else {
    runtime::LoadedChunk c;
    if (formats::Status s = formats::read_file(path, c.bytes); !s) throw bake::Error(s.message);
    if (formats::Status s = formats::read_chunk(c.bytes, {true}, c.view); !s)
      throw bake::Error(path.string() + ": " + s.message);
    chunks.push_back(std::move(c));
  }
  return chunks;
}

int write_images(const std::filesystem::path& path, const ImageArgs& args, const GlobalOptions& global) {
  const std::vector<runtime::LoadedChunk> chunks = load_for_pictures(path);
  std::vector<bake::PictureCell> cells;
  std::vector<bake::PictureProbe> dots;
  std::vector<std::pair<const runtime::LoadedChunk*, std::size_t>> all_probes;
  bake::Vec3d lo{1e300, 1e300, 1e300}, hi{-1e300, -1e300, -1e300};
  for (const runtime::LoadedChunk& c : chunks) {
    const formats::ChunkInfo& info = c.view.info;
    const double cell_m = 64.0 / double(1u << info.lattice_depth);
    for (int a = 0; a < 3; ++a) {
      const double origin = 64.0 * info.coord[a];
      lo[a] = std::min(lo[a], origin + info.bounds_min_m[a]);
      hi[a] = std::max(hi[a], origin + info.bounds_max_m[a]);
    }
    for (const formats::Cell& cell : c.view.cells) {
      const double edge = cell_m * double(1u << (info.lattice_depth - cell.level));
      bake::PictureCell pc;
      for (int a = 0; a < 3; ++a) {
        pc.lo[a] = 64.0 * info.coord[a] + cell_m * cell.lattice_min[a];
        pc.hi[a] = pc.lo[a] + edge;
      }
      pc.level = cell.level;
      cells.push_back(pc);
    }
    for (std::size_t i = 0; i < c.view.probes.size(); ++i) {
      const formats::Probe& p = c.view.probes[i];
      bake::PictureProbe d;
      for (int a = 0; a < 3; ++a) d.position[a] = cell_m * p.lattice[a] + p.offset_m[a];
      d.state = (p.flags & formats::kProbeRelocated) ? bake::ProbeState::relocated : bake::ProbeState::kept;
      dots.push_back(d);
      all_probes.push_back({&c, i});
    }
    for (const formats::PrunedProbe& p : c.view.pruned)
      dots.push_back({{cell_m * p.lattice[0], cell_m * p.lattice[1], cell_m * p.lattice[2]}, bake::ProbeState::pruned});
  }
  if (all_probes.empty()) throw bake::Error(path.string() + ": no probes to draw");
  for (int a = 0; a < 3; ++a) {  // a margin, so probes on the bounds stay in the picture
    const double m = 0.04 * (hi[a] - lo[a]) + 0.25;
    lo[a] -= m;
    hi[a] += m;
  }
  // Chosen probes: by index, nearest to a point, or eight spread over the folder.
  std::vector<std::size_t> chosen = args.probe_indices;
  for (std::size_t i : chosen)
    if (i >= all_probes.size())
      throw bake::Error("--probe " + std::to_string(i) + ": the folder has " + std::to_string(all_probes.size()) +
                        " probes");
  for (const auto& p : args.near_points) {
    std::size_t best = 0;
    double best_d = 1e300;
    for (std::size_t i = 0; i < dots.size() && i < all_probes.size(); ++i) {
      double d = 0;
      for (int a = 0; a < 3; ++a) d += (dots[i].position[a] - p[a]) * (dots[i].position[a] - p[a]);
      if (d < best_d) best_d = d, best = i;
    }
    chosen.push_back(best);
  }
  if (chosen.empty())
    for (std::size_t k = 0; k < std::min<std::size_t>(8, all_probes.size()); ++k)
      chosen.push_back(k * all_probes.size() / std::min<std::size_t>(8, all_probes.size()));
  std::vector<bake::AtlasProbe> atlas;
  for (std::size_t i : chosen)
    atlas.push_back({&all_probes[i].first->view.gbuffers[all_probes[i].second],
                     &all_probes[i].first->view.depths[all_probes[i].second]});
  // Kept and relocated dots come first in `dots`, in all_probes order, so indices agree.
  std::unique_ptr<bake::Scene> scene;
  if (!args.scene.empty()) scene = std::make_unique<bake::Scene>(bake::import_scene_file(args.scene));
  std::vector<std::filesystem::path> written = bake::write_probe_atlas(args.prefix, atlas);
  for (const auto& f : bake::write_orthographic_views(args.prefix, scene.get(), cells, dots, lo, hi)) written.push_back(f);
  if (global.json) {
    nlohmann::json j = {{"files", nlohmann::json::array()}, {"probes", chosen}};
    for (const auto& f : written) j["files"].push_back(f.string());
    print_json(j);
  } else if (!global.quiet) {
    std::cout << "atlas probes:";
    for (std::size_t i : chosen) std::cout << " " << i;
    std::cout << "\n";
    for (const auto& f : written) std::cout << "wrote " << f.string() << "\n";
  }
  return kExitOk;
}

}  // namespace

Runner add_inspect_command(CLI::App& app, const GlobalOptions& global) {
  auto path = std::make_shared<std::string>();
  CLI::App* cmd = app.add_subcommand("inspect", "Show what a chunk file or manifest holds");
  cmd->footer("Print a chunk file's or manifest's sections, sizes, channel mask and counts.\n"
                   "PATH may be a folder: its manifest is inspected.");
  cmd->add_option("PATH", *path, "A .pfc chunk, a manifest.pfm, or a baked folder")->required();
  auto image = std::make_shared<ImageArgs>();
  cmd->add_option("--image", image->prefix,
                  "Write pictures: PREFIX_gbuffer.exr and PREFIX_depth.exr (chosen probes' G-buffers) and "
                  "PREFIX_top/front/side.png (cells and probes)");
  cmd->add_option("--probe", image->probe_indices, "Probe for the atlas, by index in folder order (repeatable)");
  cmd->add_option("--near", image->near_points, "Probe for the atlas nearest to X,Y,Z (repeatable)")
      ->delimiter(',')
      ->expected(3);
  cmd->add_option("--scene", image->scene, "Scene whose silhouette the views are drawn over");
  return [path, image, &global]() {
    if (!image->prefix.empty()) {
      std::filesystem::path p(*path);
      if (p.filename() == formats::kManifestFileName) p = p.parent_path();
      return write_images(p, *image, global);
    }
    std::filesystem::path p(*path);
    std::error_code ec;
    if (std::filesystem::is_directory(p, ec)) p /= formats::kManifestFileName;
    nlohmann::json j;
    std::string error;
    if (!inspect_file(p, j, error)) {
      print_error(error);
      return kExitFailed;
    }
    if (global.json) print_json(j);
    else print_text(j);
    return kExitOk;
  };
}

}  // namespace probeforge::cli
