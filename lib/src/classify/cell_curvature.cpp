// A cell's mean curvature. See cell_curvature.hpp.
#include "seamstream/classify/cell_curvature.hpp"

#include <algorithm>
#include <limits>

#include "seamstream/classify/curvature.hpp"
#include "seamstream/core/lanes.hpp"

namespace seamstream::classify {

namespace {

// Gathers point `idx(k)` for k < m into the patch relative to the first of them, finds the one
// nearest the patch's mean (its index k: the first such on ties) and moves the patch's origin onto
// it. The padding lanes sit far away while the nearest is sought and end at the origin.
template <class Get>
std::uint32_t gather_centred(FitPatch& q, std::uint32_t m, Get get) noexcept {
  q.m = m;
  const Point& o = get(0u);
  const float ox = o.x_mm, oy = o.y_mm, oz = o.z_mm;
  constexpr float kFar = 1e30f;
  for (std::size_t b = 0; b < FitPatch::kBlocks; ++b) {
    for (int l = 0; l < kLanes; ++l) {
      const auto k = static_cast<std::uint32_t>(b * kLanes + static_cast<std::size_t>(l));
      if (k >= m) {
        q.x[b][l] = q.y[b][l] = q.z[b][l] = kFar;
        q.live[b][l] = 0.0f;
        continue;
      }
      const Point& p = get(k);
      q.x[b][l] = p.x_mm - ox;
      q.y[b][l] = p.y_mm - oy;
      q.z[b][l] = p.z_mm - oz;
      q.live[b][l] = 1.0f;
    }
  }
  const std::size_t blocks = q.blocks();
  F4 sx = splat(0), sy = splat(0), sz = splat(0);
  for (std::size_t b = 0; b < blocks; ++b) {
    sx += q.x[b] * q.live[b];
    sy += q.y[b] * q.live[b];
    sz += q.z[b] * q.live[b];
  }
  const float inv = 1.0f / static_cast<float>(m);
  const F4 mx = splat(lane_sum(sx) * inv), my = splat(lane_sum(sy) * inv), mz = splat(lane_sum(sz) * inv);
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
  const float cx = q.x[centre / kLanes][centre % kLanes], cy = q.y[centre / kLanes][centre % kLanes],
              cz = q.z[centre / kLanes][centre % kLanes];
  for (std::size_t b = 0; b < FitPatch::kBlocks; ++b) {
    q.x[b] = (q.x[b] - cx) * q.live[b];
    q.y[b] = (q.y[b] - cy) * q.live[b];
    q.z[b] = (q.z[b] - cz) * q.live[b];
  }
  return centre;
}

CellCurvature fitted(const FitPatch& q, std::uint32_t centre) noexcept {
  CellCurvature r;
  r.centre = centre;
  const CurvatureResult c = fit_centred(q);
  if (!c.valid) return r;
  r.mean_curvature = c.mean_curvature;
  r.valid = true;
  return r;
}

}  // namespace

CellCurvature cell_curvature(const window::CellPoints& pts, FitPatch& q) noexcept {
  const std::uint32_t n = pts.size();
  if (n < 6) return CellCurvature{};
  // Up to kFitPoints points spread evenly over the cell's points (which are stored in scan order,
  // so evenly over its scanlines); their mean stands for the cell's gravity centre and the fit is
  // centred on the sample point nearest it. O(30), whatever the cell holds.
  const std::uint32_t m = std::min<std::uint32_t>(n, static_cast<std::uint32_t>(kFitPoints));
  std::uint32_t k_centre;
  if (m == n) {
    k_centre = gather_centred(q, m, [&](std::uint32_t k) -> const Point& { return pts[k]; });
    return fitted(q, k_centre);
  }
  std::uint32_t idx[kFitPoints];
  fit_picks(m, n, idx);
  k_centre = gather_centred(q, m, [&](std::uint32_t k) -> const Point& { return pts[idx[k]]; });
  CellCurvature r = fitted(q, k_centre);
  r.centre = idx[k_centre];
  return r;
}

CellCurvature points_curvature(const Point* pts, std::uint32_t n, FitPatch& q) noexcept {
  if (n < 6) return CellCurvature{};
  const std::uint32_t m = std::min<std::uint32_t>(n, static_cast<std::uint32_t>(kFitPoints));
  const std::uint32_t centre = gather_centred(q, m, [&](std::uint32_t k) -> const Point& { return pts[k]; });
  return fitted(q, centre);
}

}  // namespace seamstream::classify
