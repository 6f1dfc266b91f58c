// The adaptive curvature threshold. See threshold.hpp.
#include "seamstream/classify/threshold.hpp"

#include <algorithm>
#include <cmath>

namespace seamstream::classify {

namespace {
constexpr float kMedianReference = 4.5f;  // the median rule's reference: this x the median
}

void CurvatureThreshold::add(float h) noexcept {
  sum_ += static_cast<double>(h);
  ++n_;
  int bin = 0;
  if (h > 0.0f) bin = std::clamp(static_cast<int>(std::floor((std::log2(h) - kLo) * 4.0f)), 0, kBins - 1);
  ++hist_[bin];
  if (n_ < 64 || (n_ & 15u) == 0) update();
}

void CurvatureThreshold::add(float h, std::uint32_t weight) noexcept {
  if (weight == 0) return;
  sum_ += static_cast<double>(h) * static_cast<double>(weight);
  const std::uint64_t before = n_;
  n_ += weight;
  int bin = 0;
  if (h > 0.0f) bin = std::clamp(static_cast<int>(std::floor((std::log2(h) - kLo) * 4.0f)), 0, kBins - 1);
  hist_[bin] += weight;
  // Weight 1: the first 64 cells, then every 16th (n_ & 15 == 0), as before weights.
  if (n_ < 64 || (n_ >> 4) != (before >> 4)) update();
}

void CurvatureThreshold::update() noexcept {
  mean_ = static_cast<float>(sum_ / static_cast<double>(n_));
  std::uint64_t acc = 0;
  const std::uint64_t half = (n_ + 1) / 2;
  for (int b = 0; b < kBins; ++b) {
    acc += hist_[b];
    if (acc >= half) {
      median_ = std::exp2(kLo + (static_cast<float>(b) + 0.5f) / 4.0f);
      break;
    }
  }
  threshold_ = factor_ * (rule_ == ThresholdRule::kMean ? mean_ : kMedianReference * median_);
}

}  // namespace seamstream::classify
