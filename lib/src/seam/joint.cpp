#include "seamstream/seam/joint.hpp"

#include <algorithm>
#include <cmath>

namespace seamstream::seam {

namespace {
constexpr std::uint32_t kScoreSample = 64;   // hypotheses are scored on about this many points
constexpr std::uint32_t kMinHypotheses = 12;
constexpr std::uint32_t kBins = 128;         // toe search: bins along a plate from the root
constexpr std::uint32_t kChordBins = 16;     // occlusion: bins along the toe chord
constexpr float kPi = 3.14159265358979f;
constexpr float kMinPairMm = 4.0f;  // the two points of a line hypothesis at least this far apart
constexpr float kInnerMarginMm = 2.0f;  // refit_corner's inner list: this much past the window and band
constexpr float kToeFitMm = 0.4f;  // the bead's end continued from its last 0.4 mm (best of 0.4, 0.6, 1.0 over the bead shapes)

// tan on [0, 40 degrees] from the Taylor series of sin and cos: only +, * and /, so every platform
// (glibc, newlib on the Cortex-M7) computes the same bits, and the firmware's seam is the host's.
float tan_deterministic(float a) {
  const float a2 = a * a;
  const float s = a * (1.0f - a2 / 6.0f * (1.0f - a2 / 20.0f * (1.0f - a2 / 42.0f * (1.0f - a2 / 72.0f * (1.0f - a2 / 110.0f)))));
  const float c = 1.0f - a2 / 2.0f * (1.0f - a2 / 12.0f * (1.0f - a2 / 30.0f * (1.0f - a2 / 56.0f * (1.0f - a2 / 90.0f))));
  return s / c;
}
}  // namespace

struct JointExtractor::Bin {
  float bead_max, plate_min;  // -1: no bead point; 1e30: no plate point
};

void JointExtractor::layout(ArenaLayout& a, std::uint32_t max_points) noexcept {
  u_ = a.take<float>(max_points);
  v_ = a.take<float>(max_points);
  lu_ = a.take<float>(max_points);
  lv_ = a.take<float>(max_points);
  idx_ = a.take<std::uint32_t>(max_points);
  bins_ = a.take<Bin>(std::size_t{2} * kBins);  // the flange's, then the web's
  cap_ = max_points;
}

Status JointExtractor::configure(const JointConfig& c) noexcept {
  const float up = std::sqrt(c.up_u * c.up_u + c.up_v * c.up_v);
  if (c.travel_axis > 2 || !(up > 1e-6f) || !(c.band_mm > 0.0f && c.band_mm < 1e3f) ||
      !(c.window_mm > 0.0f && c.window_mm < 1e4f) || !(c.max_leg_mm > 0.0f && c.max_leg_mm < 1e4f) ||
      !(c.angle_gate_deg > 0.0f && c.angle_gate_deg <= 40.0f) || c.hypotheses == 0 || c.hypotheses > 4096 ||
      c.min_plate_points < 3)
    return Status::kBadArgument;
  cfg_ = c;
  cu_ = c.up_u / up;
  cv_ = c.up_v / up;
  tan_gate_ = tan_deterministic(c.angle_gate_deg * kPi / 180.0f);
  rng_ = Rng(c.seed);
  return Status::kOk;
}

// Candidates (idx_[0, k)) within `band` of l, on every stride-th candidate.
std::uint32_t JointExtractor::count(const Line& l, float band, std::uint32_t k, std::uint32_t stride) const noexcept {
  std::uint32_t c = 0;
  const Line ln = l;
  const float* const u = u_;
  const float* const v = v_;
  const std::uint32_t* const idx = idx_;
  for (std::uint32_t i = 0; i < k; i += stride) c += std::fabs(line_dist(ln, u[idx[i]], v[idx[i]])) < band ? 1u : 0u;
  return c;
}

namespace {
// floor(t) & 511, as (std::int64_t)std::floor(t) & 511 gives it, without the 64-bit conversion
// and the libm call where |t| < 2^30 (an int32 holds it, and there (float)q is t's own value when
// t is not exactly q's): every target, the same bins.
[[gnu::always_inline]] inline std::uint32_t bin512(float t) {
  if (std::fabs(t) < 1073741824.0f) {
#if defined(__ARM_ARCH_7EM__) && defined(__ARM_FP) && (__ARM_FP & 8)
    // The Cortex-M7's FPv5 rounds down in one instruction (vrintm); floor is exact everywhere.
    return static_cast<std::uint32_t>(static_cast<std::int32_t>(std::floor(t))) & 511u;
#else
    auto q = static_cast<std::int32_t>(t);  // toward zero
    if (static_cast<float>(q) > t) --q;     // a negative t with a fraction: one lower
    return static_cast<std::uint32_t>(q) & 511u;
#endif
  }
  return static_cast<std::uint32_t>(static_cast<std::int64_t>(std::floor(t)) & 511);
}
}  // namespace

// A hypothesis's score: how much length of the line its inliers cover (half-millimetre bins over
// 256 mm, wrapping), then how many there are. A plate is long; the steep flank of a densely kept
// bead holds many points on a short stretch, and must not win over a sparser plate. Over the
// candidates sampled into lu_, lv_[0, n) (ransac()). 0 as soon as the score cannot exceed `beat`
// (even were every point left an inlier in a bin of its own): the caller keeps only a higher one.
std::uint64_t JointExtractor::score(const Line& l, std::uint32_t n, std::uint64_t beat) const noexcept {
  std::uint32_t bits[16] = {};  // 32-bit words: single instructions on the Cortex-M7
  std::uint32_t c = 0, covered = 0;
  const float tu = -l.nv, tv = l.nu;  // along the line
  const float band = cfg_.band_mm;
  // ((covered + rest) << 32 | (c + rest)) <= beat, in 32-bit halves.
  const auto beat_covered = static_cast<std::uint32_t>(beat >> 32), beat_c = static_cast<std::uint32_t>(beat);
  // In locals: the stores to bits[] would have them loaded again a point (-Os).
  const Line ln = l;
  const float* const su = lu_;
  const float* const sv = lv_;
  for (std::uint32_t i = 0; i < n; ++i) {
    if ((i & 3) == 0) {
      const std::uint32_t rest = n - i, most = covered + rest;
      if (most < beat_covered || (most == beat_covered && c + rest <= beat_c)) return 0;
    }
    const float u = su[i], v = sv[i];
    if (!(std::fabs(ln.nu * u + ln.nv * v - ln.d) < band)) continue;
    ++c;
    const std::uint32_t b = bin512(2.0f * (u * tu + v * tv));  // half millimetres
    const std::uint32_t bit = 1u << (b & 31);
    covered += (bits[b >> 5] & bit) == 0 ? 1u : 0u;
    bits[b >> 5] |= bit;
  }
  return (std::uint64_t{covered} << 32) | c;
}

// The best line through two of the candidates idx_[0, k): horizontal (within the gate of the u
// axis) or vertical; parallel to *par within 5 degrees when given. inliers = 0: none found; else
// how many candidates are within band_mm of it (with count_inliers false: 1, the caller counts).
JointExtractor::Line JointExtractor::ransac(bool horizontal, std::uint32_t k, const Line* par, bool count_inliers) noexcept {
  Line best{0, 1, 0, 0};
  if (k < cfg_.min_plate_points) return best;
  const std::uint32_t stride = std::max<std::uint32_t>(1, k / kScoreSample);
  const std::uint32_t scored = (k + stride - 1) / stride;  // candidates a hypothesis is scored on
  const float sampled = static_cast<float>(scored);
  // The scored candidates side by side (lu_, lv_ serve joint_of() only, later).
  {
    const float* const u = u_;
    const float* const v = v_;
    const std::uint32_t* const idx = idx_;
    float* const su = lu_;
    float* const sv = lv_;
    for (std::uint32_t i = 0, j = 0; i < k; i += stride, ++j) {
      su[j] = u[idx[i]];
      sv[j] = v[idx[i]];
    }
  }
  std::uint64_t best_score = 0;
  // Adaptive: stop once a better line than the best would have been drawn with 99% odds (the
  // best's inlier share w: the n with (1 - w^2)^n <= 0.01), never before kMinHypotheses.
  std::uint32_t needed = cfg_.hypotheses;
  for (std::uint32_t h = 0, draws = 0; h < needed && draws < 8 * cfg_.hypotheses; ++draws) {
    const std::uint32_t a = idx_[rng_.below(k)], b = idx_[rng_.below(k)];
    const float du = u_[b] - u_[a], dv = v_[b] - v_[a];
    const float len = std::sqrt(du * du + dv * dv);
    if (!(len > kMinPairMm)) continue;  // a plate is long: a pair on a short flank is no plate
    if (horizontal ? std::fabs(dv) > tan_gate_ * std::fabs(du) : std::fabs(du) > tan_gate_ * std::fabs(dv)) continue;
    ++h;
    Line l{-dv / len, du / len, 0, 0};
    if (horizontal ? l.nv < 0 : l.nu < 0) {
      l.nu = -l.nu;
      l.nv = -l.nv;
    }
    if (par != nullptr && l.nu * par->nu + l.nv * par->nv < 0.9962f) continue;  // cos 5 degrees
    l.d = l.nu * u_[a] + l.nv * v_[a];
    const std::uint64_t s = score(l, scored, best_score);
    if (s > best_score) {
      best_score = s;
      best = l;
      const float w = std::min(0.99f, static_cast<float>(s & 0xFFFFFFFFu) / sampled);
      // The smallest n with (1 - w^2)^n <= 0.01, by multiplying (no libm: the same on every target).
      const float miss = 1.0f - w * w;
      std::uint32_t n = 1;
      for (float p = miss; p > 0.01f && n < cfg_.hypotheses; p *= miss) ++n;
      needed = std::clamp(n, std::min(kMinHypotheses, cfg_.hypotheses), cfg_.hypotheses);
    }
  }
  if (best_score != 0) best.inliers = count_inliers ? count(best, cfg_.band_mm, k, 1) : 1;
  return best;
}

// A line fit's sums, in the order the points come (the same order, the same bits).
struct JointExtractor::Sums {
  double su = 0, sv = 0, suu = 0, svv = 0, suv = 0;
  std::uint32_t n = 0;
  [[gnu::always_inline]] void add(float uf, float vf) noexcept {
    const double u = static_cast<double>(uf), v = static_cast<double>(vf);
    su += u;
    sv += v;
    suu += u * u;
    svv += v * v;
    suv += u * v;
    ++n;
  }
};

// Total least squares over the points within `band` of l. Keeps the normal's orientation. False
// with fewer than 3.
bool JointExtractor::refit(Line& l, float band, float* rss, std::uint32_t* k) const noexcept {
  Sums s;
  const Line ln = l;
  const float* const u = u_;
  const float* const v = v_;
  const std::uint32_t m = m_;
  for (std::uint32_t i = 0; i < m; ++i)
    if (std::fabs(line_dist(ln, u[i], v[i])) < band) s.add(u[i], v[i]);
  *k = s.n;
  return solve(l, s, rss);
}

// The line of a fit's sums into l (its normal's orientation kept), and its residual sum of squares.
bool JointExtractor::solve(Line& l, const Sums& s, float* rss) noexcept {
  const std::uint32_t n = s.n;
  if (n < 3) return false;
  const double mu = s.su / n, mv = s.sv / n;
  const double cuu = s.suu / n - mu * mu, cvv = s.svv / n - mv * mv, cuv = s.suv / n - mu * mv;
  // The normal is the eigenvector of the smaller eigenvalue of [[cuu, cuv], [cuv, cvv]].
  const double tr = cuu + cvv, det = cuu * cvv - cuv * cuv;
  const double lmin = 0.5 * tr - std::sqrt(std::max(0.0, 0.25 * tr * tr - det));
  double nu = cuv, nv = lmin - cuu;
  if (std::fabs(nu) + std::fabs(nv) < 1e-12) {
    nu = lmin - cvv;
    nv = cuv;
  }
  const double len = std::sqrt(nu * nu + nv * nv);
  if (!(len > 0.0)) return false;
  nu /= len;
  nv /= len;
  if (nu * static_cast<double>(l.nu) + nv * static_cast<double>(l.nv) < 0) {
    nu = -nu;
    nv = -nv;
  }
  l.nu = static_cast<float>(nu);
  l.nv = static_cast<float>(nv);
  l.d = static_cast<float>(nu * mu + nv * mv);
  *rss = static_cast<float>(std::max(0.0, lmin) * n);
  return true;
}

namespace {
bool intersect(float anu, float anv, float ad, float bnu, float bnv, float bd, float out[2]) {
  const float det = anu * bnv - anv * bnu;
  if (!(std::fabs(det) > 0.5f)) return false;  // more than 30 degrees apart
  out[0] = (ad * bnv - anv * bd) / det;
  out[1] = (anu * bd - ad * bnu) / det;
  return true;
}
}  // namespace

// The points near the root, copied into the local arrays (every pass of joint_of looks at those
// only); returns how many. In the same pass, orient()'s count: side[0] (side[1]) the flange
// points among them within max_leg_mm of the root on the +tf (-tf) side, tf = (f.nv, -f.nu). And
// the inner list for refit_corner: idx_[0, c.n_inner), the local points within c.inner_mm =
// window_mm + band_mm + kInnerMarginMm of the root (0: none, where the coordinates are so large
// that a float's rounding could reach the margin's slack).
std::uint32_t JointExtractor::gather_near(Corner& c, std::uint32_t side[2]) noexcept {
  const float reach = cfg_.max_leg_mm, band = cfg_.band_mm;
  const float r2max = (cfg_.window_mm + reach + 1.0f) * (cfg_.window_mm + reach + 1.0f);
  std::uint32_t lm = 0, pos = 0, neg = 0;
  const Line f = c.f;
  const float tf0 = f.nv, tf1 = -f.nu;
  const float r0 = c.root[0], r1 = c.root[1];  // in locals: the stores could alias them
  const float* const u = u_;
  const float* const v = v_;
  float* const lu = lu_;
  float* const lv = lv_;
  const std::uint32_t m = m_;
  const float rin = cfg_.window_mm + band + kInnerMarginMm, r2in = rin * rin;
  std::uint32_t* const inner = idx_;
  std::uint32_t n_inner = 0;
  for (std::uint32_t i = 0; i < m; ++i) {
    const float du = u[i] - r0, dv = v[i] - r1;
    const float r2 = du * du + dv * dv;
    if (r2 > r2max) continue;
    if (r2 <= r2in) inner[n_inner++] = lm;
    lu[lm] = u[i];
    lv[lm] = v[i];
    ++lm;
    if (!(std::fabs(line_dist(f, u[i], v[i])) < band)) continue;
    const float a = du * tf0 + dv * tf1;
    pos += (a > 0.0f && a <= reach) ? 1u : 0u;
    neg += (a < 0.0f && a >= -reach) ? 1u : 0u;
  }
  side[0] = pos;
  side[1] = neg;
  c.r0[0] = r0;
  c.r0[1] = r1;
  c.n_inner = n_inner;
  c.inner_mm = std::fabs(r0) < 1e4f && std::fabs(r1) < 1e4f ? rin : 0.0f;
  return lm;
}

// The air side: the side of the face with more flange points near the root (the web's own
// material hides the flange on the other side for its thickness and the far bead); the plates'
// directions from the root into it. False when the sides tie. pos, neg: gather_near()'s count.
bool JointExtractor::orient(Corner& c, std::uint32_t pos, std::uint32_t neg) const noexcept {
  const Line& f = c.f;
  const float tf0[2] = {f.nv, -f.nu};
  if (pos == neg) return false;
  c.sgn = pos > neg ? 1.0f : -1.0f;
  c.tf[0] = c.sgn * tf0[0];
  c.tf[1] = c.sgn * tf0[1];
  Line& w = c.w;
  if (w.nu * c.tf[0] + w.nv * c.tf[1] < 0) {  // the web's normal into the air, toward the flange points
    w.nu = -w.nu;
    w.nv = -w.nv;
    w.d = -w.d;
  }
  c.tw[0] = -w.nv;
  c.tw[1] = w.nu;
  if (c.tw[0] * f.nu + c.tw[1] * f.nv < 0) {
    c.tw[0] = -c.tw[0];
    c.tw[1] = -c.tw[1];
  }
  return true;
}

// The plates refitted on their points within the window, from lo_f / lo_w along each plate from
// the root, both in one pass (each plate's points: within b of its line, their coordinate along
// it from the root in [lo, lo + window_mm]); the root and the directions follow the lines. False
// when the lines no longer meet.
bool JointExtractor::refit_corner(Corner& c, float lo_f, float lo_w, float b) const noexcept {
  Line nf = c.f, nw = c.w;
  const float hi_f = lo_f + cfg_.window_mm, hi_w = lo_w + cfg_.window_mm;
  Sums sf, sw;
  const float r0 = c.root[0], r1 = c.root[1], tf0 = c.tf[0], tf1 = c.tf[1], tw0 = c.tw[0], tw1 = c.tw[1];
  const float* const u = u_;
  const float* const v = v_;
  auto visit = [&](std::uint32_t i) __attribute__((always_inline)) {
    if (std::fabs(line_dist(nf, u[i], v[i])) < b) {
      const float t = (u[i] - r0) * tf0 + (v[i] - r1) * tf1;
      if (!(t < lo_f || t > hi_f)) sf.add(u[i], v[i]);
    }
    if (std::fabs(line_dist(nw, u[i], v[i])) < b) {
      const float t = (u[i] - r0) * tw0 + (v[i] - r1) * tw1;
      if (!(t < lo_w || t > hi_w)) sw.add(u[i], v[i]);
    }
  };
  // A point either fit takes is within b of its line (which passes through the root) and within
  // [lo, hi] along it: within sqrt(b^2 + max(|lo|, |hi|)^2) <= max(|lo|, |hi|) + b of the root,
  // and so within that plus the root's move since gather_near of the root there: on the inner list
  // when that (with 0.05 mm for rounding) is within its radius. The list keeps the points' order,
  // so the sums are the same bits as over every point.
  const float du0 = c.root[0] - c.r0[0], dv0 = c.root[1] - c.r0[1];
  const float span = std::max(std::max(std::fabs(lo_f), std::fabs(hi_f)), std::max(std::fabs(lo_w), std::fabs(hi_w)));
  if (c.inner_mm > 0.0f && span + b + std::sqrt(du0 * du0 + dv0 * dv0) + 0.05f <= c.inner_mm) {
    for (std::uint32_t q = 0; q < c.n_inner; ++q) visit(idx_[q]);
  } else {
    for (std::uint32_t i = 0; i < m_; ++i) visit(i);
  }
  float rf = 0, rw = 0;
  if (solve(nf, sf, &rf)) c.f = nf, c.rss_f = rf, c.kf = sf.n;
  if (solve(nw, sw, &rw)) c.w = nw, c.rss_w = rw, c.kw = sw.n;
  float r2[2];
  if (!intersect(c.f.nu, c.f.nv, c.f.d, c.w.nu, c.w.nv, c.w.d, r2)) return false;
  c.root[0] = r2[0];
  c.root[1] = r2[1];
  c.tf[0] = c.sgn * c.f.nv;
  c.tf[1] = -c.sgn * c.f.nu;
  c.tw[0] = -c.w.nv;
  c.tw[1] = c.w.nu;
  if (c.tw[0] * c.f.nu + c.tw[1] * c.f.nv < 0) {
    c.tw[0] = -c.tw[0];
    c.tw[1] = -c.tw[1];
  }
  return true;
}

// The noise of the last refit, and the band (4 sigma, within [0.04 mm, band_mm]) it gives.
void JointExtractor::update_noise(Corner& c) const noexcept {
  const std::uint32_t dof = c.kf + c.kw > 4 ? c.kf + c.kw - 4 : 1;
  c.sigma = std::sqrt((c.rss_f + c.rss_w) / static_cast<float>(dof));
  c.tau = std::clamp(4.0f * c.sigma, 0.04f, cfg_.band_mm);
}

// Both toes in one pass over the points near the root (toe_at[0] along the flange, toe_at[1] along the
// web): along each plate from the root, the bead ends where at least 0.5 mm of plate follows with
// no bead point in it (spatter farther out is not the bead). found[]: a bead was there. The
// points off both plates (the bead's candidates) go to idx_[0, n) in order, for toe_end and
// describe_bead; returns n.
std::uint32_t JointExtractor::toes(const Corner& c, float toe_at[2], bool found[2]) noexcept {
  const float reach = cfg_.max_leg_mm, tau = c.tau;
  const float bw = std::max(reach / static_cast<float>(kBins), 0.1f);
  Bin* const bf = bins_;
  Bin* const bwb = bins_ + kBins;
  for (std::uint32_t b = 0; b < 2 * kBins; ++b) bins_[b] = Bin{-1.0f, 1e30f};
  std::uint32_t nb = 0;
  auto put = [&](Bin* bins, float a, bool bead, float h_own) __attribute__((always_inline)) {
    if (!(a >= 0.0f && a < reach)) return;
    if (bead) {
      Bin& x = bins[std::min(kBins - 1, static_cast<std::uint32_t>(a / bw))];
      x.bead_max = std::max(x.bead_max, a);
    } else if (std::fabs(h_own) <= tau) {
      Bin& x = bins[std::min(kBins - 1, static_cast<std::uint32_t>(a / bw))];
      x.plate_min = std::min(x.plate_min, a);
    }
  };
  // The corner's values in locals: the bins' stores could alias c's floats, and each would be
  // loaded again a point.
  const Line f = c.f, w = c.w;
  const float r0 = c.root[0], r1 = c.root[1], tf0 = c.tf[0], tf1 = c.tf[1], tw0 = c.tw[0], tw1 = c.tw[1];
  const float* const u = u_;
  const float* const v = v_;
  std::uint32_t* const idx = idx_;
  const std::uint32_t m = m_;
  for (std::uint32_t i = 0; i < m; ++i) {
    const float du = u[i] - r0, dv = v[i] - r1;
    const float af = du * tf0 + dv * tf1, aw = du * tw0 + dv * tw1;
    const float hf = line_dist(f, u[i], v[i]), hw = line_dist(w, u[i], v[i]);
    const bool off = hf > tau && hw > tau;  // toe_end's and describe_bead's candidates
    if (off) idx[nb++] = i;
    const bool bead = off && hf < reach && hw < reach && hf + hw < 1.5f * reach;
    put(bf, af, bead, hf);
    put(bwb, aw, bead, hw);
  }
  toe_at[0] = toe_of(c, bf, true, nb, &found[0]);
  toe_at[1] = toe_of(c, bwb, false, nb, &found[1]);
  return nb;
}

// One plate's toe from its bins (a bin holds a bead point when bead_max >= 0, a plate point when
// plate_min < 1e30).
float JointExtractor::toe_of(const Corner& c, const Bin* bins, bool flange, std::uint32_t nb, bool* found) const noexcept {
  const float bw = std::max(cfg_.max_leg_mm / static_cast<float>(kBins), 0.1f);
  const std::uint32_t need = std::max<std::uint32_t>(1, static_cast<std::uint32_t>(std::ceil(0.5f / bw)));
  float last_bead = -1.0f;
  std::uint32_t run = 0, run_start = kBins;
  for (std::uint32_t b = 0; b < kBins; ++b) {
    if (bins[b].bead_max >= 0.0f) {
      last_bead = bins[b].bead_max;
      run = 0;
      run_start = kBins;
    } else if (bins[b].plate_min < 1e30f) {
      if (run == 0) run_start = b;
      if (++run >= need) break;
    }
  }
  *found = last_bead >= 0.0f;
  if (!*found) return 0.0f;
  const float next = (run_start < kBins && bins[run_start].plate_min < 1e29f) ? bins[run_start].plate_min : last_bead;
  return toe_end(c, flange ? c.tf : c.tw, flange ? c.f : c.w, last_bead, next, nb);
}

// Where the bead's last kToeFitMm, continued as a line, meets the plate (a shallow bead's end
// hides in the noise band), else halfway between the outermost bead point and the first plate
// point. Over the points off both plates, idx_[0, nb) (toes()), those within reach of both.
float JointExtractor::toe_end(const Corner& c, const float* t, const Line& own, float last_bead, float next,
                              std::uint32_t nb) const noexcept {
  const float reach = cfg_.max_leg_mm;
  double s1 = 0, sa = 0, sh = 0, saa = 0, sah = 0;
  for (std::uint32_t q = 0; q < nb; ++q) {
    const std::uint32_t i = idx_[q];
    const float du = u_[i] - c.root[0], dv = v_[i] - c.root[1];
    const float a = du * t[0] + dv * t[1];
    if (!(a >= last_bead - kToeFitMm && a <= last_bead)) continue;
    const float hf = dist(c.f, i), hw = dist(c.w, i);
    if (!(hf < reach && hw < reach)) continue;
    const double h = static_cast<double>(dist(own, i));
    s1 += 1;
    sa += static_cast<double>(a);
    sh += h;
    saa += static_cast<double>(a) * static_cast<double>(a);
    sah += static_cast<double>(a) * h;
  }
  const double den = s1 * saa - sa * sa;
  if (s1 >= 3 && den > 1e-9) {
    const double slope = (s1 * sah - sa * sh) / den;
    if (slope < -0.05) {
      const double k = (sh - slope * sa) / s1;  // h = k + slope a
      const float a0 = static_cast<float>(-k / slope);
      // A steep end (over 45 degrees) meets the plate before its first point; a shallow one can
      // run on inside the noise band beyond it, up to a millimetre.
      const float bound = slope < -1.0 ? std::max(next, last_bead + 0.05f) : last_bead + 1.0f;
      if (a0 >= last_bead && a0 <= bound) return a0;
    }
  }
  return 0.5f * (last_bead + next);
}

// A bead between the toes: the toes and legs, its points' distance from the toe chord (the
// convexity), and how much of the chord they cover. Over the points off both plates (toes()'s
// idx_[0, n_off), from the same corner).
void JointExtractor::describe_bead(const Corner& c, float toe_a, float toe_b, std::uint32_t n_off, Joint& j) const noexcept {
  const float* root = c.root;
  j.toe_flange[0] = root[0] + toe_a * c.tf[0];
  j.toe_flange[1] = root[1] + toe_a * c.tf[1];
  j.toe_web[0] = root[0] + toe_b * c.tw[0];
  j.toe_web[1] = root[1] + toe_b * c.tw[1];
  j.leg_flange_mm = toe_a;
  j.leg_web_mm = toe_b;
  j.root_gap_mm = std::nanf("");
  const float cu = j.toe_web[0] - j.toe_flange[0], cv = j.toe_web[1] - j.toe_flange[1];
  const float cl = std::sqrt(cu * cu + cv * cv);
  float nu = cv / cl, nv = -cu / cl;                                 // chord normal, away from the root
  if ((j.toe_flange[0] - root[0]) * nu + (j.toe_flange[1] - root[1]) * nv < 0) nu = -nu, nv = -nv;
  std::uint32_t occupied[kChordBins] = {};
  float hi = 0.0f, lo = 0.0f;
  std::uint32_t nb = 0;
  for (std::uint32_t q = 0; q < n_off; ++q) {  // the points off both plates (toes(), with this c)
    const std::uint32_t i = idx_[q];
    const float du = u_[i] - root[0], dv = v_[i] - root[1];
    const float a = du * c.tf[0] + dv * c.tf[1], b = du * c.tw[0] + dv * c.tw[1];
    if (!(a < toe_a && b < toe_b)) continue;
    const float pu = u_[i] - j.toe_flange[0], pv = v_[i] - j.toe_flange[1];
    const float s = (pu * cu + pv * cv) / (cl * cl);
    if (s < 0.0f || s > 1.0f) continue;
    const float h = pu * nu + pv * nv;
    hi = std::max(hi, h);
    lo = std::min(lo, h);
    occupied[std::min(kChordBins - 1, static_cast<std::uint32_t>(s * kChordBins))] = 1;
    ++nb;
  }
  j.bead_points = nb;
  j.convexity_mm = hi >= -lo ? hi : lo;
  std::uint32_t occ = 0;
  for (std::uint32_t b : occupied) occ += b;
  const float cover = static_cast<float>(occ) / static_cast<float>(kChordBins);
  j.bead_cover = cover;
  if (cover < 0.75f) j.reasons |= kReasonOcclusion;
}

// No bead: the toes at the root, and the web face's lowest point off the flange: the gap under an
// open joint (one under the inlier band reads 0: the face's points there are the flange's too).
void JointExtractor::describe_gap(const Corner& c, Joint& j) const noexcept {
  const float* root = c.root;
  j.toe_flange[0] = j.toe_web[0] = root[0];
  j.toe_flange[1] = j.toe_web[1] = root[1];
  j.reasons |= kReasonNoBead;
  float low = 1e30f;
  for (std::uint32_t i = 0; i < m_; ++i) {
    if (!(std::fabs(dist(c.w, i)) <= c.tau) || !(dist(c.f, i) > c.tau)) continue;
    const float b = (u_[i] - root[0]) * c.tw[0] + (v_[i] - root[1]) * c.tw[1];
    if (b < cfg_.window_mm) low = std::min(low, b);
  }
  j.root_gap_mm = low < 1e29f && low > cfg_.band_mm ? low : 0.0f;
}

// One side of the joint: the web face `w` over the flange `f`. False when it is not a joint.
bool JointExtractor::joint_of(Line f, Line w, Joint& j) noexcept {
  Corner c{};
  c.f = f;
  c.w = w;
  if (!intersect(f.nu, f.nv, f.d, w.nu, w.nv, w.d, c.root)) return false;
  const float band = cfg_.band_mm;
  // Every pass below looks at the points near the root only: the local arrays stand in for the
  // profile's until this returns.
  struct Local {
    JointExtractor& x;
    float *u, *v;
    std::uint32_t m;
    Local(JointExtractor& e, std::uint32_t n) : x(e), u(e.u_), v(e.v_), m(e.m_) {
      x.u_ = x.lu_;
      x.v_ = x.lv_;
      x.m_ = n;
    }
    ~Local() {
      x.u_ = u;
      x.v_ = v;
      x.m_ = m;
    }
    Local(const Local&) = delete;
    Local& operator=(const Local&) = delete;
  };
  std::uint32_t side[2];
  const Local local(*this, gather_near(c, side));
  if (!orient(c, side[0], side[1])) return false;
  // From a band's width off the corner: a point there is on both lines.
  for (int pass = 0; pass < 2; ++pass)
    if (!refit_corner(c, band, band, band)) return false;
  update_noise(c);
  float toe_at[2];
  bool found[2];
  std::uint32_t n_off = toes(c, toe_at, found);
  c.inner_mm = 0.0f;  // toes() wrote its own list over the inner one
  bool bead = found[0] && found[1];
  if (bead) {
    // Once more on the plates beyond the toes only, in the noise's band: the bead's shallow end
    // near a toe no longer pulls the lines (and the root) toward it.
    if (!refit_corner(c, toe_at[0] + 0.3f, toe_at[1] + 0.3f, std::min(band, std::max(c.tau, 0.06f)))) return false;
    update_noise(c);
    n_off = toes(c, toe_at, found);
    bead = found[0] && found[1];
  }
  j = Joint{};
  j.reasons = 0;
  j.flange_points = c.kf;
  j.web_points = c.kw;
  j.noise_mm = c.sigma;
  if (bead) describe_bead(c, toe_at[0], toe_at[1], n_off, j);
  else describe_gap(c, j);
  j.root[0] = c.root[0];
  j.root[1] = c.root[1];
  j.n_flange[0] = c.f.nu;
  j.n_flange[1] = c.f.nv;
  j.n_web[0] = c.w.nu;
  j.n_web[1] = c.w.nv;
  j.side = static_cast<std::int8_t>(c.w.nu > 0 ? 1 : -1);
  return true;
}

// The profile's finite points into the frame where up is +v (u_, v_, m_); *travel_mm their mean
// travel. False when too few for two plates.
bool JointExtractor::load(const Point* pts, std::size_t n, float* travel_mm) noexcept {
  double travel = 0;
  switch (cfg_.travel_axis) {
    case 0: travel = load_axes<0, 1, 2>(pts, n); break;
    case 1: travel = load_axes<1, 0, 2>(pts, n); break;
    default: travel = load_axes<2, 0, 1>(pts, n); break;
  }
  if (m_ < 2 * cfg_.min_plate_points) return false;
  *travel_mm = static_cast<float>(travel / m_);
  return true;
}

// load()'s pass for one travel axis (ta; u and v the others, in order): u_, v_, idx_ = 0, 1, ...
// (find_faces' first candidates: every point), m_; returns the travel coordinates' sum.
template <unsigned Ta, unsigned Ua, unsigned Va>
double JointExtractor::load_axes(const Point* pts, std::size_t n) noexcept {
  std::uint32_t m = 0;
  double travel = 0;
  const float cu = cu_, cv = cv_;  // in locals: the stores below could alias the members
  float* const uo = u_;
  float* const vo = v_;
  std::uint32_t* const idx = idx_;
  for (std::size_t i = 0; i < n; ++i) {
    const Point& p = pts[i];
    if (!(p.x_mm * 0.0f + p.y_mm * 0.0f + p.z_mm * 0.0f == 0.0f)) continue;  // is_finite(p), inlined under -Os too
    const float u = coord(p, Ua), v = coord(p, Va);
    // Into the frame where up is +v.
    uo[m] = u * cv - v * cu;
    vo[m] = u * cu + v * cv;
    idx[m] = m;
    travel += static_cast<double>(coord(p, Ta));
    ++m;
  }
  m_ = m;
  return travel;
}

// The flange (the best horizontal line over all points) and the web's faces (vertical lines among
// the points above it: one, or two when the other face shows behind the first). Returns how many
// faces (0: no joint).
int JointExtractor::find_faces(Line* flange, Line faces[2]) noexcept {
  Line f = ransac(true, m_, nullptr, false);
  if (f.inliers == 0) return 0;
  float rss = 0;
  std::uint32_t kf = 0;
  // The refit's points are the line's inliers among all (the candidates here): their count first.
  (void)refit(f, cfg_.band_mm, &rss, &kf);
  f.inliers = kf;
  if (f.inliers < cfg_.min_plate_points) return 0;
  *flange = f;
  // The web's candidates (above the flange's band) to idx_[0, k); the flange's band, for `behind`
  // below, to idx_[top, m_) (the two sets are apart: d > band against |d| < band).
  std::uint32_t k = 0, top = m_;
  {
    const float band = cfg_.band_mm;  // in locals: the stores to idx_ would have them loaded again a point (-Os)
    const float* const u = u_;
    const float* const v = v_;
    std::uint32_t* const idx = idx_;
    const std::uint32_t m = m_;
    for (std::uint32_t i = 0; i < m; ++i) {
      const float d = line_dist(f, u[i], v[i]);
      if (d > band) idx[k++] = i;
      else if (std::fabs(d) < band) idx[--top] = i;
    }
  }
  Line w1 = ransac(false, k, nullptr, true);
  if (w1.inliers < cfg_.min_plate_points) return 0;
  std::uint32_t kw = 0;
  (void)refit(w1, cfg_.band_mm, &rss, &kw);
  faces[0] = faces[1] = w1;
  int nfaces = 1;
  // The web's other face can only be behind this one: on the side of it away from the flange
  // points next to it (its air side). A profile that sees one fillet has next to nothing there.
  float root1[2];
  float behind = 0.0f;  // the sign of dist(w1, .) on the material side
  if (intersect(f.nu, f.nv, f.d, w1.nu, w1.nv, w1.d, root1)) {
    std::uint32_t pos = 0, neg = 0;
    for (std::uint32_t q = top; q < m_; ++q) {  // ransac() and refit() leave idx_ as it was
      const float d = dist(w1, idx_[q]);
      pos += (d > 0.0f && d <= cfg_.max_leg_mm) ? 1u : 0u;
      neg += (d < 0.0f && d >= -cfg_.max_leg_mm) ? 1u : 0u;
    }
    behind = pos > neg ? -1.0f : pos < neg ? 1.0f : 0.0f;
  }
  std::uint32_t k2 = 0;
  {
    const Line l1 = w1;
    const float* const u = u_;
    const float* const v = v_;
    std::uint32_t* const idx = idx_;
    for (std::uint32_t i = 0; i < k && behind != 0.0f; ++i)
      if (behind * line_dist(l1, u[idx[i]], v[idx[i]]) > 1.0f) idx[k2++] = idx[i];
  }
  Line w2 = ransac(false, k2, &w1, true);
  if (w2.inliers >= cfg_.min_plate_points && std::fabs(w2.d - w1.d * (w2.nu * w1.nu + w2.nv * w1.nv)) > 1.0f) {
    (void)refit(w2, cfg_.band_mm, &rss, &kw);
    faces[nfaces++] = w2;
  }
  return nfaces;
}

// A joint's quality and reasons, and its geometry back from the up-is-+v frame to the profile's (u, v).
void JointExtractor::rate(Joint& j, float travel_mm) const noexcept {
  float q = 1.0f;
  if (j.flange_points < cfg_.min_plate_points || j.web_points < cfg_.min_plate_points) {
    j.reasons |= kReasonFewPoints;
    q *= 0.3f;
  }
  if (j.noise_mm > 0.15f) {
    j.reasons |= kReasonResidual;
    q *= 0.15f / j.noise_mm;
  }
  const float c = std::fabs(j.n_flange[0] * j.n_web[0] + j.n_flange[1] * j.n_web[1]);
  if (c > 0.1736f) {  // sin 10 degrees
    j.reasons |= kReasonAngle;
    q *= 0.5f;
  }
  if (j.reasons & kReasonOcclusion) q *= j.bead_cover;
  j.quality = q;
  j.travel_mm = travel_mm;
  auto back = [&](float* p) {
    const float a = p[0], b = p[1];
    p[0] = a * cv_ + b * cu_;
    p[1] = -a * cu_ + b * cv_;
  };
  back(j.root);
  back(j.toe_flange);
  back(j.toe_web);
  back(j.n_flange);
  back(j.n_web);
}

int JointExtractor::extract(const Point* pts, std::size_t n, Joint out[kMaxJoints]) noexcept {
  if (pts == nullptr || out == nullptr || cap_ == 0) return 0;
  if (n > cap_) {
    truncated_ += n - cap_;
    n = cap_;
  }
  float travel_mm = 0;
  if (!load(pts, n, &travel_mm)) return 0;
  Line f{};
  Line faces[2];
  const int nfaces = find_faces(&f, faces);
  int found = 0;
  for (int fi = 0; fi < nfaces; ++fi) {
    Joint j;
    if (!joint_of(f, faces[fi], j)) continue;
    if (found == 1) {
      // Two faces of one web have their air on opposite sides, facing away from each other: the
      // +1 face right of the -1 face. Otherwise the second is not a face (a bead's flank): the
      // first, the longer line, stays.
      const Joint& o = out[0];
      const bool apart = o.side != j.side && (j.side > 0 ? j.root[0] > o.root[0] : j.root[0] < o.root[0]);
      if (!apart) continue;
    }
    out[found++] = j;
  }
  for (int i = 0; i < found; ++i) rate(out[i], travel_mm);
  return found;
}

}  // namespace seamstream::seam
