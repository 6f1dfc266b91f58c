// A sparse cell's neighbourhood. See neighbourhood.hpp.
#include "seamstream/classify/neighbourhood.hpp"

#include "seamstream/classify/nearest_k.hpp"

namespace seamstream::classify {

std::uint32_t gather_neighbourhood(window::CellWindow& win, std::uint32_t id, Point* out, std::uint32_t max) noexcept {
  if (max == 0) return 0;
  const window::Cell c = win.cell(id);
  float cx = 0, cy = 0, cz = 0;
  {
    const window::CellPoints own = win.points(id);
    for (std::uint32_t i = 0; i < own.size(); ++i) {
      cx += own[i].x_mm;
      cy += own[i].y_mm;
      cz += own[i].z_mm;
    }
    const float inv = own.size() != 0 ? 1.0f / static_cast<float>(own.size()) : 0.0f;
    cx *= inv;
    cy *= inv;
    cz *= inv;
  }
  // The max nearest so far.
  NearestK<64> near(max);
  for (int di = -1; di <= 1; ++di)
    for (int dj = -1; dj <= 1; ++dj)
      for (int dk = -1; dk <= 1; ++dk) {
        const std::int64_t nj = c.cj + dj, nk = c.ck + dk;
        if (nj < 0 || nk < 0 || nj >= win.cross_cells(0) || nk >= win.cross_cells(1)) continue;
        const std::uint32_t nb =
            (di == 0 && dj == 0 && dk == 0)
                ? id
                : win.find(c.ti + di, nj, nk);
        if (nb == window::kNone) continue;
        const window::CellPoints v = win.points(nb);
        for (std::uint32_t i = 0; i < v.size(); ++i) {
          const Point& p = v[i];
          const float dx = p.x_mm - cx, dy = p.y_mm - cy, dz = p.z_mm - cz;
          const std::uint32_t slot = near.offer(dx * dx + dy * dy + dz * dz);
          if (slot != near.kRejected) out[slot] = p;
        }
      }
  return near.size();
}

}  // namespace seamstream::classify
