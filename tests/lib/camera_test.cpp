// The camera model and triangulation (lib/optics/camera): a distorted pinhole's projection and
// its inverse, and a pixel's ray meeting the laser plane, against values worked out by hand.
#include "seamstream/optics/camera.hpp"

#include <gtest/gtest.h>

#include <cmath>

namespace op = seamstream::optics;

TEST(Camera, UnprojectInvertsProjectAcrossTheImage) {
  op::CameraModel c;
  c.fx = 1400;
  c.fy = 1380;
  c.cx = 640;
  c.cy = 360;
  c.k1 = -0.12;
  c.k2 = 0.05;
  c.p1 = 0.0008;
  c.p2 = -0.0005;
  c.k3 = -0.01;
  double worst = 0;
  for (double x = -0.45; x <= 0.45; x += 0.05)
    for (double y = -0.25; y <= 0.25; y += 0.05) {
      const double X[3] = {x * 500.0, y * 500.0, 500.0};
      double u, v, r[3];
      ASSERT_TRUE(c.project(X, &u, &v));
      ASSERT_TRUE(c.unproject(u, v, r));
      worst = std::max({worst, std::fabs(r[0] - x), std::fabs(r[1] - y)});
    }
  EXPECT_LT(worst, 1e-9);
  // By hand, no distortion: (100, -50, 1000) -> (640 + 1400 x 0.1, 360 - 1380 x 0.05) = (780, 291).
  op::CameraModel p = c;
  p.k1 = p.k2 = p.k3 = p.p1 = p.p2 = 0;
  const double X[3] = {100, -50, 1000};
  double u, v;
  ASSERT_TRUE(p.project(X, &u, &v));
  EXPECT_DOUBLE_EQ(u, 780.0);
  EXPECT_DOUBLE_EQ(v, 291.0);
  // k1 alone scales the radius by 1 + k1 r^2: at (0.3, 0.4), r^2 = 0.25, so 1 - 0.12 x 0.25 = 0.97.
  op::CameraModel k = p;
  k.k1 = -0.12;
  const double Y[3] = {300, 400, 1000};
  ASSERT_TRUE(k.project(Y, &u, &v));
  EXPECT_NEAR(u, 640 + 1400 * 0.3 * 0.97, 1e-9);
  EXPECT_NEAR(v, 360 + 1380 * 0.4 * 0.97, 1e-9);
  const double behind[3] = {0, 0, -5};
  EXPECT_FALSE(c.project(behind, &u, &v));
}

TEST(Camera, APixelsRayMeetsTheLaserPlane) {
  // A camera at the scanner's origin looking straight down its z; the laser plane z = 400 mm in
  // front of it (camera frame: n = (0, 0, 1), d = -400). Pixel (cx + 200, cy - 100) with f = 1000:
  // ray (0.2, -0.1, 1), so the point (80, -40, 400) by hand.
  op::LaserGeometry g;
  g.camera.fx = g.camera.fy = 1000;
  g.camera.cx = 320;
  g.camera.cy = 240;
  g.plane[0] = 0;
  g.plane[1] = 0;
  g.plane[2] = 1;
  g.plane[3] = -400;
  seamstream::Point p;
  ASSERT_TRUE(g.triangulate(520, 140, &p));
  EXPECT_FLOAT_EQ(p.x_mm, 80.0f);
  EXPECT_FLOAT_EQ(p.y_mm, -40.0f);
  EXPECT_FLOAT_EQ(p.z_mm, 400.0f);
  // The pose: scanner = R camera + t with R a quarter turn about z and t = (10, 20, 30):
  // (x, y, z) -> (-y, x, z) + t = (40 + 10, 80 + 20, 400 + 30).
  const double R[9] = {0, -1, 0, 1, 0, 0, 0, 0, 1};
  for (int i = 0; i < 9; ++i) g.R[i] = R[i];
  g.t[0] = 10;
  g.t[1] = 20;
  g.t[2] = 30;
  ASSERT_TRUE(g.triangulate(520, 140, &p));
  EXPECT_FLOAT_EQ(p.x_mm, 50.0f);
  EXPECT_FLOAT_EQ(p.y_mm, 100.0f);
  EXPECT_FLOAT_EQ(p.z_mm, 430.0f);
  // A plane behind the camera, or parallel to the ray: no point.
  g.plane[3] = 400;
  EXPECT_FALSE(g.triangulate(520, 140, &p));
  g.plane[2] = 0;
  g.plane[0] = 1;
  g.plane[3] = 0;
  EXPECT_FALSE(g.triangulate(320, 240, &p));
}
