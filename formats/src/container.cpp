#include "probeforge/formats/container.h"

#include <cstring>
#include <string>

#include "probeforge/formats/crc32.h"

namespace probeforge::formats {
namespace {

// Byte offsets inside the 64-byte header (FORMAT.md, "Header").
constexpr std::size_t kOffMagic = 0, kOffVersion = 8, kOffHeaderSize = 12,
                      kOffSectionCount = 16, kOffChannelMask = 20, kOffFileSize = 24,
                      kOffCoord = 32, kOffFlags = 44, kOffTableCrc = 48,
                      kOffHeaderCrc = 52, kOffReserved = 56;

template <class T>
T load(const std::byte* p) {
  T v;
  std::memcpy(&v, p, sizeof(T));
  return v;
}

template <class T>
void store(std::byte* p, T v) {
  std::memcpy(p, &v, sizeof(T));
}

std::uint64_t align_up(std::uint64_t v) {
  return (v + (kSectionAlignment - 1)) & ~std::uint64_t(kSectionAlignment - 1);
}

std::string section_label(std::size_t index, std::uint32_t id) {
  return "section " + std::to_string(index) + " (id " + std::to_string(id) + ")";
}

}  // namespace

std::array<std::byte, 8> file_magic(FileKind kind) {
  const char* text = kind == FileKind::chunk ? "PFCHUNK" : "PFMANIF";  // + NUL
  std::array<std::byte, 8> m{};
  for (int i = 0; i < 7; ++i) m[i] = std::byte(text[i]);
  return m;
}

const SectionView* ContainerView::find(std::uint32_t id) const {
  for (const SectionView& s : sections)
    if (s.entry.id == id) return &s;
  return nullptr;
}

Status parse_container(std::span<const std::byte> file, FileKind expected,
                       const ParseOptions& options, ContainerView& out) {
  out = ContainerView{};
  const char* kind_name = expected == FileKind::chunk ? "chunk" : "manifest";
  if (file.size() < kHeaderSize)
    return Status::fail(ErrorCode::truncated, "header: file is " + std::to_string(file.size()) +
                                                  " bytes, the header alone is 64");
  if (reinterpret_cast<std::uintptr_t>(file.data()) % kSectionAlignment != 0)
    return Status::fail(ErrorCode::bad_header, "buffer is not 16-byte aligned");
  const std::byte* h = file.data();
  const auto magic = file_magic(expected);
  if (std::memcmp(h + kOffMagic, magic.data(), magic.size()) != 0) {
    const auto other = file_magic(expected == FileKind::chunk ? FileKind::manifest : FileKind::chunk);
    if (std::memcmp(h + kOffMagic, other.data(), other.size()) == 0)
      return Status::fail(ErrorCode::bad_magic, std::string("header: expected a ") + kind_name +
                                                    " file, this is a " +
                                                    (expected == FileKind::chunk ? "manifest" : "chunk"));
    return Status::fail(ErrorCode::bad_magic,
                        std::string("header: not a probeforge ") + kind_name + " file (bad magic)");
  }
  Header hd;
  hd.kind = expected;
  hd.version = load<std::uint32_t>(h + kOffVersion);
  if (hd.version != kFormatVersion)
    return Status::fail(ErrorCode::unsupported_version,
                        "header: format version " + std::to_string(hd.version) +
                            ", this reader reads version " + std::to_string(kFormatVersion) +
                            " (rebake with this probeforge, or read with the matching one)");
  const std::uint32_t stored_crc = load<std::uint32_t>(h + kOffHeaderCrc);
  const std::uint32_t actual_crc = crc32(file.first(kOffHeaderCrc));
  if (stored_crc != actual_crc)
    return Status::fail(ErrorCode::checksum_mismatch, "header: checksum mismatch");
  if (load<std::uint32_t>(h + kOffHeaderSize) != kHeaderSize)
    return Status::fail(ErrorCode::bad_header, "header: header_size is not 64");
  if (load<std::uint32_t>(h + kOffFlags) != 0)
    return Status::fail(ErrorCode::bad_header, "header: flags must be 0 in version 1");
  for (std::size_t i = kOffReserved; i < kHeaderSize; ++i)
    if (h[i] != std::byte{0})
      return Status::fail(ErrorCode::bad_header, "header: reserved bytes are not zero");
  hd.section_count = load<std::uint32_t>(h + kOffSectionCount);
  hd.channel_mask = load<std::uint32_t>(h + kOffChannelMask);
  hd.file_size = load<std::uint64_t>(h + kOffFileSize);
  for (int a = 0; a < 3; ++a) hd.chunk_coord[a] = load<std::int32_t>(h + kOffCoord + 4 * a);
  if (hd.file_size != file.size())
    return Status::fail(file.size() < hd.file_size ? ErrorCode::truncated : ErrorCode::bad_header,
                        "header: file_size says " + std::to_string(hd.file_size) +
                            " bytes, the file has " + std::to_string(file.size()));
  if (hd.section_count > kMaxSections)
    return Status::fail(ErrorCode::bad_header, "header: section_count " +
                                                   std::to_string(hd.section_count) +
                                                   " exceeds the limit of 64");
  const std::uint64_t table_end = kHeaderSize + std::uint64_t(kSectionEntrySize) * hd.section_count;
  if (table_end > file.size())
    return Status::fail(ErrorCode::truncated, "section table: ends past the end of the file");
  // The table has its own CRC (itself covered by the header's), so no flipped bit in an id,
  // an offset or a count goes unnoticed, even with section checksums off.
  if (crc32(file.subspan(kHeaderSize, std::size_t(table_end - kHeaderSize))) != load<std::uint32_t>(h + kOffTableCrc))
    return Status::fail(ErrorCode::checksum_mismatch, "section table: checksum mismatch");

  std::uint64_t previous_end = table_end;
  out.sections.reserve(hd.section_count);
  for (std::uint32_t i = 0; i < hd.section_count; ++i) {
    const std::byte* e = h + kHeaderSize + std::size_t(kSectionEntrySize) * i;
    SectionEntry entry;
    entry.id = load<std::uint32_t>(e + 0);
    entry.element_size = load<std::uint32_t>(e + 4);
    entry.offset = load<std::uint64_t>(e + 8);
    entry.element_count = load<std::uint64_t>(e + 16);
    entry.crc32 = load<std::uint32_t>(e + 24);
    const std::string label = section_label(i, entry.id);
    if (load<std::uint32_t>(e + 28) != 0)
      return Status::fail(ErrorCode::bad_section_table, label + ": reserved field is not zero");
    if (entry.element_size == 0 || entry.element_size > kMaxElementSize)
      return Status::fail(ErrorCode::bad_section_table,
                          label + ": element_size " + std::to_string(entry.element_size) +
                              " is outside 1..1048576");
    // element_count <= file size keeps element_size * element_count below 2^60: no overflow.
    if (entry.element_count > file.size() ||
        entry.byte_size() > file.size())
      return Status::fail(ErrorCode::section_out_of_range,
                          label + ": " + std::to_string(entry.element_count) + " elements of " +
                              std::to_string(entry.element_size) +
                              " bytes do not fit in the file");
    if (entry.offset % kSectionAlignment != 0)
      return Status::fail(ErrorCode::bad_section_table,
                          label + ": offset " + std::to_string(entry.offset) +
                              " is not a multiple of 16");
    if (entry.offset < previous_end)
      return Status::fail(ErrorCode::bad_section_table,
                          label + ": offset " + std::to_string(entry.offset) +
                              " overlaps the section table or the previous section");
    if (entry.offset > file.size() || entry.byte_size() > file.size() - entry.offset)
      return Status::fail(ErrorCode::section_out_of_range,
                          label + ": bytes " + std::to_string(entry.offset) + ".." +
                              std::to_string(entry.offset + entry.byte_size()) +
                              " run past the end of the file (" + std::to_string(file.size()) +
                              " bytes)");
    for (const SectionView& s : out.sections)
      if (s.entry.id == entry.id)
        return Status::fail(ErrorCode::bad_section_table, label + ": id appears twice");
    // Padding between sections must be zero, so a file has one byte representation.
    for (std::uint64_t b = previous_end; b < entry.offset; ++b)
      if (h[b] != std::byte{0})
        return Status::fail(ErrorCode::bad_section_table,
                            label + ": padding before the section is not zero");
    SectionView view{entry, file.subspan(std::size_t(entry.offset), std::size_t(entry.byte_size()))};
    if (options.verify_checksums && crc32(view.bytes) != entry.crc32)
      return Status::fail(ErrorCode::checksum_mismatch, label + ": checksum mismatch");
    previous_end = entry.offset + entry.byte_size();
    out.sections.push_back(view);
  }
  if (align_up(previous_end) != file.size())
    return Status::fail(ErrorCode::bad_section_table,
                        "file: " + std::to_string(file.size() - previous_end) +
                            " bytes after the last section (expected padding to 16 only)");
  for (std::uint64_t b = previous_end; b < file.size(); ++b)
    if (h[b] != std::byte{0})
      return Status::fail(ErrorCode::bad_section_table, "file: trailing padding is not zero");
  out.header = hd;
  return Status::success();
}

std::vector<std::byte> encode_container(FileKind kind, const std::int32_t chunk_coord[3],
                                        std::uint32_t channel_mask,
                                        std::span<const SectionData> sections) {
  const std::uint64_t table_end = kHeaderSize + std::uint64_t(kSectionEntrySize) * sections.size();
  std::vector<std::uint64_t> offsets(sections.size());
  std::uint64_t cursor = align_up(table_end);
  for (std::size_t i = 0; i < sections.size(); ++i) {
    offsets[i] = cursor;
    cursor = align_up(cursor + std::uint64_t(sections[i].element_size) * sections[i].element_count);
  }
  std::vector<std::byte> file(std::size_t(cursor), std::byte{0});
  std::byte* h = file.data();
  const auto magic = file_magic(kind);
  std::memcpy(h + kOffMagic, magic.data(), magic.size());
  store<std::uint32_t>(h + kOffVersion, kFormatVersion);
  store<std::uint32_t>(h + kOffHeaderSize, kHeaderSize);
  store<std::uint32_t>(h + kOffSectionCount, std::uint32_t(sections.size()));
  store<std::uint32_t>(h + kOffChannelMask, channel_mask);
  store<std::uint64_t>(h + kOffFileSize, cursor);
  for (int a = 0; a < 3; ++a) store<std::int32_t>(h + kOffCoord + 4 * a, chunk_coord[a]);
  store<std::uint32_t>(h + kOffFlags, 0);
  for (std::size_t i = 0; i < sections.size(); ++i) {
    const SectionData& s = sections[i];
    const std::size_t bytes = std::size_t(s.element_size) * std::size_t(s.element_count);
    if (bytes) std::memcpy(h + offsets[i], s.data, bytes);
    std::byte* e = h + kHeaderSize + std::size_t(kSectionEntrySize) * i;
    store<std::uint32_t>(e + 0, s.id);
    store<std::uint32_t>(e + 4, s.element_size);
    store<std::uint64_t>(e + 8, offsets[i]);
    store<std::uint64_t>(e + 16, s.element_count);
    store<std::uint32_t>(e + 24, crc32(std::span<const std::byte>(h + offsets[i], bytes)));
  }
  store<std::uint32_t>(h + kOffTableCrc,
                       crc32(std::span<const std::byte>(h + kHeaderSize, std::size_t(table_end - kHeaderSize))));
  store<std::uint32_t>(h + kOffHeaderCrc, crc32(std::span<const std::byte>(h, kOffHeaderCrc)));
  return file;
}

}  // namespace probeforge::formats
