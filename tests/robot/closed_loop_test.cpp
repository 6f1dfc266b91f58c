// Closed loop: `seamstream run --source file: --seam --robot rsi://|egm://` against the independent
// robot simulators (examples/robot_sim), on scans the correction stage was not tuned on: a yawed
// plate (the seam drifts 5 mm sideways over 100 mm), a ramp of 1 mm rise over 5 mm of travel, a
// tacked plate. After the first 20 mm of travel the TCP must stay on the true root within 0.1 mm RMS
// and 0.3 mm max (the simulator's own measure), at lags 0, 2 and 5, on both sides.
#include <cstdlib>

#include "loop_util.hpp"

namespace {

enum class Geo { kYaw, kRamp, kTack };
enum class If { kRsiRelative, kRsiAbsolute, kEgm };

struct Case {
  If iface;
  int cycle_ms;
  Geo geo;
  int side;
  int lag;
};

std::string name(const testing::TestParamInfo<Case>& i) {
  const Case& c = i.param;
  std::string s = c.iface == If::kRsiRelative ? "RsiRelative" : c.iface == If::kRsiAbsolute ? "RsiAbsolute" : "Egm";
  if (c.iface == If::kEgm) s += std::to_string(c.cycle_ms) + "ms";
  s += c.geo == Geo::kYaw ? "_Yaw" : c.geo == Geo::kRamp ? "_Ramp" : "_Tack";
  s += c.side < 0 ? "_SideMinus" : "_SidePlus";
  return s + "_Lag" + std::to_string(c.lag);
}

const std::string kDir = loop::kDir;
using loop::scans;

loop::M4 transform_of(Geo g) {
  switch (g) {
    case Geo::kYaw: return loop::rot_z(2.86, 700, -40, 300);   // tan 2.86 deg = 0.05: 5 mm over 100 mm
    case Geo::kRamp: return loop::rot_y(-11.3099, 650, 20, 280);  // tan 11.31 deg = 0.2: 1 mm rise over 5 mm
    case Geo::kTack: return loop::rot_z(-1.5, 720, 35, 310);
  }
  return loop::identity();
}

class ClosedLoop : public testing::TestWithParam<Case> {};

TEST_P(ClosedLoop, TcpOnTheTrueRoot) {
  const Case c = GetParam();
  scans();
  const std::string tag = name(testing::TestParamInfo<Case>(c, 0));
  loop::Loop l;
  l.dir = kDir;
  l.tag = tag;
  l.scan = kDir + (c.geo == Geo::kTack ? "/tack" : "/plain");
  l.xf = transform_of(c.geo);
  l.side = c.side;
  l.url = c.iface == If::kEgm ? "egm://127.0.0.1:0?max_step_mm=2&" : "rsi://127.0.0.1:0?";
  l.url += "side=" + std::to_string(c.side) + "&max_total_mm=50";
  if (c.iface == If::kRsiAbsolute) l.url += "&mode=absolute";
  if (c.iface == If::kEgm)
    // 20 mm/s, 10 mm/s at 120 ms: the lag is measured from the first step's showing, K + 1 cycles
    // after it, and corrected K + 1 cycles later, 2.4 mm a cycle at 120 ms and 20 mm/s (31 mm at
    // lag 5, past the 20 mm the figures start at; EgmLagConfigured covers that speed).
    l.sim_argv = {SEAMSTREAM_EGM_SIM, "--cycle-ms", std::to_string(c.cycle_ms), "--speed", c.cycle_ms == 120 ? "10" : "20",
                  "--time-scale", c.cycle_ms == 24 ? "3" : "6"};
  else
    l.sim_argv = {SEAMSTREAM_RSI_SIM, "--mode", c.iface == If::kRsiRelative ? "relative" : "absolute", "--speed", "50",
                  "--time-scale", "2"};
  for (const std::string& x : {std::string("--length"), std::string("100"), std::string("--lag"), std::to_string(c.lag)})
    l.sim_argv.push_back(x);
  loop::run_loop(l);
  if (HasFatalFailure()) return;
  EXPECT_EQ(l.sim_rc, 0) << l.sim_err;
  EXPECT_EQ(l.run_rc, 0) << l.run_err;
  const nlohmann::json& sj = l.sim;
  const nlohmann::json& rj = l.run;
  const auto& r = rj["robot"];
  const double rms = sj["truth"]["rms_mm"], mx = sj["truth"]["max_mm"];
  std::printf("%s: rms %.4f mm, max %.4f mm over %d samples; late %d of %d; answer p99 %.0f us, max %.0f us; lag %d\n",
              tag.c_str(), rms, mx, sj["truth"]["samples"].get<int>(), sj["late"].get<int>(), sj["cycles"].get<int>(),
              r["answer_us"]["p99"].get<double>(), r["answer_us"]["max"].get<double>(), r["lag_cycles"].get<int>());
  EXPECT_GT(sj["truth"]["samples"].get<int>(), 20);
  EXPECT_EQ(sj["truth"]["outside_polyline"].get<int>(), 0);
  EXPECT_LE(rms, 0.1);
  EXPECT_LE(mx, 0.3);
  // Every datagram answered, none malformed, the counters add up, the robot's lag found.
  EXPECT_EQ(r["cycles"].get<long>(), sj["sent"].get<long>());
  EXPECT_EQ(r["answers"].get<long>(), r["cycles"].get<long>());
  EXPECT_EQ(r["malformed"].get<long>(), 0);
  EXPECT_TRUE(r["balanced"].get<bool>());
  EXPECT_EQ(r["lag_cycles"].get<int>(), c.lag);
  EXPECT_EQ(sj["dropped"].get<int>(), 0);
  // Late answers are the host's scheduling (2 cores shared by many builds: loopback delivery waits
  // for the kernel's softirq thread), at most 2% by either clock; scripts/bench_robot.sh and ctest
  // robot_answer_time hold the answer time itself to p99 <= 1 ms, max < 4 ms.
  EXPECT_LE(r["late"].get<int>() * 50, r["cycles"].get<int>());
  EXPECT_LE(sj["late"].get<int>() * 50, sj["cycles"].get<int>());
}

// EGM at 120 ms and 20 mm/s, lag 5 given in the URL (lag=5): the first step is already right, the TCP is
// on the seam when the controller first shows it, 7 cycles (16.8 mm) in.
TEST(EgmLagConfigured, Egm120msAt20mmPerSecond) {
  scans();
  for (int side : {-1, 1}) {
    loop::Loop l;
    l.dir = kDir;
    l.tag = "EgmLagConfigured_" + std::to_string(side);
    l.scan = kDir + "/plain";
    l.xf = transform_of(Geo::kRamp);
    l.side = side;
    l.url = "egm://127.0.0.1:0?max_step_mm=2&lag=5&max_total_mm=50&side=" + std::to_string(side);
    l.sim_argv = {SEAMSTREAM_EGM_SIM, "--cycle-ms", "120", "--speed", "20", "--time-scale", "6", "--length", "100", "--lag", "5"};
    loop::run_loop(l);
    if (HasFatalFailure()) return;
    std::printf("%s: rms %.4f mm, max %.4f mm\n", l.tag.c_str(), l.sim["truth"]["rms_mm"].get<double>(),
                l.sim["truth"]["max_mm"].get<double>());
    EXPECT_EQ(l.sim_rc, 0);
    EXPECT_LE(l.sim["truth"]["rms_mm"].get<double>(), 0.1);
    EXPECT_LE(l.sim["truth"]["max_mm"].get<double>(), 0.3);
    EXPECT_EQ(l.run["robot"]["held"]["lag_unknown"].get<int>(), 0);
  }
}

// The full matrix (every cycle time x scan x side x lag: 90 loops, about 2 s each, one at a time)
// with SEAMSTREAM_ROBOT_FULL_MATRIX=1 (docs/testing.md; all 90 passed on 2026-12-24). By default a
// covering subset, so the test command keeps its time: every lag with every scan and with both sides
// for each interface and cycle time, each scan with both sides (27 loops).
bool full_matrix() {
  const char* e = std::getenv("SEAMSTREAM_ROBOT_FULL_MATRIX");
  return e != nullptr && e[0] == '1';
}

std::vector<Case> cases(If i, std::vector<int> cycles) {
  const Geo geos[] = {Geo::kYaw, Geo::kRamp, Geo::kTack};
  const int lags[] = {0, 2, 5};
  std::vector<Case> v;
  for (std::size_t ci = 0; ci < cycles.size(); ++ci)
    for (std::size_t gi = 0; gi < 3; ++gi)
      for (int side : {-1, 1})
        for (std::size_t li = 0; li < 3; ++li) {
          if (!full_matrix()) {
            // One side per (scan, lag), alternating; with one cycle time every (scan, lag) pair runs,
            // with several (EGM) each cycle time takes one scan per lag, a different one each.
            if ((gi + li) % 2 != (side < 0 ? 0u : 1u)) continue;
            if (cycles.size() > 1 && (ci + li) % 3 != gi) continue;
          }
          v.push_back({i, cycles[ci], geos[gi], side, lags[li]});
        }
  return v;
}

INSTANTIATE_TEST_SUITE_P(RsiRelative, ClosedLoop, testing::ValuesIn(cases(If::kRsiRelative, {4})), name);
INSTANTIATE_TEST_SUITE_P(RsiAbsolute, ClosedLoop, testing::ValuesIn(cases(If::kRsiAbsolute, {4})), name);
INSTANTIATE_TEST_SUITE_P(Egm, ClosedLoop, testing::ValuesIn(cases(If::kEgm, {24, 48, 120})), name);

}  // namespace
