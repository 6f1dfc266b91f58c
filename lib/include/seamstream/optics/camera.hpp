// A calibrated camera and laser plane: pixels of the laser stripe to 3-D points in the scanner
// frame (the triangulation of a camera + line-laser profiler). Pure code, no allocation.
//
// Conventions are OpenCV's, so its calibration output can be used as is: camera frame x right,
// y down, z forward; pixel (u, v) = (column, row), (0, 0) the centre of the first pixel; the
// Brown-Conrady model with radial k1, k2, k3 and tangential p1, p2 on normalised coordinates.
#pragma once

#include <cstdint>

#include "seamstream/core/types.hpp"

namespace seamstream::optics {

struct CameraModel {
  double fx = 1000, fy = 1000, cx = 0, cy = 0;   ///< the camera matrix
  double k1 = 0, k2 = 0, p1 = 0, p2 = 0, k3 = 0;  ///< distortion_coefficients (OpenCV's order)

  /// A camera-frame point (z > 0) to its pixel, with distortion. False behind the camera.
  bool project(const double x[3], double* u, double* v) const noexcept;
  /// A pixel to the normalised undistorted direction (x, y, 1) of its ray: the distortion is
  /// inverted by fixed-point iteration (as OpenCV's undistortPoints does), to 1e-9 within the
  /// image of any real lens. False when the iteration does not settle.
  bool unproject(double u, double v, double ray[3]) const noexcept;
};

/// The laser plane n . X + d = 0 (camera frame, n of unit length), and the camera-to-scanner pose
/// P = R X + t. In the scanner frame the laser plane is x = 0 (the profile), y across, z up.
struct LaserGeometry {
  CameraModel camera;
  double plane[4] = {0, 0, 1, -300};  ///< nx, ny, nz, d
  double R[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
  double t[3] = {0, 0, 0};

  /// The stripe pixel (u, v) to a scanner-frame point (x is then the offset from the plane, ~0;
  /// the caller adds the travel). False when the ray misses the plane (parallel, or behind).
  bool triangulate(double u, double v, Point* out) const noexcept;
};

/// Least-squares plane through 3-D points (accumulated moments, no storage): the laser plane from
/// stripe points on flat targets at known heights (`seamstream calibrate-plane`).
class PlaneFit {
 public:
  void add(const double x[3]) noexcept;
  std::uint64_t count() const noexcept { return n_; }
  /// n . X + d = 0 with |n| = 1, the normal's sign so that d <= 0; rms_out: the points' RMS distance
  /// from it. False with fewer than 3 points or when they are collinear.
  bool solve(double plane[4], double* rms_out) const noexcept;

 private:
  std::uint64_t n_ = 0;
  double s_[3] = {0, 0, 0}, ss_[6] = {0, 0, 0, 0, 0, 0};  // sums; xx xy xz yy yz zz
};

}  // namespace seamstream::optics
