// Registration: ISS, FPFH, SAC-IA, ICP. See host/registration.hpp and docs/registration.md.
#include "seamstream/host/registration.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <numeric>
#include <utility>

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>

#include "kdtree.hpp"
#include "seamstream/core/rng.hpp"
#include "seamstream/host/filters.hpp"

namespace seamstream::reg {

namespace {

constexpr double kPi = 3.14159265358979323846;
// Point to plane: a direction whose information is below this share of the best-fixed one is left
// alone (numerically undetermined).
constexpr double kWeak = 1e-9;

Eigen::Vector3f vec(const Point& p) { return {p.x_mm, p.y_mm, p.z_mm}; }
Eigen::Vector3d vecd(const Point& p) { return {double(p.x_mm), double(p.y_mm), double(p.z_mm)}; }

std::vector<Point> finite_only(const std::vector<Point>& in) {
  std::vector<Point> out;
  out.reserve(in.size());
  for (const Point& p : in)
    if (is_finite(p)) out.push_back(p);
  return out;
}

// Eigenvalues of a symmetric 3 x 3, largest first, and the eigenvector of the smallest.
struct Eig3 {
  double l1, l2, l3;
  Eigen::Vector3d v3;
};
Eig3 eig3(const Eigen::Matrix3d& m) {
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(m);  // ascending
  const Eigen::Vector3d& l = es.eigenvalues();
  return {l(2), l(1), l(0), es.eigenvectors().col(0)};
}

// The points' spread: the eigenvalues of their covariance, largest first.
Eig3 spread(const std::vector<Point>& pts) {
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const Point& p : pts) mean += vecd(p);
  mean /= double(pts.size());
  Eigen::Matrix3d c = Eigen::Matrix3d::Zero();
  for (const Point& p : pts) {
    const Eigen::Vector3d d = vecd(p) - mean;
    c += d * d.transpose();
  }
  return eig3(c / double(pts.size()));
}

double diagonal(const std::vector<Point>& pts) {
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::max()), hi = -lo;
  for (const Point& p : pts) {
    lo = lo.cwiseMin(vecd(p));
    hi = hi.cwiseMax(vecd(p));
  }
  return (hi - lo).norm();
}

std::vector<Point> voxel(const std::vector<Point>& pts, double leaf) {
  if (leaf <= 0) return pts;
  std::vector<Point> out;
  filters::Counts c;
  std::string err;
  if (!filters::voxel_grid(pts, float(leaf), true, &out, &c, &err)) return pts;  // a grid too fine to index: keep all
  return out;
}

// At most n of pts, spread evenly through the array.
std::vector<Point> spread_sample(const std::vector<Point>& pts, std::size_t n) {
  if (pts.size() <= n) return pts;
  std::vector<Point> out;
  out.reserve(n);
  for (std::size_t i = 0; i < n; ++i) out.push_back(pts[i * pts.size() / n]);
  return out;
}

// The angle of the rotation taking a's onto b's, from its sine and cosine both (acos alone loses
// everything below 1e-8 radians).
double angle_between(const Transform& a, const Transform& b) {
  const Eigen::Matrix3d r = a.topLeftCorner<3, 3>().transpose() * b.topLeftCorner<3, 3>();
  const Eigen::Vector3d s(r(2, 1) - r(1, 2), r(0, 2) - r(2, 0), r(1, 0) - r(0, 1));
  return std::atan2(0.5 * s.norm(), 0.5 * (r.trace() - 1.0));
}

// The rotation by the small angles w (a rotation vector), exactly.
Eigen::Matrix3d rotation(const Eigen::Vector3d& w) {
  const double a = w.norm();
  if (a == 0) return Eigen::Matrix3d::Identity();
  return Eigen::AngleAxisd(a, w / a).toRotationMatrix();
}

}  // namespace

Point apply(const Transform& t, const Point& p) {
  const Eigen::Vector3d q = t.topLeftCorner<3, 3>() * vecd(p) + t.topRightCorner<3, 1>();
  Point o = p;
  o.x_mm = float(q.x());
  o.y_mm = float(q.y());
  o.z_mm = float(q.z());
  return o;
}

std::vector<float> distances(const std::vector<Point>& pts, const std::vector<Point>& to_in) {
  std::vector<float> d(pts.size(), std::nanf(""));
  const std::vector<Point> to = finite_only(to_in);
  if (to.empty()) return d;
  const host::KdTree tree(to);
  for (std::size_t i = 0; i < pts.size(); ++i) {
    if (!is_finite(pts[i])) continue;
    const float q[3] = {pts[i].x_mm, pts[i].y_mm, pts[i].z_mm};
    d[i] = std::sqrt(tree.nearest(q).second);
  }
  return d;
}

double rotation_deg(const Transform& t) { return angle_between(Transform::Identity(), t) * 180.0 / kPi; }

double resolution(const std::vector<Point>& in) {
  const std::vector<Point> pts = finite_only(in);
  if (pts.size() < 2) return 0;
  const host::KdTree tree(pts);
  const std::size_t n = std::min<std::size_t>(pts.size(), 2000);
  std::vector<double> d;
  d.reserve(n);
  for (std::size_t i = 0; i < n; ++i) {
    std::uint32_t idx[2];
    float d2[2];
    // The second nearest: the first is the point itself (or a duplicate of it, at 0).
    if (tree.knn(pts[i * pts.size() / n], 2, idx, d2) == 2) d.push_back(std::sqrt(double(d2[1])));
  }
  std::nth_element(d.begin(), d.begin() + std::ptrdiff_t(d.size() / 2), d.end());
  return d[d.size() / 2];
}

std::vector<Eigen::Vector3f> normals(const std::vector<Point>& pts, unsigned k, std::vector<float>* curvature) {
  std::vector<Eigen::Vector3f> n(pts.size(), Eigen::Vector3f::UnitZ());
  if (curvature) curvature->assign(pts.size(), 0.0f);
  if (pts.size() < 3) return n;
  const host::KdTree tree(pts);
  std::vector<std::uint32_t> idx(k);
  std::vector<float> d2(k);
  for (std::size_t i = 0; i < pts.size(); ++i) {
    const std::size_t got = tree.knn(pts[i], k, idx.data(), d2.data());
    if (got < 3) continue;
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    for (std::size_t j = 0; j < got; ++j) mean += vecd(pts[idx[j]]);
    mean /= double(got);
    Eigen::Matrix3d c = Eigen::Matrix3d::Zero();
    for (std::size_t j = 0; j < got; ++j) {
      const Eigen::Vector3d d = vecd(pts[idx[j]]) - mean;
      c += d * d.transpose();
    }
    const Eig3 e = eig3(c);
    n[i] = e.v3.cast<float>();
    if (curvature) {
      const double s = e.l1 + e.l2 + e.l3;
      (*curvature)[i] = s > 0 ? float(e.l3 / s) : 0.0f;
    }
  }
  return n;
}

std::vector<std::uint32_t> iss_keypoints(const std::vector<Point>& pts, const IssParams& p) {
  std::vector<std::uint32_t> keys;
  if (pts.empty() || !(p.salient_radius > 0)) return keys;
  const host::KdTree tree(pts);
  const float rs = float(p.salient_radius);
  std::vector<std::pair<std::uint32_t, float>> nb;
  // Zhong's weight: a point's inverse density, the number of points within the salient radius.
  std::vector<std::uint32_t> count(pts.size());
  for (std::size_t i = 0; i < pts.size(); ++i) {
    const float q[3] = {pts[i].x_mm, pts[i].y_mm, pts[i].z_mm};
    count[i] = std::uint32_t(tree.radius(q, rs, &nb));
  }
  std::vector<double> l3(pts.size(), 0.0);
  std::vector<char> candidate(pts.size(), 0);
  for (std::size_t i = 0; i < pts.size(); ++i) {
    const float q[3] = {pts[i].x_mm, pts[i].y_mm, pts[i].z_mm};
    tree.radius(q, rs, &nb);
    if (nb.size() < std::size_t(p.min_neighbors) + 1) continue;  // itself is one of them
    const Eigen::Vector3d c = vecd(pts[i]);
    Eigen::Matrix3d s = Eigen::Matrix3d::Zero();
    double wsum = 0;
    for (const auto& [j, d2] : nb) {
      const double w = 1.0 / double(count[j]);
      const Eigen::Vector3d d = vecd(pts[j]) - c;
      s += w * d * d.transpose();
      wsum += w;
    }
    const Eig3 e = eig3(s / wsum);
    l3[i] = e.l3;
    candidate[i] = (e.l1 > 0 && e.l2 > 0 && e.l2 / e.l1 < p.gamma21 && e.l3 / e.l2 < p.gamma32 && e.l3 > p.min_l3 * e.l1) ? 1 : 0;
  }
  const float rn = float(p.nonmax_radius > 0 ? p.nonmax_radius : p.salient_radius);
  for (std::size_t i = 0; i < pts.size(); ++i) {
    if (!candidate[i]) continue;
    const float q[3] = {pts[i].x_mm, pts[i].y_mm, pts[i].z_mm};
    tree.radius(q, rn, &nb);
    bool is_max = true;
    for (const auto& [j, d2] : nb)
      if (j != i && (l3[j] > l3[i] || (j < i && l3[j] == l3[i]))) {  // ties: the first point wins
        is_max = false;
        break;
      }
    if (is_max) keys.push_back(std::uint32_t(i));
  }
  return keys;
}

void pair_features(const Eigen::Vector3f& p1, const Eigen::Vector3f& n1, const Eigen::Vector3f& p2, const Eigen::Vector3f& n2,
                   float f[4]) {
  f[0] = f[1] = f[2] = f[3] = 0;
  Eigen::Vector3f d = p2 - p1;
  const float dist = d.norm();
  if (dist == 0) return;
  d /= dist;
  Eigen::Vector3f u = n1, nt = n2;
  if (std::fabs(n1.dot(d)) < std::fabs(n2.dot(d))) {  // the more parallel normal is the source
    u = n2;
    nt = n1;
    d = -d;
  }
  if (u.dot(d) < 0) u = -u;
  if (nt.dot(u) < 0) nt = -nt;
  Eigen::Vector3f v = d.cross(u);
  const float vn = v.norm();
  f[3] = dist;
  if (vn == 0) return;
  v /= vn;
  const Eigen::Vector3f w = u.cross(v);
  f[0] = std::atan2(w.dot(nt), u.dot(nt));
  f[1] = v.dot(nt);
  f[2] = u.dot(d);
}

std::vector<Fpfh> fpfh(const std::vector<Point>& pts, const std::vector<Eigen::Vector3f>& nrm, double radius,
                       const std::vector<std::uint32_t>& at) {
  constexpr int kBins = 11;
  std::vector<Fpfh> out(at.size());
  if (pts.empty()) return out;
  const host::KdTree tree(pts);
  const float r = float(radius);
  std::vector<std::pair<std::uint32_t, float>> nb;
  // Which points need an SPFH: those in `at` and their neighbours.
  std::vector<char> need(pts.size(), 0);
  for (std::uint32_t i : at) {
    const float q[3] = {pts[i].x_mm, pts[i].y_mm, pts[i].z_mm};
    tree.radius(q, r, &nb);
    need[i] = 1;
    for (const auto& [j, d2] : nb) need[j] = 1;
  }
  auto bin = [](double v, double lo, double hi) {
    const int b = int(std::floor(kBins * (v - lo) / (hi - lo)));
    return std::clamp(b, 0, kBins - 1);
  };
  std::vector<Fpfh> spfh(pts.size());
  for (std::size_t i = 0; i < pts.size(); ++i) {
    if (!need[i]) continue;
    Fpfh h{};
    const float q[3] = {pts[i].x_mm, pts[i].y_mm, pts[i].z_mm};
    tree.radius(q, r, &nb);
    std::size_t others = 0;
    for (const auto& [j, d2] : nb) others += j != i;
    if (others == 0) {
      spfh[i] = h;
      continue;
    }
    const float inc = 100.0f / float(others);
    for (const auto& [j, d2] : nb) {
      if (j == i) continue;
      float f[4];
      pair_features(vec(pts[i]), nrm[i], vec(pts[j]), nrm[j], f);
      h[std::size_t(bin(static_cast<double>(f[0]), -kPi / 2, kPi / 2))] += inc;
      h[std::size_t(kBins) + std::size_t(bin(static_cast<double>(f[1]), -1, 1))] += inc;
      h[std::size_t(2 * kBins) + std::size_t(bin(static_cast<double>(f[2]), 0, 1))] += inc;
    }
    spfh[i] = h;
  }
  for (std::size_t a = 0; a < at.size(); ++a) {
    const std::uint32_t i = at[a];
    const float q[3] = {pts[i].x_mm, pts[i].y_mm, pts[i].z_mm};
    tree.radius(q, r, &nb);
    std::array<double, 33> acc{};
    for (const auto& [j, d2] : nb) {
      if (j == i || d2 == 0) continue;
      const double w = 1.0 / double(d2);  // PCL weighs by the inverse squared distance
      for (std::size_t b = 0; b < 33; ++b) acc[b] += w * double(spfh[j][b]);
    }
    Fpfh& h = out[a];
    for (int s = 0; s < 3; ++s) {
      double sum = 0;
      const std::size_t base = std::size_t(s) * std::size_t(kBins);
      for (std::size_t b = 0; b < std::size_t(kBins); ++b) sum += acc[base + b];
      const double k = sum > 0 ? 100.0 / sum : 0.0;
      for (std::size_t b = 0; b < std::size_t(kBins); ++b) {
        const std::size_t x = base + b;
        h[x] = float(acc[x] * k) + spfh[i][x];
      }
    }
  }
  return out;
}

Transform rigid_fit(const std::vector<Eigen::Vector3d>& src, const std::vector<Eigen::Vector3d>& dst) {
  const std::size_t n = std::min(src.size(), dst.size());
  Transform t = Transform::Identity();
  if (n == 0) return t;
  Eigen::Vector3d cs = Eigen::Vector3d::Zero(), cd = Eigen::Vector3d::Zero();
  for (std::size_t i = 0; i < n; ++i) {
    cs += src[i];
    cd += dst[i];
  }
  cs /= double(n);
  cd /= double(n);
  Eigen::Matrix3d h = Eigen::Matrix3d::Zero();
  for (std::size_t i = 0; i < n; ++i) h += (dst[i] - cd) * (src[i] - cs).transpose();
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(h, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d s = Eigen::Matrix3d::Identity();
  if ((svd.matrixU() * svd.matrixV().transpose()).determinant() < 0) s(2, 2) = -1;  // a rotation, never a reflection
  const Eigen::Matrix3d r = svd.matrixU() * s * svd.matrixV().transpose();
  t.topLeftCorner<3, 3>() = r;
  t.topRightCorner<3, 1>() = cd - r * cs;
  return t;
}

namespace {

// One point-to-plane step for the pairs (a[i], b[i]), b[i] the target point bi[i] with normal
// tn[bi[i]]; the directions it leaves free into r (unconstrained, weakest, weak_axis).
Transform point_to_plane_step(const std::vector<Eigen::Vector3d>& a, const std::vector<Eigen::Vector3d>& b,
                              const std::vector<std::uint32_t>& bi, const std::vector<Eigen::Vector3f>& tn, IcpResult* r) {
  // Linearised point to plane (Low 2004): residual n.(q + w x (q - c) + t - b), unknowns (w, t),
  // turning about the pairs' centroid c, w scaled by their spread l so that the six unknowns
  // weigh alike and their eigenvalues compare.
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  for (const Eigen::Vector3d& q : a) c += q;
  c /= double(a.size());
  double l2 = 0;
  for (const Eigen::Vector3d& q : a) l2 += (q - c).squaredNorm();
  const double l = std::max(std::sqrt(l2 / double(a.size())), 1e-12);
  Eigen::Matrix<double, 6, 6> ata = Eigen::Matrix<double, 6, 6>::Zero();
  Eigen::Matrix<double, 6, 1> atb = Eigen::Matrix<double, 6, 1>::Zero();
  for (std::size_t i = 0; i < a.size(); ++i) {
    const Eigen::Vector3d n = tn[bi[i]].cast<double>();
    Eigen::Matrix<double, 6, 1> row;
    row << (a[i] - c).cross(n) / l, n;
    ata += row * row.transpose();
    atb -= row * n.dot(a[i] - b[i]);
  }
  // Directions the planes do not fix (eigenvalues below kWeak of the largest: an extrusion.s
  // length) stay where they are, and are reported.
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 6, 6>> es(ata);
  const double top = es.eigenvalues()(5);
  Eigen::Matrix<double, 6, 1> x = Eigen::Matrix<double, 6, 1>::Zero();
  r->unconstrained = 0;
  r->weakest = top > 0 ? es.eigenvalues()(0) / top : 0.0;
  const Eigen::Vector3d wt = es.eigenvectors().col(0).tail<3>();
  r->weak_axis = wt.squaredNorm() > 0.5 ? Eigen::Vector3d(wt.normalized()) : Eigen::Vector3d::Zero();
  for (int k = 0; k < 6; ++k) {
    const double ev = es.eigenvalues()(k);
    const auto v = es.eigenvectors().col(k);
    if (ev > kWeak * top) {
      x += v * (v.dot(atb) / ev);
    } else {
      int axis = 0;
      v.cwiseAbs().maxCoeff(&axis);
      r->unconstrained |= 1u << axis;
    }
  }
  const Eigen::Matrix3d rot = rotation(x.head<3>() / l);
  Transform step = Transform::Identity();
  step.topLeftCorner<3, 3>() = rot;
  step.topRightCorner<3, 1>() = c - rot * c + x.tail<3>();
  return step;
}

// ICP against a target whose tree is built already (the registration calls it many times).
IcpResult icp_on(const host::KdTree& tree, const std::vector<Point>& src_in, const std::vector<Point>& tgt, const Transform& guess,
                 const IcpParams& p, const std::vector<Eigen::Vector3f>* tn) {
  IcpResult r;
  r.transform = guess;
  const std::vector<Point> src = finite_only(src_in);
  if (src.empty() || tgt.empty()) return r;
  const float max_d2 = float(p.max_distance * p.max_distance);
  std::vector<Eigen::Vector3d> a, b;
  std::vector<std::uint32_t> bi;
  a.reserve(src.size());
  b.reserve(src.size());
  bi.reserve(src.size());
  auto correspond = [&](const Transform& t) {
    a.clear();
    b.clear();
    bi.clear();
    const Eigen::Matrix3d rot = t.topLeftCorner<3, 3>();
    const Eigen::Vector3d tr = t.topRightCorner<3, 1>();
    for (const Point& s : src) {
      const Eigen::Vector3d q = rot * vecd(s) + tr;
      const float qf[3] = {float(q.x()), float(q.y()), float(q.z())};
      const auto [j, d2] = tree.nearest(qf);
      if (d2 > max_d2) continue;
      a.push_back(q);
      b.push_back(vecd(tgt[j]));
      bi.push_back(j);
    }
  };
  for (r.iterations = 0; r.iterations < p.max_iterations;) {
    correspond(r.transform);
    if (a.size() < 3) break;
    ++r.iterations;
    Transform step = Transform::Identity();
    if (!p.point_to_plane || !tn) {
      step = rigid_fit(a, b);
    } else {
      step = point_to_plane_step(a, b, bi, *tn, &r);
    }
    r.transform = step * r.transform;
    const double turn = angle_between(Transform::Identity(), step), move = step.topRightCorner<3, 1>().norm();
    if (turn < p.rotation_epsilon && move < p.translation_epsilon) {
      r.converged = true;
      break;
    }
  }
  correspond(r.transform);
  // Point to point with the target's normals at hand: the same measure of what the planes fix,
  // at the final pairs (the step itself is not taken), so that settle() can see an extrusion.
  if (!p.point_to_plane && tn && a.size() >= 3) (void)point_to_plane_step(a, b, bi, *tn, &r);
  r.correspondences = a.size();
  r.fitness = double(a.size()) / double(src.size());
  double sum = 0;
  for (std::size_t i = 0; i < a.size(); ++i) sum += (a[i] - b[i]).squaredNorm();
  r.rmse = a.empty() ? 0.0 : std::sqrt(sum / double(a.size()));
  return r;
}

}  // namespace

IcpResult icp(const std::vector<Point>& src, const std::vector<Point>& tgt, const Transform& guess, const IcpParams& p,
              const std::vector<Eigen::Vector3f>* tn) {
  if (tgt.empty()) {  // nothing to align onto: the guess, with no correspondence
    IcpResult r;
    r.transform = guess;
    return r;
  }
  const host::KdTree tree(tgt);
  return icp_on(tree, src, tgt, guess, p, tn);
}

std::vector<Hypothesis> sac_ia(const std::vector<Point>& src, const std::vector<std::uint32_t>& keys,
                               const std::vector<Fpfh>& sf, const std::vector<Point>& tgt, const std::vector<Fpfh>& tf,
                               const std::vector<Point>& scoring, const SacIaParams& p) {
  std::vector<Hypothesis> best;
  if (keys.size() < p.samples || tgt.size() < p.samples || tf.size() != tgt.size()) return best;
  // Each keypoint's k most similar target descriptors (squared distance between histograms).
  const std::size_t k = std::min<std::size_t>(p.k_correspondences, tgt.size());
  std::vector<std::uint32_t> similar(keys.size() * k);
  std::vector<std::pair<float, std::uint32_t>> d(tgt.size());
  for (std::size_t i = 0; i < keys.size(); ++i) {
    for (std::size_t j = 0; j < tgt.size(); ++j) {
      float s = 0;
      for (std::size_t b = 0; b < 33; ++b) {
        const float x = sf[i][b] - tf[j][b];
        s += x * x;
      }
      d[j] = {s, std::uint32_t(j)};
    }
    std::partial_sort(d.begin(), d.begin() + std::ptrdiff_t(k), d.end());
    for (std::size_t c = 0; c < k; ++c) similar[i * k + c] = d[c].second;
  }
  const host::KdTree tree(tgt);
  const double m = p.max_correspondence_distance;
  const double min_d2 = p.min_sample_distance * p.min_sample_distance;
  Rng rng(p.seed);
  std::vector<std::size_t> pick;
  std::vector<Eigen::Vector3d> a, b;
  // The mean Huber error of t; abandoned (+inf) once it cannot come below `bound`, which is all a
  // hypothesis's error is compared with: the terms are not negative, so the sum only grows, and a
  // hypothesis scored to the end gets the same error to the bit as without the bound.
  const double n_scoring = double(scoring.size());
  auto score = [&](const Transform& t, double bound) {
    double e = 0;
    for (std::size_t i = 0; i < scoring.size(); ++i) {
      const Point q = apply(t, scoring[i]);
      const float qf[3] = {q.x_mm, q.y_mm, q.z_mm};
      e += huber(std::sqrt(double(tree.nearest(qf).second)), m);
      if ((i & 63) == 63 && e / n_scoring >= bound) return std::numeric_limits<double>::infinity();
    }
    return e / n_scoring;
  };
  for (unsigned it = 0; it < p.max_iterations; ++it) {
    // Samples far enough apart (PCL gives up on the distance after as many tries as keypoints).
    pick.clear();
    for (std::size_t tries = 0; pick.size() < p.samples && tries < 4 * keys.size() + 100; ++tries) {
      const std::size_t c = rng.below(std::uint32_t(keys.size()));
      bool ok = true;
      for (std::size_t q : pick)
        ok = ok && q != c && (vecd(src[keys[q]]) - vecd(src[keys[c]])).squaredNorm() >= min_d2;
      if (ok) pick.push_back(c);
    }
    if (pick.size() < p.samples) continue;
    a.clear();
    b.clear();
    for (std::size_t q : pick) {
      a.push_back(vecd(src[keys[q]]));
      b.push_back(vecd(tgt[similar[q * k + rng.below(std::uint32_t(k))]]));
    }
    const Hypothesis h{rigid_fit(a, b), 0.0};
    // Keep the best `keep` that differ from each other; a better one replaces its near twin.
    auto twin = std::find_if(best.begin(), best.end(), [&](const Hypothesis& x) {
      return angle_between(x.transform, h.transform) < 10.0 * kPi / 180.0 &&
             (x.transform.topRightCorner<3, 1>() - h.transform.topRightCorner<3, 1>()).norm() < 5.0 * m;
    });
    // The error it must beat to be kept (strictly, as below); none while there is room.
    double bound = std::numeric_limits<double>::infinity();
    if (!p.prune) {
    } else if (twin != best.end()) {
      bound = twin->error;
    } else if (best.size() >= p.keep) {
      bound = std::max_element(best.begin(), best.end(), [](const Hypothesis& x, const Hypothesis& y) { return x.error < y.error; })->error;
    }
    const double e = score(h.transform, bound);
    if (twin != best.end()) {
      if (e < twin->error) *twin = {h.transform, e};
    } else if (best.size() < p.keep) {
      best.push_back({h.transform, e});
    } else {
      auto worst = std::max_element(best.begin(), best.end(), [](const Hypothesis& x, const Hypothesis& y) { return x.error < y.error; });
      if (e < worst->error) *worst = {h.transform, e};
    }
  }
  std::sort(best.begin(), best.end(), [](const Hypothesis& x, const Hypothesis& y) { return x.error < y.error; });
  return best;
}

namespace {

// The mean of min(d, tau)^2 over pts moved by t, d the distance to the nearest target point's
// tangent plane (to the point itself beyond tau): the fit of the surfaces, not of the target's
// sampling grid.
double truncated(const host::KdTree& tree, const std::vector<Point>& tgt, const std::vector<Eigen::Vector3f>& tn,
                 const std::vector<Point>& pts, const Transform& t, double tau) {
  double e = 0;
  for (const Point& p : pts) {
    const Point q = apply(t, p);
    const float qf[3] = {q.x_mm, q.y_mm, q.z_mm};
    const auto [j, d2] = tree.nearest(qf);
    const double plane = tn[j].cast<double>().dot(vecd(q) - vecd(tgt[j]));
    e += double(d2) > tau * tau ? tau * tau : plane * plane;
  }
  return pts.empty() ? 0.0 : e / double(pts.size());
}

// A pose's score: the mean squared distance, a point without a partner within d counted at d.
double score(const IcpResult& r, double d) { return r.fitness * r.rmse * r.rmse + (1.0 - r.fitness) * d * d; }

// ICP; then, given the target's normals, the slide along the least-fixed direction (when that is
// mostly a translation: an extrusion's length) that matches the two clouds' extents, when they
// span the same stretch along it (within 2%; 0.1% and 99.9% quantiles, so a stray point does not
// move them), ICP again, and the better of the two by score(). `weak`: the planes fix that
// direction hardly at all (below 1e-3 of the best-fixed one), so only the ends can. Point to point
// needs the slide as much: on a grid-sampled extrusion its pairs lock in a whole sampling step
// along it, a fixed point (1.99 mm off, steps of 1e-17 rad, from half of 20 poses 2 degrees off).
struct Settled {
  IcpResult icp, unslid;
  bool weak = false, slid = false;
  double span_source = 0, span_target = 0;
};
Settled settle(const host::KdTree& tree, const std::vector<Point>& src, const std::vector<Point>& tgt, const Transform& guess,
               const IcpParams& p, const std::vector<Eigen::Vector3f>* tn) {
  Settled s;
  s.icp = s.unslid = icp_on(tree, src, tgt, guess, p, tn);
  if (!tn || s.icp.weak_axis.squaredNorm() == 0) return s;
  s.weak = s.icp.weakest < 1e-3;
  const Eigen::Vector3d ax = s.icp.weak_axis;
  auto extent = [&](const std::vector<Point>& pts, const Transform& t, double* lo, double* hi) {
    std::vector<double> v;
    v.reserve(pts.size());
    for (const Point& q : pts)
      if (is_finite(q)) v.push_back(ax.dot(vecd(apply(t, q))));
    const std::size_t k = v.size() / 1000;
    std::nth_element(v.begin(), v.begin() + std::ptrdiff_t(k), v.end());
    *lo = v[k];
    std::nth_element(v.begin(), v.begin() + std::ptrdiff_t(v.size() - 1 - k), v.end());
    *hi = v[v.size() - 1 - k];
  };
  double slo = 0, shi = 0, tlo = 0, thi = 0;
  extent(src, s.icp.transform, &slo, &shi);
  extent(tgt, Transform::Identity(), &tlo, &thi);
  s.span_source = shi - slo;
  s.span_target = thi - tlo;
  if (!(std::fabs(s.span_source - s.span_target) < 0.02 * s.span_target)) return s;
  Transform slide = Transform::Identity();
  slide.topRightCorner<3, 1>() = ax * (0.5 * (tlo + thi) - 0.5 * (slo + shi));
  IcpResult b = icp_on(tree, src, tgt, slide * s.icp.transform, p, tn);
  b.iterations += s.icp.iterations;
  if (score(b, p.max_distance) <= score(s.icp, p.max_distance)) {
    s.icp = b;
    s.slid = true;
  }
  return s;
}

// Refuses a cloud a rigid transform cannot be found from: too few points, or all on a line.
bool usable_cloud(const std::vector<Point>& c, const char* name, std::string* err) {
  if (c.size() < 10) {
    *err = std::string(name) + " has " + std::to_string(c.size()) + " finite points: a rigid transform needs at least 10";
    return false;
  }
  const Eig3 e = spread(c);
  if (!(e.l2 > 1e-12 * e.l1)) {
    *err = std::string(name) + "'s points all lie on a line: it does not determine a rotation about that line";
    return false;
  }
  return true;
}

// The fine stage: the thinned SOURCE onto the whole TARGET (with its normals) from a pose.
struct FineStage {
  const host::KdTree& tree;
  const std::vector<Point>& fs;
  const std::vector<Point>& tgt;
  const std::vector<Eigen::Vector3f>& tn;
  IcpParams fp;
  double max_distance, resolution, fine_leaf, coarse_leaf;
  Settled from(const Transform& start, double* distance) const {
    IcpParams p = fp;
    if (max_distance > 0) {
      *distance = p.max_distance = max_distance;
      return settle(tree, fs, tgt, start, p, &tn);
    }
    // From the data: first within the coarse grid's reach, then within a few spacings of the result.
    p.max_distance = 2.0 * coarse_leaf;
    const IcpResult first = icp_on(tree, fs, tgt, start, p, &tn);
    *distance = p.max_distance = std::max(3.0 * std::max(resolution, fine_leaf), 3.0 * first.rmse);
    Settled f = settle(tree, fs, tgt, first.transform, p, &tn);
    f.icp.iterations += first.iterations;
    return f;
  }
};

// SAC-IA's hypotheses: ISS keypoints of the coarse SOURCE (every point when too few), FPFH
// features of both coarse clouds, and SOURCE where it is.
std::vector<Hypothesis> coarse_hypotheses(const std::vector<Point>& cs, const std::vector<Point>& ct,
                                          const std::vector<Eigen::Vector3f>& ns, const std::vector<Eigen::Vector3f>& nt,
                                          const std::vector<Point>& scoring, const RegisterOptions& o, double diag,
                                          RegisterResult* r) {
  const double L = r->coarse_leaf;
  IssParams ip;
  ip.salient_radius = 3.0 * L;
  ip.nonmax_radius = 2.0 * L;
  std::vector<std::uint32_t> keys = iss_keypoints(cs, ip);
  if (keys.size() < 20) {  // too few corners to sample from: every point is a candidate
    keys.resize(cs.size());
    std::iota(keys.begin(), keys.end(), 0u);
  }
  r->keypoints = keys.size();
  std::vector<std::uint32_t> all(ct.size());
  std::iota(all.begin(), all.end(), 0u);
  const std::vector<Fpfh> sf = fpfh(cs, ns, r->feature_radius, keys), tf = fpfh(ct, nt, r->feature_radius, all);
  SacIaParams sp;
  sp.min_sample_distance = 0.1 * diag;
  sp.max_correspondence_distance = 2.0 * L;
  sp.seed = o.seed;
  std::vector<Hypothesis> hyp = sac_ia(cs, keys, sf, ct, tf, scoring, sp);
  // SOURCE where it is, too: a scan already near its nominal (a calibrated cell) keeps its pose
  // when nothing fits better.
  hyp.push_back({Transform::Identity(), 0.0});
  return hyp;
}

// Each hypothesis refined on the coarse clouds (point to plane, and the slide along an
// extrusion), then probed at full resolution (5,000 of the fine source's points, point to plane
// within two coarse leaves) and scored by truncated(): a symmetric part's turned twin fits the
// coarse grid about as well as the pose, not the whole target. Returns the pose to start the fine
// stage from.
Transform pick_hypothesis(const std::vector<Hypothesis>& hyp, const std::vector<Point>& ct,
                          const std::vector<Eigen::Vector3f>& nt, const std::vector<Point>& scoring, const FineStage& fine,
                          double diag, RegisterResult* r) {
  const double L = r->coarse_leaf;
  IcpParams cp;
  cp.point_to_plane = true;
  cp.max_distance = 2.0 * L;
  cp.max_iterations = 30;
  cp.rotation_epsilon = 1e-6;
  cp.translation_epsilon = 1e-4 * L;
  IcpParams wide = cp;
  wide.max_distance = r->feature_radius;
  IcpParams pp = fine.fp;
  pp.point_to_plane = true;
  pp.max_distance = 2.0 * L;
  pp.max_iterations = 30;
  pp.rotation_epsilon = 1e-6;
  pp.translation_epsilon = 1e-5 * diag;
  const std::vector<Point> probe = spread_sample(fine.fs, 5000);
  const host::KdTree ctree(ct);
  // Scored by the truncated squared distance to the target's tangent planes (at three fine
  // spacings): a stray return costs every pose the same, so only the fit of the surfaces
  // tells them apart.
  const double tau = 3.0 * std::max(r->resolution, r->fine_leaf);
  struct Probed {
    Transform t;
    double score, coarse_error;
  };
  std::vector<Probed> pr;
  auto distinct = [&](const Transform& a, const Transform& b) {
    return angle_between(a, b) > 10.0 * kPi / 180.0 || (a.topRightCorner<3, 1>() - b.topRightCorner<3, 1>()).norm() > 5.0 * L;
  };
  for (const Hypothesis& h : hyp) {
    // First within the feature radius, then within 2 L: a hypothesis a few leaves off across a
    // plate pairs the plate alone within 2 L, and the web it would need is out of reach.
    const Transform c = settle(ctree, scoring, ct, icp_on(ctree, scoring, ct, h.transform, wide, &nt).transform, cp, &nt).icp.transform;
    bool seen = false;
    for (const Probed& q : pr) seen = seen || !distinct(q.t, c);
    if (seen) continue;
    const Settled f = settle(fine.tree, probe, fine.tgt, c, pp, &fine.tn);
    pr.push_back({f.icp.transform, truncated(fine.tree, fine.tgt, fine.tn, probe, f.icp.transform, tau), h.error});
  }
  std::sort(pr.begin(), pr.end(), [](const Probed& x, const Probed& y) { return x.score < y.score; });
  // Of poses that fit within 5% of the best (a view that fits more than one way), the smallest rotation.
  std::size_t win = 0;
  for (std::size_t i = 1; i < pr.size(); ++i) {
    if (!distinct(pr[i].t, pr[0].t) || pr[i].score > 1.05 * pr[0].score + 1e-12 * L * L) continue;
    r->ambiguous = true;
    if (rotation_deg(pr[i].t) < rotation_deg(pr[win].t)) win = i;
  }
  r->coarse_error = pr[win].coarse_error;
  r->hypotheses = unsigned(pr.size());
  return pr[win].t;
}

}  // namespace

bool register_clouds(const std::vector<Point>& src_in, const std::vector<Point>& tgt_in, const RegisterOptions& o,
                     RegisterResult* r, std::string* err) {
  using Clock = std::chrono::steady_clock;
  const std::vector<Point> src = finite_only(src_in), tgt = finite_only(tgt_in);
  r->source_points = src.size();
  r->target_points = tgt.size();
  if (!usable_cloud(src, "SOURCE", err) || !usable_cloud(tgt, "TARGET", err)) return false;
  r->resolution = resolution(tgt);
  const double diag = diagonal(tgt);
  // The coarse stage's grid: about 100 voxels across the target, never finer than twice its spacing.
  r->coarse_leaf = o.coarse_leaf > 0 ? o.coarse_leaf : std::max(2.0 * r->resolution, diag / 100.0);
  r->fine_leaf = o.fine_leaf >= 0 ? o.fine_leaf : std::max(r->resolution, r->coarse_leaf / 5.0);
  const double L = r->coarse_leaf;
  r->feature_radius = 5.0 * L;
  const auto t0 = Clock::now();
  // The fine stage's clouds: SOURCE thinned, TARGET whole with its normals.
  const std::vector<Point> fs = voxel(src, r->fine_leaf);
  IcpParams fp;
  fp.max_iterations = o.max_iterations;
  // After the coarse stage the fine one minimises the distance to the target's tangent planes:
  // point-to-point pairs on an extrusion sampled on a grid lock in at whole grid steps along it.
  fp.point_to_plane = o.method != Method::kIcp;
  // Converged when a step turns less than 1e-7 rad and moves less than 1e-6 of the target's size
  // (0.3 um on a 300 mm plate): far below any scan's noise, above what noisy pairs jitter by.
  fp.rotation_epsilon = 1e-7;
  fp.translation_epsilon = 1e-6 * diag;
  std::vector<Eigen::Vector3f> tn;
  // Every method: point to point uses them only to find the direction an extrusion slides along.
  tn = normals(tgt, 10);
  const host::KdTree ttree(tgt);
  const FineStage fine{ttree, fs, tgt, tn, fp, o.max_distance, r->resolution, r->fine_leaf, L};
  Transform guess = Transform::Identity();
  if (o.method == Method::kSacIaIcp) {
    const std::vector<Point> cs = voxel(src, L), ct = voxel(tgt, L);
    r->coarse_source = cs.size();
    r->coarse_target = ct.size();
    const std::vector<Eigen::Vector3f> ns = normals(cs, 10), nt = normals(ct, 10);
    const std::vector<Point> scoring = spread_sample(cs, 1000);
    const std::vector<Hypothesis> hyp = coarse_hypotheses(cs, ct, ns, nt, scoring, o, diag, r);
    if (hyp.size() < 2) {
      *err = "the coarse alignment found no hypothesis (too few distinct keypoints in SOURCE)";
      return false;
    }
    guess = pick_hypothesis(hyp, ct, nt, scoring, fine, diag, r);
  }
  const auto t1 = Clock::now();
  r->seconds_coarse = std::chrono::duration<double>(t1 - t0).count();
  Settled best = fine.from(guess, &r->fine_distance);
  // A symmetric target: the pose's images under its symmetries fit alike; the smallest rotation.
  for (const Transform& sym : o.symmetries) {
    const Transform image = sym * best.icp.transform;
    if (rotation_deg(image) + 1e-6 >= rotation_deg(best.icp.transform)) continue;
    r->ambiguous = true;
    best = fine.from(image, &r->fine_distance);
  }
  r->fine = best.icp;
  r->weak = best.weak;
  r->slid = best.slid;
  r->span_source = best.span_source;
  r->span_target = best.span_target;
  r->unslid = best.unslid.transform;
  r->unslid_rmse = best.unslid.rmse;
  r->transform = r->fine.transform;
  r->seconds_fine = std::chrono::duration<double>(Clock::now() - t1).count();
  return true;
}

}  // namespace seamstream::reg
