// Sub-cube reduction. See subcube_reducer.hpp.
#include "seamstream/reduce/subcube_reducer.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "seamstream/core/hash.hpp"

namespace seamstream::reduce {

namespace {


inline std::uint32_t sub_axis(float local, float scale, std::uint32_t m) {
  const float s = local * scale;
  if (!(s > 0.0f)) return 0;
  const std::uint32_t u = static_cast<std::uint32_t>(s);  // s > 0: truncation is floor
  return u >= m ? m - 1 : u;
}

inline void local_of(const double o[3], const Point& p, float* l) {
  l[0] = static_cast<float>(static_cast<double>(p.x_mm) - o[0]);
  l[1] = static_cast<float>(static_cast<double>(p.y_mm) - o[1]);
  l[2] = static_cast<float>(static_cast<double>(p.z_mm) - o[2]);
}

// Centre of sub-box u along one axis, the last one cut at the cell's side.
inline float box_centre(std::uint32_t u, float side, float cell) {
  const float lo = static_cast<float>(u) * side;
  return 0.5f * (lo + std::min(lo + side, cell));
}

}  // namespace

void SubCubeReducer::layout(ArenaLayout& a, std::uint32_t max_points) noexcept {
  const std::uint32_t slots = open_slots_for(max_points);
  mask_ = slots - 1;
  subs_ = a.take<SubCube>(slots);
  point_slot_ = a.take<std::uint32_t>(max_points);
}

void SubCubeReducer::init() noexcept {
  for (std::uint32_t i = 0; i <= mask_; ++i) subs_[i] = SubCube{0, 0, 0, 0, 0, 0, 0, 0};
  stamp_ = 0;
}

SubGrid SubCubeReducer::grid_of_side(const double corner[3], float cell_mm, float side_mm) noexcept {
  const float m = std::ceil(cell_mm / side_mm - 1e-4f);  // a side that divides the cell exactly stays exact
  const auto div = static_cast<std::uint32_t>(std::clamp(m, 1.0f, static_cast<float>(kMaxDivisions)));
  SubGrid g{{corner[0], corner[1], corner[2]}, cell_mm, std::max(side_mm, cell_mm / static_cast<float>(div)), div};
  return g;
}

SubGrid SubCubeReducer::grid_of_divisions(const double corner[3], float cell_mm, std::uint32_t m) noexcept {
  m = std::clamp<std::uint32_t>(m, 1u, kMaxDivisions);
  return SubGrid{{corner[0], corner[1], corner[2]}, cell_mm, cell_mm / static_cast<float>(m), m};
}

// Open addressing over (at least) twice the points a cell can hold; an entry belongs to the
// current pass when its stamp matches.
std::uint32_t SubCubeReducer::slot(std::uint32_t key, std::uint32_t stamp, std::uint32_t* used) noexcept {
  for (std::uint32_t h = static_cast<std::uint32_t>(mix64(key)) & mask_;; h = (h + 1) & mask_) {
    SubCube& s = subs_[h];
    if (s.stamp != stamp) {
      s = SubCube{0, 0, 0, 0, std::numeric_limits<float>::max(), 0, stamp, key};
      ++*used;
      return h;
    }
    if (s.key == key) return h;
  }
}

std::uint32_t SubCubeReducer::occupied(const Point* in, std::uint32_t n, const SubGrid& g) noexcept {
  if (++stamp_ == 0) {  // stamps wrapped: clear once every 2^32 passes
    for (std::uint32_t i = 0; i <= mask_; ++i) subs_[i].stamp = 0;
    stamp_ = 1;
  }
  const std::uint32_t stamp = stamp_;
  const float scale = 1.0f / g.side_mm;
  const std::uint32_t m = g.divisions;
  std::uint32_t used = 0;
  for (std::uint32_t i = 0; i < n; ++i) {
    float l[3];
    local_of(g.corner, in[i], l);
    const std::uint32_t key = (sub_axis(l[0], scale, m) << 20) | (sub_axis(l[1], scale, m) << 10) | sub_axis(l[2], scale, m);
    point_slot_[i] = slot(key, stamp, &used);
  }
  assigned_in_ = in;
  assigned_n_ = n;
  assigned_side_ = g.side_mm;
  assigned_m_ = m;
  assigned_used_ = used;
  return used;
}

SubGrid SubCubeReducer::choose(const Point* in, std::uint32_t n, const double corner[3], float cell_mm, float r) noexcept {
  const float want = std::clamp(r, 0.0f, 1.0f) * static_cast<float>(n);
  if (want <= 1.0f) return grid_of_divisions(corner, cell_mm, 1);
  float mf = std::clamp(std::round(std::sqrt(want)), 1.0f, static_cast<float>(kMaxDivisions));
  std::uint32_t best_m = 1;
  float best_err = std::numeric_limits<float>::max();
  std::uint32_t tried[5] = {0, 0, 0, 0, 0};
  for (int step = 0; step < 5; ++step) {
    const auto m = static_cast<std::uint32_t>(mf);
    bool seen = false;
    for (int k = 0; k < step; ++k) seen = seen || tried[k] == m;
    if (seen) break;
    tried[step] = m;
    const std::uint32_t occ = occupied(in, n, grid_of_divisions(corner, cell_mm, m));
    const float err = std::fabs(static_cast<float>(occ) - want);
    if (err < best_err) {
      best_err = err;
      best_m = m;
    }
    if (err <= 0.05f * want) break;
    float next = mf * std::sqrt(want / static_cast<float>(occ));
    if (std::fabs(next - mf) < 1.0f) next = static_cast<float>(occ) < want ? mf + 1.0f : mf - 1.0f;
    mf = std::clamp(std::round(next), 1.0f, static_cast<float>(kMaxDivisions));
  }
  return grid_of_divisions(corner, cell_mm, best_m);
}

std::uint32_t SubCubeReducer::reduce(const Point* in, std::uint32_t n, const SubGrid& g, SubPick pick, Point* out) noexcept {
  const bool fresh = assigned_in_ == in && assigned_n_ == n && assigned_side_ == g.side_mm && assigned_m_ == g.divisions;
  const std::uint32_t used = fresh ? assigned_used_ : occupied(in, n, g);
  assigned_in_ = nullptr;
  if (pick == SubPick::kGravity) {
    for (std::uint32_t i = 0; i < n; ++i) {
      float l[3];
      local_of(g.corner, in[i], l);
      SubCube& s = subs_[point_slot_[i]];
      s.sx += l[0];
      s.sy += l[1];
      s.sz += l[2];
      ++s.count;
    }
  }
  for (std::uint32_t i = 0; i < n; ++i) {
    float l[3];
    local_of(g.corner, in[i], l);
    SubCube& s = subs_[point_slot_[i]];
    float cx, cy, cz;
    if (pick == SubPick::kBoxCentre) {
      cx = box_centre(s.key >> 20, g.side_mm, g.cell_mm);
      cy = box_centre((s.key >> 10) & 1023u, g.side_mm, g.cell_mm);
      cz = box_centre(s.key & 1023u, g.side_mm, g.cell_mm);
    } else {
      const float inv = 1.0f / static_cast<float>(s.count);
      cx = s.sx * inv;
      cy = s.sy * inv;
      cz = s.sz * inv;
    }
    const float dx = l[0] - cx, dy = l[1] - cy, dz = l[2] - cz;
    const float d = dx * dx + dy * dy + dz * dz;
    if (d < s.best) {
      s.best = d;
      s.best_i = i;
    }
  }
  // Emit in input order: a point is kept when it is its sub-cube's best.
  std::uint32_t kept = 0;
  for (std::uint32_t i = 0; i < n && kept < used; ++i) {
    if (subs_[point_slot_[i]].best_i == i) out[kept++] = in[i];
  }
  return kept;
}

}  // namespace seamstream::reduce
