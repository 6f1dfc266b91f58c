// The VLP-16 decoder on the real capture in tests/data (bytes nobody on this project produced):
// the geometry a VLP-16 scan must have, and a golden digest of the decoded result.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <vector>

#include "seamstream/drivers/pcap_io.hpp"
#include "seamstream/proto/vlp16.hpp"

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
  // Golden digest of every decoded point at micrometre resolution.
  EXPECT_EQ(dec.digest, 0x1539ad642343fd33ull) << std::hex << dec.digest;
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
