#include "seamstream/seam/tracker.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>

namespace seamstream::seam {

void SeamTracker::layout(ArenaLayout& a, std::uint32_t capacity) noexcept {
  for (Side& s : sides_) s.store = a.take<Meas>(capacity);
  scratch_ = a.take<float>(capacity);
  use_ = a.take<std::uint8_t>(capacity);
  hold_ = a.take<Joint>(kHold);
  hold_ts_ = a.take<std::uint64_t>(kHold);
  cap_ = capacity;
}

Status SeamTracker::configure(const TrackerConfig& c, EmitFn emit, void* ctx) noexcept {
  if (c.travel_axis > 2 || !(c.step_mm >= 0.01f && c.step_mm <= 1e4f) || !(c.window_mm >= c.step_mm && c.window_mm <= 1e4f) ||
      !(c.min_quality >= 0.0f && c.min_quality <= 1.0f) || !(c.outlier_mm > 0.0f) || !(c.tack_leg_mm > 0.0f) ||
      !(c.gap_limit_mm > 0.0f) || !(c.lost_mm > 0.0f) || !(c.max_tack_mm > 0.0f) || c.capacity < 4 || c.capacity > cap_)
    return Status::kBadArgument;
  cfg_ = c;
  emit_ = emit;
  ctx_ = ctx;
  flush();
  st_ = TrackerStats{};
  return Status::kOk;
}

void SeamTracker::set_transform(const float* m16) noexcept {
  have_xf_ = m16 != nullptr;
  if (have_xf_) std::memcpy(xf_, m16, sizeof xf_);
}

void SeamTracker::add(const Joint& j, std::uint64_t timestamp_ns) noexcept {
  ++st_.joints;
  if (j.quality < cfg_.min_quality) ++st_.joints_low_quality;
  if (sign_ == 0) {
    // The scan's direction from the first joints that differ in travel; until then they wait.
    if (!have_first_) {
      first_t_ = j.travel_mm;
      have_first_ = true;
    } else if (std::fabs(j.travel_mm - first_t_) >= 0.5f * cfg_.step_mm) {
      sign_ = j.travel_mm > first_t_ ? 1 : -1;  // a step's half: jitter between sides is not travel
    }
    if (sign_ == 0 && held_ < kHold) {
      hold_[held_] = j;
      hold_ts_[held_++] = timestamp_ns;
      return;
    }
    if (sign_ == 0) sign_ = j.travel_mm < first_t_ ? -1 : 1;
    release_held();
  }
  place(j, timestamp_ns);
}

void SeamTracker::release_held() noexcept {
  if (sign_ == 0) sign_ = held_ != 0 && hold_[held_ - 1].travel_mm < first_t_ ? -1 : 1;
  const std::uint32_t n = held_;
  held_ = 0;
  for (std::uint32_t i = 0; i < n; ++i) place(hold_[i], hold_ts_[i]);
}

void SeamTracker::place(const Joint& j, std::uint64_t timestamp_ns) noexcept {
  Side& s = sides_[j.side > 0 ? 1 : 0];
  Meas m;
  m.t = sign_ < 0 ? -j.travel_mm : j.travel_mm;
  m.ts = timestamp_ns;
  for (int a = 0; a < 2; ++a) {
    m.root[a] = j.root[a];
    m.toe_f[a] = j.toe_flange[a];
    m.toe_w[a] = j.toe_web[a];
    m.nf[a] = j.n_flange[a];
    m.nw[a] = j.n_web[a];
  }
  m.leg_f = j.leg_flange_mm;
  m.leg_w = j.leg_web_mm;
  m.conv = j.convexity_mm;
  m.gap = j.root_gap_mm;
  m.quality = j.quality;
  const float half = 0.5f * cfg_.window_mm;
  if (!s.have_k) {
    // No vertex more than half a step before the first joint.
    s.next_k = static_cast<std::int64_t>(std::ceil((m.t - 0.5f * cfg_.step_mm) / cfg_.step_mm));
    s.have_k = true;
  }
  const Meas* oldest = s.meas.full() ? s.meas.peek() : nullptr;  // the one this joint pushes out
  if (oldest != nullptr && oldest->t >= static_cast<float>(s.next_k) * cfg_.step_mm - half) ++st_.joints_overwritten;
  (void)s.meas.push_overwrite(m);
  emit_due(s, j.side > 0 ? 1 : -1, m.t);
}

void SeamTracker::emit_due(Side& s, int side, float newest) noexcept {
  const float half = 0.5f * cfg_.window_mm, step = cfg_.step_mm;
  for (;;) {
    const float tk = static_cast<float>(s.next_k) * step;
    if (newest < tk + half) return;
    // Joints no vertex from here on needs leave the ring.
    for (const Meas* m = s.meas.peek(); m != nullptr && m->t < tk - half; m = s.meas.peek()) (void)s.meas.pop();
    SeamVertex v;
    if (vertex(s, side, s.next_k, v)) {
      if (!s.started) v.events |= kSeamStart;
      s.started = true;
      s.lost = false;
      output(v);
      ++s.next_k;
      continue;
    }
    // The first joint past this vertex's window: where the hole in the joints ends, if it does.
    float ahead = 1e30f;
    for (std::uint32_t i = 0; i < s.meas.size(); ++i) {
      const Meas& m = s.meas.at(i);
      if (m.t > tk + half && m.t < ahead) ahead = m.t;
    }
    // Lost: no usable joint over lost_mm of travel, judged on the hole itself (from the last joint
    // a vertex used to the next joint there is), so the verdict does not depend on where the
    // vertex grid falls in the hole; before the hole ends, on the vertex reached.
    const float hole_end = ahead < 1e29f ? ahead : newest;
    if (s.started && !s.lost && (tk - s.last_good > cfg_.lost_mm || hole_end - s.last_good > cfg_.lost_mm)) {
      SeamVertex l;
      l.side = static_cast<std::int8_t>(side);
      l.events = kSeamLost;
      l.travel_mm = static_cast<double>(to_travel(tk));
      l.root_gap_mm = std::nanf("");
      s.lost = true;
      s.started = false;  // the next vertex starts a seam again
      ++st_.lost;
      output(l);
    }
    // Skip to the first vertex with joints in its window (a gap in the scan costs no work a step).
    std::int64_t k = s.next_k + 1;
    if (ahead < 1e29f) k = std::max(k, static_cast<std::int64_t>(std::ceil((ahead - half) / step)));
    else k = std::max(k, static_cast<std::int64_t>(std::ceil((newest - half) / step)));
    s.next_k = k;
  }
}

namespace {
// sqrt(a^2 + b^2) without libm's hypot, whose last bits differ between C libraries (the
// firmware's seam must be the host's); the values here are millimetres, far from overflow.
inline float norm2(float a, float b) { return std::sqrt(a * a + b * b); }

struct LineFit {
  double s = 0, st = 0, stt = 0, sy = 0, sty = 0;
  void add(double t, double y) {
    s += 1;
    st += t;
    stt += t * t;
    sy += y;
    sty += t * y;
  }
  // Value and slope at t = 0.
  void solve(float* a, float* b) const {
    const double den = s * stt - st * st;
    const double slope = std::fabs(den) > 1e-12 * s * s ? (s * sty - st * sy) / den : 0.0;
    *b = static_cast<float>(slope);
    *a = static_cast<float>((sy - slope * st) / s);
  }
};
}  // namespace

// The sums a vertex is made of, over the window's kept joints.
struct SeamTracker::VertexSums {
  LineFit tf[2], tw[2];
  double nf[2] = {0, 0}, nw[2] = {0, 0}, leg_f = 0, leg_w = 0, conv = 0, gap = 0, q = 0;
  std::uint32_t ngap = 0, nbead = 0;
  std::uint64_t ts = 0;
};

// Marks (use_) the joints in the window around tk good enough to use; returns how many.
std::uint32_t SeamTracker::select(const Side& s, float tk) noexcept {
  const float half = 0.5f * cfg_.window_mm;
  std::uint32_t n = 0;
  for (std::uint32_t i = 0; i < s.meas.size(); ++i) {
    const Meas& m = s.meas.at(i);
    use_[i] = (std::fabs(m.t - tk) <= half && m.quality >= cfg_.min_quality) ? 1 : 0;
    n += use_[i];
  }
  return n;
}

// The median of scratch_[0, r) (reorders them).
float SeamTracker::median(std::uint32_t r) noexcept {
  std::nth_element(scratch_, scratch_ + r / 2, scratch_ + r);
  return scratch_[r / 2];
}

// The root line along travel through the joints in use.
SeamTracker::RootLine SeamTracker::fit_root(const Side& s, float tk) const noexcept {
  LineFit fu, fv;
  for (std::uint32_t i = 0; i < s.meas.size(); ++i) {
    if (!use_[i]) continue;
    const Meas& m = s.meas.at(i);
    fu.add(static_cast<double>(m.t - tk), static_cast<double>(m.root[0]));
    fv.add(static_cast<double>(m.t - tk), static_cast<double>(m.root[1]));
  }
  RootLine l;
  fu.solve(&l.au, &l.bu);
  fv.solve(&l.av, &l.bv);
  return l;
}

// Drops the joints whose residual is over max(outlier_mm, 3 MAD); returns how many.
template <class Resid>
std::uint32_t SeamTracker::reject(const Side& s, Resid resid) noexcept {
  std::uint32_t r = 0, dropped = 0;
  for (std::uint32_t i = 0; i < s.meas.size(); ++i)
    if (use_[i]) scratch_[r++] = resid(s.meas.at(i));
  const float lim = std::max(cfg_.outlier_mm, 3.0f * 1.4826f * median(r));
  for (std::uint32_t i = 0; i < s.meas.size(); ++i) {
    if (use_[i] && resid(s.meas.at(i)) > lim) {
      use_[i] = 0;
      ++dropped;
    }
  }
  st_.joints_outliers += dropped;
  return dropped;
}

// Outliers twice: first around the window's median root (a gross outlier cannot pull a median),
// then around the line fitted on the rest; the root line on what is left. False when fewer than
// three joints are.
bool SeamTracker::robust_root(const Side& s, float tk, std::uint32_t n, RootLine* line, std::uint32_t* kept_out) noexcept {
  std::uint32_t r = 0;
  for (std::uint32_t i = 0; i < s.meas.size(); ++i)
    if (use_[i]) scratch_[r++] = s.meas.at(i).root[0];
  const float mu = median(r);
  r = 0;
  for (std::uint32_t i = 0; i < s.meas.size(); ++i)
    if (use_[i]) scratch_[r++] = s.meas.at(i).root[1];
  const float mv = median(r);
  std::uint32_t kept = n;
  kept -= reject(s, [&](const Meas& m) { return norm2(m.root[0] - mu, m.root[1] - mv); });
  if (kept < 3) return false;
  const RootLine l = fit_root(s, tk);
  kept -= reject(s, [&](const Meas& m) {
    const float dt = m.t - tk;
    return norm2(m.root[0] - (l.au + l.bu * dt), m.root[1] - (l.av + l.bv * dt));
  });
  if (kept < 3) return false;
  *line = fit_root(s, tk);
  *kept_out = kept;
  return true;
}

// The bead's regime: the joints whose leg is near the window's median leg (at a tack's end the
// window holds two beads; the toes and legs follow the majority, so the edge stays sharp).
void SeamTracker::leg_regime(const Side& s, float* leg_med, float* leg_lim) noexcept {
  std::uint32_t r = 0;
  for (std::uint32_t i = 0; i < s.meas.size(); ++i) {
    if (!use_[i]) continue;
    const Meas& m = s.meas.at(i);
    scratch_[r++] = 0.5f * (m.leg_f + m.leg_w);
  }
  *leg_med = median(r);
  for (std::uint32_t i = 0; i < r; ++i) scratch_[i] = std::fabs(scratch_[i] - *leg_med);
  *leg_lim = std::max(cfg_.outlier_mm, 3.0f * 1.4826f * median(r));
}

// The kept joints' normals, gap, quality and time stamp; the toes and legs of those in the bead's
// regime.
void SeamTracker::accumulate(Side& s, float tk, float leg_med, float leg_lim, VertexSums& x) const noexcept {
  float best_dt = 1e30f;
  for (std::uint32_t i = 0; i < s.meas.size(); ++i) {
    if (!use_[i]) continue;
    const Meas& m = s.meas.at(i);
    const double dt = static_cast<double>(m.t - tk);
    for (int a = 0; a < 2; ++a) {
      x.nf[a] += static_cast<double>(m.nf[a]);
      x.nw[a] += static_cast<double>(m.nw[a]);
    }
    if (std::isfinite(m.gap)) x.gap += static_cast<double>(m.gap), ++x.ngap;
    x.q += static_cast<double>(m.quality);
    if (std::fabs(m.t - tk) < best_dt) best_dt = std::fabs(m.t - tk), x.ts = m.ts;
    s.last_good = std::max(s.last_good, m.t);
    if (std::fabs(0.5f * (m.leg_f + m.leg_w) - leg_med) > leg_lim) continue;
    for (int a = 0; a < 2; ++a) {
      x.tf[a].add(dt, static_cast<double>(m.toe_f[a]));
      x.tw[a].add(dt, static_cast<double>(m.toe_w[a]));
    }
    x.leg_f += static_cast<double>(m.leg_f);
    x.leg_w += static_cast<double>(m.leg_w);
    x.conv += static_cast<double>(m.conv);
    ++x.nbead;
  }
}

// The vertex from the sums: root, toes, torch direction, tangent, legs, convexity, gap, quality.
void SeamTracker::compose(const VertexSums& x, const RootLine& rl, int side, float tk, std::uint32_t kept, std::uint32_t n,
                          SeamVertex& out) const noexcept {
  const double inv = 1.0 / kept;
  const unsigned ta = cfg_.travel_axis, ua = ta == 0 ? 1u : 0u, va = ta == 2 ? 1u : 2u;
  const float travel = to_travel(tk);
  auto put = [&](float* p, float u, float v) {
    p[ta] = travel;
    p[ua] = u;
    p[va] = v;
  };
  out = SeamVertex{};
  out.side = static_cast<std::int8_t>(side);
  out.joints = static_cast<std::uint16_t>(std::min<std::uint32_t>(kept, 65535));
  out.travel_mm = static_cast<double>(travel);
  out.timestamp_ns = x.ts;
  put(out.root, rl.au, rl.av);
  float a0, b0, a1, b1;
  x.tf[0].solve(&a0, &b0);
  x.tf[1].solve(&a1, &b1);
  put(out.toe_flange, a0, a1);
  x.tw[0].solve(&a0, &b0);
  x.tw[1].solve(&a1, &b1);
  put(out.toe_web, a0, a1);
  // Torch direction: the bisector of the two plates' mean normals.
  const double lf = std::sqrt(x.nf[0] * x.nf[0] + x.nf[1] * x.nf[1]), lw = std::sqrt(x.nw[0] * x.nw[0] + x.nw[1] * x.nw[1]);
  double du = x.nf[0] / lf + x.nw[0] / lw, dv = x.nf[1] / lf + x.nw[1] / lw;
  const double ld = std::sqrt(du * du + dv * dv);
  float d3[3];
  d3[ta] = 0.0f;
  d3[ua] = static_cast<float>(du / ld);
  d3[va] = static_cast<float>(dv / ld);
  std::memcpy(out.dir, d3, sizeof d3);
  const float sg = sign_ < 0 ? -1.0f : 1.0f;
  const float tl = std::sqrt(1.0f + rl.bu * rl.bu + rl.bv * rl.bv);
  out.tangent[ta] = sg / tl;
  out.tangent[ua] = rl.bu / tl;
  out.tangent[va] = rl.bv / tl;
  const double inb = 1.0 / x.nbead;  // at least the median joint
  out.leg_flange_mm = static_cast<float>(x.leg_f * inb);
  out.leg_web_mm = static_cast<float>(x.leg_w * inb);
  out.convexity_mm = static_cast<float>(x.conv * inb);
  out.root_gap_mm = x.ngap ? static_cast<float>(x.gap / x.ngap) : std::nanf("");
  out.quality = static_cast<float>(x.q * inv * kept / n);
}

// A tack (the leg well over the running leg, for at most max_tack_mm: longer, it is the bead's
// size, and the running leg takes it) and an open root, as events.
void SeamTracker::flag_events(Side& s, SeamVertex& out) noexcept {
  const float leg = 0.5f * (out.leg_flange_mm + out.leg_web_mm);
  const float at = static_cast<float>(out.travel_mm);
  const bool over = s.have_base && leg > s.leg_base + cfg_.tack_leg_mm;
  if (over && !s.in_tack) s.tack_from = at;
  s.in_tack = over;
  if (over && std::fabs(at - s.tack_from) > cfg_.max_tack_mm) {
    s.leg_base = leg;
    s.in_tack = false;
  } else if (over) {
    out.events |= kSeamTack;
    ++st_.tacks;
  } else {
    s.leg_base = s.have_base ? s.leg_base + 0.1f * (leg - s.leg_base) : leg;
    s.have_base = true;
  }
  if (!std::isnan(out.root_gap_mm) && out.root_gap_mm > cfg_.gap_limit_mm) {  // NaN: no joint had a gap
    out.events |= kSeamGap;
    ++st_.gaps;
  }
}

bool SeamTracker::vertex(Side& s, int side, std::int64_t k, SeamVertex& out) noexcept {
  const float tk = static_cast<float>(k) * cfg_.step_mm;
  const std::uint32_t n = select(s, tk);
  if (n < 3) return false;
  RootLine rl;
  std::uint32_t kept = 0;
  if (!robust_root(s, tk, n, &rl, &kept)) return false;
  float leg_med = 0, leg_lim = 0;
  leg_regime(s, &leg_med, &leg_lim);
  VertexSums sums;
  accumulate(s, tk, leg_med, leg_lim, sums);
  compose(sums, rl, side, tk, kept, n, out);
  flag_events(s, out);
  ++st_.vertices;
  return true;
}

void SeamTracker::output(SeamVertex& v) noexcept {
  if (have_xf_) {
    auto point = [&](float* p) {
      float r[3];
      for (std::size_t i = 0; i < 3; ++i) r[i] = xf_[4 * i] * p[0] + xf_[4 * i + 1] * p[1] + xf_[4 * i + 2] * p[2] + xf_[4 * i + 3];
      std::memcpy(p, r, sizeof r);
    };
    auto vec = [&](float* p) {
      float r[3];
      for (std::size_t i = 0; i < 3; ++i) r[i] = xf_[4 * i] * p[0] + xf_[4 * i + 1] * p[1] + xf_[4 * i + 2] * p[2];
      std::memcpy(p, r, sizeof r);
    };
    if (v.joints != 0) {
      point(v.root);
      point(v.toe_flange);
      point(v.toe_web);
      vec(v.dir);
      vec(v.tangent);
    }
  }
  if (emit_ != nullptr) emit_(ctx_, v);
}

void SeamTracker::flush() noexcept {
  // Joints still held for the direction: they decide it now (+1 when they never differed).
  if (held_ != 0) release_held();
  const float half = 0.5f * cfg_.window_mm;
  for (int si = 0; si < 2; ++si) {
    Side& s = sides_[si];
    const int side = si == 1 ? 1 : -1;
    if (!s.meas.empty()) {
      float newest = -1e30f;
      for (std::uint32_t i = 0; i < s.meas.size(); ++i) newest = std::max(newest, s.meas.at(i).t);
      // Every vertex whose window reaches the last joint, the last one flagged end.
      SeamVertex pend;
      bool have = false;
      for (; static_cast<float>(s.next_k) * cfg_.step_mm <= newest + 1e-4f; ++s.next_k) {
        SeamVertex v;
        if (!vertex(s, side, s.next_k, v)) continue;
        if (!s.started) v.events |= kSeamStart;
        s.started = true;
        if (have) output(pend);
        pend = v;
        have = true;
      }
      if (have) {
        pend.events |= kSeamEnd;
        output(pend);
      } else if (s.started) {
        SeamVertex e;
        e.side = static_cast<std::int8_t>(side);
        e.events = kSeamEnd;
        e.travel_mm = static_cast<double>(to_travel(static_cast<float>(s.next_k) * cfg_.step_mm - half));
        e.root_gap_mm = std::nanf("");
        output(e);
      }
    }
    s.restart(cfg_.capacity);
  }
  sign_ = 0;
  have_first_ = false;
}

}  // namespace seamstream::seam
