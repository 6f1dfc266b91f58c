// --threads N: the SplitSimplifier of lib/ with N lanes (scanlines split by sensor), one std::thread
// a lane stepping it, the calling thread pushing and merging (docs/algorithm.md, "More than one core").
#pragma once

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdlib>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "busy_clock.hpp"
#include "seamstream/split_simplifier.hpp"

namespace cli {

class SplitStage {
 public:
  using Clock = std::chrono::steady_clock;

  /// Null and *err set when the budget is refused. Starts the lane threads. A lane with nothing to
  /// do spins, then yields; with idle_sleep_us (a live source, whose lines come at the sensor's
  /// pace, on cores shared with the receiving thread) it sleeps that long after 1,024 empty steps.
  static std::unique_ptr<SplitStage> make(const ss::Config& cfg, const ss::Budget& bud, std::uint32_t lanes, ss::EmitFn emit,
                                          void* ctx, BusyClock* busy, std::string* err, unsigned idle_sleep_us = 0) {
    auto s = std::unique_ptr<SplitStage>(new SplitStage());
    s->clock_ = busy;
    s->idle_sleep_us_ = idle_sleep_us;
    ss::SplitBudget sb;
    sb.lanes = lanes;
    sb.in_points = 2 * bud.max_scanline;  // two of the longest lines in flight a lane
    sb.in_lines = 64;
    sb.out_points = std::max<std::uint32_t>(65536, bud.points_per_cell);
    const std::size_t need = ss::SplitSimplifier::required_bytes(cfg, bud, sb);
    if (need == 0) {
      *err = "--threads: the budget is refused";
      return nullptr;
    }
    s->raw_.reset(new unsigned char[need + ss::kArenaAlignment]);
    ss::Status st = ss::Status::kOk;
    ss::SplitHooks hooks{&SplitStage::wait, nullptr, nullptr};
    // A test seam: SEAMSTREAM_TEST_SPLIT_DELAY=SEED sleeps 0-40 us at one hand-over in four, at random.
    if (const char* seed = std::getenv("SEAMSTREAM_TEST_SPLIT_DELAY")) {
      s->delay_seed_ = std::strtoull(seed, nullptr, 10) + 1;
      hooks.hook = &SplitStage::delay;
      hooks.ctx = s.get();
    }
    s->split_ = ss::SplitSimplifier::create(cfg, bud, sb, ss::align_up(s->raw_.get(), ss::kArenaAlignment), need, emit, ctx,
                                            hooks, &st);
    if (s->split_ == nullptr) {
      *err = std::string("--threads: configuration rejected: ") + ss::status_name(st);
      return nullptr;
    }
    s->busy_.reset(new std::atomic<double>[lanes]);
    s->cpu_.reset(new std::atomic<double>[lanes]);
    for (std::uint32_t i = 0; i < lanes; ++i) s->busy_[i] = s->cpu_[i] = 0.0;
    for (std::uint32_t i = 0; i < lanes; ++i) s->threads_.emplace_back([p = s.get(), i] { p->lane(i); });
    return s;
  }
  ~SplitStage() { stop(); }

  /// Pushes one scanline, merging (drain after each merge) while the lane's input is full.
  template <class Drain>
  void push(const ss::Scanline& l, Drain&& drain) {
    const auto t0 = Clock::now();
    while (split_->push(l) == ss::Status::kOutputFull) {
      if (split_->poll() == ss::Status::kEmpty) std::this_thread::yield();
      drain();
    }
    (void)split_->poll();
    main_ += std::chrono::duration<double>(Clock::now() - t0).count();
    drain();
  }
  /// Ends the scan: every lane flushes, the merge runs to its end; the threads stop.
  template <class Drain>
  void flush(Drain&& drain) {
    const auto t0 = Clock::now();
    while (split_->finish() == ss::Status::kOutputFull) {
      (void)split_->poll();
      drain();
    }
    while (!split_->done()) {
      if (split_->poll() == ss::Status::kEmpty) std::this_thread::yield();
      drain();
    }
    main_ += std::chrono::duration<double>(Clock::now() - t0).count();
    stop();
  }

  const ss::SplitSimplifier& split() const { return *split_; }
  /// The pipeline's time is the BusyClock's (the union of every thread's busy intervals); these are
  /// each thread's own: a lane's wall clock in its steps that did work, and this thread's in push and
  /// flush (with its waits for a full lane).
  double lane_seconds(std::uint32_t i) const { return busy_[i].load(); }
  /// A lane thread's CPU time inside the steps that did work (what the lane itself cost).
  double lane_cpu_seconds(std::uint32_t i) const { return cpu_[i].load(); }
  double main_seconds() const { return main_; }

 private:
  SplitStage() = default;
  static void wait(void*, std::uint32_t) { std::this_thread::yield(); }
  static void delay(void* ctx, ss::SplitPoint, std::uint32_t lane) {
    thread_local std::uint64_t x = 0;
    if (x == 0) x = static_cast<SplitStage*>(ctx)->delay_seed_ * 0x9E3779B97F4A7C15ull + lane + 1;
    x ^= x << 13;
    x ^= x >> 7;
    x ^= x << 17;
    if ((x & 3u) == 0) std::this_thread::sleep_for(std::chrono::microseconds((x >> 8) % 40));
  }
  void lane(std::uint32_t i) {
    double busy = 0, cpu = 0;
    for (unsigned idle = 0;;) {
      const auto t0 = Clock::now();
      const double c0 = thread_cpu_seconds();
      if (split_->step(i) == ss::Status::kOk) {
        cpu += thread_cpu_seconds() - c0;
        const auto t1 = Clock::now();
        busy += std::chrono::duration<double>(t1 - t0).count();
        if (clock_ != nullptr) clock_->add(t0, t1);
        idle = 0;
        continue;
      }
      if (stop_.load(std::memory_order_acquire)) break;
      if (++idle <= 64) continue;
      if (idle_sleep_us_ != 0 && idle > 1024) std::this_thread::sleep_for(std::chrono::microseconds(idle_sleep_us_));
      else std::this_thread::yield();
    }
    busy_[i] = busy;
    cpu_[i] = cpu;
  }
  void stop() {
    stop_.store(true, std::memory_order_release);
    for (auto& t : threads_)
      if (t.joinable()) t.join();
  }

  std::unique_ptr<unsigned char[]> raw_;
  ss::SplitSimplifier* split_ = nullptr;
  BusyClock* clock_ = nullptr;
  std::unique_ptr<std::atomic<double>[]> busy_, cpu_;
  std::vector<std::thread> threads_;
  std::atomic<bool> stop_{false};
  double main_ = 0;
  std::uint64_t delay_seed_ = 0;
  unsigned idle_sleep_us_ = 0;
};

}  // namespace cli
