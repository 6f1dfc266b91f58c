// Laser-line extraction: for every image column, the sub-pixel row of the laser stripe crossing it
// (the first stage of a camera + line-laser profiler; triangulation turns rows into millimetres).
// Pure code over a caller's image, no allocation: the per-column state lives in caller memory.
//
// The stripe runs across the image (one crossing per column). Two row-major passes find, per
// column, the brightest pixel and the brightest one well away from it (a second stripe: a
// reflection off the web, the classic trouble on fillet joints). Each column's background (ambient
// light, the sensor's black level) is the median of 16 rows sampled evenly down the column, its
// noise sigma the robust spread of the darker half ((median - lower quartile) / 0.6745; the median
// of five neighbouring columns' figures, at least 0.5 DN): every level below is taken over that background, so a bright cell or a black level
// does not move the rows. A column whose peak is less than min_peak DN or k_sigma sigmas over its
// background has no stripe (invalid, kLineTooWeak / kLineLowContrast). Then a few rows around the
// peak give the sub-pixel centre by one of three estimators:
//   kCentreOfGravity  the mean weighted by (intensity - threshold) over the run of pixels above the
//                     threshold around the peak, the threshold cog_threshold of the peak's height
//                     over the background (at least 2 sigmas over it); the run stops where the
//                     intensity rises again (a neighbouring stripe), within guard rows, and at
//                     most two rows longer on one side (a reflection 3 sigmas off and 0.4 as bright
//                     still pulls it by up to 1.1 px: br4 and gauss stay within 0.3 px there);
//   kBlaisRioux4      the zero crossing of the 4th-order filtered derivative
//                     g(i) = I(i-2) + I(i-1) - I(i+1) - I(i+2) (Blais and Rioux, 1986);
//   kGauss3           the vertex of the parabola through the logarithms of the peak and its two
//                     neighbours over the background (exact for a sampled Gaussian).
// A flat top below saturation (three or more equal rows) is centred on its middle by kBlaisRioux4
// and kGauss3 when their fit does not land on it.
// A clipped peak (a run of saturated pixels) is centred by the centre of gravity whatever the method:
// the derivative and Gaussian estimators are meaningless on a flat top, and the first saturated row
// (where a plain peak search stops) is not the centre.
#pragma once

#include <cstddef>
#include <cstdint>

#include "seamstream/core/arena.hpp"

namespace seamstream::optics {

/// A grey image in caller memory: `bytes_per_pixel` 1 (8-bit) or 2 (little-endian 16-bit, any
/// 10-, 12- or 16-bit depth), `pixel_step` elements from one pixel to the next (1; 2 takes the
/// luma of YUYV), rows `row_bytes` apart.
struct Image {
  const std::uint8_t* data = nullptr;
  std::uint32_t width = 0, height = 0;
  std::size_t row_bytes = 0;
  std::uint8_t bytes_per_pixel = 1;
  std::uint8_t pixel_step = 1;
};

enum class LineMethod : std::uint8_t { kCentreOfGravity = 0, kBlaisRioux4, kGauss3 };
const char* method_name(LineMethod m) noexcept;
bool parse_method(const char* s, LineMethod* out) noexcept;

enum class DoublePeak : std::uint8_t {
  kStronger = 0,  ///< take the stronger stripe, flag the column
  kReject,        ///< mark the column invalid
};

/// Which code scans the rows: the scalar reference, or the hand-vectorised kernels (unit pixel step,
/// 8- or 16-bit; other steps run the reference). kAuto: the vector kernels where the target has
/// a vector unit (SSE2, AVX2 when the CPU has it, NEON), else the reference. Same results, bit for bit.
enum class LineKernel : std::uint8_t { kAuto = 0, kScalar, kVector };

struct LineConfig {
  LineMethod method = LineMethod::kCentreOfGravity;
  LineKernel kernel = LineKernel::kAuto;
  std::uint16_t min_peak = 40;     ///< a peak less than this over the column's background: invalid (no stripe)
  std::uint16_t saturation = 255;  ///< pixel value of a clipped pixel (4095 for 12-bit, ...)
  std::uint16_t max_width = 40;    ///< rows at or above half the peak; wider is not a stripe
  std::uint16_t guard = 0;         ///< rows around the peak a second stripe must lie beyond (0: max_width / 2)
  float cog_threshold = 0.1f;      ///< kCentreOfGravity: weights above this share of the peak's height over the background
  float k_sigma = 6.0f;            ///< a peak less than this many noise sigmas over the background: invalid (0: no such gate)
  float second_ratio = 0.7f;       ///< a second peak of at least this share of the first (over the background) is a double stripe
  DoublePeak double_peak = DoublePeak::kStronger;
};

/// The defaults for samples up to `max_value` (255 for 8-bit, 4095 for 12-bit, ...): saturation at
/// full scale, min_peak at 40/255 of it (over the background).
LineConfig line_config_for(std::uint32_t max_value) noexcept;

/// What a user chose of the extraction (`run --source frames:DIR?method=..&min_peak=..`,
/// `laser-line --method ..`); the rest, and whatever is left unset, from line_config_for().
struct LineChoice {
  LineMethod method = LineMethod::kCentreOfGravity;
  std::uint32_t min_peak = 0;   ///< DN over the background; 0: 40/255 of full scale
  float k_sigma = -1.0f;        ///< < 0: the default (6)
  float cog_threshold = -1.0f;  ///< < 0: the default (0.1)
};
/// line_config_for(max_value) with the choice applied.
LineConfig line_config(const LineChoice& ch, std::uint32_t max_value) noexcept;

enum LineFlags : std::uint8_t {
  kLineSaturated = 1u << 0,   ///< the peak was clipped; centred on its plateau
  kLineDoublePeak = 1u << 1,  ///< a second stripe of comparable strength in the column
  kLineTooWide = 1u << 2,     ///< the run above half the peak exceeds max_width (invalid)
  kLineTooWeak = 1u << 3,     ///< the peak is less than min_peak over the background (invalid)
  kLineLowContrast = 1u << 4, ///< the peak is less than k_sigma noise sigmas over the background (invalid)
};

/// One column's result: row in pixels (0 = the centre of the first row), peak value, the column's
/// background (median), rows at or above half the peak's height over it, valid, flags (LineFlags).
struct LinePoint {
  float row = 0.0f;
  std::uint16_t peak = 0;
  std::uint16_t background = 0;
  std::uint16_t width = 0;
  std::uint8_t valid = 0;
  std::uint8_t flags = 0;
};

struct LineStats {
  std::uint64_t columns = 0, valid = 0, saturated = 0, double_peak = 0, too_wide = 0, too_weak = 0, low_contrast = 0;
};

class LineExtractor {
 public:
  /// Rows sampled down each column for its background.
  static constexpr std::uint32_t kBackgroundRows = 16;
  /// Bytes of caller memory for images up to `max_width` columns.
  [[nodiscard]] static std::size_t required_bytes(std::uint32_t max_width) noexcept;
  /// Places an extractor in `arena` (kArenaAlignment-aligned, required_bytes() long); null on bad input.
  [[nodiscard]] static LineExtractor* create(std::uint32_t max_width, void* arena, std::size_t bytes) noexcept;

  /// Extracts one frame into out[0, img.width). False (nothing written) when the image is wider than
  /// the extractor, empty, taller than 65,536 rows, or of an unsupported pixel format. O(width x
  /// height), no allocation.
  bool extract(const Image& img, const LineConfig& cfg, LinePoint* out) noexcept;
  const LineStats& stats() const noexcept { return st_; }
  /// The row-scan code the last extract() ran: "scalar", "sse2", "avx2", "neon".
  const char* kernel() const noexcept { return kernel_; }

 private:
  LineExtractor() = default;
  template <typename Px>
  void passes(const Image& img, const LineConfig& cfg) noexcept;
  template <typename Px>
  void background(const Image& img) noexcept;
  template <typename Px>
  LinePoint column(const Image& img, const LineConfig& cfg, std::uint32_t c) const noexcept;
  std::uint32_t cap_ = 0;
  std::uint16_t* peak_ = nullptr;    // brightest value per column
  std::uint16_t* at_ = nullptr;      // its (first) row
  std::uint16_t* second_ = nullptr;  // brightest beyond the guard rows
  std::uint16_t* samples_ = nullptr; // kBackgroundRows x cap_: sampled rows, sorted per column (the background)
  float* spread_ = nullptr;          // each column's own noise sigma estimate
  float* sigma_ = nullptr;           // the median of five neighbouring columns' spreads, at least 0.5 DN
  LineStats st_{};
  const char* kernel_ = "scalar";
};

}  // namespace seamstream::optics
