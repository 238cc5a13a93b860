#include "probeforge/bake/settings.h"

#include <cmath>
#include <fstream>
#include <set>
#include <sstream>

#include "probeforge/bake/error.h"

namespace probeforge::bake {
namespace {

using json = nlohmann::json;

// Reads typed values out of one JSON object, naming "<source>: <path>" in every error and
// remembering which keys were used so the rest can be warned about.
class Reader {
 public:
  Reader(const json& object, std::string source, std::string path, std::vector<std::string>& warnings)
      : obj_(object), source_(std::move(source)), path_(std::move(path)), warnings_(warnings) {
    if (!obj_.is_object()) fail_at(path_.empty() ? "settings" : path_, "must be an object");
  }
  ~Reader() noexcept(false) {
    if (std::uncaught_exceptions()) return;
    for (const auto& [key, value] : obj_.items())
      if (!used_.count(key))
        warnings_.push_back(source_ + ": " + key_path(key) + ": unknown key, ignored");
  }

  bool has(const std::string& key) {
    used_.insert(key);
    return obj_.contains(key);
  }
  const json& raw(const std::string& key) {
    used_.insert(key);
    return obj_.at(key);
  }
  std::string key_path(const std::string& key) const { return path_.empty() ? key : path_ + "." + key; }

  [[noreturn]] void fail(const std::string& key, const std::string& what) const { fail_at(key_path(key), what); }
  [[noreturn]] void fail_at(const std::string& at, const std::string& what) const {
    throw Error(source_ + ": " + at + ": " + what);
  }

  double number(const std::string& key, double fallback, double lo, double hi, const char* range) {
    if (!has(key)) return fallback;
    const json& v = raw(key);
    if (!v.is_number()) fail(key, std::string("must be a number ") + range + ", got " + v.dump());
    const double d = v.get<double>();
    if (!std::isfinite(d) || d < lo || d > hi) fail(key, std::string("must be a number ") + range + ", got " + v.dump());
    return d;
  }
  int integer(const std::string& key, int fallback, int lo, int hi) {
    if (!has(key)) return fallback;
    const json& v = raw(key);
    if (!v.is_number_integer() || v.get<long long>() < lo || v.get<long long>() > hi)
      fail(key, "must be an integer from " + std::to_string(lo) + " to " + std::to_string(hi) + ", got " + v.dump());
    return v.get<int>();
  }
  // An integer that must also be a square (rays laid on a k x k grid); 0 passes.
  int square_integer(const std::string& key, int fallback, int lo, int hi) {
    const int v = integer(key, fallback, lo, hi);
    const int root = int(std::lround(std::sqrt(double(v))));
    if (root * root != v) fail(key, "must be a square number (0, 1, 4, 9, 16, ...), got " + std::to_string(v));
    return v;
  }
  bool boolean(const std::string& key, bool fallback) {
    if (!has(key)) return fallback;
    const json& v = raw(key);
    if (!v.is_boolean()) fail(key, "must be true or false, got " + v.dump());
    return v.get<bool>();
  }
  std::string string(const std::string& key, const std::string& fallback) {
    if (!has(key)) return fallback;
    const json& v = raw(key);
    if (!v.is_string()) fail(key, "must be a string, got " + v.dump());
    return v.get<std::string>();
  }
  template <class T, std::size_t N>
  std::array<T, N> vec(const json& v, const std::string& at, bool non_negative) const {
    if (!v.is_array() || v.size() != N) fail_at(at, "must be an array of " + std::to_string(N) + " numbers, got " + v.dump());
    std::array<T, N> out{};
    for (std::size_t i = 0; i < N; ++i) {
      if (!v[i].is_number() || !std::isfinite(v[i].get<double>()) || (non_negative && v[i].get<double>() < 0))
        fail_at(at, std::string("must be an array of ") + std::to_string(N) + (non_negative ? " non-negative" : "") +
                        " finite numbers, got " + v.dump());
      out[i] = T(v[i].get<double>());
    }
    return out;
  }
  template <class T, std::size_t N>
  std::array<T, N> vec(const std::string& key, const std::array<T, N>& fallback, bool non_negative = false) {
    if (!has(key)) return fallback;
    return vec<T, N>(raw(key), key_path(key), non_negative);
  }

  const std::string& source() const { return source_; }
  std::vector<std::string>& warnings() { return warnings_; }

 private:
  const json& obj_;
  std::string source_, path_;
  std::vector<std::string>& warnings_;
  std::set<std::string> used_;
};

OrientedBox parse_box(const json& v, const std::string& source, const std::string& at, std::vector<std::string>& w) {
  Reader r(v, source, at, w);
  OrientedBox box;
  if (r.has("min") || r.has("max")) {
    if (!r.has("min") || !r.has("max")) r.fail_at(at, "an axis-aligned box needs both \"min\" and \"max\"");
    const Vec3d lo = r.vec<double, 3>("min", Vec3d{});
    const Vec3d hi = r.vec<double, 3>("max", Vec3d{});
    for (int a = 0; a < 3; ++a) {
      if (hi[a] < lo[a]) r.fail_at(at, "max is below min on axis " + std::to_string(a));
      box.center[a] = 0.5 * (lo[a] + hi[a]);
      box.half_extents_m[a] = 0.5 * (hi[a] - lo[a]);
    }
    return box;
  }
  if (!r.has("center") || !r.has("half_extents"))
    r.fail_at(at, "needs \"min\" and \"max\", or \"center\" and \"half_extents\" (and optional \"rotation\")");
  box.center = r.vec<double, 3>("center", Vec3d{});
  box.half_extents_m = r.vec<double, 3>("half_extents", Vec3d{}, true);
  box.rotation = r.vec<double, 4>("rotation", box.rotation);
  const double len2 = box.rotation[0] * box.rotation[0] + box.rotation[1] * box.rotation[1] +
                      box.rotation[2] * box.rotation[2] + box.rotation[3] * box.rotation[3];
  if (!(len2 > 1e-12)) r.fail("rotation", "must be a non-zero quaternion [x, y, z, w]");
  for (double& q : box.rotation) q /= std::sqrt(len2);
  return box;
}

}  // namespace

const char* quality_name(Quality q) {
  switch (q) {
    case Quality::draft: return "draft";
    case Quality::standard: return "default";
    case Quality::high: return "high";
    case Quality::reference: return "reference";
  }
  return "default";
}

bool parse_quality(const std::string& name, Quality& out) {
  for (Quality q : {Quality::draft, Quality::standard, Quality::high, Quality::reference})
    if (name == quality_name(q)) {
      out = q;
      return true;
    }
  return false;
}

BakeSettings default_settings(const std::filesystem::path& scene) {
  BakeSettings s;
  s.scene = scene;
  return s;
}

BakeSettings parse_settings(const nlohmann::json& j, const std::string& source, const std::filesystem::path& base,
                            std::vector<std::string>& warnings) {
  BakeSettings s;
  Reader r(j, source, "", warnings);
  if (!r.has("scene")) r.fail_at("scene", "missing: the settings must name the scene file");
  const std::string scene = r.string("scene", "");
  if (scene.empty()) r.fail("scene", "must not be empty");
  s.scene = std::filesystem::path(scene).is_absolute() ? std::filesystem::path(scene) : base / scene;

  if (r.has("bounds")) {
    Reader b(r.raw("bounds"), source, "bounds", warnings);
    if (!b.has("min") || !b.has("max")) b.fail_at("bounds", "needs \"min\" and \"max\"");
    const Vec3d lo = b.vec<double, 3>("min", Vec3d{});
    const Vec3d hi = b.vec<double, 3>("max", Vec3d{});
    for (int a = 0; a < 3; ++a)
      if (!(hi[a] > lo[a])) b.fail_at("bounds", "max must be above min on every axis");
    s.bounds = std::array<Vec3d, 2>{lo, hi};
  }
  if (r.has("probes")) {
    Reader p(r.raw("probes"), source, "probes", warnings);
    s.probes.min_spacing_m = p.number("min_spacing", s.probes.min_spacing_m, kMinSpacingLimitM, 64.0,
                                      "from 0.25 (64 m / 2^8) to 64");
    s.probes.max_depth = p.integer("max_depth", s.probes.max_depth, -1, int(kMaxBakeDepth));  // -1: no cap
    s.probes.filler_spacing_m = p.number("filler_spacing", s.probes.filler_spacing_m, 0.0, 64.0, "from 0 (off) to 64");
    s.probes.geometry_margin_m = p.number("geometry_margin", s.probes.geometry_margin_m, 0.0, 64.0, "from 0 to 64");
    s.probes.backface_threshold = p.number("backface_threshold", s.probes.backface_threshold, 0.0, 1.0, "from 0 to 1");
    s.probes.refine_near_lights = p.boolean("refine_near_lights", s.probes.refine_near_lights);
  }
  if (r.has("kill_volumes")) {
    const json& list = r.raw("kill_volumes");
    if (!list.is_array()) r.fail("kill_volumes", "must be an array of boxes");
    for (std::size_t i = 0; i < list.size(); ++i)
      s.kill_volumes.push_back(parse_box(list[i], source, "kill_volumes[" + std::to_string(i) + "]", warnings));
  }
  if (r.has("water_materials")) {
    const json& list = r.raw("water_materials");
    if (!list.is_array()) r.fail("water_materials", "must be an array of material names");
    for (const json& name : list) {
      if (!name.is_string()) r.fail("water_materials", "must be an array of material names, got " + name.dump());
      s.water_materials.push_back(name.get<std::string>());
    }
  }
  if (r.has("quality")) {
    const std::string q = r.string("quality", "default");
    if (!parse_quality(q, s.quality))
      r.fail("quality", "must be \"draft\", \"default\", \"high\" or \"reference\", got \"" + q + "\"");
  }
  if (r.has("capture")) {
    Reader c(r.raw("capture"), source, "capture", warnings);
    s.gbuffer_rays_per_texel = c.square_integer("gbuffer_rays_per_texel", 0, 0, 1024);
    s.depth_rays_per_texel = c.square_integer("depth_rays_per_texel", 0, 0, 1024);
    s.light_shadow_rays_per_texel = c.integer("light_shadow_rays_per_texel", 0, 0, 1024);
    s.lamp_photons = c.integer("lamp_photons", -1, -1, 65536);
  }
  s.bounces = r.integer("bounces", s.bounces, 0, 16);
  // -1 (what a settings dump writes when unset): the quality preset's.
  if (r.has("bounce_gather_rays_per_texel") && r.raw("bounce_gather_rays_per_texel") != -1)
    s.bounce_gather_rays_per_texel = r.square_integer("bounce_gather_rays_per_texel", 0, 0, 64);
  s.sound = r.boolean("sound", s.sound);
  s.irradiance_map = r.boolean("irradiance_map", s.irradiance_map);
  s.dominant_light = r.boolean("dominant_light", s.dominant_light);
  s.sh_band4 = r.boolean("sh_band4", s.sh_band4);
  if (r.has("local_light_shadows")) {
    const json& v = r.raw("local_light_shadows");
    using LS = BakeSettings::LocalShadows;
    if (v.is_boolean()) s.local_light_shadows = v.get<bool>() ? LS::rays : LS::none;
    else if (v == "rays") s.local_light_shadows = LS::rays;
    else if (v == "depth") s.local_light_shadows = LS::depth;
    else if (v == "none") s.local_light_shadows = LS::none;
    else r.fail("local_light_shadows", "must be \"rays\", \"depth\", \"none\", true (rays) or false (none), got " + v.dump());
  }
  s.max_memory_gib = r.number("max_memory_gib", s.max_memory_gib, 0.0, 1e6, "from 0 (this machine's memory) to 1e6");
  if (r.has("slivers")) {
    Reader v(r.raw("slivers"), source, "slivers", warnings);
    s.slivers_fix = v.boolean("fix", s.slivers_fix);
    SliverFixSettings& f = s.slivers;
    f.thresholds.needle_edge_ratio = v.number("needle_edge_ratio", f.thresholds.needle_edge_ratio, 1.0, 1e12, "from 1 to 1e12");
    f.thresholds.cap_angle_deg = v.number("cap_angle", f.thresholds.cap_angle_deg, 90.0, 180.0, "from 90 to 180 degrees");
    f.crease_angle_deg = v.number("crease_angle", f.crease_angle_deg, 0.0, 180.0, "from 0 to 180 degrees");
    f.tolerance_max_m = v.number("tolerance", f.tolerance_max_m, 0.0, 1e3, "from 0 to 1000 m");
  }
  if (r.has("area_lights")) {
    const json& list = r.raw("area_lights");
    if (!list.is_array()) r.fail("area_lights", "must be an array of rectangles");
    for (std::size_t i = 0; i < list.size(); ++i) {
      Reader a(list[i], source, "area_lights[" + std::to_string(i) + "]", warnings);
      AreaLightSettings out;
      if (!a.has("center") || !a.has("size") || !a.has("radiance"))
        a.fail_at("area_lights[" + std::to_string(i) + "]", "needs \"center\", \"size\" and \"radiance\" (and optional \"rotation\")");
      out.center = a.vec<double, 3>("center", out.center);
      out.size_m = a.vec<double, 2>("size", out.size_m, true);
      if (!(out.size_m[0] > 0 && out.size_m[1] > 0)) a.fail("size", "must be two positive numbers");
      out.radiance = a.vec<float, 3>("radiance", out.radiance, true);
      out.rotation = a.vec<double, 4>("rotation", out.rotation);
      const double len2 = out.rotation[0] * out.rotation[0] + out.rotation[1] * out.rotation[1] +
                          out.rotation[2] * out.rotation[2] + out.rotation[3] * out.rotation[3];
      if (!(len2 > 1e-12)) a.fail("rotation", "must be a non-zero quaternion [x, y, z, w]");
      for (double& q : out.rotation) q /= std::sqrt(len2);
      s.area_lights.push_back(out);
    }
  }
  if (r.has("sun")) {
    Reader sun(r.raw("sun"), source, "sun", warnings);
    SunSettings out;
    out.direction = sun.vec<double, 3>("direction", out.direction);
    const double len = std::sqrt(out.direction[0] * out.direction[0] + out.direction[1] * out.direction[1] +
                                 out.direction[2] * out.direction[2]);
    if (!(len > 1e-9)) sun.fail("direction", "must not be the zero vector");
    for (double& d : out.direction) d /= len;
    out.color = sun.vec<float, 3>("color", out.color, true);
    out.illuminance = sun.number("illuminance", out.illuminance, 0.0, 1e9, "from 0 to 1e9");
    s.sun = out;
  }
  if (r.has("sky")) {
    Reader sky(r.raw("sky"), source, "sky", warnings);
    if (sky.has("color")) {
      s.sky.kind = SkySettings::Kind::constant;
      s.sky.color = sky.vec<float, 3>("color", s.sky.color, true);
    } else if (sky.has("zenith") || sky.has("horizon")) {
      if (!sky.has("zenith") || !sky.has("horizon")) sky.fail_at("sky", "a gradient needs \"zenith\" and \"horizon\"");
      s.sky.kind = SkySettings::Kind::gradient;
      s.sky.zenith = sky.vec<float, 3>("zenith", s.sky.zenith, true);
      s.sky.horizon = sky.vec<float, 3>("horizon", s.sky.horizon, true);
    } else if (sky.has("exr")) {
      s.sky.kind = SkySettings::Kind::exr;
      const std::string exr = sky.string("exr", "");
      s.sky.exr = std::filesystem::path(exr).is_absolute() ? std::filesystem::path(exr) : base / exr;
    } else {
      sky.fail_at("sky", "needs \"color\", \"zenith\" and \"horizon\", or \"exr\"");
    }
  }
  return s;
}

BakeSettings load_settings_file(const std::filesystem::path& path, std::vector<std::string>& warnings) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(path.string() + ": cannot open settings file");
  std::stringstream text;
  text << in.rdbuf();
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(text.str());
  } catch (const nlohmann::json::exception& e) {
    throw Error(path.string() + ": not valid JSON: " + e.what());
  }
  return parse_settings(j, path.string(), path.parent_path(), warnings);
}

nlohmann::json settings_to_json(const BakeSettings& s) {
  nlohmann::json j;
  j["scene"] = s.scene.string();
  if (s.bounds) j["bounds"] = {{"min", (*s.bounds)[0]}, {"max", (*s.bounds)[1]}};
  j["probes"] = {{"min_spacing", s.probes.min_spacing_m},
                 {"max_depth", s.probes.max_depth},
                 {"filler_spacing", s.probes.filler_spacing_m},
                 {"geometry_margin", s.probes.geometry_margin_m},
                 {"backface_threshold", s.probes.backface_threshold},
                 {"refine_near_lights", s.probes.refine_near_lights}};
  j["kill_volumes"] = nlohmann::json::array();
  for (const OrientedBox& b : s.kill_volumes)
    j["kill_volumes"].push_back({{"center", b.center}, {"half_extents", b.half_extents_m}, {"rotation", b.rotation}});
  j["water_materials"] = s.water_materials;
  j["quality"] = quality_name(s.quality);
  j["capture"] = {{"gbuffer_rays_per_texel", s.gbuffer_rays_per_texel},
                  {"depth_rays_per_texel", s.depth_rays_per_texel},
                  {"light_shadow_rays_per_texel", s.light_shadow_rays_per_texel},
                  {"lamp_photons", s.lamp_photons}};
  j["bounces"] = s.bounces;
  j["bounce_gather_rays_per_texel"] = s.bounce_gather_rays_per_texel;
  j["sound"] = s.sound;
  j["irradiance_map"] = s.irradiance_map;
  j["dominant_light"] = s.dominant_light;
  j["sh_band4"] = s.sh_band4;
  j["local_light_shadows"] = s.local_light_shadows == BakeSettings::LocalShadows::rays    ? "rays"
                             : s.local_light_shadows == BakeSettings::LocalShadows::depth ? "depth"
                                                                                          : "none";
  j["max_memory_gib"] = s.max_memory_gib;
  j["slivers"] = {{"fix", s.slivers_fix},
                  {"needle_edge_ratio", s.slivers.thresholds.needle_edge_ratio},
                  {"cap_angle", s.slivers.thresholds.cap_angle_deg},
                  {"crease_angle", s.slivers.crease_angle_deg},
                  {"tolerance", s.slivers.tolerance_max_m}};
  j["area_lights"] = nlohmann::json::array();
  for (const AreaLightSettings& a : s.area_lights)
    j["area_lights"].push_back({{"center", a.center}, {"size", a.size_m}, {"rotation", a.rotation}, {"radiance", a.radiance}});
  if (s.sun) j["sun"] = {{"direction", s.sun->direction}, {"color", s.sun->color}, {"illuminance", s.sun->illuminance}};
  switch (s.sky.kind) {
    case SkySettings::Kind::none: break;
    case SkySettings::Kind::constant: j["sky"] = {{"color", s.sky.color}}; break;
    case SkySettings::Kind::gradient: j["sky"] = {{"zenith", s.sky.zenith}, {"horizon", s.sky.horizon}}; break;
    case SkySettings::Kind::exr: j["sky"] = {{"exr", s.sky.exr.string()}}; break;
  }
  return j;
}

std::uint32_t lattice_depth(const ProbeSettings& probes) {
  std::uint32_t depth = 0;
  // 64 / 2^(k+1) >= spacing, compared exactly: both sides are dyadic or the user's double.
  while (depth < kMaxBakeDepth && 64.0 / double(1u << (depth + 1)) >= probes.min_spacing_m) ++depth;
  if (probes.max_depth >= 0) depth = std::min(depth, std::uint32_t(probes.max_depth));
  return depth;
}

}  // namespace probeforge::bake
