// The calibrate/ room's measurements against scans built by hand, each expected value from the
// construction or from a hand calculation: the travel step between one sensor's lines (two sensors
// interleaved, a conveyor that delivers a position three times), and the range noise from second
// differences along a line (the 0.826 of a half-normal median).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>
#include <vector>

#include "seamstream/calibrate/calibration.hpp"
#include "test_util.hpp"

namespace ss = seamstream;
namespace cal = seamstream::calibrate;

namespace {

constexpr unsigned kTravelY = 1;

struct Calib {
  std::vector<unsigned char> mem;
  cal::Calibrator c;
  std::uint64_t nonfinite = 0;
  explicit Calib(std::uint32_t points) {
    ss::test::lay_out(c, mem, points);
    c.set_travel_axis(kTravelY);
  }
  // A line across the travel (along x, `spacing` apart) at travel position y, heights z(i).
  template <class Height>
  void line(std::uint32_t sensor, float y, std::uint32_t n, float spacing, Height z) {
    std::vector<ss::Point> pts(n);
    for (std::uint32_t i = 0; i < n; ++i) pts[i] = ss::Point{static_cast<float>(i) * spacing, y, z(i), 0.0f, i};
    ss::Scanline l;
    l.header.sensor_id = sensor;
    l.points = pts.data();
    l.count = n;
    ASSERT_EQ(c.take(l, n, &nonfinite), n);
  }
  cal::CalibResult derive() { return c.derive(cal::CalibRule{30.0f, 0.0f}); }
};

const auto flat = [](std::uint32_t) { return 0.0f; };

}  // namespace

TEST(Calibrator, TheTravelStepIsMeasuredBetweenLinesOfOneSensor) {
  // Two sensors, their lines interleaved, each advancing 1 mm a line; sensor 1 trails sensor 0 by
  // 0.3 mm of travel. The step is 1 mm (the construction); taken across sensors the advances
  // would alternate 0.3 and 0.7.
  Calib k(16384);
  for (std::uint32_t line = 0; line < 60; ++line) {
    k.line(0, static_cast<float>(line), 40, 0.2f, flat);
    k.line(1, static_cast<float>(line) + 0.3f, 40, 0.2f, flat);
  }
  const cal::CalibResult r = k.derive();
  EXPECT_NEAR(r.travel_step_mm, 1.0f, 1e-4f);
  EXPECT_NEAR(r.line_spacing_mm, 0.2f, 1e-5f);
  // The cell holds 30 points of 0.2 x 1 mm each (the rule's spacing x step).
  EXPECT_NEAR(r.cell_mm, std::sqrt(30.0f * 0.2f * 1.0f), 1e-4f);
}

TEST(Calibrator, ALineDeliveredAgainAtTheSamePositionIsNotAStep) {
  // A conveyor triggered three times a position: every third line advances 0.5 mm, the others by
  // nothing. The step is 0.5 mm; counting the repeats as steps of 0 would make the median 0.
  Calib k(16384);
  for (std::uint32_t line = 0; line < 90; ++line) k.line(0, 0.5f * static_cast<float>(line / 3), 40, 0.2f, flat);
  EXPECT_NEAR(k.derive().travel_step_mm, 0.5f, 1e-5f);
}

TEST(Calibrator, RangeNoiseIsTheMedianSecondDifferenceOver0826) {
  // A plane with Gaussian noise of sigma along z. The second difference e = z1 - (z0 + z2) / 2 is
  // Gaussian with variance (1 + 1/4 + 1/4) sigma^2 = 1.5 sigma^2, so the median of |e| is
  // 0.6745 x sqrt(1.5) sigma = 0.826 sigma (0.6745: the normal quartile). The calibrator divides
  // by 0.826; its 4096 samples put the median's standard error at 1.8% of it (1 / (2 f(m) sqrt(n))
  // for the half-normal density f at its median), so 6% is over three of them. Three seeds.
  for (unsigned seed : {1u, 2u, 3u}) {
    SCOPED_TRACE(seed);
    const float sigma = 0.05f;
    std::mt19937 gen(seed);
    std::normal_distribution<float> noise(0.0f, sigma);
    Calib k(16384);
    for (std::uint32_t line = 0; line < 60; ++line) k.line(0, 0.5f * static_cast<float>(line), 100, 0.25f, [&](std::uint32_t) { return noise(gen); });
    const float got = k.derive().noise_mm;
    std::printf("seed %u: noise %.4f mm for sigma %.4f (%+.1f%%)\n", seed, static_cast<double>(got), static_cast<double>(sigma),
                100.0 * static_cast<double>(got / sigma - 1.0f));
    EXPECT_NEAR(got, sigma, 0.06f * sigma);
  }
}
