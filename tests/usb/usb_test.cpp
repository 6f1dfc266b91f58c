// The libusb source (drivers/usb_source) against an emulated profiler (usb_emu.hpp): the real
// libusb, its usbfs backend answered by umockdev in this process. The simulator's profiles go out as
// records, several to a transfer; faults are scripted per transfer.
#include <gtest/gtest.h>
#include <chrono>

#include <cstring>
#include <memory>
#include <vector>

#include "seamstream/core/arena.hpp"
#include "seamstream/host/sim_wire.hpp"
#include "seamstream/proto/in/ingest.hpp"
#include "seamstream/proto/in/reassembler.hpp"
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
    r.records = usbemu::sim_records(30.0f, &r.wire);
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
  EXPECT_EQ(dev.disconnect_claims, 1);  // claimed with a bound kernel driver detached first (auto-detach)
  src.reset();  // every transfer in flight is cancelled and reaped before anything is freed
  EXPECT_TRUE(dev.stopped);
  EXPECT_TRUE(dev.flying.empty());
}

namespace {
// One fault script against the whole scan: what arrived, and the source's counters.
struct Outcome {
  Got got;
  dr::UsbStats st;
  int clear_halts = 0, discards = 0;
  int end = 0;
  std::string err;
};
Outcome run_with(std::vector<usbemu::Fault> faults, std::size_t chunk = 0) {
  usbemu::Device dev;
  dev.stream = scan().records;
  dev.faults = std::move(faults);
  dev.chunk = chunk;
  dev.plug();
  Outcome r;
  auto src = dr::UsbSource::open(config(dev), &r.err);
  EXPECT_TRUE(src) << r.err;
  if (!src) return r;
  const std::size_t want = scan().wire.dgs.size();
  // Until everything came, or no record came for 50 polls (the lost ones are not coming).
  for (int idle = 0; idle < 50 && r.got.payloads.size() < want;) {
    const std::size_t before = r.got.payloads.size();
    if ((r.end = src->poll(10, &Got::on, &r.got, &r.err)) < 0) break;
    idle = r.got.payloads.size() == before ? idle + 1 : 0;
  }
  r.st = src->stats();
  src.reset();
  r.clear_halts = dev.clear_halts;
  r.discards = dev.discards;
  EXPECT_TRUE(r.st.balanced()) << "bytes " << r.st.bytes << " pushed " << r.st.stream.bytes << " dropped " << r.st.bytes_dropped
                               << " in records " << r.st.record_bytes << " skipped " << r.st.stream.bytes_skipped << " held "
                               << r.st.bytes_held;
  EXPECT_TRUE(dev.flying.empty() && dev.held.empty());  // nothing left in flight after the source is gone
  return r;
}
using F = usbemu::Fault;
}  // namespace

TEST(Usb, AStallIsClearedAndNothingIsLost) {
  const Outcome r = run_with({F::kNone, F::kNone, F::kNone, F::kStall}, 4096);
  EXPECT_EQ(r.got.payloads.size(), scan().wire.dgs.size()) << r.err;
  EXPECT_EQ(r.st.stalls, 1u);
  EXPECT_EQ(r.clear_halts, 1);
  EXPECT_EQ(r.st.stream.records_lost, 0u);
}

TEST(Usb, ZeroLengthPacketsAndTimeoutsAreCountedAndNothingIsLost) {
  const Outcome r = run_with({F::kNone, F::kZeroLength, F::kZeroLength, F::kTimeout, F::kNone}, 4096);
  EXPECT_EQ(r.got.payloads.size(), scan().wire.dgs.size()) << r.err;
  EXPECT_EQ(r.st.zero_length, 2u);
  EXPECT_GE(r.st.timeouts, 1u);
  EXPECT_GE(r.discards, 1);  // libusb cancelled the held transfer at its timeout
  EXPECT_EQ(r.st.stream.records_lost + r.st.stream.resyncs, 0u);
}

TEST(Usb, ASourceGivesUpOnlyAfterThatManyFailuresInARow) {
  // 25 empty transfers, each followed by one with data: more failures than give_up_after (20), but
  // never 20 in a row, so the stream goes on and nothing is lost.
  std::vector<F> alternate;
  for (int k = 0; k < 25; ++k) alternate.insert(alternate.end(), {F::kZeroLength, F::kNone});
  const Outcome r = run_with(alternate, 4096);
  EXPECT_GE(r.end, 0) << r.err;
  EXPECT_EQ(r.got.payloads.size(), scan().wire.dgs.size()) << r.err;
  EXPECT_EQ(r.st.zero_length, 25u);
  // A device that only ever answers with empty transfers: the 20th in a row ends the stream, saying why.
  const Outcome dead = run_with(std::vector<F>(1000, F::kZeroLength), 4096);
  EXPECT_LT(dead.end, 0);
  EXPECT_TRUE(dead.got.payloads.empty());
  EXPECT_NE(dead.err.find(" transfers in a row brought no data"), std::string::npos) << dead.err;
  EXPECT_NE(dead.err.find("giving up"), std::string::npos) << dead.err;
}

TEST(Usb, AnOverflowOrATruncatedTransferLosesOnlyItsRecordsAndSaysHowMany) {
  for (const F f : {F::kOverflow, F::kTruncate}) {
    const Outcome r = run_with({F::kNone, F::kNone, F::kNone, F::kNone, F::kNone, f}, 4096);
    const std::size_t total = scan().wire.dgs.size();
    EXPECT_LT(r.got.payloads.size(), total);
    EXPECT_EQ(r.got.payloads.size() + r.st.stream.records_lost, total) << static_cast<int>(f);  // every record accounted for
    EXPECT_GE(r.st.stream.resyncs, 1u);
    if (f == F::kOverflow) EXPECT_EQ(r.st.overflows, 1u);
    for (std::size_t k = 0; k < r.got.payloads.size(); ++k) {  // the ones delivered are the device's, whole
      const ss::SimDatagram& d = scan().wire.dgs[r.got.seqs[k]];
      ASSERT_EQ(r.got.payloads[k].size(), d.len);
      ASSERT_EQ(std::memcmp(r.got.payloads[k].data(), scan().wire.bytes.data() + d.off, d.len), 0);
    }
  }
}

TEST(Usb, ADeviceThatGoesAwayEndsTheStreamClearly) {
  usbemu::Device dev;
  dev.stream = scan().records;
  dev.faults = {F::kNone, F::kNone, F::kGone};
  dev.chunk = 4096;
  dev.plug();
  dr::UsbSourceConfig c = config(dev);
  c.reconnect = false;
  std::string err;
  auto src = dr::UsbSource::open(c, &err);
  ASSERT_TRUE(src) << err;
  Got g;
  const int r = drain(*src, g, scan().wire.dgs.size(), &err);
  EXPECT_EQ(r, -1);
  EXPECT_NE(err.find("unplugged"), std::string::npos) << err;
  EXPECT_LT(g.payloads.size(), scan().wire.dgs.size());
  src.reset();  // returns: no hang, nothing freed in flight (ASan would say)
}

namespace {
// The device streams two transfers of 4,096 bytes (the second 8,192 bytes end inside a record),
// goes away at the third, and stays away for 20 polls of the source.
struct Unplugged {
  usbemu::Device dev;  // outlives the source
  std::unique_ptr<dr::UsbSource> src;
  Got g;
  std::string err;
  void stream_then_unplug() {
    dev.stream = scan().records;
    dev.faults = {F::kNone, F::kNone, F::kGone};
    dev.chunk = 4096;
    dev.plug();
    src = dr::UsbSource::open(config(dev), &err);
    ASSERT_TRUE(src) << err;
    for (int i = 0; i < 50; ++i) ASSERT_GE(src->poll(10, &Got::on, &g, &err), 0) << err;
    dev.unplug();
    for (int i = 0; i < 20; ++i) ASSERT_GE(src->poll(10, &Got::on, &g, &err), 0) << err;
  }
};
}  // namespace

TEST(Usb, TheSameDeviceComingBackIsAttachedAgain) {
  Unplugged u;
  ASSERT_NO_FATAL_FAILURE(u.stream_then_unplug());
  const std::size_t before = u.g.payloads.size();
  EXPECT_LT(before, scan().wire.dgs.size());
  u.dev.faults.clear();
  u.dev.plug();  // back, with the rest of the scan
  drain(*u.src, u.g, scan().wire.dgs.size(), &u.err);
  EXPECT_EQ(u.src->stats().reconnects, 1u) << u.src->waiting();
  EXPECT_GT(u.g.payloads.size(), before);
  EXPECT_EQ(u.g.seqs.back(), scan().wire.dgs.size() - 1);  // to the end of the scan
}

TEST(Usb, AReplugThatRestartsTheStreamAtARecordLosesOnlyTheRecordItCut) {
  // A real profiler that comes back after a power cycle starts at a record, not where its bytes
  // stopped. The record cut by the unplug is gone and counted; what follows parses at once, with
  // no resynchronisation (the half record from before must not be glued to the new stream).
  Unplugged u;
  ASSERT_NO_FATAL_FAILURE(u.stream_then_unplug());
  const std::size_t before = u.g.payloads.size();
  std::size_t next = 0, boundary = 0;  // the first record starting at or after the cut, and its offset
  {
    const std::lock_guard<std::mutex> l(u.dev.mu);
    while (next < scan().wire.dgs.size() && boundary < u.dev.at)
      boundary += pr::usb::kHeader + scan().wire.dgs[next++].len + pr::usb::kTrailer;
    ASSERT_GT(boundary, u.dev.at);  // the unplug cut a record
    u.dev.at = boundary;
  }
  ASSERT_EQ(before, next - 1);  // every record before the cut one came
  u.dev.faults.clear();
  u.dev.plug();
  drain(*u.src, u.g, scan().wire.dgs.size() - 1, &u.err);
  EXPECT_EQ(u.src->stats().reconnects, 1u) << u.src->waiting();
  ASSERT_EQ(u.g.payloads.size(), scan().wire.dgs.size() - 1) << u.err;
  for (std::size_t k = before; k < u.g.payloads.size(); ++k) EXPECT_EQ(u.g.seqs[k], k + 1);  // from the one after the cut
  EXPECT_EQ(u.src->stats().stream.resyncs + u.src->stats().stream.crc_errors, 0u);
  EXPECT_EQ(u.src->stats().stream.records_lost, 1u);  // the cut one
}

TEST(Usb, ADeviceWithoutTheEndpointOrWithGarbageIsRefusedByName) {
  {
    usbemu::Device dev;
    dev.bulk_endpoint = false;
    dev.plug();
    std::string err;
    EXPECT_FALSE(dr::UsbSource::open(config(dev), &err));
    EXPECT_NE(err.find("no bulk IN endpoint"), std::string::npos) << err;
  }
  {
    usbemu::Device dev;
    dev.garbage_info = true;
    dev.plug();
    std::string err;
    EXPECT_FALSE(dr::UsbSource::open(config(dev), &err));
    EXPECT_NE(err.find("not a seamstream description"), std::string::npos) << err;
  }
  usbemu::Device dev;
  dev.plug();
  dr::UsbSourceConfig c = config(dev);
  c.serial = "SS-9999";
  std::string err;
  EXPECT_FALSE(dr::UsbSource::open(c, &err));
  EXPECT_NE(err.find("no device with serial SS-9999"), std::string::npos) << err;
}

TEST(Usb, StoppingWithTransfersInFlightReturns) {
  usbemu::Device dev;  // no data: every transfer stays in flight
  dev.plug();
  std::string err;
  auto src = dr::UsbSource::open(config(dev), &err);
  ASSERT_TRUE(src) << err;
  Got g;
  EXPECT_EQ(src->poll(20, &Got::on, &g, &err), 0);
  EXPECT_EQ(dev.flying.size(), src->transfers());
  src.reset();
  EXPECT_TRUE(dev.flying.empty());
  EXPECT_EQ(dev.discards, 20);
}

namespace {
// The reduced cloud of a datagram stream through the UDP path's ingest, reassembly and core.
struct Core {
  std::vector<unsigned char> mem, rmem;
  ss::Simplifier* s = nullptr;
  pr::Reassembler* re = nullptr;
  std::unique_ptr<pr::Ingest> ingest;
  std::vector<ss::Point> out;
  Core() {
    ss::Config cfg;
    cfg.target_keep = 0.15f;
    ss::Budget bud;
    mem.resize(ss::Simplifier::required_bytes(cfg, bud) + 64);
    ss::Status st;
    s = ss::Simplifier::create(cfg, bud, ss::align_up(mem.data(), 64), mem.size() - 64,
                               [](void* c, const ss::Point* p, std::size_t n, const ss::CellInfo&) {
                                 auto* v = static_cast<std::vector<ss::Point>*>(c);
                                 v->insert(v->end(), p, p + n);
                               },
                               &out, &st);
    pr::ReassemblyConfig rc;
    rmem.resize(pr::Reassembler::required_bytes(rc) + 16);
    re = pr::Reassembler::create(rc, ss::align_up(rmem.data(), 16), rmem.size() - 16,
                                 [](void* c, const ss::Scanline& l) { (void)static_cast<ss::Simplifier*>(c)->push(l); }, s);
    ingest = std::make_unique<pr::Ingest>(re, pr::Endpoint{});
  }
  void datagram(const std::uint8_t* d, std::size_t n) { ingest->datagram(0x7F000001, 47000, d, n, 0); }
  void finish() {
    ingest->flush();
    (void)s->flush();
  }
};
}  // namespace

TEST(Usb, TheSimulatorsScanThroughTheDeviceGivesTheUdpPathsCloudBitForBit) {
  Core via_udp;
  for (const ss::SimDatagram& d : scan().wire.dgs) via_udp.datagram(scan().wire.bytes.data() + d.off, d.len);
  via_udp.finish();
  usbemu::Device dev;
  dev.stream = scan().records;
  dev.chunk = 3000;  // records cut across transfers
  dev.plug();
  std::string err;
  auto src = dr::UsbSource::open(config(dev), &err);
  ASSERT_TRUE(src) << err;
  Core via_usb;
  std::size_t n = 0;
  for (int i = 0; i < 2000 && n < scan().wire.dgs.size(); ++i) {
    struct C {
      Core* core;
      std::size_t* n;
    } c{&via_usb, &n};
    ASSERT_GE(src->poll(10, [](void* x, const pr::usb::RecordHeader&, const std::uint8_t* p, std::size_t len) {
      auto* cc = static_cast<C*>(x);
      cc->core->datagram(p, len);
      ++*cc->n;
    }, &c, &err), 0) << err;
  }
  via_usb.finish();
  ASSERT_GT(via_udp.out.size(), 1000u);
  ASSERT_EQ(via_usb.out.size(), via_udp.out.size());
  EXPECT_EQ(std::memcmp(via_usb.out.data(), via_udp.out.data(), via_udp.out.size() * sizeof(ss::Point)), 0);
}

TEST(Usb, AHaltedEndpointLosesNothingEvenWithBytesInTheStallingTransfer) {
  // The endpoint halts a third of the way into a transfer and stays halted (every transfer in
  // flight fails, no bytes) until CLEAR_HALT. The stalling transfer's bytes count: nothing lost,
  // in any of eight runs (one run in about eight lost a profile before they were kept).
  for (int run = 0; run < 8; ++run) {
    const Outcome r = run_with({F::kNone, F::kNone, F::kNone, F::kHalt}, 4096);
    ASSERT_EQ(r.got.payloads.size(), scan().wire.dgs.size()) << "run " << run << ": " << r.err;
    EXPECT_GE(r.st.stalls, 1u);
    EXPECT_GE(r.clear_halts, 1);
    EXPECT_EQ(r.st.stream.records_lost + r.st.stream.resyncs, 0u) << "run " << run;
  }
}

TEST(Usb, TimeoutsOfAPausedLineDoNotEndTheStream) {
  // The scan, then 1.5 s of nothing with 50 ms transfer timeouts and give-up after 5 failures: the
  // pause times out every transfer many times over and the stream goes on.
  usbemu::Device dev;
  dev.stream = scan().records;
  dev.chunk = 4096;
  dev.plug();
  dr::UsbSourceConfig c = config(dev);
  c.timeout_ms = 50;
  c.give_up_after = 5;
  std::string err;
  auto src = dr::UsbSource::open(c, &err);
  ASSERT_TRUE(src) << err;
  Got g;
  for (const auto t0 = std::chrono::steady_clock::now(); std::chrono::steady_clock::now() - t0 < std::chrono::milliseconds(1500);)
    ASSERT_GE(src->poll(10, &Got::on, &g, &err), 0) << err << " after " << src->stats().timeouts << " timeouts";
  EXPECT_EQ(g.payloads.size(), scan().wire.dgs.size());
  EXPECT_GT(src->stats().timeouts, 5u);
  EXPECT_TRUE(src->stats().balanced());
  EXPECT_EQ(src->stats().bytes_held, 0u);
}

TEST(Usb, ADeviceGoneForGoodIsSaidCountedAndGivenUp) {
  usbemu::Device dev;
  dev.stream = scan().records;
  dev.faults = {F::kNone, F::kGone};
  dev.chunk = 4096;
  dev.plug();
  dr::UsbSourceConfig c = config(dev);
  c.reconnect_give_up_ms = 600;
  std::vector<std::string> said;
  c.say = [](void* ctx, const std::string& l) { static_cast<std::vector<std::string>*>(ctx)->push_back(l); };
  c.say_ctx = &said;
  std::string err;
  auto src = dr::UsbSource::open(c, &err);
  ASSERT_TRUE(src) << err;
  dev.unplug();
  Got g;
  const auto t0 = std::chrono::steady_clock::now();
  int r = 0;
  for (int i = 0; i < 500 && (r = src->poll(10, &Got::on, &g, &err)) >= 0; ++i) {
  }
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_EQ(r, -1);
  EXPECT_GT(s, 0.5);
  EXPECT_LT(s, 3.0);
  EXPECT_NE(err.find("did not come back within 600 ms"), std::string::npos) << err;
  const dr::UsbStats st = src->stats();
  EXPECT_EQ(st.gone, 1u);
  EXPECT_EQ(st.reconnect_give_ups, 1u);
  EXPECT_EQ(src->waiting(), err);
  ASSERT_FALSE(said.empty());
  EXPECT_NE(said[0].find("went away"), std::string::npos) << said[0];
  EXPECT_TRUE(st.balanced());
}

TEST(Usb, UsbListNamesADeviceWithoutTheEndpointAsUnusable) {
  usbemu::Device dev;
  dev.bulk_endpoint = false;
  dev.plug();
  std::string err;
  const auto list = dr::usb_list(dev.vid, dev.pid, &err);
  EXPECT_TRUE(err.empty()) << err;
  ASSERT_EQ(list.size(), 1u) << "a device of the VID:PID asked for, without the endpoint, must be listed";
  EXPECT_FALSE(list[0].described);
  EXPECT_EQ(list[0].vid, dev.vid);
  EXPECT_NE(list[0].why.find("no bulk IN endpoint"), std::string::npos) << list[0].why;
}

TEST(Usb, UsbListNamesADeviceThatIsNotAProfilerAsNotOne) {
  usbemu::Device dev;
  dev.garbage_info = true;
  dev.plug();
  std::string err;
  const auto list = dr::usb_list(dev.vid, dev.pid, &err);
  ASSERT_EQ(list.size(), 1u) << err;
  EXPECT_FALSE(list[0].described);
  EXPECT_NE(list[0].why.find("not a seamstream description"), std::string::npos) << list[0].why;
  usbemu::Device good;
  good.plug();
}
