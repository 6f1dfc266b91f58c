// Inspection (host/inspect.hpp) against the simulator's truth and distances worked out by hand.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "seamstream/host/inspect.hpp"
#include "seamstream/host/registration.hpp"
#include "test_util.hpp"

namespace ins = seamstream::inspect;
namespace reg = seamstream::reg;
using seamstream::Point;

TEST(Inspect, SignedDistancesWorkedOutByHand) {
  const ins::TProfile t;  // flange 200 x 12, web 80 x 10, legs 6, convexity 1
  EXPECT_NEAR(ins::signed_distance(t, 0, 85), 5.0, 1e-12);     // 5 above the web's top
  EXPECT_NEAR(ins::signed_distance(t, 50, 0.3), 0.3, 1e-12);   // above the flange
  EXPECT_NEAR(ins::signed_distance(t, 50, -4), -4.0, 1e-12);   // in the flange, 4 below its top
  EXPECT_NEAR(ins::signed_distance(t, -8, 40), 3.0, 1e-12);    // 3 off the web's left face
  EXPECT_NEAR(ins::signed_distance(t, 103, -12), 3.0, 1e-12);  // beside the flange's bottom edge
  EXPECT_NEAR(ins::signed_distance(t, 103, 4), 5.0, 1e-12);    // off its top corner: hypot(3, 4)
  // The bead: the toe chord's midpoint is 3 mm out from the root along both axes; the cap
  // bulges 1 mm beyond it along the chord's normal, so the apex is on the surface and a point 1 mm
  // further out is 1 mm off it.
  const double n = 1 / std::sqrt(2.0), my = 5 + 3, mz = 3;
  EXPECT_NEAR(ins::signed_distance(t, my + n, mz + n), 0.0, 1e-9);
  EXPECT_NEAR(ins::signed_distance(t, -(my + 2 * n), mz + 2 * n), 1.0, 1e-9);
  EXPECT_NEAR(ins::signed_distance(t, my, mz), -1.0, 1e-9);  // the chord's midpoint: 1 mm under the apex
  EXPECT_NEAR(ins::signed_distance(t, 20, -0.5), -0.5, 1e-12);  // under the flange's top
  // Under the web, 1 mm into the flange: the surface nearest is where the bead meets the web,
  // (5, 6): sqrt(5^2 + 7^2) (the flange's bottom is 11 away, the other toe sqrt(11^2 + 1)).
  EXPECT_NEAR(ins::signed_distance(t, 0, -1), -std::sqrt(74.0), 1e-12);
  ins::TProfile open = t;
  open.weld_leg = 0;
  EXPECT_NEAR(ins::signed_distance(open, my, mz), 3.0, 1e-12) << "no bead: 3 mm above the flange";
}

TEST(Inspect, TheNominalCloudLiesOnTheNominalSurface) {
  ins::TProfile t;
  t.convexity = -0.5;  // a concave bead too
  const auto pts = ins::nominal_cloud(t, 0.5, 0, 10);
  ASSERT_GT(pts.size(), 1000u);
  double worst = 0;
  for (const Point& p : pts) worst = std::max(worst, std::fabs(ins::signed_distance(t, p.y_mm, p.z_mm)));
  EXPECT_LT(worst, 1e-5);
  EXPECT_FLOAT_EQ(pts.back().x_mm, 10.0f);
}

TEST(Inspect, ParsesTheNominalAndSaysWhatIsWrong) {
  ins::TProfile t;
  std::string err;
  ASSERT_TRUE(ins::parse_tprofile("web_height=76.5,flange_width=120,convexity=-0.5", &t, &err)) << err;
  EXPECT_EQ(t.web_height, 76.5);
  EXPECT_EQ(t.flange_width, 120);
  EXPECT_EQ(t.convexity, -0.5);
  EXPECT_FALSE(ins::parse_tprofile("web_hieght=76", &t, &err));
  EXPECT_NE(err.find("unknown key 'web_hieght'"), std::string::npos) << err;
  EXPECT_FALSE(ins::parse_tprofile("web_height=tall", &t, &err));
  EXPECT_NE(err.find("'web_height=tall' is not KEY=NUMBER"), std::string::npos) << err;
  EXPECT_FALSE(ins::parse_tprofile("flange_width=5", &t, &err));
}

TEST(Inspect, DimensionsOfARegisteredScanMatchTheSimulatorsTruth) {
  // The plate as built differs from the drawing by a few tenths; the scan is tilted and noisy,
  // registered onto the drawing's nominal, and measured: each dimension within 0.1 mm of the
  // simulator's truth (the goal; paper 003 reaches 0.3).
  seamstream::SimConfig sc;
  sc.length_mm = 200;
  sc.travel_step_mm = 1.0f;
  sc.points_per_profile = 400;
  sc.flange_width_mm = 120.5f;
  sc.flange_thickness_mm = 12.2f;
  sc.web_height_mm = 80.4f;
  sc.web_thickness_mm = 10.3f;
  sc.tilt_deg = 1.5f;
  sc.standoff_mm = 300;  // far enough that the fans see the web's top and the flange's edges
  sc.warp_mm = 0.0f;
  sc.range_noise_mm = 0.02f;
  std::vector<Point> scan;
  for (const Point& p : seamstream::test::make_scan(sc).points)
    if (std::isfinite(p.y_mm)) scan.push_back(p);
  ins::TProfile drawing;
  drawing.length = 200;
  drawing.flange_width = 120;
  const auto nominal = ins::nominal_cloud(drawing, 0.5, 0, drawing.length);
  reg::RegisterResult r;
  std::string err;
  ASSERT_TRUE(reg::register_clouds(scan, nominal, {}, &r, &err)) << err;
  std::vector<Point> placed;
  for (const Point& p : scan) placed.push_back(reg::apply(r.transform, p));
  const auto dims = ins::dimensions(placed, drawing);
  const std::map<std::string, double> truth = {{"web_height", 80.4},   {"web_thickness", 10.3},
                                                {"flange_width", 120.5}, {"flange_thickness", 12.2},
                                                {"web_perpendicularity_left", 0.0}, {"web_perpendicularity_right", 0.0}};
  for (const ins::Dimension& d : dims) {
    ASSERT_TRUE(d.ok) << d.name << ": " << d.why;
    std::printf("%-28s nominal %7.3f measured %8.4f truth %7.3f error %+.4f (%zu points)\n", d.name.c_str(), d.nominal, d.measured,
                truth.at(d.name), d.measured - truth.at(d.name), d.points);
    if (d.lower_bound) {
      // Only as far down as the fans reach: never more than the truth (and the noise).
      EXPECT_EQ(d.name, "flange_thickness");
      EXPECT_LE(d.measured, truth.at(d.name) + 0.05);
      EXPECT_GT(d.measured, truth.at(d.name) - 0.5);
      continue;
    }
    EXPECT_NEAR(d.measured, truth.at(d.name), d.name.rfind("web_perp", 0) == 0 ? 0.05 : 0.1) << d.name;
  }
  std::vector<float> dev;
  const ins::Deviations s = ins::deviations(placed, drawing, &dev);
  EXPECT_EQ(s.points, placed.size());
  // Against the drawing the web is 0.4 mm too tall and each face 0.15 mm proud: the deviations show it.
  EXPECT_GT(s.max_abs, 0.3);
}
