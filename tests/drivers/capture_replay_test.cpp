// Replays of the captures in tests/data: the clean ones the emulator recorded over loopback
// (`seamstream record` + `seamstream sim --udp`), and the damaged ones made from it by
// tests/tools/make_damaged_captures.cpp. Each states the counters it must give.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <string>
#include <vector>

#include "seamstream/drivers/pcap_io.hpp"
#include "seamstream/proto/in/ingest.hpp"
#include "seamstream/host/sim.hpp"
#include "seamstream/simplifier.hpp"

namespace dr = seamstream::drivers;
namespace pr = seamstream::proto;
namespace ss = seamstream;

namespace {

struct Replay {
  pr::IngestStats in;
  pr::ReassemblyStats re;
  dr::PcapReadStats pcap;
  std::vector<std::vector<ss::Point>> profiles;
  std::vector<ss::ScanlineHeader> headers;
};

Replay replay(const char* name, pr::Endpoint scanner = {}, bool deliver_incomplete = false) {
  Replay r;
  std::string err;
  auto rd = dr::PcapReader::open((std::filesystem::path(SEAMSTREAM_TEST_DATA) / name).string(), &err);
  EXPECT_TRUE(rd) << err;
  if (!rd) return r;
  pr::ReassemblyConfig c;
  c.deliver_incomplete = deliver_incomplete;
  std::vector<unsigned char> mem(pr::Reassembler::required_bytes(c) + 16);
  auto* re = pr::Reassembler::create(
      c, reinterpret_cast<void*>((reinterpret_cast<std::uintptr_t>(mem.data()) + 15) / 16 * 16), mem.size() - 16,
      [](void* ctx, const ss::Scanline& l) {
        auto* x = static_cast<Replay*>(ctx);
        x->profiles.emplace_back(l.points, l.points + l.count);
        x->headers.push_back(l.header);
      },
      &r);
  pr::Ingest ingest(re, scanner);
  dr::Datagram d;
  while (rd->next(&d, &err)) {
    ingest.datagram(d.src_ip, d.src_port, d.data, d.len, d.ts_ns);
    ingest.tick(d.ts_ns);
  }
  EXPECT_TRUE(err.empty()) << err;
  ingest.flush();
  r.in = ingest.stats();
  r.re = ingest.reassembly();
  r.pcap = rd->stats();
  return r;
}

void expect_clean_reassembly(const Replay& r, std::uint64_t complete) {
  EXPECT_EQ(r.re.profiles_complete, complete);
  EXPECT_EQ(r.profiles.size(), complete);
  EXPECT_EQ(r.in.datagrams, r.in.accepted + r.in.stray + r.in.rejected());
}

}  // namespace

TEST(CaptureReplay, CleanCaptureMatchesTheSimulatorAtTheQuantum) {
  const Replay r = replay("sspf_clean.pcap");
  EXPECT_EQ(r.pcap.frames, 328u);
  EXPECT_EQ(r.in.datagrams, 328u);
  EXPECT_EQ(r.in.accepted, 328u);
  expect_clean_reassembly(r, 82);
  EXPECT_EQ(r.re.profiles_lost + r.re.fragments_duplicate + r.re.profiles_reordered, 0u);
  // The emulator sent the simulator's default scan, 10 mm long: decode equals the simulation at
  // the int16 encoding's 10 um quantum (plus float rounding), NaN where the simulation had no data
  // or the value was outside the encoding's range.
  ss::SimConfig sc;
  sc.length_mm = 10.0f;
  ss::ProfileSim sim(sc);
  std::vector<ss::Point> buf(sim.max_points());
  ss::Scanline l;
  std::size_t k = 0, checked = 0;
  while (sim.next(buf.data(), &l)) {
    ASSERT_LT(k, r.profiles.size());
    const auto& got = r.profiles[k];
    EXPECT_EQ(r.headers[k].sensor_id, l.header.sensor_id);
    EXPECT_EQ(r.headers[k].sequence, k / 2);
    ASSERT_EQ(got.size(), l.count);
    for (std::size_t i = 0; i < l.count; ++i) {
      if (std::isnan(buf[i].y_mm) || std::fabs(buf[i].y_mm) > 327.0f || std::fabs(buf[i].z_mm) > 327.0f) {
        EXPECT_TRUE(std::isnan(got[i].y_mm));
        continue;
      }
      EXPECT_NEAR(got[i].x_mm, buf[i].x_mm, 0.0006f);
      EXPECT_NEAR(got[i].y_mm, buf[i].y_mm, 0.0051f);
      EXPECT_NEAR(got[i].z_mm, buf[i].z_mm, 0.0051f);
      EXPECT_EQ(got[i].intensity, buf[i].intensity);
      ++checked;
    }
    ++k;
  }
  EXPECT_EQ(k, 82u);
  EXPECT_GT(checked, 60000u);
}

TEST(CaptureReplay, CleanXyzCapture) {
  const Replay r = replay("sspf_clean_xyz.pcap");
  EXPECT_EQ(r.in.accepted, 91u);
  expect_clean_reassembly(r, 13);
}

TEST(CaptureReplay, Truncated) {
  const Replay r = replay("sspf_truncated.pcap");
  EXPECT_EQ(r.in.too_short, 1u);
  EXPECT_EQ(r.in.bad_crc, 1u);
  EXPECT_EQ(r.re.profiles_incomplete_dropped, 2u);
  EXPECT_EQ(r.re.points_missing, 2u * 236u);
  expect_clean_reassembly(r, 80);
}

TEST(CaptureReplay, BadCrc) {
  const Replay r = replay("sspf_bad_crc.pcap");
  EXPECT_EQ(r.in.bad_crc, 1u);
  EXPECT_EQ(r.re.profiles_incomplete_dropped, 1u);
  expect_clean_reassembly(r, 81);
}

TEST(CaptureReplay, WrongVersion) {
  const Replay r = replay("sspf_bad_version.pcap");
  EXPECT_EQ(r.in.bad_version, 1u);
  EXPECT_EQ(r.in.bad_crc, 0u);
  expect_clean_reassembly(r, 81);
}

TEST(CaptureReplay, ImpossibleCounts) {
  const Replay r = replay("sspf_bad_count.pcap");
  EXPECT_EQ(r.in.bad_count, 2u);
  EXPECT_EQ(r.re.profiles_incomplete_dropped, 1u);
  expect_clean_reassembly(r, 81);
}

TEST(CaptureReplay, IncompleteDeliveredWithGapsFlagged) {
  const Replay r = replay("sspf_bad_count.pcap", {}, true);
  EXPECT_EQ(r.re.profiles_incomplete_delivered, 1u);
  EXPECT_EQ(r.re.profiles_complete, 81u);
  std::size_t flagged = 0;
  for (std::size_t i = 0; i < r.headers.size(); ++i)
    if (r.headers[i].flags & pr::kScanlineIncomplete) {
      ++flagged;
      EXPECT_EQ(r.profiles[i].size(), 800u - 2u * 236u);
    }
  EXPECT_EQ(flagged, 1u);
}

TEST(CaptureReplay, Reordered) {
  const Replay r = replay("sspf_reordered.pcap");
  EXPECT_EQ(r.re.profiles_reordered, 1u);
  EXPECT_EQ(r.re.profiles_lost, 0u);
  expect_clean_reassembly(r, 82);
}

TEST(CaptureReplay, Duplicated) {
  const Replay r = replay("sspf_duplicated.pcap");
  EXPECT_EQ(r.in.datagrams, 333u);
  EXPECT_EQ(r.re.fragments_duplicate, 5u);
  expect_clean_reassembly(r, 82);
}

TEST(CaptureReplay, Lost) {
  const Replay r = replay("sspf_lost.pcap");
  EXPECT_EQ(r.re.profiles_lost, 2u);
  EXPECT_EQ(r.re.profiles_incomplete_dropped, 1u);
  expect_clean_reassembly(r, 79);
}

TEST(CaptureReplay, StrayDatagramsFromAnotherSource) {
  const Replay r = replay("sspf_stray.pcap", pr::Endpoint{0x7F000001, 0});
  EXPECT_EQ(r.in.stray, 6u);
  expect_clean_reassembly(r, 82);
  // Without the source filter the copies are duplicates instead, and still nothing breaks.
  const Replay open = replay("sspf_stray.pcap");
  EXPECT_EQ(open.in.stray, 0u);
  EXPECT_EQ(open.re.fragments_duplicate, 6u);
}

TEST(CaptureReplay, SequenceWrap) {
  const Replay r = replay("sspf_wrap.pcap");
  EXPECT_EQ(r.re.profiles_lost + r.re.fragments_late + r.re.profiles_reordered, 0u);
  expect_clean_reassembly(r, 82);
  EXPECT_EQ(r.headers.back().sequence, 40u - 16u);  // 0xFFFFFFF0 + 40 wraps to 24
}

TEST(CaptureReplay, IpFragmentsReassembled) {
  const Replay r = replay("sspf_ip_fragments.pcap");
  EXPECT_EQ(r.pcap.ip_reassembled, 328u);
  EXPECT_GT(r.pcap.ip_fragments, 328u);
  EXPECT_EQ(r.pcap.ip_fragments_dropped + r.pcap.ip_fragments_bad, 0u);
  EXPECT_EQ(r.pcap.ip_fragments_used, r.pcap.ip_fragments);  // every fragment went into a datagram
  expect_clean_reassembly(r, 82);
}

TEST(CaptureReplay, PcapWriterRoundTripAndTruncatedFrames) {
  const auto path = std::filesystem::temp_directory_path() / "seamstream_roundtrip.pcap";
  std::string err;
  {
    auto w = dr::PcapWriter::create(path.string(), &err);
    ASSERT_TRUE(w) << err;
    std::vector<std::uint8_t> payload(3000);
    for (std::size_t i = 0; i < payload.size(); ++i) payload[i] = static_cast<std::uint8_t>(i * 7);
    dr::Datagram d;
    d.ts_ns = 1700000000123456000ull;
    d.src_ip = 0xC0A80001;
    d.dst_ip = 0xC0A80002;
    d.src_port = 1234;
    d.dst_port = 5678;
    d.data = payload.data();
    d.len = payload.size();
    ASSERT_TRUE(w->write(d, 1500));  // 3 fragments
    d.len = 100;
    ASSERT_TRUE(w->write(d));
    w->close();
  }
  auto rd = dr::PcapReader::open(path.string(), &err);
  ASSERT_TRUE(rd) << err;
  dr::Datagram g;
  ASSERT_TRUE(rd->next(&g, &err));
  EXPECT_EQ(g.len, 3000u);
  EXPECT_EQ(g.src_port, 1234);
  EXPECT_EQ(g.dst_ip, 0xC0A80002u);
  EXPECT_EQ(g.ts_ns / 1000, 1700000000123456ull);
  for (std::size_t i = 0; i < g.len; ++i) ASSERT_EQ(g.data[i], static_cast<std::uint8_t>(i * 7));
  ASSERT_TRUE(rd->next(&g, &err));
  EXPECT_EQ(g.len, 100u);
  EXPECT_FALSE(rd->next(&g, &err));
  EXPECT_EQ(rd->stats().ip_fragments, 3u);
  EXPECT_EQ(rd->stats().ip_reassembled, 1u);
  EXPECT_EQ(dr::PcapReader::open("/nonexistent.pcap", &err), nullptr);
  EXPECT_FALSE(err.empty());
}

TEST(CaptureReplay, ThroughThePipeline) {
  // The clean capture through reassembly and the simplifier: every point accounted for.
  const Replay r = replay("sspf_clean.pcap");
  ss::Config cfg;
  ss::Budget bud;
  std::vector<unsigned char> mem(ss::Simplifier::required_bytes(cfg, bud) + 16);
  std::uint64_t kept = 0;
  ss::Status st;
  auto* s = ss::Simplifier::create(cfg, bud, reinterpret_cast<void*>((reinterpret_cast<std::uintptr_t>(mem.data()) + 15) / 16 * 16),
                                   mem.size() - 16,
                                   [](void* c, const ss::Point*, std::size_t n, const ss::CellInfo&) { *static_cast<std::uint64_t*>(c) += n; },
                                   &kept, &st);
  ASSERT_NE(s, nullptr);
  for (std::size_t i = 0; i < r.profiles.size(); ++i) {
    ss::Scanline l{r.headers[i], r.profiles[i].data(), r.profiles[i].size()};
    ASSERT_EQ(s->push(l), ss::Status::kOk);
  }
  ASSERT_EQ(s->flush(), ss::Status::kOk);
  EXPECT_EQ(s->stats().points_in, 82u * 800u);
  EXPECT_TRUE(s->stats().balanced());
  EXPECT_EQ(s->stats().kept(), kept);
  EXPECT_GT(kept, 0u);
}
