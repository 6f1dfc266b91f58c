// Whole-cloud filters. See host/filters.hpp and docs/filters.md.
#include "seamstream/host/filters.hpp"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <limits>

#include "kdtree.hpp"

namespace seamstream::filters {

namespace {


struct Keyed {
  std::uint32_t key, i;  // voxel key, index of the point in the input
};

// Sorts by key, equal keys in the order given: a least-significant-digit radix sort in as few passes
// of at most 12 bits as the largest key needs (two up to 2^24 voxels, three beyond), the digits
// split evenly between them. Each pass is stable, so on keys given in index order the result is the
// order by (key, index) a comparison sort gives.
void radix_sort(std::vector<Keyed>& v, std::uint32_t max_key) {
  const auto bits = static_cast<unsigned>(std::bit_width(max_key));
  if (bits == 0) return;  // one voxel
  const unsigned passes = (bits + 11) / 12, width = (bits + passes - 1) / passes;
  const std::uint32_t mask = (1u << width) - 1;
  std::vector<Keyed> tmp(v.size());
  std::vector<std::size_t> start(std::size_t{1} << width);
  for (unsigned pass = 0, shift = 0; pass < passes; ++pass, shift += width) {
    std::fill(start.begin(), start.end(), 0);
    for (const Keyed& k : v) ++start[(k.key >> shift) & mask];
    std::size_t sum = 0;
    for (std::size_t& s : start) {
      const std::size_t n = s;
      s = sum;
      sum += n;
    }
    for (const Keyed& k : v) tmp[start[(k.key >> shift) & mask]++] = k;
    v.swap(tmp);
  }
}

}  // namespace

std::vector<Point> pass_through(const std::vector<Point>& in, const std::vector<Limit>& limits, Counts* c) {
  std::vector<Point> out;
  out.reserve(in.size());
  c->in += in.size();
  for (const Point& p : in) {
    if (!is_finite(p)) {
      ++c->nonfinite;
      continue;
    }
    bool keep = true;
    for (const Limit& l : limits) {
      const float v = coord(p, l.axis);
      keep = keep && !(v < l.lo || v > l.hi);
    }
    if (keep) out.push_back(p);
    else ++c->outside;
  }
  c->out += out.size();
  return out;
}

bool statistical_outliers(const std::vector<Point>& in, unsigned k, double mult, std::vector<Point>* out, Counts* c,
                          double* threshold, std::string* err) {
  std::vector<Point> pts;
  pts.reserve(in.size());
  for (const Point& p : in)
    if (is_finite(p)) pts.push_back(p);
  if (k == 0 || pts.size() <= k) {
    *err = "statistical outlier removal needs more than K = " + std::to_string(k) + " finite points; the cloud has " +
           std::to_string(pts.size());
    return false;
  }
  c->in += in.size();
  c->nonfinite += in.size() - pts.size();
  const host::KdTree tree(pts);
  // Each point's mean distance to its k nearest others: the search returns the point itself
  // first, at distance 0 (or a duplicate of it, also at 0), as PCL's does. Squared distances in
  // float, their roots summed in double, the mean stored as float: PCL's arithmetic.
  std::vector<float> mean_d(pts.size());
  std::vector<std::uint32_t> idx(k + 1);
  std::vector<float> d2(k + 1);
  for (std::size_t i = 0; i < pts.size(); ++i) {
    const float q[3] = {pts[i].x_mm, pts[i].y_mm, pts[i].z_mm};
    const std::size_t got = tree.knn(q, k + 1, idx.data(), d2.data());
    double sum = 0;
    for (std::size_t j = 1; j < got; ++j) sum += std::sqrt(static_cast<double>(d2[j]));
    mean_d[i] = static_cast<float>(sum / static_cast<double>(k));
  }
  double sum = 0, sq = 0;
  for (float d : mean_d) {
    sum += static_cast<double>(d);
    sq += static_cast<double>(d * d);  // the product in float, as PCL
  }
  const double n = static_cast<double>(mean_d.size());
  const double mean = sum / n, var = (sq - sum * sum / n) / (n - 1.0);
  *threshold = mean + mult * std::sqrt(var);
  out->clear();
  out->reserve(pts.size());
  for (std::size_t i = 0; i < pts.size(); ++i) {
    if (static_cast<double>(mean_d[i]) > *threshold) ++c->outliers;
    else out->push_back(pts[i]);
  }
  c->out += out->size();
  return true;
}

namespace {
// The bounds of the finite points of `in` (their count returned; the others counted in c).
std::size_t finite_bounds(const std::vector<Point>& in, float lo[3], float hi[3], Counts* c) {
  for (unsigned a = 0; a < 3; ++a) {
    lo[a] = std::numeric_limits<float>::max();
    hi[a] = -std::numeric_limits<float>::max();
  }
  std::size_t finite_n = 0;
  for (const Point& p : in) {
    if (!is_finite(p)) {
      ++c->nonfinite;
      continue;
    }
    ++finite_n;
    for (unsigned a = 0; a < 3; ++a) {
      lo[a] = std::min(lo[a], coord(p, a));
      hi[a] = std::max(hi[a], coord(p, a));
    }
  }
  return finite_n;
}

// The grid over [lo, hi] at the inverse leaf `inv`: its first index and its size per axis.
// PCL's arithmetic: the inverse leaf in float, indices floor(x * inverse) in float.
// The counts are judged in double before anything is converted to an integer: a float product
// beyond int64's range (a leaf of 1e-30) converted to a negative count and passed (it did), and an
// infinite inverse times a zero extent is NaN. Every index, not only the span, must fit 31 bits.
bool voxel_layout(const float lo[3], const float hi[3], float inv, std::int32_t min_b[3], std::int32_t div[3], std::string* err) {
  constexpr double kMaxVoxels = static_cast<double>(std::numeric_limits<std::int32_t>::max());
  double span = 1;
  for (unsigned a = 0; a < 3; ++a) {
    const double d = std::floor(static_cast<double>((hi[a] - lo[a]) * inv)) + 1.0;
    const double b_lo = std::floor(static_cast<double>(lo[a] * inv)), b_hi = std::floor(static_cast<double>(hi[a] * inv));
    span *= d;
    if (!std::isfinite(inv) || !(span <= kMaxVoxels) || !(std::fabs(b_lo) <= kMaxVoxels) || !(std::fabs(b_hi) <= kMaxVoxels) ||
        !(b_hi - b_lo + 1.0 <= kMaxVoxels)) {
      *err = "the voxel leaf is too small for this cloud: more than 2^31 voxels, or a voxel index beyond 2^31 "
             "(PCL returns such a cloud unfiltered)";
      return false;
    }
    min_b[a] = static_cast<std::int32_t>(b_lo);
    div[a] = static_cast<std::int32_t>(b_hi) - min_b[a] + 1;
  }
  if (static_cast<double>(div[0]) * div[1] * div[2] > kMaxVoxels) {
    *err = "the voxel leaf is too small for this cloud: more than 2^31 voxels (PCL returns such a cloud unfiltered)";
    return false;
  }
  return true;
}

// The point a voxel, keys[s, e), leaves: its centroid (the first point's other fields), or with
// `nearest` the first point nearest the centroid, in input order.
Point voxel_point(const std::vector<Point>& in, const std::vector<Keyed>& keys, std::size_t s, std::size_t e, bool nearest) {
  double m[3] = {0, 0, 0};
  for (std::size_t j = s; j < e; ++j) {
    const Point& p = in[keys[j].i];
    m[0] += static_cast<double>(p.x_mm);
    m[1] += static_cast<double>(p.y_mm);
    m[2] += static_cast<double>(p.z_mm);
  }
  const double cnt = static_cast<double>(e - s);
  for (double& v : m) v /= cnt;
  if (nearest) {
    std::size_t best = keys[s].i;
    double bd = std::numeric_limits<double>::max();
    for (std::size_t j = s; j < e; ++j) {
      const Point& p = in[keys[j].i];
      const double dx = static_cast<double>(p.x_mm) - m[0], dy = static_cast<double>(p.y_mm) - m[1],
                   dz = static_cast<double>(p.z_mm) - m[2];
      const double d = dx * dx + dy * dy + dz * dz;
      if (d < bd) {
        bd = d;
        best = keys[j].i;
      }
    }
    return in[best];
  }
  Point p = in[keys[s].i];
  p.x_mm = static_cast<float>(m[0]);
  p.y_mm = static_cast<float>(m[1]);
  p.z_mm = static_cast<float>(m[2]);
  return p;
}
}  // namespace

bool voxel_grid(const std::vector<Point>& in, float leaf, bool nearest, std::vector<Point>* out, Counts* c,
                std::string* err) {
  if (!(leaf > 0.0f) || !std::isfinite(leaf)) {
    *err = "the voxel leaf must be a positive length";
    return false;
  }
  if (in.size() > std::numeric_limits<std::uint32_t>::max()) {
    *err = "the voxel grid takes at most 2^32 - 1 points at once";
    return false;
  }
  c->in += in.size();
  float lo[3], hi[3];
  const std::size_t finite_n = finite_bounds(in, lo, hi, c);
  out->clear();
  if (finite_n == 0) return true;
  const float inv = 1.0f / leaf;
  std::int32_t min_b[3], div[3];
  if (!voxel_layout(lo, hi, inv, min_b, div, err)) return false;
  // Keys of the finite points, each with its index into `in` (in input order, so the stable sort
  // keeps a voxel's points in input order).
  std::vector<Keyed> keys;
  keys.reserve(finite_n);
  std::uint32_t max_key = 0;
  for (std::size_t i = 0; i < in.size(); ++i) {
    if (!is_finite(in[i])) continue;
    std::int64_t ijk[3];
    for (unsigned a = 0; a < 3; ++a)
      ijk[a] = static_cast<std::int64_t>(std::floor(coord(in[i], a) * inv) - static_cast<float>(min_b[a]));
    const auto key = static_cast<std::uint32_t>(ijk[0] + ijk[1] * div[0] + ijk[2] * div[0] * div[1]);
    keys.push_back({key, static_cast<std::uint32_t>(i)});
    max_key = std::max(max_key, key);
  }
  radix_sort(keys, max_key);
  for (std::size_t s = 0; s < keys.size();) {
    std::size_t e = s;
    while (e < keys.size() && keys[e].key == keys[s].key) ++e;
    out->push_back(voxel_point(in, keys, s, e, nearest));
    c->merged += e - s - 1;
    s = e;
  }
  c->out += out->size();
  return true;
}

}  // namespace seamstream::filters
