// --source gige:|u3v:|genicam: for `run` and `record`. See source_genicam.hpp and docs/genicam.md.
//
//   gige:ADDRESS|NAME[?calib=FILE&format=Mono8&roi=X,Y,W,H&fps=N&exposure=N&gain=N   (as v4l2:'s: exposure in 100 us)
//        &exposure_us=F&trigger=off|Line0|Software&packet_size=N&resend=on|off&incomplete=drop|pass
//        &buffers=N&count=N&step_mm=F&encoder_chunk=ID&encoder_mm=F]
#include "source_genicam.hpp"

#include <sys/stat.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <memory>

#include "camera_common.hpp"
#include "cli_common.hpp"
#include "run_sources.hpp"
#include "seamstream/drivers/calib_io.hpp"
#include "seamstream/drivers/frame_profiler.hpp"
#include "seamstream/drivers/genicam_lines.hpp"
#include "seamstream/drivers/genicam_source.hpp"
#include "seamstream/drivers/pgm_io.hpp"

namespace cli {

namespace {

struct GenicamSpec {
  std::string where;  // "gige:127.0.0.1" (for messages)
  dr::GenicamConfig gc;
  CameraSpec cs;      // what v4l2: shares: calib, format, roi, fps, exposure, gain
  double step_mm = 0.0, encoder_mm = 0.0;
  std::uint32_t encoder_chunk = 0;
  std::uint64_t count = 0;  // stop after this many frames; 0: no limit
};

double spec_number(const std::string& where, const std::string& key, const std::string& v, double lo, double hi) {
  char* end = nullptr;
  errno = 0;
  const double x = std::strtod(v.c_str(), &end);
  if (v.empty() || end == nullptr || *end != '\0' || errno != 0 || !(x >= lo && x <= hi))
    die(where + ": " + key + " must be a number " + std::to_string(lo) + ".." + std::to_string(hi) + ", not '" + v + "'");
  return x;
}

// The keys only a GenICam source has; true when kv was one of them.
bool genicam_option(GenicamSpec& g, const std::string& kv) {
  const auto eq = kv.find('=');
  const std::string key = kv.substr(0, eq), v = eq == std::string::npos ? std::string() : kv.substr(eq + 1);
  const std::string& w = g.where;
  if (key == "packet_size") g.gc.packet_size = static_cast<std::uint32_t>(spec_number(w, key, v, 576, 16384));
  else if (key == "buffers") g.gc.buffers = static_cast<std::uint32_t>(spec_number(w, key, v, 2, 1024));
  else if (key == "count") g.count = static_cast<std::uint64_t>(spec_number(w, key, v, 1, 1e15));
  else if (key == "exposure_us") g.gc.exposure_us = spec_number(w, key, v, 0, 1e8);
  else if (key == "step_mm") g.step_mm = spec_number(w, key, v, 0, 1e6);
  else if (key == "encoder_mm") g.encoder_mm = spec_number(w, key, v, -1e6, 1e6);
  else if (key == "encoder_chunk") {
    char* end = nullptr;
    const unsigned long id = std::strtoul(v.c_str(), &end, 0);
    if (v.empty() || *end != '\0' || id == 0 || id > 0xFFFFFFFFul) die(w + ": encoder_chunk must be a chunk id (0x...), not '" + v + "'");
    g.encoder_chunk = static_cast<std::uint32_t>(id);
  } else if (key == "resend" && (v == "on" || v == "off")) g.gc.resend = v == "on" ? 1 : 0;
  else if (key == "incomplete" && (v == "drop" || v == "pass")) g.gc.pass_incomplete = v == "pass";
  else if (key == "trigger" && !v.empty()) g.gc.trigger = v;
  else if (key == "resend" || key == "incomplete" || key == "trigger")
    die(w + ": '" + kv + "' is not resend=on|off, incomplete=drop|pass or trigger=off|SOURCE (Line0, Software, ...)");
  else return false;
  return true;
}

GenicamSpec genicam_spec(const std::string& source) {
  GenicamSpec g;
  const auto colon = source.find(':');
  const std::string scheme = source.substr(0, colon + 1), spec = source.substr(colon + 1);
  g.gc.transport = scheme == "gige:" ? dr::GenicamTransport::kGigE
                   : scheme == "u3v:" ? dr::GenicamTransport::kU3V
                                      : dr::GenicamTransport::kAny;
  const auto q = spec.find('?');
  g.where = scheme + spec.substr(0, q);
  g.gc.device = spec.substr(0, q);
  // The rest goes through v4l2:'s parser, so calib, format, roi, fps, exposure and gain read alike.
  std::string rest, query = q == std::string::npos ? std::string() : spec.substr(q + 1);
  while (!query.empty()) {
    const auto amp = query.find('&');
    const std::string kv = query.substr(0, amp);
    if (!genicam_option(g, kv)) rest += (rest.empty() ? "" : "&") + kv;
    query = amp == std::string::npos ? std::string() : query.substr(amp + 1);
  }
  g.cs = camera_spec(scheme, g.gc.device + (rest.empty() ? "" : "?" + rest), true, false);
  if (g.cs.userptr) die(g.where + ": memory= is v4l2:'s (a GenICam source always streams into its own fixed pool)");
  g.gc.pixel_format = g.cs.format;
  g.gc.x = g.cs.roi.x;
  g.gc.y = g.cs.roi.y;
  g.gc.width = g.cs.roi.width;
  g.gc.height = g.cs.roi.height;
  g.gc.fps = g.cs.fps;
  if (g.cs.exposure >= 0) g.gc.exposure_us = 100.0 * g.cs.exposure;  // v4l2:'s unit, 100 us
  if (g.cs.gain >= 0) g.gc.gain = g.cs.gain;
  return g;
}

std::unique_ptr<dr::GenicamSource> open_genicam(const GenicamSpec& g) {
  std::string err;
  auto src = dr::GenicamSource::open(g.gc, &err);
  if (!src) die(err, 1);
  const dr::GenicamSetup& su = src->setup();
  for (const std::string& n : su.notes) std::fprintf(stderr, "seamstream: warning: %s: %s\n", g.where.c_str(), n.c_str());
  std::fprintf(stderr,
               "seamstream: receiving on %s (%s %s, serial %s, %s; %ux%u %s at %u,%u; %.3f fps; packet size %u; %u buffers of %u bytes)\n",
               g.where.c_str(), su.vendor.c_str(), su.model.c_str(), su.serial.c_str(), su.transport.c_str(), su.width, su.height,
               su.pixel_format.c_str(), su.x, su.y, su.fps, su.packet_size, std::max<std::uint32_t>(g.gc.buffers, 2), su.payload);
  return src;
}

// The source's loss, said on stderr (a lossy run still exits 0), and the counters.
nlohmann::json finish(const GenicamSpec& g, dr::GenicamSource& src, const std::string& end) {
  src.stop();
  const dr::GenicamStats s = src.stats();
  if (!end.empty()) std::fprintf(stderr, "seamstream: warning: %s: the source ended: %s\n", g.where.c_str(), end.c_str());
  if (s.frames_lost + s.frames_incomplete + s.packets_missing + s.underruns != 0)
    std::fprintf(stderr,
                 "seamstream: warning: %s: %llu frames lost (frame ids skipped), %llu incomplete (%s), %llu packets missing "
                 "(%llu resent), %llu buffers short in the pool\n",
                 g.where.c_str(), static_cast<unsigned long long>(s.frames_lost),
                 static_cast<unsigned long long>(s.frames_incomplete),
                 g.gc.pass_incomplete ? "passed on, flagged" : "dropped", static_cast<unsigned long long>(s.packets_missing),
                 static_cast<unsigned long long>(s.packets_resent), static_cast<unsigned long long>(s.underruns));
  const dr::GenicamSetup& su = src.setup();
  return {{"frames", s.frames}, {"frames_incomplete", s.frames_incomplete}, {"frames_incomplete_passed", s.frames_incomplete_passed},
          {"frames_lost", s.frames_lost}, {"packets_missing", s.packets_missing}, {"packets_resent", s.packets_resent},
          {"packets_received", s.packets_received}, {"packets_after_gap", s.packets_after_gap}, {"frames_at_stop", s.frames_at_stop}, {"underruns", s.underruns}, {"timeouts", s.timeouts},
          {"frames_per_s", s.last_ns > s.first_ns ? 1e9 * static_cast<double>(s.frames + s.frames_incomplete_passed - 1) / static_cast<double>(s.last_ns - s.first_ns) : 0.0}, {"ended", end},
          {"pixel_format", su.pixel_format}, {"region", {su.x, su.y, su.width, su.height}}, {"fps", su.fps},
          {"packet_size", su.packet_size}, {"pool_bytes", src.pool_bytes()}, {"transport", su.transport},
          {"device", su.vendor + " " + su.model + " " + su.serial}, {"notes", su.notes}};
}

// Calls f(frame) for each frame until count, --seconds, --idle-ms, Ctrl-C, done() or the stream's end.
template <class F, class Done>
std::string pump(const ListenOptions& listen, dr::GenicamSource& src, F& f, Done done) {
  std::string end;
  listen_loop(listen, [&] {
    return src.next(100, [](void* c, const dr::GenicamFrame& fr) { (*static_cast<F*>(c))(fr); }, &f, &end);
  }, done);
  return end;
}

std::uint8_t bytes_per_pixel(std::uint32_t pf) { return pf == dr::kPixelMono8 ? 1 : 2; }

nlohmann::json run_lines(const ListenOptions& listen, const GenicamSpec& g, dr::GenicamSource& src,
                         const std::function<bool(const ss::Scanline&)>& push) {
  const dr::GenicamSetup& su = src.setup();
  dr::Scan3dConfig c3;
  c3.a = su.a;
  c3.b = su.b;
  c3.c = su.c;
  c3.has_invalid = su.has_invalid;
  c3.invalid_value = su.invalid_value;
  c3.step_mm = g.step_mm;
  c3.encoder_chunk = g.encoder_chunk;
  c3.encoder_mm = g.encoder_mm;
  c3.chunks_big_endian = su.transport == "gige";
  if (g.step_mm == 0 && g.encoder_chunk == 0)
    std::fprintf(stderr, "seamstream: warning: %s: no step_mm= nor encoder_chunk=: every line at travel 0\n", g.where.c_str());
  dr::Scan3dLines lines(c3, su.width);
  std::uint64_t n = 0;
  bool stop = false;
  auto on_frame = [&](const dr::GenicamFrame& f) {
    ++n;
    lines.frame(f, [&](const ss::Scanline& l) { stop = stop || !push(l); });
  };
  const std::string end = pump(listen, src, on_frame, [&] { return stop || (g.count > 0 && n >= g.count); });
  const dr::Scan3dStats& ls = lines.stats();
  if (ls.invalid != 0)
    std::fprintf(stderr, "seamstream: %s: %llu points were Scan3dInvalidDataValue (%g): passed on as non-finite\n", g.where.c_str(),
                 static_cast<unsigned long long>(ls.invalid), su.invalid_value);
  if (ls.frames_refused + ls.encoder_missing != 0)
    std::fprintf(stderr, "seamstream: warning: %s: %llu frames refused (short or too wide), %llu without the encoder chunk\n",
                 g.where.c_str(), static_cast<unsigned long long>(ls.frames_refused), static_cast<unsigned long long>(ls.encoder_missing));
  nlohmann::json j;
  j["genicam"] = finish(g, src, end);
  j["lines"] = {{"frames", n}, {"lines", ls.lines}, {"points", ls.points}, {"invalid", ls.invalid}, {"encoder_lines", ls.encoder_lines},
                {"encoder_missing", ls.encoder_missing}, {"frames_refused", ls.frames_refused},
                {"scale", {{"a", {su.a.present, su.a.scale, su.a.offset}}, {"b", {su.b.present, su.b.scale, su.b.offset}},
                           {"c", {su.c.present, su.c.scale, su.c.offset}}}}};
  return j;
}

}  // namespace

bool is_genicam_source(const std::string& s) {
  return s.rfind("gige:", 0) == 0 || s.rfind("u3v:", 0) == 0 || s.rfind("genicam:", 0) == 0;
}

nlohmann::json run_genicam(const ListenOptions& listen, const std::function<bool(const ss::Scanline&)>& push) {
  const GenicamSpec g = genicam_spec(listen.source);
  dr::Calibration cal;
  std::string err;
  if (!g.cs.calib.empty() && !dr::read_calibration(g.cs.calib, &cal, &err)) die(err, 1);
  auto src = open_genicam(g);
  catch_signals();
  const dr::GenicamSetup& su = src->setup();
  if (dr::genicam_kind(su.pixel_format_value) != dr::GenicamKind::kMono) return run_lines(listen, g, *src, push);
  if (g.cs.calib.empty()) die(g.where + ": " + su.pixel_format + " frames need the camera's calibration: give it with ?calib=FILE");
  dr::FrameProfiler fp(cal, su.width);
  fp.set_origin(su.x, su.y);
  dr::FrameTravel travel(cal);
  const std::uint32_t max = dr::genicam_max_value(su.pixel_format_value);
  const std::uint8_t bpp = bytes_per_pixel(su.pixel_format_value);
  std::uint64_t n = 0, refused = 0;
  bool stop = false;
  auto on_frame = [&](const dr::GenicamFrame& f) {
    if (f.pixel_format != su.pixel_format_value || f.width == 0 || f.bytes < std::size_t{f.width} * f.height * bpp) {
      ++refused;  // an incomplete buffer passed on without its leader, or a format changed under us
      return;
    }
    ++n;
    const ss::optics::Image img{f.data, f.width, f.height, std::size_t{f.width} * bpp, bpp, 1};
    const auto seq = static_cast<std::uint32_t>(f.frame_index);
    stop = stop || !push(fp.profile(img, seq, f.timestamp_ns, travel.at(seq, f.timestamp_ns), max));
  };
  const std::string end = pump(listen, *src, on_frame, [&] { return stop || (g.count > 0 && n >= g.count); });
  if (refused != 0)
    std::fprintf(stderr, "seamstream: warning: %s: %llu frames refused (short, or not %s)\n", g.where.c_str(),
                 static_cast<unsigned long long>(refused), su.pixel_format.c_str());
  const auto& st = fp.lines();
  nlohmann::json j;
  j["genicam"] = finish(g, *src, end);
  j["frames"] = {{"frames", n}, {"columns", st.columns}, {"valid", st.valid}, {"saturated", st.saturated},
                 {"double_peak", st.double_peak}, {"too_wide", st.too_wide}, {"too_weak", st.too_weak},
                 {"triangulation_failed", fp.triangulation_failed()}, {"frames_refused", fp.frames_refused() + refused},
                 {"calibration", g.cs.calib}};
  return j;
}

int record_genicam(const ListenOptions& listen, const std::string& out, std::uint64_t count, bool stats) {
  const GenicamSpec g = genicam_spec(listen.source);
  if (::mkdir(out.c_str(), 0755) != 0 && errno != EEXIST) die(out + ": cannot create the directory: " + std::strerror(errno), 1);
  if (!g.cs.calib.empty()) {
    std::ifstream in(g.cs.calib, std::ios::binary);
    std::ofstream cp(out + "/calib.yml", std::ios::binary);
    if (!in || !(cp << in.rdbuf())) die(g.cs.calib + ": cannot copy it to " + out + "/calib.yml", 1);
  }
  auto src = open_genicam(g);
  const dr::GenicamSetup& su = src->setup();
  if (dr::genicam_kind(su.pixel_format_value) != dr::GenicamKind::kMono)
    die(g.where + ": record writes Mono frames as PGM; " + su.pixel_format + " lines are not recorded (run them with `run`)", 1);
  std::ofstream index(out + "/frames.csv");
  index << "# origin " << su.x << " " << su.y << "\nfile,sequence,timestamp_ns,frame_id,incomplete\n";
  catch_signals();
  const std::uint32_t max = dr::genicam_max_value(su.pixel_format_value);
  const std::uint8_t bpp = bytes_per_pixel(su.pixel_format_value);
  std::uint64_t n = 0, refused = 0;
  bool failed = false;
  std::string err;
  auto on_frame = [&](const dr::GenicamFrame& f) {
    if (f.pixel_format != su.pixel_format_value || f.width == 0 || f.bytes < std::size_t{f.width} * f.height * bpp) {
      ++refused;
      return;
    }
    char name[32];
    std::snprintf(name, sizeof name, "frame_%08llu.pgm", static_cast<unsigned long long>(n));
    if (!dr::write_pgm(out + "/" + name, f.width, f.height, max, f.data, &err)) failed = true;
    // sequence: the frame's index since the first (lost frames keep their place, the 16-bit wrap unwound).
    index << name << "," << static_cast<std::uint32_t>(f.frame_index) << "," << f.timestamp_ns << "," << f.frame_id << ","
          << (f.incomplete ? 1 : 0) << "\n";
    ++n;
  };
  if (count == 0) count = g.count;
  const std::string end = pump(listen, *src, on_frame, [&] { return failed || (count > 0 && n >= count); });
  index.close();
  if (failed || !index) die(out + ": a write failed after " + std::to_string(n) + " frames" + (err.empty() ? "" : ": " + err), 1);
  nlohmann::json j = finish(g, *src, end);
  j["frames_written"] = n;
  j["frames_refused"] = refused;
  std::fprintf(stderr, "seamstream: recorded %llu frames to %s\n", static_cast<unsigned long long>(n), out.c_str());
  if (refused != 0) std::fprintf(stderr, "seamstream: warning: %s: %llu frames refused (short)\n", g.where.c_str(),
                                 static_cast<unsigned long long>(refused));
  if (stats) std::printf("%s\n", nlohmann::json{{"genicam", j}}.dump().c_str());
  return end.empty() ? 0 : 1;
}

}  // namespace cli

// `run`'s registration (run_sources.hpp): the same source under each prefix.

namespace cli {
namespace {
nlohmann::json run_genicam_source(const std::string&, const SourceContext& c) {
  LivePipeline& pl = c.pl;
  return run_genicam(c.o.listen, [&pl](const ss::Scanline& l) { return pl.push(l), !pl.failed; });
}
}  // namespace
extern const SourceAdapter kGigeSource{"gige:", "gige:ADDRESS|NAME[?calib=FILE&...]", run_genicam_source};
extern const SourceAdapter kU3vSource{"u3v:", "u3v:NAME[?...]", run_genicam_source};
extern const SourceAdapter kGenicamSource{"genicam:", "genicam:NAME[?...]", run_genicam_source};
}  // namespace cli
