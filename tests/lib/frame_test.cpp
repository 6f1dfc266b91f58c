#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <cstring>
#include <vector>

#include "seamstream/core/bytes.hpp"
#include "seamstream/core/crc32c.hpp"
#include "seamstream/drivers/auth.hpp"
#include "seamstream/drivers/cloud_io.hpp"
#include "seamstream/proto/frame.hpp"
#include "seamstream/core/rng.hpp"

namespace fr = seamstream::proto::frame;
using seamstream::Point;
using seamstream::PointClass;

namespace {

struct Frames {
  std::vector<std::vector<std::uint8_t>> v;
  static void fn(void* c, const std::uint8_t* d, std::size_t n) { static_cast<Frames*>(c)->v.emplace_back(d, d + n); }
};

struct Got {
  std::vector<Point> pts;
  std::vector<PointClass> cls;
  static void fn(void* c, const fr::FrameHeader&, const Point* p, std::size_t n, PointClass k) {
    auto* g = static_cast<Got*>(c);
    g->pts.insert(g->pts.end(), p, p + n);
    g->cls.insert(g->cls.end(), n, k);
  }
};

std::vector<std::vector<Point>> cells(int count, int per, std::uint64_t seed = 3) {
  seamstream::Rng r(seed);
  std::vector<std::vector<Point>> out;
  for (int c = 0; c < count; ++c) {
    std::vector<Point> v;
    const float ox = 0.5f * static_cast<float>(c), oy = -20.0f + 1.7f * static_cast<float>(c % 13), oz = 3.0f;
    for (int i = 0; i < per; ++i) v.push_back({ox + 1.7f * r.uniform(), oy + 1.7f * r.uniform(), oz + 1.7f * r.uniform(), 0, 0});
    out.push_back(v);
  }
  return out;
}

std::int64_t quant(float v, double q_mm) { return static_cast<std::int64_t>(std::nearbyint(static_cast<double>(v) / q_mm)); }

}  // namespace

TEST(Frame, RoundTripIsExactAtTheQuantum) {
  for (std::size_t max : {std::size_t{200}, std::size_t{1400}, std::size_t{4095}}) {
    fr::EncoderConfig ec;
    ec.max_frame_bytes = max;
    fr::Encoder enc;
    Frames f;
    ASSERT_TRUE(enc.init(ec, &Frames::fn, &f));
    const auto cs = cells(200, 12);
    std::vector<Point> all;
    std::vector<PointClass> all_cls;
    for (std::size_t c = 0; c < cs.size(); ++c) {
      const PointClass k = c % 3 == 0 ? PointClass::kSteep : PointClass::kFlat;
      enc.add_cell(cs[c].data(), cs[c].size(), k, 1000 + c, 0);
      all.insert(all.end(), cs[c].begin(), cs[c].end());
      all_cls.insert(all_cls.end(), cs[c].size(), k);
    }
    enc.flush();
    EXPECT_EQ(enc.stats().points, all.size());
    fr::Receiver rx;
    Got g;
    rx.init(nullptr, &Got::fn, &g);
    for (const auto& fm : f.v) {
      EXPECT_LE(fm.size(), max);
      ASSERT_EQ(rx.receive(fm.data(), fm.size()), fr::Result::kOk);
    }
    ASSERT_EQ(g.pts.size(), all.size());
    const double q = 0.01;  // mm
    for (std::size_t i = 0; i < all.size(); ++i) {
      // The decoded value is the quantized value, exactly (float rounding of q x n aside).
      EXPECT_EQ(quant(g.pts[i].x_mm, q), quant(all[i].x_mm, q));
      EXPECT_EQ(quant(g.pts[i].y_mm, q), quant(all[i].y_mm, q));
      EXPECT_EQ(quant(g.pts[i].z_mm, q), quant(all[i].z_mm, q));
      EXPECT_EQ(g.cls[i], all_cls[i]);
    }
    EXPECT_EQ(rx.stats().accepted, f.v.size());
    EXPECT_EQ(rx.stats().lost, 0u);
    if (max == 200) {
      EXPECT_GT(enc.stats().cells_split, 0u);
    }
    // Compact: well under 12 bytes a point.
    EXPECT_LT(static_cast<double>(enc.stats().bytes) / static_cast<double>(all.size()), 7.0);
  }
}

TEST(Frame, DamageIsDetected) {
  fr::EncoderConfig ec;
  fr::Encoder enc;
  Frames f;
  ASSERT_TRUE(enc.init(ec, &Frames::fn, &f));
  const auto cs = cells(5, 10);
  for (const auto& c : cs) enc.add_cell(c.data(), c.size(), PointClass::kFlat, 0, 0);
  enc.flush();
  ASSERT_EQ(f.v.size(), 1u);
  fr::Receiver rx;
  Got g;
  rx.init(nullptr, &Got::fn, &g);
  auto b = f.v[0];
  b[50] ^= 0x10;
  EXPECT_EQ(rx.receive(b.data(), b.size()), fr::Result::kBadCrc);
  EXPECT_EQ(rx.receive(b.data(), 10), fr::Result::kTooShort);
  b = f.v[0];
  b[0] = 'X';
  EXPECT_EQ(rx.receive(b.data(), b.size()), fr::Result::kBadMagic);
  // A varint that runs past the payload, with a valid CRC: bad format, and nothing delivered.
  b = f.v[0];
  b.insert(b.end() - 4, 0xFF);
  seamstream::le::put32(b.data() + b.size() - 4, seamstream::crc32c(b.data(), b.size() - 4));
  EXPECT_EQ(rx.receive(b.data(), b.size()), fr::Result::kBadFormat);
  EXPECT_TRUE(g.pts.empty());
  EXPECT_EQ(rx.receive(f.v[0].data(), f.v[0].size()), fr::Result::kOk);
  // Without a key nothing is trusted, so nothing is rejected for its freshness either: the same
  // frame again is taken (an insecure link cannot tell a replay from a retransmission).
  EXPECT_EQ(rx.receive(f.v[0].data(), f.v[0].size()), fr::Result::kOk);
  EXPECT_EQ(rx.stats().frames, 6u);
}

TEST(Frame, AuthenticationRejectsForgedReplayedAndWrongKeys) {
  std::uint8_t k1[32], k2[32];
  for (int i = 0; i < 32; ++i) {
    k1[i] = static_cast<std::uint8_t>(i);
    k2[i] = static_cast<std::uint8_t>(255 - i);
  }
  auto key = seamstream::drivers::Key::from_bytes(k1);
  auto other = seamstream::drivers::Key::from_bytes(k2);
  ASSERT_TRUE(key && other);
  EXPECT_NE(key->mac().key_check, other->mac().key_check);
  fr::EncoderConfig ec;
  ec.mac = &key->mac();
  fr::Encoder enc;
  Frames f;
  ASSERT_TRUE(enc.init(ec, &Frames::fn, &f));
  for (int n = 0; n < 4; ++n) {
    const auto cs = cells(3, 10, static_cast<std::uint64_t>(n));
    for (const auto& c : cs) enc.add_cell(c.data(), c.size(), PointClass::kSteep, 0, 0);
    enc.flush();
  }
  ASSERT_EQ(f.v.size(), 4u);
  fr::Receiver rx;
  Got g;
  rx.init(&key->mac(), &Got::fn, &g);
  EXPECT_EQ(rx.receive(f.v[0].data(), f.v[0].size()), fr::Result::kOk);
  // Altered point data with a recomputed CRC: the MAC catches it.
  auto b = f.v[1];
  b[fr::kHeaderBytes + 3] ^= 1;
  seamstream::le::put32(b.data() + b.size() - 4, seamstream::crc32c(b.data(), b.size() - 4));
  EXPECT_EQ(rx.receive(b.data(), b.size()), fr::Result::kForged);
  EXPECT_EQ(rx.receive(f.v[1].data(), f.v[1].size()), fr::Result::kOk);
  EXPECT_EQ(rx.receive(f.v[0].data(), f.v[0].size()), fr::Result::kReplayed);
  EXPECT_EQ(rx.receive(f.v[3].data(), f.v[3].size()), fr::Result::kOk);  // frame 2 lost on the way
  EXPECT_EQ(rx.stats().lost, 1u);
  EXPECT_EQ(rx.stats().forged, 1u);
  EXPECT_EQ(rx.stats().replayed, 1u);
  // A receiver with another key says so; one without a key refuses authenticated frames.
  fr::Receiver wrong;
  wrong.init(&other->mac(), &Got::fn, &g);
  EXPECT_EQ(wrong.receive(f.v[0].data(), f.v[0].size()), fr::Result::kKeyMismatch);
  fr::Receiver none;
  none.init(nullptr, &Got::fn, &g);
  EXPECT_EQ(none.receive(f.v[0].data(), f.v[0].size()), fr::Result::kKeyMismatch);
  // A keyed receiver refuses unauthenticated frames.
  fr::EncoderConfig plain;
  fr::Encoder penc;
  Frames pf;
  ASSERT_TRUE(penc.init(plain, &Frames::fn, &pf));
  const auto cs = cells(1, 5);
  penc.add_cell(cs[0].data(), cs[0].size(), PointClass::kFlat, 0, 0);
  penc.flush();
  EXPECT_EQ(rx.receive(pf.v[0].data(), pf.v[0].size()), fr::Result::kUnexpectedAuth);
}

namespace {
// One sender run: `frames` authenticated frames of scan id `scan_id`, the first numbered `first`.
Frames sender_run(const fr::Mac& mac, std::uint32_t scan_id, int frames, std::uint32_t first = 1) {
  fr::EncoderConfig ec;
  ec.mac = &mac;
  ec.scan_id = scan_id;
  fr::Encoder enc;
  Frames f;
  EXPECT_TRUE(enc.init(ec, &Frames::fn, &f));
  if (first != 1) enc.set_freshness((static_cast<std::uint64_t>(scan_id) << 32) | first);
  for (int n = 0; n < frames; ++n) {
    const auto cs = cells(2, 6, static_cast<std::uint64_t>(n));
    for (const auto& c : cs) enc.add_cell(c.data(), c.size(), PointClass::kSteep, 0, 0);
    enc.flush();
  }
  return f;
}
}  // namespace

// The review's replays across restarts (docs/robot_link.md, "Freshness across restarts"): a
// restarted receiver took a full replay of an earlier run, old-scan frames numbered above the
// current ones got in, and a restarted sender was locked out.
TEST(Frame, FreshnessSurvivesRestartsOfEitherEnd) {
  std::uint8_t k[32];
  for (int i = 0; i < 32; ++i) k[i] = static_cast<std::uint8_t>(i * 37 + 11);
  auto key = seamstream::drivers::Key::from_bytes(k);
  ASSERT_TRUE(key);
  const Frames run1 = sender_run(key->mac(), 1, 20);
  Got g;
  fr::Receiver r1;
  r1.init(&key->mac(), &Got::fn, &g);
  for (const auto& fm : run1.v) ASSERT_EQ(r1.receive(fm.data(), fm.size()), fr::Result::kOk);
  EXPECT_EQ(r1.freshness(), (1ull << 32) | 20u);  // what the receiver persists
  // The receiver restarts with its persisted value: the whole earlier run replayed is refused.
  fr::Receiver r2;
  r2.init(&key->mac(), &Got::fn, &g);
  r2.set_freshness_floor(r1.freshness());
  for (const auto& fm : run1.v) EXPECT_EQ(r2.receive(fm.data(), fm.size()), fr::Result::kReplayed);
  // The sender restarts (its start counter, persisted, is now 2): taken at once, from frame 1.
  const Frames run2 = sender_run(key->mac(), 2, 5);
  for (const auto& fm : run2.v) EXPECT_EQ(r2.receive(fm.data(), fm.size()), fr::Result::kOk);
  // Frames of the old scan numbered far above the new run's: old all the same.
  const Frames late = sender_run(key->mac(), 1, 3, 100000);
  for (const auto& fm : late.v) EXPECT_EQ(r2.receive(fm.data(), fm.size()), fr::Result::kReplayed);
  EXPECT_EQ(r2.stats().accepted, 5u);
  EXPECT_EQ(r2.stats().replayed, 23u);
  EXPECT_EQ(r2.stats().lost, 0u);  // a new run starts its count afresh
  // Unauthenticated frames never move a keyed receiver's freshness.
  fr::EncoderConfig plain;
  plain.scan_id = 0xFFFFFFFFu;
  fr::Encoder penc;
  Frames pf;
  ASSERT_TRUE(penc.init(plain, &Frames::fn, &pf));
  const auto cs = cells(1, 5);
  penc.add_cell(cs[0].data(), cs[0].size(), PointClass::kFlat, 0, 0);
  penc.flush();
  const std::uint64_t before = r2.freshness();
  EXPECT_EQ(r2.receive(pf.v[0].data(), pf.v[0].size()), fr::Result::kUnexpectedAuth);
  EXPECT_EQ(r2.freshness(), before);
  // An insecure receiver is not locked out by a crafted frame numbered far ahead either.
  fr::Receiver open;
  open.init(nullptr, &Got::fn, &g);
  EXPECT_EQ(open.receive(pf.v[0].data(), pf.v[0].size()), fr::Result::kOk);
  fr::EncoderConfig plain1;
  plain1.scan_id = 1;
  Frames genuine;
  ASSERT_TRUE(penc.init(plain1, &Frames::fn, &genuine));
  penc.add_cell(cs[0].data(), cs[0].size(), PointClass::kFlat, 0, 0);
  penc.flush();
  EXPECT_EQ(open.receive(genuine.v[0].data(), genuine.v[0].size()), fr::Result::kOk);
}

TEST(Frame, FreshnessSurvivesTheWrapOfItsLowBits) {
  std::uint8_t k[32] = {7};
  auto key = seamstream::drivers::Key::from_bytes(k);
  fr::EncoderConfig ec;
  ec.mac = &key->mac();
  fr::Encoder enc;
  Frames f;
  ASSERT_TRUE(enc.init(ec, &Frames::fn, &f));
  enc.set_freshness(0xFFFFFFFEull);
  const auto cs = cells(4, 5);
  for (const auto& c : cs) {
    enc.add_cell(c.data(), c.size(), PointClass::kFlat, 0, 0);
    enc.flush();
  }
  fr::Receiver rx;
  Got g;
  rx.init(&key->mac(), &Got::fn, &g);
  // The receiver learns the epoch from the first frame it accepts in epoch 0 ... here the first
  // frame is at 0xFFFFFFFE, so it is taken as epoch 0 and the next two cross into epoch 1.
  for (const auto& fm : f.v) EXPECT_EQ(rx.receive(fm.data(), fm.size()), fr::Result::kOk);
  EXPECT_EQ(rx.stats().lost, 0u);
}

TEST(Frame, CReceiverAbiDecodesWhatTheEncoderWrote) {
  const std::string path = (std::filesystem::temp_directory_path() / "seamstream_frames.bin").string();
  fr::EncoderConfig ec;
  fr::Encoder enc;
  std::FILE* f = std::fopen(path.c_str(), "wb");
  ASSERT_NE(f, nullptr);
  ASSERT_TRUE(enc.init(ec, [](void* c, const std::uint8_t* d, std::size_t n) {
    const std::uint8_t l[2] = {static_cast<std::uint8_t>(n), static_cast<std::uint8_t>(n >> 8)};
    std::fwrite(l, 1, 2, static_cast<std::FILE*>(c));
    std::fwrite(d, 1, n, static_cast<std::FILE*>(c));
  }, f));
  std::size_t points = 0, steep = 0;
  const auto cs = cells(150, 9);
  for (std::size_t c = 0; c < cs.size(); ++c) {
    const PointClass k = c % 4 == 0 ? PointClass::kSteep : PointClass::kFlat;
    enc.add_cell(cs[c].data(), cs[c].size(), k, 0, 0);
    points += cs[c].size();
    steep += k == PointClass::kSteep ? cs[c].size() : 0;
  }
  enc.flush();
  std::fclose(f);
  const std::string out = path + ".out";
  ASSERT_EQ(std::system((std::string(SEAMSTREAM_RX_C_TEST) + " " + path + " >" + out).c_str()), 0);
  std::ifstream in(out);
  unsigned long long frames = 0, accepted = 0, got = 0, got_steep = 0;
  in >> frames >> accepted >> got >> got_steep;
  EXPECT_EQ(frames, enc.stats().frames);
  EXPECT_EQ(accepted, frames);
  EXPECT_EQ(got, points);
  EXPECT_EQ(got_steep, steep);
}

TEST(Frame, RealScansRoundTripAtTheQuantum) {
  // The real scans of tests/data (in millimetres), every finite point, in cells of 64.
  for (const char* name : {"table_scene_mug_stereo_textured.pcd", "bun0.pcd"}) {
    std::string err;
    auto rd = seamstream::io::CloudReader::open((std::filesystem::path(SEAMSTREAM_TEST_DATA) / name).string(), &err);
    ASSERT_TRUE(rd) << err;
    std::vector<Point> pts(4096), all;
    std::vector<unsigned char> ex(4096 * 64);
    for (long n; (n = rd->read(pts.data(), ex.data(), pts.size(), &err)) > 0;)
      for (long i = 0; i < n; ++i) {
        Point p = pts[static_cast<std::size_t>(i)];
        if (std::isnan(p.x_mm) || std::isnan(p.y_mm) || std::isnan(p.z_mm)) continue;
        p.x_mm *= 1000.0f;  // PCL data is in metres
        p.y_mm *= 1000.0f;
        p.z_mm *= 1000.0f;
        all.push_back(p);
      }
    ASSERT_GT(all.size(), 300u);
    fr::EncoderConfig ec;
    fr::Encoder enc;
    Frames f;
    ASSERT_TRUE(enc.init(ec, &Frames::fn, &f));
    for (std::size_t i = 0; i < all.size(); i += 64)
      enc.add_cell(all.data() + i, std::min<std::size_t>(64, all.size() - i), PointClass::kFlat, 0, 0);
    enc.flush();
    fr::Receiver rx;
    Got g;
    rx.init(nullptr, &Got::fn, &g);
    for (const auto& fm : f.v) ASSERT_EQ(rx.receive(fm.data(), fm.size()), fr::Result::kOk);
    ASSERT_EQ(g.pts.size(), all.size()) << name;
    for (std::size_t i = 0; i < all.size(); ++i) {
      ASSERT_EQ(quant(g.pts[i].x_mm, 0.01), quant(all[i].x_mm, 0.01)) << name << " point " << i;
      ASSERT_EQ(quant(g.pts[i].y_mm, 0.01), quant(all[i].y_mm, 0.01));
      ASSERT_EQ(quant(g.pts[i].z_mm, 0.01), quant(all[i].z_mm, 0.01));
    }
  }
}

// Issue #8, bug 7b: an origin delta near 2^63 overflowed the int64 origin (undefined behaviour,
// found by libFuzzer). A valid first cell puts the origin at +kLimit; the second cell's delta is
// the largest positive int64: bad format, nothing delivered.
TEST(Frame, HugeOriginDeltaIsBadFormatNotOverflow) {
  fr::EncoderConfig ec;
  fr::Encoder enc;
  Frames f;
  ASSERT_TRUE(enc.init(ec, &Frames::fn, &f));
  const auto cs = cells(1, 3);
  enc.add_cell(cs[0].data(), cs[0].size(), PointClass::kFlat, 0, 0);
  enc.flush();
  ASSERT_EQ(f.v.size(), 1u);
  std::vector<std::uint8_t> b(f.v[0].begin(), f.v[0].begin() + fr::kHeaderBytes);
  auto varint = [&b](std::uint64_t v) {
    while (v >= 0x80) {
      b.push_back(static_cast<std::uint8_t>(v | 0x80));
      v >>= 7;
    }
    b.push_back(static_cast<std::uint8_t>(v));
  };
  const std::uint64_t limit = 2147483647u;                 // SSRF: coordinates within int32 quanta
  varint(limit * 2); varint(0); varint(0);                  // zigzag(+limit), 0, 0
  varint(2); varint(0); varint(0); varint(0);               // one flat point at the origin
  varint(~std::uint64_t{0} - 1); varint(0); varint(0);      // zigzag(INT64_MAX)
  varint(2); varint(0); varint(0); varint(0);
  seamstream::le::put16(b.data() + fr::off::kCells, 2);
  seamstream::le::put16(b.data() + fr::off::kPoints, 2);
  b.resize(b.size() + 4);
  seamstream::le::put32(b.data() + b.size() - 4, seamstream::crc32c(b.data(), b.size() - 4));
  fr::Receiver rx;
  Got g;
  rx.init(nullptr, &Got::fn, &g);
  EXPECT_EQ(rx.receive(b.data(), b.size()), fr::Result::kBadFormat);
  EXPECT_TRUE(g.pts.empty());
}
