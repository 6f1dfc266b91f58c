// A cell's mean curvature. See cell_curvature.hpp.
#include "seamstream/classify/cell_curvature.hpp"

#include <algorithm>
#include <limits>

#include "seamstream/classify/curvature.hpp"

namespace seamstream::classify {

// Gravity centre of the points (summed relative to the first one: absolute coordinates of a long
// scan would cost precision), then the index of the original point nearest it (branch-free select).
std::uint32_t nearest_to_centroid(const Point* pts, std::uint32_t n) noexcept {
  if (n == 0) return 0;
  const float ox = pts[0].x_mm, oy = pts[0].y_mm, oz = pts[0].z_mm;
  float mx = 0, my = 0, mz = 0;
  for (std::uint32_t i = 0; i < n; ++i) {
    mx += pts[i].x_mm - ox;
    my += pts[i].y_mm - oy;
    mz += pts[i].z_mm - oz;
  }
  const float inv = 1.0f / static_cast<float>(n);
  mx = mx * inv + ox;
  my = my * inv + oy;
  mz = mz * inv + oz;
  std::uint32_t best = 0;
  float bd = std::numeric_limits<float>::max();
  for (std::uint32_t i = 0; i < n; ++i) {
    const float dx = pts[i].x_mm - mx, dy = pts[i].y_mm - my, dz = pts[i].z_mm - mz;
    const float d = dx * dx + dy * dy + dz * dz;
    const bool better = d < bd;
    bd = better ? d : bd;
    best = better ? i : best;
  }
  return best;
}

CellCurvature cell_curvature(const window::CellPoints& pts) noexcept {
  CellCurvature r;
  const std::uint32_t n = pts.size();
  if (n < 6) return r;
  // Up to kFitPoints points spread evenly over the cell's points (which are stored in scan order,
  // so evenly over its scanlines); their mean stands for the cell's gravity centre and the fit is
  // centred on the sample point nearest it. O(30), whatever the cell holds.
  Point fit[kFitPoints];
  const std::uint32_t m = std::min<std::uint32_t>(n, static_cast<std::uint32_t>(kFitPoints));
  for (std::uint32_t k = 0; k < m; ++k) fit[k] = pts[m == n ? k : static_cast<std::uint32_t>(fit_pick(k, m, n))];
  const std::uint32_t centre = nearest_to_centroid(fit, m);
  r.centre = m == n ? centre : static_cast<std::uint32_t>(fit_pick(centre, m, n));
  const CurvatureResult c = fit_mean_curvature(fit, m, centre);
  if (!c.valid) return r;
  r.mean_curvature = c.mean_curvature;
  r.valid = true;
  return r;
}

CellCurvature points_curvature(const Point* pts, std::uint32_t n) noexcept {
  CellCurvature r;
  if (n < 6) return r;
  const std::uint32_t m = std::min<std::uint32_t>(n, static_cast<std::uint32_t>(kFitPoints));
  const std::uint32_t centre = nearest_to_centroid(pts, m);
  r.centre = centre;
  const CurvatureResult c = fit_mean_curvature(pts, m, centre);
  if (!c.valid) return r;
  r.mean_curvature = c.mean_curvature;
  r.valid = true;
  return r;
}

}  // namespace seamstream::classify
