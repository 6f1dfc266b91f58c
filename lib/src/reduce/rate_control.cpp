// The keep-rate controller. See rate_control.hpp.
#include "seamstream/reduce/rate_control.hpp"

#include <algorithm>

namespace seamstream::reduce {

namespace {
constexpr float kHorizon = 8192.0f;     // points over which a rate error is paid back
constexpr float kSteepShare = 0.95f;    // most of a target budget steep cells may take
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

Rates RateController::octree_rates(float steep_keep, float flat_floor) const noexcept {
  const float phi = steep_share();
  const float corr = corrected() - target_;
  Rates r;
  r.steep = std::min(steep_keep, kSteepShare * target_ / std::max(phi, 1e-3f));
  r.flat = (target_ - r.steep * phi) / std::max(1.0f - phi, 1e-3f) + corr;
  r.flat = std::max(r.flat, flat_floor);
  return r;
}

}  // namespace seamstream::reduce
