// A simulated scan's scanlines back to back, for the benchmarks (each line points into `points`).
#pragma once

#include <cstddef>
#include <vector>

#include "seamstream/host/sim.hpp"

namespace bench {

struct SimScan {
  std::vector<seamstream::Point> points;
  std::vector<seamstream::Scanline> lines;
};

inline SimScan sim_scan(const seamstream::SimConfig& sc) {
  SimScan r;
  seamstream::ProfileSim sim(sc);
  r.points.resize(sim.scanlines() * sim.max_points());
  std::size_t off = 0;
  seamstream::Scanline l;
  while (sim.next(r.points.data() + off, &l)) {
    r.lines.push_back(l);
    off += l.count;
  }
  r.points.resize(off);  // shrinking keeps the storage: the lines' pointers stay valid
  return r;
}

}  // namespace bench
