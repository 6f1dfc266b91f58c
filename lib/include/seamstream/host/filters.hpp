// Whole-cloud filters of paper 003's pipeline (issue #13), host side: pass-through, statistical
// outlier removal and the voxel grid, plain and improved (the original point nearest each voxel's
// centroid). Each follows PCL 1.13's definition closely enough that it keeps the same number of
// points as PCL's filter with the same parameters (a test checks it against PCL where PCL is
// installed); docs/filters.md says where and why anything differs. The stream forms, for the
// scanner, are in filter/ (fixed memory, the scan grid for neighbours).
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "seamstream/core/types.hpp"

namespace seamstream::filters {

/// Keeps the points whose coordinate on `axis` (0 x, 1 y, 2 z) lies in [lo, hi], both ends
/// included (PCL's PassThrough).
struct Limit {
  unsigned axis = 0;
  float lo = 0, hi = 0;
};

struct Counts {
  std::size_t in = 0, out = 0;
  std::size_t nonfinite = 0;      ///< NaN or infinite coordinates: never kept
  std::size_t outside = 0;        ///< outside a pass-through limit
  std::size_t outliers = 0;       ///< statistical outliers
  std::size_t merged = 0;         ///< points a voxel grid represents by another
  bool balanced() const { return in == out + nonfinite + outside + outliers + merged; }
};

/// Pass-through on every limit at once; NaN points are dropped (counted).
std::vector<Point> pass_through(const std::vector<Point>& in, const std::vector<Limit>& limits, Counts* c);

/// Statistical outlier removal (PCL's StatisticalOutlierRemoval): each point's mean distance to its
/// k nearest neighbours (itself not counted; an exact k-d tree search, nanoflann); a point is an
/// outlier when that mean is above mean + mult x the standard deviation of all the means. The
/// threshold is returned in *threshold. False with *err when the cloud has no more than k finite
/// points.
bool statistical_outliers(const std::vector<Point>& in, unsigned k, double mult, std::vector<Point>* out, Counts* c,
                          double* threshold, std::string* err);

/// The voxel grid of side `leaf` (PCL's VoxelGrid: voxel indices floor(x / leaf) in float, as PCL
/// computes them): one point a voxel, the centroid of its points, or with `nearest` the original
/// point nearest the centroid (paper 003's improved voxel grid). False with *err when the grid
/// would have more than 2^31 voxels (PCL then returns the input unfiltered, with a warning).
bool voxel_grid(const std::vector<Point>& in, float leaf, bool nearest, std::vector<Point>* out, Counts* c,
                std::string* err);

}  // namespace seamstream::filters
