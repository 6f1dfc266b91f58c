// Camera frames to reduced cloud, end to end, with the frames arriving over GigE Vision (Google
// Benchmark): Aravis's fake camera runs in this process on the loopback interface "lo" (addressed
// as 127.0.0.1, nothing leaves the machine), its fill pattern copying the simulator's frames into
// each buffer (frame id modulo the frame count); drivers::GenicamSource receives them into its
// fixed pool and each frame goes through the laser line, the triangulation (drivers::FrameProfiler)
// and the simplifier at a 15% target, as `run --source gige:` does. The same frames and calibration
// as BM_Frames_ToReducedCloud (bench_frames.cpp), so the difference is the transport:
//   build/bin/seamstream sim --frames /tmp/ss_frames --frame-width 1280 --frame-height 256 --length-mm 150
//   SEAMSTREAM_BENCH_FRAMES=/tmp/ss_frames build/bin/seamstream_bench_genicam --benchmark_min_time=0.5
// Arguments: the AcquisitionFrameRate requested and the GigE packet size (0: the largest the path
// accepts). Wall time (UseRealTime): the main thread waits for the camera. Every frame lost,
// incomplete or refused is a counter and said on stderr; an invocation with any loss is labelled
// LOSSY. A fake camera that does not start, or a stream that gives no frame for 5 s, is an error
// with the reason (SkipWithError), never a silent skip.
#include <arv.h>
#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "seamstream/drivers/calib_io.hpp"
#include "seamstream/drivers/frame_profiler.hpp"
#include "seamstream/drivers/genicam_source.hpp"
#include "seamstream/drivers/pgm_io.hpp"
#include "seamstream/simplifier.hpp"

namespace dr = seamstream::drivers;
namespace ss = seamstream;

namespace {

constexpr std::uint64_t kFramesPerIteration = 100;
constexpr int kNoFrameGiveUpMs = 5000;

struct Frames {
  dr::Calibration cal;
  std::vector<dr::Pgm> pgm;
  std::uint64_t fill_mismatch = 0;  // buffers the fill pattern could not fill (size differs): counted
};

bool load_frames(Frames* fr, std::string* err) {
  const char* dir = std::getenv("SEAMSTREAM_BENCH_FRAMES");
  if (dir == nullptr) return *err = "set SEAMSTREAM_BENCH_FRAMES=DIR (seamstream sim --frames DIR)", false;
  if (!dr::read_calibration(std::string(dir) + "/calib.yml", &fr->cal, err)) return false;
  std::vector<std::string> names;
  for (const auto& e : std::filesystem::directory_iterator(dir))
    if (e.path().extension() == ".pgm") names.push_back(e.path().string());
  std::sort(names.begin(), names.end());
  fr->pgm.resize(names.size());
  for (std::size_t k = 0; k < names.size(); ++k)
    if (!dr::read_pgm(names[k], &fr->pgm[k], err)) return false;
  if (fr->pgm.empty()) return *err = std::string("no .pgm frames in ") + dir, false;
  if (fr->pgm[0].maxval > 255) return *err = "the frames are deeper than 8 bits: this benchmark serves Mono8", false;
  return true;
}

// The fake camera's fill pattern (its own thread): the simulator's frame for this frame id.
void fill_from_frames(ArvBuffer* b, void* ctx, guint32, guint32, ArvPixelFormat) {
  auto* fr = static_cast<Frames*>(ctx);
  size_t n = 0;
  auto* d = static_cast<std::uint8_t*>(const_cast<void*>(arv_buffer_get_data(b, &n)));
  const dr::Pgm& f = fr->pgm[arv_buffer_get_frame_id(b) % fr->pgm.size()];
  if (static_cast<std::uint32_t>(arv_buffer_get_image_width(b)) != f.width ||
      static_cast<std::uint32_t>(arv_buffer_get_image_height(b)) != f.height) {
    ++fr->fill_mismatch;
    return;
  }
  std::memcpy(d, f.data.data(), f.data.size());
}

// A fake camera in this process on "lo", a fresh serial each (no controller left from before).
struct FakeCamera {
  ArvGvFakeCamera* gv = nullptr;
  explicit FakeCamera(Frames* fr) {
    static int n = 0;
    const std::string serial = "BENCH" + std::to_string(++n);
    gv = arv_gv_fake_camera_new("lo", serial.c_str());
    if (gv != nullptr && arv_gv_fake_camera_is_running(gv))
      arv_fake_camera_set_fill_pattern(arv_gv_fake_camera_get_fake_camera(gv), fill_from_frames, fr);
    else if (gv != nullptr)
      g_object_unref(gv), gv = nullptr;
  }
  ~FakeCamera() {
    if (gv != nullptr) g_object_unref(gv);
  }
};

void count_emit(void* ctx, const ss::Point*, std::size_t n, const ss::CellInfo&) { *static_cast<std::uint64_t*>(ctx) += n; }

// What one frame goes through, and the totals over the benchmark's invocation.
struct Path {
  dr::FrameProfiler* fp = nullptr;
  ss::Simplifier* s = nullptr;
  std::uint32_t max = 255;
  double travel_per_frame = 0.0;
  std::uint64_t frames = 0, points = 0, refused = 0;
  double work_s = 0.0;  // extraction + triangulation + simplifier, on this thread
};

void on_frame(void* ctx, const dr::GenicamFrame& f) {
  auto* p = static_cast<Path*>(ctx);
  if (f.pixel_format != dr::kPixelMono8 || f.width == 0 || f.bytes < std::size_t{f.width} * f.height) {
    ++p->refused;
    return;
  }
  const auto t0 = std::chrono::steady_clock::now();
  const ss::optics::Image img{f.data, f.width, f.height, f.width, 1, 1};
  const auto seq = static_cast<std::uint32_t>(f.frame_index);
  const ss::Scanline& l = p->fp->profile(img, seq, f.timestamp_ns, static_cast<double>(seq) * p->travel_per_frame, p->max);
  p->points += l.count;
  benchmark::DoNotOptimize(p->s->push(l));
  p->work_s += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  ++p->frames;
}

// Up to `want` frames through the path; false with *err when the stream ends or gives nothing for 5 s.
bool pull(dr::GenicamSource& src, Path* p, std::uint64_t want, std::string* err) {
  auto last = std::chrono::steady_clock::now();
  const std::uint64_t goal = p->frames + want;
  while (p->frames < goal) {
    const std::uint64_t before = p->frames;
    const int r = src.next(200, on_frame, p, err);
    if (r < 0) return false;
    const auto now = std::chrono::steady_clock::now();
    if (p->frames != before) {
      last = now;
    } else if (now - last > std::chrono::milliseconds(kNoFrameGiveUpMs)) {
      return *err = "no frame from the fake camera on 127.0.0.1 for 5 s", false;
    }
  }
  return true;
}

dr::GenicamConfig camera_config(const dr::Pgm& f, const benchmark::State& state) {
  dr::GenicamConfig c;
  c.transport = dr::GenicamTransport::kGigE;
  c.device = "127.0.0.1";
  c.pixel_format = "Mono8";
  c.width = f.width;
  c.height = f.height;
  c.fps = static_cast<double>(state.range(0));
  c.packet_size = static_cast<std::uint32_t>(state.range(1));
  return c;
}

void report(benchmark::State& state, dr::GenicamSource& src, const Path& p, const Frames& fr) {
  src.stop();
  const dr::GenicamStats st = src.stats();
  const dr::GenicamSetup& su = src.setup();
  auto total = [](std::uint64_t v) { return benchmark::Counter(static_cast<double>(v)); };
  state.counters["frames/s"] = benchmark::Counter(static_cast<double>(p.frames), benchmark::Counter::kIsRate);
  state.counters["Mpts/s"] = benchmark::Counter(static_cast<double>(p.points) / 1e6, benchmark::Counter::kIsRate);
  state.counters["work_ms/frame"] = p.frames != 0 ? 1e3 * p.work_s / static_cast<double>(p.frames) : 0.0;
  state.counters["frames"] = total(p.frames);
  state.counters["frames_lost"] = total(st.frames_lost);
  state.counters["frames_incomplete"] = total(st.frames_incomplete);
  state.counters["frames_refused"] = total(p.refused + fr.fill_mismatch);
  state.counters["packets_missing"] = total(st.packets_missing);
  state.counters["underruns"] = total(st.underruns);
  const bool lossy = st.frames_lost + st.frames_incomplete + st.packets_missing + p.refused + fr.fill_mismatch != 0;
  if (lossy)
    std::fprintf(stderr,
                 "bench_genicam_frames: LOSSY at %.0f fps requested, packet %u: %llu frames lost, %llu incomplete, %llu refused, "
                 "%llu packets missing, %llu underruns\n",
                 su.fps, su.packet_size, static_cast<unsigned long long>(st.frames_lost),
                 static_cast<unsigned long long>(st.frames_incomplete), static_cast<unsigned long long>(p.refused + fr.fill_mismatch),
                 static_cast<unsigned long long>(st.packets_missing), static_cast<unsigned long long>(st.underruns));
  state.SetLabel(std::to_string(su.width) + "x" + std::to_string(su.height) + " " + su.pixel_format + " packet " +
                 std::to_string(su.packet_size) + (lossy ? " LOSSY" : ""));
}

void BM_GenicamFrames_ToReducedCloud(benchmark::State& state) {
  std::string err;
  Frames fr;
  if (!load_frames(&fr, &err)) return state.SkipWithError(err.c_str());
  FakeCamera cam(&fr);
  if (cam.gv == nullptr)
    return state.SkipWithError("Aravis's fake camera did not start on the loopback interface \"lo\" (is lo up, 127.0.0.1:3956 free?)");
  auto src = dr::GenicamSource::open(camera_config(fr.pgm[0], state), &err);
  if (src == nullptr) return state.SkipWithError(("the GenICam source did not open: " + err).c_str());
  for (const auto& n : src->setup().notes) std::fprintf(stderr, "bench_genicam_frames: %s\n", n.c_str());
  ss::Config cfg;
  cfg.target_keep = 0.15f;
  ss::Budget bud;
  const std::size_t need = ss::Simplifier::required_bytes(cfg, bud);
  std::unique_ptr<unsigned char[]> raw(new unsigned char[need + 64]);
  void* arena = reinterpret_cast<void*>((reinterpret_cast<std::uintptr_t>(raw.get()) + 63) / 64 * 64);
  dr::FrameProfiler fp(fr.cal, src->setup().width);
  fp.set_origin(src->setup().x, src->setup().y);
  std::uint64_t kept = 0;
  Path p;
  p.fp = &fp;
  p.travel_per_frame = fr.cal.travel_mm_per_frame;
  ss::Status st;
  p.s = ss::Simplifier::create(cfg, bud, arena, need, count_emit, &kept, &st);
  if (p.s == nullptr) return state.SkipWithError("the simplifier did not start");
  if (!pull(*src, &p, 1, &err)) return state.SkipWithError(err.c_str());  // streaming before the clock starts
  p.frames = p.points = 0;  // the warm-up frame is outside the figures (its losses are not: they are counted)
  p.work_s = 0.0;
  for (auto _ : state) {
    p.s = ss::Simplifier::create(cfg, bud, arena, need, count_emit, &kept, &st);
    if (!pull(*src, &p, kFramesPerIteration, &err)) {
      state.SkipWithError(err.c_str());
      break;
    }
    benchmark::DoNotOptimize(p.s->flush());
  }
  report(state, *src, p, fr);
  state.counters["keep"] = p.points != 0 ? static_cast<double>(kept) / static_cast<double>(p.points) : 0.0;
}

}  // namespace

BENCHMARK(BM_GenicamFrames_ToReducedCloud)
    ->ArgNames({"fps", "packet"})
    ->Args({100, 0})
    ->Args({1000, 0})
    ->Args({1000, 8192})
    ->UseRealTime()
    ->Unit(benchmark::kMillisecond);

BENCHMARK_MAIN();
