// A cell's mean curvature: the quadric fit of curvature.hpp over up to 30 points spread over the
// cell, centred on the one of them nearest their gravity centre (paper 000, Section 4.1, which
// centres on the point nearest the cell's gravity centre: the sample's mean stands for it, so the
// cost does not grow with the points a cell holds).
#pragma once

#include <cstdint>

#include "seamstream/classify/curvature.hpp"
#include "seamstream/window/cell_window.hpp"

namespace seamstream::classify {

struct CellCurvature {
  float mean_curvature = 0.0f;  ///< |H|; 0 when not valid
  std::uint32_t centre = 0;     ///< index of the point nearest the gravity centre
  bool valid = false;           ///< false: fewer than 6 points or a degenerate fit (a sparse cell)
};

/// Reads up to 30 points in place. O(1) in the points the cell holds: a fixed-size fit. The patch
/// is the caller's scratch (512 bytes: off the stack, which matters on a microcontroller).
CellCurvature cell_curvature(const window::CellPoints& pts, FitPatch& patch) noexcept;

/// The same for up to kFitPoints contiguous points (a gathered neighbourhood). O(1).
CellCurvature points_curvature(const Point* pts, std::uint32_t n, FitPatch& patch) noexcept;

/// The plane screen of a cell predicted flat (Config::flat_stream): the mean squared distance of
/// all its stored points from their PCA plane (mm^2), from their running moments; -1 for fewer
/// than 6 points or collinear ones. O(n), about 20 instructions a point and no fit.
float cell_off_plane(const window::CellPoints& pts) noexcept;

}  // namespace seamstream::classify
