#include "seamstream/classify/curvature.hpp"

#include <Eigen/Dense>
#include <cmath>

namespace seamstream {

namespace {

// Cholesky solve of a symmetric positive definite 6x6 system, unrolled by the compiler;
// false when the matrix is not positive definite or the result is not finite.
bool solve_spd6(const Eigen::Matrix<float, 6, 6>& a, const Eigen::Matrix<float, 6, 1>& b,
                Eigen::Matrix<float, 6, 1>* x) noexcept {
  float l[6][6] = {};
#pragma GCC unroll 6
  for (int i = 0; i < 6; ++i) {
#pragma GCC unroll 6
    for (int j = 0; j <= i; ++j) {
      float s = a(i, j);
      for (int k = 0; k < j; ++k) s -= l[i][k] * l[j][k];
      if (i == j) {
        if (!(s > 0.0f)) return false;
        l[i][i] = std::sqrt(s);
      } else {
        l[i][j] = s / l[j][j];
      }
    }
  }
  float y[6] = {};
  for (int i = 0; i < 6; ++i) {
    float s = b(i);
    for (int k = 0; k < i; ++k) s -= l[i][k] * y[k];
    y[i] = s / l[i][i];
  }
  for (int i = 5; i >= 0; --i) {
    float s = y[i];
    for (int k = i + 1; k < 6; ++k) s -= l[k][i] * (*x)(k);
    (*x)(i) = s / l[i][i];
  }
  return x->allFinite();
}
}  // namespace

CurvatureResult fit_mean_curvature(const Point* pts, std::size_t n, std::size_t centre) noexcept {
  CurvatureResult r;
  if (pts == nullptr || n < 6 || centre >= n) return r;
  const std::size_t m = n < kFitPoints ? n : kFitPoints;

  // Gather the fit points relative to the centre point, so the fit is well conditioned
  // whatever the absolute coordinates are. Plain arrays: the loops below stay scalar-tight.
  float qx[kFitPoints], qy[kFitPoints], qz[kFitPoints];
  const float cx = pts[centre].x_mm, cy = pts[centre].y_mm, cz = pts[centre].z_mm;
  bool centre_seen = false;
  float mx = 0, my = 0, mz = 0;
  for (std::size_t k = 0; k < m; ++k) {
    std::size_t idx = (m == n) ? k : fit_pick(k, m, n);
    if (idx == centre) centre_seen = true;
    if (k + 1 == m && !centre_seen) idx = centre;  // the centre point always takes part
    qx[k] = pts[idx].x_mm - cx;
    qy[k] = pts[idx].y_mm - cy;
    qz[k] = pts[idx].z_mm - cz;
    mx += qx[k];
    my += qy[k];
    mz += qz[k];
  }
  const float inv_m = 1.0f / static_cast<float>(m);
  mx *= inv_m;
  my *= inv_m;
  mz *= inv_m;

  // PCA frame of the fit points. The normal starts as the least-squares plane normal solved along
  // the best-conditioned axis (no eigen-solver, no trigonometry) and is refined to the PCA normal
  // below. The in-plane axes are any orthonormal pair: H does not depend on them.
  float xx = 0, xy = 0, xz = 0, yy = 0, yz = 0, zz = 0;
  for (std::size_t k = 0; k < m; ++k) {
    const float dx = qx[k] - mx, dy = qy[k] - my, dz = qz[k] - mz;
    xx += dx * dx;
    xy += dx * dy;
    xz += dx * dz;
    yy += dy * dy;
    yz += dy * dz;
    zz += dz * dz;
  }
  const float scale = xx + yy + zz;
  if (!(scale > 0.0f) || !std::isfinite(scale)) return r;
  const float det_x = yy * zz - yz * yz, det_y = xx * zz - xz * xz, det_z = xx * yy - xy * xy;
  Eigen::Vector3f nrm;
  if (det_x >= det_y && det_x >= det_z) {
    nrm = Eigen::Vector3f(det_x, xz * yz - xy * zz, xy * yz - xz * yy);
  } else if (det_y >= det_z) {
    nrm = Eigen::Vector3f(xz * yz - xy * zz, det_y, xy * xz - yz * xx);
  } else {
    nrm = Eigen::Vector3f(xy * yz - xz * yy, xy * xz - yz * xx, det_z);
  }
  const float nlen = nrm.norm();
  if (!(nlen > 0.0f) || !std::isfinite(nlen)) return r;  // collinear points: no surface
  nrm /= nlen;
  // Refine to the PCA normal (the covariance's smallest-eigenvalue eigenvector) by inverse
  // iteration with the adjugate: it converges by the ratio of the two smallest eigenvalues per
  // step, which on a surface patch is tiny, so two steps reach float precision.
  Eigen::Matrix3f adj;
  adj << det_x, xz * yz - xy * zz, xy * yz - xz * yy,
         xz * yz - xy * zz, det_y, xy * xz - yz * xx,
         xy * yz - xz * yy, xy * xz - yz * xx, det_z;
  for (int it = 0; it < 2; ++it) {
    const Eigen::Vector3f nx = adj * nrm;
    const float l2 = nx.norm();
    if (!(l2 > 0.0f) || !std::isfinite(l2)) break;
    nrm = nx / l2;
  }
  const Eigen::Vector3f helper = std::fabs(nrm.x()) < 0.9f ? Eigen::Vector3f(1, 0, 0) : Eigen::Vector3f(0, 1, 0);
  const Eigen::Vector3f eu = nrm.cross(helper).normalized();
  const Eigen::Vector3f ev = nrm.cross(eu);

  // Normal equations of the 6-parameter quadric w = a u^2 + b uv + c v^2 + d u + e v + f, in a
  // unit-free frame (divide by the RMS radius). A^T A only holds 15 distinct moments
  // S(u^i v^j), i + j <= 4, so those are summed instead of 36 products per point.
  const float len = std::sqrt(scale / static_cast<float>(m));
  const float inv_len = 1.0f / len;
  float s00 = 0, s10 = 0, s01 = 0, s20 = 0, s11 = 0, s02 = 0, s30 = 0, s21 = 0, s12 = 0, s03 = 0;
  float s40 = 0, s31 = 0, s22 = 0, s13 = 0, s04 = 0;
  float w00 = 0, w10 = 0, w01 = 0, w20 = 0, w11 = 0, w02 = 0;
  const float eux = eu.x() * inv_len, euy = eu.y() * inv_len, euz = eu.z() * inv_len;
  const float evx = ev.x() * inv_len, evy = ev.y() * inv_len, evz = ev.z() * inv_len;
  const float nx = nrm.x() * inv_len, ny = nrm.y() * inv_len, nz = nrm.z() * inv_len;
  for (std::size_t k = 0; k < m; ++k) {
    const float u = qx[k] * eux + qy[k] * euy + qz[k] * euz;
    const float v = qx[k] * evx + qy[k] * evy + qz[k] * evz;
    const float w = qx[k] * nx + qy[k] * ny + qz[k] * nz;
    const float uu = u * u, uv = u * v, vv = v * v;
    s00 += 1.0f;
    s10 += u;
    s01 += v;
    s20 += uu;
    s11 += uv;
    s02 += vv;
    s30 += uu * u;
    s21 += uu * v;
    s12 += u * vv;
    s03 += vv * v;
    s40 += uu * uu;
    s31 += uu * uv;
    s22 += uu * vv;
    s13 += uv * vv;
    s04 += vv * vv;
    w00 += w;
    w10 += w * u;
    w01 += w * v;
    w20 += w * uu;
    w11 += w * uv;
    w02 += w * vv;
  }
  // Rows/columns ordered (u^2, uv, v^2, u, v, 1).
  Eigen::Matrix<float, 6, 6> ata;
  ata << s40, s31, s22, s30, s21, s20,
         s31, s22, s13, s21, s12, s11,
         s22, s13, s04, s12, s03, s02,
         s30, s21, s12, s20, s11, s10,
         s21, s12, s03, s11, s02, s01,
         s20, s11, s02, s10, s01, s00;
  Eigen::Matrix<float, 6, 1> atb;
  atb << w20, w11, w02, w10, w01, w00;
  // A tiny ridge keeps a degenerate (collinear) patch from blowing up; it is far below the
  // diagonal of any well-spread patch.
  ata.diagonal().array() += 1e-6f * (ata.trace() + 1.0f);
  Eigen::Matrix<float, 6, 1> coef;
  if (!solve_spd6(ata, atb, &coef)) return r;

  const float fuu = 2.0f * coef(0), fuv = coef(1), fvv = 2.0f * coef(2);
  const float fu = coef(3), fv = coef(4);
  const float g = 1.0f + fu * fu + fv * fv;
  const float h = ((1.0f + fv * fv) * fuu - 2.0f * fu * fv * fuv + (1.0f + fu * fu) * fvv) /
                  (2.0f * g * std::sqrt(g));
  // Back to the caller's length unit: curvature scales as 1 / length.
  r.mean_curvature = std::fabs(h) * inv_len;
  r.normal[0] = nrm.x();
  r.normal[1] = nrm.y();
  r.normal[2] = nrm.z();
  r.valid = std::isfinite(r.mean_curvature);
  if (!r.valid) r.mean_curvature = 0.0f;
  return r;
}

}  // namespace seamstream
