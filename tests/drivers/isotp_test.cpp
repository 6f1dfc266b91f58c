// ISO-TP over SocketCAN frames: sender and receiver run over socketpair(AF_UNIX, SOCK_SEQPACKET)
// carrying the kernel's struct can_frame / canfd_frame, with lost frames, wrong sequence numbers,
// WAIT storms and overflow. Where the kernel has AF_CAN and a vcan0, a real ISO-TP exchange runs over it; elsewhere it skips, saying which.
#include <gtest/gtest.h>
#include <sys/socket.h>
#include <cerrno>
#include <unistd.h>

#include <cstring>
#include <fstream>
#include <map>
#include <regex>
#include <string>
#include <linux/can.h>
#include <vector>

#include "seamstream/drivers/can_link.hpp"
#include "seamstream/drivers/socketcan.hpp"
#include "seamstream/proto/out/isotp.hpp"
#include "seamstream/proto/out/link.hpp"

namespace pi = seamstream::proto::isotp;
namespace dr = seamstream::drivers;

namespace {

struct Link {
  std::unique_ptr<dr::CanSocket> a, b;  // a: sender's end, b: receiver's end
  explicit Link(bool fd) {
    int sv[2];
    EXPECT_EQ(socketpair(AF_UNIX, SOCK_SEQPACKET, 0, sv), 0);
    a = dr::CanSocket::adopt(sv[0], fd);
    b = dr::CanSocket::adopt(sv[1], fd);
  }
};

struct Rig {
  pi::Config cfg;
  Link link;
  pi::Sender tx;
  pi::Receiver rx;
  std::vector<std::uint8_t> buf;
  std::vector<std::vector<std::uint8_t>> got;
  std::vector<pi::CanFrame> wire;       // every data frame the sender put on the bus
  struct Event {
    std::uint64_t t;
    bool flow;  // a flow control frame (receiver -> sender); else a data frame
    pi::CanFrame f;
  };
  std::vector<Event> events;             // both directions, in the order and at the time they were sent
  int drop_cf = -1;                      // consecutive frame index to lose on the way
  int corrupt_sn = -1;                   // consecutive frame index whose SN is damaged
  int cf_seen = 0;
  std::uint64_t now = 0;

  explicit Rig(pi::Config c, std::size_t cap = 1 << 20) : cfg(c), link(c.fd), buf(cap) {
    tx.init(cfg, [](void* x, const pi::CanFrame& f) {
      auto* r = static_cast<Rig*>(x);
      if (!r->link.a->write(f)) return false;  // refused (the socket is full): sent again later
      r->events.push_back({r->now, false, f});
      return true;
    }, this);
    pi::Config rc = cfg;
    std::swap(rc.tx_id, rc.rx_id);
    rx.init(rc, buf.data(), buf.size(), [](void* x, const pi::CanFrame& f) {
      auto* r = static_cast<Rig*>(x);
      if (!r->link.b->write(f)) return false;
      r->events.push_back({r->now, true, f});
      return true;
    }, this,
            [](void* x, const std::uint8_t* m, std::size_t n) { static_cast<Rig*>(x)->got.emplace_back(m, m + n); }, this);
  }
  // Moves frames both ways until nothing moves; the clock advances 1 ms a round.
  void run(int rounds = 100000) {
    for (int i = 0; i < rounds; ++i) {
      tx.poll(now);
      rx.poll(now);
      bool moved = false;
      pi::CanFrame f;
      while (link.b->read(&f, 0)) {  // sender -> receiver
        moved = true;
        wire.push_back(f);
        if ((f.data[0] >> 4) == 2) {
          const int k = cf_seen++;
          if (k == drop_cf) continue;
          if (k == corrupt_sn) f.data[0] = static_cast<std::uint8_t>(0x20 | ((f.data[0] + 3) & 0x0F));
        }
        rx.on_frame(f, now);
      }
      while (link.a->read(&f, 0)) {  // receiver -> sender (flow control)
        moved = true;
        tx.on_frame(f, now);
      }
      if (!moved && !tx.busy()) break;
      now += 1000;
    }
  }
};

std::vector<std::uint8_t> message(std::size_t n) {
  std::vector<std::uint8_t> m(n);
  for (std::size_t i = 0; i < n; ++i) m[i] = static_cast<std::uint8_t>(i * 31 + 7);
  return m;
}

pi::Config classic() { return pi::link_config(false); }
pi::Config canfd() { return pi::link_config(true); }

}  // namespace

TEST(IsoTp, ClassicFramesAreLaidOutAsLinuxSendsThem) {
  Rig r(classic());
  const auto m = message(19);
  ASSERT_TRUE(r.tx.send(m.data(), m.size(), 0));
  r.run();
  ASSERT_EQ(r.got.size(), 1u);
  EXPECT_EQ(r.got[0], m);
  ASSERT_EQ(r.wire.size(), 3u);  // FF (6 bytes) + CF (7) + CF (6, padded)
  const std::uint8_t ff[8] = {0x10, 19, m[0], m[1], m[2], m[3], m[4], m[5]};
  EXPECT_EQ(std::memcmp(r.wire[0].data, ff, 8), 0);
  EXPECT_EQ(r.wire[0].len, 8);
  EXPECT_EQ(r.wire[1].data[0], 0x21);
  EXPECT_EQ(r.wire[2].data[0], 0x22);
  EXPECT_EQ(r.wire[2].len, 8);  // padded
  EXPECT_EQ(r.wire[2].data[7], 0xCC);
  EXPECT_EQ(r.wire[0].id, 0x6A0u);
}

TEST(IsoTp, SingleFramesClassicAndFd) {
  Rig r(classic());
  const auto m = message(7);
  ASSERT_TRUE(r.tx.send(m.data(), m.size(), 0));
  r.run();
  ASSERT_EQ(r.wire.size(), 1u);
  EXPECT_EQ(r.wire[0].data[0], 0x07);
  Rig f(canfd());
  const auto big = message(62);
  ASSERT_TRUE(f.tx.send(big.data(), big.size(), 0));
  f.run();
  ASSERT_EQ(f.wire.size(), 1u);
  EXPECT_EQ(f.wire[0].data[0], 0x00);  // SF_DL escape
  EXPECT_EQ(f.wire[0].data[1], 62);
  EXPECT_EQ(f.wire[0].len, 64);
  EXPECT_TRUE(f.wire[0].fd);
  EXPECT_TRUE(f.wire[0].brs);
  ASSERT_EQ(f.got.size(), 1u);
  EXPECT_EQ(f.got[0], big);
}

TEST(IsoTp, CanFdMultiFrameWithValidLengths) {
  Rig r(canfd());
  const auto m = message(100);
  ASSERT_TRUE(r.tx.send(m.data(), m.size(), 0));
  r.run();
  ASSERT_EQ(r.got.size(), 1u);
  EXPECT_EQ(r.got[0], m);
  ASSERT_EQ(r.wire.size(), 2u);
  EXPECT_EQ(r.wire[0].len, 64);  // FF: 2 + 62 bytes
  EXPECT_EQ(r.wire[1].len, 48);  // CF: 1 + 38 bytes, padded to the next CAN FD length
  EXPECT_EQ(r.wire[1].data[39], 0xCC);
}

TEST(IsoTp, LengthEscapeOver4095Bytes) {
  for (pi::Config c : {classic(), canfd()}) {
    Rig r(c);
    const auto m = message(70000);
    ASSERT_TRUE(r.tx.send(m.data(), m.size(), 0));
    r.run();
    ASSERT_EQ(r.got.size(), 1u);
    EXPECT_EQ(r.got[0], m);
    EXPECT_EQ(r.wire[0].data[0], 0x10);
    EXPECT_EQ(r.wire[0].data[1], 0x00);
    EXPECT_EQ((r.wire[0].data[2] << 24) | (r.wire[0].data[3] << 16) | (r.wire[0].data[4] << 8) | r.wire[0].data[5], 70000);
    EXPECT_EQ(r.tx.stats().messages, 1u);
  }
}

TEST(IsoTp, BlockSizeAndStminAreHonoured) {
  pi::Config c = classic();
  c.block_size = 4;
  c.stmin = 5;  // 5 ms between consecutive frames
  Rig r(c);
  const auto m = message(200);
  ASSERT_TRUE(r.tx.send(m.data(), m.size(), 0));
  r.run();
  ASSERT_EQ(r.got.size(), 1u) << "rx wrong_sn " << r.rx.stats().wrong_sn << " timeouts " << r.rx.stats().timeouts
                              << " unexpected " << r.rx.stats().unexpected << " fc " << r.rx.stats().fc_sent
                              << " tx timeouts " << r.tx.stats().timeouts << " cts " << r.tx.stats().fc_cts << " frames "
                              << r.tx.stats().frames << " busy " << r.tx.busy();
  EXPECT_EQ(r.got[0], m);
  // 200 bytes: FF (6) + 28 CF; a flow control frame every 4 CF, plus the first.
  EXPECT_EQ(r.rx.stats().fc_sent, 1u + (28 - 1) / 4);
  // STmin spaces the consecutive frames inside each block of 4 (7 blocks x 3 gaps x 5 ms); the first
  // frame of a block follows its flow control frame at once.
  EXPECT_GE(r.now, 7u * 3u * 5000u);
}

TEST(IsoTp, LostFrameAndWrongSequenceNumberAbortTheMessage) {
  {
    Rig r(classic());
    r.drop_cf = 3;
    const auto m = message(100);
    ASSERT_TRUE(r.tx.send(m.data(), m.size(), 0));
    r.run();
    EXPECT_TRUE(r.got.empty());
    EXPECT_EQ(r.rx.stats().wrong_sn, 1u);
  }
  {
    Rig r(classic());
    r.corrupt_sn = 1;
    const auto m = message(100);
    ASSERT_TRUE(r.tx.send(m.data(), m.size(), 0));
    r.run();
    EXPECT_TRUE(r.got.empty());
    EXPECT_EQ(r.rx.stats().wrong_sn, 1u);
    // The link recovers: the next message goes through.
    ASSERT_TRUE(r.tx.send(m.data(), m.size(), r.now));
    r.corrupt_sn = -1;
    r.run();
    ASSERT_EQ(r.got.size(), 1u);
  }
}

TEST(IsoTp, OverflowIsRefusedByFlowControl) {
  Rig r(classic(), 64);  // the receiver holds 64 bytes at most
  const auto m = message(500);
  ASSERT_TRUE(r.tx.send(m.data(), m.size(), 0));
  r.run();
  EXPECT_TRUE(r.got.empty());
  EXPECT_EQ(r.rx.stats().overflows, 1u);
  EXPECT_EQ(r.tx.stats().fc_overflow, 1u);
  EXPECT_TRUE(r.tx.failed());
  EXPECT_FALSE(r.tx.busy());
}

TEST(IsoTp, WaitStormAndTimeouts) {
  // A receiver that answers WAIT forever: the sender gives up after max_wft.
  pi::Config c = classic();
  c.max_wft = 5;
  Link link(false);
  pi::Sender tx;
  tx.init(c, [](void* x, const pi::CanFrame& f) { return static_cast<dr::CanSocket*>(x)->write(f); }, link.a.get());
  const auto m = message(50);
  ASSERT_TRUE(tx.send(m.data(), m.size(), 0));
  pi::CanFrame wait;
  wait.id = c.rx_id;
  wait.len = 8;
  wait.data[0] = 0x31;
  for (int i = 0; i < 10 && tx.busy(); ++i) tx.on_frame(wait, static_cast<std::uint64_t>(i) * 1000);
  EXPECT_EQ(tx.stats().wait_storms, 1u);
  EXPECT_TRUE(tx.failed());
  // Nobody answers at all: N_Bs.
  ASSERT_TRUE(tx.send(m.data(), m.size(), 0));
  tx.poll(500000);
  EXPECT_TRUE(tx.busy());
  tx.poll(1000001);
  EXPECT_FALSE(tx.busy());
  EXPECT_EQ(tx.stats().timeouts, 1u);
  // A receiver whose sender stops after the first frame: N_Cr.
  Rig r(classic());
  pi::CanFrame ff;
  ff.id = r.cfg.tx_id;
  ff.len = 8;
  ff.data[0] = 0x10;
  ff.data[1] = 40;
  r.rx.on_frame(ff, 0);
  r.rx.poll(2000000);
  EXPECT_EQ(r.rx.stats().timeouts, 1u);
}

TEST(IsoTp, FullTransmitQueueIsCountedAndSurvived) {
  // Fill the socketpair until it refuses: the sender counts the refusals and retries.
  Rig r(classic());
  pi::CanFrame junk;
  junk.id = 0x123;
  junk.len = 8;
  int stuffed = 0;
  while (r.link.a->write(junk) && stuffed < 100000) ++stuffed;
  EXPECT_GT(r.link.a->stats().tx_refused, 0u);
  const auto m = message(300);
  EXPECT_FALSE(r.tx.send(m.data(), m.size(), 0));  // the first frame cannot go: refused, not lost
  EXPECT_GT(r.tx.stats().tx_refused, 0u);
  pi::CanFrame f;
  while (r.link.b->read(&f, 0)) {
  }  // the bus drains
  ASSERT_TRUE(r.tx.send(m.data(), m.size(), 0));
  r.run();
  ASSERT_EQ(r.got.size(), 1u);
  EXPECT_EQ(r.got[0], m);
}

TEST(IsoTp, KernelFrameStructsKeepTheirSizes) {
  EXPECT_EQ(sizeof(can_frame), 16u);
  EXPECT_EQ(sizeof(canfd_frame), 72u);
  EXPECT_EQ(pi::fd_length(9), 12);
  EXPECT_EQ(pi::fd_length(33), 48);
  EXPECT_EQ(pi::fd_length(65), 64);
}

TEST(IsoTp, TheSocketWritesAndReadsLinuxFramesWithTheirIdFlags) {
  // linux/can.h: can_id bit 31 (0x80000000) marks a 29-bit id, bit 29 (0x20000000) an error frame;
  // a classic frame is 16 bytes (CAN_MTU), an FD frame 72 (CANFD_MTU) with bit 0 of its flags the
  // bit-rate switch. The values are the kernel's documented ones, written out here.
  int sv[2];
  ASSERT_EQ(socketpair(AF_UNIX, SOCK_SEQPACKET, 0, sv), 0);
  auto s = dr::CanSocket::adopt(sv[0], true);
  const int peer = sv[1];
  std::uint8_t raw[80];
  pi::CanFrame f;
  f.id = 0x18DAF110;  // needs 29 bits
  f.len = 8;
  for (int i = 0; i < 8; ++i) f.data[i] = static_cast<std::uint8_t>(0xA0 + i);
  ASSERT_TRUE(s->write(f));
  ASSERT_EQ(::read(peer, raw, sizeof raw), 16);
  std::uint32_t id;
  std::memcpy(&id, raw, 4);
  EXPECT_EQ(id, 0x80000000u | 0x18DAF110u);
  EXPECT_EQ(raw[4], 8);
  EXPECT_EQ(raw[8], 0xA0);
  EXPECT_EQ(raw[15], 0xA7);
  f.id = 0x6A0;  // 11 bits: no flag
  ASSERT_TRUE(s->write(f));
  ASSERT_EQ(::read(peer, raw, sizeof raw), 16);
  std::memcpy(&id, raw, 4);
  EXPECT_EQ(id, 0x6A0u);
  f.fd = f.brs = true;
  f.len = 64;
  ASSERT_TRUE(s->write(f));
  ASSERT_EQ(::read(peer, raw, sizeof raw), 72);
  EXPECT_EQ(raw[4], 64);
  EXPECT_EQ(raw[5] & 0x01, 0x01);  // CANFD_BRS
  f.brs = false;
  ASSERT_TRUE(s->write(f));
  ASSERT_EQ(::read(peer, raw, sizeof raw), 72);
  EXPECT_EQ(raw[5] & 0x01, 0x00);
  // And back: a 29-bit id loses its flag, an 11-bit one stays as it is, an error frame is counted.
  std::memset(raw, 0, sizeof raw);
  id = 0x80000000u | 0x12345u;
  std::memcpy(raw, &id, 4);
  raw[4] = 3;
  raw[8] = 0x55;
  ASSERT_EQ(::write(peer, raw, 16), 16);
  id = 0x20000000u | 0x40u;  // an error frame: bus off (CAN_ERR_BUSOFF)
  std::memcpy(raw, &id, 4);
  ASSERT_EQ(::write(peer, raw, 16), 16);
  id = 0x123u;
  std::memcpy(raw, &id, 4);
  ASSERT_EQ(::write(peer, raw, 16), 16);
  pi::CanFrame g;
  ASSERT_TRUE(s->read(&g, 100));
  EXPECT_EQ(g.id, 0x12345u);
  EXPECT_EQ(g.len, 3);
  EXPECT_EQ(g.data[0], 0x55);
  EXPECT_FALSE(g.fd);
  ASSERT_TRUE(s->read(&g, 100));  // the error frame is skipped, and counted
  EXPECT_EQ(g.id, 0x123u);
  EXPECT_EQ(s->stats().error_frames, 1u);
  EXPECT_EQ(s->stats().bus_off, 1u);
  ::close(peer);
}

// A real ISO-TP exchange over the kernel's SocketCAN where the machine has it: two raw sockets on
// vcan0, the scanner side's IsoTpTransport sending a 300-byte message (first frame, flow control,
// consecutive frames) and the robot side's IsoTpMessageReceiver taking it whole. Skips, with the
// reason, only where the kernel has no AF_CAN or there is no vcan0; once both exist, any socket
// error fails the test.
TEST(IsoTp, RealAfCanSocketCarriesAMessage) {
  const int probe = ::socket(PF_CAN, SOCK_RAW, CAN_RAW);
  if (probe < 0 && errno == EAFNOSUPPORT) GTEST_SKIP() << "this kernel has no AF_CAN (SocketCAN): no real CAN exchange here";
  ASSERT_GE(probe, 0) << "socket(PF_CAN): " << std::strerror(errno);
  ::close(probe);
  if (!std::ifstream("/sys/class/net/vcan0/ifindex"))
    GTEST_SKIP() << "AF_CAN is here but no vcan0 (ip link add dev vcan0 type vcan && ip link set up vcan0)";
  std::string err;
  auto a = dr::CanSocket::open("vcan0", false, &err);
  ASSERT_TRUE(a) << err;
  auto b = dr::CanSocket::open("vcan0", false, &err);
  ASSERT_TRUE(b) << err;
  const pi::Config cfg = classic();
  pi::Config rc = cfg;
  std::swap(rc.tx_id, rc.rx_id);
  std::vector<std::vector<std::uint8_t>> got;
  dr::IsoTpTransport tx(std::move(a), cfg);
  dr::IsoTpMessageReceiver rx(std::move(b), rc, 4096, [](void* x, const std::uint8_t* m, std::size_t n) {
    static_cast<std::vector<std::vector<std::uint8_t>>*>(x)->emplace_back(m, m + n);
  }, &got);
  const auto m = message(300);
  ASSERT_TRUE(tx.send(m.data(), m.size()));
  for (int i = 0; i < 2000 && got.empty(); ++i) {
    tx.service();
    rx.poll(1);
  }
  ASSERT_EQ(got.size(), 1u) << "sent " << tx.can().tx << " frames, refused " << tx.can().tx_refused
                            << "; received " << rx.can().rx;
  EXPECT_EQ(got[0], m);
  EXPECT_EQ(tx.can().tx_refused, 0u);
}

// The sender's own behaviour on the wire (a sender that ignored the block size or STmin passed
// every test before): it stops after each block and waits for the receiver's flow control, and
// spaces its consecutive frames by at least STmin.
TEST(IsoTp, TheSenderWaitsForFlowControlAfterEachBlockAndKeepsSTmin) {
  for (const std::uint8_t bs : {std::uint8_t{1}, std::uint8_t{4}, std::uint8_t{7}}) {
    pi::Config c = classic();
    c.block_size = bs;  // the receiver asks for it in its flow control
    Rig r(c);
    const auto m = message(200);  // FF (6 bytes) + 28 CF (7 each, 194 bytes)
    ASSERT_TRUE(r.tx.send(m.data(), m.size(), 0));
    r.run();
    ASSERT_EQ(r.got.size(), 1u);
    EXPECT_EQ(r.got[0], m);
    int since_fc = -1, blocks = 0, cfs = 0;  // -1: before the first flow control
    for (const auto& e : r.events) {
      const int pci = e.f.data[0] >> 4;
      if (e.flow) {
        ASSERT_EQ(pci, 3);
        EXPECT_EQ(e.f.data[1], bs);
        EXPECT_EQ(e.f.id, pi::kFlowId);
        // A flow control comes only when the sender waits for one: after the FF, or a full block.
        EXPECT_TRUE(since_fc == -1 ? cfs == 0 : since_fc == bs) << "bs " << int(bs) << ": flow control after " << since_fc;
        since_fc = 0;
        ++blocks;
      } else if (pci == 2) {
        ASSERT_GE(since_fc, 0) << "a consecutive frame before any flow control";
        ++since_fc;
        ++cfs;
        EXPECT_LE(since_fc, bs) << "bs " << int(bs) << ": " << since_fc << " consecutive frames in one block";
      }
    }
    EXPECT_EQ(cfs, 28);
    EXPECT_EQ(blocks, (28 + bs - 1) / bs);  // 28 CFs in blocks of bs, one flow control each
    EXPECT_EQ(r.tx.stats().fc_cts, static_cast<std::uint64_t>(blocks));
  }
  for (const std::uint8_t stmin_ms : {std::uint8_t{2}, std::uint8_t{5}, std::uint8_t{20}}) {
    pi::Config c = classic();
    c.stmin = stmin_ms;
    Rig r(c);
    const auto m = message(60);  // FF + 8 CF
    ASSERT_TRUE(r.tx.send(m.data(), m.size(), 0));
    r.run();
    ASSERT_EQ(r.got.size(), 1u);
    std::uint64_t last = 0;
    int cfs = 0;
    for (const auto& e : r.events) {
      if (e.flow || (e.f.data[0] >> 4) != 2) continue;
      if (cfs++ > 0) {
        EXPECT_GE(e.t - last, stmin_ms * 1000u) << "STmin " << int(stmin_ms) << " ms, CF " << cfs;
      }
      last = e.t;
    }
    EXPECT_EQ(cfs, 8);
  }
}

// STmin's encodings, from ISO 15765-2's table for the flow control's third byte: 0x00-0x7F are
// milliseconds, 0xF1-0xF9 are 100-900 microseconds, and every other value is reserved, which a sender
// must read as the longest, 127 ms. The sender is driven alone on a 10 us clock with a flow control
// made by hand, so each gap between its consecutive frames is STmin to within the clock's step (the
// rig above moves 1 ms a round, too coarse for the microsecond range).
TEST(IsoTp, TheSenderReadsEverySTminEncodingAsTheStandardDefinesIt) {
  struct Case {
    std::uint8_t raw;
    std::uint64_t us;
  };
  const Case cases[] = {{0x00, 0},      {0x01, 1000},   {0x7F, 127000}, {0xF1, 100},    {0xF5, 500},
                        {0xF9, 900},    {0x80, 127000}, {0xF0, 127000}, {0xFA, 127000}, {0xFF, 127000}};
  constexpr std::uint64_t kStep = 10;
  for (const Case& k : cases) {
    const pi::Config c = classic();
    struct Sent {
      const std::uint64_t* now;
      std::vector<std::uint64_t> cf_at;
    };
    std::uint64_t now = 0;
    Sent sent{&now, {}};
    pi::Sender tx;
    tx.init(c, [](void* x, const pi::CanFrame& f) {
      auto* s = static_cast<Sent*>(x);
      if ((f.data[0] >> 4) == 2) s->cf_at.push_back(*s->now);
      return true;
    }, &sent);
    const auto m = message(60);  // FF (6 bytes) + 8 CF
    ASSERT_TRUE(tx.send(m.data(), m.size(), now));
    pi::CanFrame fc;
    fc.id = c.rx_id;
    fc.len = 3;
    fc.data[0] = 0x30;  // flow control, clear to send
    fc.data[1] = 0;     // no further flow control
    fc.data[2] = k.raw;
    tx.on_frame(fc, now);
    while (tx.busy() && now < 2000000) {
      now += kStep;
      tx.poll(now);
    }
    ASSERT_EQ(sent.cf_at.size(), 8u) << "STmin byte 0x" << std::hex << int(k.raw);
    for (std::size_t i = 1; i < sent.cf_at.size(); ++i) {
      const std::uint64_t gap = sent.cf_at[i] - sent.cf_at[i - 1];
      EXPECT_GE(gap, k.us) << "STmin byte 0x" << std::hex << int(k.raw) << std::dec << ", CF " << i;
      EXPECT_LE(gap, k.us + kStep) << "STmin byte 0x" << std::hex << int(k.raw) << std::dec << ", CF " << i;
    }
  }
}

namespace {
// A signal of the DBC, Motorola (big endian) bit numbering: start is the MSB's bit, byte * 8 + bit.
struct DbcSignal {
  int start = -1, length = 0;
  std::uint64_t decode(const std::uint8_t* d) const {  // the DBC rule, written from the format's description
    std::uint64_t v = 0;
    int pos = start;
    for (int i = 0; i < length; ++i) {
      v = (v << 1) | ((d[pos / 8] >> (pos % 8)) & 1u);
      pos = pos % 8 == 0 ? (pos / 8 + 1) * 8 + 7 : pos - 1;
    }
    return v;
  }
};
struct Dbc {
  std::map<std::string, std::uint32_t> id;                       // message name -> id
  std::map<std::string, std::map<std::string, DbcSignal>> sig;   // message name -> signal -> position
};
Dbc read_dbc(const std::string& path) {
  Dbc d;
  std::ifstream in(path);
  std::string line, msg;
  const std::regex bo(R"(^BO_ (\d+) (\w+):)"), sg(R"(^ SG_ (\w+) [^:]*: (\d+)\|(\d+)@0\+)");
  std::smatch m;
  while (std::getline(in, line)) {
    if (std::regex_search(line, m, bo)) {
      msg = m[2];
      d.id[msg] = static_cast<std::uint32_t>(std::stoul(m[1]));
    } else if (std::regex_search(line, m, sg)) {
      d.sig[msg][m[1]] = DbcSignal{std::stoi(m[2]), std::stoi(m[3])};
    }
  }
  return d;
}
}  // namespace

// The DBC an integrator loads describes what the library sends: ids, PCI, lengths (the 32-bit
// first-frame escape and the CAN FD single-frame escape included), sequence numbers and flow
// control, decoded here from the DBC's own bit positions.
TEST(IsoTp, TheDbcDescribesTheFramesOnTheWire) {
  const Dbc dbc = read_dbc(std::string(SEAMSTREAM_SOURCE_DIR) + "/docs/integrators/seamstream.dbc");
  ASSERT_EQ(dbc.id.size(), 4u);
  EXPECT_EQ(dbc.id.at("SEAMSTREAM_TP_DATA"), pi::kDataId);
  EXPECT_EQ(dbc.id.at("SEAMSTREAM_TP_FLOW"), pi::kFlowId);
  EXPECT_EQ(dbc.id.at("SEAMSTREAM_TP_DATA_FD"), pi::kDataIdFd);
  EXPECT_EQ(dbc.id.at("SEAMSTREAM_TP_FLOW_FD"), pi::kFlowIdFd);
  for (const bool fd : {false, true}) {
    const auto& data = dbc.sig.at(fd ? "SEAMSTREAM_TP_DATA_FD" : "SEAMSTREAM_TP_DATA");
    const auto& flow = dbc.sig.at(fd ? "SEAMSTREAM_TP_FLOW_FD" : "SEAMSTREAM_TP_FLOW");
    for (const std::size_t n : {std::size_t{5}, std::size_t{40}, std::size_t{300}, std::size_t{5000}}) {
      pi::Config c = pi::link_config(fd);
      c.block_size = 8;
      c.stmin = 1;
      Rig r(c);
      const auto m = message(n);
      ASSERT_TRUE(r.tx.send(m.data(), m.size(), 0));
      r.run();
      ASSERT_EQ(r.got.size(), 1u) << n;
      const pi::CanFrame& first = r.wire.at(0);
      EXPECT_EQ(first.id, fd ? dbc.id.at("SEAMSTREAM_TP_DATA_FD") : dbc.id.at("SEAMSTREAM_TP_DATA"));
      const std::uint64_t pci = data.at("PCI_Type").decode(first.data);
      if (n <= (fd ? 62u : 7u)) {
        EXPECT_EQ(pci, 0u);
        const std::uint64_t sf = data.at("SF_DL").decode(first.data);
        EXPECT_EQ(sf ? sf : data.at("SF_DL_Escaped").decode(first.data), n) << fd << " " << n;
        if (n > 7) {
          EXPECT_EQ(sf, 0u);  // the FD escape
        }
        continue;
      }
      EXPECT_EQ(pci, 1u);
      const std::uint64_t ff = data.at("FF_DL").decode(first.data);
      EXPECT_EQ(ff ? ff : data.at("FF_DL_Escaped").decode(first.data), n) << fd << " " << n;
      EXPECT_EQ(ff == 0, n > 4095);
      std::uint64_t sn = 0;
      for (const auto& e : r.events) {
        if (e.flow) {
          EXPECT_EQ(e.f.id, fd ? dbc.id.at("SEAMSTREAM_TP_FLOW_FD") : dbc.id.at("SEAMSTREAM_TP_FLOW"));
          EXPECT_EQ(flow.at("PCI_Type").decode(e.f.data), 3u);
          EXPECT_EQ(flow.at("FC_FlowStatus").decode(e.f.data), 0u);
          EXPECT_EQ(flow.at("FC_BlockSize").decode(e.f.data), 8u);
          EXPECT_EQ(flow.at("FC_STmin").decode(e.f.data), 1u);
        } else if (data.at("PCI_Type").decode(e.f.data) == 2) {
          EXPECT_EQ(data.at("CF_SN").decode(e.f.data), (++sn) % 16);
        }
      }
    }
  }
}

// The CAN bit model of link budgets, against figures worked out by hand from ISO 11898-1's field
// layout: a worst-case stuffed 8-byte classic frame is the textbook 135 bit times, an empty one 55.
TEST(CanBits, FrameBitsMatchTheFieldLayoutByHand) {
  pi::CanFrame f;
  f.len = 8;
  EXPECT_EQ(pi::frame_bits(f), 135u);  // 34 + 64 = 98 stuffed bits, 24 stuff, 13 trailing
  f.len = 0;
  EXPECT_EQ(pi::frame_bits(f), 55u);   // 34 + 8 stuff + 13
  f.fd = true;
  f.len = 8;
  EXPECT_EQ(pi::frame_bits(f), 147u);  // 86 + 21 stuff; 4 + 17 CRC + 6 fixed stuff; 13
  f.len = 20;
  EXPECT_EQ(pi::frame_bits(f), 272u);  // 182 + 45; 4 + 21 + 7; 13
  f.len = 64;
  EXPECT_EQ(pi::frame_bits(f), 712u);  // 534 + 133; 4 + 21 + 7; 13
}

// The wire model bench-link and the link controller use (proto::isotp_wire_bytes) against the
// frames the ISO-TP engine really sends and receives, flow control included.
TEST(CanBits, TheWireModelCountsTheFramesTheEngineSends) {
  for (const bool fd : {false, true})
    for (const std::uint8_t bs : {std::uint8_t{0}, std::uint8_t{8}})
      for (const std::size_t n : {std::size_t{3}, std::size_t{7}, std::size_t{40}, std::size_t{100}, std::size_t{1024},
                                  std::size_t{5000}}) {
        pi::Config c = pi::link_config(fd);
        c.block_size = bs;
        Rig r(c);
        const auto m = message(n);
        ASSERT_TRUE(r.tx.send(m.data(), m.size(), 0));
        r.run();
        ASSERT_EQ(r.got.size(), 1u);
        std::uint64_t bits = 0;
        for (const auto& e : r.events) bits += pi::frame_bits(e.f);
        EXPECT_DOUBLE_EQ(seamstream::proto::isotp_wire_bytes(n, fd ? 64 : 8, bs), static_cast<double>(bits) / 8.0)
            << (fd ? "fd" : "classic") << " bs " << int(bs) << " len " << n;
      }
  // By hand, classic 1024 bytes: a first frame (6 bytes) and 146 consecutive frames (7 each), all
  // padded to 8, plus one flow control: 148 frames of 135 bits.
  EXPECT_DOUBLE_EQ(seamstream::proto::isotp_wire_bytes(1024, 8), 148.0 * 135.0 / 8.0);
}

// The link controller: in steady state it asks for the keep rate that spends the budget's headroom
// (budget x 0.85 / (input points a second x bytes a point)), and a backlog is paid back within a
// quarter second.
TEST(LinkControl, SteadyStateAndBacklogByHand) {
  seamstream::proto::LinkController ctl(400000.0);  // bytes a second
  EXPECT_FLOAT_EQ(ctl.target(), 0.01f);             // nothing measured yet: start low
  for (std::uint64_t t = 0; t <= 2000000000ull; t += 1000000ull) {
    ctl.input(1000, t);          // 1 M points a second
    ctl.output(4000, 1000);      // 4 bytes a point
  }
  EXPECT_NEAR(ctl.input_points_per_s(), 1e6, 1e6 * 0.03);
  EXPECT_NEAR(ctl.bytes_per_point(), 4.0, 1e-9);
  EXPECT_NEAR(ctl.target(), 0.85 * 400000.0 / (1e6 * 4.0), 0.003);  // 0.085
  ctl.backlog(50000);  // 50 kB queued: 200 kB/s of the 340 go to paying it back
  EXPECT_NEAR(ctl.target(), (0.85 * 400000.0 - 4.0 * 50000.0) / (1e6 * 4.0), 0.003);  // 0.035
  ctl.backlog(1000000);  // more than the link can pay back: the floor, never zero or negative
  EXPECT_GT(ctl.target(), 0.0f);
  EXPECT_LT(ctl.target(), 1e-5f);
  seamstream::proto::LinkController wide(1e12);  // a link far faster than the input: keep all
  wide.input(1000, 0);
  wide.input(1000, 100000000ull);
  EXPECT_FLOAT_EQ(wide.target(), 1.0f);
  EXPECT_FLOAT_EQ(seamstream::proto::LinkController(0).target(), 0.0f);  // no budget: no control
}
