// Binary PGM frames (drivers/pgm_io): the bytes of the format as netpbm's pgm(5) gives them, written
// and read; bad files named.
#include "seamstream/drivers/pgm_io.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <iterator>

namespace dr = seamstream::drivers;
namespace fs = std::filesystem;

namespace {
std::string file(const std::string& name) { return (fs::temp_directory_path() / ("seamstream_pgm_" + name)).string(); }
std::string bytes(const std::string& p) {
  std::ifstream i(p, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(i), {});
}
}  // namespace

TEST(Pgm, WritesTheFormatsBytesAndReadsThemBack) {
  // pgm(5): "P5", whitespace, width, height, maxval, one whitespace, then rows of samples, 16-bit
  // ones most significant byte first.
  const std::uint8_t p8[6] = {0, 1, 2, 250, 254, 255};
  std::string err;
  ASSERT_TRUE(dr::write_pgm(file("a.pgm"), 3, 2, 255, p8, &err)) << err;
  EXPECT_EQ(bytes(file("a.pgm")), std::string("P5\n3 2\n255\n") + std::string(reinterpret_cast<const char*>(p8), 6));
  const std::uint8_t p16[4] = {0x34, 0x12, 0xFF, 0x0F};  // 0x1234 and 4095, little endian in memory
  ASSERT_TRUE(dr::write_pgm(file("b.pgm"), 2, 1, 4095, p16, &err)) << err;
  EXPECT_EQ(bytes(file("b.pgm")), std::string("P5\n2 1\n4095\n\x12\x34\x0F\xFF", 16));
  dr::Pgm g;
  ASSERT_TRUE(dr::read_pgm(file("b.pgm"), &g, &err)) << err;
  EXPECT_EQ(g.width, 2u);
  EXPECT_EQ(g.maxval, 4095u);
  EXPECT_EQ(g.data, std::vector<std::uint8_t>(p16, p16 + 4));
  // A header with comments, as GIMP writes it.
  std::ofstream(file("c.pgm"), std::ios::binary) << "P5\n# made by hand\n3 # width\n2\n255\n" << std::string(reinterpret_cast<const char*>(p8), 6);
  ASSERT_TRUE(dr::read_pgm(file("c.pgm"), &g, &err)) << err;
  EXPECT_EQ(g.data, std::vector<std::uint8_t>(p8, p8 + 6));
}

TEST(Pgm, ABadFileIsNamedWithWhatIsWrong) {
  dr::Pgm g;
  std::string err;
  std::ofstream(file("t.pgm"), std::ios::binary) << "P5\n4 4\n255\n" << std::string(10, 'x');
  EXPECT_FALSE(dr::read_pgm(file("t.pgm"), &g, &err));
  EXPECT_NE(err.find("truncated: 16 bytes of pixels expected"), std::string::npos) << err;
  std::ofstream(file("p2.pgm"), std::ios::binary) << "P2\n1 1\n255\n7\n";
  EXPECT_FALSE(dr::read_pgm(file("p2.pgm"), &g, &err));
  EXPECT_NE(err.find("not a binary PGM (P5)"), std::string::npos) << err;
  std::ofstream(file("h.pgm"), std::ios::binary) << "P5\n-3 2\n255\n";
  EXPECT_FALSE(dr::read_pgm(file("h.pgm"), &g, &err));
  EXPECT_NE(err.find("no valid width, height or maxval"), std::string::npos) << err;
  EXPECT_FALSE(dr::read_pgm(file("none.pgm"), &g, &err));
  EXPECT_NE(err.find("cannot open"), std::string::npos) << err;
  const std::uint8_t px[1] = {1};
  EXPECT_FALSE(dr::write_pgm("/nonexistent/dir/x.pgm", 1, 1, 255, px, &err));
  EXPECT_NE(err.find("/nonexistent/dir/x.pgm"), std::string::npos) << err;
}
