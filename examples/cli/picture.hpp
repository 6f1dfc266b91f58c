// Two-panel picture of a reduced cloud, written as PNG without any image library: left, the top
// view (travel axis across, y up); right, the cross-section (y across, z up) of the points in a
// thin slab across the middle of the scan. Flat-cell points are blue, steep-cell points red.
// Deflate uses the fixed Huffman code with matches at picture-shaped distances: no zlib needed.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

#include "seamstream/core/types.hpp"

class Picture {
 public:
  void add(const seamstream::Point& p, std::uint8_t cls) {
    if (!std::isfinite(p.x_mm) || !std::isfinite(p.y_mm) || !std::isfinite(p.z_mm)) return;
    pts_.push_back({p.x_mm, p.y_mm, p.z_mm, cls});
  }

  bool write(const std::string& path, std::string* err) const {
    const int w = 1400, h = 520, left = 900;
    std::vector<std::uint8_t> img(static_cast<std::size_t>(w * h * 3), 255);
    // Robust bounds (0.2% .. 99.8% per axis) so a few outliers do not shrink the plate.
    float lo[3] = {0, 0, 0}, hi[3] = {1, 1, 1};
    if (!pts_.empty()) {
      std::vector<float> v(pts_.size());
      for (int a = 0; a < 3; ++a) {
        for (std::size_t i = 0; i < pts_.size(); ++i) v[i] = a == 0 ? pts_[i].x : a == 1 ? pts_[i].y : pts_[i].z;
        const std::size_t k0 = pts_.size() / 500, k1 = pts_.size() - 1 - pts_.size() / 500;
        std::nth_element(v.begin(), v.begin() + static_cast<long>(k0), v.end());
        lo[a] = v[k0];
        std::nth_element(v.begin(), v.begin() + static_cast<long>(k1), v.end());
        hi[a] = v[k1];
        const float pad = 0.03f * (hi[a] - lo[a]);
        lo[a] -= pad;
        hi[a] += pad;
      }
    }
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

 private:
  struct P {
    float x, y, z;
    std::uint8_t c;
  };
  std::vector<P> pts_;

  static std::uint32_t crc32(const std::uint8_t* d, std::size_t n, std::uint32_t c = 0xFFFFFFFFu) {
    for (std::size_t i = 0; i < n; ++i) {
      c ^= d[i];
      for (int k = 0; k < 8; ++k) c = (c >> 1) ^ (0xEDB88320u & (0u - (c & 1u)));
    }
    return c;
  }
  static void be32(std::vector<std::uint8_t>& v, std::uint32_t x) {
    for (int s = 24; s >= 0; s -= 8) v.push_back(static_cast<std::uint8_t>(x >> s));
  }
  static void chunk(std::vector<std::uint8_t>& out, const char* type, const std::vector<std::uint8_t>& data) {
    be32(out, static_cast<std::uint32_t>(data.size()));
    std::vector<std::uint8_t> td(type, type + 4);
    td.insert(td.end(), data.begin(), data.end());
    out.insert(out.end(), td.begin(), td.end());
    be32(out, crc32(td.data(), td.size()) ^ 0xFFFFFFFFu);
  }
  // Deflate with the fixed Huffman code (RFC 1951, 3.2.6) and greedy matches at the distances
  // that repeat in a picture: the previous byte, the previous pixel, the pixel above.
  struct BitWriter {
    std::vector<std::uint8_t>& out;
    std::uint32_t acc = 0;
    int n = 0;
    void bits(std::uint32_t v, int count) {  // LSB first
      acc |= v << n;
      n += count;
      while (n >= 8) {
        out.push_back(static_cast<std::uint8_t>(acc));
        acc >>= 8;
        n -= 8;
      }
    }
    void code(std::uint32_t c, int len) {  // Huffman codes go MSB first
      std::uint32_t r = 0;
      for (int i = 0; i < len; ++i) r |= ((c >> i) & 1u) << (len - 1 - i);
      bits(r, len);
    }
    void flush() {
      if (n > 0) out.push_back(static_cast<std::uint8_t>(acc));
      acc = 0;
      n = 0;
    }
  };
  static void lit(BitWriter& w, unsigned v) {
    if (v < 144) w.code(0x30 + v, 8);
    else if (v < 256) w.code(0x190 + v - 144, 9);
    else if (v < 280) w.code(v - 256, 7);
    else w.code(0xC0 + v - 280, 8);
  }
  static void match(BitWriter& w, unsigned len, unsigned dist) {
    static const unsigned lbase[] = {3, 4, 5, 6, 7, 8, 9, 10, 11, 13, 15, 17, 19, 23, 27, 31, 35, 43, 51, 59,
                                     67, 83, 99, 115, 131, 163, 195, 227, 258};
    static const unsigned lext[] = {0, 0, 0, 0, 0, 0, 0, 0, 1, 1, 1, 1, 2, 2, 2, 2, 3, 3, 3, 3, 4, 4, 4, 4, 5, 5, 5, 5, 0};
    static const unsigned dbase[] = {1, 2, 3, 4, 5, 7, 9, 13, 17, 25, 33, 49, 65, 97, 129, 193, 257, 385, 513, 769,
                                     1025, 1537, 2049, 3073, 4097, 6145, 8193, 12289, 16385, 24577};
    static const unsigned dext[] = {0, 0, 0, 0, 1, 1, 2, 2, 3, 3, 4, 4, 5, 5, 6, 6, 7, 7, 8, 8, 9, 9, 10, 10, 11, 11, 12, 12, 13, 13};
    unsigned li = 28;
    while (lbase[li] > len) --li;
    lit(w, 257 + li);
    w.bits(len - lbase[li], static_cast<int>(lext[li]));
    unsigned di = 29;
    while (dbase[di] > dist) --di;
    w.code(di, 5);
    w.bits(dist - dbase[di], static_cast<int>(dext[di]));
  }
  static void deflate_fixed(const std::vector<std::uint8_t>& in, std::size_t stride, std::vector<std::uint8_t>& out) {
    BitWriter w{out};
    w.bits(1, 1);  // final block
    w.bits(1, 2);  // fixed Huffman
    const std::size_t dists[3] = {1, 3, stride};
    for (std::size_t i = 0; i < in.size();) {
      std::size_t best_len = 0, best_d = 0;
      for (std::size_t d : dists) {
        if (d > i || d > 32768) continue;
        std::size_t l = 0;
        while (l < 258 && i + l < in.size() && in[i + l] == in[i + l - d]) ++l;
        if (l > best_len) {
          best_len = l;
          best_d = d;
        }
      }
      if (best_len >= 3) {
        match(w, static_cast<unsigned>(best_len), static_cast<unsigned>(best_d));
        i += best_len;
      } else {
        lit(w, in[i]);
        ++i;
      }
    }
    lit(w, 256);
    w.flush();
  }

  static bool write_png(const std::string& path, const std::vector<std::uint8_t>& rgb, int w, int h, std::string* err) {
    std::vector<std::uint8_t> raw;
    raw.reserve(static_cast<std::size_t>((w * 3 + 1) * h));
    for (int y = 0; y < h; ++y) {
      raw.push_back(0);  // filter: none
      raw.insert(raw.end(), rgb.begin() + y * w * 3, rgb.begin() + (y + 1) * w * 3);
    }
    std::vector<std::uint8_t> z = {0x78, 0x01};
    std::uint32_t a = 1, b = 0;
    for (std::uint8_t c : raw) {
      a = (a + c) % 65521u;
      b = (b + a) % 65521u;
    }
    deflate_fixed(raw, static_cast<std::size_t>(w * 3 + 1), z);
    be32(z, (b << 16) | a);
    std::vector<std::uint8_t> png = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1A, '\n'};
    std::vector<std::uint8_t> ihdr;
    be32(ihdr, static_cast<std::uint32_t>(w));
    be32(ihdr, static_cast<std::uint32_t>(h));
    ihdr.insert(ihdr.end(), {8, 2, 0, 0, 0});
    chunk(png, "IHDR", ihdr);
    chunk(png, "IDAT", z);
    chunk(png, "IEND", {});
    std::FILE* f = std::fopen(path.c_str(), "wb");
    if (!f) {
      if (err) *err = path + ": cannot create the picture";
      return false;
    }
    const bool ok = std::fwrite(png.data(), 1, png.size(), f) == png.size();
    return (std::fclose(f) == 0) && ok;
  }
};
