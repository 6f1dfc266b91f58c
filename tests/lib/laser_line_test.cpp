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
  // Columns 90..99: a flood of light (60 rows at 150 around the stripe), no stripe to speak of.
  for (std::uint32_t c = 90; c < 100; ++c)
    for (std::uint32_t r = 20; r < 80; ++r) f.add(c, r, 150.0, 255.0);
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

namespace {
// A camera's background: `ambient` DN with a +-10% gradient down the rows, plus Gaussian noise of
// `noise` DN (seeded), added to every pixel of f, clipped at sat.
void light(Frame& f, double ambient, double noise, double sat, std::uint64_t seed) {
  seamstream::Rng rng(seed);
  for (std::uint32_t r = 0; r < f.h; ++r)
    for (std::uint32_t c = 0; c < f.w; ++c) {
      const double grad = 1.0 + 0.2 * (static_cast<double>(r) / (f.h - 1) - 0.5);
      f.add(c, r, std::max(0.0, ambient * grad + noise * rng.normal()), sat);
    }
}
}  // namespace

// The ambient light and the black level under the stripe: the rows are taken over the column's
// background, so a bright cell does not pull them toward the column's middle, and a stripe that
// fades into it (its end) gives invalid columns, not gross rows. Measured before the background
// was subtracted: rows up to 60 px off at an ambient of 30 DN (every column), the faded end valid.
TEST(LaserLine, AStripeOverAmbientLightOrABlackLevelKeepsItsRowAndItsFadedEndIsInvalid) {
  for (const int bytes : {1, 2}) {
    const double scale = bytes == 1 ? 1.0 : 16.0, sat = bytes == 1 ? 255.0 : 4095.0;
    Frame f(300, 240, bytes);
    // Columns 0..199 a full stripe (160 DN at 8 bits), 200..299 fading to nothing by column 299.
    for (std::uint32_t c = 0; c < 300; ++c) {
      f.truth[c] = 60.0 + 0.4 * c + 2.0 * std::sin(0.07 * c);
      const double amp = (c < 200 ? 160.0 : 160.0 * (299 - c) / 99.0) * scale;
      for (std::uint32_t r = 0; r < f.h; ++r) {
        const double d = (static_cast<double>(r) - f.truth[c]) / 2.0;
        if (std::fabs(d) < 6) f.add(c, r, amp * std::exp(-0.5 * d * d), sat);
      }
    }
    light(f, bytes == 1 ? 30.0 : 224.0 + 640.0, 1.5 * scale, sat, 7);
    Extractor x(300);
    std::vector<op::LinePoint> out(300);
    op::LineConfig cfg = op::line_config_for(static_cast<std::uint32_t>(sat));
    ASSERT_TRUE(x.e->extract(f.image(), cfg, out.data()));
    double worst = 0;
    int valid_end = 0;
    for (std::uint32_t c = 0; c < 300; ++c) {
      if (c < 200) {
        EXPECT_TRUE(out[c].valid) << bytes << " " << c;
      }
      if (!out[c].valid) continue;
      worst = std::max(worst, std::fabs(out[c].row - f.truth[c]));
      valid_end += c >= 200;
    }
    EXPECT_LT(worst, 0.15) << bytes;
    // The end: valid while the stripe stands min_peak (40/255 of full scale) over the background.
    EXPECT_GT(valid_end, 60) << bytes;
    EXPECT_LT(valid_end, 80) << bytes;
    for (std::uint32_t c = 290; c < 300; ++c) EXPECT_FALSE(out[c].valid) << bytes << " " << c;
  }
}

// The noise gate: a peak min_peak over the background but fewer than k_sigma noise sigmas is no
// stripe (kLineLowContrast); k_sigma 0 turns the gate off. Off by one decimal of sigma either way.
TEST(LaserLine, APeakNotKSigmaOverTheColumnsNoiseIsInvalid) {
  Frame f(200, 200, 1);
  f.stripe([](std::uint32_t) { return 100.4; }, 100.0, 2.0, 255.0);
  light(f, 60.0, 8.0, 255.0, 3);  // sigma 8 DN (+ the gradient's spread): 6 sigmas is ~50 DN
  Extractor x(200);
  std::vector<op::LinePoint> out(200);
  op::LineConfig cfg;
  cfg.k_sigma = 40.0f;  // 320 DN: far more than the stripe's height
  ASSERT_TRUE(x.e->extract(f.image(), cfg, out.data()));
  for (std::uint32_t c = 0; c < 200; ++c) {
    EXPECT_FALSE(out[c].valid) << c;
    EXPECT_TRUE(out[c].flags & op::kLineLowContrast) << c;
    EXPECT_NEAR(out[c].background, 60.0, 10.0) << c;  // 16 samples of sigma 8 (+-6 gradient)
  }
  EXPECT_EQ(x.e->stats().low_contrast, 200u);
  cfg.k_sigma = 6.0f;
  ASSERT_TRUE(x.e->extract(f.image(), cfg, out.data()));
  for (std::uint32_t c = 0; c < 200; ++c) {
    EXPECT_TRUE(out[c].valid) << c;
    EXPECT_NEAR(out[c].row, 100.4, 1.2) << c;  // 10 sigmas: noise-limited, ~2 sigma / height px RMS
  }
  // A column of noise alone (no stripe): its brightest pixel is ~3-4 sigmas over the median.
  Frame n(200, 200, 1);
  light(n, 60.0, 8.0, 255.0, 4);
  ASSERT_TRUE(x.e->extract(n.image(), cfg, out.data()));
  for (std::uint32_t c = 0; c < 200; ++c) EXPECT_FALSE(out[c].valid) << c;  // min_peak 40 and 6 sigmas
  // The sigma gate alone (min_peak 1): a sigma from 5 x 16 samples is within ~20%, so a rare
  // column's noise passes 6 sigmas (1 of 200 here); none passes 8.
  cfg.min_peak = 1;
  ASSERT_TRUE(x.e->extract(n.image(), cfg, out.data()));
  int noise_valid = 0;
  for (std::uint32_t c = 0; c < 200; ++c) noise_valid += out[c].valid;
  EXPECT_LE(noise_valid, 2);
  cfg.k_sigma = 8.0f;
  ASSERT_TRUE(x.e->extract(n.image(), cfg, out.data()));
  for (std::uint32_t c = 0; c < 200; ++c) EXPECT_FALSE(out[c].valid) << c;
  cfg.k_sigma = 0.0f;
  ASSERT_TRUE(x.e->extract(n.image(), cfg, out.data()));
  int valid = 0;
  for (std::uint32_t c = 0; c < 200; ++c) valid += out[c].valid;
  EXPECT_EQ(valid, 200);  // without the gate every noise column is a "stripe"
}

// A flat top below saturation (a wide beam, a defocused stripe, quantisation): the derivative and
// Gaussian estimators centre it, not its first row. Measured before: br4 at the first maximum,
// 1.0-1.5 px off.
TEST(LaserLine, AFlatTopBelowSaturationIsCentredByEveryMethod) {
  Frame f(40, 80, 1);
  for (std::uint32_t c = 0; c < 40; ++c) {
    const std::uint32_t len = 2 + c % 4;  // 2..5 equal top rows
    const std::uint32_t first = 30 + c % 3;
    f.truth[c] = first + 0.5 * (len - 1);
    for (std::uint32_t r = 0; r < len; ++r) f.add(c, first + r, 180.0, 255.0);
    for (std::uint32_t k = 1; k <= 4; ++k) {
      const double v = 180.0 * std::exp(-0.5 * k * k / 2.25);
      f.add(c, first - k, v, 255.0);
      f.add(c, first + len - 1 + k, v, 255.0);
    }
  }
  Extractor x(40);
  std::vector<op::LinePoint> out(40);
  for (op::LineMethod m : {op::LineMethod::kCentreOfGravity, op::LineMethod::kBlaisRioux4, op::LineMethod::kGauss3}) {
    op::LineConfig cfg;
    cfg.method = m;
    ASSERT_TRUE(x.e->extract(f.image(), cfg, out.data()));
    for (std::uint32_t c = 0; c < 40; ++c) {
      ASSERT_TRUE(out[c].valid) << c;
      EXPECT_NEAR(out[c].row, f.truth[c], 0.05) << op::method_name(m) << " column " << c;
    }
  }
}
