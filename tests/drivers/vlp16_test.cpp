// The VLP-16 decoder on the real capture in tests/data (bytes nobody on this project produced):
// the geometry a VLP-16 scan must have, and a golden digest of the decoded result.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include "seamstream/drivers/pcap_io.hpp"
#include "seamstream/proto/in/vlp16.hpp"

namespace dr = seamstream::drivers;
namespace vlp = seamstream::proto::vlp16;
using seamstream::Point;
using seamstream::Scanline;

namespace {
struct Decoded {
  std::vector<std::vector<Point>> lines;
  std::vector<double> azimuth_deg;
  std::uint64_t digest = 1469598103934665603ull;  // FNV-1a 64
  void mix(std::int64_t v) {
    for (int i = 0; i < 8; ++i) {
      digest ^= static_cast<std::uint8_t>(v >> (8 * i));
      digest *= 1099511628211ull;
    }
  }
};
}  // namespace

TEST(Vlp16, RealCaptureDecodesWithVlp16Geometry) {
  std::string err;
  const std::string path = (std::filesystem::path(SEAMSTREAM_TEST_DATA) / "velodyne_vlp16.pcap").string();
  auto rd = dr::PcapReader::open(path, &err);
  ASSERT_TRUE(rd) << err;
  Decoded dec;
  std::uint32_t seq = 0;
  int data_packets = 0, position_packets = 0;
  std::uint32_t last_ts = 0;
  dr::Datagram d;
  while (rd->next(&d, &err)) {
    if (d.dst_port == vlp::kPositionPort) {
      ++position_packets;
      EXPECT_EQ(d.len, 512u);
      continue;
    }
    ASSERT_EQ(d.dst_port, vlp::kDataPort);
    vlp::PacketInfo info;
    ASSERT_EQ(vlp::decode(d.data, d.len, &seq, &info,
                          [](void* c, const Scanline& l) {
                            auto* x = static_cast<Decoded*>(c);
                            x->lines.emplace_back(l.points, l.points + l.count);
                            x->azimuth_deg.push_back(l.header.travel_mm);
                            for (std::size_t i = 0; i < l.count; ++i) {
                              const Point& p = l.points[i];
                              if (std::isnan(p.x_mm)) {
                                x->mix(-1);
                                continue;
                              }
                              x->mix(std::llround(p.x_mm * 1000.0f));
                              x->mix(std::llround(p.y_mm * 1000.0f));
                              x->mix(std::llround(p.z_mm * 1000.0f));
                              x->mix(static_cast<std::int64_t>(p.intensity));
                            }
                          },
                          &dec),
              vlp::Result::kOk);
    EXPECT_EQ(info.return_mode, 0x37);  // strongest return
    // The factory byte reads 0x21 in this capture (0x22 is the documented VLP-16 id); the timing
    // and the firing pattern below are what identify a 16-laser puck.
    EXPECT_EQ(info.product_id, 0x21);
    if (data_packets > 0) {
      // 12 blocks x 2 firing sequences x 55.296 us = 1327.1 us a packet (an HDL-32E: 553 us).
      const std::uint32_t dt = info.timestamp_us - last_ts;
      EXPECT_TRUE(dt == 1327 || dt == 1328) << dt;
    }
    last_ts = info.timestamp_us;
    ++data_packets;
  }
  EXPECT_EQ(data_packets, 84);
  EXPECT_EQ(position_packets, 16);
  EXPECT_EQ(rd->stats().ip_length_wrong, 16u);  // the position packets' IPv4 length field is wrong
  ASSERT_EQ(dec.lines.size(), 84u * 24u);

  std::size_t returns = 0, pairs = 0, agree = 0;
  auto range = [](const Point& p) { return std::sqrt(double(p.x_mm) * p.x_mm + double(p.y_mm) * p.y_mm + double(p.z_mm) * p.z_mm); };
  for (std::size_t k = 0; k < dec.lines.size(); ++k) {
    const auto& line = dec.lines[k];
    ASSERT_EQ(line.size(), 16u);
    for (std::size_t i = 0; i < 16; ++i) {
      const Point& p = line[i];
      EXPECT_EQ(p.tag, i);
      if (std::isnan(p.x_mm)) continue;
      ++returns;
      const double r = range(p);
      EXPECT_GT(r, 300.0);     // nothing nearer than the housing
      EXPECT_LT(r, 131071.0);  // nor beyond the 2 mm x 65535 the field holds
      // The same laser fires again 55 us later in the block's second sequence: one laser, one
      // surface, nearly the same range (it would not be so for 32 separate channels).
      if (k % 2 == 0 && !std::isnan(dec.lines[k + 1][i].x_mm)) {
        ++pairs;
        agree += std::fabs(range(dec.lines[k + 1][i]) - r) < 0.05 * r;
      }
    }
  }
  EXPECT_GT(returns, 10000u);
  EXPECT_GT(static_cast<double>(agree), 0.95 * static_cast<double>(pairs));
  // Azimuth advances in even steps between firing sequences (wrapping at 360).
  std::vector<double> steps;
  for (std::size_t k = 1; k < dec.azimuth_deg.size(); ++k) {
    double s = dec.azimuth_deg[k] - dec.azimuth_deg[k - 1];
    if (s < -180) s += 360;
    steps.push_back(s);
  }
  std::vector<double> sorted = steps;
  std::nth_element(sorted.begin(), sorted.begin() + sorted.size() / 2, sorted.end());
  const double median = sorted[sorted.size() / 2];
  EXPECT_GT(median, 0.1);   // 300..1200 RPM: 0.1..0.4 degrees a sequence
  EXPECT_LT(median, 0.45);
  std::size_t even = 0;
  for (double s : steps) even += std::fabs(s - median) < 0.05;
  EXPECT_GT(even, steps.size() * 95 / 100);
  // Every return against an independent decoder written from the VLP-16 manual in Python
  // (tests/tools/vlp16_decode.py): the same points to float precision (about 1e-7 of the range),
  // the same reflectivity. The digest only guards against change; this guards correctness.
  const std::string cmd = "python3 " + std::string(SEAMSTREAM_SOURCE_DIR) + "/tests/tools/vlp16_decode.py " + path;
  std::FILE* py = ::popen(cmd.c_str(), "r");
  ASSERT_NE(py, nullptr);
  std::size_t n = 0, differ = 0;
  char xs[32], ys[32], zs[32];
  int refl = 0;
  for (const auto& line : dec.lines)
    for (const Point& p : line) {
      ASSERT_EQ(std::fscanf(py, "%31s %31s %31s %d", xs, ys, zs, &refl), 4) << "the manual's decoder ended at return " << n;
      ++n;
      EXPECT_EQ(static_cast<int>(p.intensity), refl);
      if (std::string(xs) == "nan") {
        differ += !std::isnan(p.x_mm);
        continue;
      }
      const double x = std::atof(xs), y = std::atof(ys), z = std::atof(zs);
      const double tol = 1e-4 + 2e-7 * std::sqrt(x * x + y * y + z * z);  // the printed 0.1 um and float32 rounding
      differ += std::fabs(p.x_mm - x) > tol || std::fabs(p.y_mm - y) > tol || std::fabs(p.z_mm - z) > tol;
    }
  EXPECT_EQ(std::fscanf(py, "%31s", xs), EOF);
  ::pclose(py);
  EXPECT_EQ(n, 84u * 24u * 16u);
  EXPECT_EQ(differ, 0u);
  // Golden digest of every decoded point at micrometre resolution.
  EXPECT_EQ(dec.digest, 0x1539ad642343fd33ull) << std::hex << dec.digest;
}

namespace {
void put_block(std::vector<std::uint8_t>& p, int b, std::uint16_t az) {
  p[100 * b] = 0xFF;
  p[100 * b + 1] = 0xEE;
  p[100 * b + 2] = static_cast<std::uint8_t>(az);
  p[100 * b + 3] = static_cast<std::uint8_t>(az >> 8);
}
void put_return(std::vector<std::uint8_t>& p, int b, int k, std::uint16_t dist, std::uint8_t refl) {
  std::uint8_t* r = p.data() + 100 * b + 4 + 3 * k;
  r[0] = static_cast<std::uint8_t>(dist);
  r[1] = static_cast<std::uint8_t>(dist >> 8);
  r[2] = refl;
}
}  // namespace

// Dual-return packets (mode 0x39; ignored before, up to 0.49 m off): blocks in pairs of the same
// firings. A packet built by hand from the manual's layout, its points worked out by hand.
TEST(Vlp16, DualReturnPacketsPairTheirBlocks) {
  std::vector<std::uint8_t> p(vlp::kPacketBytes, 0);
  for (int b = 0; b < 12; ++b) put_block(p, b, static_cast<std::uint16_t>(9000 + 40 * (b / 2)));  // 90.00, 90.40, ... degrees
  // Laser 0 (-15 degrees), first sequence of pair 0: last return 10 m (block 0), strongest 8 m (block 1).
  put_return(p, 0, 0, 5000, 20);
  put_return(p, 1, 0, 4000, 200);
  // Laser 1 (+1 degree), same firing in both blocks: one return only.
  put_return(p, 0, 1, 2500, 50);
  put_return(p, 1, 1, 2500, 50);
  // Laser 15 of the second sequence of pair 0: 4 m, fired 55.296 + 15 x 2.304 = 89.856 us in.
  put_return(p, 0, 31, 2000, 9);
  put_return(p, 1, 31, 2000, 9);
  p[1204] = vlp::kReturnDual;
  p[1205] = 0x22;
  struct Got {
    std::vector<std::vector<Point>> lines;
  } got;
  std::uint32_t seq = 0;
  ASSERT_EQ(vlp::decode(p.data(), p.size(), &seq, nullptr,
                        [](void* c, const Scanline& l) { static_cast<Got*>(c)->lines.emplace_back(l.points, l.points + l.count); },
                        &got),
            vlp::Result::kOk);
  ASSERT_EQ(got.lines.size(), 12u);  // 6 pairs x 2 sequences
  EXPECT_EQ(seq, 12u);
  const auto& l0 = got.lines[0];
  ASSERT_EQ(l0.size(), 17u);  // 16 last returns and one distinct strongest (laser 0)
  auto near = [](double a, double b) { return std::fabs(a - b) < 0.01; };
  // Laser 0 at t = 0: azimuth 90 degrees exactly. 10 m: x = 10000 cos 15 = 9659.258, y = 0, z = -2588.190.
  EXPECT_TRUE(near(l0[0].x_mm, 9659.258) && near(l0[0].y_mm, 0.0) && near(l0[0].z_mm, -2588.190))
      << l0[0].x_mm << " " << l0[0].y_mm << " " << l0[0].z_mm;
  EXPECT_EQ(l0[0].tag, 0u);
  EXPECT_EQ(l0[0].intensity, 20.0f);
  // The strongest return of the same firing: 8 m, tag 16.
  EXPECT_TRUE(near(l0[1].x_mm, 7727.407) && near(l0[1].z_mm, -2070.552)) << l0[1].x_mm << " " << l0[1].z_mm;
  EXPECT_EQ(l0[1].tag, 16u);
  EXPECT_EQ(l0[1].intensity, 200.0f);
  // Laser 1 (one return): 5 m at azimuth 90 + 0.40 x 2.304 / 110.592 = 90.00833 degrees:
  // x = 5000 cos 1 sin 90.00833 = 4999.238, y = 5000 cos 1 cos 90.00833 = -0.727, z = 5000 sin 1 = 87.262.
  EXPECT_TRUE(near(l0[2].x_mm, 4999.238) && near(l0[2].y_mm, -0.727) && near(l0[2].z_mm, 87.262))
      << l0[2].x_mm << " " << l0[2].y_mm << " " << l0[2].z_mm;
  EXPECT_EQ(l0[2].tag, 1u);
  // Sequence 2 (the pair's second), laser 15 (+15 degrees) at 90 + 0.40 x 89.856 / 110.592 = 90.325 degrees:
  // x = 4000 cos 15 sin 90.325 = 3863.641, y = 4000 cos 15 cos 90.325 = -21.916, z = 4000 sin 15 = 1035.276.
  const auto& l1 = got.lines[1];
  ASSERT_EQ(l1.size(), 16u);
  EXPECT_TRUE(near(l1[15].x_mm, 3863.641) && near(l1[15].y_mm, -21.916) && near(l1[15].z_mm, 1035.276))
      << l1[15].x_mm << " " << l1[15].y_mm << " " << l1[15].z_mm;
  // Paired blocks that disagree on the azimuth are refused.
  put_block(p, 3, 9999);
  EXPECT_EQ(vlp::decode(p.data(), p.size(), &seq, nullptr, nullptr, nullptr), vlp::Result::kBadDualPair);
}

TEST(Vlp16, AzimuthsInterpolatedPastNorthWrapToZero) {
  // Strongest-return packet, block 0 at 359.95 degrees, block 1 at 0.15 (0.20 a block, across
  // north). Block 0's second firing sequence starts 55.296 us in: 359.95 + 0.20 x 55.296 / 110.592
  // = 360.05, which is 0.05 degrees; every scanline's azimuth (its travel) lies in [0, 360).
  std::vector<std::uint8_t> p(vlp::kPacketBytes, 0);
  for (int b = 0; b < 12; ++b) put_block(p, b, static_cast<std::uint16_t>((35995 + 20 * b) % 36000));
  put_return(p, 0, 16, 5000, 10);  // laser 0 of the second sequence: 10 m
  p[1204] = 0x37;                  // strongest return
  p[1205] = 0x22;                  // VLP-16
  struct Got {
    std::vector<double> az;
    std::vector<Point> first;
  } got;
  std::uint32_t seq = 0;
  ASSERT_EQ(vlp::decode(p.data(), p.size(), &seq, nullptr,
                        [](void* c, const Scanline& l) {
                          auto* g = static_cast<Got*>(c);
                          g->az.push_back(l.header.travel_mm);
                          g->first.push_back(l.points[0]);
                        },
                        &got),
            vlp::Result::kOk);
  ASSERT_EQ(got.az.size(), 24u);
  EXPECT_NEAR(got.az[0], 359.95, 1e-9);
  EXPECT_NEAR(got.az[1], 0.05, 1e-9);
  for (double a : got.az) EXPECT_TRUE(a >= 0.0 && a < 360.0) << a;
  // The point itself, at 0.05 degrees, laser 0 (-15 degrees): x = 10000 cos 15 sin 0.05 = 8.429,
  // y = 10000 cos 15 cos 0.05 = 9659.254, z = -10000 sin 15 = -2588.190.
  EXPECT_NEAR(got.first[1].x_mm, 8.429, 0.01);
  EXPECT_NEAR(got.first[1].y_mm, 9659.254, 0.01);
  EXPECT_NEAR(got.first[1].z_mm, -2588.190, 0.01);
}

TEST(Vlp16, BadPacketsAreRefused) {
  std::vector<std::uint8_t> p(vlp::kPacketBytes, 0);
  std::uint32_t seq = 0;
  EXPECT_EQ(vlp::decode(p.data(), p.size() - 1, &seq, nullptr, nullptr, nullptr), vlp::Result::kBadLength);
  EXPECT_EQ(vlp::decode(p.data(), p.size(), &seq, nullptr, nullptr, nullptr), vlp::Result::kBadFlag);
  for (int b = 0; b < 12; ++b) {
    p[100 * b] = 0xFF;
    p[100 * b + 1] = 0xEE;
  }
  p[2] = 0xFF;  // azimuth 0xFFxx / 100 > 360
  p[3] = 0xFF;
  EXPECT_EQ(vlp::decode(p.data(), p.size(), &seq, nullptr, nullptr, nullptr), vlp::Result::kBadAzimuth);
  p[2] = p[3] = 0;
  EXPECT_EQ(vlp::decode(p.data(), p.size(), &seq, nullptr, nullptr, nullptr), vlp::Result::kOk);
  EXPECT_EQ(seq, 24u);
}
