// Camera model and triangulation. See camera.hpp.
#include "seamstream/optics/camera.hpp"

#include <Eigen/Dense>
#include <cmath>

namespace seamstream::optics {

namespace {
// Normalised undistorted (x, y) to distorted (xd, yd): the Brown-Conrady model.
void distort(const CameraModel& c, double x, double y, double* xd, double* yd) noexcept {
  const double r2 = x * x + y * y, r4 = r2 * r2, r6 = r4 * r2;
  const double radial = 1.0 + c.k1 * r2 + c.k2 * r4 + c.k3 * r6;
  *xd = x * radial + 2.0 * c.p1 * x * y + c.p2 * (r2 + 2.0 * x * x);
  *yd = y * radial + c.p1 * (r2 + 2.0 * y * y) + 2.0 * c.p2 * x * y;
}
}  // namespace

bool CameraModel::project(const double x[3], double* u, double* v) const noexcept {
  if (!(x[2] > 0.0)) return false;
  double xd, yd;
  distort(*this, x[0] / x[2], x[1] / x[2], &xd, &yd);
  *u = fx * xd + cx;
  *v = fy * yd + cy;
  return std::isfinite(*u) && std::isfinite(*v);
}

bool CameraModel::unproject(double u, double v, double ray[3]) const noexcept {
  const double xd = (u - cx) / fx, yd = (v - cy) / fy;
  double x = xd, y = yd;
  for (int it = 0; it < 50; ++it) {
    const double r2 = x * x + y * y, r4 = r2 * r2, r6 = r4 * r2;
    const double radial = 1.0 + k1 * r2 + k2 * r4 + k3 * r6;
    const double dx = 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x), dy = p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y;
    const double nx = (xd - dx) / radial, ny = (yd - dy) / radial;
    const bool settled = std::fabs(nx - x) < 1e-12 && std::fabs(ny - y) < 1e-12;
    x = nx;
    y = ny;
    if (settled) break;
  }
  double cxd, cyd;
  distort(*this, x, y, &cxd, &cyd);
  if (!(std::fabs(cxd - xd) < 1e-9 && std::fabs(cyd - yd) < 1e-9)) return false;
  ray[0] = x;
  ray[1] = y;
  ray[2] = 1.0;
  return true;
}

bool LaserGeometry::triangulate(double u, double v, Point* out) const noexcept {
  double r[3];
  if (!camera.unproject(u, v, r)) return false;
  const double nr = plane[0] * r[0] + plane[1] * r[1] + plane[2] * r[2];
  if (std::fabs(nr) < 1e-12) return false;
  const double s = -plane[3] / nr;  // the ray X = s r meets n . X + d = 0
  if (!(s > 0.0)) return false;
  const double X[3] = {s * r[0], s * r[1], s * r[2]};
  out->x_mm = static_cast<float>(R[0] * X[0] + R[1] * X[1] + R[2] * X[2] + t[0]);
  out->y_mm = static_cast<float>(R[3] * X[0] + R[4] * X[1] + R[5] * X[2] + t[1]);
  out->z_mm = static_cast<float>(R[6] * X[0] + R[7] * X[1] + R[8] * X[2] + t[2]);
  return true;
}

void PlaneFit::add(const double x[3]) noexcept {
  ++n_;
  for (int i = 0; i < 3; ++i) s_[i] += x[i];
  ss_[0] += x[0] * x[0];
  ss_[1] += x[0] * x[1];
  ss_[2] += x[0] * x[2];
  ss_[3] += x[1] * x[1];
  ss_[4] += x[1] * x[2];
  ss_[5] += x[2] * x[2];
}

bool PlaneFit::solve(double plane[4], double* rms_out) const noexcept {
  if (n_ < 3) return false;
  const double n = static_cast<double>(n_);
  const Eigen::Vector3d m(s_[0] / n, s_[1] / n, s_[2] / n);
  Eigen::Matrix3d c;
  c << ss_[0] / n - m.x() * m.x(), ss_[1] / n - m.x() * m.y(), ss_[2] / n - m.x() * m.z(),
       ss_[1] / n - m.x() * m.y(), ss_[3] / n - m.y() * m.y(), ss_[4] / n - m.y() * m.z(),
       ss_[2] / n - m.x() * m.z(), ss_[4] / n - m.y() * m.z(), ss_[5] / n - m.z() * m.z();
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(c);
  if (es.info() != Eigen::Success) return false;
  const Eigen::Vector3d& ev = es.eigenvalues();
  if (!(ev(1) > 1e-12 * (ev(2) + 1e-300))) return false;  // collinear: no plane
  Eigen::Vector3d nrm = es.eigenvectors().col(0);
  double d = -nrm.dot(m);
  if (d > 0) {
    nrm = -nrm;
    d = -d;
  }
  plane[0] = nrm.x();
  plane[1] = nrm.y();
  plane[2] = nrm.z();
  plane[3] = d;
  if (rms_out) *rms_out = std::sqrt(std::max(0.0, ev(0)));
  return true;
}

}  // namespace seamstream::optics
