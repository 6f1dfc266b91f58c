// The usb: source of `seamstream run` (run_sources.hpp).
#include "run_sources.hpp"
#include "seamstream/drivers/usb_source.hpp"

namespace cli {

namespace {


// A USB profiler (docs/usb_protocol.md): records' datagrams into the same ingest as UDP's.
nlohmann::json receive_usb(const RunOptions& o, const std::string& spec, Reassembly& r, LivePipeline& pl) {
  std::string err;
  auto src = dr::UsbSource::open(usb_config(spec), &err);
  if (!src) die(err, 1);
  const dr::UsbDeviceInfo& in = src->info();
  std::fprintf(stderr, "seamstream: receiving on usb:%04x:%04x (bus %u device %u, serial %s, %u transfers of %zu bytes in flight)\n",
               in.vid, in.pid, in.bus, in.address, in.serial.c_str(), src->transfers(), src->transfer_bytes());
  std::uint64_t cpu = 0;
  nlohmann::json extra = receive_threaded(o, "usb:" + spec, r, pl, [&](pr::Ingest& ingest, std::string* end) {
    return src->poll(20, [](void* c, const pr::usb::RecordHeader&, const std::uint8_t* d, std::size_t len) {
      // The wall clock, as the UDP receiver's kernel timestamps and the ingest's tick are.
      timespec rt{};
      clock_gettime(CLOCK_REALTIME, &rt);
      static_cast<pr::Ingest*>(c)->datagram(0, 0, d, len, static_cast<std::uint64_t>(rt.tv_sec) * 1000000000ull +
                                                             static_cast<std::uint64_t>(rt.tv_nsec));
    }, &ingest, end);
  }, &cpu);
  const dr::UsbStats st = src->stats();
  extra["usb"] = {{"transfers", st.transfers}, {"bytes", st.bytes}, {"zero_length", st.zero_length}, {"timeouts", st.timeouts},
                  {"stalls", st.stalls}, {"overflows", st.overflows}, {"errors", st.errors}, {"resubmits", st.resubmits},
                  {"reconnects", st.reconnects}, {"records", st.stream.records}, {"resyncs", st.stream.resyncs},
                  {"crc_errors", st.stream.crc_errors}, {"records_lost", st.stream.records_lost},
                  {"bytes_skipped", st.stream.bytes_skipped}, {"pool_bytes", src->pool_bytes()}, {"gone", st.gone},
                  {"reconnect_give_ups", st.reconnect_give_ups}, {"bytes_dropped", st.bytes_dropped}, {"record_bytes", st.record_bytes},
                  {"bytes_held", st.bytes_held}, {"ended", src->waiting()}, {"balanced", st.balanced()}};
  if (st.stream.records_lost + st.stream.resyncs + st.overflows + st.bytes_dropped + st.bytes_held != 0)
    std::fprintf(stderr, "seamstream: warning: usb: %llu records lost, %llu resynchronisations, %llu overflows, %llu bytes dropped, "
                 "%llu bytes of an unfinished record held at the end\n",
                 static_cast<unsigned long long>(st.stream.records_lost), static_cast<unsigned long long>(st.stream.resyncs),
                 static_cast<unsigned long long>(st.overflows), static_cast<unsigned long long>(st.bytes_dropped),
                 static_cast<unsigned long long>(st.bytes_held));
  return extra;
}

}  // namespace

extern const SourceAdapter kUsbSource{"usb:", "usb:VID:PID", [](const std::string& spec, const SourceContext& c) {
  return receive_usb(c.o, spec, c.r, c.pl);
}};

}  // namespace cli
