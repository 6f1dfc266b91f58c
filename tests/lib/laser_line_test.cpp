// Laser-line extraction on synthetic frames whose stripe centre is known per column (the expected
// values come from the frame generator, not from the extractor): sampled Gaussian stripes at
// sub-pixel rows, clipped stripes, a second stripe, weak and flooded columns, 8- and 16-bit, YUYV.
#include "seamstream/optics/laser_line.hpp"
#include "seamstream/core/rng.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <vector>

namespace op = seamstream::optics;

namespace {
// A frame w x h, 8- or 16-bit, with a Gaussian stripe per column centred at centre(c) (pixel
// centres at integer rows), peak amplitude amp, sigma s, clipped at sat; plus `extra` per pixel.
struct Frame {
  std::uint32_t w, h;
  int bytes;
  std::vector<std::uint8_t> data;
  std::vector<double> truth;
  Frame(std::uint32_t w_, std::uint32_t h_, int bytes_) : w(w_), h(h_), bytes(bytes_), data(std::size_t{w_} * h_ * bytes_), truth(w_) {}
  void add(std::uint32_t c, std::uint32_t r, double v, double sat) {
    const std::size_t i = (std::size_t{r} * w + c) * bytes;
    double cur = bytes == 1 ? data[i] : (data[i] | (data[i + 1] << 8));
    cur = std::min(sat, std::round(cur + v));
    if (bytes == 1) {
      data[i] = static_cast<std::uint8_t>(cur);
    } else {
      data[i] = static_cast<std::uint8_t>(static_cast<unsigned>(cur) & 0xFF);
      data[i + 1] = static_cast<std::uint8_t>(static_cast<unsigned>(cur) >> 8);
    }
  }
  template <class F>
  void stripe(F centre, double amp, double sigma, double sat) {
    for (std::uint32_t c = 0; c < w; ++c) {
      truth[c] = centre(c);
      for (std::uint32_t r = 0; r < h; ++r) {
        const double d = (static_cast<double>(r) - truth[c]) / sigma;
        if (std::fabs(d) < 6) add(c, r, amp * std::exp(-0.5 * d * d), sat);
      }
    }
  }
  op::Image image() const { return op::Image{data.data(), w, h, std::size_t{w} * bytes, static_cast<std::uint8_t>(bytes), 1}; }
};

struct Extractor {
  std::vector<unsigned char> mem;
  op::LineExtractor* e;
  explicit Extractor(std::uint32_t w) : mem(op::LineExtractor::required_bytes(w) + 16) {
    e = op::LineExtractor::create(w, seamstream::align_up(mem.data(), 16), mem.size() - 16);
  }
};

double centre_at(std::uint32_t c) { return 40.0 + 0.137 * c + 3.0 * std::sin(0.05 * c); }  // every sub-pixel phase
}  // namespace

TEST(LaserLine, EveryMethodFindsASampledGaussianStripe) {
  Frame f(320, 120, 1);
  f.stripe(centre_at, 200.0, 1.5, 255.0);
  Extractor x(320);
  ASSERT_NE(x.e, nullptr);
  std::vector<op::LinePoint> out(320);
  // Worst error over the columns, by method (measured 0.009, 0.020, 0.017 px): the 3-point
  // Gaussian is exact up to the 8-bit quantisation; the CoG's truncation at 10% of the peak is
  // worth 0.018 px on a noise-free sampled Gaussian of sigma 1.5 (worked out in Python over 50
  // sub-pixel phases), the derivative estimator about the same.
  const struct {
    op::LineMethod m;
    double tol;
  } methods[] = {{op::LineMethod::kGauss3, 0.015}, {op::LineMethod::kCentreOfGravity, 0.03}, {op::LineMethod::kBlaisRioux4, 0.03}};
  for (const auto& m : methods) {
    op::LineConfig cfg;
    cfg.method = m.m;
    ASSERT_TRUE(x.e->extract(f.image(), cfg, out.data()));
    double worst = 0;
    for (std::uint32_t c = 0; c < 320; ++c) {
      ASSERT_TRUE(out[c].valid) << c;
      worst = std::max(worst, std::fabs(out[c].row - f.truth[c]));
      EXPECT_EQ(out[c].flags, 0) << c;
    }
    EXPECT_LT(worst, m.tol) << op::method_name(m.m);
  }
}

TEST(LaserLine, AClippedStripeIsCentredOnItsPlateau) {
  Frame f(200, 100, 1);
  f.stripe(centre_at, 900.0, 2.0, 255.0);  // 3.5 x over the sensor's range: a flat top of 5-6 rows
  Extractor x(200);
  std::vector<op::LinePoint> out(200);
  for (op::LineMethod m : {op::LineMethod::kCentreOfGravity, op::LineMethod::kBlaisRioux4, op::LineMethod::kGauss3}) {
    op::LineConfig cfg;
    cfg.method = m;
    ASSERT_TRUE(x.e->extract(f.image(), cfg, out.data()));
    double worst = 0;
    for (std::uint32_t c = 0; c < 200; ++c) {
      EXPECT_TRUE(out[c].flags & op::kLineSaturated);
      worst = std::max(worst, std::fabs(out[c].row - f.truth[c]));
    }
    // The first clipped row (where a naive peak search stops) is 2-3 rows off; the centre of gravity
    // over the plateau and its flanks is not (measured 0.037 px).
    EXPECT_LT(worst, 0.06) << op::method_name(m);
  }
}

TEST(LaserLine, ASecondStripeIsFlaggedAndWeakOrFloodedColumnsAreInvalid) {
  Frame f(100, 160, 1);
  f.stripe([](std::uint32_t) { return 50.3; }, 200.0, 1.5, 255.0);
  // A reflection 60 rows lower in columns 0..49: 85% as bright.
  for (std::uint32_t c = 0; c < 50; ++c)
    for (std::uint32_t r = 100; r < 120; ++r) f.add(c, r, 170.0 * std::exp(-0.5 * std::pow((r - 110.0) / 1.5, 2)), 255.0);
  // Columns 90..99: ambient flood (60 rows at 150), no stripe to speak of.
  for (std::uint32_t c = 90; c < 100; ++c)
    for (std::uint32_t r = 0; r < 160; ++r) f.add(c, r, 150.0, 255.0);
  Extractor x(100);
  std::vector<op::LinePoint> out(100);
  op::LineConfig cfg;
  ASSERT_TRUE(x.e->extract(f.image(), cfg, out.data()));
  for (std::uint32_t c = 0; c < 50; ++c) {
    EXPECT_TRUE(out[c].flags & op::kLineDoublePeak) << c;
    EXPECT_TRUE(out[c].valid);  // kStronger: the stronger stripe, flagged
    EXPECT_NEAR(out[c].row, 50.3, 0.05);
  }
  for (std::uint32_t c = 50; c < 90; ++c) EXPECT_EQ(out[c].flags, 0) << c;
  for (std::uint32_t c = 90; c < 100; ++c) {
    EXPECT_FALSE(out[c].valid);
    EXPECT_TRUE(out[c].flags & op::kLineTooWide) << c;
  }
  cfg.double_peak = op::DoublePeak::kReject;
  ASSERT_TRUE(x.e->extract(f.image(), cfg, out.data()));
  for (std::uint32_t c = 0; c < 50; ++c) EXPECT_FALSE(out[c].valid);
  // Too weak: a dark frame has no valid column.
  Frame dark(100, 160, 1);
  dark.stripe([](std::uint32_t) { return 80.0; }, 20.0, 1.5, 255.0);
  ASSERT_TRUE(x.e->extract(dark.image(), cfg, out.data()));
  for (std::uint32_t c = 0; c < 100; ++c) EXPECT_TRUE(!out[c].valid && (out[c].flags & op::kLineTooWeak));
  EXPECT_EQ(x.e->stats().columns, 300u);
  EXPECT_EQ(x.e->stats().too_weak, 100u);
  EXPECT_EQ(x.e->stats().too_wide, 20u);
  EXPECT_EQ(x.e->stats().double_peak, 100u);
}

TEST(LaserLine, SixteenBitAndYuyvFramesGiveTheSameRows) {
  // 12-bit data in 16-bit pixels: the same stripe scaled by 16, clipped at 4095.
  Frame f8(128, 80, 1), f16(128, 80, 2);
  f8.stripe(centre_at, 200.0, 1.5, 255.0);
  f16.stripe(centre_at, 3200.0, 1.5, 4095.0);
  Extractor x(128);
  std::vector<op::LinePoint> a(128), b(128), y(128);
  op::LineConfig c8, c16;
  c8.method = c16.method = op::LineMethod::kGauss3;
  c16.min_peak = 640;
  c16.saturation = 4095;
  ASSERT_TRUE(x.e->extract(f8.image(), c8, a.data()));
  ASSERT_TRUE(x.e->extract(f16.image(), c16, b.data()));
  for (std::uint32_t c = 0; c < 128; ++c) {
    EXPECT_NEAR(b[c].row, f16.truth[c], 0.005) << c;  // finer quantisation: closer to the truth
    EXPECT_NEAR(a[c].row, b[c].row, 0.02) << c;
  }
  // YUYV: luma in every other byte, chroma between (filled with 128 here).
  std::vector<std::uint8_t> yuyv(std::size_t{128} * 80 * 2, 128);
  for (std::size_t i = 0; i < f8.data.size(); ++i) yuyv[2 * i] = f8.data[i];
  const op::Image img{yuyv.data(), 128, 80, 256, 1, 2};
  ASSERT_TRUE(x.e->extract(img, c8, y.data()));
  for (std::uint32_t c = 0; c < 128; ++c) EXPECT_EQ(y[c].row, a[c].row) << c;
  // Refused: wider than the extractor, rows shorter than the width, no data.
  op::Image wide = f8.image();
  wide.width = 129;
  EXPECT_FALSE(x.e->extract(wide, c8, a.data()));
  op::Image short_rows = f8.image();
  short_rows.row_bytes = 100;
  EXPECT_FALSE(x.e->extract(short_rows, c8, a.data()));
  EXPECT_EQ(op::LineExtractor::create(128, nullptr, 0), nullptr);
}

TEST(LaserLine, TheVectorKernelsGiveTheReferencesResultsBitForBit) {
  // Random frames full of ties (values from a small set, so many rows share a column's peak), two
  // stripes, clipping; widths around every block size (8 and 16 lanes) and a camera's 1280; 8- and
  // 16-bit. The scalar reference and the default kernel must agree in every field of every column.
  // A target without a vector kernel (armhf: its toolchain builds without NEON) would compare the
  // reference with itself: the test skips there, saying so; x86-64 and aarch64 must run a vector kernel.
  {
    std::vector<std::uint8_t> probe(16 * 8, 0);
    Extractor x(16);
    std::vector<op::LinePoint> out(16);
    op::LineConfig cfg = op::line_config_for(255);
    ASSERT_TRUE(x.e->extract(op::Image{probe.data(), 16, 8, 16, 1, 1}, cfg, out.data()));
#if defined(__x86_64__) || defined(__aarch64__)
    ASSERT_STRNE(x.e->kernel(), "scalar") << "x86-64 and aarch64 have a vector kernel";
#else
    if (std::strcmp(x.e->kernel(), "scalar") == 0)
      GTEST_SKIP() << "this target has no vector kernel (the default is the scalar reference): nothing to compare";
#endif
  }
  seamstream::Rng rng(77);
  for (const std::uint32_t w : {1u, 7u, 8u, 9u, 15u, 16u, 17u, 31u, 33u, 100u, 1280u}) {
    for (const std::uint8_t bpp : {std::uint8_t{1}, std::uint8_t{2}}) {
      const std::uint32_t h = 40 + w % 23;
      std::vector<std::uint8_t> img(std::size_t{w} * h * bpp);
      const unsigned full = bpp == 1 ? 255u : 4095u;
      for (std::uint32_t r = 0; r < h; ++r)
        for (std::uint32_t c = 0; c < w; ++c) {
          const double s1 = 10.0 + 0.3 * c, s2 = 30.0 - 0.2 * c;  // two stripes crossing
          const double v = std::max(std::exp(-0.5 * std::pow((r - s1) / 1.5, 2)), 0.8 * std::exp(-0.5 * std::pow((r - s2) / 1.5, 2)));
          // Quantised coarsely (ties) with noise, clipped at full scale now and then.
          unsigned px = static_cast<unsigned>(std::lround(1.3 * full * v / 16.0)) * 16u + static_cast<unsigned>(rng.below(3)) * 4u;
          px = std::min(px, full);
          const std::size_t i = (std::size_t{r} * w + c) * bpp;
          img[i] = static_cast<std::uint8_t>(px & 0xFF);
          if (bpp == 2) img[i + 1] = static_cast<std::uint8_t>(px >> 8);
        }
      const op::Image im{img.data(), w, h, std::size_t{w} * bpp, bpp, 1};
      for (const op::LineMethod m : {op::LineMethod::kCentreOfGravity, op::LineMethod::kBlaisRioux4, op::LineMethod::kGauss3}) {
        op::LineConfig cfg = op::line_config_for(full);
        cfg.method = m;
        Extractor ref(w), vec(w);
        std::vector<op::LinePoint> a(w), b(w);
        cfg.kernel = op::LineKernel::kScalar;
        ASSERT_TRUE(ref.e->extract(im, cfg, a.data()));
        EXPECT_STREQ(ref.e->kernel(), "scalar");
        cfg.kernel = op::LineKernel::kAuto;
        ASSERT_TRUE(vec.e->extract(im, cfg, b.data()));
        EXPECT_STRNE(vec.e->kernel(), "scalar");
        for (std::uint32_t c = 0; c < w; ++c) {
          ASSERT_EQ(std::memcmp(&a[c].row, &b[c].row, sizeof(float)), 0) << w << " " << int(bpp) << " col " << c;
          ASSERT_EQ(a[c].peak, b[c].peak) << w << " col " << c;
          ASSERT_EQ(a[c].width, b[c].width) << w << " col " << c;
          ASSERT_EQ(a[c].valid, b[c].valid) << w << " col " << c;
          ASSERT_EQ(a[c].flags, b[c].flags) << w << " col " << c;
        }
      }
    }
  }
}
