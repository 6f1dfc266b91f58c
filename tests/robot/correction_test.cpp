// The correction stage (lib/include/seamstream/robot/correction.hpp), by hand-computed cases and
// against a delayed robot model: p(n) = programmed(n) + T(n-1-K), T the total the robot applied.
#include "seamstream/robot/correction.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <deque>
#include <memory>
#include <vector>

namespace rb = seamstream::robot;
namespace sm = seamstream::seam;

namespace {

struct Stage {
  std::unique_ptr<unsigned char[]> mem;
  rb::CorrectionStage* s = nullptr;
  explicit Stage(const rb::CorrectionConfig& c) {
    const std::size_t n = rb::CorrectionStage::required_bytes(c);
    mem.reset(new unsigned char[n + 16]);
    seamstream::Status st;
    s = rb::CorrectionStage::create(c, seamstream::align_up(mem.get(), 16), n, &st);
    EXPECT_EQ(st, seamstream::Status::kOk);
  }
  rb::CorrectionStage* operator->() { return s; }
};

sm::SeamVertex vtx(double x, double y, double z, int side = -1, std::uint64_t ts = 0) {
  sm::SeamVertex v;
  v.side = static_cast<std::int8_t>(side);
  v.joints = 10;
  v.travel_mm = x;
  v.timestamp_ns = ts;
  v.root[0] = static_cast<float>(x), v.root[1] = static_cast<float>(y), v.root[2] = static_cast<float>(z);
  v.dir[2] = 1.0f;      // torch up
  v.tangent[0] = 1.0f;  // along x
  return v;
}

// A robot along +x at `step` mm a cycle, its correction showing `lag` cycles late.
struct Robot {
  double step = 0.2;
  int lag = 0;
  rb::CorrMode mode = rb::CorrMode::kRelative;
  std::vector<std::array<double, 3>> totals;  // T(j) the robot applied after cycle j
  std::array<double, 3> tcp(std::size_t n) const {
    std::array<double, 3> p = {static_cast<double>(n) * step, 0, 0};
    const long j = static_cast<long>(n) - 1 - lag;
    if (j >= 0)
      for (int i = 0; i < 3; ++i) p[static_cast<std::size_t>(i)] += totals[static_cast<std::size_t>(j)][static_cast<std::size_t>(i)];
    return p;
  }
  void apply(const rb::CycleOut& o) {
    std::array<double, 3> t = totals.empty() ? std::array<double, 3>{0, 0, 0} : totals.back();
    for (int i = 0; i < 3; ++i)
      t[static_cast<std::size_t>(i)] = mode == rb::CorrMode::kRelative ? t[static_cast<std::size_t>(i)] + o.corr_mm[i] : o.corr_mm[i];
    totals.push_back(t);
  }
  rb::CycleOut run(rb::CorrectionStage* s, std::uint64_t now_ns = 0) {
    rb::CycleIn in;
    const auto p = tcp(totals.size());
    for (int i = 0; i < 3; ++i) in.tcp_mm[i] = p[static_cast<std::size_t>(i)];
    in.now_ns = now_ns;
    rb::CycleOut o;
    s->cycle(in, &o);
    apply(o);
    return o;
  }
};

TEST(Correction, CreateRefusesBadConfigAndMemory) {
  rb::CorrectionConfig c;
  c.side = 0;
  EXPECT_EQ(rb::CorrectionStage::required_bytes(c), 0u);
  c.side = 1;
  c.gain = 1.5f;
  EXPECT_EQ(rb::CorrectionStage::required_bytes(c), 0u);
  c.gain = 1.0f;
  const std::size_t n = rb::CorrectionStage::required_bytes(c);
  ASSERT_GT(n, 0u);
  std::vector<unsigned char> buf(n + 32);
  unsigned char* mem = static_cast<unsigned char*>(seamstream::align_up(buf.data(), 16));
  seamstream::Status st;
  EXPECT_EQ(rb::CorrectionStage::create(c, mem + 1, n, &st), nullptr);
  EXPECT_EQ(st, seamstream::Status::kMisaligned);
  EXPECT_EQ(rb::CorrectionStage::create(c, mem, n - 1, &st), nullptr);
  EXPECT_EQ(st, seamstream::Status::kBufferTooSmall);
  EXPECT_NE(rb::CorrectionStage::create(c, mem, n, &st), nullptr);
}

// Vertices y = x / 10; the robot at 0, 0.2, 0.4, 0.6 on x. The direction is known at the 4th cycle
// (0.6 mm >= 0.5 mm of motion); the aim is one step ahead, x = 0.8: y = 0.08.
TEST(Correction, FirstAimInterpolatesOneStepAhead) {
  rb::CorrectionConfig c;
  c.mode = rb::CorrMode::kAbsolute;
  c.lag_cycles = 0;
  c.max_gap_mm = 20;
  Stage s(c);
  s->push_vertex(vtx(0, 0, 0));
  s->push_vertex(vtx(10, 1, 0));
  Robot r;
  r.mode = c.mode;
  for (int i = 0; i < 3; ++i) EXPECT_EQ(r.run(s.s).state, rb::CycleState::kNoMotion);
  const rb::CycleOut o = r.run(s.s);
  EXPECT_EQ(o.state, rb::CycleState::kTracking);
  EXPECT_NEAR(o.corr_mm[0], 0.0, 1e-12);
  EXPECT_NEAR(o.corr_mm[1], 0.08, 1e-7);
  EXPECT_NEAR(o.corr_mm[2], 0.0, 1e-12);
  EXPECT_NEAR(o.dir[0], 1.0, 1e-12);
  EXPECT_EQ(s->stats().held_no_motion, 3u);
  EXPECT_TRUE(s->stats().balanced());
}

// A yawed seam: its aim has a component along x (the vertex nearest in travel is not straight
// across), the correction never does.
TEST(Correction, OnlyAcrossTheMotion) {
  rb::CorrectionConfig c;
  c.lag_cycles = 0;
  c.mode = rb::CorrMode::kAbsolute;
  c.max_step_mm = 10;
  Stage s(c);
  for (int x = 0; x <= 20; ++x) {
    sm::SeamVertex v = vtx(x, 3 + 0.2 * x, -1);
    v.tangent[0] = 0.98058f, v.tangent[1] = 0.19612f;
    s->push_vertex(v);
  }
  Robot r;
  r.mode = c.mode;
  for (int i = 0; i < 40; ++i) {
    const rb::CycleOut o = r.run(s.s);
    if (o.state != rb::CycleState::kTracking) continue;
    EXPECT_EQ(o.corr_mm[0], 0.0);
    // The seam at the TCP's travel one step on: y = 3 + 0.2 x.
    const double x = static_cast<double>(r.totals.size()) * 0.2;
    EXPECT_NEAR(o.corr_mm[1], 3 + 0.2 * x, 1e-5);
    EXPECT_NEAR(o.corr_mm[2], -1, 1e-6);
  }
}

// The first step is clamped to 0.5 mm along the error (0, 2, -1) / sqrt(5); then the robot, at each
// lag, reaches the seam without passing it (y rises monotonically to 2) and stays there.
TEST(Correction, RelativeNeitherOvershootsNorWindsUpAtLag0To5) {
  for (int lag : {0, 1, 2, 3, 4, 5}) {
    for (int estimate : {0, 1}) {
      SCOPED_TRACE("lag " + std::to_string(lag) + (estimate ? " estimated" : " configured"));
      rb::CorrectionConfig c;
      c.lag_cycles = static_cast<std::int8_t>(estimate ? -1 : lag);
      Stage s(c);
      for (int x = 0; x <= 100; ++x) s->push_vertex(vtx(x, 2, -1));
      Robot r;
      r.lag = lag;
      bool first = true;
      double prev_y = 0;
      for (int n = 0; n < 300; ++n) {
        const rb::CycleOut o = r.run(s.s);
        if (o.state == rb::CycleState::kTracking && first && (o.corr_mm[1] != 0 || o.corr_mm[2] != 0)) {
          first = false;
          EXPECT_NEAR(o.corr_mm[1], 0.5 * 2 / std::sqrt(5.0), 1e-12);
          EXPECT_NEAR(o.corr_mm[2], -0.5 / std::sqrt(5.0), 1e-12);
          EXPECT_TRUE(o.clamped);
        }
        const auto p = r.tcp(r.totals.size());
        EXPECT_LE(p[1], 2 + 1e-9) << "cycle " << n;
        EXPECT_GE(p[1], prev_y - 1e-9) << "cycle " << n;
        prev_y = p[1];
        if (n > 60) {
          EXPECT_NEAR(p[1], 2, 1e-6) << "cycle " << n;
          EXPECT_NEAR(p[2], -1, 1e-6) << "cycle " << n;
        }
      }
      EXPECT_FALSE(first);
      EXPECT_EQ(s->lag(), lag);
      EXPECT_TRUE(s->stats().balanced());
    }
  }
}

// Against RIst alone (the error at the TCP sent again every cycle) the same robot at lag 5 would
// pass the seam: the stage's total is what stops it. The robot's own model shows it: a naive
// increment of the whole error at lag 5 reaches 6 x the first step before the robot moves.
TEST(Correction, NaiveIncrementWouldWindUpTheModelDoes) {
  Robot r;
  r.lag = 5;
  for (int n = 0; n < 12; ++n) {
    const auto p = r.tcp(r.totals.size());
    rb::CycleOut o;
    o.corr_mm[1] = std::min(0.5, 2 - p[1]);
    r.apply(o);
  }
  EXPECT_GT(r.tcp(r.totals.size())[1], 2.5);  // the model can tell a wound-up loop
}

TEST(Correction, DeadbandAndTotalClamp) {
  rb::CorrectionConfig c;
  c.lag_cycles = 0;
  c.deadband_mm = 0.01f;
  c.max_total_mm = 3.0f;
  c.max_step_mm = 10.0f;
  Stage s(c);
  for (int x = 0; x <= 100; ++x) s->push_vertex(vtx(x, 0.005, 0));  // inside the deadband
  Robot r;
  for (int n = 0; n < 10; ++n) {
    const rb::CycleOut o = r.run(s.s);
    EXPECT_EQ(o.corr_mm[1], 0.0);
  }
  EXPECT_EQ(s->stats().deadband, 7u);  // 10 cycles, 3 without motion
  Stage s2(c);
  for (int x = 0; x <= 100; ++x) s2->push_vertex(vtx(x, 30, 40));
  Robot r2;
  for (int n = 0; n < 10; ++n) r2.run(s2.s);
  const auto& t = r2.totals.back();
  EXPECT_NEAR(std::hypot(t[1], t[2]), 3.0, 1e-12);
  EXPECT_NEAR(t[1] / t[2], 0.75, 1e-12);
  EXPECT_EQ(s2->stats().clamped_total, 7u);
  EXPECT_NEAR(s2->stats().largest_mm, 3.0, 1e-12);
}

// No seam before x = 2, the seam lost between 4 and 10 (a lost vertex), the end at 12: held by
// reason; with ramp-to-zero the lost stretch brings the total down 0.05 mm a cycle.
TEST(Correction, HoldsByReasonAndRamps) {
  for (auto mode : {rb::OnLoss::kHold, rb::OnLoss::kRampToZero}) {
    rb::CorrectionConfig c;
    c.lag_cycles = 0;
    c.on_loss = mode;
    c.max_step_mm = 5;
    c.max_gap_mm = 2;
    Stage s(c);
    s->push_vertex(vtx(2.1, 1, 0));
    s->push_vertex(vtx(3.1, 1, 0));
    s->push_vertex(vtx(4.1, 1, 0));
    sm::SeamVertex lost;
    lost.side = -1;
    lost.events = sm::kSeamLost;
    s->push_vertex(lost);
    s->push_vertex(vtx(10.1, 1, 0));
    s->push_vertex(vtx(11.1, 1, 0));
    s->push_vertex(vtx(12.1, 1, 0));
    s->end_of_source();
    Robot r;
    double held_total = -1;
    for (int n = 0; n < 80; ++n) {
      const double x_aim = static_cast<double>(n + 1) * 0.2;
      const rb::CycleOut o = r.run(s.s);
      if (n < 3) continue;  // no motion yet
      const rb::CycleState want = x_aim < 2.1 ? rb::CycleState::kNoSeamYet : x_aim < 4.1 ? rb::CycleState::kTracking
                                : x_aim < 10.1 ? rb::CycleState::kLost : x_aim < 12.1 ? rb::CycleState::kTracking
                                                                         : rb::CycleState::kEnded;
      ASSERT_EQ(o.state, want) << "cycle " << n << " aim x " << x_aim;
      if (o.state == rb::CycleState::kLost) {
        if (mode == rb::OnLoss::kHold) {
          EXPECT_EQ(o.total_mm[1], 1.0);
        } else if (held_total >= 0) {
          EXPECT_NEAR(o.total_mm[1], std::max(0.0, held_total - 0.05), 1e-8);  // ramp_mm is a float
        }
        held_total = o.total_mm[1];
      }
    }
    const auto& st = s->stats();
    EXPECT_EQ(st.vertices, 6u);
    EXPECT_EQ(st.vertices_lost, 1u);
    EXPECT_EQ(st.held_no_seam, 7u);  // aims 0.8 .. 2.0
    EXPECT_EQ(st.held_lost, 30u);    // aims 4.2 .. 10.0
    EXPECT_EQ(st.held_ended, 80u - 3 - 7 - 10 - 30 - 10);  // aims from 12.2 on
    EXPECT_TRUE(st.balanced());
  }
}

// A lost vertex between two vertices 1 mm apart (closer than max_gap_mm): the seam is still lost
// between them, and only there; a side's new start (after its lost vertex) breaks it the same way.
TEST(Correction, LostVertexBreaksTheSeamEvenWhenClose) {
  rb::CorrectionConfig c;
  c.lag_cycles = 0;
  c.mode = rb::CorrMode::kAbsolute;
  c.max_step_mm = 5;
  Stage s(c);
  for (int x = 0; x <= 20; ++x) {
    if (x == 6) {
      sm::SeamVertex lost;
      lost.side = -1;
      lost.events = sm::kSeamLost;
      s->push_vertex(lost);
    }
    sm::SeamVertex v = vtx(x + 0.1, 1, 0);
    if (x == 12) v.events = sm::kSeamStart;  // tracking started again without a lost vertex seen
    s->push_vertex(v);
  }
  Robot r;
  r.mode = c.mode;
  for (int n = 0; n < 90; ++n) {
    const double x_aim = static_cast<double>(n + 1) * 0.2;
    const rb::CycleOut o = r.run(s.s);
    if (n < 3 || x_aim < 0.1) continue;
    const bool lost = (x_aim > 5.1 && x_aim < 6.1) || (x_aim > 11.1 && x_aim < 12.1);
    EXPECT_EQ(o.state, lost ? rb::CycleState::kLost : rb::CycleState::kTracking) << "aim x " << x_aim;
  }
}

// EGM's age: now - the older vertex's time; older than max_age_ms: lost, counted stale.
TEST(Correction, AgeAndStaleVertices) {
  rb::CorrectionConfig c;
  c.lag_cycles = 0;
  c.max_age_ms = 100;
  Stage s(c);
  for (int x = 0; x <= 50; ++x) s->push_vertex(vtx(x, 1, 0, -1, static_cast<std::uint64_t>(x) * 10000000ull));
  Robot r;
  for (int n = 0; n < 3; ++n) r.run(s.s, 0);
  // Aim at x = 0.8, between the vertices of 0 ms and 10 ms: age from 0.
  rb::CycleOut o = r.run(s.s, 57000000ull);
  EXPECT_EQ(o.state, rb::CycleState::kTracking);
  EXPECT_EQ(o.age_ms, 57u);
  o = r.run(s.s, 250000000ull);
  EXPECT_EQ(o.state, rb::CycleState::kLost);
  EXPECT_EQ(o.age_ms, 240u);  // the aim at x = 1.0: the vertices of 10 and 20 ms
  EXPECT_EQ(s->stats().stale, 1u);
}

TEST(Correction, OtherSideAndBadVerticesCounted) {
  rb::CorrectionConfig c;
  c.side = 1;
  Stage s(c);
  s->push_vertex(vtx(0, 0, 0, -1));
  sm::SeamVertex v = vtx(1, 0, 0, 1);
  v.root[1] = NAN;
  s->push_vertex(v);
  s->push_vertex(vtx(2, 0, 0, 1));
  EXPECT_EQ(s->stats().vertices_other_side, 1u);
  EXPECT_EQ(s->stats().vertices_bad, 1u);
  EXPECT_EQ(s->stats().vertices, 1u);
}

// Steps on the wire's quantum (RSI's 0.0001 mm): every step a multiple of it, the sum what the
// robot applied, and the TCP still lands on the seam within half a quantum.
TEST(Correction, QuantisedSteps) {
  rb::CorrectionConfig c;
  c.quantum_mm = 1e-4;
  Stage s(c);
  for (int x = 0; x <= 100; ++x) s->push_vertex(vtx(x, 1.23456789, 0.1 * x / 100.0));
  Robot r;
  r.lag = 2;
  for (int n = 0; n < 200; ++n) {
    const rb::CycleOut o = r.run(s.s);
    for (int i = 0; i < 3; ++i) EXPECT_NEAR(o.corr_mm[i] * 1e4, std::round(o.corr_mm[i] * 1e4), 1e-6);
  }
  EXPECT_NEAR(r.tcp(r.totals.size())[1], 1.23456789, 0.5e-4 + 1e-9);
}

// The robot silent for 10 cycles (the path went on): the history restarts, the direction and lag
// are kept, tracking goes on at once.
TEST(Correction, ResyncKeepsDirectionAndLag) {
  rb::CorrectionConfig c;
  Stage s(c);
  for (int x = 0; x <= 100; ++x) s->push_vertex(vtx(x, 1 + 0.01 * x, 0));
  Robot r;
  r.lag = 2;
  for (int n = 0; n < 60; ++n) r.run(s.s);
  ASSERT_EQ(s->lag(), 2);
  // 10 cycles the stage never saw: the robot's total stays.
  for (int n = 0; n < 10; ++n) r.totals.push_back(r.totals.back());
  s->resync();
  const rb::CycleOut o = r.run(s.s);
  EXPECT_EQ(o.state, rb::CycleState::kTracking);
  for (int n = 0; n < 20; ++n) r.run(s.s);
  const double x = static_cast<double>(r.totals.size()) * 0.2;
  EXPECT_NEAR(r.tcp(r.totals.size())[1], 1 + 0.01 * x, 1e-6);
  EXPECT_EQ(s->stats().resyncs, 1u);
}

}  // namespace
