#include <gtest/gtest.h>

#include <algorithm>
#include <array>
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
#include "seamstream/proto/out/frame.hpp"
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

// A cloud as the multiset of its quantized points and classes: the packed coding sends a frame's
// points ordered by scanline, not as they came.
using QKey = std::array<std::int64_t, 4>;
std::vector<QKey> keys(const std::vector<Point>& p, const std::vector<PointClass>* cls, double q) {
  std::vector<QKey> k;
  for (std::size_t i = 0; i < p.size(); ++i)
    k.push_back({quant(p[i].x_mm, q), quant(p[i].y_mm, q), quant(p[i].z_mm, q), cls ? static_cast<std::int64_t>((*cls)[i]) : 0});
  std::sort(k.begin(), k.end());
  return k;
}

}  // namespace

TEST(Frame, RoundTripIsExactAtTheQuantum) {
  for (fr::Coding coding : {fr::Coding::kVarint, fr::Coding::kPacked})
    for (std::size_t max : {std::size_t{96}, std::size_t{200}, std::size_t{1400}, std::size_t{4095}}) {
      SCOPED_TRACE(testing::Message() << (coding == fr::Coding::kPacked ? "packed" : "varint") << " frames of " << max);
      fr::EncoderConfig ec;
      ec.max_frame_bytes = max;
      ec.coding = coding;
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
        EXPECT_EQ(fr::is_cloud_frame(fm.data(), fm.size()), true);
      }
      ASSERT_EQ(g.pts.size(), all.size());
      const double q = 0.01;  // mm
      // The decoded value is the quantized value, exactly (float rounding of q x n aside).
      EXPECT_EQ(keys(g.pts, &g.cls, q), keys(all, &all_cls, q));
      if (coding == fr::Coding::kVarint) {
        for (std::size_t i = 0; i < all.size(); ++i) {  // and in the order it came
          EXPECT_EQ(quant(g.pts[i].x_mm, q), quant(all[i].x_mm, q));
          EXPECT_EQ(g.cls[i], all_cls[i]);
        }
        if (max <= 200) {
          EXPECT_GT(enc.stats().cells_split, 0u);
        }
      }
      EXPECT_EQ(rx.stats().accepted, f.v.size());
      EXPECT_EQ(rx.stats().lost, 0u);
      EXPECT_EQ(rx.stats().points, all.size());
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
    const auto want = keys(all, nullptr, 0.01);
    for (unsigned axis = 0; axis < 3; ++axis)
      for (fr::Coding coding : {fr::Coding::kVarint, fr::Coding::kPacked}) {
        fr::EncoderConfig ec;
        ec.coding = coding;
        fr::Encoder enc;
        Frames f;
        ASSERT_TRUE(enc.init(ec, &Frames::fn, &f));
        for (std::size_t i = 0; i < all.size(); i += 64)
          enc.add_cell(all.data() + i, std::min<std::size_t>(64, all.size() - i), PointClass::kFlat, 0, axis);
        enc.flush();
        fr::Receiver rx;
        Got g;
        rx.init(nullptr, &Got::fn, &g);
        for (const auto& fm : f.v) ASSERT_EQ(rx.receive(fm.data(), fm.size()), fr::Result::kOk);
        ASSERT_EQ(g.pts.size(), all.size()) << name;
        ASSERT_EQ(keys(g.pts, nullptr, 0.01), want) << name << " axis " << axis;
      }
  }
}

// Issue #8, bug 7b: an origin delta near 2^63 overflowed the int64 origin (undefined behaviour,
// found by libFuzzer). A valid first cell puts the origin at +kLimit; the second cell's delta is
// the largest positive int64: bad format, nothing delivered.
TEST(Frame, HugeOriginDeltaIsBadFormatNotOverflow) {
  fr::EncoderConfig ec;
  ec.coding = fr::Coding::kVarint;  // a varint frame made by hand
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

// -- Seam records and heartbeats (docs/robot_link.md, "Seam record") ------------------------------

namespace {
namespace sm = seamstream::seam;

struct GotSeam {
  std::vector<sm::SeamVertex> v;
  std::vector<std::uint32_t> seq;
  static void fn(void* c, const fr::FrameHeader& h, const sm::SeamVertex& x) {
    static_cast<GotSeam*>(c)->v.push_back(x);
    static_cast<GotSeam*>(c)->seq.push_back(h.sequence);
  }
};

sm::SeamVertex vertex(double travel, int side) {
  sm::SeamVertex v;
  v.side = static_cast<std::int8_t>(side);
  v.events = sm::kSeamStart;
  v.joints = 13;
  v.travel_mm = travel;
  v.timestamp_ns = 5000;
  v.root[0] = static_cast<float>(travel);
  v.root[1] = 5.0f * static_cast<float>(side);
  v.root[2] = 0.04f;
  v.toe_flange[0] = v.root[0];
  v.toe_flange[1] = v.root[1] + 6.0f * static_cast<float>(side);
  v.toe_flange[2] = 0.04f;
  v.toe_web[0] = v.root[0];
  v.toe_web[1] = v.root[1];
  v.toe_web[2] = 6.04f;
  v.dir[1] = std::sqrt(0.5f) * static_cast<float>(side);
  v.dir[2] = std::sqrt(0.5f);
  v.tangent[0] = 1.0f;
  v.leg_flange_mm = 6.02f;
  v.leg_web_mm = 5.98f;
  v.convexity_mm = -0.25f;
  v.root_gap_mm = std::nanf("");
  v.quality = 1.0f;
  return v;
}
}  // namespace

TEST(FrameSeam, RecordBytesAreThoseTheSpecificationNames) {
  fr::Encoder enc;
  Frames f;
  ASSERT_TRUE(enc.init(fr::EncoderConfig{}, &Frames::fn, &f));
  enc.add_seam(vertex(1.0, 1));
  enc.flush_seam();
  ASSERT_EQ(f.v.size(), 1u);
  const auto& b = f.v[0];
  // Header: kind 1 (seam) in flags bits 1-2, one record, no points, the vertex's time stamp.
  EXPECT_EQ(b[fr::off::kFlags], 0x02);
  EXPECT_EQ(seamstream::le::u16(b.data() + fr::off::kCells), 1);
  EXPECT_EQ(seamstream::le::u16(b.data() + fr::off::kPoints), 0);
  EXPECT_EQ(seamstream::le::u64(b.data() + fr::off::kTimestamp), 5000u);
  EXPECT_EQ(seamstream::le::i32(b.data() + fr::off::kTravelMin), 1000);  // micrometres
  // The record, by hand at 0.01 mm: head = side 1 | start << 1 | geometry 0x40 = 0x43; travel
  // 100 quanta, zigzag 200 = C8 01; time 5000 ns, zigzag 10000 = 90 4E; root (100, 500, 4):
  // zigzag 200, 1000, 8 = C8 01, E8 07, 08; toe_flange - root (0, 600, 0): 00, B0 09, 00;
  // toe_web - root (0, 0, 600): 00, 00, B0 09.
  const std::vector<std::uint8_t> head = {0x43, 0xC8, 0x01, 0x90, 0x4E, 0xC8, 0x01, 0xE8, 0x07, 0x08,
                                          0x00, 0xB0, 0x09, 0x00, 0x00, 0x00, 0xB0, 0x09};
  ASSERT_GE(b.size(), fr::kHeaderBytes + head.size() + 18 + 4);
  EXPECT_TRUE(std::equal(head.begin(), head.end(), b.begin() + fr::kHeaderBytes));
  const std::uint8_t* p = b.data() + fr::kHeaderBytes + head.size();
  // Direction (0, 0.7071, 0.7071) octahedral: (0, 0.5) -> (0, 16384); legs 602, 598; convexity
  // -25; gap unknown 0xFFFF; quality 255; tangent (1, 0, 0) -> (32767, 0); joints 13.
  EXPECT_EQ(seamstream::le::i16(p), 0);
  EXPECT_EQ(seamstream::le::i16(p + 2), 16384);
  EXPECT_EQ(seamstream::le::u16(p + 4), 602);
  EXPECT_EQ(seamstream::le::u16(p + 6), 598);
  EXPECT_EQ(seamstream::le::i16(p + 8), -25);
  EXPECT_EQ(seamstream::le::u16(p + 10), 0xFFFF);
  EXPECT_EQ(p[12], 255);
  EXPECT_EQ(seamstream::le::i16(p + 13), 32767);
  EXPECT_EQ(seamstream::le::i16(p + 15), 0);
  EXPECT_EQ(p[17], 13);
  EXPECT_EQ(b.size(), fr::kHeaderBytes + head.size() + 18 + 4);  // then the CRC, nothing else
}

TEST(FrameSeam, UnitVectorsOctahedral) {
  const float cases[][3] = {{0, 0, 1}, {1, 0, 0}, {0, -1, 0}, {0, 0, -1}, {0.6f, -0.8f, 0}, {-0.48f, 0.6f, -0.64f}};
  const std::int16_t want[][2] = {{0, 0}, {32767, 0}, {0, -32767}, {32767, 32767}};
  for (int i = 0; i < 6; ++i) {
    std::int16_t e[2];
    fr::encode_unit(cases[i], e);
    if (i < 4) {
      EXPECT_EQ(e[0], want[i][0]) << i;
      EXPECT_EQ(e[1], want[i][1]) << i;
    }
    float d[3];
    fr::decode_unit(e, d);
    // The angle from atan2(|a x b|, a . b): acos near 1 would drown in float rounding.
    const double a0 = cases[i][0], a1 = cases[i][1], a2 = cases[i][2], b0 = d[0], b1 = d[1], b2 = d[2];
    const double cx = a1 * b2 - a2 * b1, cy = a2 * b0 - a0 * b2, cz = a0 * b1 - a1 * b0;
    const double deg = std::atan2(std::sqrt(cx * cx + cy * cy + cz * cz), a0 * b0 + a1 * b1 + a2 * b2) * 180.0 / 3.14159265358979;
    EXPECT_LT(deg, 0.01) << i;  // two int16 on the octahedron: about 0.003 degrees at worst
  }
}

TEST(FrameSeam, RoundTripSharesTheSequenceWithCloudFramesAndHeartbeats) {
  seamstream::Rng r(9);
  std::vector<sm::SeamVertex> in;
  for (int k = 0; k < 300; ++k) {
    sm::SeamVertex v = vertex(0.5 * k, (k & 1) ? 1 : -1);
    v.events = static_cast<std::uint8_t>(k % 7 == 0 ? sm::kSeamTack : 0);
    v.timestamp_ns = 1000000ull * static_cast<std::uint64_t>(k) + (k & 1);
    for (float& c : v.root) c += 10.0f * r.uniform();
    v.leg_flange_mm = 10.0f * r.uniform();
    v.root_gap_mm = (k % 3 == 0) ? 1.37f : std::nanf("");
    v.quality = r.uniform();
    if (k == 150) {  // a lost-tracking event: no geometry
      v = sm::SeamVertex{};
      v.side = 1;
      v.events = sm::kSeamLost;
      v.travel_mm = 75.0;
      v.timestamp_ns = 150000000;
    }
    in.push_back(v);
  }
  fr::EncoderConfig ec;
  ec.max_frame_bytes = 512;  // several seam frames
  fr::Encoder enc;
  Frames f;
  ASSERT_TRUE(enc.init(ec, &Frames::fn, &f));
  const auto cs = cells(2, 10);
  enc.add_cell(cs[0].data(), cs[0].size(), PointClass::kFlat, 0, 0);
  for (const auto& v : in) enc.add_seam(v);
  enc.flush_seam();
  enc.flush();
  enc.heartbeat(123456789, 42.0);
  EXPECT_GT(enc.stats().seam_frames, 2u);
  fr::Receiver rx;
  Got g;
  GotSeam s;
  rx.init(nullptr, &Got::fn, &g);
  rx.set_seam_callback(&GotSeam::fn, &s);
  std::vector<std::uint32_t> seqs;
  for (const auto& b : f.v) {
    fr::FrameHeader h;
    ASSERT_EQ(fr::peek(b.data(), b.size(), &h), fr::Result::kOk);
    seqs.push_back(h.sequence);
    EXPECT_EQ(rx.receive(b.data(), b.size()), fr::Result::kOk);
  }
  for (std::size_t i = 0; i < seqs.size(); ++i) EXPECT_EQ(seqs[i], i + 1);  // one sequence for every kind
  EXPECT_EQ(rx.stats().heartbeats, 1u);
  EXPECT_EQ(rx.stats().lost, 0u);
  EXPECT_EQ(g.pts.size(), 10u);
  ASSERT_EQ(s.v.size(), in.size());
  for (std::size_t k = 0; k < in.size(); ++k) {
    const auto &a = in[k], &b = s.v[k];
    EXPECT_EQ(a.side, b.side);
    EXPECT_EQ(a.events, b.events);
    EXPECT_EQ(a.timestamp_ns, b.timestamp_ns);
    EXPECT_NEAR(a.travel_mm, b.travel_mm, 0.005 + 1e-9);
    EXPECT_EQ(a.joints, b.joints);
    if (a.joints == 0) continue;
    for (int i = 0; i < 3; ++i) {
      EXPECT_NEAR(a.root[i], b.root[i], 0.005f + 1e-5f);
      EXPECT_NEAR(a.toe_flange[i], b.toe_flange[i], 0.005f + 1e-5f);
      EXPECT_NEAR(a.dir[i], b.dir[i], 2e-4f);
      EXPECT_NEAR(a.tangent[i], b.tangent[i], 2e-4f);
    }
    EXPECT_NEAR(a.leg_flange_mm, b.leg_flange_mm, 0.005f + 1e-5f);
    EXPECT_NEAR(a.convexity_mm, b.convexity_mm, 0.005f + 1e-5f);
    EXPECT_EQ(std::isnan(a.root_gap_mm), std::isnan(b.root_gap_mm));
    if (!std::isnan(a.root_gap_mm)) {
      EXPECT_NEAR(a.root_gap_mm, b.root_gap_mm, 0.005f + 1e-5f);
    }
    EXPECT_NEAR(a.quality, b.quality, 0.5f / 255.0f + 1e-6f);
  }
}

TEST(FrameSeam, AuthenticatedSeamFramesAndUnknownKinds) {
  std::uint8_t k1[32];
  for (int i = 0; i < 32; ++i) k1[i] = static_cast<std::uint8_t>(7 * i + 1);
  auto key = seamstream::drivers::Key::from_bytes(k1);
  ASSERT_TRUE(key);
  fr::EncoderConfig ec;
  ec.mac = &key->mac();
  fr::Encoder enc;
  Frames f;
  ASSERT_TRUE(enc.init(ec, &Frames::fn, &f));
  enc.add_seam(vertex(1.0, 1));
  enc.flush_seam();
  enc.add_seam(vertex(2.0, 1));
  enc.flush_seam();
  ASSERT_EQ(f.v.size(), 2u);
  fr::Receiver rx;
  GotSeam s;
  rx.init(&key->mac(), nullptr, nullptr);
  rx.set_seam_callback(&GotSeam::fn, &s);
  // A root changed in flight, CRC recomputed: forged, nothing delivered.
  auto b = f.v[0];
  b[fr::kHeaderBytes + 6] ^= 1;
  seamstream::le::put32(b.data() + b.size() - 4, seamstream::crc32c(b.data(), b.size() - 4));
  EXPECT_EQ(rx.receive(b.data(), b.size()), fr::Result::kForged);
  EXPECT_TRUE(s.v.empty());
  EXPECT_EQ(rx.receive(f.v[0].data(), f.v[0].size()), fr::Result::kOk);
  EXPECT_EQ(rx.receive(f.v[0].data(), f.v[0].size()), fr::Result::kReplayed);
  EXPECT_EQ(s.v.size(), 1u);
  // A kind this decoder does not know (extended, 0x80), authentic and fresh: accepted, counted, skipped.
  fr::Receiver plain;
  plain.init(nullptr, nullptr, nullptr);
  GotSeam s2;
  plain.set_seam_callback(&GotSeam::fn, &s2);
  fr::Encoder e2;
  Frames f2;
  ASSERT_TRUE(e2.init(fr::EncoderConfig{}, &Frames::fn, &f2));
  e2.add_seam(vertex(1.0, -1));
  e2.flush_seam();
  auto u = f2.v[0];  // kind 3 (extended) with a first byte no decoder knows yet
  u[fr::off::kFlags] = static_cast<std::uint8_t>(3u << fr::kKindShift);
  u[fr::kHeaderBytes] = 0x80;
  seamstream::le::put32(u.data() + u.size() - 4, seamstream::crc32c(u.data(), u.size() - 4));
  EXPECT_EQ(plain.receive(u.data(), u.size()), fr::Result::kOk);
  EXPECT_EQ(plain.stats().unknown_kind, 1u);
  EXPECT_TRUE(s2.v.empty());
  // A seam frame whose record count disagrees: bad format.
  auto c = f2.v[0];
  seamstream::le::put16(c.data() + fr::off::kCells, 2);
  seamstream::le::put32(c.data() + c.size() - 4, seamstream::crc32c(c.data(), c.size() - 4));
  EXPECT_EQ(plain.receive(c.data(), c.size()), fr::Result::kBadFormat);
}

TEST(FrameSeam, OvertakenFramesAreAcceptedOnceWithinTheWindow) {
  std::uint8_t k1[32];
  for (int i = 0; i < 32; ++i) k1[i] = static_cast<std::uint8_t>(11 * i + 3);
  auto key = seamstream::drivers::Key::from_bytes(k1);
  ASSERT_TRUE(key);
  fr::EncoderConfig ec;
  ec.mac = &key->mac();
  fr::Encoder enc;
  Frames f;
  ASSERT_TRUE(enc.init(ec, &Frames::fn, &f));
  for (int i = 0; i < 300; ++i) enc.heartbeat(static_cast<std::uint64_t>(i), 0.0);  // sequences 1..300
  fr::Receiver rx;
  rx.init(&key->mac(), nullptr, nullptr);
  auto rcv = [&](int seq) { return rx.receive(f.v[static_cast<std::size_t>(seq - 1)].data(), f.v[static_cast<std::size_t>(seq - 1)].size()); };
  EXPECT_EQ(rcv(1), fr::Result::kOk);
  EXPECT_EQ(rcv(5), fr::Result::kOk);  // 2, 3, 4 overtaken
  EXPECT_EQ(rx.stats().lost, 3u);
  EXPECT_EQ(rcv(3), fr::Result::kOk);  // late, once
  EXPECT_EQ(rcv(3), fr::Result::kReplayed);
  EXPECT_EQ(rcv(5), fr::Result::kReplayed);
  EXPECT_EQ(rx.stats().lost, 2u);
  EXPECT_EQ(rx.stats().reordered, 1u);
  EXPECT_EQ(rcv(300), fr::Result::kOk);
  EXPECT_EQ(rcv(45), fr::Result::kOk);        // 255 behind: inside the window
  EXPECT_EQ(rcv(44), fr::Result::kReplayed);  // 256 behind: outside it
  EXPECT_EQ(rx.freshness() & 0xFFFFFFFFu, 300u);
  // After a restart with the persisted value as the floor, nothing at or below it is fresh.
  fr::Receiver again;
  again.init(&key->mac(), nullptr, nullptr);
  again.set_freshness_floor(rx.freshness());
  EXPECT_EQ(again.receive(f.v[298].data(), f.v[298].size()), fr::Result::kReplayed);  // 299, never accepted
}

TEST(FrameSeam, FramesTooSmallForASeamRecordCountTheVertex) {
  // 40 header + 138 (the longest record) + 8 MAC + 4 CRC = 190 <= kMinSeamFrame.
  static_assert(fr::kMinSeamFrame >= 190, "the longest seam record fits a minimal seam frame");
  for (std::size_t bytes : {std::size_t{96}, fr::kMinSeamFrame}) {
    fr::EncoderConfig ec;
    ec.max_frame_bytes = bytes;
    fr::Encoder enc;
    Frames f;
    ASSERT_TRUE(enc.init(ec, &Frames::fn, &f));
    enc.add_seam(vertex(1.0, 1));
    enc.flush_seam();
    EXPECT_EQ(enc.stats().seam_dropped, bytes < fr::kMinSeamFrame ? 1u : 0u) << bytes;
    EXPECT_EQ(f.v.size(), bytes < fr::kMinSeamFrame ? 0u : 1u) << bytes;
    for (const auto& b : f.v) EXPECT_LE(b.size(), bytes);
  }
}
