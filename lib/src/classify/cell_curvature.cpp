// A cell's mean curvature. See cell_curvature.hpp.
#include "seamstream/classify/cell_curvature.hpp"

#include <algorithm>
#include <cstring>
#include <limits>

#include "seamstream/classify/curvature.hpp"
#include "seamstream/core/lanes.hpp"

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

CellCurvature fitted(const FitPatch& q, std::uint32_t centre) noexcept {
  CellCurvature r;
  r.centre = centre;
  const CurvatureResult c = fit_centred(q);
  if (!c.valid) return r;
  r.mean_curvature = c.mean_curvature;
  r.valid = true;
  return r;
}

// cell_curvature's steps, forced inline into each of its builds (below).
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
    k_centre = gather_centred(q, m, [&](std::uint32_t k) -> const Point& { return pts[k]; });
    return fitted(q, k_centre);
  }
  if (n <= kPickTableMax) {
    // The cell's chunks once (at most kPickTableMax / kChunkPoints), then a pick is a table byte, a
    // chunk and an offset.
    const std::uint8_t* idx = kPickTable.idx[n - kPickTableMin];
    const Point* chunk[kPickTableMax / window::kChunkPoints];
    for (std::uint32_t c = 0; c * window::kChunkPoints < n; ++c) chunk[c] = pts.chunk(c);
    k_centre = gather_centred(q, m, [&](std::uint32_t k) -> const Point& {
      return chunk[idx[k] / window::kChunkPoints][idx[k] % window::kChunkPoints];
    });
    CellCurvature r = fitted(q, k_centre);
    r.centre = idx[k_centre];
    return r;
  }
  std::uint32_t idx[kFitPoints];
  fit_picks(m, n, idx);
  k_centre = gather_centred(q, m, [&](std::uint32_t k) -> const Point& { return pts[idx[k]]; });
  CellCurvature r = fitted(q, k_centre);
  r.centre = idx[k_centre];
  return r;
}

#if SEAMSTREAM_AVX2_KERNELS
// The same steps built for AVX2 (core/lanes.hpp: the same operations, the same bits; the
// three-operand forms drop register copies).
[[gnu::target("avx2")]] CellCurvature cell_curvature_avx2(const window::CellPoints& pts, FitPatch& q) noexcept {
  return cell_curvature_body(pts, q);
}
#endif

}  // namespace

CellCurvature cell_curvature(const window::CellPoints& pts, FitPatch& q) noexcept {
#if SEAMSTREAM_AVX2_KERNELS
  if (has_avx2()) return cell_curvature_avx2(pts, q);
#endif
  return cell_curvature_body(pts, q);
}

CellCurvature points_curvature(const Point* pts, std::uint32_t n, FitPatch& q) noexcept {
  if (n < 6) return CellCurvature{};
  const std::uint32_t m = std::min<std::uint32_t>(n, static_cast<std::uint32_t>(kFitPoints));
  const std::uint32_t centre = gather_centred(q, m, [&](std::uint32_t k) -> const Point& { return pts[k]; });
  return fitted(q, centre);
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
