// Sub-cube reduction of one cell: the cell is divided into sub-cubes of side s, and each occupied
// sub-cube keeps one original point: the one nearest its mean (paper 000's regional gravity
// centre, Eqs. 12-13) or nearest its geometric centre (the Table 2 bounding-box method).
#pragma once

#include <cstdint>

#include "seamstream/core/arena.hpp"
#include "seamstream/core/types.hpp"

namespace seamstream::reduce {

/// Which point a sub-cube keeps.
enum class SubPick : std::uint8_t { kGravity = 0, kBoxCentre };

/// The sub-cube grid of one cell: its corner, the cell side, the sub-cube side and the number of
/// divisions per axis (ceil(cell / side): the last sub-cube is cut at the cell's side).
struct SubGrid {
  double corner[3];
  float cell_mm;
  float side_mm;
  std::uint32_t divisions;
};

class SubCubeReducer {
 public:
  static constexpr std::uint32_t kMaxDivisions = 1023;

  void layout(ArenaLayout& a, std::uint32_t max_points) noexcept;
  void init() noexcept;

  /// The grid of side `side_mm` (divisions = ceil(cell / side), at most kMaxDivisions).
  static SubGrid grid_of_side(const double corner[3], float cell_mm, float side_mm) noexcept;
  /// The grid of m equal divisions.
  static SubGrid grid_of_divisions(const double corner[3], float cell_mm, std::uint32_t m) noexcept;

  /// Divisions whose occupied sub-cubes come closest to r n kept points. A surface fills about
  /// m^2 sub-cubes, so each step rescales m by sqrt(want / occupied); at most 5 passes over the
  /// points. The last pass stays assigned, so reduce() on the grid it returns skips one pass.
  SubGrid choose(const Point* in, std::uint32_t n, const double corner[3], float cell_mm, float r) noexcept;

  /// Keeps one point per occupied sub-cube of in[0, n), in input order; returns how many. O(n).
  std::uint32_t reduce(const Point* in, std::uint32_t n, const SubGrid& g, SubPick pick, Point* out) noexcept;

  /// Occupied sub-cubes of the grid (assigns the points). O(n).
  std::uint32_t occupied(const Point* in, std::uint32_t n, const SubGrid& g) noexcept;

 private:
  struct SubCube {
    float sx, sy, sz;
    std::uint32_t count;
    float best;
    std::uint32_t best_i;
    std::uint32_t stamp;
    std::uint32_t key;
  };
  std::uint32_t slot(std::uint32_t key, std::uint32_t stamp, std::uint32_t* used) noexcept;
  // choose() and reduce(), and their builds for AVX2 (x86-64, chosen at run time: core/lanes.hpp).
  SubGrid choose_steps(const Point* in, std::uint32_t n, const double corner[3], float cell_mm, float r) noexcept;
  std::uint32_t reduce_steps(const Point* in, std::uint32_t n, const SubGrid& g, SubPick pick, Point* out) noexcept;
  SubGrid choose_avx2(const Point* in, std::uint32_t n, const double corner[3], float cell_mm, float r) noexcept;
  std::uint32_t reduce_avx2(const Point* in, std::uint32_t n, const SubGrid& g, SubPick pick, Point* out) noexcept;
  void localise(const Point* in, std::uint32_t n, const double corner[3]) noexcept;
  std::uint32_t assign(std::uint32_t n, const SubGrid& g) noexcept;
  void direct_slots(std::uint32_t n, float scale, std::uint32_t m) noexcept;

  SubCube* subs_ = nullptr;
  std::uint32_t mask_ = 0;
  std::uint32_t* point_slot_ = nullptr;
  std::uint32_t stamp_ = 0;
  float* local_ = nullptr;  // x, y, z relative to the cell's corner, cap_ floats each
  std::uint32_t cap_ = 0;
  const Point* local_in_ = nullptr;  // whose coordinates local_ holds (cleared by reduce())
  std::uint32_t local_n_ = 0;
  // The last assignment still in point_slot_: its grid and the occupied count.
  bool assigned_ = false;
  bool assigned_keyed_ = false;  // its sub-cubes hold their keys (not so in the direct vector pass)
  static constexpr std::uint32_t kNoKey = 0xFFFFFFFFu;
  std::uint32_t assigned_n_ = 0, assigned_used_ = 0;
  float assigned_side_ = 0.0f;
  std::uint32_t assigned_m_ = 0;
};

}  // namespace seamstream::reduce
