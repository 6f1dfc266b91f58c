// Paper 002's feature points over scan neighbourhoods (feature/feature_scan.hpp) and Mode::kFeature.
// Expected values come from the geometry the tests build: a plane's boundary is its edge, a roof's
// crease its valley-ridge line, a cylinder's curvature 1 / radius.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <set>
#include <vector>

#include "seamstream/classify/curvature.hpp"
#include "seamstream/drivers/cloud_io.hpp"
#include "seamstream/feature/feature_scan.hpp"
#include "seamstream/host/harness.hpp"
#include "seamstream/simplifier.hpp"
#include "test_util.hpp"

namespace ss = seamstream;
namespace sf = seamstream::feature;

namespace {

// A FeatureScan in its own arena.
struct Scan {
  std::vector<unsigned char> mem;
  sf::FeatureScan fs;
  Scan(std::uint32_t line_points, std::uint32_t rings, std::uint32_t max_q, sf::Source src, const sf::Rule& rule = {}) {
    ss::test::lay_out(fs, mem, line_points, rings, max_q, src);
    fs.init(rule, src);
  }
};

// Points released so far with their feature flag (by tag), and the order lines came out in.
struct Sink {
  std::vector<ss::Point> pts;
  std::vector<bool> feature;
  std::vector<std::uint32_t> first_tags;  // the tag of each released line's first point
  void take(const sf::Released& r) {
    for (std::uint32_t i = 0; i < r.n; ++i) {
      pts.push_back(r.pts[i]);
      feature.push_back(i < r.features);
    }
  }
  void drain(sf::FeatureScan& fs) {
    for (sf::Released r; (r = fs.drain()).n != 0;) take(r);
  }
  bool is_feature(std::uint32_t tag) const {
    for (std::size_t i = 0; i < pts.size(); ++i)
      if (pts[i].tag == tag) return feature[i];
    return false;
  }
};

constexpr std::uint32_t tag_of(std::uint32_t line, std::uint32_t i) { return line * 1000u + i; }

// Lines along y at x = line * step, points spacing apart, height z(x, y).
template <class Height>
void push_grid(sf::FeatureScan& fs, Sink& sink, std::uint32_t lines, std::uint32_t per_line, float step, float spacing,
               Height z, std::uint32_t sensor = 0, float y0 = 0.0f) {
  std::vector<ss::Point> line(per_line);
  std::uint64_t nonfinite = 0;
  for (std::uint32_t l = 0; l < lines; ++l) {
    for (std::uint32_t i = 0; i < per_line; ++i) {
      const float x = static_cast<float>(l) * step, y = y0 + (static_cast<float>(i) - 0.5f * static_cast<float>(per_line)) * spacing;
      line[i] = ss::Point{x, y, z(x, y), 0.0f, tag_of(l, i)};
    }
    sink.take(fs.push(sensor, line.data(), line.size(), &nonfinite));
  }
}

TEST(FeatureCurvature, LargerPrincipalCurvatureMatchesTheSurface) {
  // Cylinder of radius 20 (k1 = 1/20, k2 = 0), sphere of radius 10 (1/10), saddle z = (x^2 - y^2)/2
  // (principal curvatures +-1 at the origin): |H| + sqrt(H^2 - K).
  auto fit = [](auto surf) {
    std::vector<ss::Point> pts;
    for (int i = -3; i <= 3; ++i)
      for (int j = -3; j <= 3; ++j) {
        const float x = 0.05f * static_cast<float>(i), y = 0.05f * static_cast<float>(j);
        pts.push_back(ss::Point{x, y, surf(x, y), 0, 0});
      }
    return ss::fit_mean_curvature(pts.data(), pts.size(), 24);
  };
  const auto cyl = fit([](float x, float) { return 20.0f - std::sqrt(400.0f - x * x); });
  ASSERT_TRUE(cyl.valid);
  EXPECT_NEAR(cyl.max_curvature, 1.0f / 20.0f, 0.002f);
  EXPECT_NEAR(cyl.mean_curvature, 0.5f / 20.0f, 0.001f);
  const auto sph = fit([](float x, float y) { return 10.0f - std::sqrt(100.0f - x * x - y * y); });
  ASSERT_TRUE(sph.valid);
  EXPECT_NEAR(sph.max_curvature, 0.1f, 0.004f);
  const auto sad = fit([](float x, float y) { return 0.5f * (x * x - y * y); });
  ASSERT_TRUE(sad.valid);
  EXPECT_NEAR(sad.max_curvature, 1.0f, 0.02f);
  EXPECT_NEAR(sad.mean_curvature, 0.0f, 0.01f);
}

TEST(FeatureScan, APlaneHasEdgesOnItsBoundaryOnly) {
  Scan s(64, 1, 2, sf::Source::kScanlines);
  s.fs.set_scale(1.0f, 0.5f, 0.5f);  // stride 1, line stride round(0.75 x 1 / 0.5) = 2
  EXPECT_EQ(s.fs.stride(), 1u);
  EXPECT_EQ(s.fs.line_stride(), 2u);
  Sink k;
  const std::uint32_t lines = 30, per = 40;
  push_grid(s.fs, k, lines, per, 0.5f, 0.5f, [](float, float) { return 0.0f; });
  k.drain(s.fs);
  ASSERT_EQ(k.pts.size(), std::size_t{lines} * per);  // everything comes out, once
  std::size_t wrong = 0;
  for (std::uint32_t l = 0; l < lines; ++l)
    for (std::uint32_t i = 0; i < per; ++i) {
      const bool boundary = l == 0 || l == lines - 1 || i == 0 || i == per - 1;
      wrong += k.is_feature(tag_of(l, i)) != boundary;
    }
  EXPECT_EQ(wrong, 0u);
  EXPECT_EQ(s.fs.counts().edge, std::uint64_t{2 * per + 2 * (lines - 2)});
  EXPECT_EQ(s.fs.counts().ridge, 0u);
  EXPECT_EQ(s.fs.held(), 0u);
}

TEST(FeatureScan, ARoofsCreaseIsItsValleyRidgeLineAndItsFlanksArePotential) {
  // z = -0.5 |y|: a crease along x at y = 0. Fits reaching over it read a large curvature; the
  // flanks beyond the reach are planes, and a potential point is a neighbour of a valley-ridge
  // point, so nothing lies beyond twice the reach.
  sf::Rule rule;
  rule.edge_sigma = 1000.0f;  // this test is about the other two tests
  Scan s(128, 1, 2, sf::Source::kScanlines, rule);
  const float reach = 1.0f, spacing = 0.25f;
  s.fs.set_scale(reach, spacing, 0.5f);
  Sink k;
  const std::uint32_t lines = 40, per = 81;
  push_grid(s.fs, k, lines, per, 0.5f, spacing, [](float, float y) { return -0.5f * std::fabs(y); });
  k.drain(s.fs);
  ASSERT_EQ(k.pts.size(), std::size_t{lines} * per);
  std::size_t crease = 0, crease_marked = 0, far_marked = 0;
  for (std::size_t i = 0; i < k.pts.size(); ++i) {
    const float ay = std::fabs(k.pts[i].y_mm);
    if (ay < 0.01f) {
      ++crease;
      crease_marked += k.feature[i];
    }
    if (ay > 2.0f * reach + 0.01f) far_marked += k.feature[i];
  }
  EXPECT_EQ(crease_marked, crease);
  EXPECT_EQ(far_marked, 0u);
  EXPECT_GT(s.fs.counts().ridge, 0u);
  EXPECT_GT(s.fs.counts().potential, 0u);
}

// The reach rule (Simplifier: reach = sqrt(3 x kNoiseCurvature x sigma / feature curvature)): on a
// plane with Gaussian range noise and the simulator's sampling (0.17 mm along a line, 0.25 mm
// lines), the fit's |k| reads kNoiseCurvature sigma / R^2 at its median (9: measured on the
// simulator's plates, a third of the feature curvature), and about 13 sigma / R^2 at its mean
// (its tail), which this checks: measured 13.2.
TEST(FeatureScan, AtTheDerivedReachNoiseReadsAThirdOfTheFeatureCurvature) {
  const float sigma = 0.02f, kappa = 0.05f, spacing = 0.17f, step = 0.25f;
  const float reach = std::sqrt(3.0f * sf::kNoiseCurvature * sigma / kappa);
  Scan s(1024, 1, 4, sf::Source::kScanlines);
  s.fs.set_scale(reach, spacing, step);
  ss::Rng rng(11);
  Sink k;
  push_grid(s.fs, k, 200, 400, step, spacing, [&](float, float) { return sigma * static_cast<float>(rng.normal()); });
  k.drain(s.fs);
  const double c = static_cast<double>(s.fs.mean_curvature()) * static_cast<double>(reach * reach) / static_cast<double>(sigma);
  std::printf("reach %.2f mm, stride %u, line stride %u: mean |k| = %.1f sigma / R^2\n", static_cast<double>(reach),
              s.fs.stride(), s.fs.line_stride(), c);
  EXPECT_GT(c, 11.5);
  EXPECT_LT(c, 15.0);
}

TEST(FeatureScan, NoPotentialPointWhenTheShareMustExceedOne) {
  // A roof's crease across the lines and one along a line (where the flank points q lines away
  // are above the mean gradient of every valley-ridge point they neighbour: g = U).
  for (const bool along : {false, true}) {
    SCOPED_TRACE(along ? "crease along a line" : "crease across the lines");
    sf::Rule rule;
    rule.potential_share = 1.0f;  // g > U never holds
    Scan s(128, 1, 2, sf::Source::kScanlines, rule);
    s.fs.set_scale(1.0f, 0.25f, 0.5f);
    Sink k;
    push_grid(s.fs, k, 30, 81, 0.5f, 0.25f, [&](float x, float y) { return -0.5f * std::fabs(along ? x - 7.5f : y); });
    k.drain(s.fs);
    EXPECT_GT(s.fs.counts().ridge, 0u);
    EXPECT_EQ(s.fs.counts().potential, 0u);
  }
}

TEST(FeatureScan, LinesFartherApartThanTheReachAreStillNeighbours) {
  // Reach 1 mm, lines 3 mm apart (q = 1): the fit takes s and 2s along the line (stride 2) and
  // three points of each adjacent line, 3 mm off whatever the reach. By hand on a 12 x 40 plane:
  // every point of an inner line has 2 + 2 x 2 or more; on the first and last lines the two
  // points at each end have 2 along the line and 2 on their one neighbour line, under the fit's
  // 5: 8 points without a fit. Gated at twice the reach, no point would have more than 4.
  Scan s(64, 1, 2, sf::Source::kScanlines);
  s.fs.set_scale(1.0f, 0.25f, 3.0f);
  ASSERT_EQ(s.fs.stride(), 2u);
  ASSERT_EQ(s.fs.line_stride(), 1u);
  Sink k;
  push_grid(s.fs, k, 12, 40, 3.0f, 0.25f, [](float, float) { return 0.0f; });
  k.drain(s.fs);
  EXPECT_EQ(k.pts.size(), 480u);
  EXPECT_EQ(s.fs.counts().no_fit, 8u);
  EXPECT_EQ(s.fs.counts().scored, 480u);
}

TEST(FeatureScan, LinesLeaveThreeLineStridesLateInOrderAndNothingIsLost) {
  Scan s(16, 1, 3, sf::Source::kScanlines);
  s.fs.set_scale(1.5f, 1.0f, 0.5f);  // q = round(0.75 x 1.5 / 0.5) = 2 (under the budget's 3)
  ASSERT_EQ(s.fs.line_stride(), 2u);
  std::vector<ss::Point> line(8);
  std::uint64_t nonfinite = 0;
  std::vector<std::uint32_t> order;
  for (std::uint32_t l = 0; l < 10; ++l) {
    for (std::uint32_t i = 0; i < 8; ++i)
      line[i] = ss::Point{0.5f * static_cast<float>(l), static_cast<float>(i), 0.0f, 0.0f, tag_of(l, i)};
    line[3].y_mm = std::nanf("");  // one non-finite point a line: counted, not taken
    const sf::Released r = s.fs.push(0, line.data(), line.size(), &nonfinite);
    if (l < 6) EXPECT_EQ(r.n, 0u) << l;  // line l leaves when line l + 3q = l + 6 arrives
    else {
      ASSERT_EQ(r.n, 7u);
      order.push_back(r.pts[0].tag / 1000u);
    }
  }
  EXPECT_EQ(nonfinite, 10u);
  EXPECT_EQ(s.fs.held(), 6u * 7u);
  for (sf::Released r; (r = s.fs.drain()).n != 0;) order.push_back(r.pts[0].tag / 1000u);
  EXPECT_EQ(s.fs.held(), 0u);
  ASSERT_EQ(order.size(), 10u);
  for (std::uint32_t l = 0; l < 10; ++l) EXPECT_EQ(order[l], l);
}

TEST(FeatureScan, InterleavedSensorsKeepTheirOwnNeighbours) {
  // Two plates 1 m apart, their lines pushed alternately. On rings of their own each is a plane
  // with edges on its boundary only; on one shared ring a line's neighbour lines are the other
  // plate's, too far to count: the plates fall apart into lines (no fits, boundaries missed).
  for (const std::uint32_t rings : {2u, 1u}) {
    Scan s(64, rings, 1, sf::Source::kScanlines);
    s.fs.set_scale(0.6f, 0.5f, 0.5f);
    Sink k;
    std::vector<ss::Point> line(30);
    std::uint64_t nonfinite = 0;
    for (std::uint32_t l = 0; l < 40; ++l)
      for (std::uint32_t sensor = 0; sensor < 2; ++sensor) {
        for (std::uint32_t i = 0; i < 30; ++i)
          line[i] = ss::Point{0.5f * static_cast<float>(l), 1000.0f * static_cast<float>(sensor) + 0.5f * static_cast<float>(i),
                              0.0f, 0.0f, tag_of(l, i)};
        k.take(s.fs.push(sensor, line.data(), line.size(), &nonfinite));
      }
    k.drain(s.fs);
    ASSERT_EQ(k.pts.size(), 2u * 40u * 30u);
    const std::uint64_t boundary = 2u * (2u * 30u + 2u * 38u);
    if (rings == 2) {
      EXPECT_EQ(s.fs.counts().edge, boundary);
      EXPECT_LT(s.fs.counts().no_fit, 20u);  // the corners
    } else {
      EXPECT_LT(s.fs.counts().edge, boundary);
      EXPECT_EQ(s.fs.counts().no_fit, 2u * 40u * 30u);
    }
  }
}

TEST(FeatureScan, AGridOverSlicesFindsTheCreaseOfAnUnorderedCloud) {
  // The roof again, as an unordered cloud (points shuffled within each slice) cut into 1 mm slices:
  // no scanline order to lean on.
  sf::Rule rule;
  rule.edge_sigma = 1000.0f;
  Scan s(4096, 1, 1, sf::Source::kGrid, rule);
  s.fs.set_scale(1.0f, 0.0f, 0.0f);
  Sink k;
  ss::Rng rng(7);
  std::uint64_t nonfinite = 0;
  std::uint32_t tag = 0;
  for (int slice = 0; slice < 20; ++slice) {
    std::vector<ss::Point> pts;
    for (int n = 0; n < 600; ++n) {
      const float x = static_cast<float>(slice) + static_cast<float>(rng.uniform());
      const float y = -6.0f + 12.0f * static_cast<float>(rng.uniform());
      pts.push_back(ss::Point{x, y, -0.5f * std::fabs(y), 0.0f, tag++});
    }
    k.take(s.fs.push(0, pts.data(), pts.size(), &nonfinite));
  }
  k.drain(s.fs);
  ASSERT_EQ(k.pts.size(), 20u * 600u);
  std::size_t near = 0, near_marked = 0, far_marked = 0, far = 0;
  for (std::size_t i = 0; i < k.pts.size(); ++i) {
    const float ay = std::fabs(k.pts[i].y_mm);
    if (ay < 0.1f) {
      ++near;
      near_marked += k.feature[i];
    }
    if (ay > 1.5f) {
      ++far;
      far_marked += k.feature[i];
    }
  }
  EXPECT_GT(static_cast<double>(near_marked), 0.8 * static_cast<double>(near));
  EXPECT_LT(static_cast<double>(far_marked), 0.02 * static_cast<double>(far));
}

// -- Mode::kFeature in the stage ------------------------------------------------------------------

TEST(FeatureMode, KeepsEveryFeaturePointWithoutATargetAndTheCountersAddUp) {
  ss::SimConfig sc = ss::test::short_sim(60.0f);
  const ss::test::Scan scan = ss::test::make_scan(sc);
  ss::Config cfg;
  cfg.mode = ss::Mode::kFeature;
  cfg.flat_keep = 0.1f;
  std::string err;
  auto h = ss::Harness::make(cfg, ss::budget_for_sim(sc), &err);
  ASSERT_TRUE(h) << err;
  for (const auto& l : scan.lines) ASSERT_EQ(h->stage().push(l), ss::Status::kOk);
  ASSERT_EQ(h->stage().flush(), ss::Status::kOk);
  const ss::Stats& st = h->stage().stats();
  EXPECT_TRUE(st.balanced());
  EXPECT_EQ(st.live_points, 0u);
  EXPECT_TRUE(h->stage().self_check());
  const std::uint64_t features = st.features_edge + st.features_ridge + st.features_potential;
  EXPECT_GT(features, 0u);
  EXPECT_EQ(st.kept_steep, features);  // feature cells keep every one
  EXPECT_EQ(h->stage().derived().feature_source, 0u);
  EXPECT_GT(h->stage().derived().feature_stride, 0u);
}

TEST(FeatureMode, MeetsTheTargetKeepRate) {
  ss::SimConfig sc = ss::test::short_sim(80.0f);
  const auto r = ss::run_method_on_sim(sc, ss::Mode::kFeature, 0.15f, false);
  EXPECT_NEAR(r.reduction_rate, 0.15, 0.01);
  EXPECT_TRUE(r.stats.balanced());
  ss::Mode m;
  ASSERT_TRUE(ss::parse_mode("feature", &m));
  EXPECT_EQ(m, ss::Mode::kFeature);
}

// A real stereo scan (PCL's mug, rows as scanlines, travel along y as the CLI detects it): rows of
// a camera frame are not straight across travel, and a row's feature points need not reach as far
// back as the rest of it. The front must follow the whole row: placed from its feature points
// alone, it ran ahead and 832 points came in late.
TEST(FeatureMode, ARealStereoScanLosesNothingLate) {
  std::string err;
  auto r = ss::io::CloudReader::open((std::filesystem::path(SEAMSTREAM_TEST_DATA) / "table_scene_mug_stereo_textured.pcd").string(), &err);
  ASSERT_TRUE(r) << err;
  const std::size_t w = r->info().width;
  ss::Config cfg;
  cfg.mode = ss::Mode::kFeature;
  cfg.travel_axis = 1;
  cfg.target_keep = 0.2f;
  ss::Budget bud;
  bud.max_scanline = static_cast<std::uint32_t>(w);
  auto h = ss::Harness::make(cfg, bud, &err);
  ASSERT_TRUE(h) << err;
  std::vector<ss::Point> row(w);
  std::vector<unsigned char> ex(w * std::max<std::size_t>(r->info().extras_stride, 1));
  for (long n; (n = r->read(row.data(), ex.data(), w, &err)) > 0;) {
    for (auto& p : row) {
      p.x_mm *= 1000.0f;
      p.y_mm *= 1000.0f;
      p.z_mm *= 1000.0f;
    }
    ss::Scanline l;
    l.points = row.data();
    l.count = static_cast<std::size_t>(n);
    ASSERT_EQ(h->stage().push(l), ss::Status::kOk);
  }
  ASSERT_EQ(h->stage().flush(), ss::Status::kOk);
  const ss::Stats& st = h->stage().stats();
  EXPECT_EQ(st.points_in, 307200u);
  EXPECT_EQ(st.rejected_late, 0u);
  EXPECT_EQ(st.rejected_outside, 0u);
  EXPECT_TRUE(st.balanced());
  EXPECT_GT(st.features_edge + st.features_ridge + st.features_potential, 0u);
}

}  // namespace
