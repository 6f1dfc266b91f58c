// The split simplifier (issue #38, section 2): one Simplifier a lane, scanlines split by sensor,
// the lanes' cells merged in input order. Checked against an independent reference (one plain
// Simplifier a sensor, fed in input order, flushed in lane order), under real threads with a
// random-delay hook at every hand-over, on one core, with channels small enough to fill, and
// against the quality bounds of the Table2 tests (weld retention, surface error, the floor,
// distinct original points).
#include <gtest/gtest.h>

#include <sched.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstring>
#include <map>
#include <ostream>
#include <memory>
#include <random>
#include <thread>
#include <tuple>
#include <vector>

#include "seamstream/host/harness.hpp"
#include "seamstream/host/metrics.hpp"
#include "seamstream/host/sim.hpp"
#include "seamstream/simplifier.hpp"
#include "seamstream/split_simplifier.hpp"
#include "../bench/sim_scan.hpp"

namespace ss = seamstream;

namespace {

// A simulated scan's scanlines back to back (the benchmarks' own helper).
using LaneScan = bench::SimScan;
LaneScan make_scan(const ss::SimConfig& sc) { return bench::sim_scan(sc); }

const LaneScan& short_scan() {
  static const LaneScan s = [] {
    ss::SimConfig sc;
    sc.length_mm = 120.0f;
    return make_scan(sc);
  }();
  return s;
}

// What came out, in order.
struct Out {
  std::vector<ss::Point> pts;
  std::vector<std::uint8_t> cls;
  std::vector<std::tuple<std::uint32_t, std::uint64_t, std::int64_t, std::uint32_t>> cells;  // lane, code, travel, n
  const ss::SplitSimplifier* split = nullptr;
  std::uint32_t lane = 0;  // for the reference
};

void on_emit(void* ctx, const ss::Point* p, std::size_t n, const ss::CellInfo& cell) {
  auto* o = static_cast<Out*>(ctx);
  o->pts.insert(o->pts.end(), p, p + n);
  o->cls.insert(o->cls.end(), n, static_cast<std::uint8_t>(cell.cls));
  const std::uint32_t lane = o->split ? o->split->emitting_lane() : o->lane;
  o->cells.emplace_back(lane, cell.code, cell.travel_index, static_cast<std::uint32_t>(n));
}

bool same(const Out& a, const Out& b) {
  return a.pts.size() == b.pts.size() && a.cls == b.cls && a.cells == b.cells &&
         (a.pts.empty() || std::memcmp(a.pts.data(), b.pts.data(), a.pts.size() * sizeof(ss::Point)) == 0);
}

ss::Budget budget() {
  ss::Budget b;
  b.max_scanline = 4096;
  return b;
}

// The reference: one plain Simplifier a lane (sensor % lanes), scanlines in input order, then
// each lane flushed in lane order.
Out reference(const LaneScan& scan, const ss::Config& cfg, std::uint32_t lanes, std::vector<ss::Stats>* stats = nullptr) {
  Out out;
  std::vector<std::unique_ptr<ss::Harness>> h;
  for (std::uint32_t i = 0; i < lanes; ++i) {
    std::string err;
    h.push_back(ss::Harness::make(cfg, budget(), &err, on_emit, &out));
  }
  for (const ss::Scanline& l : scan.lines) {
    out.lane = l.header.sensor_id % lanes;
    (void)h[out.lane]->stage().push(l);
  }
  for (std::uint32_t i = 0; i < lanes; ++i) {
    out.lane = i;
    (void)h[i]->stage().flush();
    if (stats) stats->push_back(h[i]->stage().stats());
  }
  return out;
}

struct Split {
  std::vector<unsigned char> raw;
  ss::SplitSimplifier* s = nullptr;
};

Split make_split(const ss::Config& cfg, const ss::SplitBudget& sb, Out* out, const ss::SplitHooks& hooks = {}) {
  Split r;
  const std::size_t need = ss::SplitSimplifier::required_bytes(cfg, budget(), sb);
  EXPECT_GT(need, 0u);
  r.raw.resize(need + ss::kArenaAlignment);
  ss::Status st = ss::Status::kOk;
  r.s = ss::SplitSimplifier::create(cfg, budget(), sb, ss::align_up(r.raw.data(), ss::kArenaAlignment), need, on_emit,
                                    out, hooks, &st);
  EXPECT_NE(r.s, nullptr) << ss::status_name(st);
  out->split = r.s;
  return r;
}

// Every part from one thread: push until full, then step every lane and poll.
void drive_one_thread(ss::SplitSimplifier* s, const LaneScan& scan, bool borrow = false) {
  const auto turn = [s] {
    for (std::uint32_t i = 0; i < s->lanes(); ++i) (void)s->step(i);
    (void)s->poll();
  };
  for (const ss::Scanline& l : scan.lines)
    while ((borrow ? s->push_borrowed(l) : s->push(l)) == ss::Status::kOutputFull) turn();
  while (s->finish() == ss::Status::kOutputFull) turn();
  while (!s->done()) turn();
}

// The caller's threads: this one pushes and merges, one thread a lane.
void drive_threads(ss::SplitSimplifier* s, const LaneScan& scan) {
  std::atomic<bool> stop{false};
  std::vector<std::thread> t;
  for (std::uint32_t i = 0; i < s->lanes(); ++i)
    t.emplace_back([s, i, &stop] {
      for (;;) {
        if (s->step(i) == ss::Status::kOk) continue;
        if (stop.load()) return;
        std::this_thread::yield();
      }
    });
  for (const ss::Scanline& l : scan.lines)
    while (s->push(l) == ss::Status::kOutputFull)
      if (s->poll() == ss::Status::kEmpty) std::this_thread::yield();
  while (s->finish() == ss::Status::kOutputFull) (void)s->poll();
  while (!s->done())
    if (s->poll() == ss::Status::kEmpty) std::this_thread::yield();
  stop = true;
  for (auto& x : t) x.join();
}

// A random sleep at one hand-over in eight, each thread with its own generator.
struct Delay {
  std::uint64_t seed = 1;
  std::atomic<std::uint64_t> calls{0}, slept{0};
  static void hook(void* ctx, ss::SplitPoint, std::uint32_t lane) {
    auto* d = static_cast<Delay*>(ctx);
    thread_local std::mt19937_64 rng;
    thread_local std::uint64_t seeded = 0;
    if (seeded != d->seed + 1) {
      rng.seed(d->seed * 1000003u + lane * 7919u + std::hash<std::thread::id>{}(std::this_thread::get_id()));
      seeded = d->seed + 1;
    }
    d->calls.fetch_add(1, std::memory_order_relaxed);
    if ((rng() & 7u) != 0) return;
    d->slept.fetch_add(1, std::memory_order_relaxed);
    std::this_thread::sleep_for(std::chrono::microseconds(rng() % 40));
  }
  static void wait(void*, std::uint32_t) { std::this_thread::yield(); }
};

ss::Config octree15() {
  ss::Config cfg;
  cfg.target_keep = 0.15f;
  return cfg;
}

}  // namespace

TEST(SplitSimplifier, OneLaneIsTheSimplifier) {
  const LaneScan& scan = short_scan();
  const ss::Config cfg = octree15();
  std::vector<ss::Stats> ref_stats;
  const Out ref = reference(scan, cfg, 1, &ref_stats);
  ss::SplitBudget sb;
  sb.lanes = 1;
  Out out;
  Split sp = make_split(cfg, sb, &out);
  ASSERT_NE(sp.s, nullptr);
  drive_one_thread(sp.s, scan);
  ASSERT_GT(ref.pts.size(), 10000u);
  EXPECT_TRUE(same(out, ref)) << out.pts.size() << " points against " << ref.pts.size();
  const ss::Stats st = sp.s->total_stats();
  EXPECT_EQ(st.points_in, ref_stats[0].points_in);
  EXPECT_EQ(st.kept(), ref_stats[0].kept());
  EXPECT_TRUE(st.balanced());
}

TEST(SplitSimplifier, TwoLanesAreOneSimplifierASensorMergedInLineOrder) {
  const LaneScan& scan = short_scan();
  const ss::Config cfg = octree15();
  std::vector<ss::Stats> ref_stats;
  const Out ref = reference(scan, cfg, 2, &ref_stats);
  Out out;
  Split sp = make_split(cfg, ss::SplitBudget{}, &out);
  ASSERT_NE(sp.s, nullptr);
  drive_one_thread(sp.s, scan);
  EXPECT_TRUE(same(out, ref)) << out.pts.size() << " points against " << ref.pts.size();
  for (std::uint32_t i = 0; i < 2; ++i) {
    EXPECT_EQ(sp.s->stats(i).points_in, ref_stats[i].points_in);
    EXPECT_GT(sp.s->stats(i).points_in, 0u) << "lane " << i << " received nothing";
  }
  EXPECT_TRUE(sp.s->total_stats().balanced());
  EXPECT_EQ(sp.s->total_stats().live_points, 0u);
}

// One thread playing a lane and the merger: while the lane's output is full, its wait hook merges.
struct PollWait {
  ss::SplitSimplifier* s = nullptr;
  std::uint64_t waits = 0;
  static void wait(void* ctx, std::uint32_t) {
    auto* w = static_cast<PollWait*>(ctx);
    ++w->waits;
    (void)w->s->poll();
  }
};

// push_borrowed: the lanes read the scan where it lies (the pool is never used); the same output.
TEST(SplitSimplifier, BorrowedScanlinesGiveTheSameOutput) {
  const LaneScan& scan = short_scan();
  const ss::Config cfg = octree15();
  const Out ref = reference(scan, cfg, 2);
  ss::SplitBudget sb;
  sb.in_lines = 8;
  Out out;
  Split sp = make_split(cfg, sb, &out);
  ASSERT_NE(sp.s, nullptr);
  drive_one_thread(sp.s, scan, true);
  EXPECT_TRUE(same(out, ref)) << out.pts.size() << " points against " << ref.pts.size();
  EXPECT_EQ(sp.s->merged_inputs(), scan.lines.size() + 2);  // every line and both ends of scan
}

// Channels of a few lines and cells: push refuses and lanes wait on the merger again and again;
// the output is the same as with room to spare, and nothing is lost.
TEST(SplitSimplifier, SmallChannelsLoseNothing) {
  const LaneScan& scan = short_scan();
  const ss::Config cfg = octree15();
  const Out ref = reference(scan, cfg, 2);
  ss::SplitBudget sb;
  sb.in_lines = 2;
  sb.in_points = 4096;
  sb.out_cells = 3;
  sb.out_points = 1024;
  Out out;
  PollWait pw;
  Split sp = make_split(cfg, sb, &out, ss::SplitHooks{&PollWait::wait, nullptr, &pw});
  ASSERT_NE(sp.s, nullptr);
  pw.s = sp.s;
  drive_one_thread(sp.s, scan);
  EXPECT_TRUE(same(out, ref));
  EXPECT_GT(pw.waits, 100u) << "the output channel never filled";
  EXPECT_TRUE(sp.s->total_stats().balanced());
}

TEST(SplitSimplifier, SameOutputWhateverTheTiming) {
  const LaneScan& scan = short_scan();
  const ss::Config cfg = octree15();
  const Out ref = reference(scan, cfg, 2);
  ss::SplitBudget sb;
  sb.in_lines = 4;
  sb.out_cells = 16;
  sb.out_points = 2048;
  for (std::uint64_t seed : {1u, 2u}) {
    Delay d;
    d.seed = seed;
    ss::SplitHooks hooks;
    hooks.hook = &Delay::hook;
    hooks.wait = &Delay::wait;
    hooks.ctx = &d;
    Out out;
    Split sp = make_split(cfg, sb, &out, hooks);
    ASSERT_NE(sp.s, nullptr);
    drive_threads(sp.s, scan);
    EXPECT_TRUE(same(out, ref)) << "seed " << seed << ": " << out.pts.size() << " points against " << ref.pts.size();
    EXPECT_GT(d.slept.load(), 100u) << "the hook delayed too few hand-overs to shake the timing";
    std::printf("[timing %llu] %llu hand-overs, %llu delayed\n", static_cast<unsigned long long>(seed),
                static_cast<unsigned long long>(d.calls.load()), static_cast<unsigned long long>(d.slept.load()));
  }
}

namespace {
// This thread (and the threads it starts) on the first core it may run on, as `taskset -c 0` does;
// *old_set gets the affinity to restore.
void pin_to_first_core(cpu_set_t* old_set) {
  ASSERT_EQ(sched_getaffinity(0, sizeof *old_set, old_set), 0);
  cpu_set_t one;
  CPU_ZERO(&one);
  int first = 0;
  while (first < CPU_SETSIZE && !CPU_ISSET(first, old_set)) ++first;
  CPU_SET(first, &one);
  ASSERT_EQ(sched_setaffinity(0, sizeof one, &one), 0);
}
}  // namespace

// The threads on one core (what `taskset -c 0` does): each runs only when another yields.
TEST(SplitSimplifier, SameOutputOnOneCore) {
  cpu_set_t old_set;
  ASSERT_NO_FATAL_FAILURE(pin_to_first_core(&old_set));
  const LaneScan& scan = short_scan();
  const ss::Config cfg = octree15();
  const Out ref = reference(scan, cfg, 2);
  ss::SplitBudget sb;
  sb.in_lines = 4;
  sb.out_cells = 16;
  sb.out_points = 2048;
  Out out;
  ss::SplitHooks hooks;
  hooks.wait = &Delay::wait;
  Split sp = make_split(cfg, sb, &out, hooks);
  drive_threads(sp.s, scan);  // threads inherit the one-core mask
  ASSERT_EQ(sched_setaffinity(0, sizeof old_set, &old_set), 0);
  EXPECT_TRUE(same(out, ref));
}

// ---- The balanced drive: any thread steps any free lane (step_any) ----

// Which thread this is in drive_balanced: 0 the pusher and merger, 1 the second thread.
thread_local int t_role = 0;

// The hooks of the balanced drive's tests: a lane's owner noted at kStepIn (the step holds the
// lane's claim from there) and checked at every kCellOut of that step, so two threads inside one
// lane at once are seen; optionally Delay's random sleeps, and a long sleep of the second thread
// at each kStepIn (holding the lane it claimed).
struct Owners {
  Delay* random = nullptr;
  int slow_role = -1;  // this thread sleeps slow_us at every kStepIn
  int slow_us = 0;
  std::atomic<int> owner[2] = {-1, -1};
  std::atomic<std::uint64_t> overlaps{0};
  static void hook(void* ctx, ss::SplitPoint where, std::uint32_t lane) {
    auto* o = static_cast<Owners*>(ctx);
    if (where == ss::SplitPoint::kStepIn) o->owner[lane].store(t_role);
    if (where == ss::SplitPoint::kCellOut && o->owner[lane].load() != t_role) o->overlaps.fetch_add(1);
    if (o->random != nullptr) Delay::hook(o->random, where, lane);
    if (where == ss::SplitPoint::kStepIn && t_role == o->slow_role)
      std::this_thread::sleep_for(std::chrono::microseconds(o->slow_us));
    if (where == ss::SplitPoint::kStepIn) o->owner[lane].store(t_role);  // again: the sleep let others in
  }
};

// A drive that loses or doubles an input never reaches done() (or waits forever in a step for a
// merge that cannot come): past this deadline it says so and aborts, a failure rather than a hang.
std::atomic<std::int64_t> g_deadline_ns{0};
void check_deadline() {
  const std::int64_t now = std::chrono::steady_clock::now().time_since_epoch().count();
  if (g_deadline_ns.load(std::memory_order_relaxed) != 0 && now > g_deadline_ns.load(std::memory_order_relaxed)) {
    std::fprintf(stderr, "split_test: the balanced drive did not finish in 20 s (an input lost or stepped twice, or a step waiting on a merge nobody makes)\n");
    std::abort();
  }
}
void deadline_wait(void*, std::uint32_t) {
  check_deadline();
  std::this_thread::yield();
}

// Steps a thread made, per lane.
struct StepCounts {
  std::uint64_t by[2][2] = {{0, 0}, {0, 0}};  // [role][lane]
};

// This thread pushes and merges and, when a push is full, steps any free lane as the merger; a
// second thread steps any free lane.
void drive_balanced(ss::SplitSimplifier* s, const LaneScan& scan, StepCounts* n) {
  g_deadline_ns = (std::chrono::steady_clock::now() + std::chrono::seconds(20)).time_since_epoch().count();
  std::atomic<bool> stop{false};
  std::thread other([s, n, &stop] {
    t_role = 1;
    for (;;) {
      std::uint32_t lane = 0;
      if (s->step_any(ss::StepAs::kLane, &lane) == ss::Status::kOk) {
        ++n->by[1][lane];
        continue;
      }
      if (stop.load()) return;
      check_deadline();
      std::this_thread::yield();
    }
  });
  t_role = 0;
  const auto help = [s, n] {
    check_deadline();
    std::uint32_t lane = 0;
    if (s->step_any(ss::StepAs::kMerger, &lane) == ss::Status::kOk) ++n->by[0][lane];
    else if (s->poll() == ss::Status::kEmpty) std::this_thread::yield();
  };
  for (const ss::Scanline& l : scan.lines) {
    while (s->push(l) == ss::Status::kOutputFull) help();
    (void)s->poll();
  }
  while (s->finish() == ss::Status::kOutputFull) help();
  while (!s->done()) help();
  stop = true;
  other.join();
  g_deadline_ns = 0;
}

ss::SplitBudget small_channels() {
  ss::SplitBudget sb;
  sb.in_lines = 4;
  sb.out_cells = 16;
  sb.out_points = 2048;
  return sb;
}

// Both threads step both lanes (whichever is free), under random delays at every hand-over: the
// output is the reference's, bit for bit, and no lane is ever inside two steps at once.
TEST(SplitSimplifier, BalancedDriveIsTheReferenceWhateverTheTiming) {
  const LaneScan& scan = short_scan();
  const ss::Config cfg = octree15();
  const Out ref = reference(scan, cfg, 2);
  for (std::uint64_t seed : {1u, 2u, 3u}) {
    Delay d;
    d.seed = seed;
    Owners o;
    o.random = &d;
    Out out;
    Split sp = make_split(cfg, small_channels(), &out, ss::SplitHooks{&deadline_wait, &Owners::hook, &o});
    ASSERT_NE(sp.s, nullptr);
    StepCounts n;
    drive_balanced(sp.s, scan, &n);
    EXPECT_TRUE(same(out, ref)) << "seed " << seed << ": " << out.pts.size() << " points against " << ref.pts.size();
    EXPECT_EQ(o.overlaps.load(), 0u) << "seed " << seed << ": a lane was stepped by two threads at once";
    EXPECT_GT(d.slept.load(), 100u) << "the hook delayed too few hand-overs to shake the timing";
    const std::uint64_t steps = n.by[0][0] + n.by[0][1] + n.by[1][0] + n.by[1][1];
    EXPECT_EQ(steps, scan.lines.size() + 2) << "every scanline and each lane's end of scan stepped once";
    EXPECT_GT(n.by[0][0] + n.by[0][1], 0u) << "the merger thread never stepped";
    EXPECT_GT(n.by[1][0] + n.by[1][1], 0u) << "the second thread never stepped";
    std::printf("[balanced %llu] steps: merger %llu + %llu, second %llu + %llu (lane 0 + lane 1)\n",
                static_cast<unsigned long long>(seed), static_cast<unsigned long long>(n.by[0][0]),
                static_cast<unsigned long long>(n.by[0][1]), static_cast<unsigned long long>(n.by[1][0]),
                static_cast<unsigned long long>(n.by[1][1]));
  }
}

// The second thread held up inside each of its steps (1 ms, holding the lane it claimed): the
// merger steps both lanes, the lane the other holds being left to it, and the output is the reference's.
TEST(SplitSimplifier, BalancedDriveLeavesBothLanesToTheFreeThread) {
  const LaneScan& scan = short_scan();
  const ss::Config cfg = octree15();
  const Out ref = reference(scan, cfg, 2);
  Owners o;
  o.slow_role = 1;
  o.slow_us = 1000;
  Out out;
  Split sp = make_split(cfg, small_channels(), &out, ss::SplitHooks{&deadline_wait, &Owners::hook, &o});
  ASSERT_NE(sp.s, nullptr);
  StepCounts n;
  drive_balanced(sp.s, scan, &n);
  EXPECT_TRUE(same(out, ref)) << out.pts.size() << " points against " << ref.pts.size();
  EXPECT_EQ(o.overlaps.load(), 0u) << "a lane was stepped by two threads at once";
  EXPECT_GT(n.by[0][0], 0u) << "the merger never stepped lane 0";
  EXPECT_GT(n.by[0][1], 0u) << "the merger never stepped lane 1";
  EXPECT_GT(n.by[1][0] + n.by[1][1], 0u) << "the slow thread never stepped";
  EXPECT_GT(n.by[0][0] + n.by[0][1], n.by[1][0] + n.by[1][1]) << "the free thread should do most steps";
  std::printf("[slow second thread] steps: merger %llu + %llu, second %llu + %llu (lane 0 + lane 1)\n",
              static_cast<unsigned long long>(n.by[0][0]), static_cast<unsigned long long>(n.by[0][1]),
              static_cast<unsigned long long>(n.by[1][0]), static_cast<unsigned long long>(n.by[1][1]));
}

// The balanced drive on one core (what `taskset -c 0` does): each thread runs only when the other
// yields or is preempted, mid-step too.
TEST(SplitSimplifier, BalancedDriveOnOneCore) {
  cpu_set_t old_set;
  ASSERT_NO_FATAL_FAILURE(pin_to_first_core(&old_set));
  const LaneScan& scan = short_scan();
  const ss::Config cfg = octree15();
  const Out ref = reference(scan, cfg, 2);
  Owners o;
  Out out;
  Split sp = make_split(cfg, small_channels(), &out, ss::SplitHooks{&deadline_wait, &Owners::hook, &o});
  StepCounts n;
  drive_balanced(sp.s, scan, &n);  // the second thread inherits the one-core mask
  ASSERT_EQ(sched_setaffinity(0, sizeof old_set, &old_set), 0);
  EXPECT_TRUE(same(out, ref));
  EXPECT_EQ(o.overlaps.load(), 0u);
  EXPECT_EQ(n.by[0][0] + n.by[0][1] + n.by[1][0] + n.by[1][1], scan.lines.size() + 2);
}

// A wait that gives up: a merger stepping alone whose step waited this long would never finish.
struct GiveUp {
  std::uint64_t waits = 0;
  static void wait(void* ctx, std::uint32_t) {
    if (++static_cast<GiveUp*>(ctx)->waits > 10000000u) {
      std::fprintf(stderr, "split_test: a step waited 10^7 times for a merge nobody can make\n");
      std::abort();
    }
  }
};

// step_any as the merger with no other thread, channels small enough to fill: it polls first and
// steps the lane the merge waits for, so it never waits on itself; the output is the reference's.
TEST(SplitSimplifier, StepAnyAsTheMergerAloneIsTheReference) {
  const LaneScan& scan = short_scan();
  const ss::Config cfg = octree15();
  const Out ref = reference(scan, cfg, 2);
  ss::SplitBudget sb = small_channels();
  sb.out_cells = 4;
  GiveUp g;
  Out out;
  Split sp = make_split(cfg, sb, &out, ss::SplitHooks{&GiveUp::wait, nullptr, &g});
  ASSERT_NE(sp.s, nullptr);
  std::uint64_t steps = 0, full = 0;
  const auto help = [&] {
    ++full;
    if (sp.s->step_any(ss::StepAs::kMerger) == ss::Status::kOk) ++steps;
    else (void)sp.s->poll();
  };
  for (const ss::Scanline& l : scan.lines)
    while (sp.s->push(l) == ss::Status::kOutputFull) help();
  while (sp.s->finish() == ss::Status::kOutputFull) help();
  while (!sp.s->done() && full < 10 * scan.lines.size()) help();
  EXPECT_TRUE(sp.s->done());
  EXPECT_TRUE(same(out, ref)) << out.pts.size() << " points against " << ref.pts.size();
  EXPECT_EQ(steps, scan.lines.size() + 2);
}

TEST(SplitSimplifier, RefusesWhatItCannotHold) {
  ss::SplitBudget sb;
  sb.in_points = 100;  // under Budget::max_scanline
  EXPECT_EQ(ss::SplitSimplifier::required_bytes(octree15(), budget(), sb), 0u);
  sb = {};
  sb.out_points = 10;  // under Budget::points_per_cell
  EXPECT_EQ(ss::SplitSimplifier::required_bytes(octree15(), budget(), sb), 0u);
  sb = {};
  sb.lanes = 0;
  EXPECT_EQ(ss::SplitSimplifier::required_bytes(octree15(), budget(), sb), 0u);
  sb = {};
  Out out;
  Split sp = make_split(octree15(), sb, &out);
  ASSERT_NE(sp.s, nullptr);
  std::vector<ss::Point> big(sb.in_points + 1, ss::Point{1, 2, 3, 0, 0});
  ss::Scanline l;
  l.points = big.data();
  l.count = big.size();
  EXPECT_EQ(sp.s->push(l), ss::Status::kBadArgument);
  EXPECT_EQ(sp.s->lines_refused(), 1u);
  EXPECT_EQ(sp.s->points_refused(), big.size());
  l.points = nullptr;
  l.count = 3;
  EXPECT_EQ(sp.s->push(l), ss::Status::kBadArgument);
  EXPECT_EQ(sp.s->step(2), ss::Status::kBadArgument);
  ASSERT_EQ(sp.s->finish(), ss::Status::kOk);
  l.points = big.data();
  l.count = 1;
  EXPECT_EQ(sp.s->push(l), ss::Status::kBadState) << "a push between finish() and the end of the merge";
}

namespace {

struct SplitRun {
  std::vector<ss::Point> all, kept;
  std::map<std::tuple<std::uint32_t, std::uint64_t, std::int64_t>, std::uint64_t> cells;
  ss::Stats stats;
};

SplitRun run_split(const ss::SimConfig& sc, const ss::Config& cfg) {
  SplitRun r;
  LaneScan scan = make_scan(sc);
  Out out;
  Split sp = make_split(cfg, ss::SplitBudget{}, &out, ss::SplitHooks{&Delay::wait, nullptr, nullptr});
  if (sp.s == nullptr) return r;
  drive_threads(sp.s, scan);
  r.stats = sp.s->total_stats();
  r.all = std::move(scan.points);
  r.kept = std::move(out.pts);
  for (const auto& [lane, code, travel, n] : out.cells) r.cells[{lane, code, travel}] += n;
  return r;
}

struct Rec {
  unsigned char b[sizeof(ss::Point)];
  bool operator<(const Rec& o) const { return std::memcmp(b, o.b, sizeof b) < 0; }
};
std::vector<Rec> records(const std::vector<ss::Point>& p) {
  std::vector<Rec> v(p.size());
  for (std::size_t i = 0; i < p.size(); ++i) std::memcpy(v[i].b, &p[i], sizeof(ss::Point));
  std::sort(v.begin(), v.end());
  return v;
}

struct QualityCase {
  const char* name;
  ss::SimConfig sc;
};
void PrintTo(const QualityCase& c, std::ostream* os) { *os << c.name; }
std::vector<QualityCase> quality_cases() {
  auto base = [] {
    ss::SimConfig s;
    s.length_mm = 120.0f;
    return s;
  };
  std::vector<QualityCase> v;
  v.push_back({"default", base()});
  { auto s = base(); s.seed = 1234; s.points_per_profile = 520; s.travel_step_mm = 0.25f; v.push_back({"square_025_grid", s}); }
  { auto s = base(); s.tilt_deg = 3.0f; s.warp_mm = 2.0f; v.push_back({"tilted_and_warped", s}); }
  { auto s = base(); s.seed = 3; s.warp_mm = 5.0f; s.tilt_deg = 5.0f; s.range_noise_mm = 0.03f; v.push_back({"heavy_warp", s}); }
  return v;
}

}  // namespace

class SplitQuality : public ::testing::TestWithParam<QualityCase> {};

// Table2's bounds with two lanes: weld retention >= 3x the bounding box's (one thread), surface
// error max <= 2x and mean <= 1.5x, the keep at 15%; kept points are distinct original points.
TEST_P(SplitQuality, TwoLanesHoldTheTable2Bounds) {
  const QualityCase& c = GetParam();
#if defined(SEAMSTREAM_RANGE_SUBSET)
  // The sanitizer build: two of the four (the lanes' code is the same on each; 5-8 s a scan there).
  if (std::string(c.name) != "default" && std::string(c.name) != "heavy_warp")
    GTEST_SKIP() << "the sanitizer build runs 2 of the 4 scans (default, heavy_warp); the release build runs all";
#endif
  const SplitRun oct = run_split(c.sc, octree15());
  const auto box = ss::run_method_on_sim(c.sc, ss::Mode::kBoundingBox, 0.15f, true);
  ASSERT_GT(oct.kept.size(), 1000u);
  std::size_t measured = 0, weld_in = 0, weld_kept = 0;
  std::vector<ss::Point> surface;
  for (const ss::Point& p : oct.all) {
    measured += ss::is_finite(p);
    weld_in += ss::sim_label(p.tag) == ss::SimLabel::kWeld;
    if (ss::sim_label(p.tag) != ss::SimLabel::kOutlier) surface.push_back(p);
  }
  for (const ss::Point& p : oct.kept) weld_kept += ss::sim_label(p.tag) == ss::SimLabel::kWeld;
  const double keep = static_cast<double>(oct.kept.size()) / static_cast<double>(measured);
  const double ratio = (static_cast<double>(weld_kept) / static_cast<double>(weld_in)) / box.weld.rate();
  const ss::GeometricError err = ss::geometric_error(surface, oct.kept);
  const double max_ratio = err.max_mm / box.error_surface.max_mm, mean_ratio = err.mean_mm / box.error_surface.mean_mm;
  std::printf("[%s, 2 lanes] keep %.4f, weld ratio %.2f, surface error max %.3f mm (%.2fx), mean %.4f mm (%.2fx)\n", c.name,
              keep, ratio, err.max_mm, max_ratio, err.mean_mm, mean_ratio);
  EXPECT_NEAR(keep, 0.15, 0.01);
  EXPECT_GE(ratio, 3.0);
  EXPECT_LE(max_ratio, 2.0);
  EXPECT_LE(mean_ratio, 1.5);
  EXPECT_TRUE(oct.stats.balanced());
  const std::vector<Rec> in = records(oct.all), out = records(oct.kept);
  EXPECT_TRUE(std::adjacent_find(out.begin(), out.end(), [](const Rec& a, const Rec& b) { return !(a < b) && !(b < a); }) ==
              out.end()) << "a point kept twice";
  EXPECT_TRUE(std::includes(in.begin(), in.end(), out.begin(), out.end())) << "a kept point is not an input point";
}

INSTANTIATE_TEST_SUITE_P(SimulatorRange, SplitQuality, ::testing::ValuesIn(quality_cases()),
                         [](const ::testing::TestParamInfo<QualityCase>& i) { return std::string(i.param.name); });

// Table2Floor with two lanes: at 2% kept every finished cell of every lane keeps a point; without
// the floor some keep none (the check can fail).
TEST(SplitQualityFloor, EveryCellOfEveryLaneKeepsOne) {
  ss::SimConfig sc;
  sc.length_mm = 60.0f;
  ss::Config cfg;
  cfg.target_keep = 0.02f;
  const SplitRun r = run_split(sc, cfg);
  const std::uint64_t stat_cells = r.stats.cells_flat + r.stats.cells_steep;
  ASSERT_GT(stat_cells, 100u);
  std::uint64_t none = 0;
  for (const auto& [k, n] : r.cells) none += n == 0;
  EXPECT_EQ(none, 0u);
  EXPECT_EQ(r.cells.size(), stat_cells);
  cfg.cell_floor = false;
  const SplitRun off = run_split(sc, cfg);
  std::uint64_t off_none = 0;
  for (const auto& [k, n] : off.cells) off_none += n == 0;
  EXPECT_LT(off.cells.size() - off_none, off.stats.cells_flat + off.stats.cells_steep);
}
