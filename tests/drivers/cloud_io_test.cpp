#include "seamstream/drivers/cloud_io.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <unistd.h>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

namespace io = seamstream::io;
namespace fs = std::filesystem;
using seamstream::Point;

namespace {

fs::path data(const char* name) { return fs::path(SEAMSTREAM_TEST_DATA) / name; }

fs::path tmp(const std::string& name) {
  fs::path d = fs::temp_directory_path() / ("seamstream_test_" + std::to_string(::getpid()));
  fs::create_directories(d);
  return d / name;
}

void write_file(const fs::path& p, const std::string& s) {
  std::ofstream o(p, std::ios::binary);
  o << s;
}

std::string read_file(const fs::path& p) {
  std::ifstream i(p, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(i), {});
}

struct All {
  std::vector<Point> pts;
  std::vector<unsigned char> ex;
};

All read_all(io::CloudReader& r) {
  All a;
  std::vector<Point> p(1000);
  std::vector<unsigned char> e(1000 * std::max<std::size_t>(r.info().extras_stride, 1));
  std::string err;
  for (;;) {
    const long n = r.read(p.data(), e.data(), p.size(), &err);
    EXPECT_GE(n, 0) << err;
    if (n <= 0) break;
    a.pts.insert(a.pts.end(), p.begin(), p.begin() + n);
    a.ex.insert(a.ex.end(), e.begin(), e.begin() + n * static_cast<long>(r.info().extras_stride));
  }
  return a;
}

std::string open_error(const fs::path& p) {
  std::string err;
  auto r = io::CloudReader::open(p.string(), &err);
  if (!r) return err;
  std::vector<Point> pts(4096);
  std::vector<unsigned char> ex(4096 * 64);
  for (;;) {
    const long n = r->read(pts.data(), ex.data(), pts.size(), &err);
    if (n < 0) return err;
    if (n == 0) return "";
  }
}

}  // namespace

TEST(CloudIo, ReadsTheRealCompressedMugScan) {
  std::string err;
  auto r = io::CloudReader::open(data("table_scene_mug_stereo_textured.pcd").string(), &err);
  ASSERT_TRUE(r) << err;
  EXPECT_EQ(r->info().format, io::Format::kPcdCompressed);
  EXPECT_EQ(r->info().points, 307200u);
  EXPECT_EQ(r->info().width, 640u);
  EXPECT_EQ(r->info().height, 480u);
  EXPECT_TRUE(r->info().organized);
  ASSERT_EQ(r->info().extras.size(), 1u);
  EXPECT_EQ(r->info().extras[0].name, "rgba");
  const All a = read_all(*r);
  ASSERT_EQ(a.pts.size(), 307200u);
  std::size_t nan = 0;
  double zmin = 1e9, zmax = -1e9;
  for (const Point& p : a.pts) {
    if (std::isnan(p.x_mm) || std::isnan(p.y_mm) || std::isnan(p.z_mm)) {
      ++nan;
      continue;
    }
    zmin = std::min(zmin, static_cast<double>(p.z_mm));
    zmax = std::max(zmax, static_cast<double>(p.z_mm));
  }
  // The same file through an independent reader (tests/tools/pcd_nan_count.py: its own header
  // parser and LZF decoder, in Python): the same NaN count and the same finite depth range.
  const std::string cmd = "python3 " + std::string(SEAMSTREAM_SOURCE_DIR) + "/tests/tools/pcd_nan_count.py " +
                          data("table_scene_mug_stereo_textured.pcd").string();
  std::FILE* py = ::popen(cmd.c_str(), "r");
  ASSERT_NE(py, nullptr);
  unsigned long long n_py = 0, nan_py = 0;
  double zmin_py = 0, zmax_py = 0;
  ASSERT_EQ(std::fscanf(py, "%llu %llu %lf %lf", &n_py, &nan_py, &zmin_py, &zmax_py), 4);
  ASSERT_EQ(::pclose(py), 0);
  EXPECT_EQ(n_py, 307200u);
  EXPECT_EQ(nan, nan_py);  // 97,920
  EXPECT_EQ(zmin, static_cast<double>(static_cast<float>(zmin_py)));
  EXPECT_EQ(zmax, static_cast<double>(static_cast<float>(zmax_py)));
}

TEST(CloudIo, ReadsTheAsciiBunny) {
  std::string err;
  auto r = io::CloudReader::open(data("bun0.pcd").string(), &err);
  ASSERT_TRUE(r) << err;
  EXPECT_EQ(r->info().format, io::Format::kPcdAscii);
  const All a = read_all(*r);
  ASSERT_EQ(a.pts.size(), 397u);
  EXPECT_FLOAT_EQ(a.pts[0].x_mm, 0.0054215998f);
  EXPECT_FLOAT_EQ(a.pts[0].y_mm, 0.11349f);
  ASSERT_EQ(r->info().extras.size(), 4u);  // normal_x normal_y normal_z curvature
  EXPECT_NEAR(io::extra_value(a.ex.data(), r->info().extras[3]), 0.0030943851, 1e-9);
}

TEST(CloudIo, PlyBinaryRoundTripCarriesProperties) {
  std::vector<io::Property> props = {{"intensity", {'F', 4}, 0}, {"label", {'U', 1}, 4}, {"profile", {'U', 4}, 5}};
  std::string err;
  const auto path = tmp("round.ply");
  {
    auto w = io::CloudWriter::create(path.string(), props, &err);
    ASSERT_TRUE(w) << err;
    std::vector<Point> pts;
    std::vector<std::uint8_t> cls;
    std::vector<unsigned char> ex;
    for (int i = 0; i < 100; ++i) {
      pts.push_back({static_cast<float>(i), -static_cast<float>(i) * 0.5f, 3.25f, 0, 0});
      cls.push_back(static_cast<std::uint8_t>(i & 1));
      unsigned char e[9];
      const float inten = static_cast<float>(i) * 2.0f;
      const std::uint32_t prof = static_cast<std::uint32_t>(i / 10);
      std::memcpy(e, &inten, 4);
      e[4] = static_cast<unsigned char>(i % 5);
      std::memcpy(e + 5, &prof, 4);
      ex.insert(ex.end(), e, e + 9);
    }
    ASSERT_TRUE(w->write(pts.data(), cls.data(), ex.data(), pts.size(), &err)) << err;
    ASSERT_TRUE(w->close(&err)) << err;
  }
  auto r = io::CloudReader::open(path.string(), &err);
  ASSERT_TRUE(r) << err;
  EXPECT_EQ(r->info().format, io::Format::kPlyBinary);
  EXPECT_EQ(r->info().points, 100u);
  ASSERT_EQ(r->info().extras.size(), 4u);  // class, intensity, label, profile
  EXPECT_EQ(r->info().extras[0].name, "class");
  EXPECT_EQ(r->info().scan_property, 3);
  const All a = read_all(*r);
  ASSERT_EQ(a.pts.size(), 100u);
  for (int i = 0; i < 100; ++i) {
    const unsigned char* e = a.ex.data() + static_cast<std::size_t>(i) * r->info().extras_stride;
    EXPECT_EQ(a.pts[static_cast<std::size_t>(i)].x_mm, static_cast<float>(i));
    EXPECT_EQ(a.pts[static_cast<std::size_t>(i)].intensity, static_cast<float>(i) * 2.0f);
    EXPECT_EQ(io::extra_value(e, r->info().extras[0]), i & 1);
    EXPECT_EQ(io::extra_value(e, r->info().extras[2]), i % 5);
    EXPECT_EQ(io::extra_value(e, r->info().extras[3]), i / 10);
  }
}

TEST(CloudIo, PcdBinaryRoundTrip) {
  std::string err;
  const auto path = tmp("round.pcd");
  std::vector<io::Property> props = {{"rgba", {'U', 4}, 0}};
  {
    auto w = io::CloudWriter::create(path.string(), props, &err);
    ASSERT_TRUE(w) << err;
    std::vector<Point> pts = {{1, 2, 3, 0, 0}, {4, 5, 6, 0, 0}};
    std::uint8_t cls[2] = {0, 1};
    std::uint32_t rgba[2] = {0xFF00FF00u, 0x12345678u};
    ASSERT_TRUE(w->write(pts.data(), cls, reinterpret_cast<unsigned char*>(rgba), 2, &err));
    ASSERT_TRUE(w->close(&err));
  }
  auto r = io::CloudReader::open(path.string(), &err);
  ASSERT_TRUE(r) << err;
  EXPECT_EQ(r->info().format, io::Format::kPcdBinary);
  const All a = read_all(*r);
  ASSERT_EQ(a.pts.size(), 2u);
  EXPECT_EQ(a.pts[1].z_mm, 6.0f);
  EXPECT_EQ(io::extra_value(a.ex.data() + r->info().extras_stride, r->info().extras[1]), 0x12345678u);
}

TEST(CloudIo, PlyAsciiAndXyz) {
  const auto ply = tmp("a.ply");
  write_file(ply, "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
                  "property uchar label\nelement face 0\nproperty list uchar int vertex_indices\nend_header\n"
                  "1 2 3 4\n5 6 7 8\n9 10 11 12\n");
  std::string err;
  auto r = io::CloudReader::open(ply.string(), &err);
  ASSERT_TRUE(r) << err;
  const All a = read_all(*r);
  ASSERT_EQ(a.pts.size(), 3u);
  EXPECT_EQ(a.pts[2].z_mm, 11.0f);
  EXPECT_EQ(io::extra_value(a.ex.data() + 2, r->info().extras[0]), 12);

  const auto xyz = tmp("a.xyz");
  write_file(xyz, "# comment\n1 2 3\n4 5 6\n\n7 8 9\n");
  r = io::CloudReader::open(xyz.string(), &err);
  ASSERT_TRUE(r) << err;
  EXPECT_EQ(read_all(*r).pts.size(), 3u);
}

TEST(CloudIo, MalformedFilesGiveClearErrors) {
  const std::string mug = read_file(data("table_scene_mug_stereo_textured.pcd"));
  // Truncated compressed payload.
  const auto t1 = tmp("trunc.pcd");
  write_file(t1, mug.substr(0, mug.size() / 2));
  EXPECT_NE(open_error(t1).find("truncated"), std::string::npos) << open_error(t1);
  // Header lies about its count.
  const auto t2 = tmp("lie.pcd");
  std::string lie = mug;
  lie.replace(lie.find("POINTS 307200"), 13, "POINTS 307201");
  write_file(t2, lie);
  EXPECT_NE(open_error(t2).find("lies"), std::string::npos) << open_error(t2);
  // Corrupt LZF stream.
  const auto t3 = tmp("corrupt.pcd");
  std::string bad = mug;
  for (std::size_t i = bad.find("DATA binary_compressed") + 40; i < bad.size(); i += 97) bad[i] = static_cast<char>(bad[i] ^ 0x5A);
  write_file(t3, bad);
  EXPECT_FALSE(open_error(t3).empty());
  // Truncated binary PLY.
  const auto t4 = tmp("trunc.ply");
  write_file(t4, "ply\nformat binary_little_endian 1.0\nelement vertex 10\nproperty float x\nproperty float y\n"
                 "property float z\nend_header\n" + std::string(50, '\0'));
  EXPECT_NE(open_error(t4).find("truncated"), std::string::npos) << open_error(t4);
  {  // found at open, from the header and the file size, before a single point is read
    std::string err;
    EXPECT_EQ(io::CloudReader::open(t4.string(), &err), nullptr);
    EXPECT_NE(err.find("the header declares 10 points (120 bytes), the file holds 50 bytes after the header"), std::string::npos)
        << err;
  }
  // No z.
  const auto t5 = tmp("noz.ply");
  write_file(t5, "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nend_header\n1 2\n");
  EXPECT_NE(open_error(t5).find("x, y and z"), std::string::npos) << open_error(t5);
  // Big endian is refused by name.
  const auto t6 = tmp("be.ply");
  write_file(t6, "ply\nformat binary_big_endian 1.0\nelement vertex 1\nproperty float x\nend_header\n");
  EXPECT_NE(open_error(t6).find("binary_big_endian"), std::string::npos);
  // Ascii file shorter than declared.
  const auto t7 = tmp("short.ply");
  write_file(t7, "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nend_header\n1 2 3\n");
  EXPECT_NE(open_error(t7).find("truncated"), std::string::npos) << open_error(t7);
  // Not a number.
  const auto t8 = tmp("nan.xyz");
  write_file(t8, "1 2 3\n4 five 6\n");
  EXPECT_NE(open_error(t8).find("not a number"), std::string::npos) << open_error(t8);
  // Missing file.
  EXPECT_NE(open_error(tmp("missing.ply")).find("cannot open"), std::string::npos);
}

namespace {
std::string pcd_header(const std::string& fields, const std::string& sizes, const std::string& width, const char* data,
                       const std::string& height = "1") {
  std::string types, counts;
  for (std::size_t i = 0, n = static_cast<std::size_t>(std::count(fields.begin(), fields.end(), ' ') + 1); i < n; ++i) {
    types += i ? " F" : "F";
    counts += i ? " 1" : "1";
  }
  return "VERSION 0.7\nFIELDS " + fields + "\nSIZE " + sizes + "\nTYPE " + types + "\nCOUNT " + counts + "\nWIDTH " + width +
         "\nHEIGHT " + height + "\nDATA " + data + "\n";
}
std::string u32(std::uint32_t v) { return std::string(reinterpret_cast<const char*>(&v), 4); }
}  // namespace

// The trust review's files that crashed or exhausted the reader: each now a one-line error that
// names the file, read in bounded memory.
TEST(CloudIo, HostileHeadersCannotCrashOrExhaustTheReader) {
  struct Case {
    const char* name;
    std::string body;
    const char* says;
  };
  const Case cases[] = {
      // A SIZE the type check saw as 4 (260 narrowed to a byte) but the offsets used raw: an over-read.
      {"size260.pcd", pcd_header("x y z", "4 4 260", "10", "binary_compressed") + u32(10) + u32(10) + std::string(10, '\0'),
       "SIZE 260"},
      // points x record size wrapping 64 bits: passed the size check, then a segfault.
      {"wrap.pcd", pcd_header("x y z", "4 4 4", "1152921504606846977", "binary") + std::string(100, '\0'), "WIDTH/HEIGHT"},
      {"wrap.ply", "ply\nformat binary_little_endian 1.0\nelement vertex 1152921504606846977\nproperty float x\nproperty float y\n"
                   "property float z\nend_header\n" + std::string(100, '\0'), "valid count"},
      // WIDTH x HEIGHT as signed overflow.
      {"wh.pcd", pcd_header("x y z", "4 4 4", "1099511627776", "binary", "1099511627776"), "WIDTH/HEIGHT"},
      // 300 bytes that declare 3 GiB of compressed payload.
      {"bomb.pcd", pcd_header("x y z", "4 4 4", "268435456", "binary_compressed") + u32(200) + u32(3221225472u) +
                       std::string(200, '\1'), "at most 88 times"},
      // Found by fuzz_cloud in the test command's 30 s: properties laid out as binary, then a format
      // line saying ascii and a second vertex element; the reader went past its tokens.
      {"twice.ply", "ply\nelement vertex 3\nproperty float x\nproperty float y\nformat ascii 1.0\nelement vertex 3\n"
                    "property float x\nproperty float y\nproperty float z\nend_header\n1 2 3\n", "format line"},
      {"twice2.ply", "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nelement vertex 1\nproperty float y\n"
                     "property float z\nend_header\n1 2 3\n", "two vertex elements"},
      // Millions declared, one point present (ascii streams: no allocation for the declared count).
      {"ascii.pcd", pcd_header("x y z", "4 4 4", "2147483648", "ascii") + "1 2 3\n", "truncated"},
  };
  for (const Case& c : cases) {
    const auto p = tmp(c.name);
    write_file(p, c.body);
    const std::string e = open_error(p);
    EXPECT_NE(e.find(c.says), std::string::npos) << c.name << ": " << e;
    EXPECT_NE(e.find(p.string()), std::string::npos) << c.name << ": " << e;
  }
  // 2,000 fields and a profile field: refused, not a bad_alloc.
  std::string f = "x y z", s = "4 4 4";
  for (int i = 0; i < 2000; ++i) {
    f += " f" + std::to_string(i);
    s += " 4";
  }
  const auto p = tmp("fields.pcd");
  write_file(p, pcd_header(f + " profile", s + " 4", "1", "binary") + std::string(8016, '\0'));
  EXPECT_NE(open_error(p).find("more than 256 fields"), std::string::npos) << open_error(p);
}

// A writer never leaves a damaged file at its path: the points go to PATH.tmp.PID until close().
TEST(CloudIo, AnUnfinishedWriteLeavesNoFileAtThePath) {
  const auto p = tmp("unfinished.ply");
  fs::remove(p);
  write_file(p, "the old file\n");
  std::string err;
  {
    auto w = io::CloudWriter::create(p.string(), {}, &err);
    ASSERT_TRUE(w) << err;
    const Point pt{1, 2, 3, 0, 0};
    ASSERT_TRUE(w->write(&pt, nullptr, nullptr, 1, &err));
    EXPECT_EQ(read_file(p), "the old file\n");  // untouched while writing
  }  // destroyed without close(): an interrupted run
  EXPECT_EQ(read_file(p), "the old file\n");
  std::size_t stray = 0;
  for (const auto& e : fs::directory_iterator(p.parent_path())) stray += e.path().string().find("unfinished.ply.tmp") != std::string::npos;
  EXPECT_EQ(stray, 0u);
  auto w = io::CloudWriter::create(p.string(), {}, &err);
  const Point pt{1, 2, 3, 0, 0};
  ASSERT_TRUE(w->write(&pt, nullptr, nullptr, 1, &err));
  ASSERT_TRUE(w->close(&err)) << err;
  auto r = io::CloudReader::open(p.string(), &err);
  ASSERT_TRUE(r) << err;
  EXPECT_EQ(r->info().points, 1u);
  // /dev/null is written in place (never renamed over).
  auto n = io::CloudWriter::create("/dev/null", {}, &err);
  ASSERT_TRUE(n && n->close(&err)) << err;
  EXPECT_TRUE(fs::is_character_file("/dev/null"));
}

#include "seamstream/drivers/calib_io.hpp"

// The calibration file as OpenCV's cv::FileStorage writes it (a 5-coefficient distortion vector,
// comments, the matrix header lines), with seamstream's three keys beside it.
TEST(Calibration, ReadsOpenCvYamlAndWritesItBack) {
  const auto p = tmp("calib.yml");
  write_file(p, "%YAML:1.0\n---\ncalibration_time: \"Mon 14 Dec 2026\"\nimage_width: 1280\nimage_height: 720\n"
                "camera_matrix: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n"
                "   data: [ 1.4015e+03, 0., 6.4012e+02, 0., 1.3987e+03,\n       3.6034e+02, 0., 0., 1. ]\n"
                "distortion_coefficients: !!opencv-matrix\n   rows: 1\n   cols: 5\n   dt: d\n"
                "   data: [ -1.2e-01, 5.1e-02, 8.0e-04, -5.0e-04, -1.1e-02 ]\n"
                "avg_reprojection_error: 2.1e-01\n"
                "laser_plane: !!opencv-matrix\n   rows: 1\n   cols: 4\n   dt: d\n   data: [ 0., 0., 2., -800. ]\n"
                "camera_to_scanner: !!opencv-matrix\n   rows: 4\n   cols: 4\n   dt: d\n"
                "   data: [ 1., 0., 0., 5., 0., 1., 0., 6., 0., 0., 1., 7., 0., 0., 0., 1. ]\n"
                "travel_mm_per_frame: 0.2\n");
  seamstream::drivers::Calibration c;
  std::string err;
  ASSERT_TRUE(seamstream::drivers::read_calibration(p.string(), &c, &err)) << err;
  EXPECT_DOUBLE_EQ(c.geometry.camera.fx, 1401.5);
  EXPECT_DOUBLE_EQ(c.geometry.camera.cy, 360.34);
  EXPECT_DOUBLE_EQ(c.geometry.camera.k3, -0.011);
  EXPECT_DOUBLE_EQ(c.geometry.plane[2], 1.0);   // normalised
  EXPECT_DOUBLE_EQ(c.geometry.plane[3], -400.0);
  EXPECT_DOUBLE_EQ(c.geometry.t[1], 6.0);
  EXPECT_DOUBLE_EQ(c.travel_mm_per_frame, 0.2);
  EXPECT_EQ(c.image_width, 1280);
  const auto q = tmp("calib2.yml");
  ASSERT_TRUE(seamstream::drivers::write_calibration(q.string(), c, &err)) << err;
  seamstream::drivers::Calibration d;
  ASSERT_TRUE(seamstream::drivers::read_calibration(q.string(), &d, &err)) << err;
  EXPECT_DOUBLE_EQ(d.geometry.camera.k1, c.geometry.camera.k1);
  EXPECT_DOUBLE_EQ(d.geometry.R[4], 1.0);
  write_file(p, "%YAML:1.0\ncamera_matrix: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n   data: [ 1., 2. ]\n");
  EXPECT_FALSE(seamstream::drivers::read_calibration(p.string(), &c, &err));
  std::string text = read_file(q);
  text.replace(text.find("data: [") + 8, 0, "nan, ");  // ten values, the first not finite
  write_file(p, text);
  EXPECT_FALSE(seamstream::drivers::read_calibration(p.string(), &c, &err));
  std::string t2 = read_file(q);
  const auto at = t2.find("data: [") + 8;
  t2.replace(at, t2.find(',', at) - at, ".Inf");  // how OpenCV writes an infinite value
  write_file(p, t2);
  EXPECT_FALSE(seamstream::drivers::read_calibration(p.string(), &c, &err));
  EXPECT_NE(err.find("not finite"), std::string::npos) << err;
}

#include "seamstream/drivers/frame_profiler.hpp"

TEST(Calibration, TheTravelComesOneWayOfThree) {
  const std::string base =
      "%YAML:1.0\ncamera_matrix: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n   data: [ 1000., 0., 640., 0., 1000., 360., 0., 0., 1. ]\n"
      "distortion_coefficients: !!opencv-matrix\n   rows: 1\n   cols: 5\n   dt: d\n   data: [ 0., 0., 0., 0., 0. ]\n"
      "laser_plane: !!opencv-matrix\n   rows: 1\n   cols: 4\n   dt: d\n   data: [ 0., 0., 1., -400. ]\n"
      "camera_to_scanner: !!opencv-matrix\n   rows: 4\n   cols: 4\n   dt: d\n"
      "   data: [ 1., 0., 0., 0., 0., 1., 0., 0., 0., 0., 1., 0., 0., 0., 0., 1. ]\n";
  const auto p = tmp("travel.yml");
  seamstream::drivers::Calibration c;
  std::string err;
  // An encoder of 0.005 mm a count, a frame every 40 counts: 0.2 mm a frame.
  write_file(p, base + "encoder_mm_per_count: 0.005\nencoder_counts_per_frame: 40\n");
  ASSERT_TRUE(seamstream::drivers::read_calibration(p.string(), &c, &err)) << err;
  EXPECT_DOUBLE_EQ(c.travel_mm_per_frame, 0.2);
  const auto q = tmp("travel2.yml");
  ASSERT_TRUE(seamstream::drivers::write_calibration(q.string(), c, &err)) << err;
  seamstream::drivers::Calibration d;
  ASSERT_TRUE(seamstream::drivers::read_calibration(q.string(), &d, &err)) << err;
  EXPECT_DOUBLE_EQ(d.encoder_counts_per_frame, 40.0);
  EXPECT_DOUBLE_EQ(d.travel_mm_per_frame, 0.2);
  write_file(p, base + "travel_speed_mm_s: 150\n");
  ASSERT_TRUE(seamstream::drivers::read_calibration(p.string(), &c, &err)) << err;
  EXPECT_DOUBLE_EQ(c.travel_speed_mm_s, 150.0);
  write_file(p, base + "travel_speed_mm_s: 150\ntravel_mm_per_frame: 0.2\n");
  EXPECT_FALSE(seamstream::drivers::read_calibration(p.string(), &c, &err));
  EXPECT_NE(err.find("give the travel one way"), std::string::npos) << err;
  write_file(p, base + "encoder_mm_per_count: 0.005\n");
  EXPECT_FALSE(seamstream::drivers::read_calibration(p.string(), &c, &err));
  EXPECT_NE(err.find("go together"), std::string::npos) << err;
}

// What a calibration file can get wrong, each refused with the key named: no travel at all (the
// docs say so; it used to put every profile at x = 0), a matrix whose rows x cols disagree with its
// data or its key's shape, a value that is not finite, a pose that is no rotation; image_width x
// image_height checked against the frames; a pose that does not put the laser plane at x = 0 said
// with the figures. Measured before 2026-12-24: the first five accepted or refused without a name.
TEST(Calibration, ABadFileIsRefusedWithItsKeyNamed) {
  const std::string k = "camera_matrix: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n   data: [ 1000., 0., 640., 0., 1000., 360., 0., 0., 1. ]\n";
  const std::string dist = "distortion_coefficients: !!opencv-matrix\n   rows: 1\n   cols: 5\n   dt: d\n   data: [ 0., 0., 0., 0., 0. ]\n";
  // The plane y = 0 in the camera frame; the pose turns camera y into scanner x: the plane is x = 0.
  const std::string plane = "laser_plane: !!opencv-matrix\n   rows: 1\n   cols: 4\n   dt: d\n   data: [ 0., 1., 0., 0. ]\n";
  const std::string pose = "camera_to_scanner: !!opencv-matrix\n   rows: 4\n   cols: 4\n   dt: d\n"
                           "   data: [ 0., 1., 0., 0., 1., 0., 0., 0., 0., 0., -1., 300., 0., 0., 0., 1. ]\n";
  const std::string head = "%YAML:1.0\nimage_width: 640\nimage_height: 480\n";
  const auto p = tmp("bad_calib.yml");
  seamstream::drivers::Calibration c;
  std::string err;
  auto refused = [&](const std::string& text, const std::string& says) {
    write_file(p, text);
    err.clear();
    const bool ok = seamstream::drivers::read_calibration(p.string(), &c, &err);
    EXPECT_FALSE(ok) << says;
    EXPECT_NE(err.find(says), std::string::npos) << "'" << err << "' does not say '" << says << "'";
  };
  write_file(p, head + k + dist + plane + pose + "travel_mm_per_frame: -0.25\n");
  ASSERT_TRUE(seamstream::drivers::read_calibration(p.string(), &c, &err)) << err;
  EXPECT_EQ(c.warning, "");
  EXPECT_DOUBLE_EQ(c.travel_mm_per_frame, -0.25);  // a scan that runs backwards is a scan
  refused(head + k + dist + plane + pose, "no travel");
  write_file(p, head + k + dist + plane + pose + "travel_mm_per_frame: 0\n");  // said: a scanner that does not move
  EXPECT_TRUE(seamstream::drivers::read_calibration(p.string(), &c, &err)) << err;
  refused(head + k + dist + plane + pose + "travel_mm_per_frame: fast\n", "'travel_mm_per_frame'");
  std::string t = plane;
  t.replace(t.find("rows: 1"), 7, "rows: 2");  // 2 x 4 with 4 values
  refused(head + k + dist + t + pose + "travel_mm_per_frame: 1\n", "'laser_plane' says rows 2 x cols 4 but its data has 4 values");
  t = plane;
  t.replace(t.find("0., 1., 0., 0."), 14, "0., 1., 0., 0., 0., 0., 0., 0., 9.");  // 9 values for 1 x 4
  refused(head + k + dist + t + pose + "travel_mm_per_frame: 1\n", "'laser_plane' says rows 1 x cols 4 but its data has 9 values");
  t = "laser_plane: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n   data: [ 0., 1., 0., 0., 0., 0., 0., 0., 0. ]\n";
  refused(head + k + dist + t + pose + "travel_mm_per_frame: 1\n", "'laser_plane' is 3 x 3, not 1 x 4");
  t = dist;
  t.replace(t.find("0., 0., 0., 0., 0."), 19, "0., .Nan, 0., 0., 0.");
  refused(head + k + t + plane + pose + "travel_mm_per_frame: 1\n", "'distortion_coefficients': value 2 of 5 is not finite");
  t = pose;
  t.replace(t.find("0., 0., -1., 300."), 17, "0., 0., -2., 300.");
  refused(head + k + dist + plane + t + "travel_mm_per_frame: 1\n", "'camera_to_scanner' is not a rotation");
  refused("%YAML:1.0\nimage_width: wide\n" + k + dist + plane + pose + "travel_mm_per_frame: 1\n", "'image_width'");
  // The frames against image_width x image_height (a crop at its origin must fit too).
  write_file(p, head + k + dist + plane + pose + "travel_mm_per_frame: 1\n");
  ASSERT_TRUE(seamstream::drivers::read_calibration(p.string(), &c, &err)) << err;
  EXPECT_TRUE(seamstream::drivers::check_frame_size(c, 640, 480, 0, 0, &err));
  EXPECT_TRUE(seamstream::drivers::check_frame_size(c, 320, 200, 320, 280, &err));
  EXPECT_FALSE(seamstream::drivers::check_frame_size(c, 800, 480, 0, 0, &err));
  EXPECT_NE(err.find("640 x 480"), std::string::npos) << err;
  EXPECT_FALSE(seamstream::drivers::check_frame_size(c, 320, 200, 321, 0, &err));
  // A laser plane 2 mm from the camera's y = 0: through the pose, x = 2 mm, said with the figure.
  t = plane;
  t.replace(t.find("0., 1., 0., 0."), 14, "0., 1., 0., -2.");
  write_file(p, head + k + dist + t + pose + "travel_mm_per_frame: 1\n");
  ASSERT_TRUE(seamstream::drivers::read_calibration(p.string(), &c, &err)) << err;
  EXPECT_NE(c.warning.find("at x = 2 mm"), std::string::npos) << c.warning;
}

TEST(Calibration, AFramesTravelFollowsItsSequenceNumberOrItsTimestamp) {
  seamstream::drivers::Calibration c;
  c.travel_mm_per_frame = 0.5;
  seamstream::drivers::FrameTravel t(c);
  EXPECT_DOUBLE_EQ(t.at(100, 0), 0.0);  // the first frame is the origin
  EXPECT_DOUBLE_EQ(t.at(101, 0), 0.5);
  EXPECT_DOUBLE_EQ(t.at(105, 0), 2.5);  // three frames dropped: their gap stays
  seamstream::drivers::FrameTravel w(c);
  EXPECT_DOUBLE_EQ(w.at(0xFFFFFFFEu, 0), 0.0);
  EXPECT_DOUBLE_EQ(w.at(1u, 0), 1.5);  // across the wrap: 0xFFFFFFFF, 0, 1
  seamstream::drivers::Calibration s;
  s.travel_speed_mm_s = 200.0;
  seamstream::drivers::FrameTravel v(s);
  EXPECT_TRUE(v.needs_timestamps());
  EXPECT_DOUBLE_EQ(v.at(7, 5'000'000'000ull), 0.0);
  EXPECT_DOUBLE_EQ(v.at(8, 5'010'000'000ull), 2.0);  // 10 ms at 200 mm/s
}
