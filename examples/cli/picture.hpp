// Two-panel picture of a reduced cloud, written as PNG without any image library: left, the top
// view (travel axis across, y up); right, the cross-section (y across, z up) of the points in a
// thin slab across the middle of the scan. Flat-cell points are blue, steep-cell points red.
// Written with libpng.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

#include <png.h>

#include "seamstream/core/types.hpp"

// Robust bounds of n points (0.2% .. 99.8% a coordinate, 3% padding) so a few outliers do not
// shrink the plate; coord(i, a) is point i's coordinate a. Unchanged for no points.
template <class Coord>
void robust_bounds(std::size_t n, Coord coord, float lo[3], float hi[3]) {
  if (n == 0) return;
  std::vector<float> v(n);
  for (int a = 0; a < 3; ++a) {
    for (std::size_t i = 0; i < n; ++i) v[i] = coord(i, a);
    const std::size_t k0 = n / 500, k1 = n - 1 - n / 500;
    std::nth_element(v.begin(), v.begin() + static_cast<long>(k0), v.end());
    lo[a] = v[k0];
    std::nth_element(v.begin(), v.begin() + static_cast<long>(k1), v.end());
    hi[a] = v[k1];
    const float pad = 0.03f * (hi[a] - lo[a]);
    lo[a] -= pad;
    hi[a] += pad;
  }
}

class Picture {
 public:
  void add(const seamstream::Point& p, std::uint8_t cls) {
    if (!std::isfinite(p.x_mm) || !std::isfinite(p.y_mm) || !std::isfinite(p.z_mm)) return;
    pts_.push_back({p.x_mm, p.y_mm, p.z_mm, cls});
  }

  bool write(const std::string& path, std::string* err) const {
    const int w = 1400, h = 520, left = 900;
    std::vector<std::uint8_t> img(static_cast<std::size_t>(w * h * 3), 255);
    float lo[3] = {0, 0, 0}, hi[3] = {1, 1, 1};
    robust_bounds(pts_.size(), [&](std::size_t i, int a) { return a == 0 ? pts_[i].x : a == 1 ? pts_[i].y : pts_[i].z; }, lo, hi);
    // The cross-section shows a thin slab in the middle of the travel range.
    const float mid = 0.5f * (lo[0] + hi[0]), half = 0.01f * (hi[0] - lo[0]) + 0.5f;
    auto plot = [&](int x0, int y0, int pw, int ph, float u0, float u1, float v0, float v1, float u, float v, std::uint8_t c) {
      const float su = static_cast<float>(pw - 20) / std::max(u1 - u0, 1e-6f);
      const float sv = static_cast<float>(ph - 20) / std::max(v1 - v0, 1e-6f);
      const float sc = std::min(su, sv);
      const int px = x0 + 10 + static_cast<int>((u - u0) * sc);
      const int py = y0 + ph - 10 - static_cast<int>((v - v0) * sc);
      if (px < x0 || px >= x0 + pw || py < y0 || py >= y0 + ph) return;
      std::uint8_t* o = &img[static_cast<std::size_t>((py * w + px) * 3)];
      if (c) { o[0] = 220; o[1] = 30; o[2] = 30; }
      else if (o[0] != 220) { o[0] = 40; o[1] = 90; o[2] = 200; }
    };
    // Flat first, steep on top.
    for (int pass = 0; pass < 2; ++pass)
      for (const auto& p : pts_) {
        if (p.c != pass) continue;
        plot(0, 0, left, h, lo[0], hi[0], lo[1], hi[1], p.x, p.y, p.c);
        if (std::fabs(p.x - mid) <= half) plot(left, 0, w - left, h, lo[1], hi[1], lo[2], hi[2], p.y, p.z, p.c);
      }
    for (int y = 0; y < h; ++y) {  // divider
      std::uint8_t* o = &img[static_cast<std::size_t>((y * w + left) * 3)];
      o[0] = o[1] = o[2] = 160;
    }
    return write_png(path, img, w, h, err);
  }

  // libpng's simplified API: one call, 8-bit RGB, written to the path.
  static bool write_png(const std::string& path, const std::vector<std::uint8_t>& rgb, int w, int h, std::string* err) {
    png_image img{};
    img.version = PNG_IMAGE_VERSION;
    img.width = static_cast<png_uint_32>(w);
    img.height = static_cast<png_uint_32>(h);
    img.format = PNG_FORMAT_RGB;
    if (png_image_write_to_file(&img, path.c_str(), 0, rgb.data(), w * 3, nullptr) == 0) {
      if (err) *err = path + ": cannot write the picture (" + img.message + ")";
      png_image_free(&img);
      return false;
    }
    return true;
  }

 private:
  struct P {
    float x, y, z;
    std::uint8_t c;
  };
  std::vector<P> pts_;
};
