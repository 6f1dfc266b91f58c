// The correction stage (robot/correction.hpp): where the TCP is, where the seam is, what to send.
#include "seamstream/robot/correction.hpp"

#include <cmath>
#include <cstring>
#include <new>

namespace seamstream::robot {

namespace {

double dot(const double a[3], const double b[3]) noexcept { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
double norm(const double a[3]) noexcept { return std::sqrt(dot(a, a)); }
// a minus its component along the unit vector d.
void across(double a[3], const double d[3]) noexcept {
  const double k = dot(a, d);
  for (int i = 0; i < 3; ++i) a[i] -= k * d[i];
}
bool finite3(const float v[3]) noexcept { return std::isfinite(v[0]) && std::isfinite(v[1]) && std::isfinite(v[2]); }
// v scaled down to length at most lim; true when it was.
bool clamp_norm(double v[3], double lim) noexcept {
  const double n = norm(v);
  if (n <= lim) return false;
  const double k = lim / n;
  for (int i = 0; i < 3; ++i) v[i] *= k;
  return true;
}
bool valid(const CorrectionConfig& c) noexcept {
  return (c.side == -1 || c.side == 1) && c.gain > 0.0f && c.gain <= 1.0f && c.deadband_mm >= 0.0f &&
         c.max_step_mm > 0.0f && c.max_total_mm > 0.0f && std::isfinite(c.torch_offset_mm) &&
         std::isfinite(c.cross_offset_mm) && c.ramp_mm > 0.0f && c.lag_cycles >= -1 && c.lag_cycles <= kMaxLag &&
         c.min_motion_mm > 0.0f && c.max_gap_mm > 0.0f && c.quantum_mm >= 0.0 && c.quantum_mm < 1.0 &&
         c.vertex_capacity >= 2 && c.vertex_capacity <= (1u << 24) &&
         (c.mode == CorrMode::kRelative || c.mode == CorrMode::kAbsolute) &&
         (c.on_loss == OnLoss::kHold || c.on_loss == OnLoss::kRampToZero);
}

}  // namespace

const char* cycle_state_name(CycleState s) noexcept {
  switch (s) {
    case CycleState::kTracking: return "tracking";
    case CycleState::kNoSeamYet: return "no_seam_yet";
    case CycleState::kLost: return "lost";
    case CycleState::kEnded: return "ended";
    case CycleState::kNoMotion: return "no_motion";
    case CycleState::kLagUnknown: return "lag_unknown";
  }
  return "?";
}

std::size_t CorrectionStage::required_bytes(const CorrectionConfig& cfg) noexcept {
  if (!valid(cfg)) return 0;
  ArenaLayout a;
  (void)a.take<CorrectionStage>(1);
  (void)a.take<Vtx>(cfg.vertex_capacity);
  return a.bytes();
}

CorrectionStage* CorrectionStage::create(const CorrectionConfig& cfg, void* arena, std::size_t bytes,
                                         Status* status) noexcept {
  Status dummy;
  Status& st = status != nullptr ? *status : dummy;
  const std::size_t need = required_bytes(cfg);
  if (need == 0 || arena == nullptr) return st = Status::kBadArgument, nullptr;
  if (!arena_aligned(arena)) return st = Status::kMisaligned, nullptr;
  if (bytes < need) return st = Status::kBufferTooSmall, nullptr;
  ArenaLayout a(arena);
  auto* s = new (a.take<CorrectionStage>(1)) CorrectionStage();
  s->cfg_ = cfg;
  s->ring_ = a.take<Vtx>(cfg.vertex_capacity);
  s->lag_ = cfg.lag_cycles < 0 ? -1 : static_cast<int>(static_cast<std::uint8_t>(cfg.lag_cycles));  // -1: estimated
  st = Status::kOk;
  return s;
}

void CorrectionStage::push_vertex(const seam::SeamVertex& v) noexcept {
  if (v.side != cfg_.side) {
    ++st_.vertices_other_side;
    return;
  }
  ended_ = false;
  if ((v.events & seam::kSeamLost) != 0 || v.joints == 0) {
    ++st_.vertices_lost;
    pending_break_ = true;
    return;
  }
  if (!finite3(v.root) || !finite3(v.dir) || !finite3(v.tangent)) {
    ++st_.vertices_bad;
    pending_break_ = true;
    return;
  }
  if (count_ == cfg_.vertex_capacity) {
    head_ = (head_ + 1) % cfg_.vertex_capacity;
    --count_;
    ++st_.vertices_dropped;
  }
  Vtx& x = ring_[(head_ + count_) % cfg_.vertex_capacity];
  for (int i = 0; i < 3; ++i) {
    x.root[i] = static_cast<double>(v.root[i]);
    x.dir[i] = v.dir[i];
    x.tangent[i] = v.tangent[i];
  }
  x.ts = v.timestamp_ns;
  x.break_before = count_ != 0 && (pending_break_ || (v.events & seam::kSeamStart) != 0);
  pending_break_ = false;
  ++count_;
  ++st_.vertices;
}

void CorrectionStage::resync() noexcept {
  first_ = n_;
  std::memcpy(t_before_, total_, sizeof total_);
  probe_at_ = -1;
  ++st_.resyncs;
}

const double* CorrectionStage::total_at(std::int64_t j) const noexcept {
  if (j < first_) return t_before_;
  return t_[static_cast<std::size_t>(j) & (kHist - 1)];
}

// Of K = 0..kMaxLag, the one that makes p(j) - T(j-1-K) smoothest over the last kLagWindow cycles;
// kept only when the totals moved enough to tell and the best is clearly the best.
void CorrectionStage::estimate_lag() noexcept {
  const std::int64_t n = n_;
  const std::int64_t from = (n - kLagWindow + 1 > first_ + 2) ? n - kLagWindow + 1 : first_ + 2;
  if (from > n) return;
  double cost[kMaxLag + 1] = {};
  double excite = 0;
  for (std::int64_t j = from; j <= n; ++j) {
    for (int k = 0; k <= kMaxLag; ++k) {
      double r2 = 0;
      for (int i = 0; i < 3; ++i) {
        const double* p0 = p_[static_cast<std::size_t>(j) & (kHist - 1)];
        const double* p1 = p_[static_cast<std::size_t>(j - 1) & (kHist - 1)];
        const double* p2 = p_[static_cast<std::size_t>(j - 2) & (kHist - 1)];
        const double dd = (p0[i] - total_at(j - 1 - k)[i]) - 2 * (p1[i] - total_at(j - 2 - k)[i]) +
                          (p2[i] - total_at(j - 3 - k)[i]);
        r2 += dd * dd;
      }
      cost[k] += r2;
    }
    for (int i = 0; i < 3; ++i) {
      const double dt = total_at(j - 1)[i] - 2 * total_at(j - 2)[i] + total_at(j - 3)[i];
      excite += dt * dt;
    }
  }
  int best = 0;
  for (int k = 1; k <= kMaxLag; ++k)
    if (cost[k] < cost[best]) best = k;
  double second = -1;
  for (int k = 0; k <= kMaxLag; ++k)
    if (k != best && (second < 0 || cost[k] < second)) second = cost[k];
  // (2 um)^2: below that the totals did not move enough to tell one lag from another. The runner-up
  // must have seen the totals' moves (lags that tie, none of them shown yet, tell nothing), the best
  // must be clearly better.
  if (excite < 4e-6 || second < 0.25 * excite || second < 4 * cost[best] || cost[best] > 0.25 * excite) return;
  if (best != lag_) {
    if (lag_ >= 0) ++st_.lag_changes;
    lag_ = best;
  }
  probe_at_ = -1;
}

// The direction of motion and the travel a cycle, from the programmed positions q(j) = p(j) - T(j-1-K).
bool CorrectionStage::motion(double d[3], double* step) const noexcept {
  const int k = lag_ < 0 ? 0 : lag_;
  const double* pn = p_[static_cast<std::size_t>(n_) & (kHist - 1)];
  const double* tn = total_at(n_ - 1 - k);
  // The longest baseline up to kBaselineMm (a straight path's direction is the better for it; one
  // step of the totals read with the wrong lag moves it the less), at least min_motion_mm.
  bool found = false;
  // T(n-m-1-k) must still be in the ring: m + 1 + k < kHist.
  for (std::int64_t m = 1; m + 2 + kMaxLag < kHist && n_ - m >= first_; ++m) {
    const double* pm = p_[static_cast<std::size_t>(n_ - m) & (kHist - 1)];
    const double* tm = total_at(n_ - m - 1 - k);
    double v[3];
    for (int i = 0; i < 3; ++i) v[i] = (pn[i] - tn[i]) - (pm[i] - tm[i]);
    const double len = norm(v);
    if (len < static_cast<double>(cfg_.min_motion_mm)) continue;
    if (found && len > kBaselineMm) break;
    for (int i = 0; i < 3; ++i) d[i] = v[i] / len;
    *step = len / static_cast<double>(m);
    found = true;
  }
  return found;
}

double CorrectionStage::round_to(double v, double q) noexcept { return q > 0 ? std::round(v / q) * q : v; }

// What the wire carries: relative, the step rounded (so the sum sent is the robot's); absolute, the total.
void CorrectionStage::quantise(double t[3]) const noexcept {
  for (int i = 0; i < 3; ++i)
    t[i] = cfg_.mode == CorrMode::kRelative ? total_[i] + round_to(t[i] - total_[i], cfg_.quantum_mm)
                                             : round_to(t[i], cfg_.quantum_mm);
}

void CorrectionStage::finish(const double total[3], CycleOut* out) noexcept {
  for (int i = 0; i < 3; ++i) {
    out->corr_mm[i] = cfg_.mode == CorrMode::kRelative ? total[i] - total_[i] : total[i];
    out->total_mm[i] = total[i];
    out->dir[i] = have_dir_ ? dir_[i] : 0.0;
  }
  std::memcpy(total_, total, sizeof total_);
  std::memcpy(t_[static_cast<std::size_t>(n_) & (kHist - 1)], total, sizeof total_);
  const double len = norm(total);
  if (len > st_.largest_mm) st_.largest_mm = len;
  out->lag = static_cast<std::int8_t>(lag_);
  ++n_;
}

void CorrectionStage::hold(CycleOut* out, CycleState why) noexcept {
  switch (why) {
    case CycleState::kNoSeamYet: ++st_.held_no_seam; break;
    case CycleState::kLost: ++st_.held_lost; break;
    case CycleState::kEnded: ++st_.held_ended; break;
    case CycleState::kNoMotion: ++st_.held_no_motion; break;
    case CycleState::kLagUnknown: ++st_.held_lag; break;
    case CycleState::kTracking: break;
  }
  double t[3] = {total_[0], total_[1], total_[2]};
  if (cfg_.on_loss == OnLoss::kRampToZero && why != CycleState::kLagUnknown) {
    const double len = norm(t);
    const double k = len > static_cast<double>(cfg_.ramp_mm) ? (len - static_cast<double>(cfg_.ramp_mm)) / len : 0.0;
    for (int i = 0; i < 3; ++i) t[i] *= k;
    quantise(t);
  }
  out->state = why;
  out->clamped = false;
  finish(t, out);
}

// The last vertex whose travel (its root's projection on d, times sign) is at most s; count_ when
// there is none.
std::uint32_t CorrectionStage::find(double s, const double d[3], double sign) const noexcept {
  std::uint32_t lo = 0, hi = count_;  // the answer is lo - 1 once lo == hi
  while (lo < hi) {
    const std::uint32_t mid = lo + (hi - lo) / 2;
    if (sign * dot(ring_[(head_ + mid) % cfg_.vertex_capacity].root, d) <= s) lo = mid + 1;
    else hi = mid;
  }
  return lo == 0 ? count_ : lo - 1;
}

// The aim point at travel s along d (interpolated between the two vertices around it); false with
// *why set when there is none.
bool CorrectionStage::lookup(double s, const double d[3], std::uint64_t now, double aim[3], std::uint32_t* age,
                             CycleState* why) const noexcept {
  *why = CycleState::kNoSeamYet;
  if (count_ == 0) {
    if (ended_) *why = CycleState::kEnded;
    return false;
  }
  const Vtx& oldest = ring_[head_];
  const Vtx& newest = ring_[(head_ + count_ - 1) % cfg_.vertex_capacity];
  const double sign = dot(newest.root, d) >= dot(oldest.root, d) ? 1.0 : -1.0;
  const double ss = sign * s;
  const std::uint32_t i = find(ss, d, sign);
  if (i == count_) return false;  // before the first vertex
  const Vtx& a = ring_[(head_ + i) % cfg_.vertex_capacity];
  const double sa = sign * dot(a.root, d);
  const Vtx* b = &a;
  double w = 0;
  if (i + 1 < count_) {
    b = &ring_[(head_ + i + 1) % cfg_.vertex_capacity];
    const double sb = sign * dot(b->root, d);
    if (b->break_before || sb - sa > static_cast<double>(cfg_.max_gap_mm)) return *why = CycleState::kLost, false;
    w = sb > sa ? (ss - sa) / (sb - sa) : 0.0;
  } else if (ss > sa) {
    if (ended_) *why = CycleState::kEnded;
    return false;  // beyond the newest vertex
  }
  const std::uint64_t ts = a.ts < b->ts ? a.ts : b->ts;
  const std::uint64_t dt_ms = now > ts ? (now - ts) / 1000000u : 0u;
  *age = dt_ms > 0xFFFFFFFFu ? 0xFFFFFFFFu : static_cast<std::uint32_t>(dt_ms);
  if (cfg_.max_age_ms != 0 && *age > cfg_.max_age_ms) return *why = CycleState::kLost, false;
  double dir[3], tan[3];
  for (int k = 0; k < 3; ++k) {
    aim[k] = a.root[k] + w * (b->root[k] - a.root[k]);
    dir[k] = static_cast<double>(a.dir[k]) + w * static_cast<double>(b->dir[k] - a.dir[k]);
    tan[k] = static_cast<double>(a.tangent[k]) + w * static_cast<double>(b->tangent[k] - a.tangent[k]);
  }
  const double dl = norm(dir);
  if (dl > 0 && cfg_.torch_offset_mm != 0.0f)
    for (int k = 0; k < 3; ++k) aim[k] += static_cast<double>(cfg_.torch_offset_mm) * dir[k] / dl;
  if (cfg_.cross_offset_mm != 0.0f) {
    const double c[3] = {tan[1] * dir[2] - tan[2] * dir[1], tan[2] * dir[0] - tan[0] * dir[2],
                         tan[0] * dir[1] - tan[1] * dir[0]};
    const double cl = norm(c);
    if (cl > 0)
      for (int k = 0; k < 3; ++k) aim[k] += static_cast<double>(cfg_.cross_offset_mm) * c[k] / cl;
  }
  return true;
}

void CorrectionStage::cycle(const CycleIn& in, CycleOut* out) noexcept {
  *out = CycleOut{};
  ++st_.cycles;
  std::memcpy(p_[static_cast<std::size_t>(n_) & (kHist - 1)], in.tcp_mm, sizeof in.tcp_mm);
  if (!std::isfinite(in.tcp_mm[0]) || !std::isfinite(in.tcp_mm[1]) || !std::isfinite(in.tcp_mm[2])) {
    hold(out, CycleState::kNoMotion);
    resync();
    return;
  }
  if (cfg_.lag_cycles < 0) estimate_lag();
  // A step sent while the lag is unknown: held until the robot shows it (or the window passed).
  if (lag_ < 0 && probe_at_ >= 0) {
    if (n_ - probe_at_ <= kLagWindow) return hold(out, CycleState::kLagUnknown);
    probe_at_ = -1;
  }
  double d[3], step = 0;
  if (motion(d, &step)) {
    std::memcpy(dir_, d, sizeof d);
    step_ = step;
    have_dir_ = true;
  } else if (!have_dir_) {
    return hold(out, CycleState::kNoMotion);
  }
  const int k = lag_ < 0 ? 0 : lag_;
  double q[3];
  const double* tk = total_at(n_ - 1 - k);
  for (int i = 0; i < 3; ++i) q[i] = in.tcp_mm[i] - tk[i];
  // Where the TCP will be when this cycle's correction shows: K + 1 cycles on.
  const double s = dot(q, dir_) + static_cast<double>(k + 1) * step_;
  double aim[3];
  CycleState why = CycleState::kTracking;
  if (!lookup(s, dir_, in.now_ns, aim, &out->age_ms, &why)) {
    if (why == CycleState::kLost && cfg_.max_age_ms != 0 && out->age_ms > cfg_.max_age_ms) ++st_.stale;
    const std::uint32_t age = out->age_ms;
    hold(out, why);
    out->age_ms = age;
    return;
  }
  track(q, aim, out);
}

// The step towards the aim: the wanted total across d, less what was sent, deadband, gain, clamps.
void CorrectionStage::track(const double q[3], const double aim[3], CycleOut* out) noexcept {
  double e[3];
  for (int i = 0; i < 3; ++i) e[i] = aim[i] - q[i];
  across(e, dir_);
  for (int i = 0; i < 3; ++i) e[i] -= total_[i];
  across(e, dir_);
  bool clamped = false;
  if (norm(e) < static_cast<double>(cfg_.deadband_mm)) {
    e[0] = e[1] = e[2] = 0;
    ++st_.deadband;
  }
  for (int i = 0; i < 3; ++i) e[i] *= static_cast<double>(cfg_.gain);
  if (clamp_norm(e, static_cast<double>(cfg_.max_step_mm))) {
    ++st_.clamped_step;
    clamped = true;
  }
  double t[3];
  for (int i = 0; i < 3; ++i) t[i] = total_[i] + e[i];
  across(t, dir_);  // the total too has nothing along the motion
  if (clamp_norm(t, static_cast<double>(cfg_.max_total_mm))) {
    ++st_.clamped_total;
    clamped = true;
  }
  quantise(t);
  if (lag_ < 0 && (t[0] != total_[0] || t[1] != total_[1] || t[2] != total_[2])) probe_at_ = n_;
  ++st_.tracking;
  const std::uint32_t age = out->age_ms;
  out->state = CycleState::kTracking;
  out->clamped = clamped;
  finish(t, out);
  out->age_ms = age;
}

}  // namespace seamstream::robot
