// --threads N: the SplitSimplifier of lib/ with N lanes (scanlines split by sensor) on N threads, the
// balanced drive: the calling thread pushes and merges and, while a lane's input is full, steps
// whichever lane is free (step_any as the merger); N - 1 more threads step whichever lane is free
// (docs/algorithm.md, "More than one core"). So --threads 2 is two threads, not a thread a lane
// beside the pushing one (three on two cores), and between steps no lane is tied to a thread the OS
// has descheduled (a step under way keeps its lane until it ends).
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

  /// A lane's input, in points: `deep` (a file, read faster than the lanes reduce: room for the
  /// reading thread to run ahead, as the benchmarks give it; a full input makes it step a lane itself
  /// instead of reading on) or two of the longest lines (a live source: the stage thread steps as soon
  /// as a lane is two lines behind, so no line waits long).
  static std::uint32_t input_points(const ss::Budget& bud, bool deep) {
    return deep ? std::max<std::uint32_t>(65536, 2 * bud.max_scanline) : 2 * bud.max_scanline;
  }
  /// Null and *err set when the budget is refused. Starts lanes - 1 stepping threads. A stepping
  /// thread with nothing to do spins, then yields; with idle_sleep_us (a live source, whose lines
  /// come at the sensor's pace, on cores shared with the receiving thread) it sleeps that long after
  /// 1,024 empty steps. SEAMSTREAM_TEST_SPLIT_STEPPERS=0 (a test seam) starts none: this thread then
  /// takes every step.
  static std::unique_ptr<SplitStage> make(const ss::Config& cfg, const ss::Budget& bud, std::uint32_t lanes, ss::EmitFn emit,
                                          void* ctx, BusyClock* busy, std::string* err, unsigned idle_sleep_us = 0,
                                          bool deep = true) {
    auto s = std::unique_ptr<SplitStage>(new SplitStage());
    s->clock_ = busy;
    s->idle_sleep_us_ = idle_sleep_us;
    ss::SplitBudget sb;
    sb.lanes = lanes;
    sb.in_points = input_points(bud, deep);
    sb.in_lines = deep ? 256 : 64;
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
    const char* steppers = std::getenv("SEAMSTREAM_TEST_SPLIT_STEPPERS");
    const bool none = steppers != nullptr && std::string(steppers) == "0";
    for (std::uint32_t i = 0; !none && i + 1 < lanes; ++i) s->threads_.emplace_back([p = s.get()] { p->stepper(); });
    return s;
  }
  ~SplitStage() { stop(); }

  /// Pushes one scanline; while its lane's input is full, steps a free lane or merges (drain after each).
  template <class Drain>
  void push(const ss::Scanline& l, Drain&& drain) {
    const auto t0 = Clock::now();
    while (split_->push(l) == ss::Status::kOutputFull) {
      help();
      drain();
    }
    (void)split_->poll();
    main_ += std::chrono::duration<double>(Clock::now() - t0).count();
    drain();
  }
  /// Ends the scan: every lane flushes, the merge runs to its end (this thread stepping too); the threads stop.
  template <class Drain>
  void flush(Drain&& drain) {
    const auto t0 = Clock::now();
    while (split_->finish() == ss::Status::kOutputFull) {
      help();
      drain();
    }
    while (!split_->done()) {
      help();
      drain();
    }
    main_ += std::chrono::duration<double>(Clock::now() - t0).count();
    stop();
  }

  const ss::SplitSimplifier& split() const { return *split_; }
  /// The pipeline's time is the BusyClock's (the union of every thread's busy intervals). A lane's
  /// wall clock in the steps that did work, whichever thread stepped it; this thread's in push and
  /// flush (the steps it took while a lane's input was full included).
  double lane_seconds(std::uint32_t i) const { return busy_[i].load(); }
  /// The CPU time inside a lane's steps that did work, whichever thread stepped it (what the lane cost).
  double lane_cpu_seconds(std::uint32_t i) const { return cpu_[i].load(); }
  double main_seconds() const { return main_; }
  /// Threads this stage started (lanes - 1; the calling thread is the last of the N).
  std::size_t threads_started() const { return threads_.size(); }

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
  // One step of a free lane with input, timed into that lane's figures. True when it did one.
  bool step_timed(ss::StepAs as) {
    const auto t0 = Clock::now();
    const double c0 = thread_cpu_seconds();
    std::uint32_t lane = 0;
    if (split_->step_any(as, &lane) != ss::Status::kOk) return false;
    const double c1 = thread_cpu_seconds();
    const auto t1 = Clock::now();
    busy_[lane].fetch_add(std::chrono::duration<double>(t1 - t0).count(), std::memory_order_relaxed);
    cpu_[lane].fetch_add(c1 - c0, std::memory_order_relaxed);
    if (clock_ != nullptr) clock_->add(t0, t1);
    return true;
  }
  // This thread, while a push or the end of the scan waits: merge what is ready (untimed as lane
  // work; the caller drains it), else a step of a free lane, else let the other threads run.
  void help() {
    if (split_->poll() == ss::Status::kOk) return;
    if (!step_timed(ss::StepAs::kMerger)) std::this_thread::yield();
  }
  // A started thread: steps whichever lane is free until stop().
  void stepper() {
    for (unsigned idle = 0;;) {
      if (step_timed(ss::StepAs::kLane)) {
        idle = 0;
        continue;
      }
      if (stop_.load(std::memory_order_acquire)) break;
      if (++idle <= 64) continue;
      if (idle_sleep_us_ != 0 && idle > 1024) std::this_thread::sleep_for(std::chrono::microseconds(idle_sleep_us_));
      else std::this_thread::yield();
    }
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
