// Bad input from the link against `seamstream run --robot`: the simulators' garbage (truncated XML,
// a wrong root, no IPOC, random bytes, oversize; truncated protobuf, empty, RSI XML at EGM), a second
// robot address, the robot silent mid-run and restarting from another port (its counter going on or
// starting again). Every bad datagram counted by its reason, none answered, the loop on the seam.
#include "loop_util.hpp"

#include <fstream>

namespace {

std::int64_t garbage(const nlohmann::json& sim, const char* kind) {
  return sim["garbage_sent"].contains(kind) ? sim["garbage_sent"][kind].get<std::int64_t>() : 0;
}

void common_checks(const loop::Loop& l) {
  const nlohmann::json& s = l.sim;
  const nlohmann::json& r = l.run["robot"];
  std::printf("%s: rms %.4f mm, max %.4f mm; malformed %lld, foreign %lld, restarts %lld, silences %lld, jumps %lld\n",
              l.tag.c_str(), s["truth"]["rms_mm"].get<double>(), s["truth"]["max_mm"].get<double>(),
              r["malformed"].get<long long>(), r["foreign"].get<long long>(), r["restarts"].get<long long>(),
              r["silences"].get<long long>(), r["ipoc_jumps"].get<long long>());
  EXPECT_EQ(l.sim_rc, 0) << l.sim_err;
  EXPECT_EQ(l.run_rc, 0) << l.run_err;
  EXPECT_LE(s["truth"]["rms_mm"].get<double>(), 0.1);
  EXPECT_LE(s["truth"]["max_mm"].get<double>(), 0.3);
  // Nothing but the robot's own cycles answered.
  EXPECT_EQ(s["second_source_answers"].get<int>(), 0);
  EXPECT_EQ(s["dropped"].get<int>(), 0);
  EXPECT_EQ(r["foreign"].get<std::int64_t>(), s["second_source_sent"].get<std::int64_t>());
  EXPECT_GT(r["foreign"].get<std::int64_t>(), 0);
  EXPECT_EQ(r["restarts"].get<int>(), 1);
  EXPECT_GE(r["silences"].get<int>(), 1);
  EXPECT_TRUE(r["balanced"].get<bool>());
  EXPECT_NE(l.run_err.find("silent for"), std::string::npos) << l.run_err;
  EXPECT_NE(l.run_err.find("back after"), std::string::npos) << l.run_err;
  EXPECT_NE(l.run_err.find("restarted from"), std::string::npos) << l.run_err;
}

loop::Loop base(const std::string& tag) {
  loop::scans();
  loop::Loop l;
  l.dir = loop::kDir;
  l.tag = tag;
  l.scan = loop::kDir + "/tack";
  l.xf = loop::rot_z(-1.5, 720, 35, 310);
  return l;
}

TEST(RobotFaults, RsiGarbageSecondRobotSilenceRestart) {
  loop::Loop l = base("Faults_Rsi");
  l.url = "rsi://127.0.0.1:0?side=-1";
  l.sim_argv = {SEAMSTREAM_RSI_SIM, "--speed", "50", "--length", "100", "--lag", "2", "--time-scale", "2",
                "--garbage-every", "7", "--second-source-every", "11", "--silent-at", "150", "--silent-for", "10",
                "--restart-at", "300"};
  loop::run_loop(l);
  if (HasFatalFailure()) return;
  common_checks(l);
  const nlohmann::json& s = l.sim;
  const nlohmann::json& bad = l.run["robot"]["malformed_by_reason"];
  EXPECT_EQ(s["garbage_answers"].get<int>(), 0);
  EXPECT_GT(garbage(s, "truncated_xml"), 0);
  EXPECT_EQ(bad["not_xml"].get<std::int64_t>(), garbage(s, "truncated_xml") + garbage(s, "random_bytes"));
  EXPECT_EQ(bad["wrong_root"].get<std::int64_t>(), garbage(s, "wrong_root"));
  EXPECT_EQ(bad["missing_ipoc"].get<std::int64_t>(), garbage(s, "missing_ipoc"));
  EXPECT_EQ(bad["oversize"].get<std::int64_t>(), garbage(s, "oversize"));
  EXPECT_EQ(l.run["robot"]["cycles"].get<std::int64_t>(), s["sent"].get<std::int64_t>());
}

TEST(RobotFaults, RsiAbsoluteRestartWithNewIpoc) {
  loop::Loop l = base("Faults_RsiReset");
  l.url = "rsi://127.0.0.1:0?side=1&mode=absolute";
  l.side = 1;
  l.sim_argv = {SEAMSTREAM_RSI_SIM, "--mode", "absolute", "--speed", "50", "--length", "100", "--lag", "5",
                "--time-scale", "2", "--second-source-every", "13", "--silent-at", "120", "--silent-for", "8",
                "--restart-at", "260", "--restart-counter", "reset"};
  loop::run_loop(l);
  if (HasFatalFailure()) return;
  common_checks(l);
  // The silence and the new base are jumps of the IPOC.
  EXPECT_GE(l.run["robot"]["ipoc_jumps"].get<int>(), 2);
}

TEST(RobotFaults, EgmGarbageSecondRobotSilenceRestart) {
  loop::Loop l = base("Faults_Egm");
  l.url = "egm://127.0.0.1:0?side=-1&max_step_mm=2";
  l.sim_argv = {SEAMSTREAM_EGM_SIM, "--cycle-ms", "48", "--speed", "20", "--length", "100", "--lag", "2",
                "--time-scale", "6", "--garbage-every", "3", "--second-source-every", "7", "--silent-at", "40",
                "--silent-for", "6", "--restart-at", "70", "--restart-counter", "reset"};
  loop::run_loop(l);
  if (HasFatalFailure()) return;
  common_checks(l);
  const nlohmann::json& s = l.sim;
  const nlohmann::json& r = l.run["robot"];
  std::int64_t sent = 0;
  for (const auto& kv : s["garbage_sent"].items()) sent += kv.value().get<std::int64_t>();
  EXPECT_GT(sent, 0);
  EXPECT_EQ(r["malformed"].get<std::int64_t>(), sent);
  EXPECT_EQ(r["malformed_by_reason"]["empty"].get<std::int64_t>(), garbage(s, "empty"));
  EXPECT_EQ(r["malformed_by_reason"]["oversize"].get<std::int64_t>(), garbage(s, "oversize"));
  EXPECT_EQ(r["cycles"].get<std::int64_t>(), s["sent"].get<std::int64_t>());
}

}  // namespace

namespace {

// config=FILE end to end: the ETHERNET XML's SENTYPE against a controller that drops any other Type.
TEST(RobotConfig, SenTypeFromTheEthernetXml) {
  loop::Loop l = base("Config_Rsi");
  const std::string xml = loop::kDir + "/SeamTrack.xml";
  {
    std::ofstream f(xml);
    f << "<ROOT><CONFIG><IP_NUMBER>127.0.0.1</IP_NUMBER><PORT>49152</PORT><SENTYPE>SeamTrack</SENTYPE>"
         "<ONLYSEND>FALSE</ONLYSEND></CONFIG><SEND><ELEMENTS><ELEMENT TAG=\"DEF_RIst\" TYPE=\"DOUBLE\" INDX=\"INTERNAL\"/>"
         "</ELEMENTS></SEND><RECEIVE><ELEMENTS><ELEMENT TAG=\"RKorr.X\" TYPE=\"DOUBLE\" INDX=\"1\" HOLDON=\"1\"/>"
         "<ELEMENT TAG=\"RKorr.Y\" TYPE=\"DOUBLE\" INDX=\"2\" HOLDON=\"1\"/><ELEMENT TAG=\"RKorr.Z\" TYPE=\"DOUBLE\" INDX=\"3\" HOLDON=\"1\"/>"
         "</ELEMENTS></RECEIVE></ROOT>";
  }
  l.url = "rsi://127.0.0.1:0?side=-1&config=" + xml;
  l.sim_argv = {SEAMSTREAM_RSI_SIM, "--sen-type", "SeamTrack", "--speed", "50", "--length", "100", "--lag", "1",
                "--time-scale", "2"};
  loop::run_loop(l);
  if (HasFatalFailure()) return;
  EXPECT_EQ(l.sim_rc, 0) << l.sim_err;
  EXPECT_EQ(l.sim["dropped"].get<int>(), 0);
  EXPECT_LE(l.sim["truth"]["rms_mm"].get<double>(), 0.1);
  EXPECT_LE(l.sim["truth"]["max_mm"].get<double>(), 0.3);
}

// What run says about a wrong --robot, and that it says it before anything runs.
TEST(RobotCli, BadRobotSpecsSayWhy) {
  loop::scans();
  const std::string scan = "file:" + loop::kDir + "/plain.ply";
  const std::string out = loop::kDir + "/cli.out", err = loop::kDir + "/cli.err";
  struct Bad {
    std::vector<std::string> extra;
    const char* says;
  };
  const Bad bad[] = {
      {{"--seam", "--robot", "tcp://127.0.0.1:1"}, "not rsi://"},
      {{"--robot", "rsi://127.0.0.1:0"}, "needs --seam"},
      {{"--seam", "--robot", "rsi://127.0.0.1:0?side=3"}, "side=3"},
      {{"--seam", "--robot", "egm://127.0.0.1:0?mode=relative"}, "absolute"},
      {{"--seam", "--robot", "rsi://127.0.0.1:0?config=/nonexistent.xml"}, "cannot read"},
      {{"--seam", "--robot", "rsi://127.0.0.1:0?speed=3"}, "unknown key"},
  };
  for (const Bad& b : bad) {
    std::vector<std::string> a = {SEAMSTREAM_CLI, "run", "--source", scan};
    a.insert(a.end(), b.extra.begin(), b.extra.end());
    const pid_t p = loop::spawn(a, out, err);
    ASSERT_GT(p, 0);
    const int rc = loop::wait_exit(p);
    const std::string e = loop::read_file(err);
    EXPECT_NE(rc, 0) << b.says;
    EXPECT_NE(e.find(b.says), std::string::npos) << e;
  }
}

}  // namespace
