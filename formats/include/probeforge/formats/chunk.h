// A chunk file: everything an engine needs for one 64 m cube of the world. Layouts here are
// the on-disk layouts (little-endian, used in place); FORMAT.md, "Chunk file", is the spec.
//
// Coordinates: a chunk's world-space origin is chunk_coord * 64 m exactly. Inside a chunk,
// cells live on an integer lattice of 2^lattice_depth steps per axis (the finest cell edge
// is 64 m / 2^lattice_depth); probe positions are float metres relative to the chunk
// origin, so precision does not degrade 10 km from the world origin.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <span>
#include <vector>

#include "probeforge/formats/container.h"
#include "probeforge/formats/octahedral.h"

namespace probeforge::formats {

inline constexpr float kChunkSizeM = 64.0f;
inline constexpr std::uint32_t kMaxLatticeDepth = 16;  // finest cell: 64 m / 65536 ~ 1 mm
inline constexpr std::uint32_t kMaxCellLutDepth = 8;   // 256^3 entries, 64 MiB
inline constexpr std::uint32_t kInvalidIndex = 0xFFFFFFFFu;

// Section ids of a chunk file. Readers skip ids they do not know.
enum ChunkSectionId : std::uint32_t {
  kSectionChunkInfo = 1,
  kSectionCells = 2,
  kSectionCellProbes = 3,
  kSectionCellLut = 4,
  kSectionProbes = 5,
  kSectionProbeGBuffer = 6,
  kSectionProbeDepth = 7,
  kSectionPrunedProbes = 8,
  kSectionProbeSh = 9,              // optional: present when the bake lit the probes
  kSectionProbeIrradiance = 10,     // optional: settings "irradiance_map"
  kSectionProbeDominantLight = 11,  // optional: settings "dominant_light"
  // Optional, all four or none (channel bit displacement): the tessellator's base meshes.
  kSectionTessMaterials = 12,
  kSectionTessVertices = 13,
  kSectionTessTriangles = 14,
  kSectionTessHeights = 15,
  // Optional, all three or none: how much of each point and spot light reaches each G-buffer
  // texel's surface, from bake-time shadow rays (settings local_light_shadows "rays").
  kSectionLocalLights = 16,
  kSectionProbeLightLists = 17,
  kSectionProbeLightFactors = 18,
  kSectionProbeBounceScale = 19,  // optional: settings "bounce_gather_rays_per_texel"
  kSectionProbeShBand4 = 20,      // optional: settings "sh_band4"
  kSectionProbeSunLight = 21,     // optional: with the sun channel
};

// The name FORMAT.md uses for a section id ("CHUNK_INFO"), or nullptr when unknown.
const char* chunk_section_name(std::uint32_t id);

// Channel mask bits: which effects' data the file holds (header and manifest).
enum ChannelBit : std::uint32_t {
  kChannelSky = 1u << 0,
  kChannelSun = 1u << 1,
  kChannelWater = 1u << 2,
  kChannelLocalLights = 1u << 3,
  kChannelBounces = 1u << 4,
  kChannelSound = 1u << 5,
  kChannelDisplacement = 1u << 6,
  kChannelIrradianceMap = 1u << 7,
  kChannelDominantLight = 1u << 8,
};
inline constexpr std::uint32_t kKnownChannels = (1u << 9) - 1;

// Name of one channel bit ("sky"), or nullptr.
const char* channel_name(std::uint32_t bit);

// CHUNK_INFO: exactly one element.
struct ChunkInfo {
  std::int32_t coord[3];          // chunk coordinate = floor(world / 64 m)
  std::uint32_t lattice_depth;    // finest cell edge = 64 m / 2^lattice_depth
  float chunk_size_m;             // always 64
  std::uint32_t cell_lut_depth;   // the cell LUT has 2^cell_lut_depth entries per axis
  float bounds_min_m[3];          // baked region inside the chunk, chunk-local metres
  float bounds_max_m[3];
  std::uint32_t reserved[4];      // zero
};
static_assert(sizeof(ChunkInfo) == 64);

// CELLS: one element per leaf cell.
struct Cell {
  std::uint16_t lattice_min[3];  // chunk-local lattice coordinate of the min corner
  std::uint8_t level;            // 0 = the whole chunk; edge = 2^(lattice_depth - level) steps
  std::uint8_t flags;            // zero in version 1
};
static_assert(sizeof(Cell) == 8);

// CELL_PROBES (the probe LUT): per cell, its 8 corner probes, corner index x + 2y + 4z;
// kInvalidIndex where the corner's probe was pruned.
struct CellProbes {
  std::uint32_t probe[8];
};
static_assert(sizeof(CellProbes) == 32);

// PROBES: one element per probe. The probe sits at its lattice corner plus offset_m, so a
// probe on a chunk border is stored bit for bit the same in both chunks.
struct Probe {
  float offset_m[3];         // from its lattice corner; non-zero only if relocated
  std::int32_t lattice[3];   // world lattice coordinate of its corner (the dedupe key)
  std::uint32_t flags;       // kProbeRelocated, ...
  std::uint32_t reserved;    // zero
};
static_assert(sizeof(Probe) == 32);
inline constexpr std::uint32_t kProbeRelocated = 1u << 0;

// One G-buffer texel, 8 bytes (FORMAT.md, "PROBE_GBUFFER").
struct GBufferTexel {
  std::uint16_t albedo_rgb565;  // linear albedo, 5:6:5 bits
  std::uint8_t normal_oct[2];   // octahedral-encoded mean surface normal, unorm8 of [-1, 1]
  std::uint8_t sky_visibility;  // unorm8: fraction of the texel's rays that escape
  std::uint8_t sun_visibility;  // unorm8: the hits' sun light over the mean normal's cosine (FORMAT.md)
  std::uint16_t depth_half;     // binary16 distance to the hits' mean plane along the centre, m (FORMAT.md)
};
static_assert(sizeof(GBufferTexel) == 8);

// The texel's mean normal as every reader decodes it (the capture derives sun_visibility
// from this very value, so the relighter's sun matches the bake's bit for bit).
inline OctDirection gbuffer_texel_normal(const GBufferTexel& t) {
  return octahedral_decode({float(t.normal_oct[0]) / 255.0f * 2.0f - 1.0f, float(t.normal_oct[1]) / 255.0f * 2.0f - 1.0f});
}

// PROBE_GBUFFER: per probe, 16 x 16 texels of the octahedral map (octahedral.h).
struct ProbeGBuffer {
  GBufferTexel texel[16 * 16];
};
static_assert(sizeof(ProbeGBuffer) == 2048);

// PROBE_DEPTH: per probe, the 24 x 24 radial depth map excluding water with its one-texel
// wrapped border: 26 x 26 binary16 distances in metres (65504 where no ray hit).
struct ProbeDepth {
  std::uint16_t depth_half[26 * 26];
};
static_assert(sizeof(ProbeDepth) == 1352);

// PROBE_SH: per probe, L2 SH radiance coefficients (9 x RGB, coefficient-major) as float32.
// (binary16 would save 54 bytes a probe, but its subnormals below 6e-5 break exact linearity
// in the light: doubling every light must double every stored coefficient.)
struct ProbeSh {
  float coeff[27];
};
static_assert(sizeof(ProbeSh) == 108);

// PROBE_IRRADIANCE: per probe, a 16 x 16 octahedral map of irradiance convolved from the
// texel radiances directly (no SH truncation; FORMAT.md), binary16 RGB per texel.
struct ProbeIrradiance {
  std::uint16_t rgb_half[16 * 16 * 3];
};
static_assert(sizeof(ProbeIrradiance) == 1536);

// PROBE_BOUNCE_SCALE: per probe and G-buffer texel, a factor on the bounce light read at the
// texel's mean hit (FORMAT.md): the bake measured, with rays inside the texel, how much more
// or less light the texel's own hits read than its mean hit, which a relighter cannot
// trace. A code c stands for 2^((c - 80) / 20): 80 is exactly 1, steps of 1/20 stop
// (3.5%) from 1/16 to 430.
struct ProbeBounceScale {
  std::uint8_t code[16 * 16];
};
static_assert(sizeof(ProbeBounceScale) == 256);
inline constexpr std::uint8_t kBounceScaleOne = 80;
inline float bounce_scale_factor(std::uint8_t code) {
  return std::exp2(float(int(code) - int(kBounceScaleOne)) / 20.0f);
}
// The nearest code to a factor (non-finite or non-positive factors: 1).
inline std::uint8_t bounce_scale_code(double factor) {
  if (!(factor > 0) || !std::isfinite(factor)) return kBounceScaleOne;
  const double c = std::round(double(kBounceScaleOne) + 20.0 * std::log2(factor));
  return std::uint8_t(c < 0 ? 0 : c > 255 ? 255 : c);
}

// PROBE_SUN_LIGHT: per probe and G-buffer texel, the baked sun's light on the texel's hits
// as a fraction of the sun's irradiance: the mean over the hits of visible x max(0, n .
// to_sun) (FORMAT.md). The relighter lights a texel by sun x this where a chunk has it: the
// G-buffer's sun_visibility goes through the mean normal's cosine, which is not the hits'
// mean where a texel spans surfaces at several angles, and is 0 where the mean normal faces
// away from the sun. A code c stands for (c / 255)^2: square-root steps, so a dim texel keeps
// a few per cent (0.39 at c = 160, a 1.3% step; 0.01 at c = 26, 8%).
struct ProbeSunLight {
  std::uint8_t code[16 * 16];
};
static_assert(sizeof(ProbeSunLight) == 256);
inline float sun_light_fraction(std::uint8_t code) {
  const float r = float(code) / 255.0f;
  return r * r;
}
// The nearest code to a fraction, in the square-root domain (out of [0, 1] or NaN: clamped, NaN 0).
inline std::uint8_t sun_light_code(double fraction) {
  if (!(fraction > 0)) return 0;
  const double c = std::round(255.0 * std::sqrt(std::min(fraction, 1.0)));
  return std::uint8_t(c);
}

// PROBE_DOMINANT_LIGHT: per probe, the direction the L1 band points to (unit; luminance
// weighted) and the colour of the directional light along it that best fits all 9
// coefficients in the least-squares sense.
struct ProbeDominantLight {
  float direction[3];
  float rgb[3];
};
static_assert(sizeof(ProbeDominantLight) == 24);

// PROBE_SH_BAND4: per probe, the l = 4 band of its radiance's luminance (0.2126 R + 0.7152 G
// + 0.0722 B), 9 coefficients in the order m = -4 .. 4 (basis in spherical_harmonics.h),
// windowed so that with the L2 SH the luminance irradiance stays non-negative (FORMAT.md).
// The cosine kernel's l = 3 term is zero, so this is the next band irradiance has: it takes
// most of the L2 truncation away from the dim side of a probe that sees a bright spot.
struct ProbeShBand4 {
  float luminance_coeff[9];
};
static_assert(sizeof(ProbeShBand4) == 36);

// PRUNED_PROBES: diagnostics, not used at run time: the corners of this chunk's cells whose
// probe the bake removed, and why (for pictures and reports).
struct PrunedProbe {
  std::int32_t lattice[3];
  std::uint32_t reason;  // kPrunedInsideGeometry or kPrunedKillVolume
};
static_assert(sizeof(PrunedProbe) == 16);
inline constexpr std::uint32_t kPrunedInsideGeometry = 1;
inline constexpr std::uint32_t kPrunedKillVolume = 2;

// Local light factors (FORMAT.md, "Local light factors"): per probe, for each point or spot
// light that reaches at least one of its G-buffer texels, each texel's mean over its surface
// hits of the light's geometric term (shadowed by bake-time rays), so the relighter needs
// only the light's intensity. It uses them while the light keeps its baked position, range
// and cone; otherwise it falls back to the probe-depth shadow test (depth_map_shadow.h).
//
// LOCAL_LIGHTS: one element per point or spot light of the bake, in the bake's light order.
struct BakedLocalLight {
  float position_m[3];  // chunk-local metres
  float range_m;        // 0: infinite
  float direction[3];   // spot: the way it shines (unit); zero for a point light
  float cos_inner, cos_outer;  // spot cone; 1 and 0 for a point light
  std::uint32_t spot;   // 1 spot, 0 point
  std::uint32_t reserved[2];  // zero
};
static_assert(sizeof(BakedLocalLight) == 48);

// PROBE_LIGHT_LISTS: per probe, its run of PROBE_LIGHT_FACTORS (ascending light, each once).
struct ProbeLightList {
  std::uint32_t first;
  std::uint32_t count;
};
static_assert(sizeof(ProbeLightList) == 8);

// PROBE_LIGHT_FACTORS: texel t's factor is scale x (code[t] / 255)^2 in W/m^2 per W/sr of
// intensity: the mean over the texel's front-face hits y of
//   visible(y) x range_window(r) x spot_cone x max(0, n . l) / r^2.
// A light of LOCAL_LIGHTS with no element in a probe's run reaches none of its texels.
struct ProbeLightFactors {
  std::uint32_t light;  // LOCAL_LIGHTS index
  float scale;          // the largest factor of the 256, > 0
  std::uint8_t code[256];
};
static_assert(sizeof(ProbeLightFactors) == 264);

inline float light_factor(const ProbeLightFactors& f, int texel) {
  const float c = float(f.code[texel]) * (1.0f / 255.0f);
  return f.scale * c * c;
}

// The tessellator's base meshes (FORMAT.md, "Tessellation sections"): the triangles of
// displaced materials whose centroid lies in this chunk, their vertices, and each displaced
// material's displacement. Displacement moves a point along its interpolated normal by
//   weight x (height map: bias_m + scale_m x h / 65535, h bilinear at the UV, repeating;
//             sine: amplitude_m x sin(2 pi x / wavelength_m) x sin(2 pi z / wavelength_m),
//             x and z world metres)
// where weight interpolates the vertices' displacement_weight (0 locks a vertex in place).
inline constexpr std::uint32_t kTessHeightMap = 1;
inline constexpr std::uint32_t kTessSine = 2;
inline constexpr std::uint32_t kMaxHeightMapSide = 16384;

// TESS_MATERIALS: one element per displaced material used by this chunk's triangles.
struct TessMaterial {
  std::uint32_t kind;            // kTessHeightMap or kTessSine
  std::uint32_t map_width;       // height map texels; 0 for sine
  std::uint32_t map_height;
  std::uint32_t first_height;    // TESS_HEIGHTS element of texel (0, 0); rows of map_width
  float scale_m, bias_m;         // height map
  float amplitude_m, wavelength_m;  // sine
  float min_displacement_m;      // the least and most the function displaces (weight 1),
  float max_displacement_m;      // within [-1, 1] m: the SubD vertex's range
  std::uint32_t source_material; // the scene's material index (glTF materials[i])
  std::uint32_t reserved;        // zero
};
static_assert(sizeof(TessMaterial) == 48);

// The documented sine (kTessSine) of amplitude a and wavelength w, range [-a, a].
inline TessMaterial sine_tess_material(float amplitude_m, float wavelength_m, std::uint32_t source_material = 0) {
  TessMaterial m{};
  m.kind = kTessSine;
  m.amplitude_m = amplitude_m;
  m.wavelength_m = wavelength_m;
  m.min_displacement_m = -amplitude_m;
  m.max_displacement_m = amplitude_m;
  m.source_material = source_material;
  return m;
}

// TESS_VERTICES: one element per base-mesh vertex.
struct TessVertex {
  float position_m[3];        // chunk-local metres, on a 1/4096 m grid (see FORMAT.md)
  float normal[3];            // unit
  float uv[2];                // the material's TEXCOORD_0
  float displacement_weight;  // [0, 1]: the glTF COLOR_0 red channel, 1 without colours
  std::uint32_t reserved;     // zero
};
static_assert(sizeof(TessVertex) == 40);

// TESS_TRIANGLES: one element per base triangle, counter-clockwise seen from the front.
struct TessTriangle {
  std::uint32_t vertex[3];  // TESS_VERTICES indices
  std::uint16_t material;   // TESS_MATERIALS index
  std::uint16_t flags;      // kTessNeedle, kTessCap, kTessDegenerate (the sliver classes)
  float waste_factor;       // sqrt(3) Lmax^2 / (4 area), 1 equilateral (sliver_metrics.h); 0 degenerate
};
static_assert(sizeof(TessTriangle) == 20);
inline constexpr std::uint16_t kTessNeedle = 1u << 0;
inline constexpr std::uint16_t kTessCap = 1u << 1;
inline constexpr std::uint16_t kTessDegenerate = 1u << 2;
inline constexpr std::uint16_t kTessKnownFlags = 7;

// The grid base-mesh positions are snapped to: 1/4096 m, so a vertex shared by two chunks
// converts to any common frame within 4 km exactly, and both sides tessellate it alike.
inline constexpr float kTessPositionQuantumM = 1.0f / 4096.0f;

// A parsed chunk; the spans point into the buffer given to read_chunk.
struct ChunkView {
  Header header;
  ChunkInfo info{};
  std::span<const Cell> cells;
  std::span<const CellProbes> cell_probes;
  std::span<const std::uint32_t> cell_lut;  // x fastest, then y, then z
  std::span<const Probe> probes;
  std::span<const ProbeGBuffer> gbuffers;  // one per probe
  std::span<const ProbeDepth> depths;      // one per probe
  std::span<const PrunedProbe> pruned;
  std::span<const ProbeSh> sh;  // empty when the chunk has no PROBE_SH section
  std::span<const ProbeIrradiance> irradiance;        // empty unless baked
  std::span<const ProbeDominantLight> dominant_light;  // empty unless baked
  std::span<const ProbeBounceScale> bounce_scale;      // empty unless baked
  std::span<const ProbeShBand4> sh_band4;              // empty unless baked
  std::span<const ProbeSunLight> sun_light;            // empty unless baked with the sun
  std::span<const TessMaterial> tess_materials;  // all four empty unless displacement
  std::span<const TessVertex> tess_vertices;
  std::span<const TessTriangle> tess_triangles;
  std::span<const std::uint16_t> tess_heights;
  std::span<const BakedLocalLight> local_lights;      // all three empty unless baked
  std::span<const ProbeLightList> probe_light_lists;  // one per probe when present
  std::span<const ProbeLightFactors> probe_light_factors;
  std::vector<SectionView> unknown_sections;  // ids this reader does not know
};

struct ChunkReadOptions {
  bool verify_checksums = true;
};

// Parses and checks a chunk: the container, every required section's element size and
// count, and every index (cell levels and extents, LUT entries, corner probes, base-mesh
// vertices and materials, height map ranges, light factor runs and lights) so nothing
// read through the view can go out of range. Values (NaN, geometry) are checked by
// validate_chunk() in validate.h.
Status read_chunk(std::span<const std::byte> file, const ChunkReadOptions& options,
                  ChunkView& out);

// What a writer fills in.
struct ChunkData {
  ChunkInfo info{};
  std::uint32_t channel_mask = 0;
  std::vector<Cell> cells;
  std::vector<CellProbes> cell_probes;
  std::vector<std::uint32_t> cell_lut;
  std::vector<Probe> probes;
  std::vector<ProbeGBuffer> gbuffers;
  std::vector<ProbeDepth> depths;
  std::vector<PrunedProbe> pruned;
  std::vector<ProbeSh> sh;  // written as PROBE_SH when non-empty (one per probe)
  std::vector<ProbeIrradiance> irradiance;        // likewise PROBE_IRRADIANCE
  std::vector<ProbeDominantLight> dominant_light;  // likewise PROBE_DOMINANT_LIGHT
  std::vector<ProbeBounceScale> bounce_scale;      // likewise PROBE_BOUNCE_SCALE
  std::vector<ProbeShBand4> sh_band4;              // likewise PROBE_SH_BAND4
  std::vector<ProbeSunLight> sun_light;            // likewise PROBE_SUN_LIGHT
  // Written, all four, when tess_triangles is non-empty.
  std::vector<TessMaterial> tess_materials;
  std::vector<TessVertex> tess_vertices;
  std::vector<TessTriangle> tess_triangles;
  std::vector<std::uint16_t> tess_heights;
  // Written, all three, when probe_light_lists is non-empty (one per probe).
  std::vector<BakedLocalLight> local_lights;
  std::vector<ProbeLightList> probe_light_lists;
  std::vector<ProbeLightFactors> probe_light_factors;
};

// A chunk with no cells and no probes: a valid file for a region nothing was baked in.
ChunkData make_empty_chunk(const std::int32_t coord[3], std::uint32_t lattice_depth);

std::vector<std::byte> encode_chunk(const ChunkData& chunk);

// The writer's data back from a parsed chunk: encode_chunk(chunk_data_from_view(v)) gives
// the bytes v was read from, for chunks this version writes (sections it does not know are
// dropped). A bake farm's merge step reads the chunk jobs' parts this way.
ChunkData chunk_data_from_view(const ChunkView& view);

}  // namespace probeforge::formats
