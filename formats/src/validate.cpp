#include "probeforge/formats/validate.h"

#include <array>
#include <charconv>
#include <cmath>
#include <cstring>
#include <map>
#include <set>
#include <string>

#include "probeforge/formats/crc32.h"
#include "probeforge/formats/file_io.h"
#include "probeforge/formats/half.h"
#include "probeforge/formats/octahedral.h"
#include "probeforge/formats/manifest.h"

namespace probeforge::formats {
namespace {

// After this many problems in one section, report a count instead of every element.
constexpr std::size_t kMaxProblemsPerSection = 20;

struct SectionProblems {
  ValidationReport& report;
  const std::string& file;
  const char* section;
  std::size_t count = 0;

  void add(const std::string& element, const std::string& message) {
    if (++count <= kMaxProblemsPerSection)
      report.problems.push_back({file, section, element, ErrorCode::bad_value, message});
  }
  ~SectionProblems() {
    if (count > kMaxProblemsPerSection)
      report.problems.push_back({file, section, "", ErrorCode::bad_value,
                                 std::to_string(count - kMaxProblemsPerSection) + " more problems"});
  }
};

// A reader failure as a Problem. The readers' messages lead with where they stopped
// ("header: ...", "section table: ...", "section 3 (id 5): ...", "section CELLS (id 2): cell 7:
// ..."); the section and element are taken from there so --json can list them as fields.
Problem read_failure(const std::string& file, const Status& s, const char* (*section_name)(std::uint32_t)) {
  Problem p{file, "", "", s.code, s.message};
  std::string rest = s.message;
  if (rest.rfind("header: ", 0) == 0) {
    p.section = "header";
  } else if (rest.rfind("section table: ", 0) == 0) {
    p.section = "section table";
  } else if (rest.rfind("section ", 0) == 0) {
    const std::size_t id_at = rest.find("(id ");
    const std::size_t end = rest.find("): ");
    if (id_at != std::string::npos && end != std::string::npos && id_at < end) {
      const std::string digits = rest.substr(id_at + 4, end - id_at - 4);
      std::uint32_t id = 0;
      const auto [ptr, ec] = std::from_chars(digits.data(), digits.data() + digits.size(), id);
      const bool numeric = ec == std::errc{} && ptr == digits.data() + digits.size();
      const char* name = numeric ? section_name(id) : nullptr;
      p.section = name ? name : "id " + digits;
      rest = rest.substr(end + 3);
      for (const char* kind : {"cell ", "probe ", "entry ", "material ", "triangle ", "vertex "})
        if (rest.rfind(kind, 0) == 0) {
          const std::size_t digits_end = rest.find_first_not_of("0123456789", std::strlen(kind));
          if (digits_end != std::strlen(kind)) p.element = rest.substr(0, digits_end);
        }
    }
  }
  return p;
}

bool finite3(const float v[3]) {
  return std::isfinite(v[0]) && std::isfinite(v[1]) && std::isfinite(v[2]);
}

// The TESS_ sections: finite values in range, and the channel bit that says they are there.
void validate_tessellation(const ChunkView& chunk, const std::string& file, ValidationReport& report) {
  const bool has_mesh = !chunk.tess_triangles.empty() || !chunk.tess_vertices.empty() || !chunk.tess_materials.empty();
  if (has_mesh != ((chunk.header.channel_mask & kChannelDisplacement) != 0)) {
    SectionProblems p{report, file, "header"};
    p.add("", has_mesh ? "TESS_ sections present without the displacement channel bit"
                       : "displacement channel bit set without TESS_ sections");
  }
  {
    SectionProblems p{report, file, "TESS_MATERIALS"};
    for (std::size_t i = 0; i < chunk.tess_materials.size(); ++i) {
      const TessMaterial& m = chunk.tess_materials[i];
      const std::string element = "material " + std::to_string(i);
      const float values[6] = {m.scale_m, m.bias_m, m.amplitude_m, m.wavelength_m, m.min_displacement_m,
                               m.max_displacement_m};
      bool finite = true;
      for (float v : values) finite &= std::isfinite(v);
      if (!finite) {
        p.add(element, "NaN or Inf");
        continue;
      }
      if (!(m.min_displacement_m <= m.max_displacement_m) || m.min_displacement_m < -1 || m.max_displacement_m > 1)
        p.add(element, "displacement range is not an interval within [-1, 1] m");
      if (m.kind == kTessSine && !(m.wavelength_m > 0)) p.add(element, "sine wavelength is not positive");
      if (m.reserved != 0) p.add(element, "reserved field is not zero");
    }
  }
  {
    SectionProblems p{report, file, "TESS_TRIANGLES"};
    for (std::size_t i = 0; i < chunk.tess_triangles.size(); ++i) {
      const float w = chunk.tess_triangles[i].waste_factor;
      if (!std::isfinite(w) || !(w == 0 || w >= 0.999f)) p.add("triangle " + std::to_string(i), "waste factor is not 0 or at least 1");
    }
  }
  {
    SectionProblems p{report, file, "TESS_VERTICES"};
    for (std::size_t i = 0; i < chunk.tess_vertices.size(); ++i) {
      const TessVertex& v = chunk.tess_vertices[i];
      const std::string element = "vertex " + std::to_string(i);
      if (!finite3(v.position_m) || !finite3(v.normal) || !std::isfinite(v.uv[0]) || !std::isfinite(v.uv[1]) ||
          !std::isfinite(v.displacement_weight)) {
        p.add(element, "NaN or Inf");
        continue;
      }
      const float length2 = v.normal[0] * v.normal[0] + v.normal[1] * v.normal[1] + v.normal[2] * v.normal[2];
      if (std::fabs(length2 - 1.0f) > 1e-3f) p.add(element, "normal is not unit length");
      if (!(v.displacement_weight >= 0 && v.displacement_weight <= 1)) p.add(element, "displacement weight outside [0, 1]");
      for (float x : v.position_m)
        if (x != std::nearbyint(x / kTessPositionQuantumM) * kTessPositionQuantumM) {
          p.add(element, "position is not on the 1/4096 m grid");
          break;
        }
      if (v.reserved != 0) p.add(element, "reserved field is not zero");
    }
  }
}

}  // namespace

void validate_chunk(const ChunkView& chunk, const std::string& file, ValidationReport& report) {
  const ChunkInfo& info = chunk.info;
  const std::int64_t extent = std::int64_t(1) << info.lattice_depth;
  report.chunks_checked += 1;
  report.cells_checked += chunk.cells.size();
  report.probes_checked += chunk.probes.size();
  {
    SectionProblems p{report, file, "CHUNK_INFO"};
    if (!finite3(info.bounds_min_m) || !finite3(info.bounds_max_m))
      p.add("", "bounds are not finite");
    for (std::uint32_t r : info.reserved)
      if (r != 0) p.add("", "reserved field is not zero");
  }
  {
    SectionProblems p{report, file, "PROBES"};
    for (std::size_t i = 0; i < chunk.probes.size(); ++i) {
      const Probe& probe = chunk.probes[i];
      const std::string element = "probe " + std::to_string(i);
      if (!finite3(probe.offset_m)) {
        p.add(element, "offset is NaN or Inf");
        continue;
      }
      for (int a = 0; a < 3; ++a) {
        const std::int64_t local = std::int64_t(probe.lattice[a]) - std::int64_t(info.coord[a]) * extent;
        if (local < 0 || local > extent)
          p.add(element, "lattice key lies outside the chunk");
        // Relocation moves a probe by at most 0.45 of an adjacent cell's edge, and no cell is
        // larger than the chunk.
        if (std::fabs(probe.offset_m[a]) > 0.45f * kChunkSizeM)
          p.add(element, "offset from its lattice corner exceeds 0.45 x 64 m");
      }
      if (probe.flags & ~kProbeRelocated) p.add(element, "unknown flags");
      if (probe.reserved != 0) p.add(element, "reserved field is not zero");
    }
  }
  {
    SectionProblems p{report, file, "PROBE_SH"};
    for (std::size_t i = 0; i < chunk.sh.size(); ++i) {
      bool bad = false;
      for (float c : chunk.sh[i].coeff) bad |= !std::isfinite(c);
      if (bad) p.add("probe " + std::to_string(i), "coefficient is NaN or Inf");
    }
  }
  {
    SectionProblems p{report, file, "PROBE_SH_BAND4"};
    for (std::size_t i = 0; i < chunk.sh_band4.size(); ++i) {
      bool bad = false;
      for (float c : chunk.sh_band4[i].luminance_coeff) bad |= !std::isfinite(c);
      if (bad) p.add("probe " + std::to_string(i), "coefficient is NaN or Inf");
    }
  }
  {
    SectionProblems p{report, file, "PROBE_IRRADIANCE"};
    for (std::size_t i = 0; i < chunk.irradiance.size(); ++i) {
      bool bad = false;
      for (std::uint16_t h : chunk.irradiance[i].rgb_half) bad |= !(half_to_float(h) >= 0.0f) || !std::isfinite(half_to_float(h));
      if (bad) p.add("probe " + std::to_string(i), "irradiance is negative, NaN or Inf");
    }
  }
  {
    SectionProblems p{report, file, "PROBE_DOMINANT_LIGHT"};
    for (std::size_t i = 0; i < chunk.dominant_light.size(); ++i) {
      const ProbeDominantLight& d = chunk.dominant_light[i];
      if (!finite3(d.direction) || !finite3(d.rgb)) p.add("probe " + std::to_string(i), "NaN or Inf");
    }
  }
  {
    SectionProblems p{report, file, "LOCAL_LIGHTS"};
    for (std::size_t i = 0; i < chunk.local_lights.size(); ++i) {
      const BakedLocalLight& l = chunk.local_lights[i];
      const std::string element = "light " + std::to_string(i);
      if (!finite3(l.position_m) || !finite3(l.direction) || !std::isfinite(l.range_m) || l.range_m < 0 ||
          !std::isfinite(l.cos_inner) || !std::isfinite(l.cos_outer))
        p.add(element, "NaN or Inf, or a negative range");
      if (l.spot > 1) p.add(element, "spot is neither 0 nor 1");
      if (l.reserved[0] != 0 || l.reserved[1] != 0) p.add(element, "reserved field is not zero");
    }
    if (!chunk.local_lights.empty() && !(chunk.header.channel_mask & kChannelLocalLights))
      p.add("", "present without channel bit local_lights");
  }
  {
    SectionProblems p{report, file, "PROBE_LIGHT_FACTORS"};
    for (std::size_t i = 0; i < chunk.probe_light_lists.size(); ++i) {
      const ProbeLightList& run = chunk.probe_light_lists[i];
      for (std::uint32_t k = 0; k < run.count; ++k) {
        const ProbeLightFactors& f = chunk.probe_light_factors[run.first + k];
        const std::string element = "probe " + std::to_string(i) + " light " + std::to_string(f.light);
        if (!std::isfinite(f.scale) || !(f.scale > 0)) p.add(element, "scale is not a positive finite number");
        bool on_sky = false, any = false;
        for (int t = 0; t < 256; ++t) {
          if (f.code[t] == 0) continue;
          any = true;
          // A texel whose every ray escaped has no surface to light.
          on_sky |= chunk.gbuffers[i].texel[t].sky_visibility == 255;
        }
        if (!any) p.add(element, "every texel's factor is zero (such a light has no element)");
        if (on_sky) p.add(element, "lights a texel whose rays all escaped");
      }
    }
  }
  {
    SectionProblems p{report, file, "PRUNED_PROBES"};
    for (std::size_t i = 0; i < chunk.pruned.size(); ++i) {
      const PrunedProbe& pr = chunk.pruned[i];
      if (pr.reason != kPrunedInsideGeometry && pr.reason != kPrunedKillVolume)
        p.add("entry " + std::to_string(i), "unknown reason " + std::to_string(pr.reason));
      for (int a = 0; a < 3; ++a) {
        const std::int64_t local = std::int64_t(pr.lattice[a]) - std::int64_t(info.coord[a]) * extent;
        if (local < 0 || local > extent) {
          p.add("entry " + std::to_string(i), "lattice key lies outside the chunk");
          break;
        }
      }
    }
  }
  {
    SectionProblems p{report, file, "PROBE_GBUFFER"};
    for (std::size_t i = 0; i < chunk.gbuffers.size(); ++i)
      for (const GBufferTexel& t : chunk.gbuffers[i].texel) {
        const float d = half_to_float(t.depth_half);
        if (!std::isfinite(d) || d < 0) {
          p.add("probe " + std::to_string(i), "depth is NaN, Inf or negative");
          break;
        }
      }
  }
  {
    SectionProblems p{report, file, "PROBE_DEPTH"};
    for (std::size_t i = 0; i < chunk.depths.size(); ++i) {
      const ProbeDepth& dm = chunk.depths[i];
      bool bad_value = false, bad_border = false;
      for (std::uint16_t h : dm.depth_half) {
        const float d = half_to_float(h);
        bad_value |= !std::isfinite(d) || d < 0;
      }
      // The border must repeat the texels across the octahedral map's edges.
      for (int j = -1; j <= kDepthSide; ++j)
        for (int k = -1; k <= kDepthSide; ++k) {
          if (j >= 0 && j < kDepthSide && k >= 0 && k < kDepthSide) continue;
          const auto w = octahedral_wrap(k, j, kDepthSide);
          bad_border |= dm.depth_half[(j + 1) * kDepthStoredSide + (k + 1)] !=
                        dm.depth_half[(w[1] + 1) * kDepthStoredSide + (w[0] + 1)];
        }
      if (bad_value) p.add("probe " + std::to_string(i), "depth is NaN, Inf or negative");
      if (bad_border) p.add("probe " + std::to_string(i), "border texels do not repeat the wrapped map");
    }
  }
  {
    SectionProblems p{report, file, "CELL_PROBES"};
    for (std::size_t i = 0; i < chunk.cells.size(); ++i) {
      const Cell& cell = chunk.cells[i];
      const std::int64_t edge = std::int64_t(1) << (info.lattice_depth - cell.level);
      bool any = false;
      for (int k = 0; k < 8; ++k) {
        const std::uint32_t index = chunk.cell_probes[i].probe[k];
        if (index == kInvalidIndex) continue;
        any = true;
        const Probe& probe = chunk.probes[index];
        for (int a = 0; a < 3; ++a) {
          const std::int64_t corner = std::int64_t(info.coord[a]) * extent + cell.lattice_min[a] +
                                      (((k >> a) & 1) ? edge : 0);
          if (probe.lattice[a] != corner) {
            p.add("cell " + std::to_string(i), "corner " + std::to_string(k) + " names probe " +
                                                   std::to_string(index) +
                                                   ", whose lattice key is not that corner");
            break;
          }
        }
      }
      if (!any) p.add("cell " + std::to_string(i), "no valid corner probe (such cells are pruned)");
    }
  }
  validate_tessellation(chunk, file, report);
  {
    SectionProblems p{report, file, "CELL_LUT"};
    const std::int64_t side = std::int64_t(1) << info.cell_lut_depth;
    const std::int64_t step = extent / side;  // lattice steps per LUT entry
    for (std::int64_t z = 0; z < side; ++z)
      for (std::int64_t y = 0; y < side; ++y)
        for (std::int64_t x = 0; x < side; ++x) {
          const std::uint32_t index = chunk.cell_lut[std::size_t((z * side + y) * side + x)];
          if (index == kInvalidIndex) continue;
          const Cell& cell = chunk.cells[index];
          const std::int64_t edge = std::int64_t(1) << (info.lattice_depth - cell.level);
          const std::int64_t lut_min[3] = {x * step, y * step, z * step};
          for (int a = 0; a < 3; ++a)
            if (lut_min[a] < cell.lattice_min[a] || lut_min[a] + step > cell.lattice_min[a] + edge) {
              p.add("entry " + std::to_string((z * side + y) * side + x),
                    "names cell " + std::to_string(index) + ", which does not contain it");
              break;
            }
        }
  }
}

void validate_chunk_file(const std::filesystem::path& path, ValidationReport& report) {
  std::vector<std::byte> bytes;
  if (Status s = read_file(path, bytes); !s) {
    report.problems.push_back({path.string(), "", "", s.code, s.message});
    return;
  }
  ChunkView view;
  if (Status s = read_chunk(bytes, ChunkReadOptions{true}, view); !s) {
    report.problems.push_back(read_failure(path.string(), s, chunk_section_name));
    return;
  }
  validate_chunk(view, path.string(), report);
}

namespace {

// A probe on a chunk border, as one chunk stores it: the CRC of its PROBES record,
// G-buffer and depth map, which every chunk holding it must agree on bit for bit.
struct BorderProbe {
  std::string file;
  std::uint32_t crc = 0;
};

std::uint32_t probe_crc(const ChunkView& c, std::size_t i) {
  std::uint32_t crc = crc32(std::as_bytes(std::span<const Probe>(&c.probes[i], 1)));
  crc = crc32(std::as_bytes(std::span<const ProbeGBuffer>(&c.gbuffers[i], 1)), crc);
  return crc32(std::as_bytes(std::span<const ProbeDepth>(&c.depths[i], 1)), crc);
}

void check_border_probes(const ChunkView& c, const std::string& file,
                         std::map<std::array<std::int32_t, 3>, BorderProbe>& seen, ValidationReport& report) {
  const std::int64_t extent = std::int64_t(1) << c.info.lattice_depth;
  SectionProblems p{report, file, "PROBES"};
  for (std::size_t i = 0; i < c.probes.size(); ++i) {
    const std::int32_t* l = c.probes[i].lattice;
    bool on_border = false;
    for (int a = 0; a < 3; ++a) on_border |= (std::int64_t(l[a]) - std::int64_t(c.info.coord[a]) * extent) % extent == 0;
    if (!on_border) continue;
    const std::uint32_t crc = probe_crc(c, i);
    auto [it, inserted] = seen.try_emplace({l[0], l[1], l[2]}, BorderProbe{file, crc});
    if (!inserted && it->second.crc != crc)
      p.add("probe " + std::to_string(i), "border probe at lattice (" + std::to_string(l[0]) + ", " +
                                              std::to_string(l[1]) + ", " + std::to_string(l[2]) +
                                              ") differs from the same probe in " + it->second.file);
  }
}

}  // namespace

void validate_folder(const std::filesystem::path& folder, ValidationReport& report) {
  std::map<std::array<std::int32_t, 3>, BorderProbe> border_probes;
  const std::filesystem::path manifest_path = folder / kManifestFileName;
  std::vector<std::byte> bytes;
  if (Status s = read_file(manifest_path, bytes); !s) {
    report.problems.push_back({manifest_path.string(), "", "", s.code, s.message});
    return;
  }
  Manifest manifest;
  if (Status s = read_manifest(bytes, manifest); !s) {
    report.problems.push_back(read_failure(manifest_path.string(), s, manifest_section_name));
    return;
  }
  std::set<std::string> named;
  for (std::size_t i = 0; i < manifest.chunks.size(); ++i) {
    const ManifestEntry& entry = manifest.chunks[i];
    const std::filesystem::path path = folder / entry.file_name;
    const std::string element = "entry " + std::to_string(i) + " (" + entry.file_name + ")";
    named.insert(entry.file_name);
    std::vector<std::byte> chunk_bytes;
    if (Status s = read_file(path, chunk_bytes); !s) {
      report.problems.push_back({manifest_path.string(), "MANIFEST_CHUNKS", element, s.code,
                                 "names a chunk that cannot be read: " + s.message});
      continue;
    }
    if (chunk_bytes.size() != entry.file_size || crc32(chunk_bytes) != entry.file_crc32) {
      report.problems.push_back({manifest_path.string(), "MANIFEST_CHUNKS", element,
                                 ErrorCode::checksum_mismatch,
                                 "chunk file size or CRC differs from the manifest (stale or "
                                 "modified chunk)"});
      // Go on into the chunk: what is wrong inside it is what a user needs to know next.
    }
    ChunkView view;
    if (Status s = read_chunk(chunk_bytes, ChunkReadOptions{true}, view); !s) {
      report.problems.push_back(read_failure(path.string(), s, chunk_section_name));
      continue;
    }
    for (int a = 0; a < 3; ++a)
      if (view.info.coord[a] != entry.coord[a]) {
        report.problems.push_back({path.string(), "CHUNK_INFO", "", ErrorCode::bad_value,
                                   "chunk coordinate differs from the manifest entry"});
        break;
      }
    if (view.info.lattice_depth != manifest.lattice_depth)
      report.problems.push_back({path.string(), "CHUNK_INFO", "", ErrorCode::bad_value,
                                 "lattice_depth differs from the manifest"});
    if (view.header.channel_mask != entry.channel_mask)
      report.problems.push_back({path.string(), "header", "", ErrorCode::bad_value,
                                 "channel_mask differs from the manifest entry"});
    validate_chunk(view, path.string(), report);
    check_border_probes(view, path.string(), border_probes, report);
  }
  std::error_code ec;
  for (const auto& item : std::filesystem::directory_iterator(folder, ec)) {
    const std::string name = item.path().filename().string();
    if (item.path().extension() == ".pfc" && !named.count(name))
      report.warnings.push_back({item.path().string(), "", "", ErrorCode::ok,
                                 "chunk file not named by the manifest (ignored by loaders)"});
  }
}

}  // namespace probeforge::formats
