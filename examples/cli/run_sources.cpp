// The registry of run's sources and the receiving thread the live ones share (run_sources.hpp).
#include "run_sources.hpp"

namespace cli {

namespace {

#define SEAMSTREAM_SOURCE_ADDRESS(name) &name,
const SourceAdapter* const kRunSources[] = {SEAMSTREAM_RUN_SOURCES(SEAMSTREAM_SOURCE_ADDRESS)};
#undef SEAMSTREAM_SOURCE_ADDRESS

}  // namespace

const SourceAdapter* find_source(const std::string& spec) {
  for (const SourceAdapter* s : kRunSources)
    if (spec.rfind(s->prefix, 0) == 0) return s;
  return nullptr;
}

std::string source_forms() {
  std::string forms;
  for (const SourceAdapter* s : kRunSources) forms += std::string(forms.empty() ? "" : ", ") + s->form;
  return forms;
}

nlohmann::json receive_threaded(const RunOptions& o, const std::string& source, Reassembly& r, LivePipeline& pl,
                                const ReceivePoll& poll, std::uint64_t* rx_cpu_ns) {
  std::size_t slots = 1;
  while (slots < static_cast<std::size_t>(o.ring)) slots <<= 1;
  // With the seam (not in pipe: no --sink) a thread of its own reads the ring beside this one: the
  // seam stage and the reduction each take a profile once, in input order, and neither waits for
  // the other but through the ring (a slot is free when both have read it).
  const bool seam_thread = pl.seam_stage != nullptr &&
                           (o.seam_thread == "on" || (o.seam_thread == "auto" && std::thread::hardware_concurrency() >= 4));
  dr::ScanlineRing ring(slots, static_cast<std::size_t>(o.ring_points), seam_thread ? 2 : 1);
  pl.seam_elsewhere = seam_thread;
  struct RxCtx {
    dr::ScanlineRing* ring;
    std::size_t ring_points;
    std::uint64_t ring_full = 0, ring_full_points = 0, too_long = 0, too_long_points = 0;
    std::uint64_t ring_full_seam = 0;  // of ring_full: the seam's thread was the reader behind
  } rxc{&ring, static_cast<std::size_t>(o.ring_points)};
  pr::Reassembler* re = pr::Reassembler::create(
      r.cfg, ss::align_up(r.mem.data(), 16), r.mem.size() - 16,
      [](void* c, const ss::Scanline& l) {
        auto* x = static_cast<RxCtx*>(c);
        if (x->ring->try_push(l)) return;
        // Dropped before the core: counted, and said on stderr at the end.
        if (l.count > x->ring_points) {
          ++x->too_long;
          x->too_long_points += l.count;
        } else {
          ++x->ring_full;
          x->ring_full_points += l.count;
          x->ring_full_seam += x->ring->slowest_reader() == 1 ? 1u : 0u;
        }
      },
      &rxc);
  pr::Ingest ingest(re, r.scanner);
  std::atomic<bool> rx_done{false};
  std::string end;
  std::thread rx_thread([&] {
    const std::uint64_t cpu0 = thread_cpu_ns();
    listen_loop(o.listen, [&] {
      const int got = poll(ingest, &end);
      timespec rt{};
      clock_gettime(CLOCK_REALTIME, &rt);
      ingest.tick(static_cast<std::uint64_t>(rt.tv_sec) * 1000000000ull + static_cast<std::uint64_t>(rt.tv_nsec));
      return got;
    });
    ingest.flush();
    *rx_cpu_ns = thread_cpu_ns() - cpu0;
    rx_done = true;
  });
  std::uint64_t seam_cpu_ns = 0, stage_cpu0 = thread_cpu_ns();
  std::thread seam;
  // One reader of the ring (0: the stage thread, 1: the seam's) until the receiver is done and
  // the ring empty: each profile to `take` in order; caught up, `idle` and a nap.
  const auto read_ring = [&](std::size_t reader, const auto& take, const auto& idle) {
    ss::Scanline l;
    IdleNap nap;
    for (;;) {
      if (ring.front(&l, reader)) {
        take(l);
        ring.pop(reader);
        continue;
      }
      if (rx_done) {
        if (!ring.front(&l, reader)) break;
        continue;
      }
      idle();
      std::this_thread::sleep_for(std::chrono::microseconds(nap.us()));
      nap.woke(ring.pending(reader));
    }
  };
  if (seam_thread) seam = std::thread([&] {
    const std::uint64_t cpu0 = thread_cpu_ns();
    read_ring(1, [&](const ss::Scanline& l) { pl.push_seam(l); }, [] {});
    seam_cpu_ns = thread_cpu_ns() - cpu0;
  });
  read_ring(0, [&](const ss::Scanline& l) { pl.push(l); }, [&] {
    if (pl.sink) {  // nothing came: the link still hears from us (heartbeats)
      pl.tick(mono_ns());
      pl.sink->pump(mono_ns());
    }
  });
  const std::uint64_t stage_cpu_ns = thread_cpu_ns() - stage_cpu0;
  if (seam.joinable()) seam.join();
  rx_thread.join();
  pl.seam_elsewhere = false;
  if (!end.empty()) std::fprintf(stderr, "seamstream: warning: the source ended: %s\n", end.c_str());
  warn_ring_drops(rxc.ring_full, rxc.ring_full_points, rxc.too_long, rxc.too_long_points, rxc.ring_full_seam);
  const double pts = static_cast<double>(ingest.reassembly().points_delivered);
  warn_transport_loss(source, ingest.stats(), ingest.reassembly());
  nlohmann::json extra = driver_json(ingest.stats(), ingest.reassembly());
  // Each thread's CPU a profile delivered (the stage thread's from the ring's start to its end).
  const double profiles = static_cast<double>(ingest.reassembly().profiles_complete + ingest.reassembly().profiles_incomplete_delivered);
  const auto per_profile = [&](std::uint64_t ns) { return profiles > 0 ? static_cast<double>(ns) / profiles : 0.0; };
  extra["ring"] = {{"ring_full", rxc.ring_full}, {"ring_full_points", rxc.ring_full_points}, {"ring_full_seam", rxc.ring_full_seam},
                   {"too_long_for_ring", rxc.too_long}, {"too_long_points", rxc.too_long_points},
                   {"receive_cpu_ns_per_mpt", pts > 0 ? static_cast<double>(*rx_cpu_ns) / (pts / 1e6) : 0.0},
                   {"receive_cpu_ns_per_profile", per_profile(*rx_cpu_ns)}, {"stage_cpu_ns_per_profile", per_profile(stage_cpu_ns)},
                   {"seam_thread", seam_thread}, {"seam_cpu_ns_per_profile", per_profile(seam_cpu_ns)}};
  extra["ended"] = end;
  return extra;
}

}  // namespace cli
