// Paper 002's feature points over scan neighbourhoods. See feature_scan.hpp.
#include "seamstream/feature/feature_scan.hpp"

#include <algorithm>
#include <cmath>
#include <initializer_list>

#include "seamstream/classify/curvature.hpp"
#include "seamstream/classify/nearest_k.hpp"

namespace seamstream::feature {

namespace {

constexpr std::uint32_t kNone = 0xFFFFFFFFu;
constexpr std::uint32_t kMinFit = 5;
constexpr double kPrior = 1024;  // neighbours for the quadric's six unknowns (the point is the sixth)

inline float dist2(const Point& a, const Point& b) noexcept {
  const float dx = a.x_mm - b.x_mm, dy = a.y_mm - b.y_mm, dz = a.z_mm - b.z_mm;
  return dx * dx + dy * dy + dz * dz;
}

// Grid cell index of a coordinate, clamped so the conversion is always defined.
inline std::int64_t grid_index(float v, float inv) noexcept {
  const float s = std::clamp(v * inv, -1.0e9f, 1.0e9f);
  return static_cast<std::int64_t>(std::floor(s));
}

inline std::uint64_t grid_key(std::int64_t i, std::int64_t j, std::int64_t k) noexcept {
  constexpr std::uint64_t m = (std::uint64_t{1} << 21) - 1;
  return ((static_cast<std::uint64_t>(i) & m) << 42) | ((static_cast<std::uint64_t>(j) & m) << 21) |
         (static_cast<std::uint64_t>(k) & m);
}

inline std::uint32_t grid_hash(std::uint64_t key) noexcept {
  return static_cast<std::uint32_t>((key * 0x9E3779B97F4A7C15ull) >> 32);
}

std::uint32_t pow2_at_least(std::uint64_t v) {
  std::uint32_t p = 16;
  while (p < v && p < (1u << 30)) p <<= 1;
  return p;
}

}  // namespace

const char* source_name(Source s) noexcept { return s == Source::kGrid ? "grid" : "scanlines"; }

void FeatureScan::layout(ArenaLayout& a, std::uint32_t line_points, std::uint32_t rings, std::uint32_t max_q,
                         Source src) noexcept {
  cap_ = line_points;
  n_rings_ = rings;
  src_ = src;
  max_q_ = src == Source::kGrid ? 1u : std::max<std::uint32_t>(max_q, 1u);
  n_lines_ = ring_lines(max_q_);
  const std::size_t total = static_cast<std::size_t>(rings) * n_lines_ * line_points;
  pts_ = a.take<Point>(total);
  attr_ = a.take<Attr>(total);
  nbr_ = a.take<std::uint32_t>(total * kNeighbours);
  spare_ = a.take<Point>(line_points);
  rings_ = a.take<Ring>(rings);
  counts_of_ = a.take<std::uint32_t>(static_cast<std::size_t>(rings) * n_lines_);
  if (src == Source::kGrid) {
    const std::uint32_t size = pow2_at_least(std::uint64_t{6} * line_points);
    table_mask_ = size - 1;
    keys_ = a.take<std::uint64_t>(size);
    heads_ = a.take<std::uint32_t>(size);
    used_ = a.take<std::uint32_t>(std::size_t{3} * line_points);
    next_ = a.take<std::uint32_t>(total);
  }
}

void FeatureScan::init(const Rule& rule, Source src) noexcept {
  rule_ = rule;
  src_ = src;
  for (std::uint32_t r = 0; r < n_rings_; ++r) rings_[r] = Ring{};
  for (std::uint32_t k = 0; k < n_rings_ * n_lines_; ++k) counts_of_[k] = 0;
  if (heads_ != nullptr)
    for (std::uint32_t s = 0; s <= table_mask_; ++s) heads_[s] = kNone;
  n_used_ = 0;
  held_ = 0;
  counts_ = Counts{};
  // The statistics start from kPrior samples of a clean surface (F = 0, |k| = 0), so the first
  // lines of a scan are not judged against themselves alone (a scan starts at its boundary).
  f_n_ = k_n_ = kPrior;
  f_mean_ = f_m2_ = k_sum_ = 0;
}

void FeatureScan::set_scale(float reach_mm, float line_spacing_mm, float travel_step_mm) noexcept {
  reach_ = reach_mm > 0.0f ? reach_mm : 1.0f;
  inv_reach_ = 1.0f / reach_;
  stride_ = q_ = 1;
  if (line_spacing_mm > 0.0f) {
    const float s = std::round(reach_ / (2.0f * line_spacing_mm));
    stride_ = static_cast<std::uint32_t>(std::clamp(s, 1.0f, 64.0f));
  }
  if (travel_step_mm > 0.0f && src_ == Source::kScanlines) {
    const float q = std::round(0.75f * reach_ / travel_step_mm);
    q_ = static_cast<std::uint32_t>(std::clamp(q, 1.0f, static_cast<float>(max_q_)));
  }
  // Neighbours farther than this are across a gap or a depth jump: not neighbours. The lines q
  // away are q travel steps off whatever the reach.
  const float gate = std::max(2.0f * reach_, 1.5f * static_cast<float>(q_) * travel_step_mm);
  gate2_ = src_ == Source::kGrid ? reach_ * reach_ : gate * gate;
}

float FeatureScan::edge_threshold() const noexcept {
  const double sd = f_n_ > 1 ? std::sqrt(f_m2_ / (f_n_ - 1)) : 0.0;
  return static_cast<float>(f_mean_ + static_cast<double>(rule_.edge_sigma) * sd);
}

float FeatureScan::ridge_threshold() const noexcept {
  return k_n_ > 0 ? static_cast<float>(static_cast<double>(rule_.ridge_factor) * k_sum_ / k_n_) : 0.0f;
}

Released FeatureScan::push(std::uint32_t sensor, const Point* pts, std::size_t n, std::uint64_t* nonfinite) noexcept {
  const std::uint32_t r = sensor % n_rings_;
  Ring& g = rings_[r];
  const std::uint32_t base = slot_base(r, g.lines);
  std::uint32_t k = 0;
  for (std::size_t i = 0; i < n && k < cap_; ++i) {
    if (!is_finite(pts[i])) {
      ++*nonfinite;
      continue;
    }
    pts_[base + k] = pts[i];
    attr_[base + k] = Attr{};
    ++k;
  }
  if (k == 0) return Released{};
  count(r, g.lines) = k;
  ++g.lines;
  held_ += k;
  return advance(r);
}

// The newest line N just arrived: score N - q, take the gradients around N - 2q's valley-ridge
// points, release N - 3q.
Released FeatureScan::advance(std::uint32_t r) noexcept {
  const std::uint64_t n = rings_[r].lines - 1, q = q_;
  if (n >= q) score_line(r, n - q);
  if (n >= 2 * q) gradient_line(r, n - 2 * q);
  if (n >= 3 * q) return release_line(r, n - 3 * q);
  return Released{};
}

Released FeatureScan::drain() noexcept {
  while (drain_ring_ < n_rings_) {
    Ring& g = rings_[drain_ring_];
    if (g.lines != 0 && drain_steps_ < 3 * q_) {
      // An empty line moves the ring on by one: the last lines are scored with the neighbours
      // they have (one side only: the scan's end is an edge).
      count(drain_ring_, g.lines) = 0;
      ++g.lines;
      ++drain_steps_;
      const Released out = advance(drain_ring_);
      if (out.n != 0) return out;
      continue;
    }
    g = Ring{};
    ++drain_ring_;
    drain_steps_ = 0;
  }
  drain_ring_ = 0;
  return Released{};
}

// -- Neighbourhoods -------------------------------------------------------------------------------

// The point of line `adj` nearest p: a walk from where the previous point's was (lines run the
// same way, so the walk is short). kNone when the line is not there or empty.
std::uint32_t FeatureScan::nearest_on(std::uint32_t r, std::uint64_t adj, const Point& p, std::uint32_t* cursor) const noexcept {
  if (adj >= rings_[r].lines) return kNone;
  const std::uint32_t qb = slot_base(r, adj), nq = count(r, adj);
  if (nq == 0) return kNone;
  std::uint32_t c = std::min(*cursor, nq - 1);
  float best = dist2(pts_[qb + c], p);
  while (c + 1 < nq) {
    const float d = dist2(pts_[qb + c + 1], p);
    if (!(d < best)) break;
    best = d;
    ++c;
  }
  while (c > 0) {
    const float d = dist2(pts_[qb + c - 1], p);
    if (!(d < best)) break;
    best = d;
    --c;
  }
  *cursor = c;
  return c;
}

// The fit's neighbourhood: s and 2s along the line, and the nearest point of the lines q away
// with the points s either side of it. cursor[0..1]: the walks on those two lines.
std::uint32_t FeatureScan::scan_neighbours(std::uint32_t r, std::uint64_t line, std::uint32_t i, std::uint32_t* cursor,
                                           std::uint32_t* out) const noexcept {
  const std::uint32_t base = slot_base(r, line), n = count(r, line);
  const Point& p = pts_[base + i];
  const auto s = static_cast<std::int64_t>(stride_);
  std::uint32_t m = 0;
  for (const std::int64_t d : {-2 * s, -s, s, 2 * s}) {
    const std::int64_t j = static_cast<std::int64_t>(i) + d;
    if (j < 0 || j >= static_cast<std::int64_t>(n)) continue;
    const auto at = base + static_cast<std::uint32_t>(j);
    if (dist2(pts_[at], p) <= gate2_) out[m++] = at;
  }
  for (int side = 0; side < 2; ++side) {
    if (side == 0 && line < q_) continue;
    const std::uint64_t adj = side == 0 ? line - q_ : line + q_;
    const std::uint32_t c = nearest_on(r, adj, p, &cursor[side]);
    if (c == kNone) continue;
    const std::uint32_t qb = slot_base(r, adj), nq = count(r, adj);
    for (const std::int64_t d : {-s, std::int64_t{0}, s}) {
      const std::int64_t j = static_cast<std::int64_t>(c) + d;
      if (j < 0 || j >= static_cast<std::int64_t>(nq)) continue;
      const auto at = qb + static_cast<std::uint32_t>(j);
      if (dist2(pts_[at], p) <= gate2_) out[m++] = at;
    }
  }
  return m;
}

// Eq. 1 over the first ring of a scan point: its two neighbours on the line and, on each adjacent
// line, the nearest point and the nearer of that one's two neighbours (so the pair brackets p): the
// six neighbours a point of a triangulated scan grid has, the Delaunay ring's analogue. (The fit's
// wider neighbourhood would make a scan's boundary 2s points deep.) cursor[0..1]: the walks on the
// adjacent lines.
float FeatureScan::ring_edge(std::uint32_t r, std::uint64_t line, std::uint32_t i, std::uint32_t* cursor) const noexcept {
  const std::uint32_t base = slot_base(r, line), n = count(r, line);
  const Point& p = pts_[base + i];
  std::uint32_t ring[6];
  std::uint32_t m = 0;
  if (i > 0) ring[m++] = base + i - 1;
  if (i + 1 < n) ring[m++] = base + i + 1;
  for (int side = 0; side < 2; ++side) {
    if (side == 0 && line == 0) continue;
    const std::uint64_t adj = side == 0 ? line - 1 : line + 1;
    const std::uint32_t c = nearest_on(r, adj, p, &cursor[side]);
    if (c == kNone) continue;
    const std::uint32_t qb = slot_base(r, adj), nq = count(r, adj);
    ring[m++] = qb + c;
    const float before = c > 0 ? dist2(pts_[qb + c - 1], p) : 1e30f;
    const float after = c + 1 < nq ? dist2(pts_[qb + c + 1], p) : 1e30f;
    if (before < 1e30f || after < 1e30f) ring[m++] = qb + (before <= after ? c - 1 : c + 1);
  }
  return unit_sum(p, ring, m);
}

// |mean of the unit vectors from p to the m points| (Eq. 1); points on p itself are skipped.
float FeatureScan::unit_sum(const Point& p, const std::uint32_t* nb, std::uint32_t m) const noexcept {
  float ux = 0, uy = 0, uz = 0;
  std::uint32_t k = 0;
  for (std::uint32_t i = 0; i < m; ++i) {
    const Point& o = pts_[nb[i]];
    if (dist2(o, p) > gate2_) continue;
    const float dx = o.x_mm - p.x_mm, dy = o.y_mm - p.y_mm, dz = o.z_mm - p.z_mm;
    const float d = std::sqrt(dx * dx + dy * dy + dz * dz);
    if (!(d > 0.0f)) continue;
    ux += dx / d;
    uy += dy / d;
    uz += dz / d;
    ++k;
  }
  return k == 0 ? 1.0f : std::sqrt(ux * ux + uy * uy + uz * uz) / static_cast<float>(k);
}

// A hash grid of side reach over lines line - 1 .. line + 1 of the ring (those present).
void FeatureScan::grid_build(std::uint32_t r, std::uint64_t line) noexcept {
  for (std::uint32_t u = 0; u < n_used_; ++u) heads_[used_[u]] = kNone;
  n_used_ = 0;
  const Ring& g = rings_[r];
  for (std::uint64_t l = line == 0 ? 0 : line - 1; l <= line + 1 && l < g.lines; ++l) {
    const std::uint32_t base = slot_base(r, l), n = count(r, l);
    for (std::uint32_t i = 0; i < n; ++i) {
      const Point& p = pts_[base + i];
      const std::uint64_t key = grid_key(grid_index(p.x_mm, inv_reach_), grid_index(p.y_mm, inv_reach_),
                                         grid_index(p.z_mm, inv_reach_));
      std::uint32_t s = grid_hash(key) & table_mask_;
      while (heads_[s] != kNone && keys_[s] != key) s = (s + 1) & table_mask_;
      if (heads_[s] == kNone) {
        keys_[s] = key;
        used_[n_used_++] = s;
      }
      next_[base + i] = heads_[s];
      heads_[s] = base + i;
    }
  }
}

std::uint32_t FeatureScan::grid_neighbours(std::uint32_t at, std::uint32_t* out) const noexcept {
  const Point& p = pts_[at];
  const std::int64_t ix = grid_index(p.x_mm, inv_reach_), iy = grid_index(p.y_mm, inv_reach_),
                     iz = grid_index(p.z_mm, inv_reach_);
  classify::NearestK<kNeighbours> near(kNeighbours);
  for (std::int64_t dx = -1; dx <= 1; ++dx)
    for (std::int64_t dy = -1; dy <= 1; ++dy)
      for (std::int64_t dz = -1; dz <= 1; ++dz) {
        const std::uint64_t key = grid_key(ix + dx, iy + dy, iz + dz);
        std::uint32_t s = grid_hash(key) & table_mask_;
        while (heads_[s] != kNone && keys_[s] != key) s = (s + 1) & table_mask_;
        for (std::uint32_t q = heads_[s]; q != kNone; q = next_[q]) {
          if (q == at) continue;
          const float d = dist2(pts_[q], p);
          if (d > gate2_ || d == 0.0f) continue;
          const std::uint32_t slot = near.offer(d);
          if (slot != near.kRejected) out[slot] = q;
        }
      }
  return near.size();
}

// -- The tests ------------------------------------------------------------------------------------

// The curvature fit and f_p of one point over its m neighbours; F_p given (`edge`).
void FeatureScan::score_point(std::uint32_t at, const std::uint32_t* nb, std::uint32_t m, float edge) noexcept {
  Attr& a = attr_[at];
  a.nn = static_cast<std::uint8_t>(m);
  a.edge = edge;
  a.curv = -1.0f;  // no fit (never a valley-ridge point, not in the mean)
  if (m == 0) return;
  const Point& p = pts_[at];
  FitPatch q{};
  q.m = m + 1;  // lane 0: the point itself, at the origin
  q.live[0][0] = 1.0f;
  for (std::uint32_t i = 0; i < m; ++i) {
    const Point& o = pts_[nb[i]];
    const std::uint32_t k = i + 1;
    q.x[k / kLanes][k % kLanes] = o.x_mm - p.x_mm;
    q.y[k / kLanes][k % kLanes] = o.y_mm - p.y_mm;
    q.z[k / kLanes][k % kLanes] = o.z_mm - p.z_mm;
    q.live[k / kLanes][k % kLanes] = 1.0f;
  }
  const float fm = static_cast<float>(m);
  if (m < kMinFit) {
    ++counts_.no_fit;
    return;
  }
  const CurvatureResult fit = fit_centred(q);
  if (!fit.valid) {
    ++counts_.no_fit;
    return;
  }
  a.curv = fit.max_curvature;
  // f_p (Eqs. 4-5): the mean |cos| of the angle between the normal and each neighbour's direction.
  float bend = 0;
  for (std::uint32_t i = 0; i < m; ++i) {
    const Point& o = pts_[nb[i]];
    const float dx = o.x_mm - p.x_mm, dy = o.y_mm - p.y_mm, dz = o.z_mm - p.z_mm;
    const float d = std::sqrt(dx * dx + dy * dy + dz * dz);
    if (d > 0.0f) bend += std::fabs(dx * fit.normal[0] + dy * fit.normal[1] + dz * fit.normal[2]) / d;
  }
  a.bend = bend / fm;
}

void FeatureScan::score_line(std::uint32_t r, std::uint64_t line) noexcept {
  const std::uint32_t base = slot_base(r, line), n = count(r, line);
  if (src_ == Source::kGrid) grid_build(r, line);
  std::uint32_t cursor[2] = {0, 0}, ring_cursor[2] = {0, 0};
  for (std::uint32_t i = 0; i < n; ++i) {
    std::uint32_t* nb = nbr_ + static_cast<std::size_t>(base + i) * kNeighbours;
    if (src_ == Source::kGrid) {
      const std::uint32_t m = grid_neighbours(base + i, nb);
      score_point(base + i, nb, m, m == 0 ? 0.0f : unit_sum(pts_[base + i], nb, m));
    } else {
      const std::uint32_t m = scan_neighbours(r, line, i, cursor, nb);
      score_point(base + i, nb, m, m == 0 ? 0.0f : ring_edge(r, line, i, ring_cursor));
    }
  }
  // The line joins the running statistics; it is judged q lines later (gradient_line), against
  // the statistics of the lines up to q after it.
  for (std::uint32_t i = 0; i < n; ++i) {
    const Attr& a = attr_[base + i];
    if (a.nn == 0) continue;
    ++counts_.scored;
    f_n_ += 1;
    const double d = static_cast<double>(a.edge) - f_mean_;
    f_mean_ += d / f_n_;
    f_m2_ += d * (static_cast<double>(a.edge) - f_mean_);
    if (a.curv >= 0.0f) {
      k_n_ += 1;
      k_sum_ += static_cast<double>(a.curv);
    }
  }
}

// The line's edge and valley-ridge tests (Eq. 2, C_T); then around each valley-ridge point the
// discrete gradient to its neighbours (Eq. 6) and the counts of the potential test (Eqs. 7-9).
void FeatureScan::gradient_line(std::uint32_t r, std::uint64_t line) noexcept {
  const std::uint32_t base = slot_base(r, line), n = count(r, line);
  const float t_edge = edge_threshold(), t_ridge = ridge_threshold();
  for (std::uint32_t i = 0; i < n; ++i) {
    Attr& a = attr_[base + i];
    if (a.nn == 0) continue;
    if (a.edge > t_edge) a.marks |= kMarkEdge;
    if (a.curv > t_ridge) a.marks |= kMarkRidge;
  }
  for (std::uint32_t i = 0; i < n; ++i) {
    const Attr& v = attr_[base + i];
    if ((v.marks & kMarkRidge) == 0) continue;
    const std::uint32_t* nb = nbr_ + static_cast<std::size_t>(base + i) * kNeighbours;
    const std::uint32_t nn = v.nn;
    const float bend = v.bend;
    float grad[kNeighbours] = {};
    float mean = 0;
    for (std::uint32_t k = 0; k < nn; ++k) {
      const float d = std::sqrt(dist2(pts_[nb[k]], pts_[base + i]));
      grad[k] = d > 0.0f ? std::fabs(bend - attr_[nb[k]].bend) / d : 0.0f;  // a duplicate point: no slope
      mean += grad[k];
    }
    mean /= static_cast<float>(nn);
    for (std::uint32_t k = 0; k < nn; ++k) {
      Attr& o = attr_[nb[k]];
      if (o.u == 255) continue;  // saturated: the share stays what it was
      ++o.u;
      if (grad[k] > mean) ++o.g;
    }
  }
}

Released FeatureScan::release_line(std::uint32_t r, std::uint64_t line) noexcept {
  const std::uint32_t base = slot_base(r, line), n = count(r, line);
  std::uint32_t nf = 0;
  for (std::uint32_t i = 0; i < n; ++i) {
    Attr& a = attr_[base + i];
    if (a.marks == 0 && a.u != 0 && static_cast<float>(a.g) > rule_.potential_share * static_cast<float>(a.u))
      a.marks = kMarkPotential;
    if ((a.marks & kMarkEdge) != 0) ++counts_.edge;
    else if ((a.marks & kMarkRidge) != 0) ++counts_.ridge;
    else if (a.marks != 0) ++counts_.potential;
    if (a.marks != 0) spare_[nf++] = pts_[base + i];
  }
  std::uint32_t k = nf;
  for (std::uint32_t i = 0; i < n; ++i)
    if (attr_[base + i].marks == 0) spare_[k++] = pts_[base + i];
  held_ -= n;
  return Released{spare_, n, nf};
}

}  // namespace seamstream::feature
