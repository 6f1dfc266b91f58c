// Quality metrics of a reduction (host-side tooling: allocates, not for firmware).
//  - reduction rate = remaining / total (paper 000, Section 5)
//  - weld-zone retention = weld-zone points remaining / weld-zone points in the input (paper 000)
//  - geometric error: max, mean and RMS distance from each input point to its nearest kept point
//    (paper 002, error tables)
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "seamstream/core/types.hpp"

namespace seamstream {

struct GeometricError {
  double max_mm = 0, mean_mm = 0, rms_mm = 0;
  std::size_t points = 0;
};

/// Nearest-neighbour distances from every finite point of `input` to `kept` (exact: the brute force's
/// distances and sums, GeometricError.GridSearchEqualsBruteForce), with a uniform grid over `kept` and
/// the input taken cell by cell. O(|input| log |input| + |kept| log |kept|) on a surface.
GeometricError geometric_error(const std::vector<Point>& input, const std::vector<Point>& kept);

struct Retention {
  std::size_t in = 0, kept = 0;
  double rate() const { return in ? static_cast<double>(kept) / static_cast<double>(in) : 0.0; }
};

}  // namespace seamstream
