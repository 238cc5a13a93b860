#include "probeforge/runtime/baked_folder.h"

#include <string>

#include "probeforge/formats/crc32.h"
#include "probeforge/formats/file_io.h"

namespace probeforge::runtime {

using formats::ErrorCode;

Status open_baked_folder(const std::filesystem::path& folder, BakedFolder& out) {
  out = BakedFolder{};
  std::vector<std::byte> bytes;
  const std::filesystem::path manifest_path = folder / formats::kManifestFileName;
  if (Status s = formats::read_file(manifest_path, bytes); !s) return s;
  if (Status s = formats::read_manifest(bytes, out.manifest); !s)
    return Status::fail(s.code, manifest_path.string() + ": " + s.message);
  out.path = folder;
  return Status::success();
}

const formats::ManifestEntry* find_chunk(const BakedFolder& folder, const std::int32_t coord[3]) {
  for (const formats::ManifestEntry& e : folder.manifest.chunks)
    if (e.coord[0] == coord[0] && e.coord[1] == coord[1] && e.coord[2] == coord[2]) return &e;
  return nullptr;
}

Status load_chunk(const BakedFolder& folder, const std::int32_t coord[3], const LoadOptions& options,
                  LoadedChunk& out) {
  const formats::ManifestEntry* entry = find_chunk(folder, coord);
  const std::string name = formats::canonical_chunk_file_name(coord);
  if (!entry)
    return Status::fail(ErrorCode::missing_section, "chunk " + name + " is not in the manifest");
  const std::filesystem::path path = folder.path / entry->file_name;
  LoadedChunk chunk;
  if (Status s = formats::read_file(path, chunk.bytes); !s) return s;
  if (chunk.bytes.size() != entry->file_size ||
      (options.verify_checksums && formats::crc32(chunk.bytes) != entry->file_crc32))
    return Status::fail(ErrorCode::checksum_mismatch,
                        path.string() + ": size or CRC differs from the manifest");
  if (Status s = formats::read_chunk(chunk.bytes, {options.verify_checksums}, chunk.view); !s)
    return Status::fail(s.code, path.string() + ": " + s.message);
  for (int a = 0; a < 3; ++a)
    if (chunk.view.info.coord[a] != coord[a])
      return Status::fail(ErrorCode::bad_value, path.string() + ": holds another chunk coordinate");
  out = std::move(chunk);
  return Status::success();
}

}  // namespace probeforge::runtime
