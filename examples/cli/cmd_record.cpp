// seamstream record --source udp://ADDR:PORT --out FILE.pcap: datagrams into a classic pcap file.
// seamstream record --source v4l2:DEVICE[?...] --out DIR: camera frames as PGM (8-bit, or 16-bit
// for Y10/Y12/Y16), their sequence numbers and timestamps in DIR/frames.csv (with the region's
// origin on the sensor), the calibration copied to DIR/calib.yml when given: a recording
// that replays through `run --source frames:DIR` exactly as it ran. gige:/u3v: (source_genicam.cpp) the same,
// with the device timestamps and frame ids.
#include <sys/stat.h>

#include <cstdio>
#include <fstream>

#include "camera_common.hpp"
#include "source_genicam.hpp"
#include "seamstream/drivers/pgm_io.hpp"
#include "seamstream/drivers/usb_source.hpp"
#include "seamstream/drivers/usbmon_io.hpp"
#include "net_common.hpp"

namespace cli {

namespace {
struct RecordOptions {
  ListenOptions listen;
  std::string out;
  std::uint64_t count = 0;
  bool stats = false;
};

// One frame as PGM: YUYV's luma, 16-bit for Y10/Y12/Y16. False on a write error.
bool write_recorded_frame(const std::string& path, const seamstream::optics::Image& img, std::uint32_t max_value,
                 std::vector<std::uint8_t>& px) {
  const std::size_t bpp = img.bytes_per_pixel == 2 ? 2 : 1;
  px.resize(std::size_t{img.width} * img.height * bpp);
  for (std::uint32_t r = 0; r < img.height; ++r) {
    const std::uint8_t* src = img.data + std::size_t{r} * img.row_bytes;
    std::uint8_t* dst = px.data() + std::size_t{r} * img.width * bpp;
    for (std::uint32_t c = 0; c < img.width; ++c)
      for (std::size_t b = 0; b < bpp; ++b) dst[c * bpp + b] = src[(std::size_t{c} * img.pixel_step) * bpp + b];
  }
  std::string err;
  return seamstream::drivers::write_pgm(path, img.width, img.height, max_value, px.data(), &err);
}

int record_camera(const RecordOptions& o, const std::string& spec) {
  const CameraSpec cs = camera_spec("v4l2:", spec, true, false);
  if (::mkdir(o.out.c_str(), 0755) != 0 && errno != EEXIST) die(o.out + ": cannot create the directory: " + std::strerror(errno), 1);
  if (!cs.calib.empty()) {
    std::ifstream in(cs.calib, std::ios::binary);
    std::ofstream out(o.out + "/calib.yml", std::ios::binary);
    if (!in || !(out << in.rdbuf())) die(cs.calib + ": cannot copy it to " + o.out + "/calib.yml", 1);
  }
  auto cam = open_camera(cs);
  std::ofstream index(o.out + "/frames.csv");
  index << "# origin " << cam->setup().origin_x << " " << cam->setup().origin_y << "\nfile,sequence,timestamp_ns\n";
  catch_signals();
  struct Ctx {
    const RecordOptions* o;
    std::ofstream* index;
    std::uint32_t max;
    std::uint64_t n = 0;
    bool failed = false;
    std::vector<std::uint8_t> px;
  } ctx{&o, &index, cam->max_value(), 0, false, {}};
  std::string end;
  listen_loop(o.listen, [&] {
    return cam->next(100, [](void* c, const seamstream::optics::Image& img, std::uint32_t seq, std::uint64_t ts) {
      auto* x = static_cast<Ctx*>(c);
      char name[32];
      std::snprintf(name, sizeof name, "frame_%08llu.pgm", static_cast<unsigned long long>(x->n));
      if (!write_recorded_frame(x->o->out + "/" + name, img, x->max, x->px)) x->failed = true;
      *x->index << name << "," << seq << "," << ts << "\n";
      ++x->n;
    }, &ctx, &end);
  }, [&] { return ctx.failed || (o.count > 0 && ctx.n >= o.count); });
  index.close();
  if (ctx.failed || !index) die(o.out + ": a write failed after " + std::to_string(ctx.n) + " frames", 1);
  const auto& vs = cam->stats();
  if (!end.empty()) std::fprintf(stderr, "seamstream: warning: v4l2:%s: %s\n", cs.path.c_str(), end.c_str());
  std::fprintf(stderr, "seamstream: recorded %llu frames to %s (%llu dropped by the camera, %llu flagged as errors)\n",
               static_cast<unsigned long long>(ctx.n), o.out.c_str(), static_cast<unsigned long long>(vs.dropped),
               static_cast<unsigned long long>(vs.error_flagged));
  return end.empty() ? 0 : 1;
}

// A USB profiler's bulk IN transfers, as they came, into pcapng with the usbmon link type.
int record_usb(const RecordOptions& o, const std::string& spec) {
  std::string err;
  auto src = dr::UsbSource::open(usb_config(spec), &err);
  if (!src) die(err, 1);
  auto w = dr::UsbmonWriter::create(o.out, &err);
  if (!w) die(err, 1);
  struct Tap {
    dr::UsbmonWriter* w;
    const dr::UsbDeviceInfo* info;
    std::uint64_t id = 1;
  } tap{w.get(), &src->info()};
  src->set_tap([](void* c, const std::uint8_t* d, std::size_t n, int status) {
    auto* t = static_cast<Tap*>(c);
    dr::UsbmonEvent e;
    timespec rt{};
    clock_gettime(CLOCK_REALTIME, &rt);
    e.ts_ns = static_cast<std::uint64_t>(rt.tv_sec) * 1000000000ull + static_cast<std::uint64_t>(rt.tv_nsec);
    e.urb_id = t->id++;
    e.endpoint = t->info->endpoint;
    e.device = t->info->address;
    e.bus = t->info->bus;
    e.status = status;
    e.data = d;
    e.len = n;
    (void)t->w->write(e);
  }, &tap);
  catch_signals();
  std::fprintf(stderr, "seamstream: receiving on usb:%s, recording to %s\n", spec.c_str(), o.out.c_str());
  std::uint64_t records = 0;
  std::string end;
  listen_loop(o.listen, [&] {
    return src->poll(20, [](void* c, const pr::usb::RecordHeader&, const std::uint8_t*, std::size_t) {
      ++*static_cast<std::uint64_t*>(c);
    }, &records, &end);
  }, [&] { return o.count > 0 && records >= o.count; });
  if (!w->close(&err)) die(err + " (the file ends at the last transfer written)", 1);
  if (!end.empty()) std::fprintf(stderr, "seamstream: warning: usb: %s\n", end.c_str());
  std::fprintf(stderr, "seamstream: recorded %llu transfers (%llu records) to %s\n", static_cast<unsigned long long>(w->events()),
               static_cast<unsigned long long>(records), o.out.c_str());
  return end.empty() ? 0 : 1;
}

int record(const RecordOptions& o) {
  if (o.listen.source.rfind("v4l2:", 0) == 0) return record_camera(o, o.listen.source.substr(5));
  if (o.listen.source.rfind("usb:", 0) == 0) return record_usb(o, o.listen.source.substr(4));
  if (is_genicam_source(o.listen.source)) return record_genicam(o.listen, o.out, o.count, o.stats);
  const std::string spec = strip(o.listen.source, "udp://");
  if (spec.empty()) die("record needs --source udp://ADDR:PORT");
  const dr::UdpReceiverConfig rc = receiver_config(o.listen, spec);
  std::string err;
  auto rx = dr::UdpReceiver::open(rc, &err);
  if (!rx) die(err, 1);
  auto w = dr::PcapWriter::create(o.out, &err);
  if (!w) die(err, 1);
  catch_signals();
  const std::uint64_t count = o.count;
  struct Ctx {
    dr::PcapWriter* w;
    pr::Endpoint local;
    std::uint64_t n = 0;
    bool failed = false;
  } ctx{w.get(), rc.bind};
  ctx.local.port = rx->local_port();
  if (ctx.local.ip == 0) ctx.local.ip = 0x7F000001;  // an unspecified bind address is recorded as loopback
  std::fprintf(stderr, "seamstream: receiving on udp://%s, recording to %s (receive buffer %d bytes)\n", dr::endpoint_string(ctx.local).c_str(),
               o.out.c_str(), rx->stats().rcvbuf_granted);
  listen_loop(o.listen, [&] {
    const int got = rx->poll(50, [](void* c, std::uint32_t ip, std::uint16_t port, const std::uint8_t* d, std::size_t len,
                                    std::uint64_t rx_ns) {
      auto* x = static_cast<Ctx*>(c);
      dr::Datagram dg;
      dg.ts_ns = rx_ns;
      dg.src_ip = ip;
      dg.src_port = port;
      dg.dst_ip = x->local.ip;
      dg.dst_port = x->local.port;
      dg.data = d;
      dg.len = len;
      if (x->failed || !x->w->write(dg)) {
        x->failed = true;
        return;
      }
      ++x->n;
    }, &ctx, &err);
    if (got < 0) die(err, 1);
    return got;
  }, [&] { return ctx.failed || (count > 0 && ctx.n >= count); });
  if (!w->close(&err))
    die(err + " (" + std::to_string(ctx.n) + " datagrams were written before; the file ends there or earlier)", 1);
  std::fprintf(stderr, "seamstream: recorded %llu datagrams (%llu truncated, %llu dropped by the kernel)\n",
               static_cast<unsigned long long>(ctx.n), static_cast<unsigned long long>(rx->stats().truncated),
               static_cast<unsigned long long>(rx->stats().kernel_drops));
  return 0;
}
}  // namespace

Command add_record(CLI::App& app) {
  auto o = std::make_shared<RecordOptions>();
  CLI::App* c = app.add_subcommand("record", "record datagrams into a classic pcap file, or camera frames into a directory");
  add_listen_options(c, &o->listen, "udp://ADDR:PORT to listen on, usb:VID:PID[,serial=S] (to pcapng, usbmon), v4l2:DEVICE[?calib=FILE&...] "
                     "or gige:ADDRESS|u3v:NAME[?calib=FILE&...] (the run options; docs/genicam.md)");
  c->add_option("--out", o->out, "the pcap file (udp), or the directory of frames (v4l2)")->required();
  c->add_option("--count", o->count, "stop after N datagrams or frames; 0: no limit")->check(zero_or_within(1, 1e15, true))
      ->capture_default_str();
  c->add_flag("--stats", o->stats, "gige:/u3v:: the source's counters as JSON on stdout");
  return {c, [o] { return record(*o); }};
}

}  // namespace cli
