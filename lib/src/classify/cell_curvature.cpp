// A cell's mean curvature. See cell_curvature.hpp.
#include "seamstream/classify/cell_curvature.hpp"

#include <algorithm>
#include <cstring>
#include <limits>

#include "seamstream/classify/curvature.hpp"
#include "seamstream/core/lanes.hpp"

#if SEAMSTREAM_AVX2_KERNELS
#include <immintrin.h>
#endif

namespace seamstream::classify {

namespace {

// Points `get(k)` for k < m into the patch relative to the first of them; the padding lanes far
// away and not live.
template <class Get>
[[gnu::always_inline]] inline void gather(FitPatch& q, std::uint32_t m, Get& get) noexcept {
  q.m = m;
  const Point& o = get(0u);
  const float ox = o.x_mm, oy = o.y_mm, oz = o.z_mm;
  constexpr float kFar = 1e30f;
  // Block b of the patch into x, y, z, live (the padding lanes far away, not live).
  const auto fill = [&](std::size_t b, F4& x, F4& y, F4& z, F4& live) {
    x = y = z = splat(kFar);
    live = splat(0.0f);
    for (int l = 0; l < kLanes; ++l) {
      const auto k = static_cast<std::uint32_t>(b * kLanes + static_cast<std::size_t>(l));
      if (k >= m) break;
      const Point& p = get(k);
      x[l] = p.x_mm - ox;
      y[l] = p.y_mm - oy;
      z[l] = p.z_mm - oz;
      live[l] = 1.0f;
    }
  };
  if constexpr (kVectorUnit) {
    // Built in registers and stored as vectors (lane-by-lane stores read back as a vector stall
    // the load); the full blocks without a per-lane test.
    const std::uint32_t full = m / kLanes;
    for (std::uint32_t b = 0; b < full; ++b) {
      // Each point's first 16 bytes (x, y, z, intensity) in one load, then a 4 x 4 transpose:
      // fewer instructions than gathering the twelve coordinates one by one.
      F4 v0, v1, v2, v3;
      std::memcpy(&v0, &get(b * kLanes).x_mm, sizeof(F4));
      std::memcpy(&v1, &get(b * kLanes + 1).x_mm, sizeof(F4));
      std::memcpy(&v2, &get(b * kLanes + 2).x_mm, sizeof(F4));
      std::memcpy(&v3, &get(b * kLanes + 3).x_mm, sizeof(F4));
      const F4 ab_lo = __builtin_shufflevector(v0, v1, 0, 4, 1, 5), ab_hi = __builtin_shufflevector(v0, v1, 2, 6, 3, 7);
      const F4 cd_lo = __builtin_shufflevector(v2, v3, 0, 4, 1, 5), cd_hi = __builtin_shufflevector(v2, v3, 2, 6, 3, 7);
      const F4 x = __builtin_shufflevector(ab_lo, cd_lo, 0, 1, 4, 5), y = __builtin_shufflevector(ab_lo, cd_lo, 2, 3, 6, 7);
      const F4 z = __builtin_shufflevector(ab_hi, cd_hi, 0, 1, 4, 5);
      q.x[b] = x - ox;
      q.y[b] = y - oy;
      q.z[b] = z - oz;
      q.live[b] = splat(1.0f);
    }
    for (std::size_t b = full; b < FitPatch::kBlocks; ++b) {
      F4 x, y, z, live;
      fill(b, x, y, z, live);
      q.x[b] = x;
      q.y[b] = y;
      q.z[b] = z;
      q.live[b] = live;
    }
  } else {
    // No vector registers: straight to the patch (a block in locals would be a stack copy).
    for (std::size_t b = 0; b < FitPatch::kBlocks; ++b) fill(b, q.x[b], q.y[b], q.z[b], q.live[b]);
  }
}

// The index of the point nearest the patch's mean (the first such on ties).
[[gnu::always_inline]] inline std::uint32_t nearest_to_mean(const FitPatch& q, std::uint32_t m) noexcept {
  const std::size_t blocks = q.blocks();
  F4 sx = splat(0), sy = splat(0), sz = splat(0);
  for (std::size_t b = 0; b < blocks; ++b) {
    sx += q.x[b] * q.live[b];
    sy += q.y[b] * q.live[b];
    sz += q.z[b] * q.live[b];
  }
  const float inv = 1.0f / static_cast<float>(m);
  const F4 sums = lane_sums(sx, sy, sz, splat(0));
  const F4 mx = splat(sums[0] * inv), my = splat(sums[1] * inv), mz = splat(sums[2] * inv);
  // Per lane the first nearest (strict <), then across lanes the nearest, lower index on a tie.
  F4 best = splat(std::numeric_limits<float>::infinity());
  F4 at = splat(0);
  const F4 lane = F4{0, 1, 2, 3};
  for (std::size_t b = 0; b < blocks; ++b) {
    const F4 dx = q.x[b] - mx, dy = q.y[b] - my, dz = q.z[b] - mz;
    const F4 d = dx * dx + dy * dy + dz * dz;
    const auto better = d < best;
    best = better ? d : best;
    at = better ? lane + static_cast<float>(b * kLanes) : at;
  }
  std::uint32_t centre = 0;
  float bd = std::numeric_limits<float>::infinity();
  for (int l = 0; l < kLanes; ++l) {
    const auto k = static_cast<std::uint32_t>(at[l]);
    if (best[l] < bd || (best[l] == bd && k < centre)) {
      bd = best[l];
      centre = k;
    }
  }
  return centre;
}

// The patch's origin onto its point `centre`; the padding lanes end at the origin.
[[gnu::always_inline]] inline void recentre(FitPatch& q, std::uint32_t centre) noexcept {
  const float cx = q.x[centre / kLanes][centre % kLanes], cy = q.y[centre / kLanes][centre % kLanes],
              cz = q.z[centre / kLanes][centre % kLanes];
  for (std::size_t b = 0; b < FitPatch::kBlocks; ++b) {
    q.x[b] = (q.x[b] - cx) * q.live[b];
    q.y[b] = (q.y[b] - cy) * q.live[b];
    q.z[b] = (q.z[b] - cz) * q.live[b];
  }
}

// Gathers point `idx(k)` for k < m into the patch relative to the first of them, finds the one
// nearest the patch's mean (its index k: the first such on ties) and moves the patch's origin onto
// it. The padding lanes sit far away while the nearest is sought and end at the origin. The three
// steps are forced inline: the hot loop's code as it was in one function.
template <class Get>
[[gnu::always_inline]] inline std::uint32_t gather_centred(FitPatch& q, std::uint32_t m, Get get) noexcept {
  gather(q, m, get);
  const std::uint32_t centre = nearest_to_mean(q, m);
  recentre(q, centre);
  return centre;
}

#if SEAMSTREAM_AVX2_KERNELS
// gather_centred built for AVX2: eight points a step in 256-bit registers, [block 2g | block 2g + 1],
// every lane taking the same operations as gather_centred's four-lane code, so the same patch and
// the same centre bit for bit, in fewer instructions:
// - a point's first 16 bytes into each half of four registers, then one 4 x 4 transpose per half;
// - the sums for the mean with a full block's product by live (times 1, exact) left out;
// - the nearest to the mean per lane over even and over odd blocks at once (the first of the
//   nearest, strict <), then the two merged: the nearer, on a tie the lower index (the first), as
//   the one running minimum over all blocks in order would pick (a lane neither ever took stays at
//   infinity and index 0 in both); across the lanes by minima instead of the scalar scan;
// - the recentring of full blocks without the product by live (times 1); blocks past the last
//   padded one straight to their end state (0, not live) instead of far away and then 0.
// Not forced inline (an AVX2 function does not inline into cell_curvature_body's portable code):
// GCC inlines it into cell_curvature_avx2, its one caller for each kind of pick.
// Blocks b and b + 1 of a patch array as eight floats.
inline float* lanes(F4* a, std::uint32_t b) noexcept { return reinterpret_cast<float*>(a + b); }

// Two points' first 16 bytes (x, y, z, intensity) as [a | b].
[[gnu::target("avx2")]] inline __m256 row_avx2(const Point& a, const Point& b) noexcept {
  return _mm256_insertf128_ps(_mm256_castps128_ps256(_mm_loadu_ps(&a.x_mm)), _mm_loadu_ps(&b.x_mm), 1);
}

// M: m when known at compile time (kFitPoints, from a cell of more points), 0 when not.
template <std::uint32_t M, class Get>
[[gnu::target("avx2")]] std::uint32_t gather_centred_avx2(FitPatch& q, std::uint32_t m_arg, Get get) noexcept {
  const std::uint32_t m = M != 0 ? M : m_arg;
  q.m = m;
  const Point& o = get(0u);
  const __m256 ox = _mm256_set1_ps(o.x_mm), oy = _mm256_set1_ps(o.y_mm), oz = _mm256_set1_ps(o.z_mm);
  const __m256 one = _mm256_set1_ps(1.0f), zero = _mm256_setzero_ps();
  const std::uint32_t full = m / 8, groups = (m + 7) / 8, blocks = (m + 3) / 4;
  __m128 sx = _mm_setzero_ps(), sy = sx, sz = sx;
  for (std::uint32_t g = 0; g < groups; ++g) {
    const std::uint32_t k = g * 8, last = m - 1;
    __m256 r0, r1, r2, r3;
    if (g < full) {
      r0 = row_avx2(get(k), get(k + 4)), r1 = row_avx2(get(k + 1), get(k + 5));
      r2 = row_avx2(get(k + 2), get(k + 6)), r3 = row_avx2(get(k + 3), get(k + 7));
    } else {  // the padded group: its padding lanes read the last point, then are set far away
      const auto at = [&](std::uint32_t i) { return std::min(k + i, last); };
      r0 = row_avx2(get(at(0)), get(at(4))), r1 = row_avx2(get(at(1)), get(at(5)));
      r2 = row_avx2(get(at(2)), get(at(6))), r3 = row_avx2(get(at(3)), get(at(7)));
    }
    const __m256 t0 = _mm256_unpacklo_ps(r0, r1), t1 = _mm256_unpackhi_ps(r0, r1);
    const __m256 t2 = _mm256_unpacklo_ps(r2, r3), t3 = _mm256_unpackhi_ps(r2, r3);
    __m256 x = _mm256_sub_ps(_mm256_shuffle_ps(t0, t2, 0x44), ox);
    __m256 y = _mm256_sub_ps(_mm256_shuffle_ps(t0, t2, 0xEE), oy);
    __m256 z = _mm256_sub_ps(_mm256_shuffle_ps(t1, t3, 0x44), oz);
    __m256 live = one;
    if (g >= full) {
      const __m256 lane = _mm256_setr_ps(0, 1, 2, 3, 4, 5, 6, 7);
      const __m256 in = _mm256_cmp_ps(_mm256_add_ps(lane, _mm256_set1_ps(static_cast<float>(k))),
                                      _mm256_set1_ps(static_cast<float>(m)), _CMP_LT_OQ);
      const __m256 far = _mm256_set1_ps(1e30f);  // gather's kFar
      x = _mm256_blendv_ps(far, x, in), y = _mm256_blendv_ps(far, y, in), z = _mm256_blendv_ps(far, z, in);
      live = _mm256_and_ps(in, one);
    }
    _mm256_storeu_ps(lanes(q.x, 2 * g), x);
    _mm256_storeu_ps(lanes(q.y, 2 * g), y);
    _mm256_storeu_ps(lanes(q.z, 2 * g), z);
    _mm256_storeu_ps(lanes(q.live, 2 * g), live);
  }
  for (std::size_t b = static_cast<std::size_t>(groups) * 2; b < FitPatch::kBlocks; ++b) {  // past the points: at the origin, not live
    q.x[b] = q.y[b] = q.z[b] = q.live[b] = splat(0.0f);
  }
  // The mean (a full block's product by live left out: times 1), and per lane the nearest point to
  // it, as nearest_to_mean.
  for (std::uint32_t b = 0; b < blocks; ++b) {
    if (b < m / kLanes) {
      sx = _mm_add_ps(sx, q.x[b]), sy = _mm_add_ps(sy, q.y[b]), sz = _mm_add_ps(sz, q.z[b]);
    } else {
      sx = _mm_add_ps(sx, _mm_mul_ps(q.x[b], q.live[b]));
      sy = _mm_add_ps(sy, _mm_mul_ps(q.y[b], q.live[b]));
      sz = _mm_add_ps(sz, _mm_mul_ps(q.z[b], q.live[b]));
    }
  }
  const float inv = 1.0f / static_cast<float>(m);
  const F4 sums = lane_sums(sx, sy, sz, splat(0));
  const __m256 mx = _mm256_set1_ps(sums[0] * inv), my = _mm256_set1_ps(sums[1] * inv), mz = _mm256_set1_ps(sums[2] * inv);
  __m256 best = _mm256_set1_ps(std::numeric_limits<float>::infinity()), at = zero;
  const __m256 lane = _mm256_setr_ps(0, 1, 2, 3, 4, 5, 6, 7);
  for (std::uint32_t g = 0; g < groups; ++g) {
    const __m256 dx = _mm256_sub_ps(_mm256_loadu_ps(lanes(q.x, 2 * g)), mx);
    const __m256 dy = _mm256_sub_ps(_mm256_loadu_ps(lanes(q.y, 2 * g)), my);
    const __m256 dz = _mm256_sub_ps(_mm256_loadu_ps(lanes(q.z, 2 * g)), mz);
    const __m256 d = _mm256_add_ps(_mm256_add_ps(_mm256_mul_ps(dx, dx), _mm256_mul_ps(dy, dy)), _mm256_mul_ps(dz, dz));
    const __m256 better = _mm256_cmp_ps(d, best, _CMP_LT_OQ);
    best = _mm256_blendv_ps(best, d, better);
    at = _mm256_blendv_ps(at, _mm256_add_ps(lane, _mm256_set1_ps(static_cast<float>(g * 8))), better);
  }
  const __m128 be = _mm256_castps256_ps128(best), bo = _mm256_extractf128_ps(best, 1);
  const __m128 ae = _mm256_castps256_ps128(at), ao = _mm256_extractf128_ps(at, 1);
  const __m128 odd = _mm_or_ps(_mm_cmplt_ps(bo, be), _mm_and_ps(_mm_cmpeq_ps(bo, be), _mm_cmplt_ps(ao, ae)));
  const __m128 best4 = _mm_blendv_ps(be, bo, odd), at4 = _mm_blendv_ps(ae, ao, odd);
  // Across the lanes the nearest, the lowest index on a tie: nearest_to_mean's scan (which, from
  // infinity and index 0, ends at the least distance and the least index having it; index 0 when
  // every lane is at infinity, whose indices are all 0). No lane holds a NaN or a -0.
  __m128 near = _mm_min_ps(best4, _mm_shuffle_ps(best4, best4, 0x4E));
  near = _mm_min_ps(near, _mm_shuffle_ps(near, near, 0xB1));
  __m128 first = _mm_blendv_ps(_mm_set1_ps(std::numeric_limits<float>::infinity()), at4, _mm_cmpeq_ps(best4, near));
  first = _mm_min_ps(first, _mm_shuffle_ps(first, first, 0x4E));
  first = _mm_min_ps(first, _mm_shuffle_ps(first, first, 0xB1));
  const auto centre = static_cast<std::uint32_t>(_mm_cvttss_si32(first));
  // The origin onto the centre point, as recentre.
  const __m256 cx = _mm256_set1_ps(q.x[centre / kLanes][centre % kLanes]);
  const __m256 cy = _mm256_set1_ps(q.y[centre / kLanes][centre % kLanes]);
  const __m256 cz = _mm256_set1_ps(q.z[centre / kLanes][centre % kLanes]);
  for (std::uint32_t g = 0; g < groups; ++g) {
    __m256 x = _mm256_sub_ps(_mm256_loadu_ps(lanes(q.x, 2 * g)), cx);
    __m256 y = _mm256_sub_ps(_mm256_loadu_ps(lanes(q.y, 2 * g)), cy);
    __m256 z = _mm256_sub_ps(_mm256_loadu_ps(lanes(q.z, 2 * g)), cz);
    if (g >= full) {
      const __m256 live = _mm256_loadu_ps(lanes(q.live, 2 * g));
      x = _mm256_mul_ps(x, live), y = _mm256_mul_ps(y, live), z = _mm256_mul_ps(z, live);
    }
    _mm256_storeu_ps(lanes(q.x, 2 * g), x);
    _mm256_storeu_ps(lanes(q.y, 2 * g), y);
    _mm256_storeu_ps(lanes(q.z, 2 * g), z);
  }
  return centre;
}
#endif

// The fit points of every cell of 6 to kPickTableMax points, made by the compiler (read-only data,
// 3,690 bytes): up to 30 points all of them, over 30 fit_pick(k, kFitPoints, n). A pick is one byte
// read instead of the stepping's two dozen instructions (which were most of cell_curvature's cost).
// Cells of more points (a budget of more than kPickTableMax points a cell) step them (fit_picks).
constexpr std::uint32_t kPickTableMin = 6, kPickTableMax = 128;
struct PickTable {
  std::uint8_t idx[kPickTableMax - kPickTableMin + 1][kFitPoints];
};
constexpr PickTable make_pick_table() noexcept {
  PickTable t{};
  for (std::size_t n = kPickTableMin; n <= kPickTableMax; ++n)
    for (std::size_t k = 0; k < kFitPoints && k < n; ++k)
      t.idx[n - kPickTableMin][k] = static_cast<std::uint8_t>(n <= kFitPoints ? k : fit_pick(k, kFitPoints, n));
  return t;
}
constexpr PickTable kPickTable = make_pick_table();

// Wide: cell_curvature's AVX2 build, which calls the fit's straight away.
template <bool Wide>
CellCurvature fitted(const FitPatch& q, std::uint32_t centre) noexcept {
  CellCurvature r;
  r.centre = centre;
#if SEAMSTREAM_AVX2_KERNELS
  const CurvatureResult c = Wide ? fit_centred_avx2(q) : fit_centred(q);
#else
  const CurvatureResult c = fit_centred(q);
#endif
  if (!c.valid) return r;
  r.mean_curvature = c.mean_curvature;
  r.valid = true;
  return r;
}

// gather_centred, or in the AVX2 build (Wide) gather_centred_avx2.
template <bool Wide, class Get>
[[gnu::always_inline]] inline std::uint32_t gather_centred_for(FitPatch& q, std::uint32_t m, Get get) noexcept {
#if SEAMSTREAM_AVX2_KERNELS
  if constexpr (Wide) return gather_centred_avx2<0>(q, m, get);
#endif
  return gather_centred(q, m, get);
}

#if SEAMSTREAM_AVX2_KERNELS
// kPickTable's picks for the AVX2 build as a chunk and a byte offset in it (7,380 bytes more, x86-64
// only): a pick is two table reads and the chunk's address, not the index's division and product.
struct PickOffsets {
  std::uint8_t chunk[kPickTableMax - kPickTableMin + 1][kFitPoints];
  std::uint16_t byte[kPickTableMax - kPickTableMin + 1][kFitPoints];
};
constexpr PickOffsets make_pick_offsets() noexcept {
  PickOffsets t{};
  for (std::size_t n = kPickTableMin; n <= kPickTableMax; ++n)
    for (std::size_t k = 0; k < kFitPoints; ++k) {
      const std::uint8_t i = kPickTable.idx[n - kPickTableMin][k];
      t.chunk[n - kPickTableMin][k] = static_cast<std::uint8_t>(i / window::kChunkPoints);
      t.byte[n - kPickTableMin][k] = static_cast<std::uint16_t>(i % window::kChunkPoints * sizeof(Point));
    }
  return t;
}
constexpr PickOffsets kPickOffsets = make_pick_offsets();
#endif

// cell_curvature's steps, forced inline into each of its builds (below).
template <bool Wide>
[[gnu::always_inline]] inline CellCurvature cell_curvature_body(const window::CellPoints& pts, FitPatch& q) noexcept {
  const std::uint32_t n = pts.size();
  if (n < 6) return CellCurvature{};
  // Up to kFitPoints points spread over the cell's points (stored in scan order): one from each of
  // kFitPoints equal runs, at a place that moves from run to run (fit_pick). Their mean stands for
  // the cell's gravity centre and the fit is centred on the sample point nearest it. O(30), whatever the cell holds.
  const std::uint32_t m = std::min<std::uint32_t>(n, static_cast<std::uint32_t>(kFitPoints));
  std::uint32_t k_centre;
  static_assert(kPickTableMin == 6, "cells under 6 points are not fitted");
  if (kVectorUnit && m == n) {
    // All of them, read in place (a few instructions fewer than through the table; the Cortex-M7
    // build takes them from the table, one copy of the gathering less in its flash).
    k_centre = gather_centred_for<Wide>(q, m, [&](std::uint32_t k) -> const Point& { return pts[k]; });
    return fitted<Wide>(q, k_centre);
  }
  if (n <= kPickTableMax) {
    // The cell's chunks once (at most kPickTableMax / kChunkPoints), then a pick is a table byte, a
    // chunk and an offset.
    const std::uint8_t* idx = kPickTable.idx[n - kPickTableMin];
    const Point* chunk[kPickTableMax / window::kChunkPoints];
    for (std::uint32_t c = 0; c * window::kChunkPoints < n; ++c) chunk[c] = pts.chunk(c);
#if SEAMSTREAM_AVX2_KERNELS
    if constexpr (Wide) {
      const std::uint8_t* pc = kPickOffsets.chunk[n - kPickTableMin];
      const std::uint16_t* pb = kPickOffsets.byte[n - kPickTableMin];
      k_centre = gather_centred_avx2<kFitPoints>(q, m, [&](std::uint32_t k) -> const Point& {
        return *reinterpret_cast<const Point*>(reinterpret_cast<const char*>(chunk[pc[k]]) + pb[k]);
      });
    } else
#endif
    {
      k_centre = gather_centred(q, m, [&](std::uint32_t k) -> const Point& {
        return chunk[idx[k] / window::kChunkPoints][idx[k] % window::kChunkPoints];
      });
    }
    CellCurvature r = fitted<Wide>(q, k_centre);
    r.centre = idx[k_centre];
    return r;
  }
  std::uint32_t idx[kFitPoints];
  fit_picks(m, n, idx);
  const auto get = [&](std::uint32_t k) -> const Point& { return pts[idx[k]]; };
#if SEAMSTREAM_AVX2_KERNELS
  if constexpr (Wide) k_centre = gather_centred_avx2<kFitPoints>(q, m, get);
  else
#endif
    k_centre = gather_centred(q, m, get);
  CellCurvature r = fitted<Wide>(q, k_centre);
  r.centre = idx[k_centre];
  return r;
}

#if SEAMSTREAM_AVX2_KERNELS
// The same steps built for AVX2 (core/lanes.hpp: the same operations, the same bits; the
// three-operand forms drop register copies).
[[gnu::target("avx2")]] CellCurvature cell_curvature_avx2(const window::CellPoints& pts, FitPatch& q) noexcept {
  return cell_curvature_body<true>(pts, q);
}
#endif

}  // namespace

CellCurvature cell_curvature(const window::CellPoints& pts, FitPatch& q) noexcept {
#if SEAMSTREAM_AVX2_KERNELS
  if (has_avx2()) return cell_curvature_avx2(pts, q);
#endif
  return cell_curvature_body<false>(pts, q);
}

CellCurvature points_curvature(const Point* pts, std::uint32_t n, FitPatch& q) noexcept {
  if (n < 6) return CellCurvature{};
  const std::uint32_t m = std::min<std::uint32_t>(n, static_cast<std::uint32_t>(kFitPoints));
  const std::uint32_t centre = gather_centred(q, m, [&](std::uint32_t k) -> const Point& { return pts[k]; });
  return fitted<false>(q, centre);
}

float cell_off_plane(const window::CellPoints& pts) noexcept {
  const std::uint32_t n = pts.size();
  if (n < 6) return -1.0f;
  // Relative to the first point (a cell's extent: float keeps the plate's noise), the sums of the
  // coordinates and of their products, chunk by chunk; then the moments about the mean.
  const Point& o = pts[0];
  float c[6];
  float sx, sy, sz;
  if constexpr (kVectorUnit) {
    // One point a vector (x, y, z, 0): its sums, its squares and its products with (y, z, x).
    const F4 org{o.x_mm, o.y_mm, o.z_mm, 0.0f}, zero = splat(0.0f);
    F4 s1 = zero, sq = zero, cr = zero;
    for (std::uint32_t b = 0; b * window::kChunkPoints < n; ++b) {
      const Point* p = pts.chunk(b);
      const std::uint32_t m = std::min<std::uint32_t>(window::kChunkPoints, n - b * window::kChunkPoints);
      for (std::uint32_t i = 0; i < m; ++i) {
        F4 v;
        std::memcpy(&v, &p[i].x_mm, sizeof(F4));  // x, y, z, intensity
        v = __builtin_shufflevector(v - org, zero, 0, 1, 2, 4);
        s1 += v;
        sq += v * v;
        cr += v * __builtin_shufflevector(v, v, 1, 2, 0, 3);
      }
    }
    sx = s1[0], sy = s1[1], sz = s1[2];
    c[0] = sq[0], c[3] = sq[1], c[5] = sq[2];  // xx, yy, zz
    c[1] = cr[0], c[4] = cr[1], c[2] = cr[2];  // xy, yz, zx
  } else {
    float xx = 0, xy = 0, xz = 0, yy = 0, yz = 0, zz = 0;
    sx = sy = sz = 0;
    for (std::uint32_t b = 0; b * window::kChunkPoints < n; ++b) {
      const Point* p = pts.chunk(b);
      const std::uint32_t m = std::min<std::uint32_t>(window::kChunkPoints, n - b * window::kChunkPoints);
      for (std::uint32_t i = 0; i < m; ++i) {
        const float x = p[i].x_mm - o.x_mm, y = p[i].y_mm - o.y_mm, z = p[i].z_mm - o.z_mm;
        sx += x;
        sy += y;
        sz += z;
        xx += x * x;
        xy += x * y;
        xz += x * z;
        yy += y * y;
        yz += y * z;
        zz += z * z;
      }
    }
    c[0] = xx, c[1] = xy, c[2] = xz, c[3] = yy, c[4] = yz, c[5] = zz;
  }
  const float inv = 1.0f / static_cast<float>(n);
  const float central[6] = {c[0] - sx * sx * inv, c[1] - sx * sy * inv, c[2] - sx * sz * inv,
                            c[3] - sy * sy * inv, c[4] - sy * sz * inv, c[5] - sz * sz * inv};
  return off_plane_variance(central, n);
}

}  // namespace seamstream::classify
