#include "probeforge/formats/manifest.h"

#include <algorithm>
#include <array>
#include <cstring>
#include <set>
#include <tuple>

#include "probeforge/formats/chunk.h"

namespace probeforge::formats {
namespace {

// On-disk rows (FORMAT.md, "Manifest file").
struct ManifestInfoRecord {
  std::uint32_t lattice_depth;
  float chunk_size_m;
  std::uint32_t channel_mask;
  std::uint32_t chunk_count;
  std::uint32_t reserved[4];
};
static_assert(sizeof(ManifestInfoRecord) == 32);

struct ManifestChunkRecord {
  std::int32_t coord[3];
  std::uint32_t channel_mask;
  std::uint64_t file_size;
  std::uint32_t file_crc32;
  std::uint32_t name_offset;  // into MANIFEST_NAMES
  std::uint32_t name_length;
  std::uint32_t reserved;
};
static_assert(sizeof(ManifestChunkRecord) == 40);

std::string label(std::uint32_t id) {
  return std::string("section ") + manifest_section_name(id) + " (id " + std::to_string(id) + ")";
}

}  // namespace

const char* manifest_section_name(std::uint32_t id) {
  switch (id) {
    case kSectionManifestInfo: return "MANIFEST_INFO";
    case kSectionManifestChunks: return "MANIFEST_CHUNKS";
    case kSectionManifestNames: return "MANIFEST_NAMES";
  }
  return nullptr;
}

std::string canonical_chunk_file_name(const std::int32_t coord[3]) {
  return "chunk_" + std::to_string(coord[0]) + "_" + std::to_string(coord[1]) + "_" +
         std::to_string(coord[2]) + ".pfc";
}

std::string chunk_file_name(const std::int32_t coord[3], std::uint32_t file_crc32) {
  static const char* hex = "0123456789abcdef";
  std::string crc(8, '0');
  for (int i = 0; i < 8; ++i) crc[std::size_t(7 - i)] = hex[(file_crc32 >> (4 * i)) & 15u];
  return "chunk_" + std::to_string(coord[0]) + "_" + std::to_string(coord[1]) + "_" + std::to_string(coord[2]) + "-" +
         crc + ".pfc";
}

bool is_safe_chunk_file_name(std::string_view name) {
  if (name.size() < 5 || name.size() > 255 || name.front() == '.') return false;
  if (name.substr(name.size() - 4) != ".pfc") return false;
  return std::all_of(name.begin(), name.end(), [](char ch) {
    return (ch >= 'a' && ch <= 'z') || (ch >= 'A' && ch <= 'Z') || (ch >= '0' && ch <= '9') ||
           ch == '_' || ch == '.' || ch == '-';
  });
}

Status read_manifest(std::span<const std::byte> file, Manifest& out) {
  out = Manifest{};
  ContainerView c;
  if (Status s = parse_container(file, FileKind::manifest, ParseOptions{true}, c); !s) return s;
  const SectionView* info = c.find(kSectionManifestInfo);
  const SectionView* chunks = c.find(kSectionManifestChunks);
  const SectionView* names = c.find(kSectionManifestNames);
  for (auto [view, id] : {std::pair{info, kSectionManifestInfo}, std::pair{chunks, kSectionManifestChunks},
                          std::pair{names, kSectionManifestNames}})
    if (!view) return Status::fail(ErrorCode::missing_section, label(id) + ": missing");
  if (info->entry.element_size != sizeof(ManifestInfoRecord) || info->entry.element_count != 1)
    return Status::fail(ErrorCode::bad_section_size, label(kSectionManifestInfo) + ": must be one 32-byte element");
  if (chunks->entry.element_size != sizeof(ManifestChunkRecord))
    return Status::fail(ErrorCode::bad_section_size, label(kSectionManifestChunks) + ": element_size must be 40");
  if (names->entry.element_size != 1)
    return Status::fail(ErrorCode::bad_section_size, label(kSectionManifestNames) + ": element_size must be 1");
  ManifestInfoRecord ir;
  std::memcpy(&ir, info->bytes.data(), sizeof ir);
  if (ir.chunk_size_m != kChunkSizeM || ir.lattice_depth > kMaxLatticeDepth)
    return Status::fail(ErrorCode::bad_value, label(kSectionManifestInfo) + ": chunk_size_m must be 64 and lattice_depth at most 16");
  if (ir.chunk_count != chunks->entry.element_count || ir.chunk_count > kMaxManifestChunks)
    return Status::fail(ErrorCode::bad_section_size,
                        label(kSectionManifestInfo) + ": chunk_count " + std::to_string(ir.chunk_count) +
                            " disagrees with MANIFEST_CHUNKS (" + std::to_string(chunks->entry.element_count) +
                            ") or exceeds 2^24");
  if ((ir.channel_mask | c.header.channel_mask) & ~kKnownChannels)
    return Status::fail(ErrorCode::bad_header, "channel_mask has unknown bits");
  out.lattice_depth = ir.lattice_depth;
  out.channel_mask = ir.channel_mask;
  out.chunks.reserve(ir.chunk_count);
  std::set<std::tuple<int, int, int>> coords;
  std::set<std::string> seen_names;
  for (std::uint32_t i = 0; i < ir.chunk_count; ++i) {
    ManifestChunkRecord r;
    std::memcpy(&r, chunks->bytes.data() + std::size_t(i) * sizeof r, sizeof r);
    const std::string where = label(kSectionManifestChunks) + ": entry " + std::to_string(i);
    if (std::uint64_t(r.name_offset) + r.name_length > names->bytes.size())
      return Status::fail(ErrorCode::section_out_of_range, where + ": name runs past MANIFEST_NAMES");
    ManifestEntry e;
    std::memcpy(e.coord, r.coord, sizeof e.coord);
    e.channel_mask = r.channel_mask;
    e.file_size = r.file_size;
    e.file_crc32 = r.file_crc32;
    e.file_name.assign(reinterpret_cast<const char*>(names->bytes.data()) + r.name_offset, r.name_length);
    if (!is_safe_chunk_file_name(e.file_name))
      return Status::fail(ErrorCode::bad_name, where + ": file name \"" + e.file_name +
                                                   "\" is not a plain .pfc name inside the folder");
    if (!coords.insert({e.coord[0], e.coord[1], e.coord[2]}).second)
      return Status::fail(ErrorCode::bad_value, where + ": chunk coordinate appears twice");
    if (!seen_names.insert(e.file_name).second)
      return Status::fail(ErrorCode::bad_name, where + ": file name \"" + e.file_name + "\" appears twice");
    if ((e.channel_mask & ~ir.channel_mask) != 0)
      return Status::fail(ErrorCode::bad_value, where + ": channel_mask has bits the manifest's does not");
    if (r.reserved != 0) return Status::fail(ErrorCode::bad_value, where + ": reserved field is not zero");
    out.chunks.push_back(std::move(e));
  }
  return Status::success();
}

std::vector<std::byte> encode_manifest(const Manifest& manifest) {
  ManifestInfoRecord ir{};
  ir.lattice_depth = manifest.lattice_depth;
  ir.chunk_size_m = kChunkSizeM;
  ir.channel_mask = manifest.channel_mask;
  ir.chunk_count = std::uint32_t(manifest.chunks.size());
  std::vector<ManifestChunkRecord> rows;
  std::vector<char> names;
  rows.reserve(manifest.chunks.size());
  for (const ManifestEntry& e : manifest.chunks) {
    ManifestChunkRecord r{};
    std::memcpy(r.coord, e.coord, sizeof r.coord);
    r.channel_mask = e.channel_mask;
    r.file_size = e.file_size;
    r.file_crc32 = e.file_crc32;
    r.name_offset = std::uint32_t(names.size());
    r.name_length = std::uint32_t(e.file_name.size());
    names.insert(names.end(), e.file_name.begin(), e.file_name.end());
    rows.push_back(r);
  }
  const std::array<SectionData, 3> sections = {
      section_of(kSectionManifestInfo, std::span<const ManifestInfoRecord>(&ir, 1)),
      section_of(kSectionManifestChunks, std::span<const ManifestChunkRecord>(rows)),
      section_of(kSectionManifestNames, std::span<const char>(names)),
  };
  const std::int32_t origin[3] = {0, 0, 0};
  return encode_container(FileKind::manifest, origin, manifest.channel_mask, sections);
}

}  // namespace probeforge::formats
