// The UDP receive path: a socketpair injected in place of the socket, and a real loopback socket.
#include <gtest/gtest.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <thread>
#include <vector>

#include "seamstream/drivers/scanline_ring.hpp"
#include "seamstream/drivers/udp.hpp"
#include "seamstream/proto/in/ingest.hpp"

namespace dr = seamstream::drivers;
namespace pr = seamstream::proto;
using seamstream::Point;
using seamstream::Scanline;

namespace {

std::vector<std::vector<std::uint8_t>> profile_datagrams(std::uint32_t seq, std::size_t n = 800) {
  std::vector<Point> pts(n);
  for (std::size_t i = 0; i < n; ++i) pts[i] = {0, static_cast<float>(i) * 0.1f, 1.0f, 0, 0};
  pr::ProfileHeader h;
  h.encoding = pr::Encoding::kProfileInt16;
  h.scale_nm = 10000;
  h.sequence = seq;
  h.point_count = static_cast<std::uint32_t>(n);
  const std::size_t per = pr::points_per_datagram(h.encoding, h.flags);
  h.frag_count = static_cast<std::uint16_t>((n + per - 1) / per);
  std::vector<std::vector<std::uint8_t>> out;
  for (std::uint16_t f = 0; f < h.frag_count; ++f) {
    h.frag_index = f;
    h.first_point = static_cast<std::uint32_t>(f * per);
    h.frag_points = static_cast<std::uint16_t>(std::min(per, n - f * per));
    std::vector<std::uint8_t> d(pr::kMaxDatagram);
    d.resize(pr::encode_packet(h, pts.data() + h.first_point, d.data(), d.size()));
    out.push_back(d);
  }
  return out;
}

struct Rx {
  pr::ReassemblyConfig cfg;
  std::vector<unsigned char> mem;
  pr::Reassembler* re;
  dr::ScanlineRing ring{64, 4096};
  pr::Ingest* ingest = nullptr;
  Rx() {
    mem.resize(pr::Reassembler::required_bytes(cfg) + 16);
    re = pr::Reassembler::create(cfg, reinterpret_cast<void*>((reinterpret_cast<std::uintptr_t>(mem.data()) + 15) / 16 * 16),
                                 mem.size() - 16, [](void* c, const Scanline& l) { static_cast<dr::ScanlineRing*>(c)->try_push(l); },
                                 &ring);
  }
  static void on_datagram(void* c, std::uint32_t ip, std::uint16_t port, const std::uint8_t* d, std::size_t len, std::uint64_t t) {
    static_cast<pr::Ingest*>(c)->datagram(ip, port, d, len, t);
  }
};

}  // namespace

TEST(UdpReceiver, InjectedSocketpairCarriesDatagrams) {
  int sv[2];
  ASSERT_EQ(socketpair(AF_UNIX, SOCK_DGRAM, 0, sv), 0);
  dr::UdpReceiverConfig rc;
  rc.batch = 4;  // several recvmmsg rounds
  auto rx = dr::UdpReceiver::adopt(sv[0], rc);
  Rx r;
  pr::Ingest ingest(r.re, {});
  std::size_t sent = 0;
  for (std::uint32_t s = 0; s < 5; ++s)
    for (auto& d : profile_datagrams(s)) {
      ASSERT_EQ(::send(sv[1], d.data(), d.size(), 0), static_cast<ssize_t>(d.size()));
      ++sent;
    }
  const char junk[] = "not a profile";
  ::send(sv[1], junk, sizeof junk, 0);
  std::string err;
  int got = 0;
  for (int i = 0; i < 10 && got < static_cast<int>(sent + 1); ++i) got += rx->poll(100, &Rx::on_datagram, &ingest, &err);
  EXPECT_EQ(got, static_cast<int>(sent + 1)) << err;
  EXPECT_EQ(ingest.stats().accepted, sent);
  EXPECT_EQ(ingest.stats().too_short, 1u);
  EXPECT_EQ(r.ring.size(), 5u);
  Scanline l;
  ASSERT_TRUE(r.ring.front(&l));
  EXPECT_EQ(l.count, 800u);
  EXPECT_NEAR(l.points[799].y_mm, 79.9f, 0.006f);
  EXPECT_GT(rx->stats().calls, 1u);
  ::close(sv[1]);
}

TEST(UdpReceiver, RealLoopbackSocket) {
  dr::UdpReceiverConfig rc;
  rc.bind = {0x7F000001, 0};  // any free port
  rc.max_datagram = 1600;
  std::string err;
  auto rx = dr::UdpReceiver::open(rc, &err);
  ASSERT_TRUE(rx) << err;
  EXPECT_GT(rx->stats().rcvbuf_granted, 0);
  const std::uint16_t port = rx->local_port();
  ASSERT_NE(port, 0);
  auto tx = dr::UdpSender::open({0x7F000001, port}, &err);
  ASSERT_TRUE(tx) << err;
  Rx r;
  pr::Ingest ingest(r.re, pr::Endpoint{0x7F000001, 0});
  std::size_t sent = 0;
  for (std::uint32_t s = 0; s < 20; ++s)
    for (auto& d : profile_datagrams(s)) sent += tx->send(d.data(), d.size());
  std::vector<std::uint8_t> big(3000, 1);
  tx->send(big.data(), big.size());  // larger than max_datagram: truncated, counted
  int got = 0;
  for (int i = 0; i < 50 && ingest.stats().datagrams < sent; ++i) got += rx->poll(50, &Rx::on_datagram, &ingest, &err);
  EXPECT_EQ(ingest.stats().accepted, sent);
  // poll's count: every datagram sent, the truncated one too when it was read before the loop ended
  // (a socket error, -1, would leave it short).
  EXPECT_GE(got, static_cast<int>(sent));
  EXPECT_LE(got, static_cast<int>(sent) + 1);
  EXPECT_EQ(rx->stats().truncated, 1u);
  EXPECT_EQ(ingest.reassembly().profiles_complete, 20u);
  EXPECT_EQ(r.ring.size(), 20u);
}

TEST(UdpReceiver, DatagramsTheKernelDroppedAreCountedExactly) {
  // A receive buffer far too small, 300 datagrams sent before anything is read: the kernel keeps a
  // few and drops the rest. SO_RXQ_OVFL hands the socket's drop count over with each datagram
  // queued, so one more datagram after the drain carries the final count; received + dropped must
  // then be exactly what was sent.
  dr::UdpReceiverConfig rc;
  rc.bind = {0x7F000001, 0};
  rc.rcvbuf_bytes = 4096;
  std::string err;
  auto rx = dr::UdpReceiver::open(rc, &err);
  ASSERT_TRUE(rx) << err;
  auto tx = dr::UdpSender::open({0x7F000001, rx->local_port()}, &err);
  ASSERT_TRUE(tx) << err;
  const std::vector<std::uint8_t> d(1000, 7);
  std::uint64_t sent = 0;
  for (int k = 0; k < 300; ++k) sent += tx->send(d.data(), d.size()) ? 1 : 0;
  const auto noop = [](void*, std::uint32_t, std::uint16_t, const std::uint8_t*, std::size_t, std::uint64_t) {};
  while (rx->poll(50, noop, nullptr, &err) > 0) {
  }
  ASSERT_TRUE(tx->send(d.data(), d.size()));
  ++sent;
  for (int i = 0; i < 20 && rx->poll(50, noop, nullptr, &err) == 0; ++i) {
  }
  EXPECT_TRUE(err.empty()) << err;
  EXPECT_GT(rx->stats().kernel_drops, 100u);  // the buffer holds a handful of them
  EXPECT_EQ(rx->stats().datagrams + rx->stats().kernel_drops, sent);
}

TEST(UdpReceiver, FullestQueueSeenIsMeasured) {
  // 40 datagrams of 1,000 bytes queued before the first poll: the queue the first poll finds holds
  // all of them, each charged at its payload and more (the kernel's per-datagram overhead), and
  // within what the buffer granted; nothing read later raises the peak past that.
  dr::UdpReceiverConfig rc;
  rc.bind = {0x7F000001, 0};
  rc.rcvbuf_bytes = 1 << 20;
  std::string err;
  auto rx = dr::UdpReceiver::open(rc, &err);
  ASSERT_TRUE(rx) << err;
  EXPECT_EQ(rx->stats().rcvbuf_peak, 0u);
  auto tx = dr::UdpSender::open({0x7F000001, rx->local_port()}, &err);
  ASSERT_TRUE(tx) << err;
  const std::vector<std::uint8_t> d(1000, 7);
  for (int k = 0; k < 40; ++k) ASSERT_TRUE(tx->send(d.data(), d.size()));
  const auto noop = [](void*, std::uint32_t, std::uint16_t, const std::uint8_t*, std::size_t, std::uint64_t) {};
  int got = 0;
  for (int i = 0; i < 20 && got < 40; ++i) got += rx->poll(50, noop, nullptr, &err);
  ASSERT_EQ(got, 40) << err;
  EXPECT_GE(rx->stats().rcvbuf_peak, 40u * 1000u);
  EXPECT_LE(rx->stats().rcvbuf_peak, static_cast<std::uint64_t>(rx->stats().rcvbuf_granted));
  EXPECT_EQ(rx->stats().kernel_drops, 0u);
  const std::uint64_t peak = rx->stats().rcvbuf_peak;
  ASSERT_TRUE(tx->send(d.data(), d.size()));  // one alone: a smaller queue, the peak stays
  for (int i = 0; i < 20 && rx->poll(50, noop, nullptr, &err) == 0; ++i) {
  }
  EXPECT_EQ(rx->stats().rcvbuf_peak, peak);
}

TEST(UdpReceiver, EndpointsParse) {
  pr::Endpoint e;
  std::string err;
  ASSERT_TRUE(dr::parse_endpoint("127.0.0.1:2368", &e, &err));
  EXPECT_EQ(e.ip, 0x7F000001u);
  EXPECT_EQ(e.port, 2368);
  EXPECT_EQ(dr::endpoint_string(e), "127.0.0.1:2368");
  EXPECT_FALSE(dr::parse_endpoint("127.0.0.1", &e, &err));
  EXPECT_FALSE(dr::parse_endpoint("127.0.0.1:99999", &e, &err));
  EXPECT_TRUE(dr::parse_endpoint(":9000", &e, &err));
  EXPECT_EQ(e.ip, 0u);
  // Every caller (--sink, --scanner, sim --udp) takes the port as decimal digits only.
  for (const char* bad : {"127.0.0.1:047960", "127.0.0.1:+47960", "127.0.0.1: 4796", "127.0.0.1:4796 ", "127.0.0.1:0x10",
                          "127.0.0.1:", "127.0.0.1:-1", "127.0.0.1:655350"})
    EXPECT_FALSE(dr::parse_endpoint(bad, &e, &err)) << bad;
  EXPECT_NE(err.find("no sign or leading zero"), std::string::npos) << err;
  ASSERT_TRUE(dr::parse_endpoint("127.0.0.1:0", &e, &err));
  EXPECT_EQ(e.port, 0);
}

TEST(ScanlineRing, FullRingRefusesInsteadOfBlocking) {
  dr::ScanlineRing ring(4, 8);
  std::vector<Point> p(9);
  Scanline l{{}, p.data(), 8};
  for (int i = 0; i < 4; ++i) EXPECT_TRUE(ring.try_push(l));
  EXPECT_FALSE(ring.try_push(l));
  Scanline too_long{{}, p.data(), 9};
  Scanline out;
  ASSERT_TRUE(ring.front(&out));
  ring.pop();
  EXPECT_FALSE(ring.try_push(too_long));
  EXPECT_TRUE(ring.try_push(l));
  EXPECT_EQ(ring.size(), 4u);
}

// Two readers (the stage thread and the seam's): each sees every scanline, in order, and a slot is
// not reused until both have popped it: the slower reader holds the ring full.
TEST(ScanlineRing, TwoReadersEachSeeEveryLineAndTheSlowerHoldsTheSlot) {
  dr::ScanlineRing ring(4, 8, 2);
  EXPECT_EQ(ring.readers(), 2u);
  std::vector<Point> p(8);
  for (std::uint32_t i = 0; i < 4; ++i) {
    p[0].tag = i;
    Scanline l{{}, p.data(), 1 + i};
    l.header.sequence = i;
    ASSERT_TRUE(ring.try_push(l));
  }
  Scanline out;
  for (std::uint32_t i = 0; i < 4; ++i) {  // reader 0 takes all four
    ASSERT_TRUE(ring.front(&out, 0));
    EXPECT_EQ(out.header.sequence, i);
    EXPECT_EQ(out.count, 1u + i);
    EXPECT_EQ(out.points[0].tag, i);
    ring.pop(0);
  }
  EXPECT_FALSE(ring.front(&out, 0));
  EXPECT_EQ(ring.size(), 4u);  // reader 1 has read none: every slot still held
  EXPECT_EQ(ring.slowest_reader(), 1u);  // whom the full ring waits for (counted as the seam's)
  Scanline l{{}, p.data(), 1};
  l.header.sequence = 4;
  EXPECT_FALSE(ring.try_push(l));
  ASSERT_TRUE(ring.front(&out, 1));
  EXPECT_EQ(out.header.sequence, 0u);
  ring.pop(1);
  EXPECT_EQ(ring.size(), 3u);
  EXPECT_TRUE(ring.try_push(l));
  EXPECT_FALSE(ring.try_push(l));
  for (std::uint32_t i = 1; i < 5; ++i) {  // reader 1 still sees 1..3, then the new 4
    ASSERT_TRUE(ring.front(&out, 1));
    EXPECT_EQ(out.header.sequence, i);
    ring.pop(1);
  }
  EXPECT_EQ(ring.slowest_reader(), 0u);  // now reader 0 is behind (4 not taken)
  ASSERT_TRUE(ring.front(&out, 0));
  EXPECT_EQ(out.header.sequence, 4u);
  dr::ScanlineRing one(4, 8);
  EXPECT_EQ(one.slowest_reader(), 0u);
}

// The same across threads: a producer (waiting while the ring is full) and two readers at different
// paces; every scanline reaches both readers whole (its points are its sequence, not a later line's)
// and in order.
TEST(ScanlineRing, TwoReaderThreadsSeeEveryPushedLineWhole) {
  constexpr std::uint32_t kLines = 20000, kPoints = 64;
  dr::ScanlineRing ring(8, kPoints, 2);
  std::atomic<bool> done{false};
  std::vector<std::uint32_t> pushed;
  const auto reader = [&](std::size_t who, std::vector<std::uint32_t>* seen, bool* whole) {
    Scanline l;
    for (std::uint64_t k = 0;; ++k) {
      if (ring.front(&l, who)) {
        for (std::size_t i = 0; i < l.count; ++i)
          if (l.points[i].tag != l.header.sequence) *whole = false;
        if (who == 1 && (k & 63) == 0) std::this_thread::sleep_for(std::chrono::microseconds(50));  // the slower one
        seen->push_back(l.header.sequence);
        ring.pop(who);
        continue;
      }
      if (done.load()) {
        if (!ring.front(&l, who)) break;
        continue;
      }
      std::this_thread::yield();
    }
  };
  std::vector<std::uint32_t> seen0, seen1;
  bool whole0 = true, whole1 = true;
  std::thread r0(reader, 0, &seen0, &whole0), r1(reader, 1, &seen1, &whole1);
  std::vector<Point> p(kPoints);
  for (std::uint32_t s = 0; s < kLines; ++s) {
    for (auto& q : p) q.tag = s;
    Scanline l{{}, p.data(), kPoints};
    l.header.sequence = s;
    while (!ring.try_push(l)) std::this_thread::yield();  // full: the slower reader holds a slot
    pushed.push_back(s);
    if ((s & 15) == 0) std::this_thread::yield();
  }
  done = true;
  r0.join();
  r1.join();
  ASSERT_EQ(pushed.size(), kLines);
  EXPECT_EQ(seen0, pushed);
  EXPECT_EQ(seen1, pushed);
  EXPECT_TRUE(whole0);
  EXPECT_TRUE(whole1);
}
