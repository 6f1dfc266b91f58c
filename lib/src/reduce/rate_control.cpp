// The keep-rate controller. See rate_control.hpp.
#include "seamstream/reduce/rate_control.hpp"

#include <algorithm>

namespace seamstream::reduce {

namespace {
constexpr float kHorizon = 8192.0f;     // points over which a rate error is paid back
// Flat cells are guaranteed this fraction of the target rate, so the plate never starves; steep
// cells take the rest of the budget, up to their own keep rate. 0.4 is the largest share that
// keeps the weld-zone ratio over the simulator's range (tests/lib/table2_test.cpp); 0.5 costs
// about 10% of weld retention for 10% less surface error.
constexpr float kFlatShare = 0.4f;
}  // namespace

void RateController::set_target(float target) noexcept {
  target_ = target;
  kept_ = static_cast<std::uint64_t>(static_cast<double>(points_) * static_cast<double>(target));
}

float RateController::corrected() const noexcept {
  return target_ + (target_ * static_cast<float>(points_) - static_cast<float>(kept_)) / kHorizon;
}

float RateController::steep_share() const noexcept {
  return points_ > 1000 ? static_cast<float>(steep_points_) / static_cast<float>(points_) : 0.1f;
}

Rates RateController::octree_rates(float steep_keep) const noexcept {
  const float phi = steep_share();
  const float corr = corrected() - target_;
  const float flat_min = kFlatShare * target_;
  Rates r;
  r.steep = phi > 1e-3f ? std::min(steep_keep, (target_ - flat_min * (1.0f - phi)) / phi) : steep_keep;
  r.steep = std::max(r.steep, flat_min);
  r.flat = std::max((target_ - r.steep * phi) / std::max(1.0f - phi, 1e-3f), flat_min);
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
  return r;
}

}  // namespace seamstream::reduce
