#include "probeforge/bake/bake_pictures.h"

#include <ImfChannelList.h>
#include <ImfFrameBuffer.h>
#include <ImfHeader.h>
#include <ImfOutputFile.h>
#include <png.h>

#include <algorithm>
#include <array>
#include <cmath>

#include "probeforge/bake/error.h"
#include "probeforge/formats/file_io.h"
#include "probeforge/formats/half.h"
#include "probeforge/formats/octahedral.h"

namespace probeforge::bake {
namespace {

namespace fmt = probeforge::formats;

// OpenEXR writes to a path: write beside the target, then rename over it.
void write_exr(const std::filesystem::path& path, int width, int height,
               const std::vector<std::pair<std::string, const std::vector<float>*>>& channels) {
  const std::filesystem::path temp = formats::temporary_path_for(path);
  try {
    Imf::Header header(width, height);
    for (const auto& c : channels) header.channels().insert(c.first, Imf::Channel(Imf::FLOAT));
    Imf::FrameBuffer fb;
    for (const auto& c : channels)
      fb.insert(c.first, Imf::Slice(Imf::FLOAT, reinterpret_cast<char*>(const_cast<float*>(c.second->data())),
                                    sizeof(float), sizeof(float) * std::size_t(width)));
    Imf::OutputFile file(temp.c_str(), header);
    file.setFrameBuffer(fb);
    file.writePixels(height);
  } catch (const std::exception& e) {
    std::error_code ec;
    std::filesystem::remove(temp, ec);
    throw Error(path.string() + ": cannot write OpenEXR: " + e.what());
  }
  std::error_code ec;
  std::filesystem::rename(temp, path, ec);
  if (ec) throw Error(path.string() + ": cannot rename into place: " + ec.message());
}

void write_png(const std::filesystem::path& path, int width, int height, const std::vector<std::uint8_t>& rgb) {
  png_image image{};
  image.version = PNG_IMAGE_VERSION;
  image.width = png_uint_32(width);
  image.height = png_uint_32(height);
  image.format = PNG_FORMAT_RGB;
  png_alloc_size_t size = 0;
  if (!png_image_write_to_memory(&image, nullptr, &size, 0, rgb.data(), 0, nullptr))
    throw Error(path.string() + ": libpng: " + image.message);
  std::vector<std::byte> bytes(size);
  if (!png_image_write_to_memory(&image, bytes.data(), &size, 0, rgb.data(), 0, nullptr))
    throw Error(path.string() + ": libpng: " + image.message);
  bytes.resize(size);
  if (fmt::Status s = fmt::write_file_atomic(path, bytes); !s) throw Error(s.message);
}

struct Canvas {
  int w = 0, h = 0;
  std::vector<std::uint8_t> rgb;
  void put(int x, int y, const std::array<std::uint8_t, 3>& c, float alpha = 1.0f) {
    if (x < 0 || y < 0 || x >= w || y >= h) return;
    std::uint8_t* p = &rgb[(std::size_t(y) * std::size_t(w) + std::size_t(x)) * 3];
    for (int k = 0; k < 3; ++k) p[k] = std::uint8_t(std::lround(p[k] * (1 - alpha) + c[k] * alpha));
  }
};

// Fills the triangle with pixel-space corners (x, y), blended at alpha.
void fill_triangle(Canvas& c, const double x[3], const double y[3], const std::array<std::uint8_t, 3>& colour, float alpha) {
  const int x0 = std::max(0, int(std::floor(std::min({x[0], x[1], x[2]})))),
            x1 = std::min(c.w - 1, int(std::ceil(std::max({x[0], x[1], x[2]}))));
  const int y0 = std::max(0, int(std::floor(std::min({y[0], y[1], y[2]})))),
            y1 = std::min(c.h - 1, int(std::ceil(std::max({y[0], y[1], y[2]}))));
  const double area = (x[1] - x[0]) * (y[2] - y[0]) - (x[2] - x[0]) * (y[1] - y[0]);
  if (std::fabs(area) < 1e-9) return;
  for (int py = y0; py <= y1; ++py)
    for (int px = x0; px <= x1; ++px) {
      const double sx = px + 0.5, sy = py + 0.5;
      const double w0 = ((x[1] - sx) * (y[2] - sy) - (x[2] - sx) * (y[1] - sy)) / area;
      const double w1 = ((x[2] - sx) * (y[0] - sy) - (x[0] - sx) * (y[2] - sy)) / area;
      if (w0 >= 0 && w1 >= 0 && w0 + w1 <= 1) c.put(px, py, colour, alpha);
    }
}

void draw_line(Canvas& c, double xa, double ya, double xb, double yb, const std::array<std::uint8_t, 3>& colour) {
  const int steps = std::max(1, int(std::ceil(std::max(std::fabs(xb - xa), std::fabs(yb - ya)))));
  for (int i = 0; i <= steps; ++i) {
    const double t = double(i) / steps;
    c.put(int(std::floor(xa + (xb - xa) * t)), int(std::floor(ya + (yb - ya) * t)), colour);
  }
}

// One orthographic view: which world axes go right and up on the picture.
struct View {
  const char* name;
  int right, up;
  bool flip_up;  // top view: +z goes down the picture
};

}  // namespace

std::vector<std::filesystem::path> write_probe_atlas(const std::string& prefix, const std::vector<AtlasProbe>& probes) {
  if (probes.empty()) return {};
  const int n = fmt::kGBufferSide, count = int(probes.size());
  const int w = n * count;
  std::vector<float> ch[9];
  for (auto& c : ch) c.assign(std::size_t(w) * std::size_t(n), 0.0f);
  for (int p = 0; p < count; ++p)
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i) {
        const fmt::GBufferTexel& t = probes[std::size_t(p)].gbuffer->texel[j * n + i];
        const std::size_t at = std::size_t(j) * std::size_t(w) + std::size_t(p * n + i);
        ch[0][at] = float((t.albedo_rgb565 >> 11) & 31) / 31.0f;
        ch[1][at] = float((t.albedo_rgb565 >> 5) & 63) / 63.0f;
        ch[2][at] = float(t.albedo_rgb565 & 31) / 31.0f;
        const fmt::OctDirection nrm = fmt::gbuffer_texel_normal(t);
        ch[3][at] = nrm[0];
        ch[4][at] = nrm[1];
        ch[5][at] = nrm[2];
        ch[6][at] = float(t.sky_visibility) / 255.0f;
        ch[7][at] = float(t.sun_visibility) / 255.0f;
        ch[8][at] = fmt::half_to_float(t.depth_half);
      }
  const std::filesystem::path gpath = prefix + "_gbuffer.exr";
  write_exr(gpath, w, n,
            {{"albedo.R", &ch[0]}, {"albedo.G", &ch[1]}, {"albedo.B", &ch[2]}, {"normal.X", &ch[3]},
             {"normal.Y", &ch[4]}, {"normal.Z", &ch[5]}, {"sky.Y", &ch[6]}, {"sun.Y", &ch[7]}, {"depth.Y", &ch[8]}});
  const int d = fmt::kDepthStoredSide, dw = d * count;
  std::vector<float> depth(std::size_t(dw) * std::size_t(d));
  for (int p = 0; p < count; ++p)
    for (int j = 0; j < d; ++j)
      for (int i = 0; i < d; ++i)
        depth[std::size_t(j) * std::size_t(dw) + std::size_t(p * d + i)] =
            fmt::half_to_float(probes[std::size_t(p)].depth->depth_half[j * d + i]);
  const std::filesystem::path dpath = prefix + "_depth.exr";
  write_exr(dpath, dw, d, {{"depth.Y", &depth}});
  return {gpath, dpath};
}

std::vector<std::filesystem::path> write_orthographic_views(const std::string& prefix, const Scene* silhouette,
                                                            const std::vector<PictureCell>& cells,
                                                            const std::vector<PictureProbe>& probes,
                                                            const Vec3d& lo, const Vec3d& hi, int pixels) {
  // Cells: dark blue (coarse) to pale violet (fine), apart from the probe colours.
  static const std::array<std::uint8_t, 3> kLevel[9] = {{40, 50, 120},  {50, 70, 150},  {60, 90, 180},
                                                        {70, 110, 200}, {90, 130, 215}, {110, 150, 230},
                                                        {140, 160, 240}, {170, 170, 245}, {200, 190, 250}};
  static const View kViews[3] = {{"top", 0, 2, true}, {"front", 0, 1, false}, {"side", 2, 1, false}};
  std::vector<std::filesystem::path> written;
  for (const View& v : kViews) {
    const double span_r = std::max(hi[v.right] - lo[v.right], 1e-6), span_u = std::max(hi[v.up] - lo[v.up], 1e-6);
    const double scale = double(pixels - 16) / std::max(span_r, span_u);
    Canvas c;
    c.w = std::max(16, int(std::ceil(span_r * scale)) + 16);
    c.h = std::max(16, int(std::ceil(span_u * scale)) + 16);
    c.rgb.assign(std::size_t(c.w) * std::size_t(c.h) * 3, 24);
    auto to_px = [&](const Vec3d& p, double& x, double& y) {
      x = 8 + (p[v.right] - lo[v.right]) * scale;
      const double u = (p[v.up] - lo[v.up]) * scale;
      y = v.flip_up ? 8 + u : double(c.h) - 8 - u;
    };
    if (silhouette) {
      // Filled triangles, blended so overlapping depth reads as denser grey.
      for (const auto& tri : silhouette->triangles) {
        double x[3], y[3];
        for (int k = 0; k < 3; ++k) to_px(silhouette->positions[tri[k]], x[k], y[k]);
        fill_triangle(c, x, y, {150, 150, 150}, 0.25f);
      }
    }
    std::vector<const PictureCell*> order;
    for (const PictureCell& cell : cells) order.push_back(&cell);
    std::stable_sort(order.begin(), order.end(), [](const PictureCell* a, const PictureCell* b) { return a->level < b->level; });
    for (const PictureCell* cell : order) {
      double xa, ya, xb, yb;
      to_px(cell->lo, xa, ya);
      to_px(cell->hi, xb, yb);
      const int l = int(std::lround(std::min(xa, xb))), r = int(std::lround(std::max(xa, xb)));
      const int t = int(std::lround(std::min(ya, yb))), b = int(std::lround(std::max(ya, yb)));
      const auto& col = kLevel[std::clamp(cell->level, 0, 8)];
      for (int x = l; x <= r; ++x) {
        c.put(x, t, col, 0.6f);
        c.put(x, b, col, 0.6f);
      }
      for (int y = t; y <= b; ++y) {
        c.put(l, y, col, 0.6f);
        c.put(r, y, col, 0.6f);
      }
    }
    for (ProbeState pass : {ProbeState::pruned, ProbeState::kept, ProbeState::relocated})
      for (const PictureProbe& p : probes) {
        if (p.state != pass) continue;
        double x, y;
        to_px(p.position, x, y);
        const std::array<std::uint8_t, 3> col = pass == ProbeState::kept        ? std::array<std::uint8_t, 3>{70, 230, 90}
                                                : pass == ProbeState::relocated ? std::array<std::uint8_t, 3>{255, 170, 30}
                                                                                : std::array<std::uint8_t, 3>{240, 40, 40};
        for (int dy = -2; dy <= 2; ++dy)
          for (int dx = -2; dx <= 2; ++dx)
            if (dx * dx + dy * dy <= 5) c.put(int(x) + dx, int(y) + dy, col);
      }
    const std::filesystem::path path = prefix + "_" + v.name + ".png";
    write_png(path, c.w, c.h, c.rgb);
    written.push_back(path);
  }
  return written;
}

std::filesystem::path write_sliver_picture(const std::filesystem::path& path, const std::vector<Vec3d>& positions,
                                           const std::vector<std::array<std::uint32_t, 3>>& triangles,
                                           const std::vector<SliverClass>& classes, int pixels) {
  Vec3d lo{1e300, 1e300, 1e300}, hi{-1e300, -1e300, -1e300};
  for (const auto& t : triangles)
    for (std::uint32_t v : t)
      for (int a = 0; a < 3; ++a) {
        lo[std::size_t(a)] = std::min(lo[std::size_t(a)], positions[v][std::size_t(a)]);
        hi[std::size_t(a)] = std::max(hi[std::size_t(a)], positions[v][std::size_t(a)]);
      }
  if (triangles.empty()) lo = hi = {0, 0, 0};
  const double span = std::max({hi[0] - lo[0], hi[2] - lo[2], 1e-6});
  const double scale = double(pixels - 16) / span;
  Canvas c;
  c.w = std::max(16, int(std::ceil((hi[0] - lo[0]) * scale)) + 16);
  c.h = std::max(16, int(std::ceil((hi[2] - lo[2]) * scale)) + 16);
  c.rgb.assign(std::size_t(c.w) * std::size_t(c.h) * 3, 24);
  auto to_px = [&](const Vec3d& p, double& x, double& y) {
    x = 8 + (p[0] - lo[0]) * scale;
    y = 8 + (p[2] - lo[2]) * scale;  // top view: +z goes down the picture
  };
  for (const auto& t : triangles) {
    double x[3], y[3];
    for (int k = 0; k < 3; ++k) to_px(positions[t[std::size_t(k)]], x[k], y[k]);
    fill_triangle(c, x, y, {150, 150, 150}, 0.25f);
  }
  // Slivers on top, as outlines and a dot at the centroid: most are thinner than a pixel.
  for (std::size_t i = 0; i < triangles.size(); ++i) {
    if (classes[i] == SliverClass::fine) continue;
    const std::array<std::uint8_t, 3> colour = classes[i] == SliverClass::needle ? std::array<std::uint8_t, 3>{240, 50, 40}
                                               : classes[i] == SliverClass::cap  ? std::array<std::uint8_t, 3>{250, 210, 40}
                                                                                 : std::array<std::uint8_t, 3>{230, 60, 230};
    double x[3], y[3];
    for (int k = 0; k < 3; ++k) to_px(positions[triangles[i][std::size_t(k)]], x[k], y[k]);
    for (int k = 0; k < 3; ++k) draw_line(c, x[k], y[k], x[(k + 1) % 3], y[(k + 1) % 3], colour);
    const int cx = int((x[0] + x[1] + x[2]) / 3), cy = int((y[0] + y[1] + y[2]) / 3);
    for (int dy = -1; dy <= 1; ++dy)
      for (int dx = -1; dx <= 1; ++dx) c.put(cx + dx, cy + dy, colour);
  }
  write_png(path, c.w, c.h, c.rgb);
  return path;
}

}  // namespace probeforge::bake
