#include "seamstream/host/metrics.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>

namespace seamstream {

namespace {
struct Keyed {
  std::uint64_t key;
  float x, y, z;
};
inline std::uint64_t key_of(std::int64_t i, std::int64_t j, std::int64_t k) {
  // 21 bits per axis after offsetting; the grid spans at most 2^21 cells per axis here.
  const std::uint64_t o = 1u << 20;
  return ((static_cast<std::uint64_t>(i) + o) & 0x1FFFFF) << 42 |
         ((static_cast<std::uint64_t>(j) + o) & 0x1FFFFF) << 21 | ((static_cast<std::uint64_t>(k) + o) & 0x1FFFFF);
}

// The kept points sorted by cell, and each occupied cell's run of them found in O(1): an open-addressed
// table of 2^n >= 2 x the cells (a key is 63 bits, so ~0 marks an empty slot).
class Grid {
 public:
  Grid(const std::vector<Point>& kept, const float lo[3], double inv) : lo_{lo[0], lo[1], lo[2]}, inv_(inv) {
    pts_.reserve(kept.size());
    for (const Point& p : kept) pts_.push_back({key_of(cell(p.x_mm, 0), cell(p.y_mm, 1), cell(p.z_mm, 2)), p.x_mm, p.y_mm, p.z_mm});
    std::sort(pts_.begin(), pts_.end(), [](const Keyed& a, const Keyed& b) { return a.key < b.key; });
    std::size_t cells = 0;
    for (std::size_t i = 0; i < pts_.size(); ++i) cells += i == 0 || pts_[i].key != pts_[i - 1].key;
    std::size_t n = 64;
    while (n < 2 * cells) n *= 2;
    slots_.assign(n, Slot{kEmpty, 0, 0});
    mask_ = n - 1;
    for (std::size_t b = 0, e; b < pts_.size(); b = e) {
      for (e = b + 1; e < pts_.size() && pts_[e].key == pts_[b].key;) ++e;
      std::size_t s = static_cast<std::size_t>(mix(pts_[b].key) & mask_);
      while (slots_[s].key != kEmpty) s = (s + 1) & mask_;
      slots_[s] = Slot{pts_[b].key, b, e};
    }
  }
  std::int64_t cell(float v, int a) const {
    return static_cast<std::int64_t>(std::floor(static_cast<double>(v - lo_[a]) * inv_));
  }
  // The kept points of cell `key`: [first, last).
  const Keyed* find(std::uint64_t key, const Keyed** last) const {
    for (std::size_t s = static_cast<std::size_t>(mix(key) & mask_);; s = (s + 1) & mask_) {
      if (slots_[s].key == key) {
        *last = pts_.data() + slots_[s].end;
        return pts_.data() + slots_[s].begin;
      }
      if (slots_[s].key == kEmpty) {
        *last = nullptr;
        return nullptr;
      }
    }
  }
  const std::vector<Keyed>& points() const { return pts_; }

 private:
  static constexpr std::uint64_t kEmpty = ~std::uint64_t{0};
  struct Slot {
    std::uint64_t key;
    std::size_t begin, end;
  };
  static std::uint64_t mix(std::uint64_t k) {
    k ^= k >> 33;
    k *= 0xff51afd7ed558ccdULL;
    return k ^ (k >> 29);
  }
  float lo_[3];
  double inv_;
  std::vector<Keyed> pts_;
  std::vector<Slot> slots_;
  std::size_t mask_ = 0;
};

// The squared distance as the brute-force reference computes it (float differences, double sums).
inline double dist2(const Keyed& k, const Point& q) {
  const double dx = static_cast<double>(k.x - q.x_mm), dy = static_cast<double>(k.y - q.y_mm), dz = static_cast<double>(k.z - q.z_mm);
  return dx * dx + dy * dy + dz * dz;
}

// From shell `r0` on (cells at Chebyshev distance r from the query's), until a shell's nearest possible
// point, (r - 1) cells away, is farther than the best found; past 24 shells, every kept point.
double search_from(const Grid& grid, const Point& q, std::int64_t r0, double best, double g) {
  const std::int64_t ci = grid.cell(q.x_mm, 0), cj = grid.cell(q.y_mm, 1), ck = grid.cell(q.z_mm, 2);
  for (std::int64_t r = r0; r <= 24; ++r) {
    if (best < std::numeric_limits<double>::max()) {
      const double reach = static_cast<double>(r - 1) * g;
      if (reach > 0 && reach * reach > best) break;
    }
    for (std::int64_t di = -r; di <= r; ++di)
      for (std::int64_t dj = -r; dj <= r; ++dj)
        for (std::int64_t dk = -r; dk <= r; ++dk) {
          if (std::max({std::llabs(di), std::llabs(dj), std::llabs(dk)}) != r) continue;
          const Keyed* last = nullptr;
          for (const Keyed* it = grid.find(key_of(ci + di, cj + dj, ck + dk), &last); it != last; ++it) best = std::min(best, dist2(*it, q));
        }
  }
  if (best == std::numeric_limits<double>::max() || best > (24.0 * g) * (24.0 * g))
    for (const Keyed& k : grid.points()) best = std::min(best, dist2(k, q));  // far from everything kept: exhaustive
  return best;
}
}  // namespace

GeometricError geometric_error(const std::vector<Point>& input, const std::vector<Point>& kept) {
  GeometricError e;
  if (kept.empty() || input.empty()) return e;
  // Grid cell: about 2 kept points per cell on a surface.
  float lo[3] = {std::numeric_limits<float>::max(), std::numeric_limits<float>::max(), std::numeric_limits<float>::max()};
  float hi[3] = {-lo[0], -lo[0], -lo[0]};
  for (const Point& p : kept) {
    const float v[3] = {p.x_mm, p.y_mm, p.z_mm};
    for (int a = 0; a < 3; ++a) {
      lo[a] = std::min(lo[a], v[a]);
      hi[a] = std::max(hi[a], v[a]);
    }
  }
  double ext[3], area = 0;
  for (int a = 0; a < 3; ++a) ext[a] = std::max(1e-6, static_cast<double>(hi[a] - lo[a]));
  area = ext[0] * ext[1] + ext[1] * ext[2] + ext[0] * ext[2];
  double g = std::sqrt(2.0 * area / static_cast<double>(kept.size()));
  const double maxext = std::max({ext[0], ext[1], ext[2]});
  g = std::max(g, maxext / 1.0e6);
  const Grid grid(kept, lo, 1.0 / g);
  // The input by cell: the kept points of a cell's 27 (shells 0 and 1, which every search takes) gathered
  // once for all its input points; a point whose nearest is not then nearer than a cell (g) searches on.
  std::vector<std::pair<std::uint64_t, std::size_t>> order;
  order.reserve(input.size());
  for (std::size_t i = 0; i < input.size(); ++i) {
    const Point& q = input[i];
    if (!std::isfinite(q.x_mm) || !std::isfinite(q.y_mm) || !std::isfinite(q.z_mm)) continue;
    order.emplace_back(key_of(grid.cell(q.x_mm, 0), grid.cell(q.y_mm, 1), grid.cell(q.z_mm, 2)), i);
  }
  std::sort(order.begin(), order.end());
  std::vector<double> nearest2(input.size(), 0.0);
  std::vector<Keyed> near;
  for (std::size_t b = 0, e2; b < order.size(); b = e2) {
    for (e2 = b + 1; e2 < order.size() && order[e2].first == order[b].first;) ++e2;
    const Point& q0 = input[order[b].second];
    const std::int64_t ci = grid.cell(q0.x_mm, 0), cj = grid.cell(q0.y_mm, 1), ck = grid.cell(q0.z_mm, 2);
    near.clear();
    for (std::int64_t di = -1; di <= 1; ++di)
      for (std::int64_t dj = -1; dj <= 1; ++dj)
        for (std::int64_t dk = -1; dk <= 1; ++dk) {
          const Keyed* last = nullptr;
          const Keyed* it = grid.find(key_of(ci + di, cj + dj, ck + dk), &last);
          near.insert(near.end(), it, last);
        }
    for (std::size_t k = b; k < e2; ++k) {
      const Point& q = input[order[k].second];
      double best = std::numeric_limits<double>::max();
      for (const Keyed& c : near) best = std::min(best, dist2(c, q));
      if (!(best < std::numeric_limits<double>::max() && g * g > best)) best = search_from(grid, q, 2, best, g);
      nearest2[order[k].second] = best;
    }
  }
  double sum = 0, sum2 = 0, mx = 0;
  std::size_t n = 0;
  for (std::size_t i = 0; i < input.size(); ++i) {  // in the input's order: the sums as before
    const Point& q = input[i];
    if (!std::isfinite(q.x_mm) || !std::isfinite(q.y_mm) || !std::isfinite(q.z_mm)) continue;
    const double d = std::sqrt(nearest2[i]);
    sum += d;
    sum2 += d * d;
    mx = std::max(mx, d);
    ++n;
  }
  e.points = n;
  if (n) {
    e.mean_mm = sum / static_cast<double>(n);
    e.rms_mm = std::sqrt(sum2 / static_cast<double>(n));
    e.max_mm = mx;
  }
  return e;
}

}  // namespace seamstream
