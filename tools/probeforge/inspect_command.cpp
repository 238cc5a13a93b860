#include <filesystem>
#include <iostream>

#include "commands.h"
#include "probeforge/formats/chunk.h"
#include "probeforge/formats/crc32.h"
#include "probeforge/formats/file_io.h"
#include "probeforge/formats/manifest.h"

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

}  // namespace

Runner add_inspect_command(CLI::App& app, const GlobalOptions& global) {
  auto path = std::make_shared<std::string>();
  CLI::App* cmd = app.add_subcommand("inspect", "Show what a chunk file or manifest holds");
  cmd->footer("Print a chunk file's or manifest's sections, sizes, channel mask and counts.\n"
                   "PATH may be a folder: its manifest is inspected.");
  cmd->add_option("PATH", *path, "A .pfc chunk, a manifest.pfm, or a baked folder")->required();
  return [path, &global]() {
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
