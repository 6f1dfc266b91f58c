// Shared helpers for the core tests.
#pragma once

#include <vector>

#include "seamstream/core/arena.hpp"
#include "seamstream/host/harness.hpp"
#include "seamstream/host/sim.hpp"

namespace seamstream::test {

/// Lays `obj` out twice, as the core's stages are (count the bytes, then place them), in `mem`,
/// 16-byte aligned: obj.layout(ArenaLayout&, args...).
template <class T, class... Args>
void lay_out(T& obj, std::vector<unsigned char>& mem, Args... args) {
  ArenaLayout count;
  obj.layout(count, args...);
  mem.resize(count.bytes() + kArenaAlignment);
  ArenaLayout place(align_up(mem.data(), kArenaAlignment));
  obj.layout(place, args...);
}

struct Scan {
  std::vector<Point> points;
  std::vector<Scanline> lines;
};

/// A short simulated scan, generated whole.
inline Scan make_scan(SimConfig sc) {
  Scan s;
  ProfileSim sim(sc);
  s.points.resize(sim.scanlines() * sim.max_points());
  std::size_t off = 0;
  Scanline l;
  while (sim.next(s.points.data() + off, &l)) {
    s.lines.push_back(l);
    off += l.count;
  }
  s.points.resize(off);
  return s;
}

inline SimConfig short_sim(float length_mm = 60.0f) {
  SimConfig sc;
  sc.length_mm = length_mm;
  return sc;
}

}  // namespace seamstream::test
