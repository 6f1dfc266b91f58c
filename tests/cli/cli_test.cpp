// End-to-end tests of the command-line tool, as a user runs it.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <array>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <map>
#include <fstream>
#include <regex>
#include <set>
#include <sstream>
#include <tuple>
#include <string>

#include "seamstream/core/bytes.hpp"
#include "seamstream/core/crc32c.hpp"
#include "seamstream/drivers/cloud_io.hpp"
#include "seamstream/drivers/pcap_io.hpp"
#include "seamstream/host/sim.hpp"
#include "seamstream/drivers/udp.hpp"
#include "cli_util.hpp"
#include "../../examples/cli/busy_clock.hpp"
#include "../../examples/cli/idle_nap.hpp"

namespace fs = std::filesystem;

namespace {

using cli_util::field;
using cli_util::Result;

fs::path tmpdir() { return cli_util::test_dir("seamstream_cli"); }

// env: assignments put before the command ("A=1 B=2 "), for the emulated camera's shim.
Result run(const std::string& args, const std::string& env = "") { return cli_util::run_cli(tmpdir(), args, env); }

// A field inside one named object of the JSON ("sink", "driver", ...).
double field_in(const std::string& json, const std::string& object, const std::string& name) {
  const auto at = json.find("\"" + object + "\":");
  return at == std::string::npos ? std::nan("") : field(json.substr(at), name);
}

// A string field of the JSON.
std::string text_field(const std::string& json, const std::string& name) {
  std::smatch m;
  const std::regex re("\"" + name + "\":\"([^\"]*)\"");
  return std::regex_search(json, m, re) ? std::string(m[1]) : std::string();
}

std::string data(const char* n) { return (fs::path(SEAMSTREAM_TEST_DATA) / n).string(); }

// A shell line that starts `listener` (its stderr to `err`), waits until it says it is listening
// (at most 10 s, polling its stderr: an event, not a guessed sleep), runs `sender`, and waits for
// the listener to end (its idle time counts from its start, so it always does); the listener's
// exit code goes to ERR.code.
std::string listen_then(const std::string& listener, const std::string& err, const std::string& sender) {
  return "(" + listener + " 2>" + err + "; echo $? >" + err + ".code) & for i in $(seq 500); do grep -q 'receiving on' " +
         err + " 2>/dev/null && break; sleep 0.02; done; " + sender + "; wait";
}

using cli_util::slurp;

}  // namespace

TEST(Cli, HelpAndUnknownCommands) {
  EXPECT_EQ(run("help").code, 0);
  const Result r = run("frobnicate");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("unknown command"), std::string::npos);
  const Result o = run("simplify a b --no-such-option 3");
  EXPECT_EQ(o.code, 2);
  EXPECT_NE(o.err.find("not expected: 3 --no-such-option"), std::string::npos) << o.err;
  const Result v = run("simplify a b --flat-keep lots");
  EXPECT_EQ(v.code, 2);
  EXPECT_NE(v.err.find("--flat-keep: 'lots' is not a number within 0..1"), std::string::npos) << v.err;
  const Result h = run("run --help");
  EXPECT_EQ(h.code, 0);
  EXPECT_NE(h.out.find("--frame-bytes"), std::string::npos);
}

// Every value the trust review found crashing, hanging or silently taken: one line naming the
// option on stderr, exit 2, nothing else done.
TEST(Cli, NumericOptionsOutsideTheirRangeAreRefusedWithOneLine) {
  const std::string scan = (tmpdir() / "range.ply").string();
  const struct {
    const char* args;
    const char* option;
  } cases[] = {
      {"sim --udp 127.0.0.1:9 --mtu 20", "--mtu"},
      {"sim --udp 127.0.0.1:9 --mtu 0", "--mtu"},
      {"sim --udp 127.0.0.1:9 --mtu 100000", "--mtu"},
      {"sim --udp 127.0.0.1:9 --loops -1", "--loops"},
      {"sim --udp 127.0.0.1:9 --rate 0", "--rate"},
      {"sim --udp 127.0.0.1:9 --rate -1", "--rate"},
      {"sim --udp 127.0.0.1:0", "--udp"},
      {"run --source pcap:x --frame-bytes 4294967392", "--frame-bytes"},
      {"run --source pcap:x --frame-bytes -1", "--frame-bytes"},
      {"run --source pcap:x --queue -1", "--queue"},
      {"run --source pcap:x --ring -1", "--ring"},
      {"run --source pcap:x --ring 1.5e19", "--ring"},
      {"run --source pcap:x --speed -1", "--speed"},
      {"run --source pcap:x --quantum-mm -1", "--quantum-mm"},
      {"run --source pcap:x --budget-bps 0", "--budget-bps"},
      {"run --source pcap:x --budget-bps -1", "--budget-bps"},
      {"run --source pcap:x --sink udp://127.0.0.1:0", "--sink"},
      {"run --source pcap:x --sink can:can0,xx", "can:can0,xx"},
      {"bench-link --profile-rate 0", "--profile-rate"},
      {"simplify a b --cell-mm 1e39", "--cell-mm"},
      {"simplify a b --cell-mm 1e-30", "--cell-mm"},
      {"simplify a b --cell-mm nan", "--cell-mm"},
      {"simplify a b --target-keep 0", "--target-keep"},
      {"simplify a b --seed -1", "--seed"},
      {"simplify a b --seed 1.5", "--seed"},
      {"record --source udp://127.0.0.1:9 --out x.pcap --count -3", "--count"},
  };
  for (const auto& c : cases) {
    const Result r = run(c.args);
    EXPECT_EQ(r.code, 2) << c.args;
    EXPECT_NE(r.err.find(c.option), std::string::npos) << c.args << ": " << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << c.args << ": " << r.err;
  }
  EXPECT_FALSE(fs::exists("x.pcap"));
}

TEST(Cli, SimThenSimplifyCarriesLabelsAndReportsRetention) {
  const std::string scan = (tmpdir() / "scan.ply").string(), out = (tmpdir() / "out.ply").string();
  const Result s = run("sim " + scan + " --length-mm 60 --quiet");
  ASSERT_EQ(s.code, 0) << s.err;
  const Result r = run("simplify " + scan + " " + out + " --target-keep 0.15 --stats --quiet");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("\"balanced\":true"), std::string::npos) << r.out;
  const double in = field(r.out, "points_in"), kept = field(r.out, "points_out");
  EXPECT_EQ(in, 2.0 * 800 * 241);
  EXPECT_NEAR(kept / in, 0.15, 0.01);
  EXPECT_EQ(field(r.out, "points_out"), field(r.out, "kept_flat") + field(r.out, "kept_steep"));
  EXPECT_EQ(in, kept + field(r.out, "represented") + field(r.out, "total"));
  // The weld zone against the bounding-box method on the same file at the same keep rate (the
  // issue's goal: >= 3x); measured 0.81 against 0.13 (0.75 before the 2026-12-22 (cb89077) build's rates for cells
  // steep by the follow threshold or by dilation; 0.66 against 0.17 with 64 points a cell and the
  // fit's picks at their runs' middles, before 2026-12-21 (8366585)).
  const double weld = field(r.out, "weld_retention");
  EXPECT_NEAR(weld, 0.81, 0.05);
  const Result box = run("simplify " + scan + " " + out + ".bbox.ply --mode bbox --target-keep 0.15 --stats --quiet");
  ASSERT_EQ(box.code, 0) << box.err;
  EXPECT_GE(weld, 3.0 * field(box.out, "weld_retention")) << box.out;
  EXPECT_GT(field(r.out, "state_bytes"), 0);
  EXPECT_GT(field(r.out, "mpts_per_s"), 0);
  // The output is a readable cloud with class and the carried properties.
  std::string err;
  auto rd = seamstream::io::CloudReader::open(out, &err);
  ASSERT_TRUE(rd) << err;
  EXPECT_EQ(static_cast<double>(rd->info().points), kept);
  std::vector<std::string> names;
  for (const auto& p : rd->info().extras) names.push_back(p.name);
  EXPECT_EQ(names, (std::vector<std::string>{"class", "intensity", "label", "sensor", "profile"}));
}

TEST(Cli, MugScanRowsAsScanlinesNanCounted) {
  const std::string out = (tmpdir() / "mug.pcd").string();
  const Result r = run("simplify " + data("table_scene_mug_stereo_textured.pcd") + " " + out + " --travel-axis y --units m --stats --quiet");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(field(r.out, "points_in"), 307200);
  EXPECT_GT(field(r.out, "kept_steep"), 0);  // the mug's rim and the table edge
  EXPECT_GT(field(r.out, "cell_mm"), 1.0);   // millimetres inside the core
  EXPECT_LT(field(r.out, "cell_mm"), 30.0);
  EXPECT_EQ(field(r.out, "scanlines"), 480);
  // Count the NaN slots independently.
  std::string err;
  auto rd = seamstream::io::CloudReader::open(data("table_scene_mug_stereo_textured.pcd"), &err);
  ASSERT_TRUE(rd);
  std::vector<seamstream::Point> p(4096);
  std::vector<unsigned char> ex(4096 * 4);
  double nan = 0;
  for (long n; (n = rd->read(p.data(), ex.data(), p.size(), &err)) > 0;)
    for (long i = 0; i < n; ++i) nan += std::isnan(p[static_cast<std::size_t>(i)].z_mm);
  EXPECT_EQ(field(r.out, "nonfinite"), nan);
  EXPECT_NE(r.out.find("\"balanced\":true"), std::string::npos);
  auto o = seamstream::io::CloudReader::open(out, &err);
  ASSERT_TRUE(o) << err;
  EXPECT_EQ(static_cast<double>(o->info().points), field(r.out, "points_out"));
  EXPECT_EQ(o->info().extras.back().name, "rgba");
  // Written back in metres: the first kept point lies in the scan's metre-scale box.
  std::vector<seamstream::Point> q(1);
  std::vector<unsigned char> qe(o->info().extras_stride);
  ASSERT_EQ(o->read(q.data(), qe.data(), 1, &err), 1);
  EXPECT_LT(std::fabs(q[0].z_mm), 5.0f);
}

TEST(Cli, UnstructuredCloudIsSliced) {
  const std::string out = (tmpdir() / "bun.ply").string();
  const Result r = run("simplify " + data("bun0.pcd") + " " + out + " --stats --quiet");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(field(r.out, "points_in"), 397);
  EXPECT_GT(field(r.out, "scanlines"), 5);
  EXPECT_NE(r.out.find("\"balanced\":true"), std::string::npos);
  // A cloud of exactly one point and no scanline property used to never finish.
  const std::string one = (tmpdir() / "one.xyz").string();
  std::ofstream(one) << "1 2 3\n";
  const Result o = run("simplify " + one + " " + out + " --stats --quiet");
  ASSERT_EQ(o.code, 0) << o.err;
  EXPECT_EQ(field(o.out, "points_in"), 1);
  EXPECT_EQ(field(o.out, "points_out") + field(o.out, "represented") + field(o.out, "total"), 1);
}

// Paper 002's mode as a user runs it: a scan streams with scanline neighbourhoods, PCL's bunny
// (no scanlines) is sliced and gets a grid; the counters add up, the target holds, every feature
// point is kept when the target leaves room, and the weld zone beats the bounding box's.
TEST(Cli, FeatureModeOnAScanAndOnACloudWithoutScanlines) {
  const std::string scan = (tmpdir() / "fscan.ply").string(), out = (tmpdir() / "fout.ply").string();
  ASSERT_EQ(run("sim " + scan + " --length-mm 60 --quiet").code, 0);
  const Result r = run("simplify " + scan + " " + out + " --mode feature --target-keep 0.15 --stats --quiet");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("\"balanced\":true"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("\"neighbourhood\":\"scanlines\""), std::string::npos) << r.out;
  EXPECT_NEAR(field(r.out, "points_out") / field(r.out, "points_in"), 0.15, 0.01);
  const double features = field_in(r.out, "feature", "edge") + field_in(r.out, "feature", "ridge") +
                          field_in(r.out, "feature", "potential");
  EXPECT_GT(features, 0);
  EXPECT_LE(field(r.out, "kept_steep"), features);
  const Result box = run("simplify " + scan + " " + out + ".bbox.ply --mode bbox --target-keep 0.15 --stats --quiet");
  ASSERT_EQ(box.code, 0) << box.err;
  // Measured 4.43x on this 60 mm plate (its first and last profiles are edges, 3% of its points);
  // 2.97x while simplify gave every line sensor 0, so that the feature scan's line rings mixed the two
  // sensors' lines (the 'sensor' property now reaches the core).
  EXPECT_NE(r.out.find("\"sensors_from\":\"property\""), std::string::npos) << r.out;
  EXPECT_GE(field(r.out, "weld_retention"), 4.0 * field(box.out, "weld_retention")) << r.out;
  // A generous target leaves room for every feature point: the feature cells keep them all.
  const Result all = run("simplify " + scan + " " + out + " --mode feature --target-keep 0.5 --stats --quiet");
  ASSERT_EQ(all.code, 0) << all.err;
  EXPECT_EQ(field(all.out, "kept_steep"), field_in(all.out, "feature", "edge") + field_in(all.out, "feature", "ridge") +
                                              field_in(all.out, "feature", "potential"));
  const Result b = run("simplify " + data("bunny_npm.ply") + " " + out + " --mode feature --stats --quiet");
  ASSERT_EQ(b.code, 0) << b.err;
  EXPECT_EQ(field(b.out, "points_in"), 1839);
  EXPECT_NE(b.out.find("\"neighbourhood\":\"grid\""), std::string::npos) << b.out;
  EXPECT_NE(b.out.find("\"scanlines_from\":\"slices\""), std::string::npos) << b.out;
  EXPECT_NE(b.out.find("\"balanced\":true"), std::string::npos) << b.out;
  EXPECT_GT(field_in(b.out, "feature", "ridge"), 0);
  // The thresholds are the user's: no valley-ridge point over 1000 x the mean.
  const Result none = run("simplify " + data("bunny_npm.ply") + " " + out + " --mode feature --feature-ridge 1000 --stats --quiet");
  ASSERT_EQ(none.code, 0) << none.err;
  EXPECT_EQ(field_in(none.out, "feature", "ridge"), 0);
  EXPECT_EQ(field_in(none.out, "feature", "potential"), 0);  // no valley-ridge point, nothing around one
  EXPECT_NE(run("simplify " + scan + " " + out + " --mode feature --feature-potential 2").code, 0);
  // run: a recorded capture streams as scanlines.
  const Result live = run("run --source pcap:" + data("sspf_clean.pcap") + " --speed 0 --mode feature --stats");
  ASSERT_EQ(live.code, 0) << live.err;
  EXPECT_NE(live.out.find("\"balanced\":true"), std::string::npos) << live.out;
  EXPECT_NE(live.out.find("\"neighbourhood\":\"scanlines\""), std::string::npos) << live.out;
  EXPECT_GT(field_in(live.out, "feature", "ridge"), 0);
}

// The feature mode's budget split is the user's (--feature-flat-share, Config::feature_flat_share): on a
// gen_tprofile scan whose feature points (the bead, the web's top, the flange's ends) outnumber half of
// the target, a smaller guaranteed share for the other points keeps more feature points at the same
// target (docs/algorithm.md: the trade between weld-zone retention and surface error).
TEST(Cli, FeatureModeTakesTheBudgetSplitBetweenFeatureAndOtherPoints) {
  const std::string scan = (tmpdir() / "feat_share.ply").string(), out = (tmpdir() / "feat_share_red.ply").string();
  const std::string gen = std::string(SEAMSTREAM_GEN_TPROFILE) + " --out " + scan +
                          " --length 60 --sensors 2 --noise 0.02 >/dev/null 2>&1";
  ASSERT_EQ(std::system(gen.c_str()), 0) << gen;
  const std::string base = "simplify " + scan + " " + out + " --mode feature --target-keep 0.147 --stats --quiet";
  const Result half = run(base);
  ASSERT_EQ(half.code, 0) << half.err;
  const Result less = run(base + " --feature-flat-share 0.3");
  ASSERT_EQ(less.code, 0) << less.err;
  const double features = field_in(half.out, "feature", "edge") + field_in(half.out, "feature", "ridge") +
                          field_in(half.out, "feature", "potential");
  const double kept = field(half.out, "points_out");
  ASSERT_GT(features, 0.5 * kept) << half.out;  // the split binds: feature cells are stratified
  EXPECT_NEAR(field(less.out, "points_out"), kept, 0.01 * kept);
  // The other points get the guaranteed share (the rate control's floor), the feature cells the rest:
  // 34,805 -> 41,289 feature points kept on 2026-12-24.
  EXPECT_NEAR(field(half.out, "flat_rate"), 0.5 * 0.147, 1e-4) << half.out;
  EXPECT_NEAR(field(less.out, "flat_rate"), 0.3 * 0.147, 1e-4) << less.out;
  EXPECT_GT(field(less.out, "kept_steep"), 1.1 * field(half.out, "kept_steep")) << less.out;
  EXPECT_LE(field(less.out, "kept_steep"), features);
  EXPECT_NE(run(base + " --feature-flat-share 1.5").code, 0);
}

TEST(Cli, MalformedInputFailsWithAMessage) {
  const std::string mug = slurp(data("table_scene_mug_stereo_textured.pcd"));
  const std::string bad = (tmpdir() / "trunc.pcd").string();
  std::ofstream(bad, std::ios::binary) << mug.substr(0, 100000);
  const Result r = run("simplify " + bad + " " + (tmpdir() / "x.ply").string());
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("truncated"), std::string::npos) << r.err;
  const Result m = run("simplify /nonexistent/file.ply " + (tmpdir() / "x.ply").string());
  EXPECT_EQ(m.code, 1);
  EXPECT_NE(m.err.find("cannot open"), std::string::npos);
}

TEST(Cli, DemoPrintsItsFigures) {
  const Result r = run("demo --length-mm 80 --no-error");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("counters balance: yes"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("weld-zone retention"), std::string::npos);
  EXPECT_NE(r.out.find("Table 2"), std::string::npos);
  EXPECT_NE(r.out.find("the weld seam"), std::string::npos);
  EXPECT_NE(r.out.find("from the cloud kept at 15%"), std::string::npos);
}

TEST(Cli, MemoryDoesNotGrowWithTheScan) {
  const Result a = run("bench-memory --scale 0.2");
  const Result b = run("bench-memory --scale 2");
  ASSERT_EQ(a.code, 0) << a.err;
  ASSERT_EQ(b.code, 0) << b.err;
  EXPECT_NEAR(field(b.out, "points_in"), 10 * field(a.out, "points_in"), 0.01 * field(b.out, "points_in"));
  EXPECT_LT(field(b.out, "peak_rss_mib"), field(a.out, "peak_rss_mib") * 1.1 + 2.0) << a.out << b.out;
}

TEST(Cli, RunReplaysADamagedCaptureWithItsCounters) {
  const Result r = run("run --source pcap:" + data("sspf_lost.pcap") + " --speed 0 --stats");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(field(r.out, "lost"), 2);
  EXPECT_EQ(field(r.out, "profiles_complete"), 79);
  EXPECT_EQ(field(r.out, "profiles_incomplete"), 1);
  EXPECT_EQ(field(r.out, "points_in"), 79 * 800);
  EXPECT_NE(r.out.find("\"balanced\":true"), std::string::npos);
  EXPECT_EQ(r.err.find("were rejected"), std::string::npos) << r.err;  // a scan along x loses nothing
  // What never arrived whole is said on stderr too, not only in --stats.
  EXPECT_NE(r.err.find("warning: pcap:"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("2 profiles lost (never arrived), 1 incomplete profile dropped (" +
                       std::to_string(static_cast<long>(field(r.out, "points_missing"))) + " points missing)"),
            std::string::npos)
      << r.err;
  const Result s = run("run --source pcap:" + data("sspf_stray.pcap") + " --speed 0 --stats --scanner 127.0.0.1:0");
  ASSERT_EQ(s.code, 0) << s.err;
  EXPECT_EQ(field(s.out, "stray"), 6);
  EXPECT_EQ(s.err.find("warning"), std::string::npos) << s.err;  // another source's datagrams lose nothing of ours
  const Result crc = run("run --source pcap:" + data("sspf_bad_crc.pcap") + " --speed 0 --stats");
  ASSERT_EQ(crc.code, 0) << crc.err;
  EXPECT_EQ(field(crc.out, "bad_crc"), 1);
  EXPECT_NE(crc.err.find("1 datagram refused as damaged (1 bad CRC)"), std::string::npos) << crc.err;
  for (const char* clean : {"sspf_clean.pcap", "sspf_duplicated.pcap", "sspf_reordered.pcap", "sspf_ip_fragments.pcap"}) {
    const Result c = run("run --source pcap:" + data(clean) + " --speed 0");
    ASSERT_EQ(c.code, 0) << c.err;
    EXPECT_EQ(c.err.find("warning"), std::string::npos) << clean << ": " << c.err;  // nothing lost: nothing said
  }
}

namespace {
// An organized scan along x (200 rows of 100 points, 0.5 mm apart, a ridge in the middle) with
// `ahead` points moved 1 km ahead of the scan (outside the working volume) and `behind` points
// moved 500 mm behind it (late), from row 20 on.
std::string moved_points_scan(const std::string& name, int ahead, int behind) {
  const std::string path = (tmpdir() / name).string();
  std::ofstream f(path);
  f << "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 100\nHEIGHT 200\n"
       "VIEWPOINT 0 0 0 1 0 0 0\nPOINTS 20000\nDATA ascii\n";
  int k = 0;
  for (int l = 0; l < 200; ++l)
    for (int j = 0; j < 100; ++j) {
      double x = 0.5 * l;
      if (l >= 20 && j % 5 == 0 && k < ahead + behind) x = k++ < ahead ? 1.0e6 : -500.0;
      f << x << " " << 0.5 * j << " " << (j >= 45 && j < 55 ? 2.0 : 0.0) + 0.001 * ((l * 7 + j * 3) % 10) << "\n";
    }
  return path;
}
}  // namespace

TEST(Cli, MoreThanOnePercentRejectedIsSaidOnStderr) {
  // The rule (docs: "more than 1% of the finite input ends as late or outside"), on both sides of it.
  const std::string out = (tmpdir() / "moved.ply").string();
  const Result over = run("simplify " + moved_points_scan("ahead240.pcd", 240, 0) + " " + out + " --stats");
  ASSERT_EQ(over.code, 0) << over.err;
  EXPECT_EQ(field_in(over.out, "rejected", "outside"), 240);
  EXPECT_NE(over.err.find("240 of 20000 points (1.2%) were rejected (0 late, 240 outside"), std::string::npos) << over.err;
  const Result under = run("simplify " + moved_points_scan("ahead160.pcd", 160, 0) + " " + out + " --stats");
  ASSERT_EQ(under.code, 0) << under.err;
  EXPECT_EQ(field_in(under.out, "rejected", "outside"), 160);
  EXPECT_EQ(under.err.find("were rejected"), std::string::npos) << under.err;
  const Result late = run("simplify " + moved_points_scan("behind120.pcd", 120, 120) + " " + out + " --stats");
  ASSERT_EQ(late.code, 0) << late.err;
  EXPECT_EQ(field_in(late.out, "rejected", "late"), 120);
  EXPECT_NE(late.err.find("240 of 20000 points (1.2%) were rejected (120 late, 120 outside"), std::string::npos) << late.err;
}

TEST(Cli, RunDecodesTheVelodyneCapture) {
  const std::string raw = (tmpdir() / "vlp_raw.ply").string();
  const Result r = run("run --source pcap:" + data("velodyne_vlp16.pcap") + " --speed 0 --stats --cell-mm 50 --raw-out " + raw);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(field(r.out, "vlp16_packets"), 84);
  EXPECT_EQ(field(r.out, "position_packets"), 16);
  EXPECT_EQ(field(r.out, "scanlines"), 84 * 24);
  EXPECT_EQ(field(r.out, "points_in"), 84 * 24 * 16);
  EXPECT_NE(r.out.find("\"balanced\":true"), std::string::npos);
  // A spinning lidar does not advance along x, the stream's default travel axis: about half of its
  // returns arrive behind the front. Counting that is not enough: it is said on stderr, with the ways
  // out (the axis; or the recorded cloud through simplify's slices, checked below on --raw-out's file).
  const double finite = field(r.out, "points_in") - field(r.out, "nonfinite");
  EXPECT_GT(field_in(r.out, "rejected", "late") + field_in(r.out, "rejected", "outside"), 0.01 * finite);
  EXPECT_NE(r.err.find("warning: pcap:"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("--travel-axis"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("--slice-mm"), std::string::npos) << r.err;
  // --raw-out: the unreduced decoded cloud, every return in order, against the manual's decoder.
  std::string err;
  auto rd = seamstream::io::CloudReader::open(raw, &err);
  ASSERT_TRUE(rd) << err;
  EXPECT_EQ(rd->info().points, 84u * 24u * 16u);
  std::FILE* py = ::popen(("python3 " + std::string(SEAMSTREAM_SOURCE_DIR) + "/tests/tools/vlp16_decode.py " +
                           data("velodyne_vlp16.pcap")).c_str(), "r");
  ASSERT_NE(py, nullptr);
  std::vector<seamstream::Point> p(1);
  std::vector<unsigned char> ex(rd->info().extras_stride);
  char xs[32], ys[32], zs[32];
  int refl = 0;
  std::size_t same = 0, n = 0;
  while (rd->read(p.data(), ex.data(), 1, &err) == 1 && std::fscanf(py, "%31s %31s %31s %d", xs, ys, zs, &refl) == 4) {
    ++n;
    same += std::string(xs) == "nan" ? std::isnan(p[0].x_mm) : std::fabs(p[0].x_mm - std::atof(xs)) < 0.05;
  }
  ::pclose(py);
  EXPECT_EQ(n, 84u * 24u * 16u);
  EXPECT_EQ(same, n);
  // The way out the warning names: the recorded cloud cut into slices loses no return, and says nothing.
  const Result sl = run("simplify " + raw + " " + (tmpdir() / "vlp_sliced.ply").string() + " --cell-mm 50 --slice-mm 100 --stats --quiet");
  ASSERT_EQ(sl.code, 0) << sl.err;
  EXPECT_EQ(text_field(sl.out, "travel_axis_source"), "sliced");
  EXPECT_EQ(field_in(sl.out, "rejected", "late") + field_in(sl.out, "rejected", "outside"), 0);
  EXPECT_EQ(field(sl.out, "points_in") - field_in(sl.out, "rejected", "nonfinite"), finite);
  EXPECT_EQ(sl.err.find("warning"), std::string::npos) << sl.err;
}

TEST(Cli, EmulatorRecorderAndLiveReceiverOverLoopback) {
  const int port = 40000 + ::getpid() % 20000;
  const std::string cap = (tmpdir() / "rec.pcap").string();
  const std::string bin = SEAMSTREAM_CLI;
  // Record while the emulator sends a short scan, then replay the recording.
  const std::string rec = listen_then(bin + " record --source udp://127.0.0.1:" + std::to_string(port) + " --out " + cap +
                                          " --idle-ms 1500", cap + ".err",
                                      bin + " sim --udp 127.0.0.1:" + std::to_string(port) + " --rate 2000 --length-mm 5 2>/dev/null");
  ASSERT_EQ(std::system(rec.c_str()), 0);
  const Result r = run("run --source pcap:" + cap + " --speed 0 --stats");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(field(r.out, "profiles_complete"), 42);  // 21 travel steps x 2 sensors
  EXPECT_EQ(field(r.out, "lost"), 0);
  // Live: the receiver simplifies while the emulator streams.
  const std::string out = (tmpdir() / "live.json").string();
  const std::string live = listen_then(bin + " run --source udp://127.0.0.1:" + std::to_string(port + 1) +
                                           " --idle-ms 1500 --stats >" + out, out + ".err",
                                       bin + " sim --udp 127.0.0.1:" + std::to_string(port + 1) + " --rate 2000 --length-mm 5 2>/dev/null");
  ASSERT_EQ(std::system(live.c_str()), 0);
  const std::string j = slurp(out);
  EXPECT_EQ(field(j, "profiles_complete"), 42) << j;
  EXPECT_EQ(field(j, "points_in"), 42 * 800);
  EXPECT_NE(j.find("\"balanced\":true"), std::string::npos);
}

namespace {
int free_port(int offset) { return 30000 + (::getpid() * 7 + offset) % 25000; }
}  // namespace

TEST(Cli, ScannerToRobotOverUdpAuthenticated) {
  const std::string bin = SEAMSTREAM_CLI, dir = tmpdir().string();
  ASSERT_EQ(run("keygen " + dir + "/a.key").code, 0);
  ASSERT_EQ(run("keygen " + dir + "/b.key").code, 0);
  double bpp[2] = {0, 0};
  for (int packed = 0; packed < 2; ++packed) {
    SCOPED_TRACE(packed ? "packed frames" : "varint frames");
    const int port = free_port(3 + 10 * packed);
    const std::string robot = dir + "/robot.ply";
    const std::string cmd = listen_then(bin + " receive --source udp://127.0.0.1:" + std::to_string(port) + " --key " + dir +
                                            "/a.key --out " + robot + " --idle-ms 1500 --stats >" + dir + "/rx.json", dir + "/rx.err",
                                        bin + " run --source pcap:" + data("sspf_clean.pcap") +
                                            " --speed 0 --target-keep 0.2 --sink udp://127.0.0.1:" + std::to_string(port) + " --key " +
                                            dir + "/a.key --stats" + (packed ? "" : " --frame-coding varint") + " >" + dir + "/tx.json");
    ASSERT_EQ(std::system(cmd.c_str()), 0);
    const std::string tx = slurp(dir + "/tx.json"), rx = slurp(dir + "/rx.json");
    EXPECT_GT(field_in(tx, "sink", "frames"), 0) << tx;
    EXPECT_EQ(field(rx, "accepted"), field_in(tx, "sink", "frames")) << rx;
    EXPECT_EQ(field(rx, "points"), field(tx, "points_out"));
    EXPECT_EQ(field(rx, "forged") + field(rx, "replayed") + field(rx, "key_mismatch") + field(rx, "lost") + field(rx, "unknown_kind"), 0);
    bpp[packed] = field(tx, "bytes_per_point");
    std::string err;
    auto rd = seamstream::io::CloudReader::open(robot, &err);
    ASSERT_TRUE(rd) << err;
    EXPECT_EQ(static_cast<double>(rd->info().points), field(tx, "points_out"));
  }
  // By hand from the varint format: each point is three LEB128 offsets of 0.01 mm quanta from its
  // cell's minimum; at this scan's 1.7 mm cells an offset is below 1.28 mm (one byte) most of the
  // time and two bytes otherwise, so 3..6 bytes a point plus a few bytes a cell. Measured 3.9.
  EXPECT_GT(bpp[0], 3.3);
  EXPECT_LT(bpp[0], 4.5);
  // Packed: the issue's goal (<= 2.0 bytes a point at 0.01 mm), and at most 55% of the varint
  // frames' bytes for the same points. Measured 1.67.
  EXPECT_LE(bpp[1], 2.0);
  EXPECT_LT(bpp[1], 0.55 * bpp[0]);
  // The wrong key: a clear error and a non-zero exit, not silence.
  const int port2 = free_port(4);
  const std::string bad = listen_then(bin + " receive --source udp://127.0.0.1:" + std::to_string(port2) + " --key " + dir +
                                          "/b.key --idle-ms 1500 >/dev/null", dir + "/bad.err",
                                      bin + " run --source pcap:" + data("sspf_clean.pcap") + " --speed 0 --sink udp://127.0.0.1:" +
                                          std::to_string(port2) + " --key " + dir + "/a.key >/dev/null 2>&1");
  (void)std::system(bad.c_str());
  EXPECT_EQ(slurp(dir + "/bad.err.code"), "1\n");
  EXPECT_NE(slurp(dir + "/bad.err").find("another key"), std::string::npos) << slurp(dir + "/bad.err");
}

TEST(Cli, WiresharkDissectorDecodesOurOwnOutput) {
  if (std::system("command -v tshark >/dev/null 2>&1") != 0) GTEST_SKIP() << "tshark is not installed (scripts/setup.sh installs it)";
  const std::string bin = SEAMSTREAM_CLI, dir = tmpdir().string();
  const int port = free_port(5);
  const std::string cap = dir + "/own.pcap";
  const std::string cmd = listen_then(bin + " record --source udp://127.0.0.1:" + std::to_string(port) + " --out " + cap +
                                          " --idle-ms 1500", cap + ".err",
                                      bin + " run --source pcap:" + data("sspf_clean.pcap") +
                                          " --speed 0 --target-keep 0.2 --insecure --sink udp://127.0.0.1:" + std::to_string(port) +
                                          " --stats >" + dir + "/tx.json");
  ASSERT_EQ(std::system(cmd.c_str()), 0);
  const std::string lua = std::string(SEAMSTREAM_SOURCE_DIR) + "/docs/integrators/ssrf.lua";
  const Result r = [&] {
    const std::string t = "tshark -X lua_script:" + lua + " -r " + cap + " -Y ssrf -T fields -e ssrf.sequence -e ssrf.points -e ssrf.cells -e ssrf.cell.points";
    const std::string o = dir + "/tshark.out";
    const int st = std::system((t + " >" + o + " 2>/dev/null").c_str());
    return Result{WIFEXITED(st) ? WEXITSTATUS(st) : -1, slurp(o), ""};
  }();
  ASSERT_EQ(r.code, 0);
  const std::string tx = slurp(dir + "/tx.json");
  // Every frame decoded: sequences 1, 2, 3, ...; per frame the cell records add up to the header.
  std::istringstream lines(r.out);
  std::string line;
  double frames = 0, points = 0;
  while (std::getline(lines, line)) {
    std::istringstream f(line);
    double seq, pts, cells;
    std::string per_cell;
    f >> seq >> pts >> cells >> per_cell;
    ++frames;
    EXPECT_EQ(seq, frames);
    double sum = 0, n = 0;
    std::istringstream pc(per_cell);
    std::string v;
    while (std::getline(pc, v, ',')) {
      sum += std::stod(v);
      ++n;
    }
    EXPECT_EQ(n, cells);
    EXPECT_EQ(sum, pts);
    points += pts;
  }
  EXPECT_EQ(frames, field_in(tx, "sink", "frames"));
  EXPECT_EQ(points, field(tx, "points_out"));
  // Damage two frames: a flipped payload byte (CRC wrong), and a header that lies about its point
  // count with the CRC recomputed (the robot's decoder rejects it as bad_format). The dissector marks
  // exactly those, and no other.
  const std::string bad = dir + "/bad.pcap";
  {
    std::string err;
    auto rd = seamstream::drivers::PcapReader::open(cap, &err);
    auto wr = seamstream::drivers::PcapWriter::create(bad, &err);
    ASSERT_TRUE(rd && wr) << err;
    seamstream::drivers::Datagram dg;
    std::vector<std::uint8_t> b;
    for (int k = 0; rd->next(&dg, &err); ++k) {
      b.assign(dg.data, dg.data + dg.len);
      if (k == 2) b[60] ^= 0x10;
      if (k == 5) {
        b[38] = static_cast<std::uint8_t>(b[38] + 1);  // points + 1
        seamstream::le::put32(b.data() + b.size() - 4, seamstream::crc32c(b.data(), b.size() - 4));
      }
      dg.data = b.data();
      ASSERT_TRUE(wr->write(dg));
    }
    ASSERT_TRUE(wr->close(&err)) << err;
  }
  const std::string t = "tshark -X lua_script:" + lua + " -r " + bad + " -Y ssrf -T fields -e ssrf.sequence -e ssrf.crc32c.good -e ssrf.counts.good >" +
                        dir + "/bad.out 2>/dev/null";
  ASSERT_EQ(std::system(t.c_str()), 0);
  std::istringstream marks(slurp(dir + "/bad.out"));
  int n = 0, crc_bad = 0, count_bad = 0;
  while (std::getline(marks, line)) {
    std::istringstream f(line);
    std::string seq, crc_ok, counts_ok;
    f >> seq >> crc_ok >> counts_ok;
    const bool crc_good = crc_ok == "1" || crc_ok == "True", counts_good = counts_ok == "1" || counts_ok == "True";
    EXPECT_EQ(crc_good, n != 2) << line;
    if (n != 2) EXPECT_EQ(counts_good, n != 5) << line;
    crc_bad += !crc_good;
    count_bad += !counts_good && crc_good;
    ++n;
  }
  EXPECT_EQ(n, frames);
  EXPECT_EQ(crc_bad, 1);
  EXPECT_EQ(count_bad, 1);
}

namespace {

// Copies a cloud file with its coordinates permuted: out (x, y, z) = in (p[0], p[1], p[2]), and
// optionally keeps only the first `rows` x `width` points as an organized PCD-like layout (the
// writer writes a plain cloud; rows come from the profile property).
void permute_cloud(const std::string& in, const std::string& out, int p0, int p1, int p2) {
  std::string err;
  auto rd = seamstream::io::CloudReader::open(in, &err);
  ASSERT_TRUE(rd) << err;
  auto w = seamstream::io::CloudWriter::create(out, rd->info().extras, &err, false);
  ASSERT_TRUE(w) << err;
  std::vector<seamstream::Point> pts(4096);
  std::vector<unsigned char> ex(4096 * std::max<std::size_t>(rd->info().extras_stride, 1));
  for (;;) {
    const long n = rd->read(pts.data(), ex.data(), pts.size(), &err);
    ASSERT_GE(n, 0) << err;
    if (n == 0) break;
    for (long i = 0; i < n; ++i) {
      const float c[3] = {pts[i].x_mm, pts[i].y_mm, pts[i].z_mm};
      pts[i].x_mm = c[p0];
      pts[i].y_mm = c[p1];
      pts[i].z_mm = c[p2];
    }
    ASSERT_TRUE(w->write(pts.data(), nullptr, ex.data(), static_cast<std::size_t>(n), &err)) << err;
  }
  ASSERT_TRUE(w->close(&err)) << err;
}

}  // namespace

// Issue #8, part 3: a scan in any orientation. The simulator's scan travels along x; the same scan
// with its travel along y, and along z, is detected as such and loses nothing; forcing the wrong
// axis loses most of it as late, and says so on stderr.
TEST(Cli, TravelAxisIsDetectedFromHowScanlinesAdvance) {
  const std::string scan = (tmpdir() / "axis_scan.ply").string();
  ASSERT_EQ(run("sim " + scan + " --length-mm 40 --quiet").code, 0);
  const struct {
    int p[3];
    const char* axis;
  } cases[] = {{{0, 1, 2}, "x"}, {{1, 0, 2}, "y"}, {{2, 1, 0}, "z"}};
  for (const auto& c : cases) {
    const std::string in = (tmpdir() / (std::string("axis_") + c.axis + ".ply")).string();
    permute_cloud(scan, in, c.p[0], c.p[1], c.p[2]);
    const Result r = run("simplify " + in + " " + (tmpdir() / "axis_out.ply").string() + " --target-keep 0.15 --stats --quiet");
    ASSERT_EQ(r.code, 0) << r.err;
    EXPECT_EQ(text_field(r.out, "travel_axis"), c.axis);
    EXPECT_EQ(text_field(r.out, "travel_axis_source"), "detected");
    EXPECT_EQ(field(r.out, "late"), 0) << c.axis;
    EXPECT_EQ(field(r.out, "outside"), 0) << c.axis;
    EXPECT_EQ(r.err.find("warning"), std::string::npos) << r.err;
  }
  // The y-travel scan forced along x: the loss is loud.
  const Result bad = run("simplify " + (tmpdir() / "axis_y.ply").string() + " " + (tmpdir() / "axis_out.ply").string() +
                         " --travel-axis x --stats --quiet");
  ASSERT_EQ(bad.code, 0) << bad.err;
  EXPECT_EQ(text_field(bad.out, "travel_axis_source"), "given");
  EXPECT_GT(field(bad.out, "late") + field(bad.out, "outside"), 0.01 * field(bad.out, "points_in"));
  EXPECT_NE(bad.err.find("warning"), std::string::npos) << bad.err;
  EXPECT_NE(bad.err.find("--travel-axis"), std::string::npos) << bad.err;
}

// A kept fraction far from the one asked for is said on stderr with its cause: a scan that ends
// before the rate control settles; PCL's mug scan is in metres, read as mm (--units mm; since
// 2026-12-24 a PCD without a unit is read as metres) and streamed by rows (--travel-axis y; by
// default it is sliced as the camera frame it is, its cells from its grid) its derived cells hold
// most of the scene and overflow. In its unit, the mug keeps 15% and nothing is said.
TEST(Cli, AMissedTargetIsSaidWithItsCause) {
  const std::string out = (tmpdir() / "target_out.ply").string();
  // A scan too short for the rate control to pay its error back (2 mm of 60-point profiles, about
  // 1,070 finite points against its 8,192-point horizon): off by more than the warning's 20% (0.25
  // kept, with one floor cell: too few to be the cause, so the floor is not named). bun0.pcd (397
  // points) was this case until the 2026-12-22 (cb89077) build's rates met its target within 12%.
  const std::string tiny = (tmpdir() / "tiny_scan.ply").string();
  ASSERT_EQ(run("sim " + tiny + " --length-mm 2 --points-per-profile 60 --quiet").code, 0);
  const Result small = run("simplify " + tiny + " " + out + " --target-keep 0.15 --stats --quiet");
  ASSERT_EQ(small.code, 0) << small.err;
  EXPECT_GT(std::abs(field(small.out, "keep_rate") - 0.15), 0.2 * 0.15);
  EXPECT_NE(small.err.find("against --target-keep 0.15"), std::string::npos) << small.err;
  EXPECT_EQ(small.err.find("below the floor"), std::string::npos) << small.err;
  const auto tiny_finite = static_cast<long>(field(small.out, "points_in") - field_in(small.out, "rejected", "total"));
  EXPECT_NE(small.err.find("this input had " + std::to_string(tiny_finite)), std::string::npos) << small.err;
  const std::string mug = data("table_scene_mug_stereo_textured.pcd");
  const Result mm = run("simplify " + mug + " " + out + " --target-keep 0.15 --units mm --travel-axis y --stats --quiet");
  ASSERT_EQ(mm.code, 0) << mm.err;
  const double finite = field(mm.out, "points_in") - field_in(mm.out, "rejected", "total");
  EXPECT_GT(field_in(mm.out, "degraded", "cell_overflow_points"), 0.05 * finite);
  EXPECT_NE(mm.err.find("against --target-keep 0.15"), std::string::npos) << mm.err;
  EXPECT_NE(mm.err.find("because their cell was full"), std::string::npos) << mm.err;
  EXPECT_NE(mm.err.find("--units m"), std::string::npos) << mm.err;
  const Result m = run("simplify " + mug + " " + out + " --target-keep 0.15 --units m --stats --quiet");
  ASSERT_EQ(m.code, 0) << m.err;
  EXPECT_NEAR(static_cast<double>(field(m.out, "points_out")) / finite, 0.15, 0.15 * 0.2);
  EXPECT_EQ(m.err.find("warning"), std::string::npos) << m.err;
}

// Rows that do not advance like a scan's (here: a scan's lines written in shuffled order) are cut into slices instead, and say so.
TEST(Cli, RowsThatDoNotAdvanceAreSliced) {
  const std::string scan = (tmpdir() / "shuffle_scan.ply").string();
  ASSERT_EQ(run("sim " + scan + " --length-mm 30 --sensors 1 --quiet").code, 0);
  std::string err;
  auto rd = seamstream::io::CloudReader::open(scan, &err);
  ASSERT_TRUE(rd) << err;
  const std::size_t stride = rd->info().extras_stride;
  std::vector<seamstream::Point> all(rd->info().points);
  std::vector<unsigned char> ex(all.size() * stride);
  ASSERT_EQ(rd->read(all.data(), ex.data(), all.size(), &err), static_cast<long>(all.size())) << err;
  const std::size_t per = 800, lines = all.size() / per;  // the simulator's profile length
  std::vector<std::size_t> order(lines);
  for (std::size_t i = 0; i < lines; ++i) order[i] = i;
  std::uint64_t x = 12345;  // a seeded Fisher-Yates shuffle (LCG), the same on every platform
  for (std::size_t i = lines - 1; i > 0; --i) {
    x = x * 6364136223846793005ull + 1442695040888963407ull;
    std::swap(order[i], order[static_cast<std::size_t>((x >> 33) % (i + 1))]);
  }
  const std::string shuffled = (tmpdir() / "shuffled.ply").string();
  auto w = seamstream::io::CloudWriter::create(shuffled, rd->info().extras, &err, false);
  ASSERT_TRUE(w) << err;
  for (std::size_t l : order) ASSERT_TRUE(w->write(all.data() + l * per, nullptr, ex.data() + l * per * stride, per, &err));
  ASSERT_TRUE(w->close(&err));
  const Result r = run("simplify " + shuffled + " " + (tmpdir() / "shuffled_out.ply").string() + " --stats --quiet");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(text_field(r.out, "travel_axis_source"), "sliced");
  EXPECT_EQ(text_field(r.out, "scanlines_from"), "slices");
  EXPECT_NE(r.err.find("do not advance"), std::string::npos) << r.err;
  EXPECT_EQ(field(r.out, "late"), 0);
  EXPECT_EQ(field(r.out, "points_in"), static_cast<double>(lines * per));
}

// --slice-mm is honoured for organized input too (the way out when rows mislead), and an output
// that is the input is refused before anything is written.
TEST(Cli, SliceMmIsHonouredEverywhereAndInputIsNeverOverwritten) {
  const std::string out = (tmpdir() / "mug_sliced.pcd").string();
  const Result r = run("simplify " + data("table_scene_mug_stereo_textured.pcd") + " " + out + " --units m --slice-mm 5 --stats --quiet");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(text_field(r.out, "scanlines_from"), "slices");
  EXPECT_EQ(field(r.out, "nonfinite"), 97920);
  const std::string scan = (tmpdir() / "self.ply").string();
  ASSERT_EQ(run("sim " + scan + " --length-mm 10 --quiet").code, 0);
  const auto size = fs::file_size(scan);
  const Result self = run("simplify " + scan + " " + scan);
  EXPECT_EQ(self.code, 2);
  EXPECT_NE(self.err.find("same file"), std::string::npos) << self.err;
  EXPECT_EQ(fs::file_size(scan), size);
  EXPECT_EQ(run("simplify " + scan + " " + out + " --slice-mm 1e-30").code, 2);
}

// Issue #8, part 1: at the paper's density (1.8 mm spacing) 4 mm cells hold about five points, so
// a 5% target is below the floor of one point per cell: the floor is kept (no holes), counted in
// floor_cells, and said on stderr.
TEST(Cli, TargetBelowTheOnePointFloorIsReported) {
  const std::string scan = (tmpdir() / "paper_density.ply").string();
  ASSERT_EQ(run("sim " + scan + " --points-per-profile 73 --step-mm 1.8 --length-mm 100 --quiet").code, 0);
  const Result r = run("simplify " + scan + " " + (tmpdir() / "paper_out.ply").string() +
                       " --cell-mm 4 --target-keep 0.05 --stats --quiet");
  ASSERT_EQ(r.code, 0) << r.err;
  const double finite = field(r.out, "points_in") - field(r.out, "total");
  EXPECT_GT(field(r.out, "points_out") / finite, 0.1);  // ~one point per 4.6-point cell
  EXPECT_GT(field(r.out, "floor_cells"), 0);
  EXPECT_GE(field(r.out, "points_out"), field(r.out, "flat") + field(r.out, "steep"));  // every cell kept one
  EXPECT_NE(r.err.find("below the floor"), std::string::npos) << r.err;
  // A target the cells can meet says nothing.
  const Result ok = run("simplify " + scan + " " + (tmpdir() / "paper_out.ply").string() + " --cell-mm 4 --target-keep 0.5 --quiet");
  EXPECT_EQ(ok.err.find("below the floor"), std::string::npos) << ok.err;
}

// The link budget is hard: over a 500 kbit/s CAN bus the budget holds in every one-second window,
// and what it cuts comes from the flat plate first (the weld zone keeps several times the overall
// fraction). Below one point per cell the plate may thin out (no floor under a link budget).
TEST(Cli, LinkBudgetCarriesTheWeldFirst) {
  const Result r = run("bench-link --budget-bps 500000 --link can --profile-rate 1000 --length-mm 150");
  ASSERT_EQ(r.code, 0) << r.err;
  const auto at = r.out.find("\"run\":\"budget\"");
  ASSERT_NE(at, std::string::npos) << r.out;
  const auto begin = r.out.rfind('\n', at), end = r.out.find('\n', at);  // that run's line
  const std::string b = r.out.substr(begin == std::string::npos ? 0 : begin + 1, end - (begin == std::string::npos ? 0 : begin + 1));
  EXPECT_LE(field(b, "peak_bps_in_1s"), 500000);
  const double overall = field(b, "delivered") / field(b, "points_in");
  EXPECT_GT(overall, 0.0);
  EXPECT_GE(field(b, "weld_retention"), 3.0 * overall) << b;
}

// A profile that the live path cannot carry to the core (longer than --ring-points; or a full ring
// when the simplifier falls behind) is counted with its points and said on stderr: never a silent loss.
TEST(Cli, LiveDropsBeforeTheCoreAreCountedAndSaid) {
  const int port = 40000 + (::getpid() + 7) % 20000;
  const std::string bin = SEAMSTREAM_CLI;
  const std::string out = (tmpdir() / "live_drop.json").string(), err = (tmpdir() / "live_drop.err").string();
  const std::string live = listen_then(bin + " run --source udp://127.0.0.1:" + std::to_string(port) +
                                           " --idle-ms 1500 --ring-points 100 --stats >" + out, err,
                                       bin + " sim --udp 127.0.0.1:" + std::to_string(port) + " --rate 2000 --length-mm 5 2>/dev/null");
  ASSERT_EQ(std::system(live.c_str()), 0);
  const std::string j = slurp(out), e = slurp(err);
  EXPECT_EQ(field(j, "profiles_complete"), 42) << j;
  EXPECT_EQ(field(j, "too_long_for_ring"), 42) << j;  // 800-point profiles, 100-point ring slots
  EXPECT_EQ(field(j, "too_long_points"), 42 * 800) << j;
  EXPECT_EQ(field(j, "points_in"), 0) << j;
  EXPECT_NE(e.find("longer than --ring-points"), std::string::npos) << e;
}

namespace {
// Starts `cmd` in the background (stderr to `err`, exit code to ERR.code) and returns once it says
// it is listening (at most 10 s).
void start_listener(const std::string& cmd, const std::string& err) {
  fs::remove(err + ".code");
  fs::remove(err);
  // The code is written beside ERR.code and renamed onto it, so that listener_code never reads the
  // file between its creation and the write (an empty read was taken for a listener that never ended).
  ASSERT_EQ(std::system(("(" + cmd + " 2>" + err + "; echo $? >" + err + ".code.tmp; mv " + err + ".code.tmp " + err +
                         ".code) &").c_str()), 0);
  for (int i = 0; i < 500 && slurp(err).find("receiving on") == std::string::npos; ++i) usleep(20000);
  ASSERT_NE(slurp(err).find("receiving on"), std::string::npos) << slurp(err);
}
// Waits (at most 20 s) for a background listener's exit code.
int listener_code(const std::string& err) {
  for (int i = 0; i < 1000 && !fs::exists(err + ".code"); ++i) usleep(20000);
  const std::string c = slurp(err + ".code");
  return c.empty() ? -1 : std::stoi(c);
}
// Sends every UDP datagram of a capture to 127.0.0.1:port, as an attacker replaying a recording would.
std::size_t replay_to(const std::string& pcap, int port) {
  std::string err;
  auto rd = seamstream::drivers::PcapReader::open(pcap, &err);
  EXPECT_TRUE(rd) << err;
  auto tx = seamstream::drivers::UdpSender::open(seamstream::proto::Endpoint{0x7F000001, static_cast<std::uint16_t>(port)}, &err);
  EXPECT_TRUE(tx) << err;
  if (!rd || !tx) return 0;
  seamstream::drivers::Datagram dg;
  std::size_t n = 0;
  while (rd->next(&dg, &err)) {
    n += tx->send(dg.data, dg.len);
    usleep(200);
  }
  return n;
}
}  // namespace

// Authentication is the default path: no key, no robot link, unless the user says --insecure.
TEST(Cli, TheRobotLinkNeedsAKeyUnlessToldInsecure) {
  const std::string dir = tmpdir().string(), src = " --source pcap:" + data("sspf_clean.pcap") + " --speed 0";
  const Result tx = run("run" + src + " --sink udp://127.0.0.1:9");
  EXPECT_EQ(tx.code, 2);
  EXPECT_NE(tx.err.find("--sink needs --key FILE"), std::string::npos) << tx.err;
  const std::string listen = "receive --source udp://127.0.0.1:" + std::to_string(free_port(17)) + " --idle-ms 10";
  const Result rx = run(listen);
  EXPECT_EQ(rx.code, 2);
  EXPECT_NE(rx.err.find("--insecure"), std::string::npos) << rx.err;
  EXPECT_EQ(run("run" + src + " --sink udp://127.0.0.1:9 --insecure").code, 0);
  EXPECT_EQ(run(listen + " --insecure").code, 0);
  // keygen: 0600, never over an existing key unless --force; a key others can read is refused.
  const std::string k = dir + "/once.key";
  fs::remove(k);
  ASSERT_EQ(run("keygen " + k).code, 0);
  EXPECT_EQ(fs::status(k).permissions(), fs::perms::owner_read | fs::perms::owner_write);
  const Result again = run("keygen " + k);
  EXPECT_EQ(again.code, 1);
  EXPECT_NE(again.err.find("exists"), std::string::npos) << again.err;
  EXPECT_EQ(run("keygen --force " + k).code, 0);
  fs::permissions(k, fs::perms::group_read | fs::perms::others_read, fs::perm_options::add);
  const Result open = run("run" + src + " --sink udp://127.0.0.1:9 --key " + k);
  EXPECT_EQ(open.code, 1);
  EXPECT_NE(open.err.find("chmod 600"), std::string::npos) << open.err;
}

// The review: a restarted receiver accepted a full replay of an earlier run, and a restarted
// sender was locked out. Both ends now keep their freshness beside the key.
TEST(Cli, FreshnessSurvivesRestartsOfSenderAndReceiver) {
  const std::string bin = SEAMSTREAM_CLI, dir = (tmpdir() / "fresh").string();
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::string key = dir + "/link.key", cap = dir + "/run1.pcap";
  ASSERT_EQ(run("keygen " + key).code, 0);
  const std::string src = " --source pcap:" + data("sspf_clean.pcap") + " --speed 0 --target-keep 0.2 --key " + key;
  // Run 1, recorded off the wire by an eavesdropper.
  const int p = free_port(11), q = free_port(12);
  start_listener(bin + " record --source udp://127.0.0.1:" + std::to_string(p) + " --out " + cap + " --idle-ms 1500", dir + "/rec.err");
  const Result run1 = run("run" + src + " --sink udp://127.0.0.1:" + std::to_string(p) + " --stats");
  ASSERT_EQ(run1.code, 0) << run1.err;
  ASSERT_EQ(listener_code(dir + "/rec.err"), 0);
  const double frames1 = field_in(run1.out, "sink", "frames");
  ASSERT_GT(frames1, 10);
  EXPECT_EQ(field_in(run1.out, "sink", "scan_id"), 1);  // the sender's first start
  const std::string rx = bin + " receive --source udp://127.0.0.1:" + std::to_string(q) + " --key " + key + " --idle-ms 1500 --stats >";
  // The robot sees run 1 (from the recording): every frame taken.
  start_listener(rx + dir + "/r1.json", dir + "/r1.err");
  EXPECT_EQ(replay_to(cap, q), static_cast<std::size_t>(frames1));
  ASSERT_EQ(listener_code(dir + "/r1.err"), 0);
  EXPECT_EQ(field(slurp(dir + "/r1.json"), "accepted"), frames1) << slurp(dir + "/r1.json");
  // The robot restarts; the recording replayed again: every frame refused, and said.
  start_listener(rx + dir + "/r2.json", dir + "/r2.err");
  replay_to(cap, q);
  ASSERT_EQ(listener_code(dir + "/r2.err"), 0);
  const std::string r2 = slurp(dir + "/r2.json");
  EXPECT_EQ(field(r2, "accepted"), 0) << r2;
  EXPECT_EQ(field(r2, "replayed"), frames1) << r2;
  EXPECT_NE(slurp(dir + "/r2.err").find("rejected as replayed"), std::string::npos);
  // The scanner restarts: its frames are taken at once by the (again restarted) robot.
  start_listener(rx + dir + "/r3.json", dir + "/r3.err");
  const Result run2 = run("run" + src + " --sink udp://127.0.0.1:" + std::to_string(q) + " --stats");
  ASSERT_EQ(run2.code, 0) << run2.err;
  ASSERT_EQ(listener_code(dir + "/r3.err"), 0);
  EXPECT_EQ(field_in(run2.out, "sink", "scan_id"), 2);
  const std::string r3 = slurp(dir + "/r3.json");
  EXPECT_EQ(field(r3, "accepted"), field_in(run2.out, "sink", "frames")) << r3;
  EXPECT_EQ(field(r3, "replayed"), 0) << r3;
  EXPECT_EQ(slurp(key + ".tx-state"), "seamstream freshness v1 2\n");
  EXPECT_EQ(fs::status(key + ".rx-state").permissions(), fs::perms::owner_read | fs::perms::owner_write);
}

// Frames larger than the old 2,048-byte receive buffer reach the robot; a sink with nobody
// listening says the robot got nothing.
TEST(Cli, BigFramesArriveAndASinkWithNoListenerSaysSo) {
  const std::string bin = SEAMSTREAM_CLI, dir = tmpdir().string();
  const int port = free_port(13);
  const std::string src = " --source pcap:" + data("sspf_clean.pcap") + " --speed 0 --insecure --stats";
  start_listener(bin + " receive --source udp://127.0.0.1:" + std::to_string(port) + " --insecure --idle-ms 1500 --stats >" + dir +
                     "/big.json", dir + "/big.err");
  const Result tx = run("run" + src + " --frame-bytes 4000 --sink udp://127.0.0.1:" + std::to_string(port));
  ASSERT_EQ(tx.code, 0) << tx.err;
  ASSERT_EQ(listener_code(dir + "/big.err"), 0);
  const std::string rx = slurp(dir + "/big.json");
  EXPECT_GT(field_in(tx.out, "sink", "frames"), 5);
  EXPECT_EQ(field(rx, "accepted"), field_in(tx.out, "sink", "frames")) << rx;
  EXPECT_EQ(field(rx, "points"), field(tx.out, "points_out"));
  EXPECT_EQ(field(rx, "oversize"), 0);
  // Nobody on the port: the frames are lost, counted, and said.
  const Result lone = run("run" + src + " --sink udp://127.0.0.1:" + std::to_string(free_port(14)));
  EXPECT_EQ(lone.code, 0);
  EXPECT_GT(field_in(lone.out, "sink", "lost"), 0) << lone.out;
  EXPECT_NE(lone.err.find("the robot did not get"), std::string::npos) << lone.err;
}

// A full disk (here: a file size limit, which fails writes the same way) is an error with a
// reason, and leaves no damaged file: keygen wrote an empty message and a 0-byte key, record said
// "recorded 2406 datagrams" with exit 0 while its file ended mid-packet.
TEST(Cli, AFullDiskIsAnErrorNotASilentShortFile) {
  // The limit applies to files only: the command's messages and exit code go through a pipe.
  const std::string bin = SEAMSTREAM_CLI, dir = tmpdir().string();
  auto limited = [&](const char* blocks, const std::string& args) {
    return "(ulimit -f " + std::string(blocks) + "; " + bin + " " + args + "; echo \"exit=$?\") 2>&1 | cat";
  };
  const std::string key = dir + "/full.key";
  fs::remove(key);
  ASSERT_EQ(std::system((limited("0", "keygen " + key) + " >" + dir + "/full.err").c_str()), 0);
  const std::string e1 = slurp(dir + "/full.err");
  EXPECT_NE(e1.find("cannot write: File too large"), std::string::npos) << e1;
  EXPECT_NE(e1.find("exit=1"), std::string::npos) << e1;
  EXPECT_FALSE(fs::exists(key));
  // simplify: the old OUT stays as it was.
  const std::string scan = dir + "/full_in.ply", out = dir + "/full_out.ply";
  ASSERT_EQ(run("sim " + scan + " --length-mm 20 --quiet").code, 0);
  std::ofstream(out) << "previous result\n";
  ASSERT_EQ(std::system((limited("8", "simplify " + scan + " " + out + " --quiet") + " >" + dir + "/full2.err").c_str()), 0);
  const std::string e2 = slurp(dir + "/full2.err");
  EXPECT_NE(e2.find("File too large"), std::string::npos) << e2;
  EXPECT_NE(e2.find("exit=1"), std::string::npos) << e2;
  EXPECT_EQ(slurp(out), "previous result\n");
  // record: stops, says so, exit 1 (not "recorded 2406 datagrams" and 0).
  const int port = free_port(15);
  const std::string cap = dir + "/full.pcap";
  const std::string rec = limited("16", "record --source udp://127.0.0.1:" + std::to_string(port) + " --out " + cap + " --idle-ms 1500");
  ASSERT_EQ(std::system(("(" + rec + " >" + dir + "/full3.err) & for i in $(seq 500); do grep -q 'receiving on' " + dir +
                         "/full3.err && break; sleep 0.02; done; " + bin + " sim --udp 127.0.0.1:" + std::to_string(port) +
                         " --rate 4000 --length-mm 20 2>/dev/null; wait")
                            .c_str()),
            0);
  const std::string e3 = slurp(dir + "/full3.err");
  EXPECT_NE(e3.find("write failed: File too large"), std::string::npos) << e3;
  EXPECT_NE(e3.find("exit=1"), std::string::npos) << e3;
}

// run --source file:CLOUD takes --sink and --key like the live and replayed sources (help lists
// them for all three); a file has no deadline, so the link sets the pace and nothing is dropped.
TEST(Cli, RunFromAFileSendsTheReducedCloudToTheRobot) {
  const std::string bin = SEAMSTREAM_CLI, dir = tmpdir().string();
  const std::string key = dir + "/file.key", scan = dir + "/file_scan.ply";
  fs::remove(key);
  ASSERT_EQ(run("keygen " + key).code, 0);
  ASSERT_EQ(run("sim " + scan + " --length-mm 40 --quiet").code, 0);
  const int port = free_port(16);
  // --idle-ms counts from the start: 4 s, so that a loaded machine's slow start of the sender (ASan, two
  // other tests) does not end the receiver before the first frame (1.5 s did once, 2026-12-25).
  start_listener(bin + " receive --source udp://127.0.0.1:" + std::to_string(port) + " --key " + key +
                     " --idle-ms 4000 --stats >" + dir + "/file_rx.json", dir + "/file_rx.err");
  const Result tx = run("run --source file:" + scan + " --target-keep 0.15 --queue 16 --sink udp://127.0.0.1:" +
                        std::to_string(port) + " --key " + key + " --out " + dir + "/file_run.ply --stats --quiet");
  ASSERT_EQ(tx.code, 0) << tx.err;
  ASSERT_EQ(listener_code(dir + "/file_rx.err"), 0);
  const std::string rx = slurp(dir + "/file_rx.json");
  EXPECT_GT(field_in(tx.out, "sink", "frames"), 20) << tx.out;
  EXPECT_EQ(field_in(tx.out, "sink", "dropped"), 0) << tx.out;
  EXPECT_EQ(field(rx, "accepted"), field_in(tx.out, "sink", "frames")) << rx;
  EXPECT_EQ(field(rx, "points"), field(tx.out, "points_out")) << rx;
  EXPECT_EQ(field_in(tx.out, "sink", "points"), field(tx.out, "points_out")) << tx.out;
  // The encoder is lib's pipeline's, beside the simplifier: the cloud written is simplify's, byte for byte.
  ASSERT_EQ(run("simplify " + scan + " " + dir + "/file_simplify.ply --target-keep 0.15 --quiet").code, 0);
  const std::string ran = slurp(dir + "/file_run.ply");
  EXPECT_GT(ran.size(), 1000u);
  EXPECT_TRUE(ran == slurp(dir + "/file_simplify.ply")) << "run --source file: --sink wrote another cloud than simplify";
}

// laser-line on a 16-bit PGM the test writes itself, its stripe centre known per column.
TEST(Cli, LaserLineReadsAPgmAndWritesTheStripeRowPerColumn) {
  const std::string dir = tmpdir().string(), pgm = dir + "/frame.pgm", csv = dir + "/line.csv";
  const unsigned w = 64, h = 48;
  std::vector<double> truth(w);
  {
    std::ofstream o(pgm, std::ios::binary);
    o << "P5\n# a synthetic 12-bit frame\n" << w << " " << h << "\n4095\n";
    for (unsigned c = 0; c < w; ++c) truth[c] = 20.0 + 0.21 * c;
    for (unsigned r = 0; r < h; ++r)
      for (unsigned c = 0; c < w; ++c) {
        const double d = (r - truth[c]) / 1.6;
        const unsigned v = static_cast<unsigned>(std::lround(3000.0 * std::exp(-0.5 * d * d)));
        o.put(static_cast<char>(v >> 8)).put(static_cast<char>(v & 0xFF));  // PGM: big endian
      }
  }
  const Result r = run("laser-line " + pgm + " --method gauss --out " + csv + " --stats --repeat 5");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(field(r.out, "columns"), w);
  EXPECT_EQ(field(r.out, "valid"), w);
  EXPECT_GT(field(r.out, "mpix_per_s"), 0);
  std::istringstream in(slurp(csv));
  std::string line;
  std::getline(in, line);
  EXPECT_EQ(line, "col,row,peak,width,valid,flags");
  unsigned n = 0;
  while (std::getline(in, line)) {
    unsigned col, peak, width, valid, flags;
    double row;
    ASSERT_EQ(std::sscanf(line.c_str(), "%u,%lf,%u,%u,%u,%u", &col, &row, &peak, &width, &valid, &flags), 6) << line;
    EXPECT_NEAR(row, truth[col], 0.005) << line;
    EXPECT_EQ(valid, 1u);
    ++n;
  }
  EXPECT_EQ(n, w);
  EXPECT_EQ(run("laser-line " + dir + "/missing.pgm").code, 1);
}

// Camera + line laser end to end: the simulator's frames through laser-line extraction and the
// calibration's triangulation, every point against the simulator's truth for its frame and column.
// Returns the sorted errors (mm); *out gets run's --stats.
std::vector<double> profile_errors(const std::string& look, std::string* out) {
  const std::string dir = (tmpdir() / "frames").string(), raw = (tmpdir() / "frames_raw.ply").string();
  fs::remove_all(dir);
  EXPECT_EQ(run("sim --frames " + dir + " --length-mm 5 --seed 11 " + look).code, 0);
  const Result r = run("run --source frames:" + dir + " --stats --raw-out " + raw);
  EXPECT_EQ(r.code, 0) << r.err;
  *out = r.out;
  EXPECT_EQ(field_in(r.out, "frames", "frames"), 21);
  EXPECT_NE(r.out.find("\"balanced\":true"), std::string::npos);
  // The truth: frame, column, row, x, y, z (x relative to the frame's travel), crossings.
  std::map<std::pair<unsigned, unsigned>, std::array<double, 3>> truth;
  std::istringstream t(slurp(dir + "/truth.csv"));
  std::string line;
  std::getline(t, line);
  while (std::getline(t, line)) {
    unsigned f, c;
    double row, x, y, z;
    int crossings;
    if (std::sscanf(line.c_str(), "%u,%u,%lf,%lf,%lf,%lf,%d", &f, &c, &row, &x, &y, &z, &crossings) == 7 && crossings == 1)
      truth[{f, c}] = {x, y, z};
  }
  std::string err;
  auto rd = seamstream::io::CloudReader::open(raw, &err);
  EXPECT_TRUE(rd) << err;
  std::vector<double> e;
  if (!rd) return e;
  std::vector<seamstream::Point> p(1);
  std::vector<unsigned char> ex(rd->info().extras_stride);
  while (rd->read(p.data(), ex.data(), 1, &err) == 1) {
    std::uint32_t tag, frame;
    std::memcpy(&tag, ex.data() + 4, 4);
    std::memcpy(&frame, ex.data() + 8, 4);
    const auto it = truth.find({frame, tag});
    if (it == truth.end()) continue;
    const double dx = p[0].x_mm - 0.25 * frame - it->second[0], dy = p[0].y_mm - it->second[1], dz = p[0].z_mm - it->second[2];
    e.push_back(std::sqrt(dx * dx + dy * dy + dz * dz));
  }
  std::sort(e.begin(), e.end());
  return e;
}

TEST(Cli, CameraFramesTriangulateToTheSimulatedProfile) {
  // Clean stripes; the default look (speckle 0.1, the web's reflection in the flange at 0.25); a
  // clipped 12-bit stripe; a strong reflection. Limits about 1.3x the measured figures (in the
  // comments), so a regression of a third shows.
  struct Look {
    const char* args;
    double rms, p99, max, min_saturated, min_double;
  } looks[] = {
      {"--speckle 0 --reflection 0", 0.008, 0.020, 0.15, 0, 0},  // measured 0.0060, 0.0148, 0.109
      {"", 0.021, 0.055, 0.16, 1, 0},  // measured 0.0179, 0.0474, 0.120 (0.0161, 0.0422 before the background); 30 clipped
      {"--frame-bits 12 --stripe-peak 1.5", 0.019, 0.05, 0.15, 14000, 0},  // 0.0145, 0.0378, 0.114; all clipped
      // The reflection as bright as 0.6 of the stripe: 93 columns see two peaks (the ratio taken
      // over the background since 2026-12-24; 135 on raw values), and keep the stronger (the direct
      // one: the figures stay those of the default look).
      {"--reflection 0.6", 0.021, 0.055, 0.16, 1, 70},
  };
  for (const Look& l : looks) {
    std::string out;
    const std::vector<double> e = profile_errors(l.args, &out);
    ASSERT_GT(e.size(), 10000u) << l.args;
    double ss = 0;
    for (double v : e) ss += v * v;
    const double rms = std::sqrt(ss / static_cast<double>(e.size())), p99 = e[e.size() * 99 / 100];
    std::printf("[%s] profile error against the truth over %zu points: RMS %.4f mm, p99 %.4f mm, max %.4f mm; "
                "saturated %g, double peaks %g\n", l.args, e.size(), rms, p99, e.back(), field_in(out, "frames", "saturated"),
                field_in(out, "frames", "double_peak"));
    EXPECT_LT(rms, l.rms) << l.args;
    EXPECT_LT(p99, l.p99) << l.args;
    EXPECT_LT(e.back(), l.max) << l.args;
    EXPECT_GE(field_in(out, "frames", "saturated"), l.min_saturated) << l.args;
    EXPECT_GE(field_in(out, "frames", "double_peak"), l.min_double) << l.args;
  }
}

// run chooses the laser-line method and gates as laser-line does: frames:DIR?method=..&min_peak=..
// &k_sigma=..&threshold=.. (v4l2: the same keys). The choice reaches the extractor (a min_peak
// above the stripe leaves no valid column; the stats name the method) and a bad value names its key.
TEST(Cli, RunTakesTheLaserLineMethodAndGatesAsSourceOptions) {
  const std::string dir = (tmpdir() / "frames_choice").string(), raw = (tmpdir() / "choice.ply").string();
  fs::remove_all(dir);
  ASSERT_EQ(run("sim --frames " + dir + " --length-mm 2 --seed 3").code, 0);
  Result r = run("run --source 'frames:" + dir + "?method=br4&k_sigma=8&threshold=0.2' --stats --raw-out " + raw);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("\"method\":\"br4\""), std::string::npos) << r.out;
  const double valid = field_in(r.out, "frames", "valid");
  r = run("run --source frames:" + dir + " --stats --raw-out " + raw);
  EXPECT_NE(r.out.find("\"method\":\"cog\""), std::string::npos) << r.out;
  EXPECT_NEAR(valid, field_in(r.out, "frames", "valid"), 0.02 * valid);  // the same stripe found
  r = run("run --source 'frames:" + dir + "?min_peak=65535' --stats --raw-out " + raw);
  EXPECT_EQ(field_in(r.out, "frames", "valid"), 0) << r.out;
  EXPECT_EQ(field_in(r.out, "frames", "too_weak"), field_in(r.out, "frames", "columns"));
  for (const char* bad : {"method=fast", "min_peak=0", "k_sigma=-1", "threshold=0.7", "exposure=5"}) {
    r = run("run --source 'frames:" + dir + "?" + bad + "' --raw-out " + raw);
    EXPECT_EQ(r.code, 2) << bad;
    const std::string key = std::string(bad).substr(0, std::string(bad).find('='));
    EXPECT_NE(r.err.find(key), std::string::npos) << bad << ": " << r.err;
  }
  // laser-line takes the same gates as flags.
  std::string frame;
  for (const auto& e : fs::directory_iterator(dir))
    if (e.path().extension() == ".pgm") frame = e.path().string();
  r = run("laser-line " + frame + " --stats");
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_GT(field(r.err, "valid"), 100) << r.err;
  r = run("laser-line " + frame + " --k-sigma 1000 --stats");
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.err.find("\"valid\":0"), std::string::npos) << r.err;
}

// The calibration against the frames: frames wider than its image_width x image_height are
// refused with both sizes named (another camera's calibration); a file without a travel key is
// refused (it used to put every profile at x = 0).
TEST(Cli, FramesAreCheckedAgainstTheirCalibration) {
  const std::string dir = (tmpdir() / "frames_size").string(), raw = (tmpdir() / "size.ply").string();
  fs::remove_all(dir);
  ASSERT_EQ(run("sim --frames " + dir + " --length-mm 1 --seed 3").code, 0);
  ASSERT_EQ(run("run --source frames:" + dir + " --raw-out " + raw).code, 0);
  std::string cal = slurp(dir + "/calib.yml");
  const auto at = cal.find("image_width: ");
  ASSERT_NE(at, std::string::npos);
  const std::string small = cal.substr(0, at) + "image_width: 100" + cal.substr(cal.find('\n', at));
  { std::ofstream(dir + "/calib.yml") << small; }
  Result r = run("run --source frames:" + dir + " --raw-out " + raw);
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("does not fit the calibration's image_width x image_height"), std::string::npos) << r.err;
  std::string none = cal;
  const auto tr = none.find("travel_mm_per_frame");
  ASSERT_NE(tr, std::string::npos);
  none.erase(tr, none.find('\n', tr) - tr);
  { std::ofstream(dir + "/calib.yml") << none; }
  r = run("run --source frames:" + dir + " --raw-out " + raw);
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("no travel"), std::string::npos) << r.err;
}

// calibrate-plane on simulated frames of a flat target at three heights, starting from a calibration
// whose laser plane is wrong by 3 degrees and 4 mm: the fit recovers the plane the frames were
// rendered with (the simulator's calib.yml).
TEST(Cli, CalibratePlaneRecoversTheLaserPlaneFromFlatTargets) {
  const std::string dir = (tmpdir() / "plane").string();
  fs::remove_all(dir);
  fs::create_directories(dir);
  for (int h : {0, 20, 40})
    ASSERT_EQ(run("sim --frames " + dir + "/t" + std::to_string(h) + " --flat-target-mm " + std::to_string(h)).code, 0);
  std::string calib = slurp(dir + "/t0/calib.yml");
  const auto at = calib.find("data: [", calib.find("laser_plane")) + 7;
  const auto end = calib.find(']', at);
  double truth[4];
  ASSERT_EQ(std::sscanf(calib.substr(at, end - at).c_str(), "%lf, %lf, %lf, %lf", &truth[0], &truth[1], &truth[2], &truth[3]), 4);
  char wrong[200];
  std::snprintf(wrong, sizeof wrong, " %.9f, %.9f, %.9f, %.9f ", truth[0] + 0.05, truth[1], truth[2] - 0.03, truth[3] + 5.0);
  calib.replace(at, end - at, wrong);
  std::ofstream(dir + "/wrong.yml") << calib;
  const std::string targets = " --target " + dir + "/t0:0 --target " + dir + "/t20:20 --target " + dir + "/t40:40";
  const Result r = run("calibrate-plane --calib " + dir + "/wrong.yml" + targets + " --out " + dir + "/fitted.yml");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_GT(field(r.out, "angle_deg"), 2.0);  // the starting plane was that far off
  EXPECT_LT(field(r.out, "rms_mm"), 0.01);
  const std::string fitted = slurp(dir + "/fitted.yml");
  const auto fa = fitted.find("data: [", fitted.find("laser_plane")) + 7;
  double p[4];
  ASSERT_EQ(std::sscanf(fitted.substr(fa).c_str(), "%lf, %lf, %lf, %lf", &p[0], &p[1], &p[2], &p[3]), 4);
  const double cosang = p[0] * truth[0] + p[1] * truth[1] + p[2] * truth[2];
  EXPECT_LT(std::acos(std::min(1.0, cosang)) * 180.0 / M_PI, 0.01);  // measured 1e-4 degrees
  EXPECT_NEAR(p[3], truth[3], 0.01);                                  // measured 1e-4 mm
  // Two targets do not make a plane: one line, exit 2.
  const Result two = run("calibrate-plane --calib " + dir + "/wrong.yml --target " + dir + "/t0:0 --target " + dir + "/t20:20");
  EXPECT_EQ(two.code, 2);
  EXPECT_NE(two.err.find("three or more"), std::string::npos) << two.err;
}

// The emulated camera behind /dev/video-emu for the binary itself (tests/drivers/v4l2_shim.cpp,
// LD_PRELOAD): serving `frames`, offering `offers` (crop, fps, exposure, gain, userptr). Under
// AddressSanitizer the preloaded shim comes before its runtime, which it is told to accept.
std::string camera_env(const std::string& frames, const std::string& offers, const std::string& faults = "") {
  const char* asan = std::getenv("ASAN_OPTIONS");
  return "SEAMSTREAM_V4L2_EMU_FRAMES=" + frames + " SEAMSTREAM_V4L2_EMU_CAMERA=" + offers +
         " SEAMSTREAM_V4L2_EMU_FAULTS=" + faults + " LD_PRELOAD=" +
         SEAMSTREAM_V4L2_SHIM + " ASAN_OPTIONS=" + (asan ? std::string(asan) + ":" : std::string()) +
         "verify_asan_link_order=0 ";
}

// The binary, unchanged, captures from a camera (V4L2 through glibc's open, ioctl, mmap, poll) and
// gives the very file the same frames give from disk; a recording replays the same.
TEST(Cli, TheBinaryCapturesFromACameraAsFromItsFramesAndRecordsAReplayableSession) {
  const std::string dir = (tmpdir() / "cam_frames").string(), rec = (tmpdir() / "cam_rec").string();
  const std::string a = (tmpdir() / "cam_a.ply").string(), b = (tmpdir() / "cam_b.ply").string();
  const std::string c = (tmpdir() / "cam_c.ply").string(), d = (tmpdir() / "cam_d.ply").string();
  fs::remove_all(dir);
  fs::remove_all(rec);
  ASSERT_EQ(run("sim --frames " + dir + " --length-mm 5 --seed 11").code, 0);
  ASSERT_EQ(run("run --source frames:" + dir + " --out " + a).code, 0);
  const std::string dev = "'v4l2:/dev/video-emu?calib=" + dir + "/calib.yml";
  Result r = run("run --source " + dev + "' --idle-ms 300 --stats --out " + b, camera_env(dir, ""));
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.err.find("receiving on v4l2:/dev/video-emu (800x480 GREY at 0,0, mmap buffers)"), std::string::npos) << r.err;
  EXPECT_EQ(field_in(r.out, "frames", "frames"), 21);
  EXPECT_EQ(slurp(a), slurp(b));
  EXPECT_GT(slurp(a).size(), 1000u);
  // A band around the stripe, cropped by the camera into user-pointer buffers: recorded, then
  // replayed from the directory, the same file again.
  const std::string band = "&roi=101,100,600,300&memory=userptr'";
  r = run("record --source " + dev + band + " --out " + rec + " --idle-ms 300", camera_env(dir, "crop,userptr"));
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.err.find("the device adjusted the crop to 100,100,600,300"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("recorded 21 frames"), std::string::npos) << r.err;
  r = run("run --source " + dev + band + " --idle-ms 300 --stats --out " + c, camera_env(dir, "crop,userptr"));
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("\"crop\":\"device\""), std::string::npos);
  EXPECT_NE(r.out.find("\"memory\":\"userptr\""), std::string::npos);
  ASSERT_EQ(run("run --source frames:" + rec + " --out " + d).code, 0);
  EXPECT_EQ(slurp(c), slurp(d));
  // The same band from a camera that cannot crop nor take user memory: cut in software, said.
  r = run("run --source " + dev + band + " --idle-ms 300 --stats --out " + d, camera_env(dir, ""));
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("\"crop\":\"software\""), std::string::npos);
  EXPECT_NE(r.err.find("no USERPTR buffers"), std::string::npos) << r.err;
  // Bad settings: one line naming them.
  r = run("run --source " + dev + "&roi=1,2,3' --idle-ms 300", camera_env(dir, ""));
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("roi must be X,Y,W,H"), std::string::npos) << r.err;
  r = run("run --source " + dev + "&exposure=20000' --idle-ms 300", camera_env(dir, "exposure"));
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("exposure 20000 is outside the device's range 1..10000"), std::string::npos) << r.err;
}

// Frames the camera drops or flags: counted and said, the frames after them at their own travel
// (sequence number times the step: a gap stays a gap), and the recording replays the same.
TEST(Cli, FramesTheCameraLosesLeaveTheirGapInTheScan) {
  const std::string dir = (tmpdir() / "gap_frames").string(), rec = (tmpdir() / "gap_rec").string();
  const std::string a = (tmpdir() / "gap_a.ply").string(), b = (tmpdir() / "gap_b.ply").string();
  fs::remove_all(dir);
  fs::remove_all(rec);
  ASSERT_EQ(run("sim --frames " + dir + " --length-mm 5 --seed 11").code, 0);
  const std::string dev = "'v4l2:/dev/video-emu?calib=" + dir + "/calib.yml'";
  const std::string env = camera_env(dir, "", "5:gap,9:error");  // 3 frames lost before the 6th, the 10th flagged
  Result r = run("run --source " + dev + " --idle-ms 300 --stats --raw-out " + a, env);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.err.find("3 frames dropped by the camera, 1 flagged as errors"), std::string::npos) << r.err;
  EXPECT_EQ(field_in(r.out, "v4l2", "dropped"), 3);
  EXPECT_EQ(field_in(r.out, "v4l2", "error_flagged"), 1);
  EXPECT_EQ(field_in(r.out, "frames", "frames"), 20);
  // The last frame (the 21st on disk) is the camera's 24th (3 lost before the 6th): at 23 x 0.25 mm
  // where the run without faults has it at 20 x 0.25 mm. The flagged frame keeps its place too.
  std::string err;
  auto rd = seamstream::io::CloudReader::open(a, &err);
  ASSERT_TRUE(rd) << err;
  std::vector<seamstream::Point> p(1);
  std::vector<unsigned char> ex(rd->info().extras_stride);
  float xmax = -1e9f;
  while (rd->read(p.data(), ex.data(), 1, &err) == 1) xmax = std::max(xmax, p[0].x_mm);
  ASSERT_TRUE(run("run --source frames:" + dir + " --raw-out " + b).code == 0);
  auto rdb = seamstream::io::CloudReader::open(b, &err);
  ASSERT_TRUE(rdb) << err;
  float xmax0 = -1e9f;
  while (rdb->read(p.data(), ex.data(), 1, &err) == 1) xmax0 = std::max(xmax0, p[0].x_mm);
  EXPECT_NEAR(xmax - xmax0, 3 * 0.25, 0.01);
  r = run("record --source " + dev + " --out " + rec + " --idle-ms 300", env);
  ASSERT_EQ(r.code, 0) << r.err;
  ASSERT_EQ(run("run --source " + dev + " --idle-ms 300 --out " + a, env).code, 0);
  ASSERT_EQ(run("run --source frames:" + rec + " --out " + b).code, 0);
  EXPECT_EQ(slurp(a), slurp(b));
}

// A USB profiler (the emulated one, inside the unchanged binary: umockdev's preload and the
// shim, tests/usb/usb_shim.cpp) streams the simulator's scan; the same datagrams replayed from a
// capture through the UDP path's parsing give the same file, byte for byte.
TEST(Cli, AUsbProfilerGivesTheUdpPathsCloud) {
#ifndef SEAMSTREAM_USB_SHIM
  GTEST_SKIP() << "umockdev was not found at configure time (apt-get install libumockdev-dev umockdev)";
#else
  const std::string a = (tmpdir() / "usb_a.ply").string(), b = (tmpdir() / "usb_b.ply").string();
  const std::string pcap = (tmpdir() / "usb_same.pcap").string();
  const char* asan = std::getenv("ASAN_OPTIONS");
  const std::string env = std::string("LD_PRELOAD='libumockdev-preload.so.0 ") + SEAMSTREAM_USB_SHIM +
                          "' SEAMSTREAM_USB_EMU_SIM_MM=30 SEAMSTREAM_USB_EMU_PCAP=" + pcap + " ASAN_OPTIONS=" +
                          (asan ? std::string(asan) + ":" : std::string()) + "verify_asan_link_order=0 ";
  Result r = run("usb-list", env);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("usb:1209:5353  bus 001 device 002  serial SS-0001  seamstream emulated profiler  firmware 1.2  "
                       "800 points at 1000.000 profiles/s  endpoint 0x81 (512-byte packets)"),
            std::string::npos)
      << r.out;
  r = run("run --source usb:1209:5353 --idle-ms 500 --stats --out " + a, env);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.err.find("receiving on usb:1209:5353 (bus 1 device 2, serial SS-0001, 20 transfers of 15360 bytes"),
            std::string::npos)
      << r.err;
  EXPECT_EQ(field_in(r.out, "usb", "records_lost"), 0);
  EXPECT_EQ(field_in(r.out, "driver", "profiles_complete"), 242);
  ASSERT_EQ(run("run --source pcap:" + pcap + " --speed 0 --out " + b).code, 0);
  EXPECT_GT(slurp(a).size(), 100000u);
  EXPECT_EQ(slurp(a), slurp(b));
  // The packet dump: record the transfers into pcapng (usbmon), Wireshark reads it, and it replays
  // through the same deframer and ingest to the same file again.
  const std::string cap = (tmpdir() / "usb.pcapng").string(), c = (tmpdir() / "usb_c.ply").string();
  r = run("record --source usb:1209:5353 --out " + cap + " --idle-ms 400", env);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.err.find("(1694 records)"), std::string::npos) << r.err;
  if (std::system("command -v tshark >/dev/null 2>&1") == 0) {
    const std::string fields = (tmpdir() / "usb_tshark.txt").string();
    ASSERT_EQ(std::system(("tshark -r " + cap + " -T fields -e usb.transfer_type -e usb.endpoint_address -e usb.urb_type > " + fields +
                           " 2>/dev/null").c_str()), 0);
    std::istringstream t(slurp(fields));
    std::string line;
    int bulk_in = 0, lines = 0;
    while (std::getline(t, line)) {
      ++lines;
      bulk_in += line == "0x03\t0x81\t'C'";
    }
    EXPECT_GT(lines, 100);
    EXPECT_EQ(bulk_in, lines) << slurp(fields).substr(0, 200);  // every frame a completed bulk IN transfer of endpoint 0x81
  }
  r = run("run --source usbcap:" + cap + " --stats --out " + c);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(field_in(r.out, "usbcap", "records"), 1694);
  EXPECT_EQ(slurp(c), slurp(a));
  r = run("run --source usbcap:" + pcap);  // an Ethernet capture is not a USB one
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("is not usbmon"), std::string::npos) << r.err;
  r = run("run --source usb:12345:1 --idle-ms 100");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("usb:VID:PID in hex"), std::string::npos) << r.err;
  r = run("run --source usb:1209:5353,serial=NOPE --idle-ms 100", env);
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("no device with serial NOPE"), std::string::npos) << r.err;
#endif
}

// -- seamstream seam ------------------------------------------------------------------------------

namespace {

// A CSV file as rows of named fields.
std::vector<std::map<std::string, std::string>> read_csv(const std::string& path) {
  std::ifstream f(path);
  std::string line;
  std::vector<std::string> names;
  std::vector<std::map<std::string, std::string>> rows;
  auto split = [](const std::string& l) {
    std::vector<std::string> v;
    std::stringstream s(l);
    for (std::string c; std::getline(s, c, ',');) v.push_back(c);
    if (!l.empty() && l.back() == ',') v.emplace_back();
    return v;
  };
  if (!std::getline(f, line)) return rows;
  names = split(line);
  while (std::getline(f, line)) {
    const auto v = split(line);
    std::map<std::string, std::string> r;
    for (std::size_t i = 0; i < names.size(); ++i) r[names[i]] = i < v.size() ? v[i] : "";
    rows.push_back(r);
  }
  return rows;
}

double num(const std::map<std::string, std::string>& r, const std::string& k) {
  const auto it = r.find(k);
  return it == r.end() || it->second.empty() ? std::nan("") : std::stod(it->second);
}

struct SeamError {
  double root_rms = 0, toe_rms = 0;
  std::size_t matched = 0, truth = 0, unmatched = 0;  // unmatched: vertices with no truth row at their side and travel
};

// The seam's vertices against the simulator's truth rows, matched by side and travel.
SeamError against_truth(const std::string& seam, const std::string& truth) {
  std::map<std::pair<int, long>, std::map<std::string, std::string>> t;
  for (const auto& r : read_csv(truth)) t[{static_cast<int>(num(r, "side")), std::lround(num(r, "travel_mm") * 1000)}] = r;
  SeamError e;
  e.truth = t.size();
  for (const auto& r : read_csv(seam)) {
    if (num(r, "joints") == 0) continue;
    const auto it = t.find({static_cast<int>(num(r, "side")), std::lround(num(r, "travel_mm") * 1000)});
    if (it == t.end()) {
      ++e.unmatched;
      continue;
    }
    const auto& q = it->second;
    e.root_rms += std::pow(num(r, "y") - num(q, "y"), 2) + std::pow(num(r, "z") - num(q, "z"), 2);
    e.toe_rms += 0.5 * (std::pow(num(r, "toe_flange_y") - num(q, "toe_flange_y"), 2) +
                        std::pow(num(r, "toe_flange_z") - num(q, "toe_flange_z"), 2) +
                        std::pow(num(r, "toe_web_y") - num(q, "toe_web_y"), 2) + std::pow(num(r, "toe_web_z") - num(q, "toe_web_z"), 2));
    ++e.matched;
  }
  if (e.matched) {
    e.root_rms = std::sqrt(e.root_rms / static_cast<double>(e.matched));
    e.toe_rms = std::sqrt(e.toe_rms / static_cast<double>(e.matched));
  }
  return e;
}

}  // namespace

TEST(CliSeam, ScanAndReducedCloudAgainstTheSimulatorsTruth) {
  const std::string scan = (tmpdir() / "seam_scan.ply").string(), truth = (tmpdir() / "seam_truth.csv").string();
  const std::string csv = (tmpdir() / "seam.csv").string(), red = (tmpdir() / "seam_red.ply").string();
  ASSERT_EQ(run("sim " + scan + " --length-mm 150 --tack-every-mm 50 --tack-leg-mm 8 --truth-seam " + truth + " --quiet").code, 0);
  Result r = run("seam " + scan + " --out " + csv + " --stats");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(field(r.out, "vertices"), 302);  // 151 a side
  EXPECT_EQ(field(r.out, "profiles"), 1202);
  EXPECT_NE(r.out.find("\"travel_axis\":\"x\""), std::string::npos);
  // The columns the issue names, in the header.
  const std::string header = slurp(csv).substr(0, slurp(csv).find('\n'));
  for (const char* c : {"side", "travel_mm", "timestamp_ns", "x", "y", "z", "toe_flange_x", "toe_web_z", "leg_flange_mm",
                        "leg_web_mm", "root_gap_mm", "dir_x", "dir_y", "dir_z", "quality", "event"})
    EXPECT_NE(("," + header + ",").find("," + std::string(c) + ","), std::string::npos) << c;
  SeamError e = against_truth(csv, truth);
  std::printf("[seam, scan] root rms %.4f toe rms %.4f mm over %zu of %zu\n", e.root_rms, e.toe_rms, e.matched, e.truth);
  EXPECT_EQ(e.matched, e.truth);
  EXPECT_EQ(e.unmatched, 0u);  // every vertex on the truth's 1 mm grid: none left out of the error
  EXPECT_LT(e.root_rms, 0.025);
  EXPECT_LT(e.toe_rms, 0.05);
  int tacks = 0;
  for (const auto& row : read_csv(csv)) tacks += row.at("event").find("tack") != std::string::npos;
  EXPECT_GT(tacks, 0);

  // The robot side: the cloud simplify kept at 15%, each profile pooled with its neighbours. (Without
  // tacks: a pool across a tack's end holds both beads, and the tack's end moves by up to the pool.)
  ASSERT_EQ(run("sim " + scan + " --length-mm 150 --truth-seam " + truth + " --quiet").code, 0);
  ASSERT_EQ(run("simplify " + scan + " " + red + " --target-keep 0.15 --quiet").code, 0);
  r = run("seam " + red + " --out " + csv + " --stats --quiet");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("\"profiles_from\":\"property\""), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("\"pooled\":true"), std::string::npos) << r.out;
  e = against_truth(csv, truth);
  std::printf("[seam, reduced 15%%] root rms %.4f toe rms %.4f mm over %zu of %zu\n", e.root_rms, e.toe_rms, e.matched, e.truth);
  EXPECT_GE(static_cast<double>(e.matched), 0.99 * static_cast<double>(e.truth));
  EXPECT_EQ(e.unmatched, 0u);
  EXPECT_LT(e.root_rms, 0.025);
  EXPECT_LT(e.toe_rms, 0.05);
}

TEST(CliSeam, TransformPutsTheSeamInTheRobotFrame) {
  const std::string scan = (tmpdir() / "seam_xf.ply").string(), xf = (tmpdir() / "handeye.txt").string();
  const std::string a = (tmpdir() / "seam_a.csv").string(), b = (tmpdir() / "seam_b.csv").string();
  ASSERT_EQ(run("sim " + scan + " --length-mm 40 --quiet").code, 0);
  {
    std::ofstream f(xf);  // 90 degrees about z, then (100, 0, 50): (x, y, z) -> (100 - y, x, z + 50)
    f << "# hand-eye\n0 -1 0 100\n1 0 0 0\n0 0 1 50\n0 0 0 1\n";
  }
  ASSERT_EQ(run("seam " + scan + " --out " + a + " --quiet").code, 0);
  Result r = run("seam " + scan + " --out " + b + " --transform " + xf + " --quiet");
  ASSERT_EQ(r.code, 0) << r.err;
  const auto ra = read_csv(a), rb = read_csv(b);
  ASSERT_EQ(ra.size(), rb.size());
  ASSERT_FALSE(ra.empty());
  for (std::size_t i = 0; i < ra.size(); ++i) {
    EXPECT_NEAR(num(rb[i], "x"), 100 - num(ra[i], "y"), 2e-4);
    EXPECT_NEAR(num(rb[i], "y"), num(ra[i], "x"), 2e-4);
    EXPECT_NEAR(num(rb[i], "z"), num(ra[i], "z") + 50, 2e-4);
    EXPECT_NEAR(num(rb[i], "dir_x"), -num(ra[i], "dir_y"), 2e-5);
  }
  // Not a rigid transform: refused with the reason.
  {
    std::ofstream f(xf);
    f << "2 0 0 0\n0 1 0 0\n0 0 1 0\n0 0 0 1\n";
  }
  r = run("seam " + scan + " --out " + b + " --transform " + xf + " --quiet");
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("not a rigid transform"), std::string::npos) << r.err;
}

namespace {

// A seam CSV against gen_tprofile's truth seam (tests/tools/README_gen_tprofile.md): the root's
// distance in the profile plane over the vertices of the sides the scan sees, the coverage of each
// seen side on the vertex grid (every mm of the truth's travel), vertices on a side it cannot see,
// and vertices flagged tack where the truth has no tack.
struct IndependentSeamError {
  double root_rms = 0, root_max = 0, coverage[2] = {0, 0};
  std::size_t matched = 0, unseen = 0, invented_tacks = 0, unmatched = 0;  // unmatched: no truth row at the vertex's side and travel
};

IndependentSeamError against_gen_truth(const std::string& seam, const std::string& truth, bool sees_plus_side) {
  std::map<std::pair<int, long>, std::map<std::string, std::string>> t;
  double lo = 1e30, hi = -1e30;
  for (const auto& r : read_csv(truth)) {
    t[{static_cast<int>(num(r, "side")), std::lround(num(r, "travel_mm") * 1000)}] = r;
    lo = std::min(lo, num(r, "travel_mm"));
    hi = std::max(hi, num(r, "travel_mm"));
  }
  IndependentSeamError e;
  std::set<std::pair<int, long>> have;
  for (const auto& r : read_csv(seam)) {
    if (num(r, "joints") == 0) continue;
    const int side = static_cast<int>(num(r, "side"));
    if (side > 0 && !sees_plus_side) {
      ++e.unseen;
      continue;
    }
    const long at = std::lround(num(r, "travel_mm") * 1000);
    const auto it = t.find({side, at});
    if (it == t.end()) {
      ++e.unmatched;
      continue;
    }
    const double d = std::hypot(num(r, "y") - num(it->second, "root_y"), num(r, "z") - num(it->second, "root_z"));
    e.root_rms += d * d;
    e.root_max = std::max(e.root_max, d);
    ++e.matched;
    have.insert({side, at});
    if (r.at("event").find("tack") != std::string::npos && it->second.at("tack") != "1") ++e.invented_tacks;
  }
  if (e.matched) e.root_rms = std::sqrt(e.root_rms / static_cast<double>(e.matched));
  for (int s = 0; s < 2; ++s) {
    std::size_t grid = 0, hit = 0;
    for (long mm = std::lround(std::ceil(lo)); mm <= std::lround(std::floor(hi)); ++mm, ++grid)
      hit += have.count({s == 0 ? -1 : 1, mm * 1000});
    e.coverage[s] = grid ? static_cast<double>(hit) / static_cast<double>(grid) : 0.0;
  }
  return e;
}

}  // namespace

namespace {
std::vector<seamstream::Point> read_points(const std::string& path);  // every point of a cloud (below)
}  // namespace

// Under a target the seam of a noisy tilted one-sensor scan is not taken for lone cells (2026-12-25):
// at 0.05 mm range noise the seam's cells are just over the threshold and often one in their slab;
// a rule that reduced every steep cell with no steep neighbour as the plate (93a8d37) took the weld
// of gen_tprofile's 0.3 mm tilt-7 scan (scripts/tprofile_scans_heldout2.sh) from 1.66x to 1.11x
// VoxelGrid's. Counted here without VoxelGrid: the share of the points near the bead (within 1.5 mm
// of the toes' chord of the seen side, truth seam) kept, over the share of all points kept.
TEST(Cli, UnderATargetANoisyTiltedSeamIsNotTakenForLoneCells) {
  const std::string base = (tmpdir() / "lone_seam").string();
  const std::string gen = std::string(SEAMSTREAM_GEN_TPROFILE) + " --out " + base + ".ply --truth-seam " + base +
                          ".csv --length 200 --sensors 1 --line-spacing 0.3 --noise 0.05 --tilt-deg 7 --seed 21 >/dev/null 2>&1";
  ASSERT_EQ(std::system(gen.c_str()), 0) << gen;
  const Result r = run("simplify " + base + ".ply " + base + ".out.ply --target-keep 0.147 --quiet");
  ASSERT_EQ(r.code, 0) << r.err;
  std::map<long, std::array<double, 4>> chord;  // travel (um) -> toe_flange y, z, toe_web y, z of side -1
  for (const auto& t : read_csv(base + ".csv"))
    if (num(t, "side") < 0)
      chord[std::lround(num(t, "travel_mm") * 1000)] = {num(t, "toe_flange_y"), num(t, "toe_flange_z"), num(t, "toe_web_y"),
                                                       num(t, "toe_web_z")};
  ASSERT_FALSE(chord.empty());
  const auto near_bead = [&](const std::vector<seamstream::Point>& pts) {
    std::size_t near = 0;
    for (const seamstream::Point& p : pts) {
      auto it = chord.lower_bound(std::lround(static_cast<double>(p.x_mm) * 1000) - 150);
      if (it == chord.end()) continue;
      const auto& c = it->second;
      const double vy = c[2] - c[0], vz = c[3] - c[1];
      const double u = std::clamp(((p.y_mm - c[0]) * vy + (p.z_mm - c[1]) * vz) / (vy * vy + vz * vz), 0.0, 1.0);
      near += std::hypot(p.y_mm - c[0] - u * vy, p.z_mm - c[1] - u * vz) < 1.5 ? 1u : 0u;
    }
    return near;
  };
  const std::vector<seamstream::Point> all = read_points(base + ".ply"), kept = read_points(base + ".out.ply");
  const std::size_t near_in = near_bead(all), near_out = near_bead(kept), in = all.size(), out = kept.size();
  ASSERT_GT(near_in, 0u);
  ASSERT_GT(out, 0u);
  const double ratio = (static_cast<double>(near_out) / static_cast<double>(near_in)) /
                       (static_cast<double>(out) / static_cast<double>(in));
  std::printf("[noisy tilted seam] near the bead %zu of %zu kept, all %zu of %zu: %.2fx the mean share\n", near_out, near_in,
              out, in, ratio);
  // 1.87x (2026-12-25, x86-64); 1.13x with every steep cell without a steep neighbour lone (93a8d37).
  EXPECT_GT(ratio, 1.5);
}

// The robot's side on scans from the independent generator (tests/tools/gen_tprofile, never tuned
// on): the cloud simplify kept at 15% carries each point's profile and sensor; the seam from it holds
// the raw stream's goals (root <= 0.05 mm rms, coverage >= 99% a side seen), invents no tack, and
// gives no vertex on the side a single sensor cannot see. Three scans of the range in
// scripts/bench_seam_reduced.sh (docs/performance.md): two sensors, 0.5 mm lines, tilted 8 degrees
// away from the second sensor; two sensors, a flat bead on 0.3 mm lines and rays; one sensor, a
// concave 10 mm bead, yaw, drift and tilt on 0.4 mm lines.
TEST(CliSeam, ReducedCloudOfIndependentScansHoldsTheRawGoals) {
  const struct {
    const char* name;
    const char* gen;
    bool two_sensors;
  } scans[] = {
      {"tilt", "--sensors 2 --line-spacing 0.5 --noise 0.05 --point-spacing 0.3 --leg 6 --sag 0.9 --tilt-deg -8", true},
      {"flat", "--sensors 2 --line-spacing 0.3 --noise 0.02 --point-spacing 0.3 --bead flat --leg 6 --seed 5", true},
      {"concave", "--sensors 1 --line-spacing 0.4 --noise 0.02 --point-spacing 0.3 --bead concave --leg 10 --sag 1.29 "
                  "--tilt-deg -3 --yaw-deg -6 --drift-mm 3", false},
  };
  for (const auto& s : scans) {
    const std::string base = (tmpdir() / (std::string("gen_") + s.name)).string();
    const std::string gen = std::string(SEAMSTREAM_GEN_TPROFILE) + " --out " + base + ".ply --truth-seam " + base +
                            "_truth.csv --length 200 " + s.gen + " >/dev/null 2>&1";
    ASSERT_EQ(std::system(gen.c_str()), 0) << gen;
    ASSERT_EQ(run("simplify " + base + ".ply " + base + "_red.ply --target-keep 0.15 --quiet").code, 0);
    const Result r = run("seam " + base + "_red.ply --out " + base + "_seam.csv --stats --quiet");
    ASSERT_EQ(r.code, 0) << r.err;
    const IndependentSeamError e = against_gen_truth(base + "_seam.csv", base + "_truth.csv", s.two_sensors);
    std::printf("[seam, reduced 15%%, gen_tprofile %s] root rms %.4f max %.3f mm, coverage %.1f%% / %.1f%%, tacks invented %zu\n",
                s.name, e.root_rms, e.root_max, 100 * e.coverage[0], 100 * e.coverage[1], e.invented_tacks);
    EXPECT_LE(e.root_rms, 0.05) << s.name;
    EXPECT_GE(e.coverage[0], 0.99) << s.name;
    if (s.two_sensors) EXPECT_GE(e.coverage[1], 0.99) << s.name;
    EXPECT_EQ(e.unmatched, 0u) << s.name;  // every vertex on the truth's grid: none left out of the error
    EXPECT_EQ(e.unseen, 0u) << s.name;  // one sensor: the far fillet is hidden, nothing is invented there
    EXPECT_EQ(e.invented_tacks, 0u) << s.name;
    EXPECT_EQ(field(r.out, "tacks"), 0) << s.name;
  }
}

TEST(CliSeam, NoTJointNoSeamAndSaysSo) {
  const std::string csv = (tmpdir() / "seam_none.csv").string();
  for (const std::string& in : {data("bun0.pcd"), data("table_scene_mug_stereo_textured.pcd") + " --units m"}) {
    const Result r = run("seam " + in + " --out " + csv + " --stats");
    EXPECT_EQ(r.code, 1) << in;
    EXPECT_NE(r.err.find("no T-joint"), std::string::npos) << r.err;
    EXPECT_EQ(field(r.out, "vertices"), 0);
    EXPECT_GT(field(r.out, "profiles"), 0) << in;  // slices: a cloud without scanlines
    EXPECT_EQ(field(r.out, "profiles_without_joint"), field(r.out, "profiles")) << r.out;
    EXPECT_EQ(field(r.out, "profiles_with_joint"), 0) << r.out;
    const auto rows = read_csv(csv);
    EXPECT_TRUE(rows.empty());  // the header only: nothing invented
  }
}

// The 'sensor' property indexes each sensor's profiles: an id outside 0..255, or not a whole number,
// is refused naming the file and the value (it was an unchecked index: -1 out of range, 1e9 a 24 GB
// vector, NaN a cast with no defined result).
TEST(CliSeam, SensorIdOutsideItsRangeIsRefused) {
  const std::string csv = (tmpdir() / "seam_sensor.csv").string();
  for (const char* id : {"-1", "1e9", "2.5", "nan", "256"}) {
    const std::string ply = (tmpdir() / "seam_sensor.ply").string();
    {
      std::ofstream f(ply);
      f << "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\n"
           "property float profile\nproperty float sensor\nend_header\n";
      f << "0 0 0 0 0\n0 1 0 0 0\n1 0 0 1 " << id << "\n1 1 0 1 0\n";
    }
    const Result r = run("seam " + ply + " --out " + csv + " --quiet");
    EXPECT_EQ(r.code, 1) << id << ": " << r.err;
    EXPECT_NE(r.err.find("sensor"), std::string::npos) << id << ": " << r.err;
    EXPECT_NE(r.err.find(ply), std::string::npos) << id << ": " << r.err;
    EXPECT_NE(r.err.find("0..255"), std::string::npos) << id << ": " << r.err;
  }
}

// The counters say what their names say and add up: every profile (or slice) has a joint or has none;
// a gated run (pooled, or sliced) says how many joints it dropped off the track; --pool-mm fixes the
// pool, so no profile is pooled wider.
TEST(CliSeam, SeamCountersAddUp) {
  const std::string scan = (tmpdir() / "seam_cnt.ply").string(), red = (tmpdir() / "seam_cnt_red.ply").string();
  const std::string csv = (tmpdir() / "seam_cnt.csv").string();
  // gen_tprofile's tilted two-sensor scan on 0.5 mm lines: at 15% kept many profiles widen their pool
  // (119 of 162 at 1442c92; 81 at 11bdae9, whose flat cells keep points by area; 40 with the rates
  // of 2026-12-25 under a target, docs/algorithm.md, whose weld retention on the full-length scan
  // of this kind went from 1.89x to 2.16x VoxelGrid's; 18 with the line rule of 2026-12-25, 2.24x ->
  // 3.30x; the simulator's denser scan widens none), so the wider pools' counters are exercised.
  const std::string gen = std::string(SEAMSTREAM_GEN_TPROFILE) + " --out " + scan + " --length 40 --sensors 2 --line-spacing 0.5 "
                          "--noise 0.05 --point-spacing 0.3 --leg 6 --sag 0.9 --tilt-deg -8 >/dev/null 2>&1";
  ASSERT_EQ(std::system(gen.c_str()), 0) << gen;
  ASSERT_EQ(run("simplify " + scan + " " + red + " --target-keep 0.15 --quiet").code, 0);
  for (const std::string& args : {scan, scan + " --slice-mm 1", red, red + " --pool-mm 0.5"}) {
    const Result r = run("seam " + args + " --out " + csv + " --stats --quiet");
    ASSERT_EQ(r.code, 0) << args << ": " << r.err;
    const double profiles = field(r.out, "profiles"), with = field(r.out, "profiles_with_joint"),
                 without = field(r.out, "profiles_without_joint");
    EXPECT_GT(profiles, 0) << args;
    EXPECT_EQ(profiles, with + without) << args << ": " << r.out;
    EXPECT_GT(with, 0.9 * profiles) << args;
    const bool gated = args != scan;
    EXPECT_EQ(!std::isnan(field(r.out, "joints_off_track")), gated) << args << ": " << r.out;
    if (args.find("--pool-mm") != std::string::npos) {
      EXPECT_EQ(field(r.out, "profiles_pooled_wider"), 0) << r.out;
      EXPECT_EQ(field(r.out, "pool_mm"), 0.5) << r.out;
    } else if (args == red) {
      EXPECT_GT(field(r.out, "profiles_pooled_wider"), 0.08 * profiles) << r.out;
      EXPECT_LE(field(r.out, "profiles_pooled_wider"), profiles) << r.out;
    }
  }
}

TEST(CliSeam, RunSendsSeamFramesTheRobotWritesTheSameSeam) {
  const std::string bin = SEAMSTREAM_CLI, dir = tmpdir().string();
  ASSERT_EQ(run("keygen " + dir + "/seam.key --force").code, 0);
  const int port = free_port(41);
  const std::string cmd =
      listen_then(bin + " receive --source udp://127.0.0.1:" + std::to_string(port) + " --key " + dir + "/seam.key --seam-out " +
                      dir + "/robot_seam.csv --idle-ms 1500 --stats >" + dir + "/srx.json",
                  dir + "/srx.err",
                  bin + " run --source pcap:" + data("sspf_clean.pcap") + " --speed 0 --target-keep 0.15 --seam-out " + dir +
                      "/scanner_seam.csv --sink udp://127.0.0.1:" + std::to_string(port) + " --key " + dir +
                      "/seam.key --budget-bps 200000 --stats >" + dir + "/stx.json 2>" + dir + "/stx.err");
  ASSERT_EQ(std::system(cmd.c_str()), 0);
  const std::string tx = slurp(dir + "/stx.json"), rx = slurp(dir + "/srx.json");
  const double vertices = field_in(tx, "seam", "vertices");
  EXPECT_GT(vertices, 10) << tx << slurp(dir + "/stx.err");
  EXPECT_EQ(field(rx, "seam_vertices"), vertices) << rx;  // every vertex arrived, under a tight budget
  EXPECT_EQ(field(rx, "forged") + field(rx, "replayed") + field(rx, "bad_format"), 0) << rx;
  // The robot's CSV is the scanner's at the link's quantum (0.01 mm; legs at 0.01 mm).
  const auto a = read_csv(dir + "/scanner_seam.csv"), b = read_csv(dir + "/robot_seam.csv");
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].at("side"), b[i].at("side"));
    EXPECT_EQ(a[i].at("event"), b[i].at("event"));
    for (const char* k : {"x", "y", "z", "toe_flange_y", "toe_web_z", "leg_flange_mm", "travel_mm"}) {
      if (a[i].at(k).empty()) continue;
      EXPECT_NEAR(num(a[i], k), num(b[i], k), 0.0051) << k << " row " << i;
    }
    EXPECT_EQ(a[i].at("timestamp_ns"), b[i].at("timestamp_ns"));
  }
}

TEST(CliSeam, WiresharkDissectorReadsSeamFrames) {
  if (std::system("command -v tshark >/dev/null 2>&1") != 0) GTEST_SKIP() << "tshark is not installed (scripts/setup.sh installs it)";
  const std::string bin = SEAMSTREAM_CLI, dir = tmpdir().string();
  const int port = free_port(43);
  const std::string cap = dir + "/seam.pcap";
  const std::string cmd = listen_then(bin + " record --source udp://127.0.0.1:" + std::to_string(port) + " --out " + cap +
                                          " --idle-ms 1500", cap + ".err",
                                      bin + " run --source pcap:" + data("sspf_clean.pcap") +
                                          " --speed 0 --seam --insecure --sink udp://127.0.0.1:" + std::to_string(port) +
                                          " --stats >" + dir + "/seam_tx.json");
  ASSERT_EQ(std::system(cmd.c_str()), 0);
  const std::string tx = slurp(dir + "/seam_tx.json");
  const std::string lua = std::string(SEAMSTREAM_SOURCE_DIR) + "/docs/integrators/ssrf.lua";
  const std::string out = dir + "/seam_tshark.out";
  ASSERT_EQ(std::system(("tshark -X lua_script:" + lua + " -r " + cap +
                         " -Y ssrf -T fields -e ssrf.kind -e ssrf.cells -e ssrf.bad -e ssrf.seam.side >" + out + " 2>/dev/null").c_str()),
            0);
  std::istringstream lines(slurp(out));
  std::string line;
  double seam_frames = 0, vertices = 0, bad = 0, sides = 0;
  while (std::getline(lines, line)) {
    std::istringstream f(line);
    std::string kind, cells, isbad, side;
    f >> kind >> cells >> isbad >> side;
    bad += isbad == "True" || isbad == "1";
    if (kind != "1") continue;
    ++seam_frames;
    vertices += std::stod(cells);
    std::istringstream ss(side);
    for (std::string v; std::getline(ss, v, ',');) ++sides;
  }
  EXPECT_GT(seam_frames, 0);
  EXPECT_EQ(seam_frames, field_in(tx, "sink", "seam_frames")) << tx;
  EXPECT_EQ(vertices, field_in(tx, "seam", "vertices"));
  EXPECT_EQ(sides, vertices);  // a record parsed for every vertex
  EXPECT_EQ(bad, 0);
}

TEST(CliSeam, RunTransformMovesCloudAndSeamIntoTheRobotFrame) {
  const std::string dir = tmpdir().string(), xf = dir + "/run_handeye.txt";
  {
    std::ofstream f(xf);  // 90 degrees about z, then (100, 0, 50): (x, y, z) -> (100 - y, x, z + 50)
    f << "0 -1 0 100\n1 0 0 0\n0 0 1 50\n0 0 0 1\n";
  }
  const std::string base = "run --source pcap:" + data("sspf_clean.pcap") + " --speed 0 --target-keep 0.2 --quiet";
  ASSERT_EQ(run(base + " --out " + dir + "/run_a.ply --seam-out " + dir + "/run_a.csv").code, 0);
  const Result r = run(base + " --out " + dir + "/run_b.ply --seam-out " + dir + "/run_b.csv --transform " + xf);
  ASSERT_EQ(r.code, 0) << r.err;
  std::string err;
  auto ra = seamstream::io::CloudReader::open(dir + "/run_a.ply", &err), rb = seamstream::io::CloudReader::open(dir + "/run_b.ply", &err);
  ASSERT_TRUE(ra && rb) << err;
  std::vector<seamstream::Point> a(ra->info().points), b(rb->info().points);
  ASSERT_EQ(a.size(), b.size());
  ASSERT_GT(a.size(), 100u);
  std::vector<unsigned char> ea(a.size() * ra->info().extras_stride + 1), eb(b.size() * rb->info().extras_stride + 1);
  ASSERT_EQ(ra->read(a.data(), ea.data(), a.size(), &err), static_cast<long>(a.size()));
  ASSERT_EQ(rb->read(b.data(), eb.data(), b.size(), &err), static_cast<long>(b.size()));
  for (std::size_t i = 0; i < a.size(); ++i) {
    EXPECT_NEAR(b[i].x_mm, 100.0f - a[i].y_mm, 1e-3f);
    EXPECT_NEAR(b[i].y_mm, a[i].x_mm, 1e-3f);
    EXPECT_NEAR(b[i].z_mm, a[i].z_mm + 50.0f, 1e-3f);
  }
  const auto sa = read_csv(dir + "/run_a.csv"), sb = read_csv(dir + "/run_b.csv");
  ASSERT_EQ(sa.size(), sb.size());
  ASSERT_FALSE(sa.empty());
  for (std::size_t i = 0; i < sa.size(); ++i)
    if (sa[i].at("joints") != "0") EXPECT_NEAR(num(sb[i], "x"), 100 - num(sa[i], "y"), 2e-4);
}

// The whole-cloud filters keep what PCL 1.13's keep, on PCL's own scans read by PCL itself
// (tests/peers/pcl_filters.cpp, built where PCL is installed: scripts/bench_peers.sh installs it).
TEST(Cli, FilterKeepsWhatPclKeeps) {
#if defined(SEAMSTREAM_PCL_SKIP)
  GTEST_SKIP() << "a sanitizer build: Eigen frees with its own header under ASan, PCL's libraries allocate with plain malloc, so "
                  "they cannot share a cloud; the release build runs the PCL oracle";
#elif !defined(SEAMSTREAM_PCL_FILTERS)
  GTEST_SKIP() << "PCL 1.13 is not installed (libpcl-dev; scripts/setup.sh --pcl, which the test command runs, installs it): no oracle to compare with";
#else
  const std::string dir = tmpdir().string();
  struct Case {
    const char* file;
    const char* axis;
    const char *lo, *hi, *k, *mult, *leaf;
  };
  for (const Case& c : {Case{"table_scene_mug_stereo_textured.pcd", "z", "0.5", "1.2", "50", "1.0", "0.01"},
                        Case{"table_scene_mug_stereo_textured.pcd", "x", "-0.2", "0.1", "10", "0.2", "0.0037"},
                        Case{"bun0.pcd", "y", "0.05", "0.15", "20", "2.0", "0.005"},
                        Case{"bun0.pcd", "x", "-0.1", "0", "8", "0.5", "0.003"}}) {
    SCOPED_TRACE(std::string(c.file) + " " + c.axis + ":" + c.lo + ":" + c.hi + " K " + c.k + " x" + c.mult + " leaf " + c.leaf);
    const std::string pcl = dir + "/pcl.json";
    ASSERT_EQ(std::system((std::string(SEAMSTREAM_PCL_FILTERS) + " " + data(c.file) + " " + c.axis + " " + c.lo + " " + c.hi + " " +
                           c.k + " " + c.mult + " " + c.leaf + " >" + pcl).c_str()),
              0);
    const std::string want = slurp(pcl);
    const std::string in = data(c.file), out = dir + "/filtered.ply";
    const Result p = run("filter " + in + " " + out + " --units m --quiet --stats --pass-through " + c.axis + ":" + c.lo + ":" + c.hi);
    const Result s = run("filter " + in + " " + out + " --units m --quiet --stats --sor " + c.k + ":" + c.mult);
    const Result v = run("filter " + in + " " + out + " --units m --quiet --stats --voxel " + c.leaf);
    const Result n = run("filter " + in + " " + out + " --units m --quiet --stats --voxel " + std::string(c.leaf) + ":nearest");
    ASSERT_EQ(p.code + s.code + v.code + n.code, 0) << p.err << s.err << v.err << n.err;
    EXPECT_EQ(field(p.out, "points_out"), field(want, "pass_through")) << want;
    // PCL passes NaN points through its outlier removal (as distance 0); ours drops them.
    EXPECT_EQ(field(s.out, "points_out"), field(want, "sor_finite")) << want;
    EXPECT_EQ(field(v.out, "points_out"), field(want, "voxel")) << want;
    EXPECT_EQ(field(n.out, "points_out"), field(want, "voxel")) << "the improved grid keeps one point a voxel too";
    for (const Result* r : {&p, &s, &v, &n}) EXPECT_NE(r->out.find("\"balanced\":true"), std::string::npos) << r->out;
  }
#endif
}

TEST(Cli, FilterRefusesWhatItCannotDo) {
  const std::string dir = tmpdir().string();
  Result r = run("filter " + data("bun0.pcd") + " " + dir + "/f.ply --units m --sor 400:1");  // bun0 has 397 points
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("more than K = 400"), std::string::npos) << r.err;
  r = run("filter " + data("bun0.pcd") + " " + dir + "/f.ply --units m --voxel 0.0000001");
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("too small"), std::string::npos) << r.err;
  r = run("filter " + data("bun0.pcd") + " " + dir + "/f.ply --pass-through w:0:1");
  EXPECT_NE(r.code, 0);
  EXPECT_NE(r.err.find("AXIS:MIN:MAX"), std::string::npos) << r.err;
  r = run("filter " + data("table_scene_mug_stereo_textured.pcd") + " " + dir + "/f.ply --units m --voxel 0.01");
  EXPECT_EQ(r.code, 0);
  EXPECT_NE(r.err.find("NaN or infinite"), std::string::npos) << "the dropped NaN points are said: " << r.err;
}

// The stream's filters in front of the simplifier: the counters add up to the file's points, the
// pass-through count is the file's own (counted here), and spurious returns go as outliers.
TEST(Cli, StreamFiltersCountWhatTheyTake) {
  const std::string dir = tmpdir().string(), scan = dir + "/spurious.ply";
  ASSERT_EQ(run("sim " + scan + " --length-mm 60 --outlier 0.01 --seed 5").code, 0);
  std::string err;
  auto rd = seamstream::io::CloudReader::open(scan, &err);
  ASSERT_TRUE(rd) << err;
  std::vector<seamstream::Point> buf(65536);
  const seamstream::io::CloudInfo& info = rd->info();
  int label = -1;
  for (std::size_t i = 0; i < info.extras.size(); ++i)
    if (info.extras[i].name == "label") label = static_cast<int>(i);
  ASSERT_GE(label, 0);
  std::vector<unsigned char> ex(buf.size() * info.extras_stride);
  double total = 0, outside = 0, spurious_inside = 0;
  for (long n; (n = rd->read(buf.data(), ex.data(), buf.size(), &err)) > 0;)
    for (long i = 0; i < n; ++i) {
      ++total;
      const float z = buf[static_cast<std::size_t>(i)].z_mm;
      const bool out_z = z < -5.0f || z > 60.0f;  // NaN is not outside: it goes on and is counted there
      outside += out_z;
      const double lab = seamstream::io::extra_value(ex.data() + static_cast<std::size_t>(i) * info.extras_stride,
                                                     info.extras[static_cast<std::size_t>(label)]);
      spurious_inside += !out_z && lab == static_cast<double>(seamstream::SimLabel::kOutlier);
    }
  ASSERT_GT(spurious_inside, 0);
  for (const char* cmd : {"simplify", "run"}) {
    SCOPED_TRACE(cmd);
    const std::string args = std::string(cmd) == "run" ? "run --source file:" + scan + " --out " + dir + "/k.ply"
                                                       : "simplify " + scan + " " + dir + "/k.ply";
    const Result r = run(args + " --target-keep 0.15 --sor 10:1 --pass-through z:-5:60 --stats");
    ASSERT_EQ(r.code, 0) << r.err;
    const double in = field_in(r.out, "filters", "in"), out = field_in(r.out, "filters", "out");
    EXPECT_EQ(in, total);
    EXPECT_EQ(field_in(r.out, "filters", "outside_limits"), outside);
    EXPECT_GT(outside, 0);
    EXPECT_EQ(out, field(r.out, "points_in")) << "what the filters pass is what the stage takes in";
    EXPECT_EQ(in, out + field_in(r.out, "filters", "outside_limits") + field_in(r.out, "filters", "outliers"));
    // The simulator's spurious returns within the limits (its label 4, counted above: 1,861): the
    // filter takes about as many (1,834). While simplify gave every line sensor 0, the two sensors'
    // lines shared one ring, the mean neighbour distance doubled and it took 4,787.
    EXPECT_NEAR(field_in(r.out, "filters", "outliers"), spurious_inside, 0.1 * spurious_inside);
    EXPECT_NE(r.out.find("\"balanced\":true"), std::string::npos);
  }
  EXPECT_NE(run("simplify " + scan + " " + dir + "/k.ply --sor 65:1").err.find("at most 64"), std::string::npos);
}

namespace {

// The first 16 numbers after "transform": (or another key) in a JSON line (ours nests rows, PCL's
// oracle is flat).
std::array<double, 16> transform_in(const std::string& json, const std::string& key = "transform") {
  std::array<double, 16> t{};
  const std::string quoted = "\"" + key + "\":";
  const auto at = json.find(quoted);
  if (at == std::string::npos) return t;
  const std::string rest = json.substr(at + quoted.size());
  const std::regex num("-?[0-9][0-9.eE+-]*");
  auto it = std::sregex_iterator(rest.begin(), rest.end(), num);
  for (std::size_t i = 0; i < 16 && it != std::sregex_iterator(); ++i, ++it) t[i] = std::stod(it->str());
  return t;
}

std::vector<seamstream::Point> read_points(const std::string& path) {
  std::string err;
  auto rd = seamstream::io::CloudReader::open(path, &err);
  std::vector<seamstream::Point> pts, batch(4096);
  if (!rd) return pts;
  for (long got; (got = rd->read(batch.data(), nullptr, batch.size(), &err)) > 0;) pts.insert(pts.end(), batch.begin(), batch.begin() + got);
  return pts;
}

// Writes pts turned by `deg` about z and then x through `c`, moved by (dx, dy, dz), scaled by `scale`.
void write_moved(const std::vector<seamstream::Point>& pts, const std::string& path, double deg, const double c[3], const double d[3],
                 double scale) {
  const double a = deg * 3.14159265358979323846 / 180.0, ca = std::cos(a), sa = std::sin(a);
  std::vector<seamstream::Point> out;
  for (const auto& p : pts) {
    if (!std::isfinite(p.x_mm) || !std::isfinite(p.y_mm) || !std::isfinite(p.z_mm)) continue;
    const double x = p.x_mm - c[0], y = p.y_mm - c[1], z = p.z_mm - c[2];
    const double x1 = ca * x - sa * y, y1 = sa * x + ca * y, z1 = z;      // about z
    const double y2 = ca * y1 - sa * z1, z2 = sa * y1 + ca * z1;          // about x
    seamstream::Point q = p;
    q.x_mm = static_cast<float>(scale * (x1 + c[0] + d[0]));
    q.y_mm = static_cast<float>(scale * (y2 + c[1] + d[1]));
    q.z_mm = static_cast<float>(scale * (z2 + c[2] + d[2]));
    out.push_back(q);
  }
  std::string err;
  auto w = seamstream::io::CloudWriter::create(path, {}, &err, false);
  ASSERT_TRUE(w && w->write(out.data(), nullptr, nullptr, out.size(), &err) && w->close(&err)) << err;
}

}  // namespace

TEST(Cli, RegisterIcpAgreesWithPcl) {
#if defined(SEAMSTREAM_PCL_SKIP)
  GTEST_SKIP() << "a sanitizer build: Eigen frees with its own header under ASan, PCL's libraries allocate with plain malloc, so "
                  "they cannot share a cloud; the release build runs the PCL oracle";
#elif !defined(SEAMSTREAM_PCL_REGISTER)
  GTEST_SKIP() << "PCL 1.13 is not installed (libpcl-dev; scripts/setup.sh --pcl, which the test command runs, installs it): no oracle to compare with";
#else
  // PCL's IterativeClosestPoint and ours from the same start, on the same files, with the same
  // correspondence distance, run until their steps stop: the same fixed point, to 1e-5 in every
  // entry of the matrix (PCL's float transforms gather about 2e-7 of rounding an iteration).
  const std::string dir = tmpdir().string();
  const std::string scan = dir + "/plate.ply";
  ASSERT_EQ(run("sim " + scan + " --length-mm 200 --step-mm 1 --points-per-profile 300 --tack-every-mm 70 --tack-leg-mm 9 "
                "--tack-length-mm 15 --weld-leg-mm 0 --seed 5").code, 0);
  std::vector<seamstream::Point> plate;
  {
    const auto all = read_points(scan);
    for (std::size_t i = 0; i < all.size(); i += 5) plate.push_back(all[i]);
  }
  struct Case {
    const char* name;
    std::vector<seamstream::Point> pts;
    double scale, deg, c[3], d[3];
    const char* max_distance;
  };
  const std::vector<Case> cases = {
      {"bun0", read_points(data("bun0.pcd")), 1.0, 8.0, {-0.03, 0.1, 0.03}, {0.01, -0.005, 0.008}, "0.05"},
      // The plate in metres, as PCL's scans are: 3 degrees and a few millimetres off.
      {"plate", plate, 0.001, 3.0, {100, 0, 20}, {2, -3, 1.5}, "0.01"}};
  for (const Case& c : cases) {
    SCOPED_TRACE(c.name);
    ASSERT_GT(c.pts.size(), 300u);
    const std::string tgt = dir + "/target.pcd", src = dir + "/source.pcd";
    const double none[3] = {0, 0, 0};
    write_moved(c.pts, tgt, 0, none, none, c.scale);
    write_moved(c.pts, src, c.deg, c.c, c.d, c.scale);
    const std::string ref = dir + "/pcl.json";
    ASSERT_EQ(std::system((std::string(SEAMSTREAM_PCL_REGISTER) + " " + src + " " + tgt + " " + c.max_distance + " 200 >" + ref).c_str()), 0);
    const std::string want = slurp(ref);
    const Result r = run("register " + src + " " + tgt + " --method icp --units m --fine-leaf 0 --max-distance " + c.max_distance +
                         " --max-iterations 200 --stats --quiet");
    ASSERT_EQ(r.code, 0) << r.err;
    // After ICP ours slides along an extrusion by the clouds' extents and keeps the better fit
    // (docs/registration.md); PCL does not. So PCL is compared with our ICP's own fixed point
    // before the slide, and a slide must fit at least as well as PCL's result.
    const bool slid = r.out.find("\"by_extent\":true") != std::string::npos;
    const auto a = transform_in(r.out, slid ? "unslid_transform" : "transform"), b = transform_in(want);
    if (slid) {
      std::printf("%s: slid by the ends: rmse %.3g against PCL's %.3g\n", c.name, field(r.out, "rmse"), std::sqrt(field(want, "fitness_score")));
      EXPECT_LE(field(r.out, "rmse"), std::sqrt(field(want, "fitness_score")) + 1e-9) << r.out;
    }
    double worst = 0;
    for (int i = 0; i < 16; ++i) worst = std::max(worst, std::fabs(a[i] - b[i]));
    std::printf("%s: ours %.4f s (%d iterations), PCL %.4f s, largest difference %.2e\n", c.name, field_in(r.out, "seconds", "fine"),
                static_cast<int>(field(r.out, "iterations")), field(want, "seconds"), worst);
    EXPECT_LT(worst, 1e-5) << r.out << "\n" << want;
    EXPECT_GT(field(r.out, "fitness"), 0.9) << r.out;
  }
#endif
}

TEST(Cli, RegisterWritesItsTransformAndRefusesWhatItCannotTrust) {
  const std::string dir = tmpdir().string();
  const std::string scan = dir + "/plate.ply", moved = dir + "/moved.ply", t = dir + "/T.txt", aligned = dir + "/aligned.xyz";
  ASSERT_EQ(run("sim " + scan + " --length-mm 150 --step-mm 2 --points-per-profile 200 --noise-mm 0 --dropout 0 --outlier 0 "
                "--tack-every-mm 60 --tack-leg-mm 9 --tack-length-mm 15 --weld-leg-mm 0").code, 0);
  const auto plate = read_points(scan);
  const double c[3] = {75, 0, 10}, d[3] = {4, -6, 3};
  write_moved(plate, moved, 12.0, c, d, 1.0);
  std::filesystem::remove(t);
  const Result r = run("register " + moved + " " + scan + " --out " + t + " --aligned " + aligned + " --quiet --stats");
  ASSERT_EQ(r.code, 0) << r.err;
  // T.txt: four rows of four numbers, the last 0 0 0 1, the same matrix as the stats.
  std::ifstream f(t);
  std::array<double, 16> m{};
  for (double& x : m) ASSERT_TRUE(f >> x);
  const auto s = transform_in(r.out);
  for (int i = 0; i < 16; ++i) EXPECT_NEAR(m[i], s[i], 1e-9) << i;
  EXPECT_EQ(m[12], 0);
  EXPECT_EQ(m[15], 1);
  // The aligned SOURCE lies on the scan it was moved from: point i onto point i.
  const auto back = read_points(aligned);
  ASSERT_EQ(back.size(), plate.size());
  double worst = 0;
  for (std::size_t i = 0; i < plate.size(); ++i)
    worst = std::max(worst, static_cast<double>(std::hypot(back[i].x_mm - plate[i].x_mm, back[i].y_mm - plate[i].y_mm, back[i].z_mm - plate[i].z_mm)));
  EXPECT_LT(worst, 0.01) << r.out;
  // A cloud far from the other, fine stage only: exit 3, the fitness said, no transform written.
  std::filesystem::remove(t);
  const double far[3] = {400, 0, 0};
  write_moved(plate, moved, 0, c, far, 1.0);
  const Result no = run("register " + moved + " " + scan + " --method icp --out " + t);
  EXPECT_EQ(no.code, 3) << no.err;
  EXPECT_NE(no.err.find("did not converge: only 0.0% of SOURCE"), std::string::npos) << no.err;
  EXPECT_FALSE(std::filesystem::exists(t));
  // All on a line: no rotation about it. Too few points. A file that is not there.
  {
    std::ofstream l(dir + "/line.xyz");
    for (int i = 0; i < 50; ++i) l << i << " " << 2 * i << " " << 3 * i << "\n";
  }
  const Result line = run("register " + dir + "/line.xyz " + scan);
  EXPECT_EQ(line.code, 1);
  EXPECT_NE(line.err.find("SOURCE's points all lie on a line"), std::string::npos) << line.err;
  {
    std::ofstream l(dir + "/few.xyz");
    for (int i = 0; i < 5; ++i) l << i << " " << i * i << " 1\n";
  }
  const Result few = run("register " + scan + " " + dir + "/few.xyz");
  EXPECT_EQ(few.code, 1);
  EXPECT_NE(few.err.find("TARGET has 5 finite points"), std::string::npos) << few.err;
  EXPECT_EQ(run("register " + dir + "/none.ply " + scan).code, 1);
}

TEST(Cli, InspectMeasuresTheScannedPlateAgainstItsDrawing) {
  // A plate built 0.3-0.5 mm off its drawing, scanned tilted: inspect registers the scan onto the
  // drawing's nominal and measures it; each dimension within 0.1 mm of the simulator's truth.
  const std::string dir = tmpdir().string();
  const std::string scan = dir + "/plate.ply", dev = dir + "/dev.ply", rep = dir + "/report.json", png = dir + "/dev.png";
  // 800 points a profile and sensor (0.25 mm apart on the plates at this standoff): the seam stage's
  // legs are biased short by about half a point spacing (0.11 mm at 400 points, 0.015 at 800).
  ASSERT_EQ(run("sim " + scan + " --length-mm 120 --step-mm 1 --points-per-profile 800 --standoff-mm 300 --flange-width-mm 120.5 "
                "--flange-thickness-mm 12.2 --web-height-mm 80.4 --web-thickness-mm 10.3 --weld-leg-mm 6.3 --tilt-deg 1.5 --warp-mm 0")
                .code,
            0);
  const Result r = run("inspect " + scan + " --nominal tprofile:flange_width=120 --out " + dev + " --report " + rep + " --picture " + png);
  ASSERT_EQ(r.code, 0) << r.err;
  const std::string report = std::regex_replace(slurp(rep), std::regex(":\\s+"), ":");
  EXPECT_NE(report.find("\"balanced\":true"), std::string::npos) << report;
  const std::map<std::string, double> truth = {{"web_height", 80.4},         {"web_thickness", 10.3},         {"flange_width", 120.5},
                                                {"weld_leg_flange_left", 6.3}, {"weld_leg_web_left", 6.3},      {"weld_leg_flange_right", 6.3},
                                                {"weld_leg_web_right", 6.3},   {"web_perpendicularity_left", 0}, {"web_perpendicularity_right", 0}};
  for (const auto& [name, want] : truth) {
    const auto at = report.find("\"name\":\"" + name + "\"");
    ASSERT_NE(at, std::string::npos) << name;
    // The object around the name: from its '{' to its '}'.
    const std::string obj = report.substr(report.rfind('{', at), report.find('}', at) - report.rfind('{', at));
    EXPECT_NEAR(field(obj, "measured"), want, 0.1) << name << ": " << obj;
  }
  EXPECT_NE(report.find("\"bound\":\"lower\""), std::string::npos) << "the flange's thickness is a lower bound";
  EXPECT_NE(r.err.find("web_height"), std::string::npos) << r.err;
  // The deviations PLY: every inspected point with its deviation; the picture is a PNG.
  const auto pts = read_points(dev);
  EXPECT_EQ(static_cast<double>(pts.size()), field(report, "points_inspected"));
  EXPECT_NE(slurp(dev).find("property float deviation"), std::string::npos);
  EXPECT_EQ(slurp(png).substr(1, 3), "PNG");
  // A nominal that is not this plate: the scan does not land on it.
  const Result wrong = run("inspect " + scan + " --nominal " + data("bun0.pcd") + " --method icp --out " + dev + " --report " + rep);
  EXPECT_EQ(wrong.code, 3) << wrong.err;
  EXPECT_NE(wrong.err.find("did not register onto the nominal"), std::string::npos) << wrong.err;
  const Result bad = run("inspect " + scan + " --nominal tprofile:web_hieght=80 --out " + dev + " --report " + rep);
  EXPECT_EQ(bad.code, 2);
  EXPECT_NE(bad.err.find("unknown key 'web_hieght'"), std::string::npos) << bad.err;
}

TEST(Cli, TheStreamsVoxelGridIsTheImprovedGrid) {
  // simplify --voxel LEAF:nearest keeps one original point a cell, as filter --voxel LEAF:nearest
  // does on the whole cloud; the counts differ by the grids' phase only (the stream's grid is the
  // core's, the whole cloud's starts at its minimum): over four phases of a 1 mm grid this scan
  // gives 29,223-31,938 cells, so within 10%.
  const std::string dir = tmpdir().string();
  const std::string scan = dir + "/scan.ply", s = dir + "/stream.ply", w = dir + "/whole.ply";
  ASSERT_EQ(run("sim " + scan + " --length-mm 100").code, 0);
  const Result st = run("simplify " + scan + " " + s + " --voxel 1:nearest --stats --quiet");
  ASSERT_EQ(st.code, 0) << st.err;
  const Result wh = run("filter " + scan + " " + w + " --voxel 1:nearest --stats --quiet");
  ASSERT_EQ(wh.code, 0) << wh.err;
  const double kept = field(st.out, "kept_flat") + field(st.out, "kept_steep"), whole = field(wh.out, "points_out");
  EXPECT_NEAR(kept / whole, 1.0, 0.10) << kept << " against " << whole;
  EXPECT_NE(st.out.find("\"balanced\":true"), std::string::npos);
  EXPECT_NE(st.out.find("\"mode\":\"gravity\""), std::string::npos);
  // Original points only: every kept point is one of the scan's, to the bit. The C library's qsort and
  // bsearch over 12-byte records: this file compiles at -O0 under the sanitizers, where std::sort over
  // tuples was 79% of the test's CPU (2026-12-25).
  struct Xyz {
    float v[3];
  };
  int (*const cmp)(const void*, const void*) = [](const void* a, const void* b) { return std::memcmp(a, b, sizeof(Xyz)); };
  std::vector<Xyz> in;  // the finite ones, sorted
  for (const auto& p : read_points(scan))
    if (std::isfinite(p.x_mm) && std::isfinite(p.y_mm) && std::isfinite(p.z_mm)) in.push_back({{p.x_mm, p.y_mm, p.z_mm}});
  std::qsort(in.data(), in.size(), sizeof(Xyz), cmp);
  std::size_t foreign = 0;
  for (const auto& p : read_points(s)) {
    const Xyz k{{p.x_mm, p.y_mm, p.z_mm}};
    foreign += std::bsearch(&k, in.data(), in.size(), sizeof(Xyz), cmp) == nullptr;
  }
  EXPECT_EQ(foreign, 0u);
  const Result centroid = run("simplify " + scan + " " + s + " --voxel 1");
  EXPECT_EQ(centroid.code, 2);
  EXPECT_NE(centroid.err.find("keeps original points only"), std::string::npos) << centroid.err;
  const Result both = run("simplify " + scan + " " + s + " --voxel 1:nearest --target-keep 0.1");
  EXPECT_EQ(both.code, 2);
  EXPECT_NE(both.err.find("leave out --target-keep"), std::string::npos) << both.err;
}

namespace {
// Every record of a cloud (coordinates and extra properties, bytes), sorted; `skip_first` drops the
// first extra property (the output's class, which the input has not).
std::vector<std::string> cloud_records(const std::string& path, bool skip_first) {
  std::string err;
  auto rd = seamstream::io::CloudReader::open(path, &err);
  EXPECT_TRUE(rd) << err;
  std::vector<std::string> v;
  if (!rd) return v;
  const std::size_t stride = rd->info().extras_stride;
  const std::size_t skip = skip_first && !rd->info().extras.empty() ? rd->info().extras[1].offset : 0;
  std::vector<seamstream::Point> p(4096);
  std::vector<unsigned char> ex(4096 * std::max<std::size_t>(stride, 1));
  for (long n; (n = rd->read(p.data(), ex.data(), p.size(), &err)) > 0;)
    for (long i = 0; i < n; ++i) {
      std::string r(reinterpret_cast<const char*>(&p[static_cast<std::size_t>(i)]), 12);
      r.append(reinterpret_cast<const char*>(ex.data() + static_cast<std::size_t>(i) * stride + skip), stride - skip);
      v.push_back(r);
    }
  std::sort(v.begin(), v.end());
  return v;
}
}  // namespace

// --threads (issue #38, section 2): 1 is the default bit for bit; 2 gives the same file twice,
// also with every thread on one core, keeps distinct original points, and holds the weld zone.
TEST(Cli, SimplifyThreadsDeterministicAndDefaultUnchanged) {
  const std::string d = tmpdir().string(), scan = d + "/thr_scan.ply";
  ASSERT_EQ(run("sim " + scan + " --length-mm 60 --quiet").code, 0);
  const Result a = run("simplify " + scan + " " + d + "/thr_a.ply --target-keep 0.15 --quiet");
  const Result b = run("simplify " + scan + " " + d + "/thr_b.ply --target-keep 0.15 --quiet --threads 1");
  ASSERT_EQ(a.code, 0) << a.err;
  ASSERT_EQ(b.code, 0) << b.err;
  EXPECT_TRUE(slurp(d + "/thr_a.ply") == slurp(d + "/thr_b.ply")) << "--threads 1 differs from no flag";
  const Result t1 = run("simplify " + scan + " " + d + "/thr_t1.ply --target-keep 0.15 --quiet --threads 2 --stats");
  const Result t2 = run("simplify " + scan + " " + d + "/thr_t2.ply --target-keep 0.15 --quiet --threads 2", "taskset -c 0 ");
  // The CLI's test seam: random sleeps at the hand-overs between the threads.
  const Result t3 = run("simplify " + scan + " " + d + "/thr_t3.ply --target-keep 0.15 --quiet --threads 2",
                        "SEAMSTREAM_TEST_SPLIT_DELAY=7 ");
  // No thread started (the test seam): the pushing thread takes every step, as the merger.
  const Result t4 = run("simplify " + scan + " " + d + "/thr_t4.ply --target-keep 0.15 --quiet --threads 2 --stats",
                        "SEAMSTREAM_TEST_SPLIT_STEPPERS=0 timeout 60 ");  // a deadlock fails here, not at ctest's 600 s
  // Three lanes for two sensors: the third stays empty, the first two get what they got with two.
  const Result t5 = run("simplify " + scan + " " + d + "/thr_t5.ply --target-keep 0.15 --quiet --threads 3 --stats");
  ASSERT_EQ(t1.code, 0) << t1.err;
  ASSERT_EQ(t2.code, 0) << t2.err;
  ASSERT_EQ(t3.code, 0) << t3.err;
  ASSERT_EQ(t4.code, 0) << t4.err;
  ASSERT_EQ(t5.code, 0) << t5.err;
  const std::string o1 = slurp(d + "/thr_t1.ply");
  EXPECT_GT(o1.size(), 100000u);
  EXPECT_TRUE(o1 == slurp(d + "/thr_t2.ply")) << "--threads 2 differs between two runs (the second on one core)";
  EXPECT_TRUE(o1 == slurp(d + "/thr_t3.ply")) << "--threads 2 differs under random delays at the hand-overs";
  EXPECT_TRUE(o1 == slurp(d + "/thr_t4.ply")) << "--threads 2 differs when the pushing thread takes every step";
  EXPECT_EQ(field(t4.out, "threads_started"), 0);
  EXPECT_TRUE(o1 == slurp(d + "/thr_t5.ply")) << "--threads 3 (one lane empty) differs from --threads 2";
  EXPECT_EQ(field(t5.out, "threads_started"), 2);
  // run --source file: takes --threads through the same path; the live sources refuse it, said.
  const Result rf = run("run --source file:" + scan + " --out " + d + "/thr_run.ply --target-keep 0.15 --quiet --threads 2");
  ASSERT_EQ(rf.code, 0) << rf.err;
  EXPECT_TRUE(o1 == slurp(d + "/thr_run.ply")) << "run --source file --threads 2 differs from simplify --threads 2";
  // The live sources take --threads too (CliRun.Threads* below); with --sink it is refused, said.
  const Result ru = run("run --source udp://127.0.0.1:47999 --threads 2 --quiet --insecure --sink udp://127.0.0.1:47998");
  EXPECT_EQ(ru.code, 2);
  EXPECT_NE(ru.err.find("--threads 2 does not go with --sink"), std::string::npos) << ru.err;
  EXPECT_NE(t1.out.find("\"balanced\":true"), std::string::npos) << t1.out;
  EXPECT_EQ(field(t1.out, "threads"), 2);
  // The balanced drive: N threads in all, this one and N - 1 started (not one a lane beside it).
  EXPECT_EQ(field(t1.out, "threads_started"), 1);
  const double in = field(t1.out, "points_in");
  EXPECT_EQ(in, 2.0 * 800 * 241);
  EXPECT_NEAR(field(t1.out, "points_out") / in, 0.15, 0.01);
  const Result box = run("simplify " + scan + " " + d + "/thr_box.ply --mode bbox --target-keep 0.15 --stats --quiet");
  ASSERT_EQ(box.code, 0) << box.err;
  EXPECT_GE(field(t1.out, "weld_retention"), 3.0 * field(box.out, "weld_retention")) << t1.out;
  // Distinct original points: every output record is an input record, none twice.
  const std::vector<std::string> inr = cloud_records(scan, false), outr = cloud_records(d + "/thr_t1.ply", true);
  EXPECT_EQ(static_cast<double>(outr.size()), field(t1.out, "points_out"));
  EXPECT_TRUE(std::adjacent_find(outr.begin(), outr.end()) == outr.end()) << "a point kept twice";
  EXPECT_TRUE(std::includes(inr.begin(), inr.end(), outr.begin(), outr.end())) << "a kept point is not an input point";
}

// run --threads 2 on a live or replayed source (issue #38, section 3): the reduction split by
// sensor, the seam stage on the stage thread. The seam's reference is --threads 1 (the same stage
// on the same raw profiles in the same order: bit for bit); the kept points' is the split itself
// under other timing (every thread on one core, random sleeps at the hand-overs), since two lanes
// keep other points than one simplifier does (lib's SplitSimplifier tests hold each lane to a
// Simplifier of its own). The counters add up: every point delivered is in a lane, every kept
// point came out of one.
// The capture: the emulator's default scan over 60 mm (241 travel steps, 482 profiles) recorded over
// loopback; replayed at full speed it fills the lanes' inputs (two profiles), so the stage thread steps too.
TEST(CliRun, ThreadsReplayedSeamAsOneThreadKeptPointsDeterministic) {
  const std::string bin = SEAMSTREAM_CLI, d = tmpdir().string(), cap = d + "/rt.pcap";
  const int port = free_port(83);
  const std::string rec = listen_then(bin + " record --source udp://127.0.0.1:" + std::to_string(port) + " --out " + cap +
                                          " --idle-ms 1500", d + "/rt_rec.err",
                                      bin + " sim --udp 127.0.0.1:" + std::to_string(port) + " --rate 4000 --length-mm 60 2>/dev/null");
  ASSERT_EQ(std::system(rec.c_str()), 0);
  const std::string base = "run --source pcap:" + cap + " --speed 0 --target-keep 0.15 --quiet --stats";
  const auto go = [&](const std::string& tag, const std::string& flags, const std::string& prefix = "") {
    return run(base + " --out " + d + "/rt_" + tag + ".ply --seam-out " + d + "/rt_" + tag + ".csv " + flags, prefix);
  };
  const Result one = go("one", "--threads 1"), two = go("two", "--threads 2");
  const Result core = go("core", "--threads 2", "taskset -c 0 ");
  const Result shaken = go("shaken", "--threads 2", "SEAMSTREAM_TEST_SPLIT_DELAY=11 ");
  for (const Result* r : {&one, &two, &core, &shaken}) {
    ASSERT_EQ(r->code, 0) << r->err;
    EXPECT_EQ(r->err.find("warning"), std::string::npos) << r->err;
  }
  // Without the seam the stage thread outruns the lanes: their inputs fill and the hand-over waits.
  const auto bare = [&](const std::string& tag, const std::string& prefix) {
    return run(base + " --out " + d + "/rt_" + tag + ".ply --threads 2", prefix);
  };
  const Result fast = bare("fast", ""), fast_core = bare("fast_core", "taskset -c 0 ");
  const Result fast_shaken = bare("fast_shaken", "SEAMSTREAM_TEST_SPLIT_DELAY=5 ");
  for (const Result* r : {&fast, &fast_core, &fast_shaken}) {
    ASSERT_EQ(r->code, 0) << r->err;
    EXPECT_EQ(field(r->out, "points_in"), 482 * 800) << "scanlines lost between the threads";
  }
  EXPECT_TRUE(slurp(d + "/rt_fast.ply") == slurp(d + "/rt_fast_core.ply")) << "--threads 2 differs on one core";
  EXPECT_TRUE(slurp(d + "/rt_fast.ply") == slurp(d + "/rt_fast_shaken.ply")) << "--threads 2 differs under random delays";
  const std::string seam = slurp(d + "/rt_one.csv"), kept = slurp(d + "/rt_two.ply");
  EXPECT_TRUE(kept == slurp(d + "/rt_fast.ply")) << "the seam stage changed the kept points";
  EXPECT_GT(std::count(seam.begin(), seam.end(), '\n'), 20) << "the capture's seam has vertices";
  EXPECT_GT(kept.size(), 100000u);
  for (const char* t : {"two", "core", "shaken"}) {
    SCOPED_TRACE(t);
    EXPECT_TRUE(seam == slurp(d + "/rt_" + std::string(t) + ".csv")) << "--threads 2's seam differs from --threads 1's";
    EXPECT_TRUE(kept == slurp(d + "/rt_" + std::string(t) + ".ply")) << "--threads 2's kept points differ with the timing";
  }
  // The counters: 482 profiles of 800 points, all to the core; split over two lanes, one a sensor.
  ASSERT_EQ(field(two.out, "profiles_complete"), 482) << "the recording lost profiles";
  EXPECT_EQ(field(two.out, "points_in"), 482 * 800);
  EXPECT_EQ(field(two.out, "points_in"), field(one.out, "points_in"));
  EXPECT_NE(two.out.find("\"balanced\":true"), std::string::npos) << two.out;
  const std::regex lane("\"kept\":([0-9]+),\"points_in\":([0-9]+)");
  double lane_in = 0, lane_kept = 0;
  int lanes = 0;
  for (std::sregex_iterator it(two.out.begin(), two.out.end(), lane), end; it != end; ++it, ++lanes) {
    lane_kept += std::stod((*it)[1]);
    lane_in += std::stod((*it)[2]);
    EXPECT_EQ(std::stod((*it)[2]), 241 * 800) << "a lane takes one sensor's 241 profiles";
  }
  EXPECT_EQ(lanes, 2) << two.out;
  EXPECT_EQ(lane_in, field(two.out, "points_in"));
  EXPECT_EQ(lane_kept, field(two.out, "points_out"));
  EXPECT_EQ(field(two.out, "lines_refused"), 0);
  EXPECT_NEAR(field(two.out, "points_out") / field(two.out, "points_in"), 0.15, 0.02);
  EXPECT_EQ(field_in(two.out, "seam", "vertices"), field_in(one.out, "seam", "vertices"));
}

// The live path itself: the emulator's stream received over loopback by run --threads 2 --seam
// gives what the same stream recorded (seamstream record) and replayed gives, kept points byte for
// byte and the seam but for its receive times; no profile lost (checked, not assumed).
// The emulator's stream received live (the seam on a thread of its own, the ring's second reader)
// gives the kept points and seam its recording replayed gives (the seam on the stage thread).
void live_udp_same_as_its_recording_replayed(const std::string& threads, int port_salt, bool seam_thread = true) {
  const std::string bin = SEAMSTREAM_CLI, d = tmpdir().string() + "/t" + threads + (seam_thread ? "" : "s");
  std::filesystem::create_directories(d);
  const int port = free_port(port_salt);
  const std::string send = " sim --udp 127.0.0.1:" + std::to_string(port) + " --rate 2000 --length-mm 20 2>/dev/null";
  const std::string rec = listen_then(bin + " record --source udp://127.0.0.1:" + std::to_string(port) + " --out " + d +
                                          "/lu.pcap --idle-ms 1500", d + "/lu_rec.err", bin + send);
  ASSERT_EQ(std::system(rec.c_str()), 0);
  const std::string opts = " --threads " + threads + " --target-keep 0.15 --quiet --stats";
  const std::string live = listen_then(bin + " run --source udp://127.0.0.1:" + std::to_string(port) + " --idle-ms 1500" + opts +
                                           (seam_thread ? " --seam-thread on" : " --seam-thread off") +
                                           " --out " + d + "/lu_live.ply --seam-out " + d + "/lu_live.csv >" + d + "/lu_live.json",
                                       d + "/lu_live.err", bin + send);
  ASSERT_EQ(std::system(live.c_str()), 0);
  ASSERT_EQ(slurp(d + "/lu_live.err.code"), "0\n") << slurp(d + "/lu_live.err");
  const std::string lj = slurp(d + "/lu_live.json");
  ASSERT_EQ(field(lj, "profiles_complete"), 2 * 81) << lj;  // 81 travel steps over 20 mm, two sensors
  ASSERT_EQ(field(lj, "lost") + field(lj, "kernel_drops") + field(lj, "ring_full"), 0) << lj;
  const Result rp = run("run --source pcap:" + d + "/lu.pcap --speed 0" + opts + " --out " + d + "/lu_rp.ply --seam-out " + d + "/lu_rp.csv");
  ASSERT_EQ(rp.code, 0) << rp.err;
  EXPECT_EQ(field(rp.out, "points_in"), field(lj, "points_in"));
  EXPECT_TRUE(slurp(d + "/lu_live.ply") == slurp(d + "/lu_rp.ply")) << "live and replayed kept points differ";
  // The seam rows but for timestamp_ns (third column): the receive times differ between the sends.
  const auto no_time = [](const std::string& csv) {
    std::string o;
    std::istringstream in(csv);
    for (std::string line; std::getline(in, line);) {
      const auto b = line.find(',', line.find(',') + 1), c = line.find(',', b + 1);
      o += line.substr(0, b) + line.substr(c) + "\n";
    }
    return o;
  };
  const std::string ls = no_time(slurp(d + "/lu_live.csv"));
  EXPECT_GT(std::count(ls.begin(), ls.end(), '\n'), 20);
  EXPECT_TRUE(ls == no_time(slurp(d + "/lu_rp.csv"))) << "live and replayed seams differ";
  EXPECT_EQ(field(lj, "profiles"), 2 * 81) << lj;  // the seam's: every profile the ring carried
  EXPECT_NE(lj.find(seam_thread ? "\"seam_thread\":true" : "\"seam_thread\":false"), std::string::npos) << lj;
}

TEST(CliRun, ThreadsLiveUdpSameAsItsRecordingReplayed) { live_udp_same_as_its_recording_replayed("2", 71); }
TEST(CliRun, LiveUdpSeamThreadSameAsItsRecordingReplayed) { live_udp_same_as_its_recording_replayed("1", 73); }
TEST(CliRun, LiveUdpSeamThreadOffSameAsItsRecordingReplayed) { live_udp_same_as_its_recording_replayed("1", 75, false); }

// The nap of a ring's reader that caught up: it grows while the reader wakes to few profiles (to
// 500 us while they come, 2 ms after 64 empty naps), drops back to 500 us as soon as one comes, and
// halves to 50 us while it wakes to a backlog.
TEST(Cli, RingReaderNapGrowsWhileIdleAndShrinksUnderABacklog) {
  cli::IdleNap n;
  EXPECT_EQ(n.us(), 50u);
  n.woke(1);
  EXPECT_EQ(n.us(), 100u);
  n.woke(10);  // between few and many: unchanged
  EXPECT_EQ(n.us(), 100u);
  for (int i = 0; i < 10; ++i) n.woke(2);
  EXPECT_EQ(n.us(), 500u);  // the cap while profiles come
  for (int i = 0; i < 63; ++i) n.woke(0);
  EXPECT_EQ(n.us(), 500u);  // 63 empty naps: not idle yet
  n.woke(0);
  EXPECT_EQ(n.us(), 1000u);
  for (int i = 0; i < 10; ++i) n.woke(0);
  EXPECT_EQ(n.us(), 2000u);  // idle: at most 2 ms
  n.woke(10);
  EXPECT_EQ(n.us(), 500u);  // profiles came: back to the busy cap at once
  n.woke(40);
  EXPECT_EQ(n.us(), 250u);
  for (int i = 0; i < 5; ++i) n.woke(100);
  EXPECT_EQ(n.us(), 50u);  // a backlog: down to the shortest
  n.woke(0);
  EXPECT_EQ(n.us(), 100u);  // one empty nap is not idleness: the busy cap holds
  for (int i = 0; i < 5; ++i) n.woke(0);
  EXPECT_EQ(n.us(), 500u);
}

// The busy clock under `--stats seconds`: the union of the threads' intervals, whatever order they are
// added in (a short step inside a long preempted one comes in first), each stretch counted once.
TEST(Cli, BusyClockIsTheUnionOfIntervals) {
  using C = cli::BusyClock::Clock;
  const auto at = [](int ms) { return C::time_point{} + std::chrono::milliseconds(ms); };
  cli::BusyClock b;
  b.add(at(2), at(3));
  b.add(at(0), at(10));  // contains the first
  EXPECT_NEAR(b.seconds(), 0.010, 1e-9);
  b.add(at(20), at(25));
  b.add(at(22), at(30));  // overlaps the last
  b.add(at(5), at(21));   // bridges the two
  EXPECT_NEAR(b.seconds(), 0.030, 1e-9);
  b.add(at(40), at(40));  // empty
  b.add(at(50), at(45));  // reversed
  EXPECT_NEAR(b.seconds(), 0.030, 1e-9);
  // More pieces than it keeps: the oldest are counted and dropped; an interval over them adds nothing twice.
  for (int k = 0; k < 5000; ++k) b.add(at(100 + 2 * k), at(101 + 2 * k));
  EXPECT_NEAR(b.seconds(), 0.030 + 5.000, 1e-9);
  b.add(at(0), at(30));
  b.add(at(100), at(101));
  EXPECT_NEAR(b.seconds(), 5.030, 1e-9);
  b.add(at(10099), at(10102));  // the last piece [10098, 10099] grows to 10102
  EXPECT_NEAR(b.seconds(), 5.033, 1e-9);
}

// --stats `seconds` with --threads 2 is the pipeline's wall clock (file I/O excluded): with every thread
// on one core the lanes take turns, so it cannot be less than the CPU time the lanes spent in their
// steps (it was the busiest thread's time alone, about half of it, and claimed twice the throughput
// of one thread on one core); and no more than the command's wall clock.
TEST(Cli, SimplifyThreadsSecondsAreWallClockOnOneCore) {
  const std::string d = tmpdir().string(), scan = d + "/thr1c_scan.ply";
  ASSERT_EQ(run("sim " + scan + " --length-mm 120 --quiet").code, 0);
  for (const char* threads : {"1", "2"}) {
    const Result r = run("simplify " + scan + " " + d + "/thr1c_out.ply --target-keep 0.15 --quiet --stats --threads " + threads,
                         "taskset -c 0 ");
    ASSERT_EQ(r.code, 0) << r.err;
    const double secs = field(r.out, "seconds"), wall = field(r.out, "wall_seconds");
    EXPECT_GT(secs, 0.0) << r.out;
    EXPECT_LE(secs, wall) << "the stage's seconds exceed the command's wall clock: " << r.out;
    if (std::string(threads) == "1") continue;
    double cpu = 0;
    int lanes = 0;
    const std::regex re("\"cpu_seconds\":([0-9.eE+-]+)");
    for (auto it = std::sregex_iterator(r.out.begin(), r.out.end(), re); it != std::sregex_iterator(); ++it, ++lanes)
      cpu += std::stod((*it)[1]);
    ASSERT_EQ(lanes, 2) << r.out;
    EXPECT_GT(cpu, 0.0) << r.out;
    EXPECT_GE(secs, 0.9 * cpu) << "on one core the two lanes' " << cpu << " s of CPU took at least as long: " << r.out;
  }
}
