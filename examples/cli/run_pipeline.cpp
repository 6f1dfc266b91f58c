// The counters and warnings every source of `seamstream run` shares.
#include "run_pipeline.hpp"

namespace cli {

nlohmann::json driver_json(const pr::IngestStats& in, const pr::ReassemblyStats& r) {
  return {{"driver",
           {{"datagrams", in.datagrams}, {"accepted", in.accepted}, {"stray", in.stray}, {"too_short", in.too_short},
            {"bad_magic", in.bad_magic}, {"bad_version", in.bad_version}, {"bad_crc", in.bad_crc},
            {"bad_encoding", in.bad_encoding}, {"bad_count", in.bad_count}, {"bad_length", in.bad_length},
            {"profiles_complete", r.profiles_complete}, {"profiles_incomplete", r.profiles_incomplete_dropped},
            {"profiles_incomplete_delivered", r.profiles_incomplete_delivered}, {"lost", r.profiles_lost},
            {"duplicated", r.fragments_duplicate}, {"reordered", r.profiles_reordered}, {"late", r.fragments_late},
            {"evicted", r.profiles_evicted}, {"fragments_inconsistent", r.fragments_inconsistent},
            {"bad_sensor", r.fragments_bad_sensor}, {"oversize", r.fragments_oversize},
            {"points_missing", r.points_missing}}}};
}

// What the scanner sent and the pipeline never got whole, said on stderr (the counters alone are
// only in --stats): profiles lost or cut short in transit, datagrams refused as damaged, and, for
// a capture, frames cut short and IPv4 fragments never reassembled. Duplicates, reordering and
// datagrams from other sources lose nothing and are not mentioned.
void warn_transport_loss(const std::string& source, const pr::IngestStats& in, const pr::ReassemblyStats& r,
                         const dr::PcapReadStats* pcap) {
  // Appends "N text" to a comma-separated list when N is not 0; a "~" in `text` becomes "s" unless N is 1.
  const auto append = [](std::string* list, std::uint64_t n, const char* text) {
    if (n == 0) return;
    std::string t = text;
    const auto at = t.find('~');
    if (at != std::string::npos) t.replace(at, 1, n == 1 ? "" : "s");
    *list += (list->empty() ? "" : ", ") + std::to_string(n) + " " + t;
  };
  std::string what;
  const auto add = [&](std::uint64_t n, const char* text) { append(&what, n, text); };
  add(r.profiles_lost, "profile~ lost (never arrived)");
  add(r.profiles_incomplete_dropped, "incomplete profile~ dropped");
  add(r.profiles_incomplete_delivered, "incomplete profile~ delivered with gaps");
  add(r.profiles_evicted, "incomplete profile~ evicted (slot table full)");
  if (r.points_missing != 0) what += " (" + std::to_string(r.points_missing) + " points missing)";
  add(r.fragments_late, "fragment~ too late (over 64 profiles behind)");
  add(r.fragments_inconsistent + r.fragments_bad_sensor + r.fragments_oversize, "fragment~ refused (inconsistent, unknown sensor or oversize)");
  add(in.rejected(), "datagram~ refused as damaged");
  if (in.rejected() != 0) {
    std::string why;
    const auto part = [&](std::uint64_t n, const char* text) { append(&why, n, text); };
    part(in.too_short, "too short");
    part(in.bad_magic, "bad magic");
    part(in.bad_version, "bad version");
    part(in.bad_crc, "bad CRC");
    part(in.bad_encoding, "bad encoding");
    part(in.bad_count, "bad count");
    part(in.bad_length, "bad length");
    what += " (" + why + ")";
  }
  if (pcap != nullptr) {
    add(pcap->truncated, "capture frame~ cut short or with lying headers");
    add(pcap->ip_fragments_dropped, "IPv4 fragment~ never reassembled");
    add(pcap->ip_fragments_bad, "IPv4 fragment~ against RFC 791");
  }
  if (what.empty()) return;
  std::fprintf(stderr, "seamstream: warning: %s: %s; --stats lists every counter\n", source.c_str(), what.c_str());
}

// CPU time of the calling thread, ns.
std::uint64_t thread_cpu_ns() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<std::uint64_t>(ts.tv_sec) * 1000000000ull + static_cast<std::uint64_t>(ts.tv_nsec);
}

// Profiles dropped between the receiving and the simplifying thread: said on stderr.
void warn_ring_drops(std::uint64_t ring_full, std::uint64_t ring_full_points, std::uint64_t too_long,
                     std::uint64_t too_long_points, std::uint64_t ring_full_seam) {
  if (ring_full != 0 && ring_full_seam == 0)
    std::fprintf(stderr,
                 "seamstream: warning: %llu profiles (%llu points) were dropped because the simplifying thread fell "
                 "behind (the ring between the threads was full): try a larger --ring, a lower profile rate, or a "
                 "core of its own for each thread\n",
                 static_cast<unsigned long long>(ring_full), static_cast<unsigned long long>(ring_full_points));
  else if (ring_full != 0)
    std::fprintf(stderr,
                 "seamstream: warning: %llu profiles (%llu points) were dropped because the threads behind the ring "
                 "fell behind (the ring was full; %llu of them while the seam's thread was the one behind, the rest "
                 "the simplifying thread): try a larger --ring, a lower profile rate, or a core of its own for each thread\n",
                 static_cast<unsigned long long>(ring_full), static_cast<unsigned long long>(ring_full_points),
                 static_cast<unsigned long long>(ring_full_seam));
  if (too_long != 0)
    std::fprintf(stderr, "seamstream: warning: %llu profiles (%llu points) were longer than --ring-points and dropped\n",
                 static_cast<unsigned long long>(too_long), static_cast<unsigned long long>(too_long_points));
}

nlohmann::json camera_json(const dr::FrameProfiler& fp, std::uint64_t frames, const std::string& calib) {
  const auto& st = fp.lines();
  return {{"frames", frames}, {"columns", st.columns}, {"valid", st.valid}, {"saturated", st.saturated},
          {"double_peak", st.double_peak}, {"too_wide", st.too_wide}, {"too_weak", st.too_weak}, {"low_contrast", st.low_contrast},
          {"method", ss::optics::method_name(fp.line_choice().method)},
          {"triangulation_failed", fp.triangulation_failed()}, {"frames_refused", fp.frames_refused()}, {"calibration", calib},
          {"calibration_warning", fp.calibration().warning}};
}

}  // namespace cli
