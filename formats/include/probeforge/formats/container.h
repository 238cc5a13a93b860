// The container shared by every probeforge file (chunks and manifests): a 64-byte header,
// a table of sections, and the sections themselves, each 16-byte aligned and checksummed.
// FORMAT.md is the byte-for-byte spec; this header mirrors it.
//
// Reading is zero-copy: parse_container() checks the header and the section table against
// the size of the buffer, and the SectionView spans then point into that buffer. The buffer
// must start on a 16-byte boundary (std::vector<std::byte>, operator new and mmap all do).
#pragma once

#include <array>
#include <bit>
#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include "probeforge/formats/status.h"

namespace probeforge::formats {

static_assert(std::endian::native == std::endian::little,
              "probeforge files are little-endian and used in place");

inline constexpr std::uint32_t kFormatVersion = 1;
inline constexpr std::uint32_t kHeaderSize = 64;
inline constexpr std::uint32_t kSectionEntrySize = 32;
inline constexpr std::uint32_t kSectionAlignment = 16;
inline constexpr std::uint32_t kMaxSections = 64;
inline constexpr std::uint32_t kMaxElementSize = 1u << 20;  // 1 MiB
inline constexpr std::uint64_t kMaxFileSize = std::uint64_t(1) << 40;  // 1 TiB

enum class FileKind : std::uint8_t { chunk, manifest };

// The 8 magic bytes that open each kind of file.
std::array<std::byte, 8> file_magic(FileKind kind);

// The header as decoded (the on-disk layout is in FORMAT.md, section "Header").
struct Header {
  FileKind kind = FileKind::chunk;
  std::uint32_t version = kFormatVersion;
  std::uint32_t section_count = 0;
  std::uint32_t channel_mask = 0;
  std::uint64_t file_size = 0;
  std::int32_t chunk_coord[3] = {0, 0, 0};  // manifests: 0, 0, 0
};

// One row of the section table.
struct SectionEntry {
  std::uint32_t id = 0;
  std::uint32_t element_size = 0;
  std::uint64_t offset = 0;
  std::uint64_t element_count = 0;
  std::uint32_t crc32 = 0;

  std::uint64_t byte_size() const { return std::uint64_t(element_size) * element_count; }
};

struct SectionView {
  SectionEntry entry;
  std::span<const std::byte> bytes;  // element_size * element_count bytes, in the buffer
};

struct ContainerView {
  Header header;
  std::vector<SectionView> sections;  // in file order (ascending offset)

  // The section with this id, or nullptr.
  const SectionView* find(std::uint32_t id) const;
};

struct ParseOptions {
  bool verify_checksums = true;
};

// Checks magic (for the expected kind), version, header fields and its CRC, and every
// section entry (ids unique, sorted by offset, aligned, inside the file, no overlap, sizes
// free of overflow), and the section CRCs if asked. Never reads outside `file`.
Status parse_container(std::span<const std::byte> file, FileKind expected,
                       const ParseOptions& options, ContainerView& out);

// What the writer is given: one typed array per section.
struct SectionData {
  std::uint32_t id = 0;
  std::uint32_t element_size = 0;
  std::uint64_t element_count = 0;
  const void* data = nullptr;  // element_size * element_count bytes
};

// Lays out header, table and sections (in the order given; ids must be unique) with zero
// padding, and fills in every checksum. Deterministic: the same input gives the same bytes.
std::vector<std::byte> encode_container(FileKind kind, const std::int32_t chunk_coord[3],
                                        std::uint32_t channel_mask,
                                        std::span<const SectionData> sections);

// Helper for typed arrays.
template <class T>
SectionData section_of(std::uint32_t id, std::span<const T> items) {
  return SectionData{id, std::uint32_t(sizeof(T)), std::uint64_t(items.size()), items.data()};
}

}  // namespace probeforge::formats
