// The keep-rate controller. See rate_control.hpp.
#include "seamstream/reduce/rate_control.hpp"

#include <algorithm>

namespace seamstream::reduce {

namespace {
constexpr float kHorizon = RateController::kHorizonPoints;
// Flat cells are guaranteed flat_share_ of the target rate (Config::flat_share, 0.4 by default), so
// the plate never starves; steep cells take the rest of the budget, up to their own keep rate. 0.4
// is the largest share that keeps the weld-zone ratio over the simulator's range
// (tests/lib/table2_test.cpp); 0.5 costs about 10% of weld retention for 10% less surface error.
}  // namespace

void RateController::set_target(float target) noexcept {
  target_ = target;
  kept_ = static_cast<std::uint64_t>(static_cast<double>(points_) * static_cast<double>(target));
}

void RateController::flat_finished(std::uint32_t received, std::uint32_t kept, float flat) noexcept {
  const float asked = flat * static_cast<float>(received) * kMixOne;
  const std::int64_t cap = static_cast<std::int64_t>(round_count(flat * kHorizon * kMixOne));
  flat_over_ += static_cast<std::int64_t>(kept) * static_cast<std::int64_t>(kMixOne) - static_cast<std::int64_t>(round_count(asked));
  flat_over_ = std::clamp<std::int64_t>(flat_over_, 0, cap);
}

float RateController::corrected() const noexcept {
  return target_ + (target_ * static_cast<float>(points_) - static_cast<float>(kept_)) / kHorizon;
}

float RateController::steep_share() const noexcept {
  return points_ > 1000 ? static_cast<float>(steep_points_ + dilated_points_) / static_cast<float>(points_) : 0.1f;
}

// Only when one rate for every steep cell would be under kByCurvatureUnder x the flat rate: the
// steep cells are then hardly kept more densely than the plate, a sign that far more of the scan
// reads steep than its features (a noiseless warped plate at the threshold: 49% of its points).
// The steep budget over the flat rate, (r.steep - flat) x weight, shared by curvature: each
// own-steep cell keeps flat + over x X, at most steep_keep (the cells of most curvature first at
// it), the dilated share's at steep weight as over = 1. X from the bins: the highest k bins at the
// cap, the rest linear in X.
float RateController::per_curvature(const Rates& r, float steep_keep, float weight) const noexcept {
  if (points_ <= 1000 || r.steep >= steep_keep || r.steep >= kByCurvatureUnder * r.flat) return 1e30f;
  const float inv = 1.0f / static_cast<float>(points_);
  const float c = steep_keep - r.flat;
  const float budget = (r.steep - r.flat) * weight;
  float w[kOverBins], e[kOverBins];
  for (unsigned b = 0; b < kOverBins; ++b) {
    w[b] = static_cast<float>(bin_points_[b]) * inv;
    e[b] = static_cast<float>(bin_over_[b]) / kMixOne * inv;
  }
  const float phi_m = static_cast<float>(dilated_mix_) / kMixOne * inv;  // at over = 1: bin 1
  w[1] += phi_m;
  e[1] += phi_m;
  float w_cap = 0.0f, e_lin = 0.0f;
  for (unsigned b = 0; b < kOverBins; ++b) e_lin += e[b];
  for (unsigned k = kOverBins; k-- > 0;) {  // bins above k at the cap, k and below linear in X
    if (w[k] <= 0.0f) continue;
    const float mean = e[k] / w[k];  // bin k's mean over
    const float x = (budget - c * w_cap) / e_lin;
    if (mean * x <= c) return std::max(x, 0.0f);
    // Bin k at the cap too, unless that leaves too little for it to be: then it is at the cap's edge.
    const float rest = e_lin - e[k];
    const float x2 = rest > 0.0f ? (budget - c * (w_cap + w[k])) / rest : -1.0f;
    if (x2 * mean < c) return c / mean;
    w_cap += w[k];
    e_lin = rest;
  }
  return 1e30f;
}

Rates RateController::octree_rates(float steep_keep) const noexcept {
  const float phi = steep_share();
  // Of the steep share, the part steep only by dilation (phi_d) keeps flat + mix (steep - flat):
  // phi_m of the points at the steep rate, phi_d - phi_m at the flat one.
  const bool known = points_ > 1000;
  const float inv_points = known ? 1.0f / static_cast<float>(points_) : 0.0f;
  const float phi_d = static_cast<float>(dilated_points_) * inv_points;
  const float phi_m = static_cast<float>(dilated_mix_) / kMixOne * inv_points;
  const float phi_o = phi - phi_d;
  const float corr = corrected() - target_;
  const float flat_min = flat_share_ * target_;
  Rates r;
  r.flat = flat_min;
  const float room = target_ - flat_min * (1.0f - phi) - flat_min * (phi_d - phi_m);  // for the steep rate
  const float weight = phi_o + phi_m;
  r.steep = weight > 1e-3f ? std::min(steep_keep, room / weight) : steep_keep;
  r.steep = std::max(r.steep, flat_min);
  // What the steep cells cannot take at their cap goes to the flat cells.
  const float steep_spent = r.steep * weight + flat_min * (phi_d - phi_m);
  r.flat = std::max((target_ - steep_spent) / std::max(1.0f - phi + (phi_d - phi_m), 1e-3f), flat_min);
  // A positive correction (kept too few) goes to the steep cells up to their cap, the rest to the
  // flat cells; a negative one to the flat cells while they stay above their share, the rest to
  // the steep cells. Steep amounts are scaled by (1 - phi) / phi so the loop gain stays the same.
  // So an overshoot (the one-point floor of many sparse cells) never starves the plate, and an
  // undershoot (full cells) is made up wherever there is room.
  const float gain = (1.0f - phi) / std::max(phi, 0.05f);
  if (corr >= 0.0f) {
    const float to_steep = std::min(corr * gain, std::max(steep_keep - r.steep, 0.0f));
    r.steep += to_steep;
    r.flat += corr - to_steep / gain;
  } else {
    const float to_flat = std::max(corr, flat_min - r.flat);
    r.flat += to_flat;
    r.steep = std::max(r.steep + (corr - to_flat) * gain, 0.5f * flat_min);
  }
  r.flat = std::clamp(r.flat, 0.0f, 1.0f);
  r.steep = std::clamp(r.steep, 0.0f, 1.0f);
  r.per_curvature = per_curvature(r, steep_keep, weight);
  r.flat_count = std::max(r.flat - static_cast<float>(flat_over_) / kMixOne / kHorizon, 0.0f);
  return r;
}

}  // namespace seamstream::reduce
