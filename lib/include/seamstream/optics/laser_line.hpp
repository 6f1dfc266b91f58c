// Laser-line extraction: for every image column, the sub-pixel row of the laser stripe crossing it
// (the first stage of a camera + line-laser profiler; triangulation turns rows into millimetres).
// Pure code over a caller's image, no allocation: the per-column state lives in caller memory.
//
// The stripe runs across the image (one crossing per column). Two row-major passes find, per
// column, the brightest pixel and the brightest one well away from it (a second stripe: a
// reflection off the web, the classic trouble on fillet joints); then a few rows around the peak
// give the sub-pixel centre by one of three estimators:
//   kCentreOfGravity  the intensity-weighted mean over the run of pixels above a tenth of the peak
//                     (the window adapts to the stripe's width), weights above that threshold;
//   kBlaisRioux4      the zero crossing of the 4th-order filtered derivative
//                     g(i) = I(i-2) + I(i-1) - I(i+1) - I(i+2) (Blais and Rioux, 1986);
//   kGauss3           the vertex of the parabola through the logarithms of the peak and its two
//                     neighbours (exact for a sampled Gaussian).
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
  std::uint16_t min_peak = 40;     ///< weaker columns are invalid (no stripe)
  std::uint16_t saturation = 255;  ///< pixel value of a clipped pixel (4095 for 12-bit, ...)
  std::uint16_t max_width = 40;    ///< rows at or above half the peak; wider is not a stripe
  std::uint16_t guard = 0;         ///< rows around the peak a second stripe must lie beyond (0: max_width / 2)
  float cog_threshold = 0.1f;      ///< kCentreOfGravity: weights above this share of the peak
  float second_ratio = 0.7f;       ///< a second peak of at least this share of the first is a double stripe
  DoublePeak double_peak = DoublePeak::kStronger;
};

/// The defaults for samples up to `max_value` (255 for 8-bit, 4095 for 12-bit, ...): saturation at
/// full scale, min_peak at 40/255 of it.
LineConfig line_config_for(std::uint32_t max_value) noexcept;

enum LineFlags : std::uint8_t {
  kLineSaturated = 1u << 0,   ///< the peak was clipped; centred on its plateau
  kLineDoublePeak = 1u << 1,  ///< a second stripe of comparable strength in the column
  kLineTooWide = 1u << 2,     ///< the run above half the peak exceeds max_width (invalid)
  kLineTooWeak = 1u << 3,     ///< the peak is below min_peak (invalid)
};

/// One column's result: row in pixels (0 = the centre of the first row), peak value, rows at or
/// above half the peak, valid, flags (LineFlags).
struct LinePoint {
  float row = 0.0f;
  std::uint16_t peak = 0;
  std::uint16_t width = 0;
  std::uint8_t valid = 0;
  std::uint8_t flags = 0;
};

struct LineStats {
  std::uint64_t columns = 0, valid = 0, saturated = 0, double_peak = 0, too_wide = 0, too_weak = 0;
};

class LineExtractor {
 public:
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
  LinePoint column(const Image& img, const LineConfig& cfg, std::uint32_t c) const noexcept;
  std::uint32_t cap_ = 0;
  std::uint16_t* peak_ = nullptr;    // brightest value per column
  std::uint16_t* at_ = nullptr;      // its (first) row
  std::uint16_t* second_ = nullptr;  // brightest beyond the guard rows
  LineStats st_{};
  const char* kernel_ = "scalar";
};

}  // namespace seamstream::optics
