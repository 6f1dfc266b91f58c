// Calibration. See calibration.hpp.
#include "seamstream/calibrate/calibration.hpp"

#include <algorithm>
#include <cmath>

namespace seamstream::calibrate {

namespace {

constexpr float kNoiseCurvature = 2.3f;  // |H| of a noisy plane ~ kNoiseCurvature sigma / L^2

float median_of(float* v, std::uint32_t n) {
  if (n == 0) return 0.0f;
  std::nth_element(v, v + n / 2, v + n);
  return v[n / 2];
}

}  // namespace

void Calibrator::layout(ArenaLayout& a, std::uint32_t calib_points) noexcept {
  cap_ = calib_points;
  pts_ = a.take<Point>(calib_points);
  starts_ = a.take<std::uint32_t>(calib_points != 0 ? kMaxLines + 1 : 1);
  sensors_ = a.take<std::uint32_t>(calib_points != 0 ? kMaxLines : 1);
  const bool on = calib_points != 0;
  spacing_ = a.take<float>(on ? kSamples : 0);
  noise_ = a.take<float>(on ? kSamples : 0);
  steps_ = a.take<float>(on ? kStepSamples : 0);
  if (starts_ != nullptr) starts_[0] = 0;
}

std::size_t Calibrator::take(const Scanline& line, std::size_t n, std::uint64_t* nonfinite) noexcept {
  std::size_t i = 0;
  const std::uint32_t start = n_;
  for (; i < n && n_ < cap_; ++i) {
    const Point& p = line.points[i];
    if (!is_finite(p)) {
      ++*nonfinite;
      continue;
    }
    pts_[n_++] = p;
  }
  if (n_ > start || i < n) {
    sensors_[lines_] = line.header.sensor_id;
    starts_[++lines_] = n_;
    sample_line(pts_ + start, n_ - start, line.header.sensor_id);
  }
  return i;
}

bool Calibrator::ready(std::uint32_t want_lines) const noexcept {
  return n_ >= cap_ || lines_ >= kMaxLines || lines_ >= want_lines;
}

void Calibrator::sample_line(const Point* pts, std::uint32_t n, std::uint32_t sensor) noexcept {
  double tsum = 0;
  for (std::uint32_t i = 0; i < n; ++i) {
    tsum += static_cast<double>(coord(pts[i], ax_t_));
    if (i >= 2 && noise_n_ < kSamples) {
      // Second difference: how far the middle of three neighbours is from their chord's midpoint.
      const float ex = pts[i - 1].x_mm - 0.5f * (pts[i - 2].x_mm + pts[i].x_mm);
      const float ey = pts[i - 1].y_mm - 0.5f * (pts[i - 2].y_mm + pts[i].y_mm);
      const float ez = pts[i - 1].z_mm - 0.5f * (pts[i - 2].z_mm + pts[i].z_mm);
      noise_[noise_n_++] = std::sqrt(ex * ex + ey * ey + ez * ez);
    }
    if (i == 0 || spacing_n_ >= kSamples) continue;
    const float dx = pts[i].x_mm - pts[i - 1].x_mm, dy = pts[i].y_mm - pts[i - 1].y_mm,
                dz = pts[i].z_mm - pts[i - 1].z_mm;
    const float d = std::sqrt(dx * dx + dy * dy + dz * dz);
    if (d > 0.0f) spacing_[spacing_n_++] = d;
  }
  if (n == 0) return;
  const float t = static_cast<float>(tsum / n);
  const std::uint32_t s = sensor % kMaxSensors;
  if (has_last_[s] && steps_n_ < kStepSamples) {
    const float d = std::fabs(t - last_travel_[s]);
    if (d > 0.0f) steps_[steps_n_++] = d;
  }
  has_last_[s] = true;
  last_travel_[s] = t;
}

void Calibrator::mirror_travel() noexcept {
  for (std::uint32_t i = 0; i < n_; ++i) {
    float& v = ax_t_ == 0 ? pts_[i].x_mm : (ax_t_ == 1 ? pts_[i].y_mm : pts_[i].z_mm);
    v = -v;
  }
  for (float& t : last_travel_) t = -t;  // the steps are distances: unchanged
}

CalibResult cell_rule(float su, float sv, float sigma, const CalibRule& rule) noexcept {
  CalibResult r;
  r.line_spacing_mm = su;
  r.travel_step_mm = sv;
  r.noise_mm = sigma;
  float cell = 1.0f;
  if (su > 0.0f) {
    const float area = sv > 0.0f ? su * std::max(sv, su) : su * su;
    cell = std::sqrt(rule.points_per_cell * area);
  } else if (sv > 0.0f) {
    cell = sv * std::sqrt(rule.points_per_cell);
  }
  // Noise floor: a 30-point quadric over a cell of side L reads about 2.3 sigma / L^2 of mean
  // curvature from noise alone (measured on planes, see tests). Grow the cell until that is a
  // third of the smallest feature curvature to resolve.
  if (rule.feature_curvature > 0.0f && sigma > 0.0f) {
    const float noise_cell = std::sqrt(3.0f * kNoiseCurvature * sigma / rule.feature_curvature);
    r.noise_cell_mm = noise_cell;
    cell = std::max(cell, noise_cell);
  }
  r.cell_mm = cell;
  return r;
}

CalibResult Calibrator::derive(const CalibRule& rule) noexcept {
  const float su = median_of(spacing_, spacing_n_);
  const float sv = median_of(steps_, steps_n_);
  // Range noise: the median second difference along a line is 0.826 sigma for Gaussian noise
  // along the ray (half-normal of 1.5 sigma^2).
  const float sigma = median_of(noise_, noise_n_) / 0.826f;
  return cell_rule(su, sv, sigma, rule);
}

void Calibrator::clear() noexcept {
  n_ = 0;
  lines_ = 0;
}

}  // namespace seamstream::calibrate
