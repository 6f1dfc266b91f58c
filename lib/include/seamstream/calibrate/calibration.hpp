// Calibration: the cell side d0 from the first scanlines (line spacing x travel step x the points a
// cell should hold, raised by the measured range noise). The held scanlines are replayed into the
// window once d0 is known, so no point is lost to calibration.
#pragma once

#include <cstddef>
#include <cstdint>

#include "seamstream/core/arena.hpp"
#include "seamstream/core/types.hpp"

namespace seamstream::calibrate {

/// What calibration measured and chose.
struct CalibResult {
  float cell_mm = 0.0f;
  float line_spacing_mm = 0.0f;   ///< median distance between neighbours along a scanline
  float travel_step_mm = 0.0f;    ///< median travel advance between scanlines of one sensor
  float noise_mm = 0.0f;          ///< range noise from second differences along lines
  float noise_cell_mm = 0.0f;     ///< cell side the noise floor asks for
};

/// The inputs of the cell-size rule.
struct CalibRule {
  float points_per_cell;    ///< points a cell should hold
  float feature_curvature;  ///< smallest |H| to resolve above noise (0: spacing alone)
};

/// The cell-size rule on measured figures: su the spacing along a line, sv the step between lines
/// (0: unknown, taken as su), sigma the range noise (0: none). Calibrator::derive applies it to
/// what it measured; a host that knows its cloud's grid (an organized frame's rows and columns)
/// applies it to that. No allocation.
CalibResult cell_rule(float su, float sv, float sigma, const CalibRule& rule) noexcept;

class Calibrator {
 public:
  static constexpr std::uint32_t kMaxLines = 1024;

  void layout(ArenaLayout& a, std::uint32_t calib_points) noexcept;
  void set_travel_axis(unsigned axis) noexcept { ax_t_ = axis; }

  /// Holds the finite points of line[0, n) while there is room; NaN/inf are counted in *nonfinite.
  /// Returns how many of the n points were consumed (held or counted); the rest must go through
  /// the window once ready() says so. O(n).
  std::size_t take(const Scanline& line, std::size_t n, std::uint64_t* nonfinite) noexcept;
  /// True once enough scanlines are held (`want_lines`) or the buffer is full.
  bool ready(std::uint32_t want_lines) const noexcept;
  std::uint32_t held_lines() const noexcept { return lines_; }
  std::uint32_t held_points() const noexcept { return n_; }

  /// Applies the rule to what was measured. O(samples) (nth_element), once.
  CalibResult derive(const CalibRule& rule) noexcept;

  /// Held scanline l: its points (valid until clear()).
  const Point* line_points(std::uint32_t l) const noexcept { return pts_ + starts_[l]; }
  std::uint32_t line_count(std::uint32_t l) const noexcept { return starts_[l + 1] - starts_[l]; }
  std::uint32_t line_sensor(std::uint32_t l) const noexcept { return sensors_[l]; }
  void clear() noexcept;
  /// Negates the travel coordinate of what is held and measured (a scan found to run backwards
  /// runs mirrored). O(held points).
  void mirror_travel() noexcept;

 private:
  void sample_line(const Point* pts, std::uint32_t n, std::uint32_t sensor) noexcept;

  static constexpr std::uint32_t kSamples = 4096;
  static constexpr std::uint32_t kStepSamples = 256;
  static constexpr std::uint32_t kMaxSensors = 8;

  Point* pts_ = nullptr;
  std::uint32_t cap_ = 0, n_ = 0;
  std::uint32_t* starts_ = nullptr;  // lines_ + 1 entries
  std::uint32_t* sensors_ = nullptr; // the sensor of each held line
  std::uint32_t lines_ = 0;
  unsigned ax_t_ = 0;
  float* spacing_ = nullptr;   // kSamples each, in the arena
  float* noise_ = nullptr;
  float* steps_ = nullptr;
  std::uint32_t spacing_n_ = 0, noise_n_ = 0, steps_n_ = 0;
  float last_travel_[kMaxSensors] = {};
  bool has_last_[kMaxSensors] = {};
};

}  // namespace seamstream::calibrate
