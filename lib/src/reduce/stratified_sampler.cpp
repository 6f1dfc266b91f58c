// Stratified sampling. See stratified_sampler.hpp.
#include "seamstream/reduce/stratified_sampler.hpp"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>
#include <limits>

#include "seamstream/core/lanes.hpp"
#include "seamstream/core/rounding.hpp"

#if SEAMSTREAM_AVX2_KERNELS
#include <immintrin.h>
#endif


namespace seamstream::reduce {

namespace {
constexpr float kCarryLimit = 1.0f;  // rounding debt carried to the next cell, at most one point
// A cell with at least this many points a stratum looks first at every second point only: a
// stratum's nearest point to its spot among half its (8 or more) points is as good a sample of it,
// and the pass costs half. A stratum left empty (its points all at odd indices: a sliver, a narrow
// stratum across lines of even length) sends a second pass over the other half, after which every
// stratum holds the nearest of all its points, as a single pass would.
constexpr std::uint32_t kStridedPerStratum = 8;
constexpr float kEmpty = std::numeric_limits<float>::max();  // a stratum's best before any point
// Points a stratum averages at least, for its strata left empty to mean a part of the box the points
// do not cover (and not chance).
constexpr std::uint32_t kCoveredPerStratum = 4;
// Half of Rng::uniform()'s scale: 0.5f * uniform() in one multiplication, bit for bit.
constexpr float kHalfUniform = 0.5f / 16777216.0f;
// A box this much shorter along an axis than along the next is a patch thin along it.
constexpr float kClearlyThin = 0.5f;

F4 load_xyzi(const Point& p) noexcept {
  F4 v;
  std::memcpy(&v, &p, sizeof v);  // x, y, z and intensity: the first 16 bytes of a Point
  return v;
}
// The first 16 bytes of a record as four floats (a stratum's spot and best).
template <typename T>
F4 load_head(const T& r) noexcept {
  static_assert(sizeof(T) >= sizeof(F4));
  F4 v;
  std::memcpy(&v, &r, sizeof v);
  return v;
}

// Per axis the least and greatest coordinate of in[0, n), n >= 1. Four independent pairs of
// accumulators: a single pair waits on each min/max's latency, point after point. Minimum and
// maximum do not depend on the order, so the box is the one a plain loop finds.
void bounding_box(const Point* in, std::uint32_t n, float lo[3], float hi[3]) noexcept {
  if constexpr (!kVectorUnit) {
    lo[0] = hi[0] = in[0].x_mm;
    lo[1] = hi[1] = in[0].y_mm;
    lo[2] = hi[2] = in[0].z_mm;
    for (std::uint32_t i = 1; i < n; ++i) {
      lo[0] = std::min(lo[0], in[i].x_mm);
      hi[0] = std::max(hi[0], in[i].x_mm);
      lo[1] = std::min(lo[1], in[i].y_mm);
      hi[1] = std::max(hi[1], in[i].y_mm);
      lo[2] = std::min(lo[2], in[i].z_mm);
      hi[2] = std::max(hi[2], in[i].z_mm);
    }
    return;
  }
  // l < v ? l : v is minps with the accumulator as its destination (v < l ? v : l puts the result
  // in v's register and costs a copy back, two a point with the maximum). The two differ only when
  // l and v are equal: then the one kept is the other zero's sign (a NaN never reaches a cell), and
  // a box's corner at -0 or +0 sets the same strata.
  F4 l[4], h[4];
  for (auto& a : l) a = load_xyzi(in[0]);
  for (auto& a : h) a = l[0];
  const Point* p = in + 1;
  const Point* const end = in + n;
  for (; end - p >= 4; p += 4) {
    for (std::uint32_t j = 0; j < 4; ++j) {
      const F4 v = load_xyzi(p[j]);
      l[j] = l[j] < v ? l[j] : v;
      h[j] = h[j] > v ? h[j] : v;
    }
  }
  for (; p < end; ++p) {
    const F4 v = load_xyzi(*p);
    l[0] = l[0] < v ? l[0] : v;
    h[0] = h[0] > v ? h[0] : v;
  }
  for (std::uint32_t j = 1; j < 4; ++j) {
    l[0] = l[j] < l[0] ? l[j] : l[0];
    h[0] = h[j] > h[0] ? h[j] : h[0];
  }
  for (int a = 0; a < 3; ++a) {
    lo[a] = l[0][a];
    hi[a] = h[0][a];
  }
}
#if SEAMSTREAM_AVX2_KERNELS
// bounding_box() built for AVX2 (chosen at run time, core/lanes.hpp): its four accumulators as the
// two halves of two 256-bit registers (l[0] and l[1] in the first, l[2] and l[3] in the second),
// each fed the same points in the same order, then split and combined as there. minps(a, b) is
// a < b ? a : b and maxps(a, b) a > b ? a : b, the forms above, so the box is the same bit for bit
// (the zero kept at a tie of -0 and +0 too). Four blocks of four points a loop step.
// The first 16 bytes of p[0] and p[1] (x, y, z, intensity) as the low and high halves.
[[gnu::target("avx2"), gnu::always_inline]] inline __m256 pair(const Point* p) noexcept {
  return _mm256_insertf128_ps(_mm256_castps128_ps256(_mm_loadu_ps(&p[0].x_mm)), _mm_loadu_ps(&p[1].x_mm), 1);
}
// Points p[0, 4) into the four accumulators, one each, in that order.
[[gnu::target("avx2"), gnu::always_inline]] inline void block4(const Point* p, __m256& l01, __m256& h01, __m256& l23,
                                                               __m256& h23) noexcept {
  const __m256 a = pair(p), b = pair(p + 2);
  l01 = _mm256_min_ps(l01, a);
  h01 = _mm256_max_ps(h01, a);
  l23 = _mm256_min_ps(l23, b);
  h23 = _mm256_max_ps(h23, b);
}
[[gnu::target("avx2")]] void bounding_box_avx2(const Point* in, std::uint32_t n, float lo[3], float hi[3]) noexcept {
  const __m256 first = _mm256_broadcast_ps(reinterpret_cast<const __m128*>(&in[0].x_mm));
  __m256 l01 = first, l23 = first, h01 = first, h23 = first;
  const Point* p = in + 1;
  const Point* const end = in + n;
  for (std::uint32_t blocks = (n - 1) / 16; blocks != 0; --blocks, p += 16) {
    block4(p, l01, h01, l23, h23);
    block4(p + 4, l01, h01, l23, h23);
    block4(p + 8, l01, h01, l23, h23);
    block4(p + 12, l01, h01, l23, h23);
  }
  for (std::uint32_t blocks = static_cast<std::uint32_t>(end - p) / 4; blocks != 0; --blocks, p += 4)
    block4(p, l01, h01, l23, h23);
  __m128 l0 = _mm256_castps256_ps128(l01), h0 = _mm256_castps256_ps128(h01);
  for (; p < end; ++p) {
    const __m128 v = _mm_loadu_ps(&p->x_mm);
    l0 = _mm_min_ps(l0, v);
    h0 = _mm_max_ps(h0, v);
  }
  const __m128 l1 = _mm256_extractf128_ps(l01, 1), h1 = _mm256_extractf128_ps(h01, 1);
  const __m128 l2 = _mm256_castps256_ps128(l23), h2 = _mm256_castps256_ps128(h23);
  const __m128 l3 = _mm256_extractf128_ps(l23, 1), h3 = _mm256_extractf128_ps(h23, 1);
  l0 = _mm_min_ps(l1, l0);  // l[j] < l[0] ? l[j] : l[0], j = 1, 2, 3
  h0 = _mm_max_ps(h1, h0);
  l0 = _mm_min_ps(l2, l0);
  h0 = _mm_max_ps(h2, h0);
  l0 = _mm_min_ps(l3, l0);
  h0 = _mm_max_ps(h3, h0);
  alignas(16) float lf[4], hf[4];
  _mm_store_ps(lf, l0);
  _mm_store_ps(hf, h0);
  for (int a = 0; a < 3; ++a) {
    lo[a] = lf[a];
    hi[a] = hf[a];
  }
}
#endif
// The axis a patch is thin along: the box's shortest, unless it is not much shorter than the next
// (a stray return a cell away from a face makes the face's box a cube). Then the axis along which
// the points spread least: a single stray point moves a variance by its squared distance over n,
// the box by all of it. The second pass runs on such cells only.
unsigned thin_axis(const Point* in, std::uint32_t n, const float lo[3], const float ext[3]) noexcept {
  unsigned thin = 0;
  for (unsigned a = 1; a < 3; ++a) thin = ext[a] < ext[thin] ? a : thin;
  float next = std::numeric_limits<float>::max();
  for (unsigned a = 0; a < 3; ++a)
    if (a != thin) next = std::min(next, ext[a]);
  if (ext[thin] < kClearlyThin * next) return thin;
  // Moments about the box's corner (a few millimetres: no cancellation worth a double).
  float s[3] = {0, 0, 0}, q[3] = {0, 0, 0};
  for (std::uint32_t i = 0; i < n; ++i) {
    const float d[3] = {in[i].x_mm - lo[0], in[i].y_mm - lo[1], in[i].z_mm - lo[2]};
    for (int a = 0; a < 3; ++a) {
      s[a] += d[a];
      q[a] += d[a] * d[a];
    }
  }
  const float inv = 1.0f / static_cast<float>(n);
  float best = std::numeric_limits<float>::max();
  for (unsigned a = 0; a < 3; ++a) {
    const float m = s[a] * inv, var = q[a] * inv - m * m;
    if (var < best) {
      best = var;
      thin = a;
    }
  }
  return thin;
}

// std::round(x) where the result is then taken at least 1, without the library call: for
// 0 <= x < 2^23 round_count's (half away from zero), from 2^23 on x itself (a whole number), a
// negative x or a NaN comes out 0 or itself, either of which max(1, .) turns into 1 as it did round's.
[[gnu::always_inline]] inline float round_whole(float x) noexcept {
  return x < 8388608.0f ? static_cast<float>(round_count(x)) : x;
}

// The row (column, layer) x falls in, of rows [0, last]: x clamped in float, then converted (for
// x >= 0, trunc(min(x, last)) is min(trunc(x), last), last a whole number: a compare and a move
// fewer than clamping the integer). x is never negative: u, v and w are measured from the low corner
// of the points' own box (or a band's half below it). A NaN comes out `last`.
[[gnu::always_inline]] inline std::uint32_t row_of(float x, float last) noexcept {
  return static_cast<std::uint32_t>(x < last ? x : last);
}
}  // namespace

// Each point to its stratum; the stratum keeps the point nearest its spot. U and V are the two
// axes across the patch, W its thickness, fixed at compile time so the loop has no per-point axis
// selection; Layered: the strata are stacked in layers along W too (a cell of two faces at an
// angle), else W is not read.
template <float Point::*U, float Point::*V, float Point::*W, bool Layered>
[[gnu::always_inline]] inline void StratifiedSampler::assign(const Point* in, std::uint32_t n, std::uint32_t first,
                                                           std::uint32_t step, const Grid& g) noexcept {
  if constexpr (kVectorUnit) {
    assign_lanes<U, V, W, Layered>(in, n, first, step, g);
    return;
  }
  const float iu = 1.0f / g.su, iv = 1.0f / g.sv, iw = Layered ? 1.0f / g.sw : 0.0f;
  const float lu = static_cast<float>(g.mu - 1), lv = static_cast<float>(g.mv - 1);
  const float lw = static_cast<float>(g.mw - 1);
  // Points come along their scanlines, so runs of them fall in one stratum: its best, index and
  // spot are kept in registers while the run lasts (a store and a reload per point would chain the
  // iterations), and at a change only the best and its index go back (the spot does not change).
  std::uint32_t cur = 0, index = strata_[0].index;
  Stratum* at = strata_;  // strata_ + cur
  float best = at->best, cu = at->cu, cv = at->cv, cw = at->cw;
  for (std::uint32_t i = first; i < n; i += step) {
    const Point& q = in[i];
    const float u = q.*U - g.u0, v = q.*V - g.v0;
    std::uint32_t k = row_of(u * iu, lu) * g.mv + row_of(v * iv, lv);
    float w = 0.0f;
    if constexpr (Layered) {
      w = q.*W - g.w0;
      k = k * g.mw + row_of(w * iw, lw);
    }
    if (k != cur) {
      at->best = best;
      at->index = index;
      cur = k;
      at = strata_ + k;
      best = at->best;
      index = at->index;
      cu = at->cu;
      cv = at->cv;
      if constexpr (Layered) cw = at->cw;
    }
    const float du = u - cu, dv = v - cv;
    float d = du * du + dv * dv;
    if constexpr (Layered) d += (w - cw) * (w - cw);
    const bool better = d < best;
    best = better ? d : best;
    index = better ? i : index;
  }
  at->best = best;
  at->index = index;
}

// assign() on a vector unit: the point's U, V and W in lanes 0, 1 and 2 of one F4 (a load and a
// shuffle), its offset, scaling, clamping and conversion one instruction each for the three axes,
// and the offset to the stratum's spot (cu, cv, cw: the stratum's first 12 bytes) the same; the
// clamp as row_of's. Each lane's operations are the scalar loop's, in its order, so the strata and
// kept points are the same bit for bit; lane 3 (the intensity) is carried along and never read.
template <float Point::*U, float Point::*V, float Point::*W, bool Layered>
[[gnu::always_inline]] inline void StratifiedSampler::assign_lanes(const Point* in, std::uint32_t n,
                                                                 std::uint32_t first, std::uint32_t step,
                                                                 const Grid& g) noexcept {
  typedef int I4 __attribute__((vector_size(16)));  // NOLINT(modernize-use-using): attribute syntax
  constexpr int lu = U == &Point::x_mm ? 0 : (U == &Point::y_mm ? 1 : 2);
  constexpr int lv = V == &Point::x_mm ? 0 : (V == &Point::y_mm ? 1 : 2);
  constexpr int lw = 3 - lu - lv;
  const F4 o{g.u0, g.v0, g.w0, 0.0f};
  const F4 inv{1.0f / g.su, 1.0f / g.sv, Layered ? 1.0f / g.sw : 0.0f, 0.0f};
  const F4 last{static_cast<float>(g.mu - 1), static_cast<float>(g.mv - 1), static_cast<float>(g.mw - 1), 0.0f};
  std::uint32_t cur = 0, index = strata_[0].index;
  Stratum* at = strata_;  // strata_ + cur: its address is not computed twice at a change
  float best = at->best;
  F4 spot = load_head(*at);
  const auto visit = [&](const Point& pt, std::uint32_t i) __attribute__((always_inline)) {
    const F4 p = load_xyzi(pt);
    const F4 q = __builtin_shufflevector(p, p, lu, lv, lw, 3) - o;
    const F4 x = q * inv;  // >= 0 in lanes 0-2 (row_of)
    const I4 c = __builtin_convertvector(x < last ? x : last, I4);
    std::uint32_t k = static_cast<std::uint32_t>(c[0]) * g.mv + static_cast<std::uint32_t>(c[1]);
    if constexpr (Layered) k = k * g.mw + static_cast<std::uint32_t>(c[2]);
    if (k != cur) {
      at->best = best;
      at->index = index;
      cur = k;
      at = strata_ + k;
      best = at->best;
      index = at->index;
      spot = load_head(*at);
    }
    const F4 dq = q - spot, dd = dq * dq;
    // dd[0] + dd[1] in lane 0 of one vector addition (a shuffle and an add: no copy, no scalar add).
    float d = (dd + __builtin_shufflevector(dd, dd, 1, 0, 3, 2))[0];
    if constexpr (Layered) d += dd[2];
    const bool better = d < best;
    best = better ? d : best;
    index = better ? i : index;
  };
  // Two points a step (the loop's count, compare and branch once for both), in the same order.
  const Point* pt = in + first;
  const std::size_t stride = step;
  std::uint32_t i = first;
  for (; i + step < n; i += 2 * step, pt += 2 * stride) {
    visit(pt[0], i);
    visit(pt[stride], i + step);
  }
  if (i < n) visit(pt[0], i);
  at->best = best;
  at->index = index;
}

void StratifiedSampler::layout(ArenaLayout& a, std::uint32_t max_points) noexcept {
  cap_ = max_points;
  strata_ = a.take<Stratum>(max_points);
  bits_ = a.take<std::uint64_t>(max_points / 64 + 1);  // bits [0, max_points]: emit()'s bit n too
}

[[gnu::always_inline]] inline void StratifiedSampler::pass_body(const Point* in, std::uint32_t n, unsigned thin,
                                                              std::uint32_t first, std::uint32_t step,
                                                              const Grid& g) noexcept {
  const bool layered = g.mw > 1;
  switch (thin + (layered ? 3u : 0u)) {
    case 0: assign<&Point::y_mm, &Point::z_mm, &Point::x_mm, false>(in, n, first, step, g); break;
    case 1: assign<&Point::x_mm, &Point::z_mm, &Point::y_mm, false>(in, n, first, step, g); break;
    case 2: assign<&Point::x_mm, &Point::y_mm, &Point::z_mm, false>(in, n, first, step, g); break;
    case 3: assign<&Point::y_mm, &Point::z_mm, &Point::x_mm, true>(in, n, first, step, g); break;
    case 4: assign<&Point::x_mm, &Point::z_mm, &Point::y_mm, true>(in, n, first, step, g); break;
    default: assign<&Point::x_mm, &Point::y_mm, &Point::z_mm, true>(in, n, first, step, g); break;
  }
}

#if SEAMSTREAM_AVX2_KERNELS
// The same pass built for AVX2 (chosen at run time, core/lanes.hpp): the same operations in the same
// order, so the same strata; the three-operand forms drop the register copies of the SSE2 loop.
[[gnu::target("avx2")]] void StratifiedSampler::pass_avx2(const Point* in, std::uint32_t n, unsigned thin,
                                                          std::uint32_t first, std::uint32_t step,
                                                          const Grid& g) noexcept {
  pass_body(in, n, thin, first, step, g);
}
#endif

void StratifiedSampler::pass(const Point* in, std::uint32_t n, unsigned thin, std::uint32_t first, std::uint32_t step,
                             const Grid& g) noexcept {
#if SEAMSTREAM_AVX2_KERNELS
  if (has_avx2()) {
    pass_avx2(in, n, thin, first, step, g);
    return;
  }
#endif
  pass_body(in, n, thin, first, step, g);
}

std::uint32_t StratifiedSampler::filled(std::uint32_t cells) const noexcept {
  std::uint32_t f = 0;
  for (std::uint32_t s = 0; s < cells; ++s) f += strata_[s].best != kEmpty ? 1u : 0u;
  return f;
}

std::uint32_t StratifiedSampler::stratify(const Point* in, std::uint32_t n, const Patch& p, std::uint32_t want,
                                          std::uint32_t* cells) noexcept {
  const float fk = static_cast<float>(want);
  const float x = std::sqrt(fk * p.eu / p.ev);
  std::uint32_t mu = 0, mv = 0;
  float best = std::numeric_limits<float>::max();
  if (point_area_ > 0.0f) {
    // Of the two grids about the box's shape, the one whose strata have the shorter diagonal (the
    // farthest a point can be from its stratum's kept point): 2 x 2 over two rows of a strip, not
    // 3 x 1 with both rows in every stratum.
    for (std::uint32_t c : {static_cast<std::uint32_t>(x), static_cast<std::uint32_t>(x) + 1u}) {
      const std::uint32_t u = std::clamp<std::uint32_t>(c, 1u, want);
      const std::uint32_t v = std::max<std::uint32_t>(1u, round_count(fk / static_cast<float>(u)));
      const float du = p.eu / static_cast<float>(u), dv = p.ev / static_cast<float>(v);
      if (du * du + dv * dv < best) {
        best = du * du + dv * dv;
        mu = u;
        mv = v;
      }
    }
  }
  if (mu == 0) {  // by the count alone (and where no diagonal above was finite)
    mu = std::min(std::max<std::uint32_t>(1u, round_count(x)), want);
    mv = std::max<std::uint32_t>(1u, round_count(fk / static_cast<float>(mu)));
  }
  while (mu * mv > cap_) mv > 1 ? --mv : --mu;
  const float su = p.eu / static_cast<float>(mu), sv = p.ev / static_cast<float>(mv);
  // Layers along the thickness, as thick as the strata are wide, when the patch is that thick
  // (set_point_area only): the points of two faces at an angle (a plate's top and its end face
  // in one cell) would otherwise fall in the same strata, and one face keep nothing.
  std::uint32_t mw = 1;
  if (point_area_ > 0.0f) {
    const std::uint32_t layers = round_count(p.ew / std::sqrt(su * sv));
    mw = std::clamp<std::uint32_t>(layers, 1u, std::max<std::uint32_t>(1u, cap_ / (mu * mv)));
  }
  const std::uint32_t m = *cells = mu * mv * mw;
  const Grid g{p.u0, p.v0, p.w0, su, sv, p.ew / static_cast<float>(mw), mu, mv, mw};
  // Each spot in its stratum's middle half: 0.25 + 0.5 x uniform, in one multiplication (0.5 x m 2^-24
  // is m 2^-25 exactly, m < 2^24), the row and column counted in float (whole numbers: exact).
  Stratum* st = strata_;
  Rng rng = rng_;  // in registers across the loop
  float fr = 0.0f;
  for (std::uint32_t row = 0; row < mu; ++row, fr += 1.0f) {  // stratum (row mv + col) mw + layer, in that order
    if constexpr (kVectorUnit) {  // u and v in two lanes: each lane the scalar loop's operations
      typedef int I4 __attribute__((vector_size(16)));  // NOLINT(modernize-use-using): attribute syntax
      const F4 side{g.su, g.sv, 0.0f, 0.0f}, quarter = splat(0.25f), half_unit = splat(kHalfUniform);
      F4 at{fr, 0.0f, 0.0f, 0.0f};
      const F4 next_col{0.0f, 1.0f, 0.0f, 0.0f};
      for (std::uint32_t col = 0; col < mv; ++col, at += next_col) {
        const auto mu24 = static_cast<int>(rng.next() >> 40);  // 24 bits: an exact int to float
        const auto mv24 = static_cast<int>(rng.next() >> 40);
        const F4 jitter = quarter + __builtin_convertvector((I4{mu24, mv24, 0, 0}), F4) * half_unit;
        const F4 spot = (at + jitter) * side;
        *st++ = Stratum{spot[0], spot[1], 0.0f, kEmpty, n};
      }
    } else {
      float fc = 0.0f;
      for (std::uint32_t col = 0; col < mv; ++col, fc += 1.0f) {
        const float ju = 0.25f + static_cast<float>(rng.next() >> 40) * kHalfUniform;
        const float jv = 0.25f + static_cast<float>(rng.next() >> 40) * kHalfUniform;
        *st++ = Stratum{(fr + ju) * g.su, (fc + jv) * g.sv, 0.0f, kEmpty, n};
      }
    }
  }
  rng_ = rng;
  if (mw > 1) {  // layered (rare): each stratum mw times, a spot in the middle of each layer
    for (std::uint32_t c = m / mw; c-- > 0;)
      for (std::uint32_t layer = mw; layer-- > 0;) {
        strata_[c * mw + layer] = strata_[c];
        strata_[c * mw + layer].cw = (static_cast<float>(layer) + 0.5f) * g.sw;
      }
  }
  if (n < kStridedPerStratum * m) {
    pass(in, n, p.thin, 0, 1, g);
    return filled(m);
  }
  pass(in, n, p.thin, 0, 2, g);
  const std::uint32_t f = filled(m);
  if (f == m) return f;
  pass(in, n, p.thin, 1, 2, g);
  return filled(m);
}

std::uint32_t StratifiedSampler::keep_all(const Point* in, std::uint32_t n, float want, Point* out) noexcept {
  carry_ = std::clamp(want - static_cast<float>(n), -kCarryLimit, kCarryLimit);
  std::memcpy(out, in, sizeof(Point) * n);
  return n;
}

// The kept points in input order: a bit a point, set by each stratum's index (without a branch:
// an empty stratum's index is n, as stratify() sets it, and bit n is cleared after), then the set bits
// word by word. A stratum's index is a point's exactly when its best is not kEmpty: a point is
// taken only when nearer than the best (strict <, kEmpty the greatest float).
[[gnu::always_inline]] inline std::uint32_t StratifiedSampler::emit(const Point* in, std::uint32_t n,
                                                                  std::uint32_t cells, Point* out) noexcept {
  const std::uint32_t words = (n + 63) / 64;
  for (std::uint32_t w = 0; w <= n / 64; ++w) bits_[w] = 0;  // bit n's word too
  for (std::uint32_t s = 0; s < cells; ++s) bits_[strata_[s].index >> 6] |= std::uint64_t{1} << (strata_[s].index & 63u);
  bits_[n / 64] &= ~(std::uint64_t{1} << (n & 63u));
  Point* o = out;
  for (std::uint32_t w = 0; w < words; ++w) {
    const Point* base = in + std::size_t{64} * w;
    for (std::uint64_t b = bits_[w]; b != 0; b &= b - 1) *o++ = base[static_cast<unsigned>(__builtin_ctzll(b))];
  }
  return static_cast<std::uint32_t>(o - out);
}

std::uint32_t StratifiedSampler::sample(const Point* in, std::uint32_t n, float r, Point* out, float r_area) noexcept {
  if (n == 0) return 0;
  r = std::clamp(r, 0.0f, 1.0f);
  const float ra = r_area >= 0.0f ? std::min(r_area, 1.0f) : r;
  float want = r * static_cast<float>(n) + carry_;
  std::uint32_t k = want > 0.5f ? round_count(want) : 0u;
  if (k == 0) {
    if (!floor_) {
      carry_ = std::clamp(want, -kCarryLimit, kCarryLimit);
      return 0;
    }
    k = 1;
    ++floor_cells_;
  }
  if (k >= n) return keep_all(in, n, want, out);
  // Bounding box: the strata lie across its two widest axes (a flat patch is thin along the third).
  float lo[3], hi[3];
#if SEAMSTREAM_AVX2_KERNELS
  if (has_avx2())
    bounding_box_avx2(in, n, lo, hi);
  else
#endif
    bounding_box(in, n, lo, hi);
  float ext[3] = {hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]};
  const unsigned thin = thin_axis(in, n, lo, ext);
  // Along the travel axis the points lie on scanlines a travel step apart, and each line stands for
  // a band a step wide: the points' box is a step shorter than what they cover. Its strata are laid
  // over the band (half a step more at each end), so their rows fall on the lines.
  if (travel_ != thin) {
    lo[travel_] -= 0.5f * travel_pad_;
    ext[travel_] += travel_pad_;
  }
  const unsigned au = thin == 0 ? 1u : 0u, av = thin == 2 ? 1u : 2u;
  // Across the lines the same (set_point_area only): each point of a line stands for a stretch of
  // it one spacing long, the spacing the cell's own (its points a line over their extent along
  // the lines: a face seen at a grazing angle holds rows a millimetre apart where the plate's are
  // 0.2 mm), so a cell of two rows is two bands, not one gap between them.
  if (point_area_ > 0.0f && travel_pad_ > 0.0f && travel_ != thin) {
    const unsigned along = au == travel_ ? av : au;
    const float lines = std::max(1.0f, round_whole(ext[travel_] / travel_pad_));
    const float per_line = static_cast<float>(n) / lines;
    if (per_line >= 1.5f) {
      const float spacing = ext[along] / (per_line - 1.0f);
      lo[along] -= 0.5f * spacing;
      ext[along] += spacing;
    }
  }
  const Patch patch{thin, lo[au], lo[av], lo[thin], std::max(ext[au], 1e-6f), std::max(ext[av], 1e-6f), ext[thin]};
  // As many points an area as a patch of the nominal density keeps (set_point_area), and along a
  // strip (one or two rows of points: a plate's end face seen edge-on) as many a length as the
  // plate's strata are long: a sparse patch asked by its count alone keeps strata wider than the
  // plate's, and holes of several spacings. The nominal stratum side s0 = sqrt(area / r).
  if (point_area_ > 0.0f && ra > 0.0f) {
    const float by_area = ra * patch.eu * patch.ev / point_area_;
    const float by_length = std::max(patch.eu, patch.ev) * std::sqrt(ra / point_area_);
    const float by_extent = std::max(by_area, by_length);
    if (by_extent > want) {
      want = by_extent;
      k = std::max(k, round_count(want));  // never below the floor's one point
      if (k >= n) return keep_all(in, n, want, out);
    }
  }
  std::uint32_t cells = 0;
  const std::uint32_t occupied = stratify(in, n, patch, k, &cells);
  // The points cover part of their box only (a cell cut by the plate's edge, a slanted face split
  // between two cells along a diagonal): the empty strata keep nothing, and the part covered would
  // keep fewer points an area than the rest of the plate. When two or more short, once more with
  // as many strata more as were empty, so the part covered holds about k. (One short is left to the
  // carry: a second try for it too re-ran the strata of one flat cell in seven, 2.8% of the
  // pipeline's instructions, for no better error.) Only where the strata average four points or
  // more: with fewer, strata are empty by chance on a covered patch too (two points a stratum leave
  // about one in eight empty), and a second try there cost the default configuration (half a flat
  // cell's points kept) 8% more instructions a point for nothing.
  if (occupied + 1 < k && n >= kCoveredPerStratum * cells && cells <= k) {
    const std::uint64_t grown = (static_cast<std::uint64_t>(k) * cells + occupied / 2) / occupied;
    stratify(in, n, patch, static_cast<std::uint32_t>(std::min<std::uint64_t>(grown, n)), &cells);
  }
  const std::uint32_t kept = emit(in, n, cells, out);
  carry_ = std::clamp(want - static_cast<float>(kept), -kCarryLimit, kCarryLimit);
  return kept;
}

}  // namespace seamstream::reduce
