#include "probeforge/bake/accuracy_benchmark.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include "probeforge/bake/bake.h"
#include "probeforge/bake/bake_plan.h"
#include "probeforge/bake/error.h"
#include "probeforge/bake/gltf_builder.h"
#include "probeforge/bake/mesh_import.h"
#include "probeforge/bake/probe_capture.h"
#include "probeforge/bake/probe_lighting.h"
#include "probeforge/bake/reference_irradiance.h"
#include "probeforge/runtime/irradiance_sampler.h"
#include "probeforge/runtime/probe_world.h"
#include "../../src/parallel_for.h"

namespace probeforge::bake {
namespace {

double luminance(const runtime::Rgb& c) { return 0.2126 * c[0] + 0.7152 * c[1] + 0.0722 * c[2]; }

struct Point {
  Vec3d x;
  Vec3f n;
};

// In free space: 64 rays from x hit no back face and nothing closer than 0.25 m.
bool in_free_space(const RayScene& rays, const Vec3d& x) {
  for (int r = 0; r < 64; ++r) {
    const double z = 1 - 2 * (r + 0.5) / 64, phi = r * 2.399963229728653;  // Fibonacci sphere
    const double s = std::sqrt(1 - z * z);
    const Vec3f d{float(s * std::cos(phi)), float(z), float(s * std::sin(phi))};
    const RayScene::Hit h = rays.intersect(x, d);
    if (!h.hit) continue;
    const Vec3f nn = rays.normal(h.triangle);
    if (!(h.t > 0.25f) || (nn[0] * d[0] + nn[1] * d[1] + nn[2] * d[2] > 0 && !rays.double_sided(h.triangle)))
      return false;
  }
  return true;
}

// Up to count of xs, evenly over them in their order: the middle of each of count equal runs.
std::vector<Vec3d> evenly_spread(const std::vector<Vec3d>& xs, std::size_t count) {
  count = std::min(count, xs.size());
  std::vector<Vec3d> out;
  for (std::size_t p = 0; p < count; ++p) out.push_back(xs[(2 * p + 1) * xs.size() / (2 * count)]);
  return out;
}

// Each position read with normals +Y and +X.
std::vector<Point> with_both_normals(const std::vector<Vec3d>& xs) {
  std::vector<Point> out;
  for (const Vec3d& x : xs) {
    out.push_back({x, {0, 1, 0}});
    out.push_back({x, {1, 0, 0}});
  }
  return out;
}

// Up to max_points of the free-space points of a 9 x 5 x 9 grid over the scene bounds, spread
// evenly over all of them in grid order (each of the first n would cover the first slabs
// only: on oa_bases3 the first 40 of 234 lie in two of its nine z-layers, one end of the
// level).
std::vector<Point> free_space_points(const RayScene& rays, const Scene& scene, int max_points) {
  std::vector<Vec3d> free;
  const int nx = 9, ny = 5, nz = 9;
  for (int k = 0; k < nz; ++k)
    for (int j = 0; j < ny; ++j)
      for (int i = 0; i < nx; ++i) {
        Vec3d x;
        const int idx[3] = {i, j, k}, n[3] = {nx, ny, nz};
        for (int a = 0; a < 3; ++a)
          x[a] = scene.bounds_min[a] + (scene.bounds_max[a] - scene.bounds_min[a]) * (idx[a] + 0.5) / n[a] + 0.0137 * (a + 1);
        if (in_free_space(rays, x)) free.push_back(x);
      }
  return with_both_normals(evenly_spread(free, std::size_t(std::max(0, max_points))));
}

// Up to max_points probes of a baked world that are in free space, spread over the probes in
// chunk and index order (4 x max_points candidates evenly over all of them, then max_points of
// the free ones evenly over those), with normals +Y and +X. Sampled there, the bake's error
// is the probes' own: no interpolation between them.
std::vector<Point> free_space_probe_points(const RayScene& rays, const runtime::WorldSnapshot& world, int max_points) {
  std::vector<Vec3d> probes;
  std::set<std::array<std::int32_t, 3>> seen;  // a probe on a chunk border is in both chunks
  for (const auto& [key, chunk] : world.chunks)
    for (std::uint32_t i = 0; i < chunk->view.probes.size(); ++i) {
      const std::int32_t* l = chunk->view.probes[i].lattice;
      if (seen.insert({l[0], l[1], l[2]}).second) probes.push_back(runtime::probe_position(*chunk, i));
    }
  const std::size_t want = std::size_t(std::max(0, max_points));
  std::vector<Vec3d> free;
  for (const Vec3d& x : evenly_spread(probes, 4 * want))
    if (in_free_space(rays, x)) free.push_back(x);
  return with_both_normals(evenly_spread(free, want));
}

std::vector<runtime::Rgb> path_traced(const RayScene& rays, const runtime::LightSet& lights,
                                      const std::vector<Point>& points, int bounces, int paths,
                                      std::uint64_t first_seed = 1000) {
  std::vector<runtime::Rgb> ref(points.size());
  detail::parallel_for_each_index(points.size(), [&](std::size_t i) {
    ReferenceOptions ro;
    ro.paths = paths;
    ro.bounces = bounces;
    ro.seed = first_seed + i;
    ref[i] = reference_irradiance(rays, lights, points[i].x, points[i].n, ro);
  });
  return ref;
}


}  // namespace

nlohmann::json benchmark_bake_accuracy(const BakeSettings& base, const std::string& scene_name,
                                       const AccuracyOptions& options) {
  Scene scene = import_scene_file(base.scene);
  (void)plan_bake(scene, base);
  const runtime::LightSet lights = collect_lights(scene, base);
  const RayScene rays(scene);
  const std::vector<Point> points = free_space_points(rays, scene, options.max_points);
  if (points.empty()) throw Error(base.scene.string() + ": no free-space points to measure at");

  std::map<int, std::vector<runtime::Rgb>> reference;  // by bounces
  // How far the reference is from itself: the same points with other seeds, as relative
  // differences of luminance over the points the errors are measured at. Errors near it are
  // the reference's noise, not the bake's.
  std::map<int, std::pair<double, double>> reference_noise;  // by bounces: median, p95
  auto reference_for = [&](int bounces) -> const std::vector<runtime::Rgb>& {
    auto& ref = reference[bounces];
    if (ref.empty()) {
      if (options.progress) options.progress("reference, bounces " + std::to_string(bounces));
      ref = path_traced(rays, lights, points, bounces, options.reference_paths);
      const std::vector<runtime::Rgb> again = path_traced(rays, lights, points, bounces, options.reference_paths, 500000);
      double brightest = 0;
      for (const runtime::Rgb& r : ref) brightest = std::max(brightest, luminance(r));
      std::vector<double> differences;
      for (std::size_t i = 0; i < ref.size(); ++i) {
        const double a = luminance(ref[i]);
        if (a >= 0.01 * brightest && a > 0) differences.push_back(std::fabs(luminance(again[i]) - a) / a);
      }
      reference_noise[bounces] = {percentile(differences, 0.5), percentile(differences, 0.95)};
    }
    return ref;
  };

  // The same at probe positions, once the first bake has placed them.
  std::vector<Point> probe_points;
  std::map<int, std::vector<runtime::Rgb>> probe_reference;  // by bounces
  auto probe_reference_for = [&](int bounces) -> const std::vector<runtime::Rgb>& {
    auto& ref = probe_reference[bounces];
    if (ref.empty() && !probe_points.empty()) {
      if (options.progress) options.progress("reference at probes, bounces " + std::to_string(bounces));
      ref = path_traced(rays, lights, probe_points, bounces, options.reference_paths, 1000000);
    }
    return ref;
  };

  struct Variant {
    std::string knob, value;
    BakeSettings settings;
  };
  std::vector<Variant> variants;
  // Every knob but the presets is measured at the default preset, rays per texel its own.
  const auto at_default = [&base] {
    BakeSettings s = base;
    s.quality = Quality::standard;
    s.gbuffer_rays_per_texel = s.depth_rays_per_texel = 0;
    s.bounce_gather_rays_per_texel = -1;
    return s;
  };
  for (Quality q : {Quality::draft, Quality::standard, Quality::high, Quality::reference}) {
    if (options.default_only && q != Quality::standard) continue;
    BakeSettings s = at_default();
    s.quality = q;
    variants.push_back({"quality", quality_name(q), s});
  }
  if (!options.default_only) {
    for (int rays_per_texel : {1, 4, 16, 64, 256}) {
      BakeSettings s = at_default();
      s.gbuffer_rays_per_texel = rays_per_texel;
      variants.push_back({"gbuffer_rays_per_texel", std::to_string(rays_per_texel), s});
    }
    for (int b : {0, 1, 2, 3}) {
      BakeSettings s = at_default();
      s.bounces = b;
      variants.push_back({"bounces", std::to_string(b), s});
    }
    // Irradiance read from the per-probe irradiance map (convolved from the texels, no L2
    // truncation) instead of the SH: what the truncation costs.
    if (!base.irradiance_map) {
      BakeSettings s = at_default();
      s.irradiance_map = true;
      variants.push_back({"irradiance_map", "on", s});
    }
    // Band 4 of the luminance on top of the SH (settings sh_band4): what the map buys, in 36
    // bytes a probe?
    if (!base.sh_band4) {
      BakeSettings s = at_default();
      s.sh_band4 = true;
      variants.push_back({"sh_band4", "on", s});
    }
    // Bounce factors measured from rays at each texel's own hits (bounce_gather.h), none or
    // more than the default's 4.
    for (int gather : {0, 9}) {
      BakeSettings s = at_default();
      s.bounce_gather_rays_per_texel = gather;
      variants.push_back({"bounce_gather_rays_per_texel", std::to_string(gather), s});
    }
    // Point and spot lights: the probe-depth shadows against the bake's shadow rays, by rays
    // per texel (only in a scene that has such lights).
    for (int shadow_rays : {0, 1, 4, 16}) {
      if (lights.locals.empty()) break;
      BakeSettings s = at_default();
      s.local_light_shadows = shadow_rays == 0 ? BakeSettings::LocalShadows::depth : BakeSettings::LocalShadows::rays;
      s.light_shadow_rays_per_texel = shadow_rays;
      variants.push_back({"light_shadow_rays_per_texel", shadow_rays == 0 ? "depth" : std::to_string(shadow_rays), s});
    }
  }

  nlohmann::json rows = nlohmann::json::array();
  for (std::size_t v = 0; v < variants.size(); ++v) {
    const Variant& var = variants[v];
    const std::vector<runtime::Rgb>& ref = reference_for(var.settings.bounces);
    if (options.progress) options.progress(var.knob + " = " + var.value);
    const std::filesystem::path out = options.work_dir / ("variant_" + std::to_string(v));
    const auto start = std::chrono::steady_clock::now();
    run_bake(var.settings, BakeOptions{out, {}, {}});
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    runtime::ProbeWorld world;
    if (formats::Status s = world.open(out); !s) throw Error(s.message);
    world.stream_around({0, 0, 0}, 1e12);
    const auto snap = world.snapshot();
    double brightest = 0;
    for (const runtime::Rgb& r : ref) brightest = std::max(brightest, luminance(r));
    runtime::ProbeWeightSettings sampling;
    sampling.irradiance_map = var.settings.irradiance_map;  // read the maps where the bake made them
    nlohmann::json per_point = nlohmann::json::array();
    double worst = -1;
    Vec3d worst_point{0, 0, 0};
    // Relative errors at the points whose reference is at least 1% of the brightest
    // free-space point's (one absolute threshold for both sets of points).
    auto errors_at = [&](const std::vector<Point>& at, const std::vector<runtime::Rgb>& at_ref, bool record) {
      std::vector<double> errors;
      for (std::size_t i = 0; i < at.size(); ++i) {
        const double lr = luminance(at_ref[i]);
        if (!(lr >= 0.01 * brightest) || !(lr > 0)) continue;
        const runtime::IrradianceSample s = runtime::sample_irradiance(*snap, at[i].x, at[i].n, sampling);
        if (s.status == runtime::SampleStatus::outside) continue;
        const double e = std::fabs(luminance(s.rgb) - lr) / lr;
        errors.push_back(e);
        if (!record) continue;
        per_point.push_back({{"position_m", at[i].x},
                             {"normal", at[i].n},
                             {"reference_luminance", lr},
                             {"baked_luminance", luminance(s.rgb)},
                             {"relative_error", e}});
        if (e > worst) worst = e, worst_point = at[i].x;
      }
      return errors;
    };
    const std::vector<double> errors = errors_at(points, ref, true);
    // The probes are picked from the first bake (every variant places them alike; relocation
    // aside) and keep their reference across variants.
    if (probe_points.empty()) probe_points = free_space_probe_points(rays, *snap, options.max_probe_points);
    const std::vector<double> probe_errors = errors_at(probe_points, probe_reference_for(var.settings.bounces), false);
    std::error_code ec;
    std::filesystem::remove_all(out, ec);
    rows.push_back({{"suite", "bake"},
                    {"scene", scene_name},
                    {"knob", var.knob},
                    {"value", var.value},
                    {"bounces", var.settings.bounces},
                    {"bake_wall_seconds", seconds},
                    {"points", errors.size()},
                    {"points_total", points.size()},
                    {"reference_paths", options.reference_paths},
                    {"reference_seed_difference_median", reference_noise[var.settings.bounces].first},
                    {"reference_seed_difference_p95", reference_noise[var.settings.bounces].second},
                    {"median_relative_error", percentile(errors, 0.5)},
                    {"p95_relative_error", percentile(errors, 0.95)},
                    {"worst_relative_error", std::max(0.0, worst)},
                    {"worst_point_m", worst_point},
                    {"probe_points", probe_errors.size()},
                    {"probe_median_relative_error", percentile(probe_errors, 0.5)},
                    {"probe_p95_relative_error", percentile(probe_errors, 0.95)},
                    {"per_point", per_point}});
  }
  return rows;
}

double percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const double pos = q * double(v.size() - 1);
  const std::size_t lo = std::size_t(std::floor(pos)), hi = std::min(v.size() - 1, lo + 1);
  return v[lo] + (v[hi] - v[lo]) * (pos - double(lo));
}

std::vector<ReferencePoint> reference_points(const BakeSettings& settings, int paths, int max_points) {
  Scene scene = import_scene_file(settings.scene);
  (void)plan_bake(scene, settings);
  const runtime::LightSet lights = collect_lights(scene, settings);
  const RayScene rays(scene);
  const std::vector<Point> points = free_space_points(rays, scene, max_points);
  const std::vector<runtime::Rgb> ref = path_traced(rays, lights, points, settings.bounces, paths);
  std::vector<ReferencePoint> out;
  for (std::size_t i = 0; i < points.size(); ++i) out.push_back({points[i].x, points[i].n, ref[i]});
  return out;
}

void write_indoor_benchmark_scene(const std::filesystem::path& glb, const std::filesystem::path& settings_json) {
  GltfDocument doc = make_gltf_document();
  std::vector<Vec3f> p;
  std::vector<std::uint32_t> idx;
  append_box(p, idx, {0, -0.3f, 0}, {12, 0, 8});      // floor
  append_box(p, idx, {-0.3f, 0, 0}, {0, 4, 8});       // walls
  append_box(p, idx, {12, 0, 0}, {12.3f, 4, 8});
  append_box(p, idx, {0, 0, -0.3f}, {12, 4, 0});
  append_box(p, idx, {0, 0, 8}, {12, 4, 8.3f});
  append_box(p, idx, {0, 4, 0}, {4, 4.3f, 8});        // ceiling, with a 4 x 4 m skylight
  append_box(p, idx, {8, 4, 0}, {12, 4.3f, 8});
  append_box(p, idx, {4, 4, 0}, {8, 4.3f, 2});
  append_box(p, idx, {4, 4, 6}, {8, 4.3f, 8});
  append_box(p, idx, {2, 0, 2}, {3, 1, 3});           // boxes
  append_box(p, idx, {9, 0, 5}, {10.5f, 2, 6});
  append_box(p, idx, {5, 0, 6}, {6, 0.5f, 7});
  add_node(doc, "room", add_triangle_mesh(doc, "room", p, idx, add_material(doc, "plaster", {0.7f, 0.65f, 0.6f, 1})));
  add_light(doc, "lamp", "point", {1, 0.9f, 0.7f}, 15, {10, 3, 2});
  write_glb(doc, glb);
  const nlohmann::json s = {{"scene", glb.filename().string()},
                            {"sky", {{"zenith", {0.3, 0.5, 1.0}}, {"horizon", {1.0, 0.9, 0.8}}}},
                            {"sun", {{"direction", {0.3, 1.0, 0.4}}, {"illuminance", 5.0}}},
                            {"bounces", 2}};
  std::ofstream(settings_json) << s.dump(2) << "\n";
}

std::string accuracy_csv(const nlohmann::json& rows) {
  std::ostringstream out;
  out << "scene,knob,value,bounces,bake_wall_seconds,points,points_total,median_relative_error,p95_relative_error,"
         "worst_relative_error,reference_seed_difference_median,reference_seed_difference_p95,probe_points,"
         "probe_median_relative_error,probe_p95_relative_error\n";
  for (const auto& r : rows)
    out << '"' << r["scene"].get<std::string>() << "\"," << r["knob"].get<std::string>() << ','
        << r["value"].get<std::string>() << ',' << r["bounces"] << ',' << r["bake_wall_seconds"] << ',' << r["points"]
        << ',' << r["points_total"] << ',' << r["median_relative_error"] << ',' << r["p95_relative_error"] << ','
        << r["worst_relative_error"] << ',' << r["reference_seed_difference_median"] << ','
        << r["reference_seed_difference_p95"] << ',' << r["probe_points"] << ',' << r["probe_median_relative_error"]
        << ',' << r["probe_p95_relative_error"] << '\n';
  return out.str();
}

std::string accuracy_svg(const nlohmann::json& rows) {
  // Median error (log) against bake seconds (log), a polyline per scene and knob.
  const double w = 720, h = 440, left = 70, right = 190, top = 30, bottom = 50;
  double t0 = 1e9, t1 = 0, e0 = 1e9, e1 = 0;
  for (const auto& r : rows) {
    t0 = std::min(t0, r["bake_wall_seconds"].get<double>());
    t1 = std::max(t1, r["bake_wall_seconds"].get<double>());
    e0 = std::min(e0, std::max(1e-4, r["median_relative_error"].get<double>()));
    e1 = std::max(e1, std::max(1e-4, r["median_relative_error"].get<double>()));
  }
  const double lt0 = std::log10(t0 * 0.8), lt1 = std::log10(t1 * 1.25), le0 = std::log10(e0 * 0.8), le1 = std::log10(e1 * 1.25);
  auto px = [&](double t) { return left + (std::log10(t) - lt0) / std::max(1e-9, lt1 - lt0) * (w - left - right); };
  auto py = [&](double e) { return h - bottom - (std::log10(std::max(1e-4, e)) - le0) / std::max(1e-9, le1 - le0) * (h - top - bottom); };
  std::ostringstream s;
  s << "<svg xmlns='http://www.w3.org/2000/svg' width='" << w << "' height='" << h << "' font-family='sans-serif' font-size='11'>\n"
    << "<rect width='100%' height='100%' fill='white'/>\n"
    << "<text x='" << left << "' y='18' font-size='13'>median relative irradiance error vs bake time (log-log)</text>\n"
    << "<line x1='" << left << "' y1='" << h - bottom << "' x2='" << w - right << "' y2='" << h - bottom << "' stroke='black'/>\n"
    << "<line x1='" << left << "' y1='" << top << "' x2='" << left << "' y2='" << h - bottom << "' stroke='black'/>\n"
    << "<text x='" << (w - right + left) / 2 - 40 << "' y='" << h - 12 << "'>bake wall seconds</text>\n";
  for (double t = std::pow(10.0, std::floor(lt0)); t <= std::pow(10.0, lt1); t *= 10)
    if (std::log10(t) >= lt0)
      s << "<text x='" << px(t) - 10 << "' y='" << h - bottom + 15 << "'>" << t << "</text>\n";
  for (double e = std::pow(10.0, std::floor(le0)); e <= std::pow(10.0, le1); e *= 10)
    if (std::log10(e) >= le0)
      s << "<text x='5' y='" << py(e) + 4 << "'>" << e * 100 << "%</text>\n";
  static const char* colours[] = {"#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b"};
  std::map<std::string, std::vector<const nlohmann::json*>> lines;
  for (const auto& r : rows) lines[r["scene"].get<std::string>() + ": " + r["knob"].get<std::string>()].push_back(&r);
  int c = 0;
  for (const auto& [name, pts] : lines) {
    const char* col = colours[c % 6];
    s << "<polyline fill='none' stroke='" << col << "' stroke-width='1.5' points='";
    for (const auto* r : pts) s << px((*r)["bake_wall_seconds"].get<double>()) << ',' << py((*r)["median_relative_error"].get<double>()) << ' ';
    s << "'/>\n";
    for (const auto* r : pts)
      s << "<circle cx='" << px((*r)["bake_wall_seconds"].get<double>()) << "' cy='" << py((*r)["median_relative_error"].get<double>())
        << "' r='3' fill='" << col << "'/><text x='" << px((*r)["bake_wall_seconds"].get<double>()) + 4 << "' y='"
        << py((*r)["median_relative_error"].get<double>()) - 4 << "' font-size='9'>" << (*r)["value"].get<std::string>() << "</text>\n";
    s << "<text x='" << w - right + 10 << "' y='" << top + 16 * (c + 1) << "' fill='" << col << "'>" << name << "</text>\n";
    ++c;
  }
  s << "</svg>\n";
  return s.str();
}

}  // namespace probeforge::bake
