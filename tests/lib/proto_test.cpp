#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <vector>

#include "seamstream/core/bytes.hpp"
#include "seamstream/core/crc32c.hpp"
#include "seamstream/proto/in/ingest.hpp"
#include "seamstream/proto/in/profile.hpp"
#include "seamstream/proto/in/reassembler.hpp"

namespace pr = seamstream::proto;
using seamstream::Point;
using seamstream::Scanline;

TEST(Crc32c, KnownVectors) {
  EXPECT_EQ(seamstream::crc32c("123456789", 9), 0xE3069283u);
  EXPECT_EQ(seamstream::crc32c("", 0), 0u);
  std::vector<std::uint8_t> zeros(32, 0);
  EXPECT_EQ(seamstream::crc32c(zeros.data(), zeros.size()), 0x8A9136AAu);  // RFC 3720 B.4
  // Incremental equals one-shot.
  const char* s = "The quick brown fox jumps over the lazy dog";
  const std::size_t n = std::strlen(s);
  EXPECT_EQ(seamstream::crc32c(s + 10, n - 10, seamstream::crc32c(s, 10)), seamstream::crc32c(s, n));
}

// The CPU's path (SSE4.2's CRC32 on x86-64 where present) against the tables and a bit-at-a-time
// reference written from the polynomial: every length 0-300 at every start 0-7 (the 8-byte steps'
// tails and misalignment), continued CRCs, and a datagram-sized buffer.
TEST(Crc32c, TheCpusPathGivesTheTablesAndTheBitwiseCrc) {
  const auto bitwise = [](const std::uint8_t* p, std::size_t n, std::uint32_t c) {
    c = ~c;
    for (std::size_t i = 0; i < n; ++i) {
      c ^= p[i];
      for (int k = 0; k < 8; ++k) c = (c >> 1) ^ (0x82F63B78u & (0u - (c & 1u)));
    }
    return ~c;
  };
  std::vector<std::uint8_t> b(16000);
  std::uint32_t x = 12345;
  for (auto& v : b) v = static_cast<std::uint8_t>((x = x * 1103515245u + 12345u) >> 23);
  for (std::size_t start = 0; start < 8; ++start)
    for (std::size_t n = 0; n <= 300; ++n) {
      const std::uint32_t seed = n % 3 == 0 ? 0u : 0x9E3779B9u * static_cast<std::uint32_t>(n);
      const std::uint32_t want = bitwise(b.data() + start, n, seed);
      ASSERT_EQ(seamstream::crc32c(b.data() + start, n, seed), want) << "start " << start << ", length " << n;
      ASSERT_EQ(seamstream::crc32c_tables(b.data() + start, n, seed), want) << "start " << start << ", length " << n;
    }
  EXPECT_EQ(seamstream::crc32c(b.data() + 3, b.size() - 3), bitwise(b.data() + 3, b.size() - 3, 0));
}

namespace {

std::vector<Point> profile(std::size_t n, float y0 = -40.0f) {
  std::vector<Point> v(n);
  for (std::size_t i = 0; i < n; ++i)
    v[i] = {0.0f, y0 + 0.1f * static_cast<float>(i), 5.0f + 0.01f * static_cast<float>(i % 7), static_cast<float>(i % 1000), 0};
  return v;
}

// All datagrams of one profile.
std::vector<std::vector<std::uint8_t>> encode_profile(pr::ProfileHeader h, const std::vector<Point>& pts, std::size_t per) {
  std::vector<std::vector<std::uint8_t>> out;
  h.point_count = static_cast<std::uint32_t>(pts.size());
  h.frag_count = static_cast<std::uint16_t>((pts.size() + per - 1) / per);
  for (std::uint16_t f = 0; f < h.frag_count; ++f) {
    h.frag_index = f;
    h.first_point = static_cast<std::uint32_t>(f * per);
    h.frag_points = static_cast<std::uint16_t>(std::min(per, pts.size() - f * per));
    std::vector<std::uint8_t> d(pr::kMaxDatagram + 64);
    d.resize(pr::encode_packet(h, pts.data() + h.first_point, d.data(), d.size()));
    EXPECT_FALSE(d.empty());
    out.push_back(d);
  }
  return out;
}

pr::ProfileHeader int16_header() {
  pr::ProfileHeader h;
  h.encoding = pr::Encoding::kProfileInt16;
  h.scale_nm = 10000;
  h.flags = pr::kFlagIntensity;
  h.travel_um = 123456;
  return h;
}

}  // namespace

TEST(ProfileProtocol, RoundTripBothEncodings) {
  for (pr::Encoding e : {pr::Encoding::kProfileInt16, pr::Encoding::kXyzMicrometre}) {
    pr::ProfileHeader h = int16_header();
    h.encoding = e;
    auto pts = profile(300);
    pts[5].y_mm = std::nanf("");  // no data
    if (e == pr::Encoding::kXyzMicrometre)
      for (auto& p : pts) p.x_mm = 123.456f;
    const std::size_t per = pr::points_per_datagram(e, h.flags);
    const auto dgs = encode_profile(h, pts, per);
    std::size_t at = 0;
    for (const auto& d : dgs) {
      EXPECT_LE(d.size(), pr::kMaxDatagram);
      pr::PacketView v;
      ASSERT_EQ(pr::parse_packet(d.data(), d.size(), &v), pr::ParseResult::kOk);
      std::vector<Point> got(v.h.frag_points);
      pr::decode_points(v, got.data());
      for (std::size_t i = 0; i < got.size(); ++i, ++at) {
        if (at == 5) {
          EXPECT_TRUE(std::isnan(got[i].y_mm));
          continue;
        }
        const float q = e == pr::Encoding::kXyzMicrometre ? 0.0005f : 0.005f;  // half a quantum
        EXPECT_NEAR(got[i].x_mm, 123.456f, 0.0006f);
        EXPECT_NEAR(got[i].y_mm, pts[at].y_mm, q + 1e-5f);
        EXPECT_NEAR(got[i].z_mm, pts[at].z_mm, q + 1e-5f);
        EXPECT_EQ(got[i].intensity, pts[at].intensity);
      }
    }
    EXPECT_EQ(at, pts.size());
  }
}

TEST(ProfileProtocol, EveryBadDatagramHasItsReason) {
  pr::ProfileHeader h = int16_header();
  auto d = encode_profile(h, profile(100), 200)[0];
  pr::PacketView v;
  auto fix = [](std::vector<std::uint8_t>& b) { seamstream::le::put32(b.data() + b.size() - 4, seamstream::crc32c(b.data(), b.size() - 4)); };
  EXPECT_EQ(pr::parse_packet(d.data(), 10, &v), pr::ParseResult::kTooShort);
  EXPECT_EQ(pr::parse_packet(nullptr, 100, &v), pr::ParseResult::kTooShort);
  auto b = d;
  b[0] = 'X';
  EXPECT_EQ(pr::parse_packet(b.data(), b.size(), &v), pr::ParseResult::kBadMagic);
  b = d;
  b[pr::off::kVersion] = 9;
  fix(b);
  EXPECT_EQ(pr::parse_packet(b.data(), b.size(), &v), pr::ParseResult::kBadVersion);
  b = d;
  b[60] ^= 1;
  EXPECT_EQ(pr::parse_packet(b.data(), b.size(), &v), pr::ParseResult::kBadCrc);
  b = d;
  b[pr::off::kEncoding] = 7;
  fix(b);
  EXPECT_EQ(pr::parse_packet(b.data(), b.size(), &v), pr::ParseResult::kBadEncoding);
  b = d;
  seamstream::le::put32(b.data() + pr::off::kScale, 0);
  fix(b);
  EXPECT_EQ(pr::parse_packet(b.data(), b.size(), &v), pr::ParseResult::kBadEncoding);
  b = d;
  seamstream::le::put16(b.data() + pr::off::kFragIndex, 3);  // index >= count
  fix(b);
  EXPECT_EQ(pr::parse_packet(b.data(), b.size(), &v), pr::ParseResult::kBadCount);
  b = d;
  seamstream::le::put32(b.data() + pr::off::kPointCount, 50);  // fragment larger than the profile
  fix(b);
  EXPECT_EQ(pr::parse_packet(b.data(), b.size(), &v), pr::ParseResult::kBadCount);
  b = d;
  seamstream::le::put32(b.data() + pr::off::kPointCount, 1u << 20);  // over the protocol's limit
  fix(b);
  EXPECT_EQ(pr::parse_packet(b.data(), b.size(), &v), pr::ParseResult::kBadCount);
  b = d;
  b.insert(b.end() - 4, 2, 0);  // payload no longer matches the count
  fix(b);
  EXPECT_EQ(pr::parse_packet(b.data(), b.size(), &v), pr::ParseResult::kBadLength);
  EXPECT_EQ(pr::parse_packet(d.data(), d.size(), &v), pr::ParseResult::kOk);
}

TEST(ProfileProtocol, FieldsAtTheirDocumentedOffsets) {
  pr::ProfileHeader h = int16_header();
  h.sensor_id = 0x0102;
  h.sequence = 0x03040506;
  h.timestamp_ns = 0x0708090A0B0C0D0Eull;
  auto d = encode_profile(h, profile(10), 100)[0];
  EXPECT_EQ(std::memcmp(d.data(), "SSPF", 4), 0);
  EXPECT_EQ(d[4], 1);
  EXPECT_EQ(d[5], 2);
  EXPECT_EQ(d[6], 0x02);  // little endian
  EXPECT_EQ(d[7], 0x01);
  EXPECT_EQ(d[8], 0x06);
  EXPECT_EQ(d[12], 0x0E);
  EXPECT_EQ(seamstream::le::u32(d.data() + 28), 10u);
  EXPECT_EQ(d.size(), 48u + 10u * 6u + 4u);
}

namespace {

struct Collect {
  std::vector<Scanline> lines;
  std::vector<std::vector<Point>> pts;
  static void fn(void* c, const Scanline& l) {
    auto* x = static_cast<Collect*>(c);
    x->pts.emplace_back(l.points, l.points + l.count);
    x->lines.push_back(l);
  }
};

struct Rig {
  pr::ReassemblyConfig cfg;
  std::vector<unsigned char> mem;
  pr::Reassembler* r = nullptr;
  Collect out;
  explicit Rig(pr::ReassemblyConfig c = {}) : cfg(c) {
    mem.resize(pr::Reassembler::required_bytes(cfg) + 16);
    r = pr::Reassembler::create(cfg, reinterpret_cast<void*>((reinterpret_cast<std::uintptr_t>(mem.data()) + 15) / 16 * 16),
                                mem.size() - 16, &Collect::fn, &out);
  }
  void feed(const std::vector<std::uint8_t>& d, std::uint64_t t = 0) {
    pr::PacketView v;
    ASSERT_EQ(pr::parse_packet(d.data(), d.size(), &v), pr::ParseResult::kOk);
    r->feed(v, t);
  }
};

std::vector<std::vector<std::uint8_t>> seq_profile(std::uint32_t seq, std::uint16_t sensor = 0) {
  pr::ProfileHeader h = int16_header();
  h.sequence = seq;
  h.sensor_id = sensor;
  return encode_profile(h, profile(1000), 236);
}

}  // namespace

TEST(Reassembler, InOrderOutOfOrderFragments) {
  Rig g;
  ASSERT_NE(g.r, nullptr);
  auto a = seq_profile(1);
  ASSERT_EQ(a.size(), 5u);
  for (int i : {3, 0, 4, 1, 2}) g.feed(a[static_cast<std::size_t>(i)]);  // fragment order does not matter
  ASSERT_EQ(g.out.lines.size(), 1u);
  EXPECT_EQ(g.out.lines[0].count, 1000u);
  EXPECT_EQ(g.out.lines[0].header.sequence, 1u);
  EXPECT_NEAR(g.out.pts[0][999].y_mm, -40.0f + 99.9f, 0.006f);
  EXPECT_EQ(g.r->stats().profiles_complete, 1u);
}

TEST(Reassembler, LostDuplicatedReorderedLate) {
  Rig g;
  for (std::uint32_t s : {10u, 11u, 13u, 12u}) for (auto& d : seq_profile(s)) g.feed(d);
  for (auto& d : seq_profile(11)) g.feed(d);             // whole profile again: duplicate fragments
  for (std::uint32_t s = 16; s < 100; ++s) for (auto& d : seq_profile(s)) g.feed(d);  // 14, 15 lost
  for (auto& d : seq_profile(20)) g.feed(d);             // far behind (80 back): late, dropped
  g.r->flush();
  const auto& st = g.r->stats();
  EXPECT_EQ(st.profiles_complete, 4u + 84u);
  EXPECT_EQ(st.profiles_reordered, 1u);
  EXPECT_EQ(st.fragments_duplicate, 5u);
  EXPECT_EQ(st.profiles_lost, 2u);
  EXPECT_EQ(st.fragments_late, 5u);  // all five fragments of the late profile
}

TEST(Reassembler, JumpsAndTheWindowsEdgeAreCountedByHand) {
  // Sequences 0-9, then 200: 10..199 never came, 190 lost, though the jump is wider than the
  // 64-profile window. Then the window's edge: 200 - 63 = 137 is still inside (a late arrival of a
  // lost one: reordered, and no longer lost), 200 - 64 = 136 is out (late, its 5 fragments dropped).
  Rig g;
  for (std::uint32_t s = 0; s < 10; ++s) for (auto& d : seq_profile(s)) g.feed(d);
  for (auto& d : seq_profile(200)) g.feed(d);
  for (auto& d : seq_profile(137)) g.feed(d);
  for (auto& d : seq_profile(136)) g.feed(d);
  g.r->flush();
  const auto& st = g.r->stats();
  EXPECT_EQ(st.profiles_complete, 12u);  // 0-9, 200, 137
  EXPECT_EQ(st.profiles_reordered, 1u);   // 137
  EXPECT_EQ(st.fragments_late, 5u);       // 136
  // 10..199 is 190 sequence numbers; 137 came after all: 189 lost.
  EXPECT_EQ(st.profiles_lost, 189u);
}

TEST(Reassembler, SequenceWrapAround) {
  Rig g;
  for (std::uint32_t k = 0; k < 20; ++k)
    if (k != 7) for (auto& d : seq_profile(0xFFFFFFF8u + k)) g.feed(d);
  g.r->flush();
  EXPECT_EQ(g.r->stats().profiles_complete, 19u);
  EXPECT_EQ(g.r->stats().profiles_lost, 1u);
  EXPECT_EQ(g.r->stats().fragments_late, 0u);
}

TEST(Reassembler, IncompleteDroppedOrDeliveredFlagged) {
  for (bool deliver : {false, true}) {
    pr::ReassemblyConfig c;
    c.deliver_incomplete = deliver;
    c.timeout_ns = 1000;
    Rig g(c);
    auto a = seq_profile(5);
    g.feed(a[0], 0);
    g.feed(a[2], 10);
    g.r->expire(500);
    EXPECT_EQ(g.out.lines.size(), 0u);
    g.r->expire(2000);
    if (deliver) {
      ASSERT_EQ(g.out.lines.size(), 1u);
      EXPECT_TRUE(g.out.lines[0].header.flags & pr::kScanlineIncomplete);
      EXPECT_EQ(g.out.lines[0].count, 2u * 236u);
      EXPECT_EQ(g.r->stats().profiles_incomplete_delivered, 1u);
    } else {
      EXPECT_EQ(g.out.lines.size(), 0u);
      EXPECT_EQ(g.r->stats().profiles_incomplete_dropped, 1u);
    }
    EXPECT_EQ(g.r->stats().points_missing, 1000u - 2u * 236u);
    // A straggler after the give-up is a duplicate, not a new profile.
    g.feed(a[1], 3000);
    EXPECT_EQ(g.r->stats().fragments_duplicate, 1u);
  }
}

TEST(Reassembler, FullTableEvictsTheOldest) {
  pr::ReassemblyConfig c;
  c.slots = 2;
  Rig g(c);
  for (std::uint32_t s = 1; s <= 3; ++s) g.feed(seq_profile(s)[0], s);  // three profiles, two slots
  EXPECT_EQ(g.r->stats().profiles_evicted, 1u);
  EXPECT_EQ(g.r->stats().profiles_incomplete_dropped, 1u);
}

TEST(Reassembler, SensorsAreTrackedApartAndCheckedForRange) {
  Rig g;
  for (std::uint32_t s = 0; s < 5; ++s) {
    for (auto& d : seq_profile(s, 0)) g.feed(d);
    for (auto& d : seq_profile(s, 1)) g.feed(d);
  }
  for (auto& d : seq_profile(0, 9)) g.feed(d);  // sensor 9: outside the 4 tracked
  g.r->flush();
  EXPECT_EQ(g.r->stats().profiles_complete, 10u);
  EXPECT_EQ(g.r->stats().profiles_lost, 0u);
  EXPECT_EQ(g.r->stats().fragments_bad_sensor, 5u);
}

TEST(Reassembler, InconsistentFragmentsAreRefused) {
  Rig g;
  auto a = seq_profile(3);
  g.feed(a[0]);
  pr::ProfileHeader h = int16_header();
  h.sequence = 3;
  auto other = encode_profile(h, profile(500), 236);  // same sequence, another profile size
  g.feed(other[1]);
  EXPECT_EQ(g.r->stats().fragments_inconsistent, 1u);
}

TEST(Reassembler, OversizeAndBadConfig) {
  pr::ReassemblyConfig c;
  c.max_points = 600;
  Rig g(c);
  g.feed(seq_profile(1)[0]);
  EXPECT_EQ(g.r->stats().fragments_oversize, 1u);
  pr::ReassemblyConfig bad;
  bad.slots = 0;
  EXPECT_EQ(pr::Reassembler::required_bytes(bad), 0u);
  std::vector<unsigned char> m(64);
  EXPECT_EQ(pr::Reassembler::create(c, m.data(), m.size(), nullptr, nullptr), nullptr);
}

TEST(Ingest, CountsEveryDatagram) {
  Rig g;
  pr::Ingest in(g.r, pr::Endpoint{0x7F000001, 9000});
  auto a = seq_profile(1);
  for (auto& d : a) in.datagram(0x7F000001, 9000, d.data(), d.size(), 0);
  in.datagram(0x0A000001, 9000, a[0].data(), a[0].size(), 0);  // stray
  in.datagram(0x7F000001, 9000, a[0].data(), 20, 0);           // too short
  std::vector<std::uint8_t> junk(200, 0xAB);
  in.datagram(0x7F000001, 9000, junk.data(), junk.size(), 0);  // bad magic
  const auto& s = in.stats();
  EXPECT_EQ(s.datagrams, 8u);
  EXPECT_EQ(s.accepted, 5u);
  EXPECT_EQ(s.stray, 1u);
  EXPECT_EQ(s.too_short, 1u);
  EXPECT_EQ(s.bad_magic, 1u);
  EXPECT_EQ(s.datagrams, s.accepted + s.stray + s.rejected());
  EXPECT_EQ(in.reassembly().profiles_complete, 1u);
}
