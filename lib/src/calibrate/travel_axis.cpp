// Travel-axis detection. See travel_axis.hpp.
#include "seamstream/calibrate/travel_axis.hpp"

#include <algorithm>
#include <cmath>

namespace seamstream::calibrate {

void TravelAxisDetector::add(const Point* pts, std::size_t n) noexcept {
  if (n_ == kMaxLines) return;
  double s[3] = {0, 0, 0};
  std::size_t k = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const Point& p = pts[i];
    if (!is_finite(p)) continue;
    s[0] += static_cast<double>(p.x_mm);
    s[1] += static_cast<double>(p.y_mm);
    s[2] += static_cast<double>(p.z_mm);
    ++k;
  }
  if (k == 0) return;
  for (int a = 0; a < 3; ++a) c_[n_][a] = static_cast<float>(s[a] / static_cast<double>(k));
  ++n_;
}

TravelVerdict TravelAxisDetector::verdict() const noexcept {
  TravelVerdict v;
  if (n_ < 8) return v;
  v.decided = true;
  // For lags of one to four lines (sensors that interleave their lines repeat every few lines)
  // and each axis: the share of steps that go the majority way, and the mean step. The steadiest
  // pair wins; between equally steady ones, the larger step.
  float best_mono = -1.0f, best_step = 0.0f;
  for (std::uint32_t lag = 1; lag <= 4 && lag + 4 <= n_; ++lag) {
    for (std::uint8_t a = 0; a < 3; ++a) {
      std::uint32_t up = 0, down = 0, steps = 0;
      double sum = 0.0;
      for (std::uint32_t i = 0; i + lag < n_; ++i, ++steps) {
        const float d = c_[i + lag][a] - c_[i][a];
        up += d > 0.0f;
        down += d < 0.0f;
        sum += static_cast<double>(d);
      }
      const float mono = static_cast<float>(std::max(up, down)) / static_cast<float>(steps);
      const float step = static_cast<float>(sum / static_cast<double>(steps) / static_cast<double>(lag));
      if (mono > best_mono + 1e-6f || (std::fabs(mono - best_mono) <= 1e-6f && std::fabs(step) > std::fabs(best_step))) {
        best_mono = mono;
        best_step = step;
        v.axis = a;
      }
    }
  }
  v.step_mm = best_step;
  v.monotone = best_mono;
  v.advances = best_step != 0.0f && best_mono >= 0.8f;
  return v;
}

}  // namespace seamstream::calibrate
