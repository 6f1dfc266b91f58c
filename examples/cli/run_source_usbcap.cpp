// The usbcap: source of `seamstream run` (run_sources.hpp).
#include "run_sources.hpp"
#include "seamstream/drivers/usbmon_io.hpp"

namespace cli {

namespace {

// A USB packet dump (record --source usb:, or tcpdump -i usbmonN): the bulk IN transfers' bytes
// through the deframer and the same ingest as a live USB profiler, paced at --speed.
nlohmann::json replay_usbcap(const RunOptions& o, const std::string& file, Reassembly& r, LivePipeline& pl) {
  pr::Reassembler* re = pr::Reassembler::create(
      r.cfg, ss::align_up(r.mem.data(), 16), r.mem.size() - 16,
      [](void* c, const ss::Scanline& l) { static_cast<LivePipeline*>(c)->push(l); }, &pl);
  pr::Ingest ingest(re, r.scanner);
  struct Ctx {
    pr::Ingest* ingest;
    LivePipeline* pl;
    double speed;
    std::uint64_t first = 0, t0 = 0, now = 0;
  } ctx{&ingest, &pl, o.speed, 0, mono_ns()};
  pr::usb::Deframer deframer([](void* c, const pr::usb::RecordHeader&, const std::uint8_t* d, std::size_t n) {
    auto* x = static_cast<Ctx*>(c);
    x->ingest->datagram(0, 0, d, n, x->now);
    x->ingest->tick(x->now);
  }, &ctx);
  struct Both {
    Ctx* ctx;
    pr::usb::Deframer* d;
  } both{&ctx, &deframer};
  dr::UsbmonReadStats st;
  std::string err;
  if (!dr::read_usbmon(file, [](void* c, const dr::UsbmonEvent& e) {
        auto* b = static_cast<Both*>(c);
        if (g_stop) return;
        if (b->ctx->first == 0) b->ctx->first = e.ts_ns;
        if (b->ctx->speed > 0)
          wait_until(b->ctx->t0 + static_cast<std::uint64_t>(static_cast<double>(e.ts_ns - b->ctx->first) / b->ctx->speed));
        b->ctx->now = e.ts_ns;
        b->d->push(e.data, e.len);
      }, &both, &st, &err))
    die(err, 1);
  if (pl.failed) die(pl.err, 1);
  ingest.flush();
  const auto& ds = deframer.stats();
  if (ds.records_lost + ds.resyncs != 0)
    std::fprintf(stderr, "seamstream: warning: usbcap: %llu records lost, %llu resynchronisations in the capture\n",
                 static_cast<unsigned long long>(ds.records_lost), static_cast<unsigned long long>(ds.resyncs));
  warn_transport_loss("usbcap:" + file, ingest.stats(), ingest.reassembly());
  nlohmann::json extra = driver_json(ingest.stats(), ingest.reassembly());
  extra["usbcap"] = {{"frames", st.frames}, {"bulk_in", st.bulk_in}, {"other", st.other}, {"short_frames", st.short_frames},
                     {"records", ds.records}, {"resyncs", ds.resyncs}, {"crc_errors", ds.crc_errors},
                     {"records_lost", ds.records_lost}, {"bytes_skipped", ds.bytes_skipped}};
  return extra;
}

}  // namespace

extern const SourceAdapter kUsbcapSource{"usbcap:", "usbcap:FILE", [](const std::string& spec, const SourceContext& c) {
  return replay_usbcap(c.o, spec, c.r, c.pl);
}};

}  // namespace cli
