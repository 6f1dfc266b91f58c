// Stratified sampling. See stratified_sampler.hpp.
#include "seamstream/reduce/stratified_sampler.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>

#include "seamstream/classify/cell_curvature.hpp"

namespace seamstream::reduce {

namespace {
inline float coord(const Point& p, unsigned a) { return a == 0 ? p.x_mm : (a == 1 ? p.y_mm : p.z_mm); }
constexpr float kCarryLimit = 1.0f;  // rounding debt carried to the next cell, at most one point
}  // namespace

void StratifiedSampler::layout(ArenaLayout& a, std::uint32_t max_points) noexcept {
  cap_ = max_points;
  strata_ = a.take<Stratum>(max_points);
  bits_ = a.take<std::uint64_t>((max_points + 63) / 64);
}

std::uint32_t StratifiedSampler::sample(const Point* in, std::uint32_t n, float r, Point* out) noexcept {
  if (n == 0) return 0;
  r = std::clamp(r, 0.0f, 1.0f);
  const float want = r * static_cast<float>(n) + carry_;
  std::uint32_t k = want > 0.5f ? static_cast<std::uint32_t>(want + 0.5f) : 0u;
  if (k == 0) {
    k = 1;
    ++floor_cells_;
  }
  if (k >= n) {
    carry_ = std::clamp(want - static_cast<float>(n), -kCarryLimit, kCarryLimit);
    std::memcpy(out, in, sizeof(Point) * n);
    return n;
  }
  if (k == 1) {
    carry_ = std::clamp(want - 1.0f, -kCarryLimit, kCarryLimit);
    out[0] = in[classify::nearest_to_centroid(in, n)];
    return 1;
  }
  // Bounding box: the strata lie across its two widest axes (a flat patch is thin along the third).
  float lo[3] = {in[0].x_mm, in[0].y_mm, in[0].z_mm}, hi[3] = {lo[0], lo[1], lo[2]};
  for (std::uint32_t i = 1; i < n; ++i) {
    const float v[3] = {in[i].x_mm, in[i].y_mm, in[i].z_mm};
    for (int a = 0; a < 3; ++a) {
      lo[a] = v[a] < lo[a] ? v[a] : lo[a];
      hi[a] = v[a] > hi[a] ? v[a] : hi[a];
    }
  }
  const float ext[3] = {hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]};
  unsigned thin = 0;
  for (unsigned a = 1; a < 3; ++a) thin = ext[a] < ext[thin] ? a : thin;
  const unsigned au = thin == 0 ? 1u : 0u, av = thin == 2 ? 1u : 2u;
  const float eu = std::max(ext[au], 1e-6f), ev = std::max(ext[av], 1e-6f);
  // m_u x m_v close to k, shaped like the box.
  const float fk = static_cast<float>(k);
  std::uint32_t mu = static_cast<std::uint32_t>(std::max(1.0f, std::round(std::sqrt(fk * eu / ev))));
  mu = std::min(mu, k);
  std::uint32_t mv = static_cast<std::uint32_t>(std::max(1.0f, std::round(fk / static_cast<float>(mu))));
  while (mu * mv > cap_) mv > 1 ? --mv : --mu;
  const std::uint32_t cells = mu * mv;
  const float su = eu / static_cast<float>(mu), sv = ev / static_cast<float>(mv);
  for (std::uint32_t s = 0; s < cells; ++s) {
    const float ju = 0.25f + 0.5f * rng_.uniform(), jv = 0.25f + 0.5f * rng_.uniform();
    strata_[s] = Stratum{std::numeric_limits<float>::max(), 0, (static_cast<float>(s / mv) + ju) * su,
                         (static_cast<float>(s % mv) + jv) * sv};
  }
  const float iu = 1.0f / su, iv = 1.0f / sv;
  for (std::uint32_t i = 0; i < n; ++i) {
    const float u = coord(in[i], au) - lo[au], v = coord(in[i], av) - lo[av];
    const std::uint32_t cu = std::min(static_cast<std::uint32_t>(std::max(u * iu, 0.0f)), mu - 1);
    const std::uint32_t cv = std::min(static_cast<std::uint32_t>(std::max(v * iv, 0.0f)), mv - 1);
    Stratum& s = strata_[cu * mv + cv];
    const float du = u - s.cu, dv = v - s.cv;
    const float d = du * du + dv * dv;
    if (d < s.best) {
      s.best = d;
      s.index = i;
    }
  }
  // Emit in input order.
  const std::uint32_t words = (n + 63) / 64;
  for (std::uint32_t w = 0; w < words; ++w) bits_[w] = 0;
  for (std::uint32_t s = 0; s < cells; ++s)
    if (strata_[s].best != std::numeric_limits<float>::max()) bits_[strata_[s].index >> 6] |= std::uint64_t{1} << (strata_[s].index & 63u);
  std::uint32_t kept = 0;
  for (std::uint32_t w = 0; w < words; ++w)
    for (std::uint64_t b = bits_[w]; b != 0; b &= b - 1) out[kept++] = in[w * 64 + static_cast<unsigned>(__builtin_ctzll(b))];
  carry_ = std::clamp(want - static_cast<float>(kept), -kCarryLimit, kCarryLimit);
  return kept;
}

}  // namespace seamstream::reduce
