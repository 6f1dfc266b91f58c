#include "seamstream/classify/curvature.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>

#include "seamstream/core/lanes.hpp"

namespace seamstream {

namespace {

// Solve of a symmetric positive definite 6x6 system by A = L D L^T (L unit lower triangular),
// unrolled by the compiler; false when the matrix is not positive definite or the result is not
// finite. Against a Cholesky factor it takes no square root and six divisions instead of 27: each
// pivot's reciprocal once, then products (the square roots and divisions lie on the critical path
// of a solve that is otherwise a dozen dependent multiply-adds deep).
[[gnu::always_inline]] inline bool solve_spd6(const Eigen::Matrix<float, 6, 6>& a, const Eigen::Matrix<float, 6, 1>& b,
                Eigen::Matrix<float, 6, 1>* x) noexcept {
  // L's 15 entries below the diagonal, packed row after row (no stack for the unused upper half
  // on a target whose registers do not hold them all: the Cortex-M7's ss_push worst case).
  constexpr auto at = [](int i, int j) { return i * (i - 1) / 2 + j; };
  float l[15] = {};
  float inv_d[6] = {};  // 1 / d[k]
#pragma GCC unroll 6
  for (int i = 0; i < 6; ++i) {
    float e[6] = {};  // row i of L D, e[k] = l(i, k) d[k]: only this row's are ever read again
#pragma GCC unroll 6
    for (int j = 0; j < i; ++j) {
      float s = a(i, j);
      for (int k = 0; k < j; ++k) s -= e[k] * l[at(j, k)];
      e[j] = s;
      l[at(i, j)] = s * inv_d[j];
    }
    float d = a(i, i);
    for (int k = 0; k < i; ++k) d -= e[k] * l[at(i, k)];
    if (!(d > 0.0f)) return false;  // d[i] is the square of Cholesky's pivot: the same test
    inv_d[i] = 1.0f / d;
  }
  // L y = b, then L^T r = D^-1 y; both unrolled, so the solution stays in registers.
  float y[6] = {}, r[6] = {};
#pragma GCC unroll 6
  for (int i = 0; i < 6; ++i) {
    float s = b(i);
#pragma GCC unroll 6
    for (int k = 0; k < i; ++k) s -= l[at(i, k)] * y[k];
    y[i] = s;
  }
#pragma GCC unroll 6
  for (int i = 5; i >= 0; --i) {
    float s = y[i] * inv_d[i];
#pragma GCC unroll 6
    for (int k = i + 1; k < 6; ++k) s -= l[at(k, i)] * r[k];
    r[i] = s;
  }
  for (int i = 0; i < 6; ++i) (*x)(i) = r[i];
  return x->allFinite();
}
}  // namespace

CurvatureResult fit_mean_curvature(const Point* pts, std::size_t n, std::size_t centre) noexcept {
  if (pts == nullptr || n < 6 || centre >= n) return CurvatureResult{};
  // Gather the fit points relative to the centre point, so the fit is well conditioned whatever
  // the absolute coordinates are.
  FitPatch q;
  q.m = n < kFitPoints ? n : kFitPoints;
  const float cx = pts[centre].x_mm, cy = pts[centre].y_mm, cz = pts[centre].z_mm;
  bool centre_seen = false;
  for (std::size_t b = 0; b < FitPatch::kBlocks; ++b) {
    for (int l = 0; l < kLanes; ++l) {
      const std::size_t k = b * kLanes + static_cast<std::size_t>(l);
      if (k >= q.m) {
        q.x[b][l] = q.y[b][l] = q.z[b][l] = q.live[b][l] = 0.0f;
        continue;
      }
      std::size_t idx = (q.m == n) ? k : fit_pick(k, q.m, n);
      if (idx == centre) centre_seen = true;
      if (k + 1 == q.m && !centre_seen) idx = centre;  // the centre point always takes part
      q.x[b][l] = pts[idx].x_mm - cx;
      q.y[b][l] = pts[idx].y_mm - cy;
      q.z[b][l] = pts[idx].z_mm - cz;
      q.live[b][l] = 1.0f;
    }
  }
  return fit_centred(q);
}

namespace {

// The fit points' second moments about their mean.
struct Moments2 {
  float xx, xy, xz, yy, yz, zz;
};

[[gnu::always_inline]] inline Moments2 covariance(const FitPatch& q) noexcept {
  const std::size_t m = q.m, blocks = q.blocks();
  const F4 *qx = q.x, *qy = q.y, *qz = q.z, *live = q.live;
  F4 ax = splat(0), ay = splat(0), az = splat(0);
  for (std::size_t b = 0; b < blocks; ++b) {
    ax += qx[b];
    ay += qy[b];
    az += qz[b];
  }
  const float inv_m = 1.0f / static_cast<float>(m);
  const F4 a3 = lane_sums(ax, ay, az, splat(0));
  const float mx = a3[0] * inv_m, my = a3[1] * inv_m, mz = a3[2] * inv_m;
  F4 vxx = splat(0), vxy = splat(0), vxz = splat(0), vyy = splat(0), vyz = splat(0), vzz = splat(0);
  for (std::size_t b = 0; b < blocks; ++b) {
    const F4 dx = (qx[b] - mx) * live[b], dy = (qy[b] - my) * live[b], dz = (qz[b] - mz) * live[b];
    vxx += dx * dx;
    vxy += dx * dy;
    vxz += dx * dz;
    vyy += dy * dy;
    vyz += dy * dz;
    vzz += dz * dz;
  }
  const F4 c0 = lane_sums(vxx, vxy, vxz, vyy), c1 = lane_sums(vyz, vzz, splat(0), splat(0));
  return Moments2{c0[0], c0[1], c0[2], c0[3], c1[0], c1[1]};
}

// PCA frame of the fit points. The normal starts as the least-squares plane normal solved along
// the best-conditioned axis (no eigen-solver, no trigonometry) and is refined to the PCA normal.
// The in-plane axes are any orthonormal pair: H does not depend on them. False for collinear points.
// Forced inline: fit_centred's code as it was before off_plane_variance shared it.
[[gnu::always_inline]] inline bool pca_frame(const Moments2& c, Eigen::Vector3f* normal, Eigen::Vector3f* eu, Eigen::Vector3f* ev) noexcept {
  const float xx = c.xx, xy = c.xy, xz = c.xz, yy = c.yy, yz = c.yz, zz = c.zz;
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
  if (!(nlen > 0.0f) || !std::isfinite(nlen)) return false;  // collinear points: no surface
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
  *eu = nrm.cross(helper).normalized();
  *ev = nrm.cross(*eu);
  *normal = nrm;
  return true;
}

// The 6-parameter quadric w = a u^2 + b uv + c v^2 + d u + e v + f in the frame, unit-free
// (lengths times inv_len), by its normal equations. A^T A only holds 15 distinct moments
// S(u^i v^j), i + j <= 4, so those are summed instead of 36 products per point. A padding lane
// sits at the centre (u = v = w = 0) and adds nothing; S(1) is the point count.
[[gnu::always_inline]] inline bool fit_quadric(const FitPatch& q, const Eigen::Vector3f& nrm, const Eigen::Vector3f& eu, const Eigen::Vector3f& ev,
                 float inv_len, Eigen::Matrix<float, 6, 1>* coef) noexcept {
  const std::size_t m = q.m, blocks = q.blocks();
  const F4 *qx = q.x, *qy = q.y, *qz = q.z;
  F4 v10 = splat(0), v01 = splat(0), v20 = splat(0), v11 = splat(0), v02 = splat(0), v30 = splat(0);
  F4 v21 = splat(0), v12 = splat(0), v03 = splat(0), v40 = splat(0), v31 = splat(0), v22 = splat(0);
  F4 v13 = splat(0), v04 = splat(0);
  F4 x00 = splat(0), x10 = splat(0), x01 = splat(0), x20 = splat(0), x11 = splat(0), x02 = splat(0);
  const F4 eux = splat(eu.x() * inv_len), euy = splat(eu.y() * inv_len), euz = splat(eu.z() * inv_len);
  const F4 evx = splat(ev.x() * inv_len), evy = splat(ev.y() * inv_len), evz = splat(ev.z() * inv_len);
  const F4 nx = splat(nrm.x() * inv_len), ny = splat(nrm.y() * inv_len), nz = splat(nrm.z() * inv_len);
  for (std::size_t b = 0; b < blocks; ++b) {
    const F4 u = qx[b] * eux + qy[b] * euy + qz[b] * euz;
    const F4 v = qx[b] * evx + qy[b] * evy + qz[b] * evz;
    const F4 w = qx[b] * nx + qy[b] * ny + qz[b] * nz;
    const F4 uu = u * u, uv = u * v, vv = v * v;
    v10 += u;
    v01 += v;
    v20 += uu;
    v11 += uv;
    v02 += vv;
    v30 += uu * u;
    v21 += uu * v;
    v12 += u * vv;
    v03 += vv * v;
    v40 += uu * uu;
    v31 += uu * uv;
    v22 += uu * vv;
    v13 += uv * vv;
    v04 += vv * vv;
    x00 += w;
    x10 += w * u;
    x01 += w * v;
    x20 += w * uu;
    x11 += w * uv;
    x02 += w * vv;
  }
  const F4 m0 = lane_sums(v10, v01, v20, v11), m1 = lane_sums(v02, v30, v21, v12);
  const F4 m2 = lane_sums(v03, v40, v31, v22), m3 = lane_sums(v13, v04, x00, x10);
  const F4 m4 = lane_sums(x01, x20, x11, x02);
  const float s00 = static_cast<float>(m), s10 = m0[0], s01 = m0[1], s20 = m0[2];
  const float s11 = m0[3], s02 = m1[0], s30 = m1[1], s21 = m1[2];
  const float s12 = m1[3], s03 = m2[0], s40 = m2[1], s31 = m2[2];
  const float s22 = m2[3], s13 = m3[0], s04 = m3[1];
  const float w00 = m3[2], w10 = m3[3], w01 = m4[0], w20 = m4[1];
  const float w11 = m4[2], w02 = m4[3];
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
  return solve_spd6(ata, atb, coef);
}

// Mean and largest principal curvature of the quadric at the centre, in the caller's unit.
[[gnu::always_inline]] inline void curvature_of(const Eigen::Matrix<float, 6, 1>& coef, float inv_len, const Eigen::Vector3f& nrm, CurvatureResult* r) noexcept {
  const float fuu = 2.0f * coef(0), fuv = coef(1), fvv = 2.0f * coef(2);
  const float fu = coef(3), fv = coef(4);
  const float g = 1.0f + fu * fu + fv * fv;
  const float h = ((1.0f + fv * fv) * fuu - 2.0f * fu * fv * fuv + (1.0f + fu * fu) * fvv) /
                  (2.0f * g * std::sqrt(g));
  // Gaussian curvature of the graph surface; the principal curvatures are H +- sqrt(H^2 - K).
  const float k_gauss = (fuu * fvv - fuv * fuv) / (g * g);
  const float spread = std::sqrt(std::max(h * h - k_gauss, 0.0f));
  // Back to the caller's length unit: curvature scales as 1 / length.
  r->mean_curvature = std::fabs(h) * inv_len;
  r->max_curvature = (std::fabs(h) + spread) * inv_len;
  r->normal[0] = nrm.x();
  r->normal[1] = nrm.y();
  r->normal[2] = nrm.z();
  r->valid = std::isfinite(r->mean_curvature) && std::isfinite(r->max_curvature);
  if (!r->valid) r->mean_curvature = r->max_curvature = 0.0f;
}

// n^T C n for the unit normal n.
float along(const Moments2& c, const Eigen::Vector3f& n) noexcept {
  return n.x() * (c.xx * n.x() + c.xy * n.y() + c.xz * n.z()) + n.y() * (c.xy * n.x() + c.yy * n.y() + c.yz * n.z()) +
         n.z() * (c.xz * n.x() + c.yz * n.y() + c.zz * n.z());
}

}  // namespace

float off_plane_variance(const float central[6], std::size_t m) noexcept {
  const Moments2 c{central[0], central[1], central[2], central[3], central[4], central[5]};
  const float scale = c.xx + c.yy + c.zz;
  if (m == 0 || !(scale > 0.0f) || !std::isfinite(scale)) return -1.0f;
  Eigen::Vector3f nrm, eu, ev;
  if (!pca_frame(c, &nrm, &eu, &ev)) return -1.0f;
  return std::max(along(c, nrm), 0.0f) / static_cast<float>(m);
}

float patch_off_plane(const FitPatch& q) noexcept {
  if (q.m < 3 || q.m > kFitPoints) return -1.0f;
  const Moments2 c = covariance(q);
  const float central[6] = {c.xx, c.xy, c.xz, c.yy, c.yz, c.zz};
  return off_plane_variance(central, q.m);
}

namespace {

// fit_centred's steps, forced inline into each of its builds (below). The helpers above are forced
// inline too, so a build for another instruction set compiles all of the fit for it.
[[gnu::always_inline]] inline CurvatureResult fit_centred_body(const FitPatch& q) noexcept {
  CurvatureResult r;
  const std::size_t m = q.m;
  if (m < 6 || m > kFitPoints) return r;
  const Moments2 c = covariance(q);
  const float scale = c.xx + c.yy + c.zz;
  if (!(scale > 0.0f) || !std::isfinite(scale)) return r;
  Eigen::Vector3f nrm, eu, ev;
  if (!pca_frame(c, &nrm, &eu, &ev)) return r;
  const float len = std::sqrt(scale / static_cast<float>(m));
  const float inv_len = 1.0f / len;
  Eigen::Matrix<float, 6, 1> coef;
  if (!fit_quadric(q, nrm, eu, ev, inv_len, &coef)) return r;
  curvature_of(coef, inv_len, nrm, &r);
  return r;
}

#if SEAMSTREAM_AVX2_KERNELS
// The same fit built for AVX2 (chosen at run time, core/lanes.hpp): the same operations in the same
// order (no fused multiply-add: -ffp-contract=off, and AVX2 does not enable FMA), so the same bits;
// the three-operand forms drop the register copies that were a quarter of its SSE2 code.
[[gnu::target("avx2")]] CurvatureResult fit_centred_avx2(const FitPatch& q) noexcept { return fit_centred_body(q); }
#endif

}  // namespace

CurvatureResult fit_centred(const FitPatch& q) noexcept {
#if SEAMSTREAM_AVX2_KERNELS
  if (has_avx2()) return fit_centred_avx2(q);
#endif
  return fit_centred_body(q);
}

}  // namespace seamstream
