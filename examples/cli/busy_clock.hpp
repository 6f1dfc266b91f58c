// The wall clock during which at least one thread did the stage's work: the union of the threads'
// busy intervals (`simplify --stats` `seconds`). On two free cores two lanes working at once count
// once; on one core (or with the cores taken by other work) their turns add up, as the wall clock
// does. Reading the file and writing the output are not intervals, so they are excluded unless a
// lane worked meanwhile.
#pragma once

#include <algorithm>
#include <chrono>
#include <cstddef>
#include <deque>
#include <mutex>
#include <utility>

#include <time.h>

namespace cli {

/// This thread's CPU time, seconds (a system call: about 0.1-0.2 us).
inline double thread_cpu_seconds() {
  timespec t{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) + static_cast<double>(t.tv_nsec) * 1e-9;
}

class BusyClock {
 public:
  using Clock = std::chrono::steady_clock;

  /// One busy interval [a, b] of any thread. Intervals come in about the order they end: the newest
  /// kKeep disjoint pieces are kept to merge with, older ones are counted and dropped (an interval
  /// reaching further back is cut at them, so nothing is counted twice). O(1) amortized.
  void add(Clock::time_point a, Clock::time_point b) {
    if (!(a < b)) return;
    std::lock_guard<std::mutex> g(m_);
    if (a < floor_) a = floor_;
    if (!(a < b)) return;
    // The first piece that ends at or after a; every piece from there that starts by b merges.
    auto it = std::lower_bound(pieces_.begin(), pieces_.end(), a, [](const Piece& p, Clock::time_point t) { return p.second < t; });
    auto last = it;
    while (last != pieces_.end() && !(b < last->first)) {
      a = std::min(a, last->first);
      b = std::max(b, last->second);
      ++last;
    }
    it = pieces_.erase(it, last);
    pieces_.insert(it, Piece{a, b});
    while (pieces_.size() > kKeep) {
      done_ += pieces_.front().second - pieces_.front().first;
      floor_ = pieces_.front().second;
      pieces_.pop_front();
    }
  }
  double seconds() const {
    std::lock_guard<std::mutex> g(m_);
    Clock::duration s = done_;
    for (const Piece& p : pieces_) s += p.second - p.first;
    return std::chrono::duration<double>(s).count();
  }

 private:
  using Piece = std::pair<Clock::time_point, Clock::time_point>;
  static constexpr std::size_t kKeep = 4096;
  mutable std::mutex m_;
  std::deque<Piece> pieces_;
  Clock::duration done_{0};
  Clock::time_point floor_{};
};

}  // namespace cli
