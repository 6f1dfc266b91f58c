// Closed loop: `seamstream run --source file: --seam --robot rsi://|egm://` against the independent
// robot simulators (examples/robot_sim), on scans the correction stage was not tuned on: a yawed
// plate (the seam drifts 5 mm sideways over 100 mm), a ramp of 1 mm rise over 5 mm of travel, a
// tacked plate. After the first 20 mm of travel the TCP must stay on the true root within 0.1 mm RMS
// and 0.3 mm max (the simulator's own measure), at lags 0, 2 and 5, on both sides.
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

const std::string kDir = SEAMSTREAM_LOOP_DIR;

// The scans, made once: 125 mm of T-joint (two sensors, one a weld side), plain and tacked.
void scans() {
  ASSERT_EQ(std::system(("mkdir -p " + kDir).c_str()), 0);
  const std::string sim = std::string(SEAMSTREAM_CLI) + " sim --length-mm 125 --points-per-profile 400 --quiet ";
  for (const char* n : {"plain", "tack"}) {
    const std::string base = kDir + "/" + n;
    const std::string extra = std::string(n) == "tack" ? "--tack-every-mm 25 --seed 11 " : "--seed 5 ";
    ASSERT_TRUE(loop::make_once(base + ".ply", "cd " + kDir + " && " + sim + extra + "--truth-seam " + base + ".tmp.csv " + base +
                                                   ".tmp.ply > /dev/null && mv " + base + ".tmp.csv " + base + ".csv && mv " +
                                                   base + ".tmp.ply " + base + ".ply"));
  }
}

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
  const std::string w = kDir + "/" + tag;
  const std::string scan = kDir + (c.geo == Geo::kTack ? "/tack" : "/plain");
  const loop::M4 m = transform_of(c.geo);
  loop::write_transform(w + ".xf", m);
  std::array<double, 3> first{};
  loop::write_truth(scan + ".csv", c.side, m, w + ".truth.csv", &first);
  std::string url = c.iface == If::kEgm ? "egm://127.0.0.1:0?max_step_mm=2&" : "rsi://127.0.0.1:0?";
  url += "side=" + std::to_string(c.side) + "&max_total_mm=50";
  if (c.iface == If::kRsiAbsolute) url += "&mode=absolute";
  const pid_t ss = loop::spawn({SEAMSTREAM_CLI, "run", "--source", "file:" + scan + ".ply", "--seam", "--transform", w + ".xf",
                                "--robot", url, "--robot-idle-ms", "400", "--stats", "--quiet"},
                               w + ".run.json", w + ".run.err");
  ASSERT_GT(ss, 0);
  const int port = loop::port_of(loop::wait_line(w + ".run.err", "listening on", 20));
  ASSERT_GT(port, 0) << loop::read_file(w + ".run.err");
  ASSERT_FALSE(loop::wait_line(w + ".run.err", "seam vertices from", 60).empty()) << loop::read_file(w + ".run.err");
  // The robot starts 1.5 mm to the side of the seam and 1 mm above it.
  char start[96];
  std::snprintf(start, sizeof start, "%.4f,%.4f,%.4f", first[0], first[1] + 1.5, first[2] + 1.0);
  // The simulated controller runs real-time as a controller does (chrt), so that a loaded host's
  // scheduling does not make its own deadlines late.
  std::vector<std::string> a = {"/usr/bin/chrt", "-f", "10"};
  if (c.iface == If::kEgm) {
    for (const std::string& x : {std::string(SEAMSTREAM_EGM_SIM), std::string("--cycle-ms"), std::to_string(c.cycle_ms),
                                 std::string("--speed"), std::string("20"), std::string("--time-scale"),
                                 std::string(c.cycle_ms == 24 ? "3" : "6")})
      a.push_back(x);
  } else {
    for (const std::string& x : {std::string(SEAMSTREAM_RSI_SIM), std::string("--mode"),
                                 std::string(c.iface == If::kRsiRelative ? "relative" : "absolute"), std::string("--speed"),
                                 std::string("50"), std::string("--time-scale"), std::string("2")})
      a.push_back(x);
  }
  for (const std::string& x : {std::string("--sensor"), "127.0.0.1:" + std::to_string(port), std::string("--start"),
                               std::string(start), std::string("--dir"), std::string("1,0,0"), std::string("--length"),
                               std::string("100"), std::string("--lag"), std::to_string(c.lag), std::string("--truth"),
                               w + ".truth.csv", std::string("--settle-mm"), std::string("20"), std::string("--log"),
                               w + ".robot.csv"})
    a.push_back(x);
  const pid_t sim = loop::spawn(a, w + ".sim.json", w + ".sim.err");
  ASSERT_GT(sim, 0);
  EXPECT_EQ(loop::wait_exit(sim), 0) << loop::read_file(w + ".sim.err");
  EXPECT_EQ(loop::wait_exit(ss), 0) << loop::read_file(w + ".run.err");
  const auto sj = nlohmann::json::parse(loop::read_file(w + ".sim.json"));
  const auto rj = nlohmann::json::parse(loop::read_file(w + ".run.json"));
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
  // No answer later than the cycle by seamstream's clock; the controller's own count may add a
  // cycle the loaded host delayed (at most 1%).
  EXPECT_EQ(r["late"].get<int>(), 0);
  EXPECT_LE(sj["late"].get<int>() * 100, sj["cycles"].get<int>());
}

std::vector<Case> cases(If i, std::vector<int> cycles) {
  std::vector<Case> v;
  for (int cy : cycles)
    for (Geo g : {Geo::kYaw, Geo::kRamp, Geo::kTack})
      for (int side : {-1, 1})
        for (int lag : {0, 2, 5}) v.push_back({i, cy, g, side, lag});
  return v;
}

INSTANTIATE_TEST_SUITE_P(RsiRelative, ClosedLoop, testing::ValuesIn(cases(If::kRsiRelative, {4})), name);
INSTANTIATE_TEST_SUITE_P(RsiAbsolute, ClosedLoop, testing::ValuesIn(cases(If::kRsiAbsolute, {4})), name);
INSTANTIATE_TEST_SUITE_P(Egm, ClosedLoop, testing::ValuesIn(cases(If::kEgm, {24, 48, 120})), name);

}  // namespace
