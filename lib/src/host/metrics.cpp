#include "seamstream/host/metrics.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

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
  const double inv = 1.0 / g;
  std::vector<Keyed> grid;
  grid.reserve(kept.size());
  for (const Point& p : kept) {
    grid.push_back({key_of(static_cast<std::int64_t>(std::floor(static_cast<double>(p.x_mm - lo[0]) * inv)),
                           static_cast<std::int64_t>(std::floor(static_cast<double>(p.y_mm - lo[1]) * inv)),
                           static_cast<std::int64_t>(std::floor(static_cast<double>(p.z_mm - lo[2]) * inv))),
                    p.x_mm, p.y_mm, p.z_mm});
  }
  std::sort(grid.begin(), grid.end(), [](const Keyed& a, const Keyed& b) { return a.key < b.key; });
  double sum = 0, sum2 = 0, mx = 0;
  std::size_t n = 0;
  for (const Point& q : input) {
    if (!std::isfinite(q.x_mm) || !std::isfinite(q.y_mm) || !std::isfinite(q.z_mm)) continue;
    const std::int64_t ci = static_cast<std::int64_t>(std::floor(static_cast<double>(q.x_mm - lo[0]) * inv));
    const std::int64_t cj = static_cast<std::int64_t>(std::floor(static_cast<double>(q.y_mm - lo[1]) * inv));
    const std::int64_t ck = static_cast<std::int64_t>(std::floor(static_cast<double>(q.z_mm - lo[2]) * inv));
    double best = std::numeric_limits<double>::max();
    // Expanding shells until the shell is farther than the best found.
    for (std::int64_t r = 0; r <= 24; ++r) {
      if (best < std::numeric_limits<double>::max()) {
        const double reach = static_cast<double>(r - 1) * g;
        if (reach > 0 && reach * reach > best) break;
      }
      for (std::int64_t di = -r; di <= r; ++di)
        for (std::int64_t dj = -r; dj <= r; ++dj)
          for (std::int64_t dk = -r; dk <= r; ++dk) {
            if (std::max({std::llabs(di), std::llabs(dj), std::llabs(dk)}) != r) continue;
            const std::uint64_t key = key_of(ci + di, cj + dj, ck + dk);
            auto it = std::lower_bound(grid.begin(), grid.end(), key,
                                       [](const Keyed& a, std::uint64_t k) { return a.key < k; });
            for (; it != grid.end() && it->key == key; ++it) {
              const double dx = static_cast<double>(it->x - q.x_mm), dy = static_cast<double>(it->y - q.y_mm),
                           dz = static_cast<double>(it->z - q.z_mm);
              best = std::min(best, dx * dx + dy * dy + dz * dz);
            }
          }
    }
    if (best == std::numeric_limits<double>::max() || best > (24.0 * g) * (24.0 * g)) {
      for (const Keyed& k : grid) {  // far from everything kept: exhaustive
        const double dx = static_cast<double>(k.x - q.x_mm), dy = static_cast<double>(k.y - q.y_mm),
                     dz = static_cast<double>(k.z - q.z_mm);
        best = std::min(best, dx * dx + dy * dy + dz * dz);
      }
    }
    const double d = std::sqrt(best);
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
