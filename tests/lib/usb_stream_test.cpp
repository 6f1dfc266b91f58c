// The USB byte stream (proto/usb_stream): records laid out as docs/usb_protocol.md's table says,
// checked byte by byte with a CRC-32C computed here bit by bit from its polynomial; deframed in any
// slicing; a broken stream resynchronised with every byte accounted for.
#include "seamstream/proto/in/usb_stream.hpp"

#include <gtest/gtest.h>

#include <cstring>
#include <vector>

#include "seamstream/core/rng.hpp"

namespace usb = seamstream::proto::usb;

namespace {

// CRC-32C the slow way: reflected, polynomial 0x82F63B78, init and final xor 0xFFFFFFFF.
std::uint32_t crc_ref(const std::uint8_t* d, std::size_t n) {
  std::uint32_t c = 0xFFFFFFFFu;
  for (std::size_t i = 0; i < n; ++i) {
    c ^= d[i];
    for (int b = 0; b < 8; ++b) c = (c >> 1) ^ (0x82F63B78u & (0u - (c & 1u)));
  }
  return ~c;
}

struct Got {
  std::vector<usb::RecordHeader> heads;
  std::vector<std::vector<std::uint8_t>> payloads;
  static void on(void* c, const usb::RecordHeader& h, const std::uint8_t* p, std::size_t n) {
    auto* g = static_cast<Got*>(c);
    g->heads.push_back(h);
    g->payloads.emplace_back(p, p + n);
  }
};

// Records 0..count-1, payload k of (k * 37) % 300 bytes of a pattern.
std::vector<std::uint8_t> stream(int count, std::vector<std::size_t>* starts = nullptr) {
  std::vector<std::uint8_t> s, rec(usb::kMaxRecord);
  for (int k = 0; k < count; ++k) {
    std::vector<std::uint8_t> p(static_cast<std::size_t>((k * 37) % 300));
    for (std::size_t i = 0; i < p.size(); ++i) p[i] = static_cast<std::uint8_t>(i * 7 + static_cast<std::size_t>(k));
    usb::RecordHeader h;
    h.sequence = static_cast<std::uint32_t>(k);
    h.trigger = static_cast<std::uint32_t>(1000 + k);
    h.encoder = -5 * k;
    const std::size_t n = usb::encode_record(h, p.data(), p.size(), rec.data(), rec.size());
    if (starts) starts->push_back(s.size());
    s.insert(s.end(), rec.begin(), rec.begin() + static_cast<std::ptrdiff_t>(n));
  }
  return s;
}

void expect_accounted(const usb::Deframer& d, const Got& g) {
  std::uint64_t good = 0;
  for (const auto& p : g.payloads) good += usb::kHeader + p.size() + usb::kTrailer;
  EXPECT_EQ(d.stats().bytes, good + d.stats().bytes_skipped);  // pushed whole: nothing held at the end
}

}  // namespace

TEST(UsbStream, ARecordIsTheTablesBytes) {
  const std::uint8_t nine[] = {'1', '2', '3', '4', '5', '6', '7', '8', '9'};
  ASSERT_EQ(crc_ref(nine, 9), 0xE3069283u);  // the reference's own check value (RFC 3720)
  const std::uint8_t payload[3] = {0xAA, 0xBB, 0xCC};
  usb::RecordHeader h;
  h.sequence = 0x01020304u;
  h.trigger = 0x0A0B0C0Du;
  h.encoder = -2;
  std::uint8_t out[64];
  ASSERT_EQ(usb::encode_record(h, payload, 3, out, sizeof out), 27u);
  const std::uint8_t want[23] = {0x53, 0x53, 0x55, 0x42, 3, 0, 1, 0, 4, 3, 2, 1, 0x0D, 0x0C, 0x0B, 0x0A, 0xFE, 0xFF, 0xFF, 0xFF,
                                 0xAA, 0xBB, 0xCC};
  EXPECT_EQ(std::memcmp(out, want, 23), 0);
  const std::uint32_t crc = crc_ref(want, 23);
  EXPECT_EQ(out[23] | out[24] << 8 | out[25] << 16 | static_cast<std::uint32_t>(out[26]) << 24, crc);
  EXPECT_EQ(usb::encode_record(h, payload, usb::kMaxPayload + 1, out, sizeof out), 0u);
  EXPECT_EQ(usb::encode_record(h, payload, 3, out, 26), 0u);  // one byte short
}

TEST(UsbStream, AnySlicingGivesEveryRecord) {
  const auto s = stream(60);
  seamstream::Rng rng(3);
  for (int mode = 0; mode < 3; ++mode) {
    Got g;
    usb::Deframer d(&Got::on, &g);
    for (std::size_t at = 0; at < s.size();) {
      const std::size_t n = mode == 0 ? 1 : (mode == 1 ? 1 + rng.below(700) : s.size());
      const std::size_t take = std::min(n, s.size() - at);
      d.push(s.data() + at, take);
      at += take;
    }
    ASSERT_EQ(g.heads.size(), 60u) << mode;
    for (int k = 0; k < 60; ++k) {
      EXPECT_EQ(g.heads[static_cast<std::size_t>(k)].trigger, static_cast<std::uint32_t>(1000 + k));
      EXPECT_EQ(g.heads[static_cast<std::size_t>(k)].encoder, -5 * k);
      ASSERT_EQ(g.payloads[static_cast<std::size_t>(k)].size(), static_cast<std::size_t>((k * 37) % 300));
    }
    EXPECT_EQ(d.stats().resyncs + d.stats().bytes_skipped + d.stats().records_lost, 0u);
    expect_accounted(d, g);
  }
}

TEST(UsbStream, ABrokenStreamLosesOnlyTheBrokenRecordsAndSaysSo) {
  std::vector<std::size_t> at;
  auto s = stream(40, &at);
  s[at[10] + 25] ^= 0x40;                                                              // record 10: a flipped payload bit
  s.erase(s.begin() + static_cast<std::ptrdiff_t>(at[20] + 5), s.begin() + static_cast<std::ptrdiff_t>(at[21] - 3));  // 20 cut short
  std::vector<std::uint8_t> junk(1000);
  seamstream::Rng rng(9);
  for (auto& b : junk) b = static_cast<std::uint8_t>(rng.below(256));
  junk[500] = 0x53, junk[501] = 0x53, junk[502] = 0x55, junk[503] = 0x42, junk[504] = 0xFF, junk[505] = 0xFF;  // a magic, a silly length
  s.insert(s.begin(), junk.begin(), junk.end());
  Got g;
  usb::Deframer d(&Got::on, &g);
  for (std::size_t i = 0; i < s.size(); i += 512) d.push(s.data() + i, std::min<std::size_t>(512, s.size() - i));
  ASSERT_EQ(g.heads.size(), 38u);  // all but 10 and 20
  EXPECT_EQ(d.stats().records_lost, 2u);
  // The junk's magic (a silly length), 10 (its CRC), 20 (its length and CRC now come from 21's bytes).
  EXPECT_GE(d.stats().crc_errors, 1u);
  EXPECT_GE(d.stats().bad_length, 1u);
  EXPECT_EQ(d.stats().crc_errors + d.stats().bad_length, 3u);
  EXPECT_EQ(d.stats().resyncs, 3u);      // the junk, 10, 20
  EXPECT_GE(d.stats().bytes_skipped, 1000u);
  expect_accounted(d, g);
  for (const auto& h : g.heads) EXPECT_TRUE(h.sequence != 10u && h.sequence != 20u);
}

TEST(UsbStream, GarbageNeverCrashesAndIsAllSkipped) {
  seamstream::Rng rng(11);
  std::vector<std::uint8_t> junk(200000);
  for (std::size_t i = 0; i < junk.size(); ++i) junk[i] = static_cast<std::uint8_t>(i % 97 == 0 ? 0x53 : rng.below(256));
  Got g;
  usb::Deframer d(&Got::on, &g);
  d.push(junk.data(), junk.size());
  d.reset();
  EXPECT_EQ(g.heads.size(), 0u);
  EXPECT_EQ(d.stats().bytes_skipped, junk.size());
}
