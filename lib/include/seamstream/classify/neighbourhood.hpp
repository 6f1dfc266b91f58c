// The neighbourhood of a cell too sparse for a fit of its own: the points of the cell and its live
// 26 neighbours nearest the cell's gravity centre, as paper 000 takes a point's curvature from its
// k nearest neighbours. At the paper's density (1.8 mm spacing) a 4 mm cell holds about five points,
// too few for a quadric; with its neighbours it has the 30 a fit wants.
#pragma once

#include <cstdint>

#include "seamstream/core/types.hpp"
#include "seamstream/window/cell_window.hpp"

namespace seamstream::classify {

/// Cells with fewer stored points than this are fitted over their neighbourhood, on a scan whose
/// cells hold under twice as many on average (the Simplifier decides).
inline constexpr std::uint32_t kOwnFitPoints = 12;

/// Writes the (at most max) points of cell `id` and its live neighbours nearest the cell's centroid
/// to out; returns how many. Neighbours already reduced are not in the window and are skipped.
/// O(points in the 27 cells x max).
std::uint32_t gather_neighbourhood(window::CellWindow& win, std::uint32_t id, Point* out, std::uint32_t max) noexcept;

}  // namespace seamstream::classify
