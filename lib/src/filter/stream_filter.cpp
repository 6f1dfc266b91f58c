// The stream's filters. See filter/stream_filter.hpp and docs/filters.md.
#include "seamstream/filter/stream_filter.hpp"

#include <cmath>
#include <cstring>
#include <initializer_list>

#include "seamstream/core/arena.hpp"

namespace seamstream::filter {

namespace {
constexpr unsigned kMaxK = 64;
}  // namespace

std::size_t StreamFilter::required_bytes(const StreamFilterConfig& cfg) noexcept {
  if (cfg.max_scanline == 0 || cfg.n_limits > StreamFilterConfig::kMaxLimits || cfg.sor_k > kMaxK) return 0;
  if (cfg.sor_k != 0 && (cfg.max_sensors == 0 || cfg.max_sensors > kMaxSensors)) return 0;
  if (cfg.sor_k != 0 && !(cfg.sor_mult >= 0.0f && std::isfinite(cfg.sor_mult))) return 0;
  for (unsigned i = 0; i < cfg.n_limits; ++i)
    if (cfg.limits[i].axis > 2 || !(cfg.limits[i].lo <= cfg.limits[i].hi)) return 0;
  ArenaLayout a;
  (void)a.take<Point>(cfg.max_scanline);  // the line going out
  if (cfg.sor_k != 0) {
    for (std::uint32_t k = 0; k < 3 * cfg.max_sensors; ++k) (void)a.take<Point>(cfg.max_scanline);
    (void)a.take<float>(cfg.max_scanline);
  }
  return a.bytes();
}

bool StreamFilter::init(void* mem, std::size_t len, const StreamFilterConfig& cfg, LineFn fn, void* ctx) noexcept {
  const std::size_t need = required_bytes(cfg);
  if (need == 0 || mem == nullptr || len < need || !arena_aligned(mem)) return false;
  cfg_ = cfg;
  fn_ = fn;
  ctx_ = ctx;
  ArenaLayout a(mem);
  out_ = a.take<Point>(cfg.max_scanline);
  for (auto& r : ring_)
    for (Line& l : r) l = Line{};
  if (cfg.sor_k != 0) {
    for (std::uint32_t s = 0; s < cfg.max_sensors; ++s)
      for (Line& l : ring_[s]) l.pts = a.take<Point>(cfg.max_scanline);
    dist_ = a.take<float>(cfg.max_scanline);
  }
  for (unsigned& h : head_) h = 0;
  st_ = StreamFilterStats{};
  count_ = m_ = m2_ = 0;
  return true;
}

bool StreamFilter::inside(const Point& p) const noexcept {
  for (unsigned i = 0; i < cfg_.n_limits; ++i) {
    const float v = coord(p, cfg_.limits[i].axis);
    if (v < cfg_.limits[i].lo || v > cfg_.limits[i].hi) return false;  // NaN: inside (the core rejects it)
  }
  return true;
}

// The limits only, and out at once in pieces of max_scanline (counted untested when the outlier
// test is on but cannot judge this line).
void StreamFilter::pass_on(const Scanline& l, bool untested) noexcept {
  std::uint32_t k = 0;
  auto hand_on = [&] {
    if (k == 0) return;
    st_.out += k;
    if (untested) st_.untested += k;
    if (fn_) fn_(ctx_, Scanline{l.header, out_, k});
    k = 0;
  };
  for (std::size_t i = 0; i < l.count; ++i) {
    if (!inside(l.points[i])) {
      ++st_.outside;
      continue;
    }
    out_[k++] = l.points[i];
    if (k == cfg_.max_scanline) hand_on();
  }
  hand_on();
}

void StreamFilter::push(const Scanline& l) noexcept {
  st_.in += l.count;
  // Into the sensor's ring (what passes the limits), the newest at head_; what does not fit, and
  // the lines of a sensor beyond max_sensors, go through untested at once.
  const std::uint32_t sensor = l.header.sensor_id;
  if (cfg_.sor_k == 0 || sensor >= cfg_.max_sensors) {
    pass_on(l, cfg_.sor_k != 0);
    return;
  }
  Line* ring = ring_[sensor];
  unsigned& head = head_[sensor];
  head = (head + 1) % 3;
  Line& cur = ring[head];
  cur.header = l.header;
  cur.n = 0;
  cur.used = true;
  std::uint32_t rest = 0;
  for (std::size_t i = 0; i < l.count; ++i) {
    if (!inside(l.points[i])) {
      ++st_.outside;
      continue;
    }
    if (cur.n < cfg_.max_scanline) cur.pts[cur.n++] = l.points[i];
    else out_[rest++] = l.points[i];
  }
  if (rest != 0) {
    st_.untested += rest;
    st_.out += rest;
    if (fn_) fn_(ctx_, Scanline{l.header, out_, rest});
  }
  Line& mid = ring[(head + 2) % 3];
  if (mid.used) {
    Line& before = ring[(head + 1) % 3];
    decide(before.used ? &before : nullptr, mid, &cur);
  }
}

void StreamFilter::flush() noexcept {
  if (cfg_.sor_k == 0) return;
  for (std::uint32_t s = 0; s < cfg_.max_sensors; ++s) {
    Line& last = ring_[s][head_[s]];
    if (last.used) {
      Line& before = ring_[s][(head_[s] + 2) % 3];
      decide(before.used ? &before : nullptr, last, nullptr);
    }
    for (Line& l : ring_[s]) l.used = false;
  }
}

// The mean distance from p (place i of n on its line) to its k nearest among the finite points of
// the three lines near its place; *full is false when fewer than k were there.
float StreamFilter::mean_distance(const Line* lines[3], const Point& p, std::uint32_t i, std::uint32_t n, bool* full) const noexcept {
  const unsigned k = cfg_.sor_k;
  const std::uint32_t w = k / 2 + 2;
  float best[kMaxK];
  unsigned found = 0;
  auto consider = [&](const Point& o) {
    if (!is_finite(o)) return;
    const float dx = p.x_mm - o.x_mm, dy = p.y_mm - o.y_mm, dz = p.z_mm - o.z_mm;
    const float d2 = dx * dx + dy * dy + dz * dz;
    if (found == k && !(d2 < best[k - 1])) return;
    unsigned at = found < k ? found++ : k - 1;  // insertion into the sorted k best
    while (at > 0 && best[at - 1] > d2) {
      best[at] = best[at - 1];
      --at;
    }
    best[at] = d2;
  };
  // Outward from the point's place, its own line first: the candidates come nearly in the order
  // of their distance, so most insertions go at the end or not at all.
  for (int li : {1, 0, 2}) {
    const Line* L = lines[li];
    if (L == nullptr || L->n == 0) continue;
    const std::uint32_t j = L->n == n ? i : static_cast<std::uint32_t>(static_cast<std::uint64_t>(i) * L->n / n);
    if (li != 1) consider(L->pts[j < L->n ? j : L->n - 1]);
    for (std::uint32_t d = 1; d <= w; ++d) {
      if (j >= d) consider(L->pts[j - d]);
      if (j + d < L->n) consider(L->pts[j + d]);
    }
  }
  *full = found == k;
  double s = 0;
  for (unsigned q = 0; q < found; ++q) s += std::sqrt(static_cast<double>(best[q]));
  return found != 0 ? static_cast<float>(s / static_cast<double>(found)) : 0.0f;
}

void StreamFilter::decide(const Line* prev, Line& cur, const Line* next) noexcept {
  const Line* lines[3] = {prev, &cur, next};
  // Every point's mean distance first; the running statistics take the whole line in; then the
  // line is judged against them.
  for (std::uint32_t i = 0; i < cur.n; ++i) {
    const Point& p = cur.pts[i];
    bool full = false;
    dist_[i] = is_finite(p) ? mean_distance(lines, p, i, cur.n, &full) : -1.0f;
    if (!full) {
      dist_[i] = -1.0f;  // not tested
      continue;
    }
    // A mean distance beyond ten times the running mean enters the statistics as ten times it:
    // on the scan grid a far return's neighbours are the surface points of its neighbouring rays,
    // farther than the whole cloud's nearest would be, and a few of them would lift the threshold
    // for every point.
    const double v = count_ > 100.0 && static_cast<double>(dist_[i]) > 10.0 * m_ ? 10.0 * m_ : static_cast<double>(dist_[i]);
    count_ += 1.0;
    const double d = v - m_;
    m_ += d / count_;
    m2_ += d * (v - m_);
  }
  const double sd = count_ > 1.0 ? std::sqrt(m2_ / (count_ - 1.0)) : 0.0;
  const double threshold = m_ + static_cast<double>(cfg_.sor_mult) * sd;
  st_.mean = m_;
  st_.stddev = sd;
  std::uint32_t k = 0;
  for (std::uint32_t i = 0; i < cur.n; ++i) {
    if (dist_[i] < 0.0f) {
      if (is_finite(cur.pts[i])) ++st_.untested;
    } else if (count_ > 1.0 && static_cast<double>(dist_[i]) > threshold) {
      ++st_.outliers;
      continue;
    }
    out_[k++] = cur.pts[i];
  }
  st_.out += k;
  if (fn_ && k != 0) fn_(ctx_, Scanline{cur.header, out_, k});
}

}  // namespace seamstream::filter
