// Clouds from other tools (issue #37, section 2): the unit a cloud file's lengths are in, and how
// organized frames are cut into scanlines, as a user meets them with default options.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <regex>
#include <string>
#include <vector>

namespace fs = std::filesystem;

namespace {

struct Result {
  int code;
  std::string out, err;
};

fs::path tmpdir() {
  fs::path d = fs::temp_directory_path() / ("seamstream_units_" + std::to_string(::getpid()));
  fs::create_directories(d);
  return d;
}

std::string slurp(const fs::path& p) {
  std::ifstream i(p, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(i), {});
}

Result run(const std::string& args) {
  const fs::path o = tmpdir() / "stdout", e = tmpdir() / "stderr";
  const std::string cmd = std::string(SEAMSTREAM_CLI) + " " + args + " >" + o.string() + " 2>" + e.string();
  const int st = std::system(cmd.c_str());
  return {WIFEXITED(st) ? WEXITSTATUS(st) : -1, slurp(o), slurp(e)};
}

double field(const std::string& json, const std::string& name) {
  std::smatch m;
  const std::regex re("\"" + name + "\":(-?[0-9.eE+-]+)");
  if (!std::regex_search(json, m, re)) return std::nan("");
  return std::stod(m[1]);
}

std::string text_field(const std::string& json, const std::string& name) {
  std::smatch m;
  const std::regex re("\"" + name + "\":\"([^\"]*)\"");
  return std::regex_search(json, m, re) ? std::string(m[1]) : std::string();
}

std::string data(const char* n) { return (fs::path(SEAMSTREAM_TEST_DATA) / n).string(); }

// Finite points, and those lost: rejected (late, outside, budget) or thinned unseen because their
// cell was full, from simplify's --stats.
struct Loss {
  double finite = 0, lost = 0;
  double share() const { return finite > 0 ? lost / finite : 1.0; }
};
Loss loss_of(const std::string& stats) {
  const auto rej = stats.find("\"rejected\":");
  const std::string r = rej == std::string::npos ? std::string() : stats.substr(rej);
  Loss l;
  l.finite = field(stats, "points_in") - field(r, "nonfinite");
  l.lost = field(r, "late") + field(r, "outside") + field(r, "budget") + field(stats, "cell_overflow_points");
  return l;
}

// A cloud as PCL writes one (ascii PCD, no unit said): a sphere of radius `r` sampled on a
// latitude-longitude grid, `comment` lines after the first.
std::string sphere_pcd(const std::string& name, double r, const std::string& comment = "") {
  const std::string path = (tmpdir() / name).string();
  std::ofstream f(path);
  const int n = 120;
  f << "# .PCD v0.7 - Point Cloud Data file format\n" << comment << "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\n"
    << "COUNT 1 1 1\nWIDTH " << n * n << "\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS " << n * n << "\nDATA ascii\n";
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) {
      const double th = M_PI * (i + 0.5) / n, ph = 2.0 * M_PI * j / n;
      f << r * std::sin(th) * std::cos(ph) << " " << r * std::sin(th) * std::sin(ph) << " " << 1.0 + r * std::cos(th) << "\n";
    }
  return path;
}

}  // namespace

// PCL's mug scan (tests/data, metres, no unit in its header) with default options: read as
// metres, said on stderr and in --stats, and at most 1% of its finite points lost. Read as mm (as
// before 2026-12-24) its derived cells held most of the table and 93.9% of its points were thinned.
TEST(Units, PclsMugIsReadAsMetresAndLosesAtMostOnePercent) {
  const Result r = run("simplify " + data("table_scene_mug_stereo_textured.pcd") + " " + (tmpdir() / "mug.ply").string() +
                       " --stats --quiet");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(text_field(r.out, "units"), "m");
  EXPECT_EQ(text_field(r.out, "units_from"), "pcd");
  EXPECT_NE(r.err.find("lengths in metres"), std::string::npos) << r.err;
  const Loss l = loss_of(r.out);
  EXPECT_EQ(l.finite, 209280);
  EXPECT_LE(l.share(), 0.01) << l.lost << " of " << l.finite << " lost; " << r.err;
}

// The rule, each branch: --units wins; then a unit named in the header (a PCD '#' comment, a PLY
// comment); then the format's convention, PCD metres (PCL's), PLY and XYZ mm (the project's),
// except that a PCD spanning more than 50 units is in mm (no depth camera sees 50 m).
TEST(Units, TheUnitRuleBranchByBranch) {
  const std::string out = (tmpdir() / "units_out.ply").string();
  struct Case {
    std::string in, args, units, from;
  };
  const std::string plain = sphere_pcd("sphere_m.pcd", 0.1);
  const std::string ply = (tmpdir() / "sphere_m.ply").string();
  {
    std::ofstream f(ply);
    f << "ply\nformat ascii 1.0\ncomment units m\nelement vertex 400\nproperty float x\nproperty float y\nproperty float z\nend_header\n";
    for (int i = 0; i < 400; ++i) f << 0.001 * (i % 20) << " " << 0.001 * (i / 20) << " " << 0.0001 * (i % 7) << "\n";
  }
  const std::string big = sphere_pcd("sphere_mm.pcd", 40.0);  // 80 units across: mm
  const Case cases[] = {
      {plain, "", "m", "pcd"},
      {plain, " --units mm", "mm", "given"},
      {sphere_pcd("sphere_comment.pcd", 0.1, "# units mm\n"), "", "mm", "header"},
      {sphere_pcd("sphere_comment2.pcd", 100.0, "# lengths in metres: units m\n"), "", "m", "header"},
      {big, "", "mm", "extent"},
      {big, " --units m", "m", "given"},
      {ply, "", "m", "header"},
      {ply, " --units mm", "mm", "given"},
  };
  for (const Case& c : cases) {
    const Result r = run("simplify " + c.in + " " + out + c.args + " --stats --quiet");
    ASSERT_EQ(r.code, 0) << c.in << c.args << ": " << r.err;
    EXPECT_EQ(text_field(r.out, "units"), c.units) << c.in << c.args;
    EXPECT_EQ(text_field(r.out, "units_from"), c.from) << c.in << c.args;
    EXPECT_NE(r.err.find(c.units == "m" ? "lengths in metres" : "lengths in mm"), std::string::npos) << c.in << c.args << ": " << r.err;
  }
  const Result bad = run("simplify " + plain + " " + out + " --units km");
  EXPECT_EQ(bad.code, 2) << bad.err;
}

// What seamstream writes says its unit, so its own PCD files (mm, or the input's metres written
// back) read back in the unit they were written in, and PCL's reader still takes them.
TEST(Units, WrittenFilesSayTheirUnit) {
  const std::string scan = (tmpdir() / "scan_mm.ply").string(), out = (tmpdir() / "scan_out.pcd").string();
  ASSERT_EQ(run("sim " + scan + " --length-mm 20 --quiet").code, 0);
  Result r = run("simplify " + scan + " " + out + " --stats --quiet");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(text_field(r.out, "units"), "mm");
  EXPECT_EQ(text_field(r.out, "units_from"), "header");  // the simulator's PLY says mm
  EXPECT_NE(slurp(scan).find("\ncomment units mm\n"), std::string::npos);
  EXPECT_NE(slurp(out).find("\n# units mm\n"), std::string::npos);
  r = run("simplify " + out + " " + (tmpdir() / "scan_out2.ply").string() + " --stats --quiet");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(text_field(r.out, "units"), "mm");
  EXPECT_EQ(text_field(r.out, "units_from"), "header");
  const std::string mug_out = (tmpdir() / "mug_out.pcd").string();
  r = run("simplify " + data("table_scene_mug_stereo_textured.pcd") + " " + mug_out + " --quiet");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(slurp(mug_out).find("\n# units m\n"), std::string::npos);
  r = run("simplify " + mug_out + " " + (tmpdir() / "mug_out2.ply").string() + " --stats --quiet");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(text_field(r.out, "units"), "m");
  EXPECT_EQ(text_field(r.out, "units_from"), "header");
}
