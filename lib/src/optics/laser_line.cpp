// Laser-line extraction. See laser_line.hpp.
#include "seamstream/optics/laser_line.hpp"

#include <cmath>
#include <cstring>
#include <new>
#include <type_traits>

#include "seamstream/core/lanes.hpp"

namespace seamstream::optics {

namespace {
struct Px8 {
  static std::uint16_t at(const std::uint8_t* row, std::uint32_t c, std::uint32_t step) noexcept {
    return row[std::size_t{c} * step];
  }
};
struct Px16 {
  static std::uint16_t at(const std::uint8_t* row, std::uint32_t c, std::uint32_t step) noexcept {
    const std::size_t at_byte = std::size_t{2} * c * step;
    return static_cast<std::uint16_t>(row[at_byte] | (row[at_byte + 1] << 8));
  }
};
std::uint32_t guard_rows(const LineConfig& cfg) noexcept {
  return cfg.guard ? cfg.guard : (cfg.max_width / 2u > 4u ? cfg.max_width / 2u : 4u);
}
}  // namespace

const char* method_name(LineMethod m) noexcept {
  switch (m) {
    case LineMethod::kCentreOfGravity: return "cog";
    case LineMethod::kBlaisRioux4: return "br4";
    case LineMethod::kGauss3: return "gauss";
  }
  return "?";
}

bool parse_method(const char* s, LineMethod* out) noexcept {
  if (s == nullptr || out == nullptr) return false;
  if (std::strcmp(s, "cog") == 0) *out = LineMethod::kCentreOfGravity;
  else if (std::strcmp(s, "br4") == 0) *out = LineMethod::kBlaisRioux4;
  else if (std::strcmp(s, "gauss") == 0) *out = LineMethod::kGauss3;
  else return false;
  return true;
}

LineConfig line_config_for(std::uint32_t max_value) noexcept {
  LineConfig c;
  const std::uint32_t full = max_value < 65535u ? max_value : 65535u;
  c.saturation = static_cast<std::uint16_t>(full);
  c.min_peak = static_cast<std::uint16_t>(full * 40u / 255u > 1u ? full * 40u / 255u : 1u);
  return c;
}

LineConfig line_config(const LineChoice& ch, std::uint32_t max_value) noexcept {
  LineConfig lc = line_config_for(max_value);
  lc.method = ch.method;
  if (ch.min_peak != 0) lc.min_peak = static_cast<std::uint16_t>(ch.min_peak < 65535u ? ch.min_peak : 65535u);
  if (ch.k_sigma >= 0.0f) lc.k_sigma = ch.k_sigma;
  if (ch.cog_threshold >= 0.0f) lc.cog_threshold = ch.cog_threshold;
  return lc;
}

std::size_t LineExtractor::required_bytes(std::uint32_t max_width) noexcept {
  if (max_width == 0 || max_width > 65536) return 0;
  ArenaLayout a;
  (void)a.take<LineExtractor>(1);
  (void)a.take<std::uint16_t>(max_width);
  (void)a.take<std::uint16_t>(max_width);
  (void)a.take<std::uint16_t>(max_width);
  (void)a.take<std::uint16_t>(std::size_t{max_width} * kBackgroundRows);
  (void)a.take<float>(max_width);
  (void)a.take<float>(max_width);
  return a.bytes();
}

LineExtractor* LineExtractor::create(std::uint32_t max_width, void* arena, std::size_t bytes) noexcept {
  const std::size_t need = required_bytes(max_width);
  if (need == 0 || arena == nullptr || !arena_aligned(arena) || bytes < need) return nullptr;
  ArenaLayout a(arena);
  auto* e = new (a.take<LineExtractor>(1)) LineExtractor();
  e->cap_ = max_width;
  e->peak_ = a.take<std::uint16_t>(max_width);
  e->at_ = a.take<std::uint16_t>(max_width);
  e->second_ = a.take<std::uint16_t>(max_width);
  e->samples_ = a.take<std::uint16_t>(std::size_t{max_width} * kBackgroundRows);
  e->spread_ = a.take<float>(max_width);
  e->sigma_ = a.take<float>(max_width);
  return e;
}

// Pass 1: the brightest pixel per column (its first row). Pass 2: the brightest beyond the guard
// rows around it. Both walk the image row by row, so memory is read in order, and the inner loops
// are branch-free over contiguous columns (the compiler vectorises them for a unit pixel step).
template <typename Px, unsigned Step>  // Step 0: the image's pixel step, read at run time
static void scan_rows(const Image& img, std::uint32_t guard, std::uint16_t* peak, std::uint16_t* at,
                      std::uint16_t* second) noexcept {
  const std::uint32_t w = img.width, step = Step != 0 ? Step : img.pixel_step;
  for (std::uint32_t c = 0; c < w; ++c) {
    peak[c] = 0;
    at[c] = 0;
    second[c] = 0;
  }
  for (std::uint32_t r = 0; r < img.height; ++r) {
    const std::uint8_t* row = img.data + r * img.row_bytes;
    const auto rr = static_cast<std::uint16_t>(r);
    for (std::uint32_t c = 0; c < w; ++c) {
      const std::uint16_t v = Px::at(row, c, step);
      const bool more = v > peak[c];
      peak[c] = more ? v : peak[c];
      at[c] = more ? rr : at[c];
    }
  }
  for (std::uint32_t r = 0; r < img.height; ++r) {
    const std::uint8_t* row = img.data + r * img.row_bytes;
    const auto rr = static_cast<std::uint16_t>(r);
    for (std::uint32_t c = 0; c < w; ++c) {
      const std::uint16_t d = static_cast<std::uint16_t>(rr > at[c] ? rr - at[c] : at[c] - rr);
      const std::uint16_t v = Px::at(row, c, step);
      second[c] = (d > guard && v > second[c]) ? v : second[c];
    }
  }
}

// The hand-vectorised row scans: the same two passes over N columns at a time, in compiler vector
// types (GCC and Clang: SSE2 for N = 8 on x86-64, AVX2 for N = 16 in a function built for it and
// chosen at run time, NEON on aarch64), the columns past the last whole block by the reference
// loop. Comparisons and selects lane by lane are the reference's, so the results are identical.
#if (defined(__x86_64__) || defined(__aarch64__) || defined(__ARM_NEON)) && !defined(SEAMSTREAM_NO_VECTOR_KERNELS)
#define SEAMSTREAM_LINE_VECTOR 1
namespace {

template <unsigned N>
struct Lanes {
  typedef std::uint16_t U16 __attribute__((vector_size(2 * N)));  // NOLINT(modernize-use-using)
  typedef std::uint8_t U8 __attribute__((vector_size(N)));        // NOLINT(modernize-use-using)
};

// Through a reference, not a return value: a 32-byte vector may not cross a call boundary of a
// function built without AVX (-Wpsabi), inlined or not.
template <unsigned N, bool Wide>
[[gnu::always_inline]] inline void load_px(typename Lanes<N>::U16& v, const std::uint8_t* row, std::uint32_t c) noexcept {
  if constexpr (Wide) {
    std::memcpy(&v, row + 2 * std::size_t{c}, sizeof v);  // little-endian 16-bit samples
  } else {
    typename Lanes<N>::U8 b;
    std::memcpy(&b, row + c, sizeof b);
    v = __builtin_convertvector(b, typename Lanes<N>::U16);
  }
}

template <unsigned N, bool Wide>
[[gnu::always_inline]] inline std::uint32_t scan_vector(const Image& img, std::uint32_t guard, std::uint16_t* peak,
                                                         std::uint16_t* at, std::uint16_t* second) noexcept {
  using V = typename Lanes<N>::U16;
  const std::uint32_t blocks = img.width / N;
  for (std::uint32_t k = 0; k < blocks; ++k) {
    V pk = {}, ar = {};
    for (std::uint32_t r = 0; r < img.height; ++r) {
      V v;
      load_px<N, Wide>(v, img.data + std::size_t{r} * img.row_bytes, k * N);
      const V rr = V{} + static_cast<std::uint16_t>(r);
      const auto more = v > pk;
      pk = more ? v : pk;
      ar = more ? rr : ar;
    }
    V sc = {};
    const V g = V{} + static_cast<std::uint16_t>(guard);
    for (std::uint32_t r = 0; r < img.height; ++r) {
      V v;
      load_px<N, Wide>(v, img.data + std::size_t{r} * img.row_bytes, k * N);
      const V rr = V{} + static_cast<std::uint16_t>(r);
      const V d = rr > ar ? rr - ar : ar - rr;
      sc = (d > g && v > sc) ? v : sc;
    }
    const std::size_t at0 = std::size_t{k} * N;
    std::memcpy(peak + at0, &pk, sizeof pk);
    std::memcpy(at + at0, &ar, sizeof ar);
    std::memcpy(second + at0, &sc, sizeof sc);
  }
  return blocks * N;
}

#if defined(__x86_64__)
__attribute__((target("avx2"))) std::uint32_t scan_avx2_8(const Image& img, std::uint32_t guard, std::uint16_t* p, std::uint16_t* a,
                                                          std::uint16_t* s) noexcept {
  return scan_vector<16, false>(img, guard, p, a, s);
}
__attribute__((target("avx2"))) std::uint32_t scan_avx2_16(const Image& img, std::uint32_t guard, std::uint16_t* p,
                                                           std::uint16_t* a, std::uint16_t* s) noexcept {
  return scan_vector<16, true>(img, guard, p, a, s);
}
#endif

}  // namespace
#endif

// The columns [from, width) by the reference loops (all of them for the scalar kernel).
template <typename Px, unsigned Step>
static void scan_rows_from(const Image& img, std::uint32_t from, std::uint32_t guard, std::uint16_t* peak, std::uint16_t* at,
                           std::uint16_t* second) noexcept {
  if (from >= img.width) return;
  Image rest = img;
  rest.width = img.width - from;
  rest.data = img.data + std::size_t{from} * img.bytes_per_pixel * (Step != 0 ? Step : img.pixel_step);
  scan_rows<Px, Step>(rest, guard, peak + from, at + from, second + from);
}

template <typename Px>
void LineExtractor::passes(const Image& img, const LineConfig& cfg) noexcept {
  const std::uint32_t guard = guard_rows(cfg);
  kernel_ = "scalar";
  if (img.pixel_step == 1) {
    std::uint32_t done = 0;
#if defined(SEAMSTREAM_LINE_VECTOR)
    constexpr bool kWide = sizeof(Px) != 0 && std::is_same_v<Px, Px16>;
    if (cfg.kernel != LineKernel::kScalar) {
#if defined(__x86_64__)
      if (cpu_has_avx2()) {
        done = kWide ? scan_avx2_16(img, guard, peak_, at_, second_) : scan_avx2_8(img, guard, peak_, at_, second_);
        kernel_ = "avx2";
      } else {
        done = scan_vector<8, kWide>(img, guard, peak_, at_, second_);
        kernel_ = "sse2";
      }
#else
      done = scan_vector<8, kWide>(img, guard, peak_, at_, second_);
      kernel_ = "neon";
#endif
    }
#endif
    scan_rows_from<Px, 1>(img, done, guard, peak_, at_, second_);
  } else if (img.pixel_step == 2) {
    scan_rows<Px, 2>(img, guard, peak_, at_, second_);
  } else {
    scan_rows<Px, 0>(img, guard, peak_, at_, second_);
  }
}

// The background: kBackgroundRows rows sampled evenly down the image (row-major copies), then
// sorted per column by Batcher's odd-even merge network, one compare-exchange of two whole sample
// rows at a time (branch-free over contiguous columns, so the compiler vectorises it).
namespace {
inline void compare_exchange(std::uint16_t* __restrict a, std::uint16_t* __restrict b, std::uint32_t n) noexcept {
  for (std::uint32_t c = 0; c < n; ++c) {
    const std::uint16_t x = a[c], y = b[c];
    a[c] = x < y ? x : y;
    b[c] = x < y ? y : x;
  }
}
}  // namespace

namespace {
// A column's background level and noise sigma from its sorted samples: the median, and the darker
// half's spread (a stripe or a reflection only ever adds light, so the lower quartile is clean).
inline float median_of(const std::uint16_t* s, std::size_t stride, std::uint32_t c) noexcept {
  constexpr std::size_t lo = LineExtractor::kBackgroundRows / 2 - 1, hi = lo + 1;  // the middle two rows
  return 0.5f * (static_cast<float>(s[lo * stride + c]) + static_cast<float>(s[hi * stride + c]));
}
inline float spread_of(const std::uint16_t* s, std::size_t stride, std::uint32_t c) noexcept {
  constexpr std::size_t lo = LineExtractor::kBackgroundRows / 4 - 1, hi = lo + 1;  // the lower quartile's two rows
  const float q1 = 0.5f * (static_cast<float>(s[lo * stride + c]) + static_cast<float>(s[hi * stride + c]));
  return (median_of(s, stride, c) - q1) / 0.6745f;
}
inline float median5(float a, float b, float c, float d, float e) noexcept {
  // The middle two of the first four, then the fifth clamped between them.
  const float f = a < b ? a : b, g = a < b ? b : a, h = c < d ? c : d, i = c < d ? d : c;  // f<=g, h<=i
  const float j = f > h ? f : h, k = g < i ? g : i;  // drop the smallest and the largest of the four
  const float lo = j < k ? j : k, hi = j < k ? k : j;
  return e < lo ? lo : (e > hi ? hi : e);
}
}  // namespace

template <typename Px>
void LineExtractor::background(const Image& img) noexcept {
  constexpr std::uint32_t n = kBackgroundRows;
  const std::uint32_t w = img.width, step = img.pixel_step;
  for (std::uint32_t i = 0; i < n; ++i) {
    const std::uint64_t at = std::uint64_t{2} * i + 1, rows = std::uint64_t{2} * n;  // the middle of stripe i of n
    const std::uint32_t r = static_cast<std::uint32_t>(at * img.height / rows);
    const std::uint8_t* row = img.data + std::size_t{r} * img.row_bytes;
    std::uint16_t* s = samples_ + std::size_t{i} * cap_;
    if (step == 1) {
      for (std::uint32_t c = 0; c < w; ++c) s[c] = Px::at(row, c, 1);
    } else {
      for (std::uint32_t c = 0; c < w; ++c) s[c] = Px::at(row, c, step);
    }
  }
  for (std::uint32_t p = 1; p < n; p <<= 1)
    for (std::uint32_t k = p; k >= 1; k >>= 1)
      for (std::uint32_t j = k % p; j + k < n; j += 2 * k)
        for (std::uint32_t i = 0; i < k && i + j + k < n; ++i)
          if ((i + j) / (2 * p) == (i + j + k) / (2 * p))
            compare_exchange(samples_ + std::size_t{i + j} * cap_, samples_ + std::size_t{i + j + k} * cap_, w);
  // Sixteen samples give a sigma within ~40%; the median of five neighbouring columns' spreads
  // (80 samples, the ambient changing little from column to column) within ~20%.
  for (std::uint32_t c = 0; c < w; ++c) spread_[c] = spread_of(samples_, cap_, c);
  for (std::uint32_t c = 0; c < w; ++c) {
    const std::uint32_t m = w < 5 ? 0 : (c < 2 ? 2 : (c + 2 >= w ? w - 3 : c));
    const float s5 = w < 5 ? spread_[c]
                           : median5(spread_[m - 2], spread_[m - 1], spread_[m], spread_[m + 1], spread_[m + 2]);
    sigma_[c] = s5 > 0.5f ? s5 : 0.5f;
  }
}


namespace {
template <typename Px>
float pixel(const Image& img, std::uint32_t c, std::int64_t r) noexcept {
  if (r < 0 || r >= static_cast<std::int64_t>(img.height)) return 0.0f;
  return static_cast<float>(Px::at(img.data + static_cast<std::size_t>(r) * img.row_bytes, c, img.pixel_step));
}

struct Run {
  std::int64_t r0, top, lo, hi;  // the peak's first and last row, the run at or above half its height
  std::uint32_t guard;
};

// The centre of gravity of (I - t) over the contiguous run of pixels above t around the peak: the
// window adapts to the stripe, and the threshold keeps the truncation bias small (a sampled
// Gaussian: 0.02 px at 10%, 0.08 px at half the peak). Beyond the half-height run the window also
// stops where the intensity rises again (the flank of a neighbouring stripe, or the noise floor)
// and guard rows from the peak.
template <typename Px>
float cog_row(const Image& img, std::uint32_t c, const Run& k, float t, float fallback) noexcept {
  const auto g = static_cast<std::int64_t>(k.guard);
  const std::int64_t first = k.r0 - g > 0 ? k.r0 - g : 0;
  const std::int64_t last = k.top + g < static_cast<std::int64_t>(img.height) - 1 ? k.top + g : static_cast<std::int64_t>(img.height) - 1;
  std::int64_t a = k.r0, b = k.top;
  float va = pixel<Px>(img, c, a), vb = pixel<Px>(img, c, b);
  while (a > first) {
    const float v = pixel<Px>(img, c, a - 1);
    if (v <= t || (a <= k.lo && v > va)) break;
    --a;
    va = v;
  }
  while (b < last) {
    const float v = pixel<Px>(img, c, b + 1);
    if (v <= t || (b >= k.hi && v > vb)) break;
    ++b;
    vb = v;
  }
  // At most two rows more on one side than on the other: a neighbouring stripe (a reflection a few
  // rows off) lifts one flank above the threshold for longer, and would pull the centre toward it
  // (one row would cut speckled flanks too: p99 +25% on the simulator's default look).
  const std::int64_t below = k.r0 - a, above = b - k.top;
  if (below > above + 2) a = k.r0 - (above + 2);
  if (above > below + 2) b = k.top + below + 2;
  double sw = 0, swr = 0;
  for (std::int64_t r = a; r <= b; ++r) {
    const double wgt = static_cast<double>(pixel<Px>(img, c, r) - t);
    if (wgt <= 0.0) continue;
    sw += wgt;
    swr += wgt * static_cast<double>(r);
  }
  return sw > 0 ? static_cast<float>(swr / sw) : fallback;
}

// Blais-Rioux: g(i) = I(i-2) + I(i-1) - I(i+1) - I(i+2) rises through zero at the centre (negative
// before it, where the brighter rows lie ahead); the crossing lies within a row of the top
// [r0, top]. None there (a flat top too wide for the filter): the top's middle.
template <typename Px>
float br4_row(const Image& img, std::uint32_t c, std::int64_t r0, std::int64_t top, float centre) noexcept {
  auto g = [&](std::int64_t i) {
    return pixel<Px>(img, c, i - 2) + pixel<Px>(img, c, i - 1) - pixel<Px>(img, c, i + 1) - pixel<Px>(img, c, i + 2);
  };
  if (top - r0 >= 3) return centre;
  for (std::int64_t i = r0 - 1; i <= top; ++i) {
    const float g0 = g(i), g1 = g(i + 1);
    if (g0 <= 0.0f && g1 > 0.0f) return static_cast<float>(i) + g0 / (g0 - g1);
  }
  return centre;
}
}  // namespace

template <typename Px>
LinePoint LineExtractor::column(const Image& img, const LineConfig& cfg, std::uint32_t c) const noexcept {
  LinePoint o;
  const std::uint32_t h = img.height, step = img.pixel_step;
  const auto hh = static_cast<std::int64_t>(h);
  auto I = [&](std::int64_t r) -> float {
    if (r < 0 || r >= hh) return 0.0f;
    return static_cast<float>(Px::at(img.data + static_cast<std::size_t>(r) * img.row_bytes, c, step));
  };
  const std::uint16_t p = peak_[c];
  const float b = median_of(samples_, cap_, c), sigma = sigma_[c], height = static_cast<float>(p) - b;
  o.peak = p;
  o.background = static_cast<std::uint16_t>(std::lround(b));  // b is a median of integers: .0 or .5
  if (p == 0 || height < static_cast<float>(cfg.min_peak)) {
    o.flags |= kLineTooWeak;
    return o;
  }
  if (height < cfg.k_sigma * sigma) {
    o.flags |= kLineLowContrast;
    return o;
  }
  if (static_cast<float>(second_[c]) - b >= cfg.second_ratio * height) o.flags |= kLineDoublePeak;
  // The run at or above half the peak's height around it: the stripe's width, and the CoG window.
  const float half = b + 0.5f * height;
  const auto r0 = static_cast<std::int64_t>(at_[c]);
  std::int64_t lo = r0, hi = r0;
  while (lo > 0 && I(lo - 1) >= half) --lo;
  while (hi + 1 < hh && I(hi + 1) >= half) ++hi;
  const std::int64_t width = hi - lo + 1;
  o.width = static_cast<std::uint16_t>(width > 65535 ? 65535 : width);
  if (width > cfg.max_width) {
    o.flags |= kLineTooWide;
    return o;
  }
  // The top: a clipped one is centred on its plateau (its first row is where pass 1 stopped); a
  // flat one below saturation is where the derivative and Gaussian fits need help.
  std::int64_t top = r0;
  while (top + 1 < hh && I(top + 1) >= static_cast<float>(p)) ++top;
  const float centre = 0.5f * static_cast<float>(r0 + top);
  if (p >= cfg.saturation) o.flags |= kLineSaturated;
  const bool clipped = (o.flags & kLineSaturated) != 0;
  if (cfg.method == LineMethod::kCentreOfGravity || clipped) {
    const float t = b + std::max(cfg.cog_threshold * height, 2.0f * sigma);
    o.row = cog_row<Px>(img, c, Run{r0, top, lo, hi, guard_rows(cfg)}, t < half ? t : half, centre);
  } else if (cfg.method == LineMethod::kGauss3) {
    o.row = centre;
    // Two equal top rows are a sampled Gaussian centred between them (the fit gives r0 + 0.5);
    // three or more are a flat top, centred on its middle.
    const float a = I(r0 - 1) - b, m = I(r0) - b, d = I(r0 + 1) - b;
    if (top - r0 < 2 && a > 0.0f && d > 0.0f && m > 0.0f) {
      const float la = std::log(a), lb = std::log(m), ld = std::log(d);
      const float den = la - 2.0f * lb + ld;
      if (den < 0.0f) o.row = static_cast<float>(r0) + 0.5f * (la - ld) / den;
    }
  } else {
    o.row = br4_row<Px>(img, c, r0, top, centre);
  }
  o.valid = !((o.flags & kLineDoublePeak) != 0 && cfg.double_peak == DoublePeak::kReject);
  return o;
}

bool LineExtractor::extract(const Image& img, const LineConfig& cfg, LinePoint* out) noexcept {
  if (img.data == nullptr || out == nullptr || img.width == 0 || img.height == 0 || img.width > cap_ || img.height > 65536)
    return false;
  if ((img.bytes_per_pixel != 1 && img.bytes_per_pixel != 2) || img.pixel_step == 0) return false;
  if (img.row_bytes < std::size_t{img.width} * img.bytes_per_pixel * img.pixel_step) return false;
  if (img.bytes_per_pixel == 1) {
    passes<Px8>(img, cfg);
    background<Px8>(img);
  } else {
    passes<Px16>(img, cfg);
    background<Px16>(img);
  }
  for (std::uint32_t c = 0; c < img.width; ++c) {
    const LinePoint o = img.bytes_per_pixel == 1 ? column<Px8>(img, cfg, c) : column<Px16>(img, cfg, c);
    out[c] = o;
    ++st_.columns;
    st_.valid += o.valid;
    st_.saturated += (o.flags & kLineSaturated) != 0;
    st_.double_peak += (o.flags & kLineDoublePeak) != 0;
    st_.too_wide += (o.flags & kLineTooWide) != 0;
    st_.too_weak += (o.flags & kLineTooWeak) != 0;
    st_.low_contrast += (o.flags & kLineLowContrast) != 0;
  }
  return true;
}

}  // namespace seamstream::optics
