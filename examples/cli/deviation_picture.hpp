// The picture inspect writes: the registered scan coloured by its signed deviation from the
// nominal (blue: too little steel, red: too much, white: on it), left the top view (travel across,
// y up), right the cross-section of a thin slab across the middle, under them the colour scale.
// Written with libpng (Picture::write_png).
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

#include "picture.hpp"
#include "seamstream/core/types.hpp"

class DeviationPicture {
 public:
  /// `clip`: the deviation (mm) shown at full colour; larger ones are drawn at full colour too.
  static bool write(const std::string& path, const std::vector<seamstream::Point>& pts, const std::vector<float>& dev, double clip,
                    std::string* err) {
    const int w = 1400, h = 560, left = 900, plot_h = 500;
    std::vector<std::uint8_t> img(static_cast<std::size_t>(w * h * 3), 255);
    float lo[3] = {0, 0, 0}, hi[3] = {1, 1, 1};
    robust_bounds(pts.size(), [&](std::size_t i, int a) { return seamstream::coord(pts[i], static_cast<unsigned>(a)); }, lo, hi);
    const double mid = 0.5 * double(lo[0] + hi[0]), half = 0.01 * double(hi[0] - lo[0]) + 0.5;
    auto plot = [&](int x0, int pw, double u0, double u1, double v0, double v1, double u, double v, const std::uint8_t* c) {
      const double sc = std::min((pw - 20) / std::max(u1 - u0, 1e-6), (plot_h - 20) / std::max(v1 - v0, 1e-6));
      const int px = x0 + 10 + static_cast<int>((u - u0) * sc), py = plot_h - 10 - static_cast<int>((v - v0) * sc);
      if (px < x0 || px >= x0 + pw || py < 0 || py >= plot_h) return;
      std::uint8_t* o = &img[static_cast<std::size_t>((py * w + px) * 3)];
      o[0] = c[0];
      o[1] = c[1];
      o[2] = c[2];
    };
    // The largest deviations last, so they stay visible where points overlap.
    std::vector<std::size_t> order;
    for (std::size_t i = 0; i < pts.size(); ++i)
      if (std::isfinite(dev[i])) order.push_back(i);
    std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return std::fabs(dev[a]) < std::fabs(dev[b]); });
    for (std::size_t i : order) {
      std::uint8_t c[3];
      colour(dev[i] / clip, c);
      plot(0, left, lo[0], hi[0], lo[1], hi[1], pts[i].x_mm, pts[i].y_mm, c);
      if (std::fabs(double(pts[i].x_mm) - mid) <= half) plot(left, w - left, lo[1], hi[1], lo[2], hi[2], pts[i].y_mm, pts[i].z_mm, c);
    }
    for (int y = 0; y < plot_h; ++y) {  // divider
      std::uint8_t* o = &img[static_cast<std::size_t>((y * w + left) * 3)];
      o[0] = o[1] = o[2] = 160;
    }
    // The scale: -clip .. +clip across the bottom, ticks at -clip, 0, +clip.
    for (int x = 100; x < w - 100; ++x) {
      std::uint8_t c[3];
      colour(2.0 * (x - 100) / (w - 200) - 1.0, c);
      for (int y = plot_h + 20; y < plot_h + 40; ++y) std::copy(c, c + 3, &img[static_cast<std::size_t>((y * w + x) * 3)]);
    }
    for (int x : {100, w / 2, w - 101})
      for (int y = plot_h + 12; y < plot_h + 48; ++y) std::fill_n(&img[static_cast<std::size_t>((y * w + x) * 3)], 3, std::uint8_t{0});
    return Picture::write_png(path, img, w, h, err);
  }

  /// Blue (-1) through white (0) to red (+1).
  static void colour(double v, std::uint8_t c[3]) {
    v = std::clamp(v, -1.0, 1.0);
    const auto f = [](double x) { return static_cast<std::uint8_t>(std::lround(255.0 * x)); };
    if (v < 0) {
      c[0] = f(1 + v);
      c[1] = f(1 + 0.6 * v);
      c[2] = 255;
    } else {
      c[0] = 255;
      c[1] = f(1 - 0.8 * v);
      c[2] = f(1 - v);
    }
  }

};
