// Laser-line extraction. See laser_line.hpp.
#include "seamstream/optics/laser_line.hpp"

#include <cmath>
#include <cstring>
#include <new>
#include <type_traits>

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

std::size_t LineExtractor::required_bytes(std::uint32_t max_width) noexcept {
  if (max_width == 0 || max_width > 65536) return 0;
  ArenaLayout a;
  (void)a.take<LineExtractor>(1);
  (void)a.take<std::uint16_t>(max_width);
  (void)a.take<std::uint16_t>(max_width);
  (void)a.take<std::uint16_t>(max_width);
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
bool has_avx2() noexcept {
  static const bool yes = __builtin_cpu_supports("avx2") != 0;
  return yes;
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
  const std::uint32_t guard = cfg.guard ? cfg.guard : (cfg.max_width / 2u > 4u ? cfg.max_width / 2u : 4u);
  kernel_ = "scalar";
  if (img.pixel_step == 1) {
    std::uint32_t done = 0;
#if defined(SEAMSTREAM_LINE_VECTOR)
    constexpr bool kWide = sizeof(Px) != 0 && std::is_same_v<Px, Px16>;
    if (cfg.kernel != LineKernel::kScalar) {
#if defined(__x86_64__)
      if (has_avx2()) {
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

template <typename Px>
LinePoint LineExtractor::column(const Image& img, const LineConfig& cfg, std::uint32_t c) const noexcept {
  LinePoint o;
  const std::uint32_t h = img.height, step = img.pixel_step;
  auto I = [&](std::int64_t r) -> float {
    if (r < 0 || r >= static_cast<std::int64_t>(h)) return 0.0f;
    return static_cast<float>(Px::at(img.data + static_cast<std::size_t>(r) * img.row_bytes, c, step));
  };
  const std::uint16_t p = peak_[c];
  o.peak = p;
  if (p < cfg.min_peak || p == 0) {
    o.flags |= kLineTooWeak;
    return o;
  }
  if (static_cast<float>(second_[c]) >= cfg.second_ratio * static_cast<float>(p)) o.flags |= kLineDoublePeak;
  // The run at or above half the peak around it: the stripe's width, and the CoG window.
  const float half = 0.5f * static_cast<float>(p);
  const auto r0 = static_cast<std::int64_t>(at_[c]);
  std::int64_t lo = r0, hi = r0;
  while (lo > 0 && I(lo - 1) >= half) --lo;
  while (hi + 1 < static_cast<std::int64_t>(h) && I(hi + 1) >= half) ++hi;
  const std::int64_t width = hi - lo + 1;
  o.width = static_cast<std::uint16_t>(width > 65535 ? 65535 : width);
  if (width > cfg.max_width) {
    o.flags |= kLineTooWide;
    return o;
  }
  // A clipped top: centre on the plateau (its first row is where pass 1 stopped).
  float centre = static_cast<float>(r0);
  std::int64_t top = r0;
  if (p >= cfg.saturation) {
    while (top + 1 < static_cast<std::int64_t>(h) && I(top + 1) >= static_cast<float>(cfg.saturation)) ++top;
    centre = 0.5f * static_cast<float>(r0 + top);
    o.flags |= kLineSaturated;
  }
  const bool clipped = (o.flags & kLineSaturated) != 0;
  if (cfg.method == LineMethod::kCentreOfGravity || clipped) {
    // Weights above a low threshold (cog_threshold of the peak), over the contiguous run of pixels
    // above it around the peak: the window adapts to the stripe, and the threshold keeps the
    // truncation bias small (a sampled Gaussian: 0.02 px at 10%, 0.08 px at half the peak).
    const float t = cfg.cog_threshold * static_cast<float>(p);
    std::int64_t a = r0, b = top;
    while (a > 0 && I(a - 1) > t) --a;
    while (b + 1 < static_cast<std::int64_t>(h) && I(b + 1) > t) ++b;
    double sw = 0, swr = 0;
    for (std::int64_t r = a; r <= b; ++r) {
      const double wgt = static_cast<double>(I(r) - t);
      if (wgt <= 0.0) continue;
      sw += wgt;
      swr += wgt * static_cast<double>(r);
    }
    o.row = sw > 0 ? static_cast<float>(swr / sw) : centre;  // a clipped stripe: CoG whatever the method
  } else if (cfg.method == LineMethod::kGauss3) {
    const float a = I(r0 - 1), b = I(r0), d = I(r0 + 1);
    if (a > 0.0f && d > 0.0f && b > 0.0f) {
      const float la = std::log(a), lb = std::log(b), ld = std::log(d);
      const float den = la - 2.0f * lb + ld;
      o.row = den < 0.0f ? static_cast<float>(r0) + 0.5f * (la - ld) / den : static_cast<float>(r0);
    } else {
      o.row = static_cast<float>(r0);
    }
  } else {
    // Blais-Rioux: g(i) = I(i-2) + I(i-1) - I(i+1) - I(i+2) rises through zero at the centre
    // (negative before it, where the brighter rows lie ahead); the crossing lies within a row of r0.
    auto g = [&](std::int64_t i) { return I(i - 2) + I(i - 1) - I(i + 1) - I(i + 2); };
    o.row = static_cast<float>(r0);
    for (std::int64_t i = r0 - 1; i <= r0; ++i) {
      const float g0 = g(i), g1 = g(i + 1);
      if (g0 <= 0.0f && g1 > 0.0f) {
        o.row = static_cast<float>(i) + g0 / (g0 - g1);
        break;
      }
    }
  }
  o.valid = !((o.flags & kLineDoublePeak) != 0 && cfg.double_peak == DoublePeak::kReject);
  return o;
}

bool LineExtractor::extract(const Image& img, const LineConfig& cfg, LinePoint* out) noexcept {
  if (img.data == nullptr || out == nullptr || img.width == 0 || img.height == 0 || img.width > cap_ || img.height > 65536)
    return false;
  if ((img.bytes_per_pixel != 1 && img.bytes_per_pixel != 2) || img.pixel_step == 0) return false;
  if (img.row_bytes < std::size_t{img.width} * img.bytes_per_pixel * img.pixel_step) return false;
  if (img.bytes_per_pixel == 1) passes<Px8>(img, cfg);
  else passes<Px16>(img, cfg);
  for (std::uint32_t c = 0; c < img.width; ++c) {
    const LinePoint o = img.bytes_per_pixel == 1 ? column<Px8>(img, cfg, c) : column<Px16>(img, cfg, c);
    out[c] = o;
    ++st_.columns;
    st_.valid += o.valid;
    st_.saturated += (o.flags & kLineSaturated) != 0;
    st_.double_peak += (o.flags & kLineDoublePeak) != 0;
    st_.too_wide += (o.flags & kLineTooWide) != 0;
    st_.too_weak += (o.flags & kLineTooWeak) != 0;
  }
  return true;
}

}  // namespace seamstream::optics
