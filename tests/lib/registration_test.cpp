// Registration (host/registration.hpp) against expectations from outside the code: transforms the
// test itself applies, features worked out by hand, invariances that follow from the definitions,
// a cube's known corners. (Against PCL's ICP: tests/cli/cli_test.cpp, Cli.RegisterIcpAgreesWithPcl.)
#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "seamstream/core/rng.hpp"
#include "seamstream/host/registration.hpp"
#include "test_util.hpp"

namespace reg = seamstream::reg;
using seamstream::Point;

namespace {

constexpr double kPi = 3.14159265358979323846;

// A random rigid transform: a turn of up to max_deg about a random axis through `centre`, then a
// move of up to max_mm (the 30 degrees and 50 mm).
reg::Transform random_transform(seamstream::Rng& rng, double max_deg, double max_mm, const Eigen::Vector3d& centre) {
  Eigen::Vector3d axis(rng.normal(), rng.normal(), rng.normal());
  axis.normalize();
  // Half to all of the largest turn, either way: the hard end of the range.
  const double angle = (rng.uniform_d() < 0.5 ? -1 : 1) * (0.5 + 0.5 * rng.uniform_d()) * max_deg * kPi / 180.0;
  Eigen::Vector3d move(rng.normal(), rng.normal(), rng.normal());
  move *= max_mm * rng.uniform_d() / move.norm();
  reg::Transform t = reg::Transform::Identity();
  const Eigen::Matrix3d r = Eigen::AngleAxisd(angle, axis).toRotationMatrix();
  t.topLeftCorner<3, 3>() = r;
  t.topRightCorner<3, 1>() = centre - r * centre + move;
  return t;
}

std::vector<Point> moved(const std::vector<Point>& pts, const reg::Transform& t) {
  std::vector<Point> out;
  out.reserve(pts.size());
  for (const Point& p : pts) out.push_back(reg::apply(t, p));
  return out;
}

// How far `found` (SOURCE onto TARGET) is from undoing `applied` (TARGET to SOURCE): the angle of
// found * applied in degrees and the largest displacement it gives a point of the cloud.
struct Error {
  double deg, mm;
};
Error error_of(const reg::Transform& found, const reg::Transform& applied, const std::vector<Point>& cloud) {
  const reg::Transform e = found * applied;
  double mm = 0;
  for (std::size_t i = 0; i < cloud.size(); i += 97) {
    const Point q = reg::apply(e, cloud[i]);
    mm = std::max(mm, double(std::hypot(q.x_mm - cloud[i].x_mm, q.y_mm - cloud[i].y_mm, q.z_mm - cloud[i].z_mm)));
  }
  return {reg::rotation_deg(e), mm};
}

Eigen::Vector3d centroid(const std::vector<Point>& pts) {
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  for (const Point& p : pts) c += Eigen::Vector3d(p.x_mm, p.y_mm, p.z_mm);
  return c / double(pts.size());
}

std::vector<Point> finite(const std::vector<Point>& in) {
  std::vector<Point> out;
  for (const Point& p : in)
    if (seamstream::is_finite(p)) out.push_back(p);  // a dropout keeps its x
  return out;
}

// A tacked T-joint before welding (an open joint, tack welds 130 mm apart), small enough for the
// sanitizer build: 2 mm between profiles, 200 points a profile and sensor.
seamstream::SimConfig tacked(float noise, std::uint64_t seed) {
  seamstream::SimConfig sc;
  sc.length_mm = 300;
  sc.travel_step_mm = 2.0f;
  sc.points_per_profile = 200;
  sc.weld_leg_mm = 0;
  sc.tack_every_mm = 130;
  sc.tack_length_mm = 15;
  sc.tack_leg_mm = 9;
  sc.range_noise_mm = noise;
  sc.dropout = noise > 0 ? 0.01f : 0.0f;
  sc.outlier = noise > 0 ? 0.001f : 0.0f;
  sc.seed = seed;
  return sc;
}

}  // namespace

TEST(Registration, RigidFitRecoversATransformBuiltByHand) {
  // A quarter turn about z and a move (1, 2, 3): x -> y, y -> -x.
  const std::vector<Eigen::Vector3d> src = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}, {1, 1, 1}, {2, -1, 0.5}};
  std::vector<Eigen::Vector3d> dst;
  for (const auto& p : src) dst.push_back({-p.y() + 1, p.x() + 2, p.z() + 3});
  const reg::Transform t = reg::rigid_fit(src, dst);
  reg::Transform want;
  want << 0, -1, 0, 1, 1, 0, 0, 2, 0, 0, 1, 3, 0, 0, 0, 1;
  EXPECT_LT((t - want).cwiseAbs().maxCoeff(), 1e-12) << t;
  // A mirror image has no rotation onto it: the fit stays a rotation (determinant +1).
  std::vector<Eigen::Vector3d> mirror;
  for (const auto& p : src) mirror.push_back({p.x(), p.y(), -p.z()});
  const reg::Transform m = reg::rigid_fit(src, mirror);
  const double det = m.topLeftCorner<3, 3>().determinant();
  EXPECT_NEAR(det, 1.0, 1e-12);
}

TEST(Registration, PairFeaturesAsWorkedOutByHand) {
  // p1 = 0 with n1 = z; p2 = (1, 0, 0) with n2 = (0.6, 0, 0.8). n2 is the more parallel to the line,
  // so p2 is the source, d = (-1, 0, 0); u = -n2 (so u.d >= 0), n_t = -n1 (agreeing with u);
  // v = d x u = (0, -1, 0) after normalising, w = u x v = (-0.8, 0, 0.6):
  // theta = atan2(w.n_t, u.n_t) = atan2(-0.6, 0.8), alpha = v.n_t = 0, phi = u.d = 0.6, distance 1.
  float f[4];
  reg::pair_features({0, 0, 0}, {0, 0, 1}, {1, 0, 0}, {0.6f, 0, 0.8f}, f);
  EXPECT_NEAR(f[0], std::atan2(-0.6, 0.8), 1e-6);
  EXPECT_NEAR(f[1], 0.0, 1e-6);
  EXPECT_NEAR(f[2], 0.6, 1e-6);
  EXPECT_NEAR(f[3], 1.0, 1e-6);
  // Either normal's sign, and the order of the two points, change nothing.
  for (float s1 : {1.0f, -1.0f})
    for (float s2 : {1.0f, -1.0f}) {
      float g[4], h[4];
      reg::pair_features({0, 0, 0}, {0, 0, s1}, {1, 0, 0}, Eigen::Vector3f(0.6f, 0, 0.8f) * s2, g);
      reg::pair_features({1, 0, 0}, Eigen::Vector3f(0.6f, 0, 0.8f) * s2, {0, 0, 0}, {0, 0, s1}, h);
      for (int k = 0; k < 4; ++k) {
        EXPECT_NEAR(g[k], f[k], 1e-6) << k;
        EXPECT_NEAR(h[k], f[k], 1e-6) << k;
      }
    }
}

TEST(Registration, FpfhIsTheSameAfterATurnAndWithTheNormalsFlipped) {
  const auto scan = finite(seamstream::test::make_scan(tacked(0, 3)).points);
  std::vector<Point> pts;
  for (std::size_t i = 0; i < scan.size(); i += 7) pts.push_back(scan[i]);
  seamstream::Rng rng(5);
  const reg::Transform t = random_transform(rng, 30, 50, centroid(pts));
  const std::vector<Point> turned = moved(pts, t);
  auto n = reg::normals(pts, 10), nt = reg::normals(turned, 10);
  for (std::size_t i = 0; i < nt.size(); i += 2) nt[i] = -nt[i];  // every other normal the other way
  std::vector<std::uint32_t> at;
  for (std::uint32_t i = 0; i < pts.size(); i += 53) at.push_back(i);
  const auto a = reg::fpfh(pts, n, 12.0, at), b = reg::fpfh(turned, nt, 12.0, at);
  double worst = 0, total = 0;
  for (std::size_t i = 0; i < at.size(); ++i)
    for (std::size_t k = 0; k < 33; ++k) {
      worst = std::max(worst, double(std::fabs(a[i][k] - b[i][k])));
      total += a[i][k];
    }
  // Three sub-histograms of 100 each, SPFH and weighted sum: 200 a sub-histogram, 600 a point.
  EXPECT_NEAR(total / double(at.size()), 600.0, 1e-2);
  // A turn moves the points by float rounding only: at most a pair or two change bin.
  EXPECT_LT(worst, 2.0);
}

TEST(Registration, IssKeypointsSitOnTheCubesEdgesAndCorners) {
  // The surface of a 20 mm cube, points 0.5 mm apart: no keypoint may sit on a face away from
  // its edges, and every corner must have one near it.
  std::vector<Point> pts;
  for (int f = 0; f < 6; ++f)
    for (int i = 0; i <= 40; ++i)
      for (int j = 0; j <= 40; ++j) {
        const float u = 0.5f * float(i), v = 0.5f * float(j), w = (f & 1) ? 20.0f : 0.0f;
        Point p{0, 0, 0, 0, 0};
        if (f / 2 == 0) p = {w, u, v, 0, 0};
        else if (f / 2 == 1) p = {u, w, v, 0, 0};
        else p = {u, v, w, 0, 0};
        pts.push_back(p);
      }
  reg::IssParams ip;
  ip.salient_radius = 2.0;
  ip.nonmax_radius = 1.5;
  const auto keys = reg::iss_keypoints(pts, ip);
  ASSERT_FALSE(keys.empty());
  for (std::uint32_t k : keys) {
    const Point& p = pts[k];
    // Distance to the nearest edge: the second smallest of the distances to the six faces.
    float d[3];
    for (int a = 0; a < 3; ++a) {
      const float c = seamstream::coord(p, static_cast<unsigned>(a));
      d[a] = std::min(c, 20.0f - c);
    }
    std::sort(d, d + 3);
    EXPECT_LE(d[1], 2.0f) << p.x_mm << " " << p.y_mm << " " << p.z_mm;
  }
  for (int c = 0; c < 8; ++c) {
    const float cx = (c & 1) ? 20.0f : 0.0f, cy = (c & 2) ? 20.0f : 0.0f, cz = (c & 4) ? 20.0f : 0.0f;
    double best = 1e9;
    for (std::uint32_t k : keys) best = std::min(best, double(std::hypot(pts[k].x_mm - cx, pts[k].y_mm - cy, pts[k].z_mm - cz)));
    EXPECT_LE(best, 3.0) << "corner " << c;
  }
}

// SAC-IA stops scoring a hypothesis once it cannot be kept: the same hypotheses, to the bit, as
// scoring every one to the end.
TEST(Registration, SacIaPruningKeepsExactlyWhatFullScoringKeeps) {
  const auto scan = finite(seamstream::test::make_scan(tacked(0.02f, 3)).points);
  std::vector<Point> tgt;
  for (std::size_t i = 0; i < scan.size(); i += 29) tgt.push_back(scan[i]);
  seamstream::Rng rng(9);
  const std::vector<Point> src = moved(tgt, random_transform(rng, 30, 50, centroid(tgt)));
  std::vector<std::uint32_t> keys, all;
  for (std::uint32_t i = 0; i < tgt.size(); ++i) all.push_back(i);
  const auto ft = reg::fpfh(tgt, reg::normals(tgt, 10), 8.0, all);
  // The source is the target moved, point for point: its descriptors are the target's, so of each
  // keypoint's 2 most similar target points one is its own (a good draw) and one is not (a bad one).
  std::vector<reg::Fpfh> fs;
  for (std::uint32_t i = 0; i < src.size(); i += 17) {
    keys.push_back(i);
    fs.push_back(ft[i]);
  }
  reg::SacIaParams p;
  p.min_sample_distance = 10.0;
  p.max_correspondence_distance = 2.0;
  p.k_correspondences = 2;
  p.max_iterations = 300;
  for (unsigned keep : {1u, 3u, 8u}) {
    p.keep = keep;
    p.prune = true;
    const auto pruned = reg::sac_ia(src, keys, fs, tgt, ft, src, p);
    p.prune = false;
    const auto full = reg::sac_ia(src, keys, fs, tgt, ft, src, p);
    ASSERT_EQ(pruned.size(), full.size()) << keep;
    ASSERT_EQ(full.size(), keep);
    EXPECT_LT(full[0].error, 0.01) << "the draw of three good pairs is among them";
    for (std::size_t i = 0; i < full.size(); ++i) {
      EXPECT_EQ(pruned[i].error, full[i].error) << keep << " " << i;
      EXPECT_TRUE(pruned[i].transform == full[i].transform) << keep << " " << i;
    }
  }
}

TEST(Registration, SacIaAndIcpUndoARandomTransformOfANoiseFreeScan) {
  const auto target = finite(seamstream::test::make_scan(tacked(0, 7)).points);
  seamstream::Rng rng(2026);
#if defined(SEAMSTREAM_RANGE_SUBSET)
  const int trials = 2;  // the sanitizer build: the first 2 (about 8 s a trial there; the release build runs 4)
#else
  const int trials = 4;
#endif
  for (int trial = 0; trial < trials; ++trial) {
    const reg::Transform t = random_transform(rng, 30, 50, centroid(target));
    const std::vector<Point> source = moved(target, t);
    reg::RegisterResult r;
    std::string err;
    ASSERT_TRUE(reg::register_clouds(source, target, {}, &r, &err)) << err;
    const Error e = error_of(r.transform, t, target);
    SCOPED_TRACE("trial " + std::to_string(trial) + ": turned " + std::to_string(reg::rotation_deg(t)) + " deg");
    std::printf("noise-free trial %d: turned %.1f deg: error %.2e deg, %.2e mm\n", trial, reg::rotation_deg(t), e.deg, e.mm);
    EXPECT_LE(e.deg, 0.01);
    EXPECT_LE(e.mm, 0.01);
    EXPECT_GT(r.fine.fitness, 0.99);
  }
}

TEST(Registration, ANoisyScanRegistersOntoTheNominalWithinTheNoise) {
  // SOURCE: another scan of the same plate, 0.05 mm range noise, dropouts and outliers, other
  // samples (another seed); TARGET: the noise-free scan.
  const auto target = finite(seamstream::test::make_scan(tacked(0, 7)).points);
  const auto scan = finite(seamstream::test::make_scan(tacked(0.05f, 23)).points);
  seamstream::Rng rng(11);
  for (int trial = 0; trial < 2; ++trial) {
    const reg::Transform t = random_transform(rng, 30, 50, centroid(scan));
    reg::RegisterResult r;
    std::string err;
    ASSERT_TRUE(reg::register_clouds(moved(scan, t), target, {}, &r, &err)) << err;
    const Error e = error_of(r.transform, t, scan);
    std::printf("noisy trial %d: turned %.1f deg: error %.2e deg, %.3f mm, rmse %.3f mm\n", trial, reg::rotation_deg(t), e.deg, e.mm,
                r.fine.rmse);
    EXPECT_LE(e.deg, 0.01) << trial;
    // Within the noise, as the issue asks: half the range noise's sigma (measured 0.011-0.014 mm).
    EXPECT_LE(e.mm, 0.025) << trial << ": the range noise is 0.05 mm, 1 sigma";
    EXPECT_NEAR(r.fine.rmse, 0.05, 0.01) << "the residual is the noise";
  }
}

// The same over 20 cases (1 in the sanitizer build): the turn of trial 1 above with SAC-IA seeds
// 1 to 10, and 10 other random turns with seeds of their own. The coarse stage's draws differ with
// the seed and with the compiler's rounding, so one lucky pair of trials proves nothing: clang 14
// at -O1 took the T-profile's flipped pose in trial 1 above (seed 1), 180 degrees off with an rmse
// of 0.37 mm.
TEST(Registration, ANoisyScanRegistersOverManyTurnsAndSeeds) {
  const auto target = finite(seamstream::test::make_scan(tacked(0, 7)).points);
  const auto scan = finite(seamstream::test::make_scan(tacked(0.05f, 23)).points);
  seamstream::Rng first(11);
  (void)random_transform(first, 30, 50, centroid(scan));
  const reg::Transform trial1 = random_transform(first, 30, 50, centroid(scan));
  seamstream::Rng rng(12);
  int bad = 0;
  for (int c = 0; c < 20; ++c) {
    const reg::Transform t = c < 10 ? trial1 : random_transform(rng, 30, 50, centroid(scan));
#if defined(SEAMSTREAM_RANGE_SUBSET)
    // The sanitizer build: one other turn (about 12 s a case there; the release build runs all 20). Case 0,
    // trial 1's turn with SAC-IA seed 1 (the case clang 14 flipped before the wider coarse reach), is
    // ANoisyScanRegistersOntoTheNominalWithinTheNoise's trial 1 exactly (the same clouds, turn and
    // seed), which the sanitizer build runs.
    if (c != 10) continue;
#endif
    reg::RegisterOptions o;
    o.seed = c < 10 ? std::uint64_t(c) + 1 : std::uint64_t(c) + 100;
    reg::RegisterResult r;
    std::string err;
    ASSERT_TRUE(reg::register_clouds(moved(scan, t), target, o, &r, &err)) << err;
    const Error e = error_of(r.transform, t, scan);
    const bool ok = e.deg <= 0.01 && e.mm <= 0.025 && std::fabs(r.fine.rmse - 0.05) <= 0.01;
    bad += ok ? 0 : 1;
    std::printf("noisy case %d (seed %llu): turned %.1f deg: error %.2e deg, %.3f mm, rmse %.3f mm, %u poses probed%s\n", c,
                static_cast<unsigned long long>(o.seed), reg::rotation_deg(t), e.deg, e.mm, r.fine.rmse, r.hypotheses, ok ? "" : "  FAIL");
    EXPECT_LE(e.deg, 0.01) << c;
    EXPECT_LE(e.mm, 0.025) << c;
    EXPECT_NEAR(r.fine.rmse, 0.05, 0.01) << c;
  }
  EXPECT_EQ(bad, 0);
}

// ICP alone (no coarse stage) on the full-resolution clouds, as the nearby-pose tests run it.
static reg::RegisterOptions nearby_icp(reg::Method m) {
  reg::RegisterOptions o;
  o.method = m;
  o.fine_leaf = 0;
  o.max_distance = 10;
  o.max_iterations = 300;
  return o;
}

TEST(Registration, IcpFromNearbyConvergesBothWays) {
  const auto target = finite(seamstream::test::make_scan(tacked(0, 7)).points);
  seamstream::Rng rng(4);
  const reg::Transform t = random_transform(rng, 2, 3, centroid(target));
  for (reg::Method m : {reg::Method::kIcp, reg::Method::kPointToPlane}) {
    const reg::RegisterOptions o = nearby_icp(m);
    reg::RegisterResult r;
    std::string err;
    ASSERT_TRUE(reg::register_clouds(moved(target, t), target, o, &r, &err)) << err;
    const Error e = error_of(r.transform, t, target);
    std::printf("method %d from %.2f deg: error %.2e deg, %.2e mm in %u iterations\n", int(m), reg::rotation_deg(t), e.deg, e.mm,
                r.fine.iterations);
    EXPECT_LE(e.deg, 0.01) << int(m);
    EXPECT_LE(e.mm, 0.01) << int(m);
  }
}

// Both ICP forms from 20 random nearby poses (2 in the sanitizer build; up to 2 degrees and 3 mm,
// as above): point to point on a plate sampled on a grid has a fixed point a profile step (2 mm)
// along the plate, and from the test above clang 14 at -O1 ended in it (1.99 mm off, steps of
// 1e-17 rad: converged).
TEST(Registration, IcpFromNearbyConvergesFromManyPoses) {
  const auto target = finite(seamstream::test::make_scan(tacked(0, 7)).points);
  seamstream::Rng rng(40);
  int bad = 0;
  for (int trial = 0; trial < 20; ++trial) {
    const reg::Transform t = random_transform(rng, 2, 3, centroid(target));
#if defined(SEAMSTREAM_RANGE_SUBSET)
    if (trial >= 2) break;  // the sanitizer build: the first 2, each both ways (the release build runs all 20)
#endif
    const std::vector<Point> source = moved(target, t);
    for (reg::Method m : {reg::Method::kIcp, reg::Method::kPointToPlane}) {
      const reg::RegisterOptions o = nearby_icp(m);
      reg::RegisterResult r;
      std::string err;
      ASSERT_TRUE(reg::register_clouds(source, target, o, &r, &err)) << err;
      const Error e = error_of(r.transform, t, target);
      const bool ok = e.deg <= 0.01 && e.mm <= 0.01;
      bad += ok ? 0 : 1;
      std::printf("pose %d method %d from %.2f deg: error %.2e deg, %.2e mm in %u iterations%s\n", trial, int(m), reg::rotation_deg(t),
                  e.deg, e.mm, r.fine.iterations, ok ? "" : "  FAIL");
      EXPECT_LE(e.deg, 0.01) << trial << " method " << int(m);
      EXPECT_LE(e.mm, 0.01) << trial << " method " << int(m);
    }
  }
  EXPECT_EQ(bad, 0);
}

TEST(Registration, AnExtrusionSaysWhichWayItSlides) {
  // No tacks, no warp: the plate is the same all along x, its planes fix nothing along it, and
  // point to plane says so; the two clouds span the same length, so their ends place it.
  seamstream::SimConfig sc = tacked(0, 7);
  sc.tack_every_mm = 0;
  sc.warp_mm = 0;
  const auto target = finite(seamstream::test::make_scan(sc).points);
  reg::Transform t = reg::Transform::Identity();
  t(0, 3) = 7.0;  // 7 mm along the plate
  t(1, 3) = 0.5;
  reg::RegisterOptions o;
  o.method = reg::Method::kPointToPlane;
  reg::RegisterResult r;
  std::string err;
  ASSERT_TRUE(reg::register_clouds(moved(target, t), target, o, &r, &err)) << err;
  EXPECT_TRUE(r.weak);
  EXPECT_LT(r.fine.weakest, 1e-3);
  EXPECT_GT(std::fabs(r.fine.weak_axis.x()), 0.99) << r.fine.weak_axis.transpose();
  EXPECT_TRUE(r.slid);
  std::printf("slid by the ends: %.3f mm off\n", error_of(r.transform, t, target).mm);
  EXPECT_LE(error_of(r.transform, t, target).mm, 0.5) << "placed by the ends: to within a profile step (2 mm) at worst";
  // Half the plate against the whole: the ends say nothing, and the result says so.
  std::vector<Point> half;
  for (const Point& p : target)
    if (p.x_mm < 150) half.push_back(p);
  ASSERT_TRUE(reg::register_clouds(moved(half, t), target, o, &r, &err)) << err;
  EXPECT_TRUE(r.weak);
  EXPECT_FALSE(r.slid);
  EXPECT_NEAR(r.span_source, 148, 2.0);
}

TEST(Registration, RefusesCloudsThatCannotFixATransform) {
  std::vector<Point> line, few;
  for (int i = 0; i < 100; ++i) line.push_back({float(i), 2.0f * float(i), 0.5f * float(i), 0, 0});
  for (int i = 0; i < 9; ++i) few.push_back({float(i), float(i * i), 1.0f, 0, 0});
  std::vector<Point> plate;
  for (int i = 0; i < 400; ++i) plate.push_back({float(i % 20), float(i / 20), 0.0f, 0, 0});
  reg::RegisterResult r;
  std::string err;
  EXPECT_FALSE(reg::register_clouds(line, plate, {}, &r, &err));
  EXPECT_NE(err.find("SOURCE's points all lie on a line"), std::string::npos) << err;
  EXPECT_FALSE(reg::register_clouds(plate, few, {}, &r, &err));
  EXPECT_NE(err.find("TARGET has 9 finite points"), std::string::npos) << err;
  std::vector<Point> nan = plate;
  for (std::size_t i = 9; i < nan.size(); ++i) nan[i].x_mm = NAN;
  EXPECT_FALSE(reg::register_clouds(nan, plate, {}, &r, &err));
  EXPECT_NE(err.find("SOURCE has 9 finite points"), std::string::npos) << err;
}
