// Stratified sampling of a flat cell: the cell's points are spread over a grid of m_u x m_v
// rectangles across the two widest axes of their bounding box, and each occupied rectangle keeps
// the original point nearest a random spot in its middle half (jittered strata: seeded, so another
// seed samples differently). A cell asked for one point is a 1 x 1 grid: it keeps the point nearest
// a spot in the middle half of its points' extent. That departs from "the point nearest the gravity
// centre": on a partly covered or skewed cell the gravity centre leans to the dense side and leaves
// the far side farther from a kept point than it need be (on one scan of the range test the surface
// error's maximum went from 2.16x to 1.70x the bounding-box method's). No cell that received points
// keeps none (unless the floor is off). The count's rounding carries over to the next cell, so the
// kept count tracks the rate over many small cells. Along the travel axis the strata cover the
// scanlines' bands, half a step beyond the outer lines (set_travel), so their rows fall on lines;
// when two or more strata more than asked for are empty (the points cover part of their box) the
// cell is stratified once more, finer by as many as were empty. With set_point_area (the octree
// method under a target) a cell keeps points by area as well as by count, a strip by its length,
// and a cell as thick as its strata are wide is stratified in layers along its thickness too;
// across the lines too the strata cover each row's band, one of the cell's own spacings wide.
//
// This replaces paper 000's plain random sampling in flat cells: random draws leave holes of a
// cell or more on the flat plate when the rate is low; strata cannot.
#pragma once

#include <cstdint>

#include "seamstream/core/arena.hpp"
#include "seamstream/core/rng.hpp"
#include "seamstream/core/types.hpp"

namespace seamstream::reduce {

class StratifiedSampler {
 public:
  void layout(ArenaLayout& a, std::uint32_t max_points) noexcept;
  void seed(std::uint64_t s) noexcept { rng_ = Rng(s ^ 0x57A7F1EDull); }
  /// true (default): a cell asked for no point keeps one anyway (counted in floor_cells).
  void set_floor(bool on) noexcept { floor_ = on; }

  /// Keeps about r n points of in[0, n) (at least one when n > 0) into out, in input order.
  /// A pass over the points for their box, and one over every second point for the strata (over
  /// the rest too when a stratum is left empty; and the strata once more, finer, when two or more
  /// are left empty). No hashing. Returns how many.
  /// r_area (set_point_area only; negative: r): the rate the area and length rule keep by, when
  /// the count is asked at another (a dense cell asked for fewer points by count than the plate's
  /// density keeps by area).
  std::uint32_t sample(const Point* in, std::uint32_t n, float r, Point* out, float r_area = -1.0f) noexcept;

  /// The travel axis and the scanlines' step along it (0: points not on lines): the strata cover
  /// half a step more than the points' box at each end along that axis (their lines' bands).
  void set_travel(unsigned axis, float step_mm) noexcept {
    travel_ = axis < 3 ? axis : 0u;
    travel_pad_ = step_mm > 0.0f ? step_mm : 0.0f;
  }

  /// The area a point stands for at the scan's nominal density (line spacing x travel step, mm^2;
  /// 0: off, the default). When set, a cell keeps at least r x (its strata's area / this) points:
  /// a patch seen sparser than the nominal density (a face seen at a grazing angle, a plate's end
  /// face) keeps as many points an area as the plate, not as many a point (kept points at most about
  /// one flat stratum apart wherever points are).
  void set_point_area(float mm2) noexcept { point_area_ = mm2 > 0.0f ? mm2 : 0.0f; }

  /// Cells that kept one point only because no cell keeps none (the floor), since start.
  std::uint64_t floor_cells() const noexcept { return floor_cells_; }

 private:
  struct Stratum {
    float cu, cv, cw;  // the spot the stratum keeps the point nearest to (cw: layered grids only)
    float best;        // after the spot: the spot and best are one 16-byte load (assign_lanes)
    std::uint32_t index;  // the nearest point so far; the cell's n while none (emit)
  };
  struct Grid {
    float u0, v0, w0, su, sv, sw;
    std::uint32_t mu, mv, mw;  // mw: layers along the thickness (1: none)
  };
  // The strata's frame: the two axes across the patch (thin: the third, its thickness; see
  // thin_axis in the .cpp), the box's corner and extents along them.
  struct Patch {
    unsigned thin;
    float u0, v0, w0, eu, ev, ew;
  };
  template <float Point::*U, float Point::*V, float Point::*W, bool Layered>
  void assign(const Point* in, std::uint32_t n, std::uint32_t first, std::uint32_t step, const Grid& g) noexcept;
  // assign() on a vector unit (SSE2, NEON): the axes in lanes; the same strata, bit for bit.
  template <float Point::*U, float Point::*V, float Point::*W, bool Layered>
  void assign_lanes(const Point* in, std::uint32_t n, std::uint32_t first, std::uint32_t step, const Grid& g) noexcept;
  // assign() over the two axes other than `thin`.
  void pass(const Point* in, std::uint32_t n, unsigned thin, std::uint32_t first, std::uint32_t step, const Grid& g) noexcept;
  void pass_body(const Point* in, std::uint32_t n, unsigned thin, std::uint32_t first, std::uint32_t step,
                 const Grid& g) noexcept;
  // pass() built for AVX2 (x86-64; chosen at run time where the CPU has it, core/lanes.hpp).
  void pass_avx2(const Point* in, std::uint32_t n, unsigned thin, std::uint32_t first, std::uint32_t step,
                 const Grid& g) noexcept;
  // Strata [0, cells) that hold a point.
  std::uint32_t filled(std::uint32_t cells) const noexcept;
  // About `want` strata (m_u x m_v, shaped like the patch; *cells of them), each point of in[0, n)
  // to its own (every second point first when they average 8 or more, the rest only when a
  // stratum is left empty). Returns how many hold a point.
  std::uint32_t stratify(const Point* in, std::uint32_t n, const Patch& p, std::uint32_t want, std::uint32_t* cells) noexcept;

  // The points the strata [0, cells) hold, in input order, into out; returns how many.
  std::uint32_t emit(const Point* in, std::uint32_t n, std::uint32_t cells, Point* out) noexcept;
  // Every point kept (asked for n or more); the carry from `want`.
  std::uint32_t keep_all(const Point* in, std::uint32_t n, float want, Point* out) noexcept;

  Stratum* strata_ = nullptr;
  std::uint64_t* bits_ = nullptr;
  std::uint32_t cap_ = 0;
  float carry_ = 0.0f;
  float travel_pad_ = 0.0f;
  float point_area_ = 0.0f;
  unsigned travel_ = 0;
  std::uint64_t floor_cells_ = 0;
  Rng rng_{1};
  bool floor_ = true;
};

}  // namespace seamstream::reduce
