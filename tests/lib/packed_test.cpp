// The packed point coder (proto/out/packed.hpp) on its own: exact round trips for any int32 points at
// any room, the take-back of a point that does not fit, and truncated codes refused.
#include <gtest/gtest.h>

#include <cstdio>
#include <cstring>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "seamstream/core/crc32c.hpp"
#include "seamstream/core/rng.hpp"
#include "seamstream/host/harness.hpp"
#include "seamstream/host/sim.hpp"
#include "seamstream/proto/out/frame.hpp"
#include "seamstream/proto/out/packed.hpp"
#include "cross_split.hpp"

namespace pk = seamstream::proto::packed;
namespace fr = seamstream::proto::frame;

namespace {

constexpr std::int32_t kMax = 2147483647;

std::int32_t clamp32(double v) {
  return v > kMax ? kMax : v < -kMax ? -kMax : static_cast<std::int32_t>(v);
}

// Clouds of several shapes: scanlines along a bent profile, uniform noise over the whole int32
// range, extremes only, one point repeated.
std::vector<pk::QPoint> cloud(int shape, std::size_t n, std::uint64_t seed) {
  seamstream::Rng r(seed);
  std::vector<pk::QPoint> v;
  for (std::size_t i = 0; i < n; ++i) {
    pk::QPoint p{{0, 0, 0}, static_cast<std::uint8_t>(r.uniform() < 0.2f ? 1 : 0)};
    switch (shape) {
      case 0: {  // scanlines: t steps of 25, a flange then a web
        const auto line = static_cast<std::int32_t>(i / 40), k = static_cast<std::int32_t>(i % 40);
        p.q[0] = 25 * line;
        p.q[1] = k < 25 ? 30 * k + static_cast<std::int32_t>(r.uniform() * 9) : 750 + static_cast<std::int32_t>(r.uniform() * 5);
        p.q[2] = k < 25 ? static_cast<std::int32_t>(r.uniform() * 5) : 40 * (k - 25);
        break;
      }
      case 1:
        for (auto& q : p.q) q = clamp32((static_cast<double>(r.uniform()) * 2.0 - 1.0) * kMax);
        break;
      case 2:
        for (auto& q : p.q) q = r.uniform() < 0.5f ? kMax : -kMax;
        break;
      default:
        p.q[0] = -7;
        p.q[1] = 123456;
        p.q[2] = 0;
        break;
    }
    v.push_back(p);
  }
  return v;
}

// Codes as many points as fit in `cap` bytes; decodes them again; returns how many went.
std::size_t round_trip(const std::vector<pk::QPoint>& pts, std::size_t cap, unsigned axis) {
  pk::Model m, md;
  pk::Encoder e;
  std::vector<std::uint8_t> buf(cap + 64, 0xA5);
  e.start(&m, buf.data(), cap, axis);
  std::size_t n = 0;
  while (n < pts.size() && e.put(pts[n])) ++n;
  const std::size_t len = e.finish();
  EXPECT_LE(len, cap);
  for (std::size_t i = cap; i < buf.size(); ++i) EXPECT_EQ(buf[i], 0xA5) << "wrote past the room at " << i;
  pk::Decoder d;
  d.start(&md, buf.data(), len, axis);
  for (std::size_t i = 0; i < n; ++i) {
    pk::QPoint q{};
    EXPECT_TRUE(d.next(&q)) << "point " << i;
    EXPECT_EQ(std::memcmp(q.q, pts[i].q, sizeof q.q), 0) << "point " << i;
    EXPECT_EQ(q.cls, pts[i].cls) << "point " << i;
  }
  EXPECT_TRUE(d.done()) << "the code ends where its bytes end";
  return n;
}

}  // namespace

// The across prediction's quotient against the plain 64-bit division, at the edges of its 32-bit
// path (INT32_MIN / -1 among them, which the 32-bit path must not take) and at random over the
// range it is used on: encoder and decoder share it, so a round trip cannot see a wrong quotient.
TEST(Packed, QuotientIsThe64BitDivisionEverywhere) {
  const std::int64_t m = 2147483647, big = (std::int64_t{1} << 40) - 1;
  const std::int64_t nums[] = {0, 1, -1, 7, -7, m - 1, m, m + 1, -m, -m - 1, -m - 2, big, -big, std::int64_t{1} << 31};
  const std::int64_t dens[] = {1, -1, 2, -2, 3, -3, m, -m, m + 1, -m - 1, std::int64_t{1} << 35, -(std::int64_t{1} << 35)};
  for (const std::int64_t n : nums)
    for (const std::int64_t d : dens) EXPECT_EQ(pk::quotient(n, d), n / d) << n << " / " << d;
  seamstream::Rng r(2026);
  for (int i = 0; i < 200000; ++i) {
    const auto wide = [&r](int bits) {
      const double u = static_cast<double>(r.uniform()) * 2.0 - 1.0;
      return static_cast<std::int64_t>(u * static_cast<double>(std::int64_t{1} << (1 + static_cast<int>(r.uniform() * static_cast<float>(bits)))));
    };
    const std::int64_t n = wide(40), d0 = wide(33), d = d0 != 0 ? d0 : 1;
    ASSERT_EQ(pk::quotient(n, d), n / d) << n << " / " << d;
  }
}

TEST(Packed, RoundTripsAnyPointsAtAnyRoom) {
  for (int shape = 0; shape < 4; ++shape)
    for (unsigned axis = 0; axis < 3; ++axis)
      for (std::size_t cap : {std::size_t{16}, std::size_t{43}, std::size_t{200}, std::size_t{1355}, std::size_t{60000}}) {
        SCOPED_TRACE(testing::Message() << "shape " << shape << " axis " << axis << " room " << cap);
        const auto pts = cloud(shape, 3000, 11 + static_cast<std::uint64_t>(shape));
        const std::size_t n = round_trip(pts, cap, axis);
        if (cap >= 43) {
          EXPECT_GE(n, 1u);  // a frame's smallest room (96-byte frames, MAC) holds a point at its longest
        }
        if (cap == 60000) {
          EXPECT_EQ(n, pts.size());
        }
      }
}

TEST(Packed, APointThatDoesNotFitIsTakenBackWhole) {
  // A far point refused near the end of the room, then small steps that still fit: what was
  // accepted decodes exactly, so the refused point left no trace in the models or the coder.
  auto pts = cloud(0, 400, 5);
  pk::Model m, md;
  pk::Encoder e;
  std::uint8_t buf[300];
  e.start(&m, buf, sizeof buf, 0);
  std::vector<pk::QPoint> sent;
  std::size_t refused = 0;
  for (std::size_t i = 0; i < pts.size(); ++i) {
    pk::QPoint far{{kMax, -kMax, kMax}, 1};
    if (i % 7 == 3 && !e.put(far)) ++refused;
    else if (i % 7 == 3) sent.push_back(far);
    if (e.put(pts[i])) sent.push_back(pts[i]);
  }
  EXPECT_GT(refused, 0u);
  const std::size_t len = e.finish();
  pk::Decoder d;
  d.start(&md, buf, len, 0);
  for (const auto& p : sent) {
    pk::QPoint q{};
    ASSERT_TRUE(d.next(&q));
    ASSERT_EQ(std::memcmp(q.q, p.q, sizeof q.q), 0);
    ASSERT_EQ(q.cls, p.cls);
  }
  EXPECT_TRUE(d.done());
}

TEST(Packed, TruncatedOrExtendedCodesAreRefused) {
  const auto pts = cloud(0, 500, 9);
  pk::Model m, md;
  pk::Encoder e;
  std::vector<std::uint8_t> buf(4000);
  e.start(&m, buf.data(), buf.size(), 0);
  std::size_t n = 0;
  while (n < pts.size() && e.put(pts[n])) ++n;
  ASSERT_EQ(n, pts.size());
  const std::size_t len = e.finish();
  for (std::size_t cut : {len - 1, len / 2, std::size_t{3}}) {
    pk::Decoder d;
    d.start(&md, buf.data(), cut, 0);
    bool ok = true;
    for (std::size_t i = 0; i < n && ok; ++i) {
      pk::QPoint q{};
      ok = d.next(&q);
    }
    EXPECT_FALSE(ok && d.done()) << "cut at " << cut << " of " << len;
  }
  pk::Decoder d;  // one byte more than the code: bytes left over
  d.start(&md, buf.data(), len + 1, 0);
  for (std::size_t i = 0; i < n; ++i) {
    pk::QPoint q{};
    ASSERT_TRUE(d.next(&q));
  }
  EXPECT_FALSE(d.done());
}

TEST(Packed, FramesAreFilledToTheByte) {
  // A point that does not fit goes to the next frame: every frame but the last is full to within
  // the few bytes of one point.
  fr::EncoderConfig ec;
  ec.max_frame_bytes = 1400;
  fr::Encoder enc;
  struct Sizes {
    std::vector<std::size_t> v;
  } sz;
  ASSERT_TRUE(enc.init(ec, [](void* c, const std::uint8_t*, std::size_t n) { static_cast<Sizes*>(c)->v.push_back(n); }, &sz));
  const auto pts = cloud(0, 20000, 3);
  std::vector<seamstream::Point> cell;
  for (std::size_t i = 0; i < pts.size(); ++i) {
    cell.push_back({static_cast<float>(pts[i].q[0]) * 0.01f, static_cast<float>(pts[i].q[1]) * 0.01f,
                    static_cast<float>(pts[i].q[2]) * 0.01f, 0, 0});
    if (cell.size() == 40) {
      enc.add_cell(cell.data(), cell.size(), seamstream::PointClass::kFlat, 0, 0);
      cell.clear();
    }
  }
  enc.flush();
  ASSERT_GT(sz.v.size(), 3u);
  for (std::size_t i = 0; i + 1 < sz.v.size(); ++i) {
    EXPECT_LE(sz.v[i], 1400u);
    EXPECT_GE(sz.v[i], 1400u - 12u) << "frame " << i;
  }
  EXPECT_EQ(enc.stats().points, pts.size());
}

TEST(Packed, TheDefaultScanAt15PercentTakesAtMostTwoBytesAPoint) {
  SEAMSTREAM_CROSS_ARMHF_ONLY();
  // The goal, on the simulator's default scan (500 mm, two sensors, 800-point profiles)
  // reduced to 15%: <= 2.0 bytes a point at 0.01 mm in 1400-byte UDP frames, headers and CRC
  // included (measured 1.76). The varint frames of the same points, by hand from their format:
  // three one- or two-byte offsets a point plus a few bytes a cell, 3.3..4.5 (measured 3.83).
  struct Ctx {
    fr::Encoder enc[2];
    std::uint64_t bytes[2] = {0, 0};
    std::uint64_t points = 0;
  } x;
  for (int c = 0; c < 2; ++c) {
    fr::EncoderConfig ec;
    ec.coding = c ? fr::Coding::kPacked : fr::Coding::kVarint;
    ASSERT_TRUE(x.enc[c].init(ec, nullptr, nullptr));
  }
  seamstream::Config cfg;
  cfg.target_keep = 0.15f;
  std::string err;
  auto h = seamstream::Harness::make(
      cfg, seamstream::Budget{}, &err,
      [](void* ctx, const seamstream::Point* p, std::size_t n, const seamstream::CellInfo& cell) {
        auto* c = static_cast<Ctx*>(ctx);
        c->points += n;
        for (auto& e : c->enc) e.add_cell(p, n, cell.cls, 0, 0);
      },
      &x);
  ASSERT_TRUE(h) << err;
  seamstream::SimConfig sc;
#if defined(SEAMSTREAM_CROSS)
  // Under qemu the first 150 mm of it (the 500 mm scan costs a minute there); the host runs all of it.
  sc.length_mm = 150.0f;
  const std::uint64_t min_points = 120000;
#else
  const std::uint64_t min_points = 400000;
#endif
  seamstream::ProfileSim sim{sc};
  std::vector<seamstream::Point> buf(sim.max_points());
  seamstream::Scanline l;
  while (sim.next(buf.data(), &l)) ASSERT_EQ(h->stage().push(l), seamstream::Status::kOk);
  ASSERT_EQ(h->stage().flush(), seamstream::Status::kOk);
  for (auto& e : x.enc) e.flush();
  ASSERT_GT(x.points, min_points);
  const double varint = static_cast<double>(x.enc[0].stats().bytes) / static_cast<double>(x.points);
  const double packed = static_cast<double>(x.enc[1].stats().bytes) / static_cast<double>(x.points);
  EXPECT_EQ(x.enc[1].stats().points, x.points);
  EXPECT_GT(varint, 3.3);
  EXPECT_LT(varint, 4.5);
  EXPECT_LE(packed, 2.0);
  RecordProperty("packed_bytes_per_point", std::to_string(packed));
  std::printf("default scan at 15%%: packed %.3f, varint %.3f bytes a point\n", packed, varint);
}

namespace {

// The bytes of the packed coder over every shape, every travel axis and rooms from the smallest to a
// whole cloud (the take-back near the end of the room included), and of packed frames whose cells
// come out of scanline order (a cell's points ahead of the previous cell's: the frame's ordering, ties
// in travel among them) and whose travel spans more than the ordering's 32-bit keys hold. Returns the
// CRC-32C of all of it.
std::uint32_t packed_bytes_crc() {
  std::uint32_t crc = 0;
  for (int shape = 0; shape < 4; ++shape)
    for (unsigned axis = 0; axis < 3; ++axis)
      for (std::size_t cap : {std::size_t{16}, std::size_t{43}, std::size_t{200}, std::size_t{1355}, std::size_t{60000}}) {
        const auto pts = cloud(shape, 3000, 11 + static_cast<std::uint64_t>(shape));
        pk::Model m;
        pk::Encoder e;
        std::vector<std::uint8_t> buf(cap);
        e.start(&m, buf.data(), cap, axis);
        std::size_t n = 0;
        while (n < pts.size() && e.put(pts[n])) ++n;
        const std::size_t len = e.finish();
        const std::uint32_t head[2] = {static_cast<std::uint32_t>(n), static_cast<std::uint32_t>(len)};
        crc = seamstream::crc32c(head, sizeof head, crc);
        crc = seamstream::crc32c(buf.data(), len, crc);
      }
  for (int shape = 0; shape < 2; ++shape) {
    fr::EncoderConfig ec;
    ec.max_frame_bytes = shape == 0 ? 1400 : 600;
    fr::Encoder enc;
    const bool ok = enc.init(ec, [](void* c, const std::uint8_t* f, std::size_t n) {
      auto* x = static_cast<std::uint32_t*>(c);
      *x = seamstream::crc32c(f, n, *x);
    }, &crc);
    EXPECT_TRUE(ok);
    const auto pts = cloud(shape, 20000, 3);
    std::vector<seamstream::Point> cell;
    // Cells of 13 points (so they straddle scanlines), every other pair of cells swapped.
    std::vector<std::vector<seamstream::Point>> cells;
    for (std::size_t i = 0; i < pts.size(); ++i) {
      cell.push_back({static_cast<float>(pts[i].q[0]) * 0.01f, static_cast<float>(pts[i].q[1]) * 0.01f,
                      static_cast<float>(pts[i].q[2]) * 0.01f, 0, 0});
      if (cell.size() == 13 || i + 1 == pts.size()) {
        cells.push_back(cell);
        cell.clear();
      }
    }
    // Then each block of 24 cells in a fixed random order (a window's cells finish out of travel
    // order: a frame that waited then gets points from before its last scanlines, at a varying
    // distance).
    for (std::size_t c = 0; c + 1 < cells.size(); c += 2) std::swap(cells[c], cells[c + 1]);
    seamstream::Rng order(77);
    for (std::size_t b = 0; b + 24 <= cells.size(); b += 24)
      for (std::size_t i = 23; i > 0; --i) std::swap(cells[b + i], cells[b + static_cast<std::size_t>(order.uniform() * static_cast<float>(i + 1)) % (i + 1)]);
    for (std::size_t c = 0; c < cells.size(); ++c)
      enc.add_cell(cells[c].data(), cells[c].size(), c % 3 == 0 ? seamstream::PointClass::kSteep : seamstream::PointClass::kFlat,
                   c, shape == 0 ? 0u : 2u);
    enc.flush();
    EXPECT_EQ(enc.stats().points + enc.stats().points_unrepresentable, pts.size());
  }
  return crc;
}

}  // namespace

// The coder's bytes are a wire format (the robot side decodes them): any change to the coder's speed
// must leave them as they are. The CRC below is what the coder at 2ed85f3 (2026-12-25) wrote.
TEST(Packed, TheBytesAreThoseOfTheFormat) {
  const std::uint32_t crc = packed_bytes_crc();
  EXPECT_EQ(crc, 0x310e9e00u) << std::hex << "crc 0x" << crc;
}

// The same for packed frames of every size from the smallest to kMaxFrame (rooms that leave buf_
// space for two saved coder states, one, none), travel and across coordinates past +-2^29 quanta, the
// travel axis changing every 9,000 points and cells a scanline or three behind: the CRC-32C of every
// frame is what the coder at 2ed85f3 (2026-12-25) wrote, on x86-64 and armhf alike.
TEST(Packed, FramesOfEveryRoomAreThoseOfTheFormat) {
  std::uint32_t crc = 0;
  std::size_t frames = 0, points = 0;
  struct Sink {
    std::uint32_t* crc;
    std::size_t* frames;
  } sink{&crc, &frames};
  for (int shape = 0; shape < 3; ++shape)
    for (std::size_t room : {std::size_t{96}, std::size_t{600}, std::size_t{1400}, std::size_t{60000}, std::size_t{65535}}) {
      SCOPED_TRACE(testing::Message() << "shape " << shape << " frames of " << room);
      fr::EncoderConfig ec;
      ec.max_frame_bytes = room;
      auto enc = std::make_unique<fr::Encoder>();
      ASSERT_TRUE(enc->init(ec, [](void* c, const std::uint8_t* f, std::size_t n) {
        auto* s = static_cast<Sink*>(c);
        ++*s->frames;
        *s->crc = seamstream::crc32c(f, n, *s->crc);
      }, &sink));
      seamstream::Rng r(5 + static_cast<std::uint64_t>(shape));
      std::vector<seamstream::Point> cell;
      std::size_t unrepresentable = 0;
      for (int i = 0; i < 30000; ++i) {
        const int line = i / 40 - (r.uniform() < 0.3f ? 3 : 0);
        const float t = shape == 2 ? (r.uniform() - 0.5f) * 4e7f : 0.25f * static_cast<float>(line);
        const float u = shape == 1 ? (r.uniform() - 0.5f) * 4e7f : 0.3f * static_cast<float>(i % 40) + r.uniform() * 0.05f;
        cell.push_back({t, u, r.uniform() * 0.1f, 0, 0});
        if (cell.size() == 11) {
          enc->add_cell(cell.data(), cell.size(), (i % 3) ? seamstream::PointClass::kFlat : seamstream::PointClass::kSteep, 0,
                        static_cast<unsigned>(i / 9000) % 3);
          cell.clear();
        }
      }
      enc->flush();
      unrepresentable = enc->stats().points_unrepresentable;
      EXPECT_EQ(enc->stats().points + unrepresentable, 30000u - 30000u % 11u);
      points += enc->stats().points;
    }
  EXPECT_EQ(frames, 12349u);
  EXPECT_EQ(points, 449955u);
  EXPECT_EQ(crc, 0x2f821556u) << std::hex << "crc 0x" << crc;
}
