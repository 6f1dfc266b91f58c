// The scanline sources of `seamstream run`, behind one small interface. A source turns its
// `--source` spec into scanlines pushed into the live pipeline (LivePipeline::push) and returns its
// counters for --stats.
//
// Adding a source: one file run_source_NAME.cpp defining
//   extern const SourceAdapter kNameSource{"name:", "name:FORM", [](const std::string& spec,
//                                          const SourceContext& c) { ...; return counters; }};
// (and naming the file in CMakeLists.txt), plus one line X(kNameSource) in kRunSources below.
// A byte-stream source (SSPF datagrams) feeds c.r's reassembly through an ingest; a network or
// USB one that must not lose datagrams while the core works uses receive_threaded().
#pragma once

#include <functional>
#include <string>

#include "idle_nap.hpp"
#include "run_pipeline.hpp"

namespace cli {

/// What a source runs against: the options, the SSPF reassembly's configuration and memory, and
/// the pipeline it feeds.
struct SourceContext {
  const RunOptions& o;
  Reassembly& r;
  LivePipeline& pl;
};

struct SourceAdapter {
  const char* prefix;  ///< what the --source spec starts with ("pcap:")
  const char* form;    ///< how --source's error names it ("pcap:FILE")
  /// Runs the source to its end over the spec after the prefix; returns the source's counters.
  nlohmann::json (*run)(const std::string& spec, const SourceContext& c);
};

// The registered sources, in the order --source's error lists them (file: is run_file's, not here).
#define SEAMSTREAM_RUN_SOURCES(X) \
  X(kUdpSource)                   \
  X(kUsbSource)                   \
  X(kPcapSource)                  \
  X(kUsbcapSource)                \
  X(kFramesSource)                \
  X(kV4l2Source)                  \
  X(kGigeSource) X(kU3vSource) X(kGenicamSource)

#define SEAMSTREAM_DECLARE_SOURCE(name) extern const SourceAdapter name;
SEAMSTREAM_RUN_SOURCES(SEAMSTREAM_DECLARE_SOURCE)
#undef SEAMSTREAM_DECLARE_SOURCE

/// The source whose prefix starts `spec`, or nullptr.
const SourceAdapter* find_source(const std::string& spec);
/// "udp://ADDR:PORT, usb:VID:PID, ..." : every registered source's form, for an error message.
std::string source_forms();

/// Polls the live source: > 0 data came, 0 none, < 0 the source ended (*end says why).
using ReceivePoll = std::function<int(pr::Ingest& ingest, std::string* end)>;
/// Live: a receiving thread polls the source into the ingest (reassembly into a fixed SPSC ring),
/// this thread simplifies. Returns the driver's counters and the ring's; *rx_cpu_ns the receiving
/// thread's CPU.
nlohmann::json receive_threaded(const RunOptions& o, const std::string& source, Reassembly& r, LivePipeline& pl,
                                const ReceivePoll& poll, std::uint64_t* rx_cpu_ns);

}  // namespace cli
