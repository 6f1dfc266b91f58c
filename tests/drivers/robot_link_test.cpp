// The scanner-to-robot link end to end below the CLI: encoder -> bounded sink -> transport
// (ISO-TP over a SOCK_SEQPACKET socketpair standing in for SocketCAN, or UDP on loopback) ->
// receiver -> decoder, with authentication; and a link that is down.
#include <gtest/gtest.h>
#include <linux/can.h>
#include <linux/can/error.h>
#include <sys/socket.h>
#include <unistd.h>

#include <thread>
#include <cstring>
#include <vector>

#include "seamstream/drivers/auth.hpp"
#include "seamstream/drivers/can_link.hpp"
#include "seamstream/drivers/frame_sink.hpp"
#include "seamstream/drivers/udp.hpp"
#include "seamstream/proto/out/frame.hpp"
#include "seamstream/core/rng.hpp"

namespace dr = seamstream::drivers;
namespace fr = seamstream::proto::frame;
namespace pi = seamstream::proto::isotp;
using seamstream::Point;
using seamstream::PointClass;

namespace {

std::vector<Point> cell(int c) {
  seamstream::Rng r(static_cast<std::uint64_t>(c));
  std::vector<Point> v;
  for (int i = 0; i < 20; ++i)
    v.push_back({0.4f * static_cast<float>(c) + r.uniform(), r.uniform() * 2, r.uniform(), 0, 0});
  return v;
}

struct Robot {
  fr::Receiver rx;
  std::size_t points = 0;
  explicit Robot(const fr::Mac* mac) {
    rx.init(mac, [](void* c, const fr::FrameHeader&, const Point*, std::size_t n, PointClass) { *static_cast<std::size_t*>(c) += n; },
            &points);
  }
  static void on_message(void* c, const std::uint8_t* m, std::size_t n) { (void)static_cast<Robot*>(c)->rx.receive(m, n); }
};

}  // namespace

TEST(RobotLink, AuthenticatedFramesOverIsoTpOnACanSocketpair) {
  for (bool fd : {false, true}) {
    int sv[2];
    ASSERT_EQ(socketpair(AF_UNIX, SOCK_SEQPACKET, 0, sv), 0);
    pi::Config c;
    c.tx_id = 0x6A0;
    c.rx_id = 0x6A1;
    c.fd = fd;
    c.tx_dl = fd ? 64 : 8;
    std::uint8_t k[32] = {1, 2, 3};
    auto key = dr::Key::from_bytes(k);
    dr::IsoTpTransport tx(dr::CanSocket::adopt(sv[0], fd), c);
    pi::Config rc = c;
    std::swap(rc.tx_id, rc.rx_id);
    Robot robot(&key->mac());
    dr::IsoTpMessageReceiver rx(dr::CanSocket::adopt(sv[1], fd), rc, 1 << 16, &Robot::on_message, &robot);
    dr::FrameSink sink(&tx, 16, 1024);
    fr::EncoderConfig ec;
    ec.max_frame_bytes = 1024;
    ec.mac = &key->mac();
    fr::Encoder enc;
    ASSERT_TRUE(enc.init(ec, [](void* s, const std::uint8_t* f, std::size_t n) { static_cast<dr::FrameSink*>(s)->offer(f, n, 0); },
                         &sink));
    std::size_t sent = 0;
    for (int i = 0; i < 60; ++i) {
      const auto v = cell(i);
      enc.add_cell(v.data(), v.size(), PointClass::kSteep, 0, 0);
      sent += v.size();
      // The two ends run in turn, as two tasks would.
      for (int k2 = 0; k2 < 5; ++k2) {
        rx.poll(0);
        sink.pump(0);
      }
    }
    enc.flush();
    for (int i = 0; i < 2000 && (sink.queued() || tx.busy()); ++i) {
      rx.poll(0);
      sink.pump(0);
    }
    rx.poll(0);
    EXPECT_EQ(sink.stats().dropped, 0u);
    EXPECT_EQ(robot.rx.stats().accepted, enc.stats().frames) << (fd ? "CAN FD" : "classic CAN");
    EXPECT_EQ(robot.points, sent);
    EXPECT_EQ(robot.rx.stats().forged + robot.rx.stats().bad_crc, 0u);
    EXPECT_GT(tx.isotp().frames, enc.stats().frames);  // multi-frame messages
  }
}

TEST(RobotLink, LinkDownDropsTheOldestAndNeverBlocks) {
  // A UDP sink to a port nobody listens on: sends fail (ECONNREFUSED), the queue keeps the newest.
  dr::UdpReceiverConfig rc;
  rc.bind = {0x7F000001, 0};
  std::string err;
  auto probe = dr::UdpReceiver::open(rc, &err);
  ASSERT_TRUE(probe);
  const std::uint16_t port = probe->local_port();
  probe.reset();  // now closed: nothing listens there
  struct Udp : dr::FrameTransport {
    std::unique_ptr<dr::UdpSender> s;
    bool send(const std::uint8_t* f, std::size_t n) override { return s->send(f, n); }
  } udp;
  udp.s = dr::UdpSender::open({0x7F000001, port}, &err);
  ASSERT_TRUE(udp.s) << err;
  dr::FrameSink sink(&udp, 8, 1400);
  std::vector<std::uint8_t> frame(200, 7);
  const auto t0 = std::chrono::steady_clock::now();
  // On loopback the port-unreachable answer is queued on the socket within the send itself, so the
  // next send reports it: no waiting needed.
  for (int i = 0; i < 100; ++i) sink.offer(frame.data(), frame.size(), 0);
  udp.s->settle();
  const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_LT(ms, 2000.0);  // never waited on the link
  EXPECT_GT(udp.s->refused(), 0u);  // the ICMP port-unreachable came back as ECONNREFUSED, counted
  EXPECT_GT(udp.s->peer_refused(), 0u);  // and as frames the peer refused (lost)
  EXPECT_GT(sink.stats().retried, 0u);
  EXPECT_LE(sink.queued(), 8u);
  EXPECT_EQ(sink.stats().frames_offered, sink.stats().frames_sent + sink.stats().dropped + sink.queued());
  // A link that stays down: everything but the newest 8 frames is dropped, and counted.
  struct Down : dr::FrameTransport {
    bool send(const std::uint8_t*, std::size_t) override { return false; }
  } down;
  dr::FrameSink dead(&down, 8, 1400);
  for (int i = 0; i < 100; ++i) dead.offer(frame.data(), frame.size(), 0);
  EXPECT_EQ(dead.stats().dropped, 92u);
  EXPECT_EQ(dead.queued(), 8u);
  EXPECT_EQ(dead.stats().frames_sent, 0u);
}

TEST(RobotLink, BudgetHoldsInEveryOneSecondWindow) {
  struct Null : dr::FrameTransport {
    bool send(const std::uint8_t*, std::size_t) override { return true; }
  } null;
  dr::FrameSink sink(&null, 16, 1400, 10000.0);  // 10 kB/s, a 16-frame queue
  std::vector<std::uint8_t> frame(1000, 1);
  for (std::uint64_t t = 0; t < 5000000000ull; t += 10000000ull) sink.offer(frame.data(), frame.size(), t);  // 100 kB/s offered
  EXPECT_LE(sink.limiter().peak_window_bytes(), 10000u);
  EXPECT_GE(sink.stats().frames_sent, 40u);  // ~10 a second for 5 s
  EXPECT_GT(sink.stats().dropped, 0u);
}

TEST(RobotLink, BusOffErrorFramesAreCountedAndSurvived) {
  int sv[2];
  ASSERT_EQ(socketpair(AF_UNIX, SOCK_SEQPACKET, 0, sv), 0);
  auto rx = dr::CanSocket::adopt(sv[0], false);
  // What the kernel delivers with CAN_RAW_ERR_FILTER set: an error frame with CAN_ERR_BUSOFF.
  can_frame err{};
  err.can_id = CAN_ERR_FLAG | CAN_ERR_BUSOFF;
  err.len = 8;
  ASSERT_EQ(::write(sv[1], &err, sizeof err), static_cast<ssize_t>(sizeof err));
  can_frame ok{};
  ok.can_id = 0x6A1;
  ok.len = 3;
  ok.data[0] = 0x30;
  ASSERT_EQ(::write(sv[1], &ok, sizeof ok), static_cast<ssize_t>(sizeof ok));
  pi::CanFrame f;
  ASSERT_TRUE(rx->read(&f, 100));  // the error frame is counted, the next real frame returned
  EXPECT_EQ(f.id, 0x6A1u);
  EXPECT_EQ(rx->stats().bus_off, 1u);
  EXPECT_EQ(rx->stats().error_frames, 1u);
  ::close(sv[1]);
}

TEST(RobotLink, UrgentFramesGoBeforeQueuedCloudFrames) {
  struct Log : dr::FrameTransport {
    std::vector<std::uint8_t> first_bytes;
    bool send(const std::uint8_t* f, std::size_t) override {
      first_bytes.push_back(f[0]);
      return true;
    }
  } log;
  // 100 bytes a second: one 100-byte frame goes, the rest wait for the budget.
  dr::FrameSink sink(&log, 16, 100, 100.0);
  std::uint8_t cloud[100], seam[100];
  std::memset(cloud, 'c', sizeof cloud);
  std::memset(seam, 's', sizeof seam);
  const std::uint64_t s = 1000000000ull;
  for (int i = 0; i < 5; ++i) sink.offer(cloud, sizeof cloud, 0);
  sink.offer(seam, sizeof seam, 0, true);
  ASSERT_EQ(log.first_bytes.size(), 1u);  // the first cloud frame, within the budget
  for (int t = 1; t <= 6; ++t) sink.pump(static_cast<std::uint64_t>(t) * s + 1);
  ASSERT_EQ(log.first_bytes.size(), 6u);
  EXPECT_EQ(log.first_bytes[1], 's');  // the seam frame overtook the four waiting cloud frames
  for (std::size_t i = 2; i < 6; ++i) EXPECT_EQ(log.first_bytes[i], 'c');
  EXPECT_EQ(sink.stats().urgent_sent, 1u);
}
