// The nap of a thread that reads a ring of live profiles and has caught up (run_sources.cpp's stage
// and seam threads). Header-only, no dependencies: the CLI's tests use it as it is.
#pragma once

#include <algorithm>
#include <cstddef>

namespace cli {

/// How long a reader of the ring (the stage thread, the seam's thread) naps when it has caught up:
/// each nap costs a timer and a wake-up (about 12 us of CPU on the 2-vCPU VM, mostly the kernel's),
/// so the nap grows while the reader wakes to fewer than 8 profiles, up to 500 us while profiles
/// come (about 10 a wake at 20,000 profiles/s, the ring holding 4,096) and 2 ms once nothing has
/// come for 64 naps, and halves, down to 50 us, when it wakes to more than 32.
class IdleNap {
 public:
  static constexpr unsigned kMinUs = 50, kBusyMaxUs = 500, kIdleMaxUs = 2000, kFew = 8, kMany = 32, kIdleNaps = 64;
  /// The nap to take now, the reader having found its ring empty.
  unsigned us() const { return us_; }
  /// After the nap: `found`, the profiles waiting for the reader when it woke.
  void woke(std::size_t found) {
    empty_ = found != 0 ? 0 : std::min(empty_ + 1, kIdleNaps);
    const unsigned cap = empty_ >= kIdleNaps ? kIdleMaxUs : kBusyMaxUs;
    if (found > kMany) us_ = std::max(kMinUs, us_ / 2);
    else if (found < kFew) us_ = std::min(cap, 2 * us_);
    if (found != 0 && us_ > kBusyMaxUs) us_ = kBusyMaxUs;  // profiles again: no idle nap
  }

 private:
  unsigned us_ = kMinUs;
  unsigned empty_ = 0;
};

}  // namespace cli
