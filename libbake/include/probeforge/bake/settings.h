// Bake settings: a plain struct whose default state is the documented default, filled from a
// settings JSON file (or left at defaults for a bare glTF). The keys and their meaning are
// documented in libbake/SETTINGS.md; the parser names the file and the key in every error
// ("level.json: probes.min_spacing: must be a number > 0, got -1") and warns about keys it
// does not know.
#pragma once

#include <array>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "probeforge/bake/sliver_fix.h"

#include "probeforge/bake/scene.h"

namespace probeforge::bake {

enum class Quality { draft, standard, high, reference };
const char* quality_name(Quality q);  // "draft", "default", "high", "reference"
bool parse_quality(const std::string& name, Quality& out);  // false for any other name

struct ProbeSettings {
  double min_spacing_m = 1.0;       // finest cell edge is the largest 64 m / 2^k >= this
  int max_depth = -1;               // octree depth cap; -1: as deep as min_spacing allows
  double filler_spacing_m = 0.0;    // 0: off; else split cells coarser than this
  double geometry_margin_m = 1.0;   // split cells this close to geometry too (octree.h)
  double backface_threshold = 0.25; // fraction of back-face hits that marks a probe inside
  bool refine_near_lights = true;
};

// An oriented box: centre, half extents along its own axes, rotation quaternion (x, y, z, w).
struct OrientedBox {
  Vec3d center{0, 0, 0};
  Vec3d half_extents_m{0, 0, 0};
  std::array<double, 4> rotation{0, 0, 0, 1};
};

struct SunSettings {
  Vec3d direction{0, 1, 0};  // from the scene toward the sun
  Vec3f color{1, 1, 1};
  double illuminance = 1.0;  // irradiance on a surface facing the sun
};

// A GI-only area light: a rectangle of size[0] x size[1] m in its local XY plane, centred
// on `center`, turned by `rotation`, emitting `radiance` from the side its local -Z faces
// (glTF's light axis). Its light reaches the probes, never a G-buffer texel directly.
struct AreaLightSettings {
  Vec3d center{0, 0, 0};
  std::array<double, 2> size_m{1, 1};
  std::array<double, 4> rotation{0, 0, 0, 1};
  Vec3f radiance{0, 0, 0};
};

struct SkySettings {
  enum class Kind { none, constant, gradient, exr };
  Kind kind = Kind::none;
  Vec3f color{0, 0, 0};    // constant radiance
  Vec3f zenith{0, 0, 0};   // gradient
  Vec3f horizon{0, 0, 0};
  std::filesystem::path exr;  // equirectangular environment map
};

struct BakeSettings {
  std::filesystem::path scene;
  std::optional<std::array<Vec3d, 2>> bounds;  // world-space min, max; default: scene bounds
  ProbeSettings probes;
  std::vector<OrientedBox> kill_volumes;
  std::vector<std::string> water_materials;  // material names baked as water
  Quality quality = Quality::standard;
  // Explicit rays per texel (square numbers, 1 .. 1024); 0: the quality preset's.
  int gbuffer_rays_per_texel = 0;
  int depth_rays_per_texel = 0;
  int bounces = 2;
  // Per G-buffer texel, a factor on the bounce light of its mean hit, measured with k x k
  // rays' own hits (square, 1 .. 64; bounce_gather.h) and stored as PROBE_BOUNCE_SCALE, which
  // the runtime relighter applies too; 0: none; -1: the quality preset's.
  int bounce_gather_rays_per_texel = -1;
  std::optional<SunSettings> sun;
  SkySettings sky;
  bool sound = false;  // bake the data for sound occlusion queries
  bool irradiance_map = false;  // store PROBE_IRRADIANCE
  bool dominant_light = false;  // store PROBE_DOMINANT_LIGHT
  bool sh_band4 = false;        // store PROBE_SH_BAND4 (36 bytes a probe; samplers read it on request)
  // How point, spot and box lights are shadowed at G-buffer hits: rays (bake-time shadow
  // rays for point and spot lights, stored per texel; box lights and moved lights by the
  // probe's depths), depth (the probe's depths only), none (unshadowed, as the talk did).
  enum class LocalShadows : std::uint8_t { none, depth, rays };
  LocalShadows local_light_shadows = LocalShadows::rays;
  int light_shadow_rays_per_texel = 0;  // 1 .. 1024; 0: the quality preset's
  int lamp_photons = -1;                // per point or spot light, 0 .. 65536; -1: the quality preset's
  std::vector<AreaLightSettings> area_lights;
  double max_memory_gib = 0;  // a bake estimated to need more fails before capture; 0: physical memory
  bool slivers_fix = false;   // fix slivers (sliver_fix.h) before chunking
  SliverFixSettings slivers;  // thresholds for the analysis the report always has, and the fix's
};

// Smallest finest-cell edge a bake accepts: 64 m / 2^8, the deepest cell LUT format v1
// stores (256^3 entries); and the bound on chunk counts.
inline constexpr double kMinSpacingLimitM = 0.25;
inline constexpr std::uint32_t kMaxBakeDepth = 8;
inline constexpr std::uint64_t kMaxChunks = 1u << 20;

// Defaults for a bare scene file.
BakeSettings default_settings(const std::filesystem::path& scene);

// Parses a settings file; `scene` and `sky.exr` paths are relative to the file's folder.
BakeSettings load_settings_file(const std::filesystem::path& path, std::vector<std::string>& warnings);

// Parses settings JSON; `source` names it in messages, `base` resolves relative paths.
BakeSettings parse_settings(const nlohmann::json& json, const std::string& source,
                            const std::filesystem::path& base, std::vector<std::string>& warnings);

// The effective settings, for the report (every key, defaults included).
nlohmann::json settings_to_json(const BakeSettings& settings);

// Octree depth of the finest cell: the largest k <= 8 with 64 m / 2^k >= min_spacing_m,
// capped by max_depth when that is set.
std::uint32_t lattice_depth(const ProbeSettings& probes);

}  // namespace probeforge::bake
