// Clouds from other tools (issue #37, section 2): the unit a cloud file's lengths are in, and how
// organized frames are cut into scanlines, as a user meets them with default options.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <regex>
#include <string>
#include <utility>
#include <vector>

#include "cli_util.hpp"

namespace fs = std::filesystem;

namespace {

using cli_util::field;
using cli_util::Result;
using cli_util::slurp;

fs::path tmpdir() { return cli_util::test_dir("seamstream_units"); }

Result run(const std::string& args) { return cli_util::run_cli(tmpdir(), args); }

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


// A 640 x 480 frame as PCL's OpenNI grabber writes one: metres, the camera's frame (x right, y
// down, z forward), a pinhole of focal 525 px, x and y from the pixel and the measured depth, NaN
// where nothing was measured; written as binary PCD without a unit. The scene: a wall 3.2 m away,
// a floor, a table top with a box and a cylinder on it, a shelf close to the camera at the top
// left (depth jumps in the first rows), depth noise growing with the square of the range, and
// scattered invalid pixels. `noise`: the depth noise's sigma over the square of the range (1/m).
void write_camera_frame(const std::string& path, std::uint64_t seed, double noise = 1.5e-3) {
  const int w = 640, h = 480;
  const double f = 525.0, cx = 319.5, cy = 239.5;
  std::uint64_t s = seed;
  auto uni = [&s] {
    s = s * 6364136223846793005ull + 1442695040888963407ull;
    return static_cast<double>(s >> 11) * (1.0 / 9007199254740992.0);
  };
  std::ofstream o(path, std::ios::binary);
  o << "# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\nFIELDS x y z rgba\nSIZE 4 4 4 4\nTYPE F F F U\nCOUNT 1 1 1 1\n"
       "WIDTH 640\nHEIGHT 480\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 307200\nDATA binary\n";
  const float nan = std::numeric_limits<float>::quiet_NaN();
  for (int v = 0; v < h; ++v)
    for (int u = 0; u < w; ++u) {
      const double a = (u - cx) / f, b = (v - cy) / f;  // the ray (a, b, 1)
      double z = 3.2;                                    // the wall
      auto hit = [&z](double t) { if (t > 0.0 && t < z) z = t; };
      if (b > 0.0) hit(0.9 / b);                                     // the floor, 0.9 m below the camera
      if (b > 0.0) { const double t = 0.3 / b; if (t > 0.8 && t < 1.8 && std::fabs(a * t) < 0.6) hit(t); }  // the table top
      { const double t = 1.0; if (a * t > -0.25 && a * t < 0.05 && b * t > 0.05 && b * t < 0.3) hit(t); }  // the box's face
      {  // a cylinder of radius 0.06 m standing at x = 0.25, z = 1.3, from y = 0.15 to 0.3
        const double A = a * a + 1.0, B = -2.0 * (a * 0.25 + 1.3), C = 0.25 * 0.25 + 1.3 * 1.3 - 0.06 * 0.06;
        const double d = B * B - 4.0 * A * C;
        if (d >= 0.0) { const double t = (-B - std::sqrt(d)) / (2.0 * A); if (b * t > 0.15 && b * t < 0.3) hit(t); }
      }
      { const double t = 0.7; if (a * t < -0.25 && b * t < -0.12) hit(t); }  // the shelf, top left
      const double g = (uni() + uni() + uni() + uni() - 2.0) * std::sqrt(3.0);  // about unit variance
      z += g * noise * z * z;
      const bool valid = uni() > 0.05 && z < 4.0;
      const float p[3] = {valid ? static_cast<float>(a * z) : nan, valid ? static_cast<float>(b * z) : nan,
                          valid ? static_cast<float>(z) : nan};
      const std::uint32_t rgba = 0xff808080u;
      o.write(reinterpret_cast<const char*>(p), sizeof p);
      o.write(reinterpret_cast<const char*>(&rgba), sizeof rgba);
    }
}

// The organized form of a simulated scan: one row a profile (the simulator's PLY carries each
// point's profile and sensor; sensor 0's profiles are kept, each exactly `per` points), mm, said
// in the header; with `metres`, in metres and saying nothing (PCL's convention).
std::string organized_scan(const std::string& name, const std::string& sim_args, std::size_t per, bool metres = false) {
  const std::string ply = (tmpdir() / (name + ".ply")).string(), pcd = (tmpdir() / (name + ".pcd")).string();
  if (run("sim " + ply + " --sensors 1 --points-per-profile " + std::to_string(per) + " --quiet " + sim_args).code != 0) return {};
  std::ifstream in(ply, std::ios::binary);
  std::string line;
  std::size_t n = 0, stride = 0, props = 0;
  while (std::getline(in, line) && line != "end_header") {
    if (line.rfind("element vertex ", 0) == 0) n = std::stoul(line.substr(15));
    if (line.rfind("property ", 0) == 0) {
      const std::string t = line.substr(9, line.find(' ', 9) - 9);
      stride += t == "float" || t == "int" || t == "uint" ? 4 : t == "double" ? 8 : t == "ushort" || t == "short" ? 2 : 1;
      ++props;
    }
  }
  std::vector<char> rec(stride);
  std::vector<float> xyz;
  for (std::size_t i = 0; i < n && in.read(rec.data(), static_cast<long>(stride)); ++i) {
    float p[3];
    std::memcpy(p, rec.data(), sizeof p);  // x y z come first
    if (metres)
      for (float& c : p) c *= 1e-3f;
    xyz.insert(xyz.end(), p, p + 3);
  }
  const std::size_t rows = xyz.size() / 3 / per;
  std::ofstream o(pcd, std::ios::binary);
  o << "# .PCD v0.7\n" << (metres ? "" : "# units mm\n") << "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH " << per << "\nHEIGHT " << rows
    << "\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS " << rows * per << "\nDATA binary\n";
  o.write(reinterpret_cast<const char*>(xyz.data()), static_cast<long>(rows * per * 3 * sizeof(float)));
  return props >= 3 ? pcd : std::string();
}

// simplify with default options on one cloud: at most 1% of its finite points lost, its unit and
// how its scanlines were cut said on stderr and in --stats.
void expect_at_most_one_percent_lost(const std::string& in, const std::string& what) {
  const Result r = run("simplify " + in + " " + (tmpdir() / "frame_out.ply").string() + " --stats --quiet");
  ASSERT_EQ(r.code, 0) << what << ": " << r.err;
  const Loss l = loss_of(r.out);
  EXPECT_GT(l.finite, 0) << what;
  EXPECT_LE(l.share(), 0.01) << what << ": " << l.lost << " of " << l.finite << " finite points lost; " << r.err;
  EXPECT_FALSE(text_field(r.out, "units").empty()) << what;
  EXPECT_FALSE(text_field(r.out, "scanlines_from").empty()) << what;
  EXPECT_NE(r.err.find("lengths in "), std::string::npos) << what << ": " << r.err;
  EXPECT_NE(r.err.find("scanlines: "), std::string::npos) << what << ": " << r.err;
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

// A camera frame (organized, a pinhole's rays, metres; write_camera_frame) is no scan: its rows
// fan out from the camera, so no axis has them advance the way a scanner's profiles do, and its
// neighbour along a column is a pixel away, not a travel step. With default options it loses at
// most 1% of its finite points. Before 2026-12-24 its rows were streamed along a "detected" y:
// 0.7% late, 9.0% thinned in cells sized from the rows' centroid steps (9.7% lost).
TEST(OrganizedFrames, CameraFramesLoseAtMostOnePercent) {
  for (std::uint64_t seed : {1u, 7u}) {
    const std::string path = (tmpdir() / ("frame_" + std::to_string(seed) + ".pcd")).string();
    write_camera_frame(path, seed);
    expect_at_most_one_percent_lost(path, path);
    const Result r = run("simplify " + path + " " + (tmpdir() / "frame_out.ply").string() + " --stats --quiet");
    EXPECT_EQ(text_field(r.out, "scanlines_from"), "slices") << r.err;
    EXPECT_EQ(field(r.out, "points_in"), 640 * 480) << "every pixel once";
    EXPECT_NE(r.err.find("a camera frame"), std::string::npos) << r.err;
  }
  expect_at_most_one_percent_lost(data("table_scene_mug_stereo_textured.pcd"), "the mug");
}

// What is a scan stays one: a simulated scan organized one row a profile (flat, tilted and warped,
// its travel step 0.1 to 0.5 mm) still streams row by row along its detected travel axis.
TEST(OrganizedFrames, OrganizedScansStillStreamByRows) {
  const struct {
    const char* args;
  } cases[] = {{"--length-mm 40 --step-mm 0.25"}, {"--length-mm 40 --step-mm 0.1 --tilt-deg 8 --warp-mm 2"},
               {"--length-mm 60 --step-mm 0.5 --noise-mm 0.05"}};
  int k = 0;
  for (const auto& c : cases) {
    const std::string pcd = organized_scan("organized_scan" + std::to_string(k++), c.args, 400);
    ASSERT_FALSE(pcd.empty()) << c.args;
    const Result r = run("simplify " + pcd + " " + (tmpdir() / "scan_out.ply").string() + " --stats --quiet");
    ASSERT_EQ(r.code, 0) << c.args << ": " << r.err;
    EXPECT_EQ(text_field(r.out, "scanlines_from"), "rows") << c.args << ": " << r.err;
    EXPECT_EQ(text_field(r.out, "travel_axis_source"), "detected") << c.args;
    EXPECT_LE(loss_of(r.out).share(), 0.01) << c.args << ": " << r.err;
    EXPECT_NE(r.err.find("scanlines: rows"), std::string::npos) << c.args << ": " << r.err;
  }
}

// PCL's own test scans (test/*.pcd of github.com/PointCloudLibrary/pcl: milk_cartoon_all_small_clorox,
// office1, five_people, the grabber sequences...), kept out of the repository: every .pcd file in
// the folder SEAMSTREAM_PCL_SCANS names, each held to the rule above.
TEST(OrganizedFrames, PclTestScansInAFolderLoseAtMostOnePercent) {
  const char* dir = std::getenv("SEAMSTREAM_PCL_SCANS");
  if (dir == nullptr || !fs::is_directory(dir))
    GTEST_SKIP() << "SEAMSTREAM_PCL_SCANS does not name a folder of PCL's test scans (git show HEAD:test/office1.pcd ...)";
  int n = 0;
  for (const auto& e : fs::directory_iterator(dir)) {
    if (e.path().extension() != ".pcd") continue;
    expect_at_most_one_percent_lost(e.path().string(), e.path().filename().string());
    ++n;
  }
  if (n == 0) GTEST_SKIP() << dir << " holds no .pcd file";
}

// Rows found not to be a scan's (here an organized scan's rows in shuffled order, mm) go into the
// slices once each: the last row read while deciding used to go in a second time (20,100 points in
// from 20,000).
TEST(OrganizedFrames, RowsThatDoNotAdvanceGoInOnce) {
  const std::string path = (tmpdir() / "shuffled_rows.pcd").string();
  {
    std::ofstream f(path);
    f << "# .PCD v0.7\n# units mm\nVERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 100\nHEIGHT 200\n"
         "VIEWPOINT 0 0 0 1 0 0 0\nPOINTS 20000\nDATA ascii\n";
    std::vector<int> order(200);
    for (int i = 0; i < 200; ++i) order[static_cast<std::size_t>(i)] = i;
    std::uint64_t x = 12345;  // a seeded Fisher-Yates shuffle (LCG)
    for (std::size_t i = order.size() - 1; i > 0; --i) {
      x = x * 6364136223846793005ull + 1442695040888963407ull;
      std::swap(order[i], order[static_cast<std::size_t>((x >> 33) % (i + 1))]);
    }
    for (int l : order)
      for (int j = 0; j < 100; ++j) f << 0.5 * l << " " << 0.5 * j << " " << (j >= 45 && j < 55 ? 2.0 : 0.0) << "\n";
  }
  const Result r = run("simplify " + path + " " + (tmpdir() / "once.ply").string() + " --stats --quiet");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(text_field(r.out, "scanlines_from"), "slices") << r.err;
  EXPECT_EQ(field(r.out, "points_in"), 20000);
}

// A camera frame's cell comes from its grid, the spacing measured across the ray: range noise does
// not read as spacing. The same scene with range noise (sigma 1.5e-3 z^2, 8.6 mm by its second
// differences) and without gives spacings within 5% (along the ray they were 9.8 mm and 5.5 mm).
TEST(OrganizedFrames, CameraGridSpacingIsAcrossTheRay) {
  const std::string noisy = (tmpdir() / "frame_noisy.pcd").string(), clean = (tmpdir() / "frame_clean.pcd").string();
  write_camera_frame(noisy, 5);
  write_camera_frame(clean, 5, 0.0);
  const Result a = run("simplify " + noisy + " " + (tmpdir() / "grid_out.ply").string() + " --stats --quiet");
  const Result b = run("simplify " + clean + " " + (tmpdir() / "grid_out.ply").string() + " --stats --quiet");
  ASSERT_EQ(a.code, 0) << a.err;
  ASSERT_EQ(b.code, 0) << b.err;
  const auto grid = [](const std::string& j) { const auto at = j.find("\"grid\":"); return at == std::string::npos ? std::string() : j.substr(at); };
  const double sa = field(grid(a.out), "row_spacing_mm"), sb = field(grid(b.out), "row_spacing_mm");
  EXPECT_GT(field(grid(a.out), "noise_mm"), 10 * field(grid(b.out), "noise_mm"));
  EXPECT_NEAR(sa, sb, 0.05 * sb) << a.err << b.err;
  EXPECT_NEAR(field(grid(a.out), "between_rows_mm"), field(grid(b.out), "between_rows_mm"), 0.05 * sb);
}

// filter, register and inspect write their clouds in the files' unit (--units): the unit their
// header comment says is that one, not mm whatever the data.
TEST(Units, FilterAndRegisterOutputsSayTheFilesUnit) {
  const std::string f = (tmpdir() / "filtered.pcd").string(), a = (tmpdir() / "aligned.ply").string();
  Result r = run("filter " + data("table_scene_mug_stereo_textured.pcd") + " " + f + " --units m --voxel 0.01 --quiet");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(slurp(f).find("\n# units m\n"), std::string::npos);
  r = run("register " + data("bun0.pcd") + " " + data("bun0.pcd") + " --method icp --units m --fine-leaf 0 --aligned " + a + " --quiet");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(slurp(a).find("\ncomment units m\n"), std::string::npos);
  r = run("filter " + data("bun0.pcd") + " " + f + " --units mm --voxel 0.01 --quiet");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(slurp(f).find("\n# units mm\n"), std::string::npos);
}

// --slice-mm on a camera frame: still told a camera frame, its grid spacing across the ray (the
// same figure as without --slice-mm).
TEST(OrganizedFrames, SliceMmKeepsTheCameraFramesGrid) {
  const std::string noisy = (tmpdir() / "frame_slice.pcd").string();
  write_camera_frame(noisy, 9);
  const Result a = run("simplify " + noisy + " " + (tmpdir() / "grid_out.ply").string() + " --stats --quiet");
  const Result b = run("simplify " + noisy + " " + (tmpdir() / "grid_out.ply").string() + " --slice-mm 5 --stats --quiet");
  ASSERT_EQ(a.code, 0) << a.err;
  ASSERT_EQ(b.code, 0) << b.err;
  const auto grid = [](const std::string& j) { const auto at = j.find("\"grid\":"); return at == std::string::npos ? std::string() : j.substr(at); };
  EXPECT_NE(b.out.find("\"camera_frame\":true"), std::string::npos) << b.out;
  EXPECT_NEAR(field(grid(b.out), "row_spacing_mm"), field(grid(a.out), "row_spacing_mm"), 1e-3);
  EXPECT_EQ(field(b.out, "slice_mm"), 5);
}

// seam follows the unit rule simplify does (--units auto, the default): a PCD in metres that says
// nothing is PCL's, read as metres, said on stderr and in --stats, its CSV in metres; the same seam
// as --units m gives, and as the scan in mm gives (before 2026-12-24 seam read every file as mm
// unless told: this scan's 0.2 m plate was a 0.2 mm one, and no joint was found).
TEST(Units, SeamReadsAPclCloudInMetresByTheSameRule) {
  const std::string mm = organized_scan("seam_units_mm", "--length-mm 40", 400);
  const std::string m = organized_scan("seam_units_m", "--length-mm 40", 400, true);
  ASSERT_FALSE(mm.empty());
  ASSERT_FALSE(m.empty());
  const std::string a = (tmpdir() / "seam_auto.csv").string(), b = (tmpdir() / "seam_given.csv").string(),
                    c = (tmpdir() / "seam_mm.csv").string();
  Result r = run("seam " + m + " --out " + a + " --stats --quiet");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(text_field(r.out, "units"), "m");
  EXPECT_EQ(text_field(r.out, "units_from"), "pcd");
  EXPECT_NE(r.err.find("lengths in metres"), std::string::npos) << r.err;
  ASSERT_EQ(run("seam " + m + " --units m --out " + b + " --quiet").code, 0);
  EXPECT_EQ(slurp(a), slurp(b));
  r = run("seam " + mm + " --out " + c + " --stats --quiet");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(text_field(r.out, "units_from"), "header");
  // Row by row the metre CSV's roots are the mm one's over 1000 (to the printed digits; travel_mm is mm in both).
  std::istringstream in_m(slurp(a)), in_mm(slurp(c));
  std::string lm, lmm;
  std::size_t rows = 0;
  std::getline(in_m, lm);
  std::getline(in_mm, lmm);
  while (std::getline(in_m, lm) && std::getline(in_mm, lmm)) {
    std::istringstream fm(lm), fmm(lmm);
    std::string vm, vmm;
    std::size_t col = 0;
    while (std::getline(fm, vm, ',') && std::getline(fmm, vmm, ',')) {
      if (col >= 3 && col <= 5 && !vm.empty() && !vmm.empty())  // the root's x, y, z; printed to 0.1 um and 0.1 mm
        EXPECT_NEAR(std::stod(vm) * 1000.0, std::stod(vmm), 0.06) << "row " << rows << " col " << col;
      ++col;
    }
    ++rows;
  }
  EXPECT_GE(rows, 38u) << "a vertex every mm of 40 mm on the side its one sensor sees";
}
