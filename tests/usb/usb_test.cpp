// The libusb source (drivers/usb_source) against an emulated profiler (usb_emu.hpp): the real
// libusb, its usbfs backend answered by umockdev in this process. The simulator's profiles go out as
// records, several to a transfer; faults are scripted per transfer.
#include <gtest/gtest.h>

#include <memory>
#include <vector>

#include "seamstream/host/sim_wire.hpp"
#include "seamstream/proto/ingest.hpp"
#include "seamstream/proto/reassembler.hpp"
#include "seamstream/simplifier.hpp"
#include "usb_emu.hpp"

namespace dr = seamstream::drivers;
namespace pr = seamstream::proto;
namespace ss = seamstream;

namespace {

// The simulator's scan (short) as SSPF datagrams, and as the device's record stream.
struct Scan {
  ss::SimWire wire;
  std::vector<std::uint8_t> records;
};
const Scan& scan() {
  static Scan s = [] {
    Scan r;
    ss::SimConfig sc;
    sc.length_mm = 30.0f;
    pr::ProfileHeader h;
    h.encoding = pr::Encoding::kXyzMicrometre;
    r.wire = ss::sim_datagrams(sc, h, pr::kMaxDatagram);
    std::vector<std::uint8_t> rec(pr::usb::kMaxRecord);
    std::uint32_t k = 0;
    for (const ss::SimDatagram& d : r.wire.dgs) {
      pr::usb::RecordHeader rh;
      rh.sequence = k;
      rh.trigger = k;
      rh.encoder = static_cast<std::int32_t>(d.travel_um / 5);
      ++k;
      const std::size_t n = pr::usb::encode_record(rh, r.wire.bytes.data() + d.off, d.len, rec.data(), rec.size());
      r.records.insert(r.records.end(), rec.begin(), rec.begin() + static_cast<std::ptrdiff_t>(n));
    }
    return r;
  }();
  return s;
}

struct Got {
  std::vector<std::vector<std::uint8_t>> payloads;
  std::vector<std::uint32_t> seqs;
  static void on(void* c, const pr::usb::RecordHeader& h, const std::uint8_t* p, std::size_t n) {
    auto* g = static_cast<Got*>(c);
    g->payloads.emplace_back(p, p + n);
    g->seqs.push_back(h.sequence);
  }
};

dr::UsbSourceConfig config(const usbemu::Device& d) {
  dr::UsbSourceConfig c;
  c.vid = d.vid;
  c.pid = d.pid;
  c.timeout_ms = 100;
  c.give_up_after = 20;
  return c;
}

// Polls until `want` records came, the stream ended, or 20 s passed; returns poll's last result.
int drain(dr::UsbSource& s, Got& g, std::size_t want, std::string* err) {
  int r = 0;
  for (int i = 0; i < 2000 && g.payloads.size() < want; ++i)
    if ((r = s.poll(10, &Got::on, &g, err)) < 0) break;
  return r;
}

}  // namespace

TEST(Usb, TheProfilesArriveThroughTheTransferPool) {
  usbemu::Device dev;
  dev.stream = scan().records;
  dev.plug();
  std::string err;
  auto src = dr::UsbSource::open(config(dev), &err);
  ASSERT_TRUE(src) << err;
  EXPECT_EQ(src->info().serial, "SS-0001");
  EXPECT_EQ(src->info().points_per_profile, 800);
  EXPECT_EQ(src->info().max_packet, 512);
  // 10 ms of 1,496-byte profiles at 1 kHz is 14,960 bytes: 30 packets of 512 (15,360); 200 ms: 20 of them.
  EXPECT_EQ(src->transfer_bytes(), 15360u);
  EXPECT_EQ(src->transfers(), 20u);
  EXPECT_EQ(src->transfer_bytes() % 512, 0u);
  Got g;
  drain(*src, g, scan().wire.dgs.size(), &err);
  ASSERT_EQ(g.payloads.size(), scan().wire.dgs.size()) << err;
  for (std::size_t k = 0; k < g.payloads.size(); ++k) {
    const ss::SimDatagram& d = scan().wire.dgs[k];
    ASSERT_EQ(g.payloads[k], std::vector<std::uint8_t>(scan().wire.bytes.begin() + static_cast<std::ptrdiff_t>(d.off),
                                                       scan().wire.bytes.begin() + static_cast<std::ptrdiff_t>(d.off + d.len)));
  }
  const dr::UsbStats st = src->stats();
  EXPECT_EQ(st.bytes, scan().records.size());
  EXPECT_EQ(st.stream.resyncs + st.stream.crc_errors + st.stream.records_lost, 0u);
  EXPECT_TRUE(dev.started);
  src.reset();  // every transfer in flight is cancelled and reaped before anything is freed
  EXPECT_TRUE(dev.stopped);
  EXPECT_TRUE(dev.flying.empty());
}
