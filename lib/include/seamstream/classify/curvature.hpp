// Mean curvature of a small patch by a least-squares quadric in the patch's own PCA frame
// (paper 000, Section 4.1, with the standard mean curvature of a graph surface in place of the
// garbled Eq. 10).
#pragma once

#include <cstddef>
#include <cstdint>

#include "seamstream/core/lanes.hpp"
#include "seamstream/core/types.hpp"

namespace seamstream {

struct CurvatureResult {
  float mean_curvature = 0.0f;  ///< |H| at the centre point, 1/length unit; 0 when !valid
  /// The larger principal curvature's magnitude, |H| + sqrt(H^2 - K) (K the Gaussian curvature):
  /// paper 002's valley-ridge measure. 0 when !valid.
  float max_curvature = 0.0f;
  float normal[3] = {0, 0, 1};  ///< unit normal of the PCA frame (smallest-variance axis)
  bool valid = false;           ///< false when fewer than 6 points or a degenerate fit
};

/// Largest number of points a fit uses (the paper's 30).
inline constexpr std::size_t kFitPoints = 30;

/// Up to kFitPoints points in four-lane structure of arrays (core/lanes.hpp), the form the fit
/// works in. Lanes past m are padding: live 0, coordinates 0.
struct FitPatch {
  static constexpr std::size_t kBlocks = (kFitPoints + kLanes - 1) / kLanes;
  F4 x[kBlocks], y[kBlocks], z[kBlocks], live[kBlocks];
  std::size_t m = 0;
  std::size_t blocks() const noexcept { return (m + kLanes - 1) / kLanes; }
};

/// The fit of fit_mean_curvature over a patch whose coordinates are already relative to the
/// centre point (which is one of the patch's points).
CurvatureResult fit_centred(const FitPatch& q) noexcept;

/// Mean squared distance of m points from their PCA plane (the plane of fit_centred), from their
/// second moments about their mean (xx, xy, xz, yy, yz, zz: sums, not yet divided by m); -1 when
/// the points are collinear or the moments not finite. O(1).
float off_plane_variance(const float central[6], std::size_t m) noexcept;

/// off_plane_variance of a patch's points (the points fit_centred fits). O(kFitPoints).
float patch_off_plane(const FitPatch& q) noexcept;

/// The fit points: [0, n) cut into m equal runs of indices, and from run k the point at fraction
/// u_k of it, where u_k = frac(1/2 + k / golden ratio) (a Kronecker sequence, in 16-bit fixed point).
/// The cell's points are stored scanline after scanline, so a run is a piece of a line or a few
/// lines; a fixed fraction (the runs' middles) picks the same place on every line whenever a run is
/// as long as a line, and the fit then sees one line of points along the travel, a degenerate
/// patch (on one scan of the range a 3 mm cell of 9-point lines read 44% of the cells as steep).
/// The sequence moves each pick to another place in its run, so the picks cover the cell whatever
/// the line length. Increasing, and within [0, n) for m <= n.
inline constexpr std::uint32_t kFitPickStart = 0x8000u;  // u_0 = 1/2
inline constexpr std::uint32_t kFitPickStep = 40503u;    // 2^16 / golden ratio, rounded
constexpr std::size_t fit_pick(std::size_t k, std::size_t m, std::size_t n) noexcept {
  const std::uint64_t run = n / m, u = (kFitPickStart + k * kFitPickStep) & 0xFFFFu;
  return k * n / m + static_cast<std::size_t>((u * run) >> 16);
}

/// fit_pick(k, m, n) for every k < m into idx[0, m), stepped exactly: the run starts' quotient and
/// remainder by m advance by those of n, so no division a pick. m <= n.
inline void fit_picks(std::uint32_t m, std::uint32_t n, std::uint32_t* idx) noexcept {
  if (m == 0) return;
  const std::uint32_t run = n / m, dr = n % m;
  std::uint32_t q = 0, r = 0, u = kFitPickStart;
  for (std::uint32_t k = 0; k < m; ++k) {
    const std::uint64_t offset = (static_cast<std::uint64_t>(u) * run) >> 16;  // < run
    idx[k] = q + static_cast<std::uint32_t>(offset);
    u = (u + kFitPickStep) & 0xFFFFu;
    q += run;
    r += dr;
    if (r >= m) {
      r -= m;
      ++q;
    }
  }
}

/// Fits w = a u^2 + b uv + c v^2 + d u + e v + f over the points in the PCA frame centred on
/// pts[centre], and returns |H| of that graph surface at (0, 0):
///   H = ((1 + fv^2) fuu - 2 fu fv fuv + (1 + fu^2) fvv) / (2 (1 + fu^2 + fv^2)^(3/2)).
/// Uses at most kFitPoints points, fit_pick's over [0, n) (the centre always among them).
/// Cost: O(min(n, 30)) plus a fixed 3x3 eigen-decomposition and a 6x6 solve. No allocation.
CurvatureResult fit_mean_curvature(const Point* pts, std::size_t n, std::size_t centre) noexcept;

}  // namespace seamstream
