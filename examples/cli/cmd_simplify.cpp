// seamstream simplify IN OUT [options]: a cloud file through the pipeline.
//
// Scanlines come from the file's own structure (the rows of an organized cloud, or runs of a
// profile/scanline property, each line's sensor from a sensor/sensor_id property), in file order,
// streamed in fixed memory; the travel axis is
// detected from how the first scanlines advance unless --travel-axis gives it. A file with no
// scanlines, rows that do not advance like a scan's, an organized camera frame (its points a
// pinhole's rays: camera_frame), or --slice-mm, is read whole, sorted along the travel axis and
// cut into slices; an organized cloud's cell then comes from its grid (grid_cell). The file's unit
// follows cloud_units (cli_common.hpp); both choices are said on stderr and in --stats.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

#include "cli_common.hpp"
#include "picture.hpp"
#include "seamstream/calibrate/calibration.hpp"
#include "seamstream/calibrate/travel_axis.hpp"
#include "seamstream/drivers/cloud_io.hpp"
#include "seamstream/feature/feature_scan.hpp"
#include "seamstream/pipeline/pipeline.hpp"
#include "busy_clock.hpp"
#include "split_stage.hpp"

namespace cli {
namespace {

constexpr std::size_t kRingBits = 21;  // extras kept for the newest 2^21 input points
constexpr std::size_t kRing = std::size_t{1} << kRingBits;
constexpr std::size_t kDetectLines = 64;
constexpr std::size_t kMaxWholePoints = std::size_t{1} << 26;  // slice mode holds the cloud: 67 M points, 1 GiB
constexpr std::size_t kMaxRowPoints = std::size_t{1} << 20;  // an organized cloud's row (WIDTH): the stage's line budget
constexpr std::size_t kMaxExtrasBytes = 128;        // extra properties carried a point (the ring: 256 MiB at most)


// What the stage emits, joined with the input's extras and written out.
struct Output {
  std::unique_ptr<ss::io::CloudWriter> writer;
  const ss::io::CloudInfo* info = nullptr;
  std::vector<unsigned char> ring;      // extras by ordinal % kRing (streaming) or by ordinal (whole)
  bool whole = false;                   // extras indexed directly (slice mode)
  std::vector<ss::Point> pts;
  std::vector<std::uint8_t> cls;
  std::vector<unsigned char> ex;
  std::string err;
  bool failed = false;
  int label_prop = -1;
  float from_mm = 1.0f;  // back to the file's unit
  std::uint64_t weld_in = 0, weld_kept = 0;
  double wall_seconds = 0;
  Picture* picture = nullptr;

  const SimplifyOptions* opts = nullptr;
  // --threads N: the lanes finish cells in their own time, so a point's extras are checked to be
  // still in the ring (ordinals read so far less the point's own, below kRing).
  const std::uint64_t* read_ordinal = nullptr;
  std::uint64_t stale = 0;
  static void on_emit(void* ctx, const ss::Point* p, std::size_t n, const ss::CellInfo& cell) {
    auto* o = static_cast<Output*>(ctx);
    o->pts.insert(o->pts.end(), p, p + n);
    o->cls.insert(o->cls.end(), n, static_cast<std::uint8_t>(cell.cls));
  }

  // The pipeline's robot-link frames (run --source file: --sink).
  static void on_frame(void* ctx, const std::uint8_t* f, std::size_t n) { static_cast<Output*>(ctx)->opts->on_frame(f, n); }

  bool is_weld(const unsigned char* rec) const {
    return label_prop >= 0 &&
           std::lround(ss::io::extra_value(rec, info->extras[static_cast<std::size_t>(label_prop)])) == 3;
  }

  void drain() {
    if (pts.empty() || failed) return;
    const std::size_t stride = info->extras_stride;
    ex.resize(pts.size() * stride);
    for (std::size_t i = 0; i < pts.size(); ++i) {
      if (read_ordinal && !whole && static_cast<std::uint32_t>(*read_ordinal - pts[i].tag) >= kRing) ++stale;
      const std::size_t slot = whole ? pts[i].tag : (pts[i].tag & (kRing - 1));
      if (stride) std::memcpy(ex.data() + i * stride, ring.data() + slot * stride, stride);
      weld_kept += is_weld(ex.data() + i * stride);
      if (picture) picture->add(pts[i], cls[i]);
      pts[i].x_mm *= from_mm;
      pts[i].y_mm *= from_mm;
      pts[i].z_mm *= from_mm;
    }
    if (!writer->write(pts.data(), cls.data(), stride ? ex.data() : nullptr, pts.size(), &err)) failed = true;
    pts.clear();
    cls.clear();
  }
};

// The input: points in batches, tagged with their ordinal, extras stored for the output.
struct Input {
  std::string path;
  std::unique_ptr<ss::io::CloudReader> reader;
  const ss::io::CloudInfo* info = nullptr;
  Output* out = nullptr;
  float to_mm = 1.0f;
  std::uint64_t ordinal = 0;
  std::vector<ss::Point> pts;
  std::vector<unsigned char> ex;
  std::size_t have = 0, at = 0;  // points in the batch, next to hand out
  Progress* progress = nullptr;
  int sensor_prop = -1;           // index in extras of a 'sensor' / 'sensor_id' property, or -1
  std::uint32_t line_sensor = 0;  // the sensor of the line next_line() returned last

  // The next batch; false at the end of the file. Dies on a read error.
  bool fill(std::size_t batch) {
    const std::size_t stride = info->extras_stride;
    pts.resize(std::max<std::size_t>(batch, 1));
    ex.resize(std::max<std::size_t>(batch, 1) * std::max<std::size_t>(stride, 1));
    std::string err;
    const long got = reader->read(pts.data(), stride ? ex.data() : nullptr, batch, &err);
    if (got < 0) die(err, 1);
    have = static_cast<std::size_t>(got);
    at = 0;
    for (std::size_t i = 0; i < have; ++i) {
      out->weld_in += out->is_weld(ex.data() + i * stride);
      pts[i].x_mm *= to_mm;
      pts[i].y_mm *= to_mm;
      pts[i].z_mm *= to_mm;
    }
    progress->update(reader->file_size() ? static_cast<double>(reader->position()) / static_cast<double>(reader->file_size()) : 0.0,
                     ordinal + have);
    return have != 0;
  }

  // Streaming: extras into the ring by ordinal.
  void tag_ring(std::size_t i) {
    const std::size_t stride = info->extras_stride;
    pts[i].tag = static_cast<std::uint32_t>(ordinal);
    if (stride) std::memcpy(out->ring.data() + (ordinal & (kRing - 1)) * stride, ex.data() + i * stride, stride);
    ++ordinal;
  }

  // The sensor of the point at `at` in the batch (0 without a sensor property).
  std::uint32_t sensor_at(std::size_t i) const {
    if (sensor_prop < 0) return 0;
    const double v = ss::io::extra_value(ex.data() + i * info->extras_stride, info->extras[static_cast<std::size_t>(sensor_prop)]);
    return v >= 0.0 && v < 4294967296.0 ? static_cast<std::uint32_t>(v) : 0u;
  }

  // The next scanline (a row, or a run of equal scan-property value and sensor, at most `max`
  // points; its sensor in line_sensor); false at the end.
  bool next_line(std::vector<ss::Point>& line, std::size_t max) {
    line.clear();
    if (info->organized) {  // a row, read in pieces: memory follows the points that arrive, not WIDTH
      while (line.size() < info->width && fill(std::min<std::size_t>(info->width - line.size(), 65536))) {
        for (std::size_t i = 0; i < have; ++i) tag_ring(i);
        line.insert(line.end(), pts.begin(), pts.begin() + static_cast<long>(have));
        at = have;  // consumed: read_rest() must not take the batch again
      }
      return !line.empty();
    }
    const ss::io::Property& sp = info->extras[static_cast<std::size_t>(info->scan_property)];
    double cur = std::nan("");
    for (;;) {
      if (at == have && !fill(4096)) return !line.empty();
      const double v = ss::io::extra_value(ex.data() + at * info->extras_stride, sp);
      const std::uint32_t sensor = sensor_at(at);
      if (!line.empty() && (v != cur || sensor != line_sensor || line.size() >= max)) return true;
      cur = v;
      line_sensor = sensor;
      tag_ring(at);
      line.push_back(pts[at++]);
    }
  }

  // The rest of the file, whole, extras indexed by ordinal (slice mode): the one case where memory
  // follows the input, so it has a cap.
  void read_rest(std::vector<ss::Point>& all, std::vector<unsigned char>& ex_all) {
    const std::size_t stride = info->extras_stride;
    for (;;) {
      if (all.size() + (have - at) > kMaxWholePoints)
        die(path + ": more than " + std::to_string(kMaxWholePoints) +
                " points to slice as a whole; give the cloud a per-point 'profile' or 'scanline' property (or rows) "
                "so it streams in fixed memory", 1);
      for (; at < have; ++at) {
        pts[at].tag = static_cast<std::uint32_t>(ordinal++);
        all.push_back(pts[at]);
        ex_all.insert(ex_all.end(), ex.begin() + static_cast<long>(at * stride), ex.begin() + static_cast<long>((at + 1) * stride));
      }
      if (!fill(65536)) return;
    }
  }
};

// lib's pipeline (pipeline/pipeline.hpp) in its own arena: the simplifier, and with
// SimplifyOptions::frames the robot link's encoder; the stream filters in front of it are the CLI's.
struct SimplifyPipeline {
  std::unique_ptr<unsigned char[]> arena;  // not zeroed, as the Harness's was not (megabytes a run)
  ss::pipeline::Pipeline* pipe = nullptr;
  std::unique_ptr<SplitStage> split;          // --threads N > 1: instead of the pipeline
  std::unique_ptr<StreamFilterStage> filter;  // --pass-through, --sor: in front of the stage
  // --stats `seconds`: the wall clock in which this thread was inside push/flush (writing the output
  // excluded) or a lane was in a step that did work; on the heap, as the lanes keep its address.
  std::unique_ptr<BusyClock> busy = std::make_unique<BusyClock>();
  Clock::time_point piece{};  // the start of this thread's current busy piece
  double cpu = 0;             // one thread: its CPU time in the Simplifier's push and flush
  Output* out = nullptr;

  ss::Simplifier& stage() { return pipe->simplifier(); }
  const ss::Simplifier& stage() const { return pipe->simplifier(); }
  // Writes what was kept, outside the busy clock (file I/O).
  void drain() {
    busy->add(piece, Clock::now());
    out->drain();
    piece = Clock::now();
  }
  void stage_push(const ss::Scanline& l) {
    if (split) split->push(l, [this] { drain(); });
    else {
      const double c0 = thread_cpu_seconds();
      (void)pipe->push(l);  // no point queue: never kOutputFull
      cpu += thread_cpu_seconds() - c0;
    }
    drain();
    if (out->failed) die(out->err, 1);
  }
  ss::Stats stats() const { return split ? split->split().total_stats() : pipe->simplifier().stats(); }
  const ss::Derived& derived() const { return split ? split->split().derived(0) : pipe->simplifier().derived(); }
  std::size_t state_bytes() const { return split ? split->split().state_bytes() : pipe->simplifier().state_bytes(); }
  double stage_seconds() const { return busy->seconds(); }
  /// The CPU time of the stage's work: one thread's in push/flush, or the lanes' in their steps, added.
  double stage_cpu_seconds() const {
    if (!split) return cpu;
    double s = 0;
    for (std::uint32_t i = 0; i < split->split().lanes(); ++i) s += split->lane_cpu_seconds(i);
    return s;
  }
  void push(const ss::Point* p, std::size_t n, std::uint32_t seq, std::uint32_t sensor = 0) {
    ss::Scanline l;
    l.header.sequence = seq;
    l.header.sensor_id = sensor;
    if (out->opts->now_ns) l.header.timestamp_ns = out->opts->now_ns();  // the frames' time stamps
    l.points = p;
    l.count = n;
    piece = Clock::now();
    if (filter && filter->active()) filter->push(l, [this](const ss::Scanline& f) { stage_push(f); });
    else stage_push(l);
    busy->add(piece, Clock::now());
  }
  void flush() {
    piece = Clock::now();
    if (filter && filter->active()) filter->flush([this](const ss::Scanline& f) { stage_push(f); });
    if (split) split->flush([this] { drain(); });
    else {
      const double c0 = thread_cpu_seconds();
      (void)pipe->flush();  // the last cells, and with frames the last frame
      cpu += thread_cpu_seconds() - c0;
    }
    drain();
  }
};

SimplifyPipeline make_pipeline(const ss::Config& cfg, const ss::Budget& bud, Output* out) {
  const SimplifyOptions& o = *out->opts;
  ss::pipeline::PipelineConfig pc;
  ss::pipeline::PipelineBudget pb;
  pc.core = cfg;
  pb.core = bud;
  if (o.frames) {
    pc.frames = true;
    pc.encoder = *o.frames;
  }
  const std::size_t need = ss::pipeline::Pipeline::required_bytes(pc, pb);
  if (need == 0) die("invalid budget (zero capacity, travel_slabs not a power of two, or points_per_cell > window_points)");
  SimplifyPipeline p;
  if (o.threads > 1) {
    if (o.frames) die("--threads " + std::to_string(o.threads) + " does not go with --sink yet (the encoder runs on one thread): use --threads 1");
    std::string err;
    p.split = SplitStage::make(cfg, bud, o.threads, &Output::on_emit, out, p.busy.get(), &err);
    if (!p.split) die(err);
    p.out = out;
    p.filter = std::make_unique<StreamFilterStage>(o.filt, bud.max_scanline);
    return p;
  }
  p.arena.reset(new unsigned char[need + ss::kArenaAlignment]);
  ss::pipeline::PipelineHooks hooks;
  hooks.on_points = &Output::on_emit;
  if (o.frames) hooks.on_frame = &Output::on_frame;
  hooks.ctx = out;
  ss::Status st;
  p.pipe = ss::pipeline::Pipeline::create(pc, pb, ss::align_up(p.arena.get(), ss::kArenaAlignment), need, hooks, &st);
  if (p.pipe == nullptr) die(std::string("configuration rejected: ") + ss::status_name(st));
  if (o.on_encoder) o.on_encoder(p.pipe->encoder());
  p.out = out;
  p.filter = std::make_unique<StreamFilterStage>(o.filt, bud.max_scanline);
  return p;
}

// Sorts the whole cloud along the travel axis and pushes it as slices of `slice_mm` (0: about
// sqrt(N) slices, or a quarter as many when `thick`: the feature mode's neighbourhoods reach into
// the slices either side only, so a slice must be about as thick as a neighbourhood is wide).
// A cloud's extent along one axis from robust statistics: the central 98% of its values (1st to
// 99th percentile) stretched to 100%, so one stray point a kilometre away changes nothing. `sorted`
// holds the finite values in order. The points beyond the central span by more than the span
// itself are counted in *far.
double robust_extent(const std::vector<float>& sorted, std::size_t* far) {
  const std::size_t n = sorted.size();
  *far = 0;
  if (n < 2) return 0.0;
  const std::size_t cut = n / 100;
  const double lo = static_cast<double>(sorted[cut]), hi = static_cast<double>(sorted[n - 1 - cut]);
  const double extent = n >= 100 ? (hi - lo) / 0.98 : hi - lo;
  for (float v : sorted) *far += static_cast<double>(v) < lo - extent || static_cast<double>(v) > hi + extent;
  return extent;
}

// The finite values of one coordinate, sorted (at most 2^20 of them, evenly picked, for a large cloud).
std::vector<float> sorted_coords(const std::vector<ss::Point>& all, unsigned axis) {
  const std::size_t step = std::max<std::size_t>(1, all.size() >> 20);
  std::vector<float> v;
  v.reserve(all.size() / step + 1);
  for (std::size_t i = 0; i < all.size(); i += step)
    if (std::isfinite(coord(all[i], axis))) v.push_back(coord(all[i], axis));
  std::sort(v.begin(), v.end());
  return v;
}

// Returns the thickness used.
double push_slices(SimplifyPipeline& pl, std::vector<ss::Point>& all, unsigned axis, double slice_mm, std::size_t max_line, bool thick) {
  const unsigned across = axis == 0 ? 1 : 0;
  // NaN points sort last and go in as their own scanlines (they are rejected and counted).
  std::stable_sort(all.begin(), all.end(), [&](const ss::Point& p, const ss::Point& q) {
    const float a = coord(p, axis), b = coord(q, axis);
    if (std::isnan(a)) return false;
    if (std::isnan(b)) return true;
    return a < b;
  });
  std::size_t finite = 0;
  while (finite < all.size() && !std::isnan(coord(all[finite], axis))) ++finite;
  if (!(slice_mm > 0) && finite > 1) {
    std::size_t far = 0;
    const double extent = robust_extent(sorted_coords(all, axis), &far);
    slice_mm = (thick ? 4.0 : 1.0) * extent / std::max(1.0, std::sqrt(static_cast<double>(finite)));  // ~sqrt(N) points a slice
    if (far > 0)
      std::fprintf(stderr, "seamstream: %zu point%s far outside the cloud along %s (beyond its central 98%% by more than its "
                   "extent, %.4g): the slices' thickness comes from the central 98%%\n", far, far == 1 ? " lies" : "s lie",
                   axis == 0 ? "x" : axis == 1 ? "y" : "z", extent);
  }
  if (!(slice_mm > 0)) slice_mm = 1.0;
  std::uint32_t seq = 0;
  for (std::size_t i = 0; i < finite;) {
    std::size_t j = i + 1;  // at least one point a slice, whatever the thickness
    const double lim = static_cast<double>(coord(all[i], axis)) + slice_mm;
    while (j < finite && static_cast<double>(coord(all[j], axis)) < lim && j - i < max_line) ++j;
    std::sort(all.begin() + static_cast<long>(i), all.begin() + static_cast<long>(j),
              [&](const ss::Point& p, const ss::Point& q) { return coord(p, across) < coord(q, across); });
    pl.push(all.data() + i, j - i, seq++);
    i = j;
  }
  for (std::size_t k = finite; k < all.size(); k += max_line) pl.push(all.data() + k, std::min(max_line, all.size() - k), seq++);
  return slice_mm;
}

// The axis along which a cloud extends furthest (slicing without --travel-axis), by robust extent.
unsigned longest_axis(const std::vector<ss::Point>& all) {
  double ext[3];
  for (unsigned a = 0; a < 3; ++a) {
    std::size_t far = 0;
    ext[a] = robust_extent(sorted_coords(all, a), &far);
  }
  unsigned best = 0;
  for (unsigned a = 1; a < 3; ++a) best = ext[a] > ext[best] ? a : best;
  return best;
}

const char* axis_name(unsigned a) { return a == 0 ? "x" : a == 1 ? "y" : "z"; }

struct Choice {
  bool slice = false;
  unsigned axis = 0;
  std::string source;  // given, detected, sliced
  bool sensors = false;  // each scanline's sensor from a sensor/sensor_id property
  bool camera = false;   // an organized cloud found to be a camera frame (camera_frame)
  std::string why;       // why the cloud is sliced, when it is
  double slice_mm = 0;   // the slices' thickness, when sliced
  ss::calibrate::CalibResult grid;  // an organized cloud's cell from its grid, when sliced (grid.cell_mm > 0)
  bool grid_capped = false;         // ... made smaller so the densest part fits a cell
};

// Medians and the 90th percentile of samples (sorted in place).
float quantile(std::vector<float>& v, double q) {
  if (v.empty()) return 0.0f;
  const auto k = static_cast<std::size_t>(q * static_cast<double>(v.size() - 1));
  std::nth_element(v.begin(), v.begin() + static_cast<long>(k), v.end());
  return v[k];
}

// A camera frame (a depth camera's or a stereo pair's organized cloud, in the camera's frame) told
// from a scan by its geometry: the points are a pinhole's rays, so x/z is fixed down each column and
// y/z along each row, to 1% of the pixel pitch for 90% of neighbours, and all lie in front of the
// camera (z > 0). A scanner's profiles, stacked as rows, are not: their points sit on a moving laser
// plane. `rows` are the first rows, NaN slots included, so a column is an index.
bool camera_frame(const std::vector<std::vector<ss::Point>>& rows, std::string* why) {
  std::vector<float> u_along, u_down, v_along, v_down;
  std::size_t finite = 0, front = 0;
  for (std::size_t r = 0; r < rows.size(); ++r)
    for (std::size_t c = 0; c < rows[r].size(); ++c) {
      const ss::Point& p = rows[r][c];
      if (!ss::is_finite(p)) continue;
      ++finite;
      front += p.z_mm > 0.0f;
      if (r + 1 >= rows.size() || c + 1 >= rows[r].size() || c >= rows[r + 1].size()) continue;
      const ss::Point &n = rows[r][c + 1], &q = rows[r + 1][c];
      if (!ss::is_finite(n) || !ss::is_finite(q) || !(p.z_mm > 0.0f) || !(n.z_mm > 0.0f) || !(q.z_mm > 0.0f)) continue;
      const float pu = p.x_mm / p.z_mm, pv = p.y_mm / p.z_mm;
      u_along.push_back(std::fabs(n.x_mm / n.z_mm - pu));
      v_along.push_back(std::fabs(n.y_mm / n.z_mm - pv));
      u_down.push_back(std::fabs(q.x_mm / q.z_mm - pu));
      v_down.push_back(std::fabs(q.y_mm / q.z_mm - pv));
    }
  if (u_along.size() < 1000 || front < finite - finite / 20) return false;
  const float u_pitch = quantile(u_along, 0.5), v_pitch = quantile(v_down, 0.5);
  const float u_off = quantile(u_down, 0.9), v_off = quantile(v_along, 0.9);
  if (!(u_pitch > 0.0f && v_pitch > 0.0f && u_off <= 0.01f * u_pitch && v_off <= 0.01f * v_pitch)) return false;
  char buf[200];
  std::snprintf(buf, sizeof buf, "a camera frame (its points are a pinhole's rays: x/z fixed down each column, y/z along each row, "
                "to %.2g%% of the pixel pitch %.3g)", 100.0 * static_cast<double>(std::max(u_off / u_pitch, v_off / v_pitch)),
                static_cast<double>(u_pitch));
  *why = buf;
  return true;
}

// The cell of an organized cloud from its own grid: the spacing along its rows, the spacing
// between them (a point and the one below it), the range noise from second differences along
// rows, through the calibration's rule. Sliced, its slices have no such structure to measure.
// In a camera frame the spacing is taken across the ray (the camera at the origin): range noise,
// which lies along the ray, would otherwise read as spacing and grow the cells past what they hold
// where the scene is near.
ss::calibrate::CalibResult grid_cell(const std::vector<ss::Point>& all, std::size_t width, const ss::Config& cfg, bool camera,
                                     std::uint32_t cell_points, bool* capped) {
  std::vector<float> su, sv, noise;
  const std::size_t step = std::max<std::size_t>(1, all.size() >> 18);
  auto dist = [camera](const ss::Point& a, const ss::Point& b) {
    float dx = a.x_mm - b.x_mm, dy = a.y_mm - b.y_mm, dz = a.z_mm - b.z_mm;
    const float r2 = a.x_mm * a.x_mm + a.y_mm * a.y_mm + a.z_mm * a.z_mm;
    if (camera && r2 > 0.0f) {  // drop the component along the ray through a
      const float t = (dx * a.x_mm + dy * a.y_mm + dz * a.z_mm) / r2;
      dx -= t * a.x_mm;
      dy -= t * a.y_mm;
      dz -= t * a.z_mm;
    }
    return std::sqrt(dx * dx + dy * dy + dz * dz);
  };
  for (std::size_t i = 0; i < all.size(); i += step) {
    const ss::Point& p = all[i];
    if (!ss::is_finite(p)) continue;
    const bool right = i % width + 1 < width && ss::is_finite(all[i + 1]);
    if (right && dist(p, all[i + 1]) > 0.0f) su.push_back(dist(p, all[i + 1]));
    if (i + width < all.size() && ss::is_finite(all[i + width]) && dist(p, all[i + width]) > 0.0f) sv.push_back(dist(p, all[i + width]));
    if (right && i % width > 0 && ss::is_finite(all[i - 1])) {
      const ss::Point &a = all[i - 1], &b = all[i + 1];
      const float ex = p.x_mm - 0.5f * (a.x_mm + b.x_mm), ey = p.y_mm - 0.5f * (a.y_mm + b.y_mm), ez = p.z_mm - 0.5f * (a.z_mm + b.z_mm);
      noise.push_back(std::sqrt(ex * ex + ey * ey + ez * ez));
    }
  }
  // The median second difference is 0.826 sigma for Gaussian noise along the ray (calibration.cpp).
  ss::calibrate::CalibResult r = ss::calibrate::cell_rule(quantile(su, 0.5), quantile(sv, 0.5), quantile(noise, 0.5) / 0.826f,
                                                          {cfg.points_per_cell, cfg.feature_curvature});
  // A frame's density varies with the square of the range (a shelf at 0.7 m, a wall at 3 m: 20x):
  // the cell is no larger than its densest 1% fills to half of what a cell holds, so no cell
  // overflows and thins points unseen.
  const float dense = quantile(su, 0.01) * quantile(sv, 0.01);
  const float cap = std::sqrt(0.5f * static_cast<float>(cell_points) * dense);
  if (dense > 0.0f && cap < r.cell_mm) {
    r.cell_mm = cap;
    if (capped) *capped = true;
  }
  return r;
}

// A cloud to slice, read whole (`all`, in file order): the axis along which it extends furthest
// unless --travel-axis gave one; an organized cloud's cell from its grid unless --cell-mm gave one.
void choose_slicing(Choice& ch, ss::Config& cfg, const ss::io::CloudInfo& info, const std::vector<ss::Point>& all,
                    std::uint32_t cell_points) {
  if (ch.source != "given") {
    ch.axis = longest_axis(all);
    ch.source = "sliced";
    cfg.travel_axis = static_cast<std::uint8_t>(ch.axis);
  }
  if (info.organized && !(cfg.cell_mm > 0.0f) && info.width > 1 && all.size() == info.width * info.height) {
    if (!ch.camera) {  // --slice-mm: no row was looked at yet; the first rows decide, as when streaming
      std::vector<std::vector<ss::Point>> first;
      for (std::size_t r = 0; r < std::min<std::size_t>(info.height, kDetectLines); ++r)
        first.emplace_back(all.begin() + static_cast<long>(r * info.width), all.begin() + static_cast<long>((r + 1) * info.width));
      std::string why;
      ch.camera = camera_frame(first, &why);
    }
    ch.grid = grid_cell(all, info.width, cfg, ch.camera, cell_points, &ch.grid_capped);
    if (ch.grid.cell_mm > 0.0f) cfg.cell_mm = ch.grid.cell_mm;
  }
}

// Streams the file's scanlines; the first ones decide the travel axis unless it was given. Falls
// back to slicing (returns false, with the lines read so far in `held`) when they do not advance.
bool stream_lines(Input& in, ss::Config& cfg, const ss::Budget& bud, Choice& ch, std::vector<ss::Point>& held,
                  SimplifyPipeline* pl_out) {
  std::vector<std::vector<ss::Point>> first;
  std::vector<std::uint32_t> first_sensor;
  std::vector<ss::Point> line;
  if (ch.source != "given") {
    ss::calibrate::TravelAxisDetector det;
    while (first.size() < kDetectLines && in.next_line(line, bud.max_scanline)) {
      det.add(line.data(), line.size());
      first.push_back(line);
      first_sensor.push_back(in.line_sensor);
    }
    const auto v = det.verdict();
    ch.camera = in.info->organized && camera_frame(first, &ch.why);
    if (ch.camera || (v.decided && !v.advances)) {
      if (!ch.camera) ch.why = "the scanlines do not advance like a scan's";
      for (const auto& l : first) held.insert(held.end(), l.begin(), l.end());
      return false;
    }
    ch.axis = v.decided ? v.axis : cfg.travel_axis;
    ch.source = v.decided ? "detected" : "default";
    cfg.travel_axis = static_cast<std::uint8_t>(ch.axis);
  }
  *pl_out = make_pipeline(cfg, bud, in.out);
  std::uint32_t seq = 0;
  for (std::size_t k = 0; k < first.size(); ++k) pl_out->push(first[k].data(), first[k].size(), seq++, first_sensor[k]);
  while (in.next_line(line, bud.max_scanline)) pl_out->push(line.data(), line.size(), seq++, in.line_sensor);
  return true;
}

// How the cloud was cut into scanlines, and along which axis, on stderr.
void say_scanlines(const std::string& path, const ss::io::CloudInfo& info, const Choice& ch, const ss::Stats& s) {
  char buf[160];
  if (ch.slice) {
    std::snprintf(buf, sizeof buf, "%llu slices along %s, %.4g mm thick", static_cast<unsigned long long>(s.scanlines), axis_name(ch.axis),
                  ch.slice_mm);
    std::string msg = std::string(buf) + (ch.source == "given" ? " (--travel-axis)" : " (its longest axis)");
    if (ch.grid.cell_mm > 0.0f) {
      std::snprintf(buf, sizeof buf, "; cells of %.4g mm from its grid (%.3g mm along rows, %.3g mm between them, noise %.3g mm%s)",
                    static_cast<double>(ch.grid.cell_mm), static_cast<double>(ch.grid.line_spacing_mm),
                    static_cast<double>(ch.grid.travel_step_mm), static_cast<double>(ch.grid.noise_mm),
                    ch.grid_capped ? "; smaller, so its densest part fits a cell" : "");
      msg += buf;
    }
    say(path + ": scanlines: " + msg);
    return;
  }
  const std::string lines = info.organized ? std::string("rows")
                                            : "runs of its '" + info.extras[static_cast<std::size_t>(info.scan_property)].name + "' property";
  say(path + ": scanlines: " + lines + ", travel along " + axis_name(ch.axis) + " (" + ch.source + ")");
}

void print_stats(const SimplifyPipeline& pl, const ss::Config& cfg, const ss::io::CloudInfo& info, const Output& out, const Choice& ch,
                 const CloudUnits& units, const nlohmann::json& extra) {
  nlohmann::json j = stats_json(pl.stats(), pl.derived(), cfg, pl.stage_seconds(), pl.state_bytes());
  j["threads"] = out.opts->threads;
  // CPU time of the stage's work (threads 1: in push/flush; N: the lanes' steps, added), what a loaded
  // machine's scheduler does not stretch as it stretches `seconds`.
  j["stage_cpu_seconds"] = pl.stage_cpu_seconds();
  j["wall_seconds"] = out.wall_seconds;  // the streaming loop, file I/O included
  if (pl.split) {
    nlohmann::json lanes = nlohmann::json::array();
    for (std::uint32_t i = 0; i < pl.split->split().lanes(); ++i)
      lanes.push_back({{"lane_points_in", pl.split->split().stats(i).points_in}, {"busy_seconds", pl.split->lane_seconds(i)},
                       {"cpu_seconds", pl.split->lane_cpu_seconds(i)}});
    j["lanes"] = lanes;
    j["merge_seconds"] = pl.split->main_seconds();
    j["threads_started"] = pl.split->threads_started();  // N - 1: this thread is the N-th
  }
  if (extra.is_object()) j.update(extra);
  if (pl.filter) j.update(pl.filter->stats());
  j["input_format"] = ss::io::format_name(info.format);
  j["units"] = units.name;  // of the file (and OUT); the counters' lengths are mm
  j["units_from"] = units.from;
  j["travel_axis"] = axis_name(ch.axis);
  j["travel_axis_source"] = ch.source;
  j["scanlines_from"] = ch.slice ? "slices" : info.organized ? "rows" : "property";
  if (ch.slice) j["slice_mm"] = ch.slice_mm;
  if (info.organized) j["camera_frame"] = ch.camera;
  if (ch.grid.cell_mm > 0.0f)
    j["grid"] = {{"cell_mm", ch.grid.cell_mm}, {"row_spacing_mm", ch.grid.line_spacing_mm}, {"between_rows_mm", ch.grid.travel_step_mm},
                 {"noise_mm", ch.grid.noise_mm}, {"capped_by_density", ch.grid_capped}};
  // Each scanline's sensor (calibration measures each sensor's travel step; the feature mode and the
  // stream filter keep a ring of lines a sensor); without a sensor property, every line is sensor 0.
  j["sensors_from"] = ch.sensors && !ch.slice ? "property" : "none";
  if (out.label_prop >= 0) {
    j["weld_in"] = out.weld_in;
    j["weld_kept"] = out.weld_kept;
    j["weld_retention"] = out.weld_in ? static_cast<double>(out.weld_kept) / static_cast<double>(out.weld_in) : 0.0;
  }
  std::printf("%s\n", j.dump().c_str());
}

}  // namespace

Command add_simplify(CLI::App& app) {
  auto o = std::make_shared<SimplifyOptions>();
  CLI::App* c = app.add_subcommand("simplify", "reduce a cloud file (PLY, PCD, XYZ) to OUT (binary PLY, or PCD)");
  c->add_option("IN", o->in, "input cloud")->required();
  c->add_option("OUT", o->out, "output cloud (.ply, or .pcd)")->required();
  add_stage_options(c, &o->stage);
  add_stream_filter_options(c, &o->filt);
  c->add_option("--slice-mm", o->slice_mm, "slice thickness when the file has no scanlines; 0: about sqrt(N) slices")
      ->check(zero_or_within(1e-3, 1e6));
  add_units_option(c, &o->units, "length unit of the file (the core works in mm; OUT is written back in it)");
  c->add_option("--threads", o->threads, "threads for the stage: scanlines split by sensor (sensor % N), one simplifier a "
                 "thread, merged in input order; 1: one simplifier on this thread")->check(CLI::Range(1u, 16u))->capture_default_str();
  c->add_flag("--stats", o->stats, "one JSON object with the counters on stdout");
  c->add_option("--picture", o->picture, "a top view of the kept points (PNG: blue flat, red steep)");
  c->add_flag("--quiet", o->quiet, "no progress line");
  return {c, [o] { return simplify_file(*o); }};
}

int simplify_file(const SimplifyOptions& o) {
  refuse_outputs_over_inputs("simplify", {{"IN", o.in}}, {{"OUT", o.out}, {"--picture", o.picture}});
  ss::Config cfg = o.stage.config();
  const double slice_mm = o.slice_mm;
  std::string err;
  Input in;
  in.path = o.in;
  in.reader = ss::io::CloudReader::open(o.in, &err);
  if (!in.reader) die(err, 1);
  const ss::io::CloudInfo& info = in.reader->info();
  Output out;
  out.opts = &o;
  out.info = in.info = &info;
  in.out = &out;
  const CloudUnits units = cloud_units(o.units, o.in, info);
  say_units(o.in, units);
  in.to_mm = units.to_mm;
  out.from_mm = 1.0f / in.to_mm;
  if (info.extras_stride > kMaxExtrasBytes)
    die(o.in + ": " + std::to_string(info.extras_stride) + " bytes of extra properties a point; simplify carries at most " +
            std::to_string(kMaxExtrasBytes), 1);
  for (std::size_t i = 0; i < info.extras.size(); ++i)
    if (info.extras[i].name == "label") out.label_prop = static_cast<int>(i);
    else if (info.extras[i].name == "sensor" || info.extras[i].name == "sensor_id") in.sensor_prop = static_cast<int>(i);
  out.writer = ss::io::CloudWriter::create(o.out, info.extras, &err, true, units.name);
  if (!out.writer) die(err, 1);
  std::unique_ptr<Picture> pic;
  if (!o.picture.empty()) out.picture = (pic = std::make_unique<Picture>()).get();
  Progress progress(!o.quiet);
  in.progress = &progress;

  Choice ch;
  ch.axis = cfg.travel_axis;
  ch.source = o.stage.axis_given() ? "given" : "default";
  ch.slice = slice_mm > 0 || !(info.organized || info.scan_property >= 0);
  ch.sensors = in.sensor_prop >= 0 && !info.organized;  // rows: one sensor's frame
  ss::Budget bud;
  if (info.organized && info.width > kMaxRowPoints)
    die(o.in + ": rows of " + std::to_string(info.width) + " points (WIDTH); simplify streams organized rows of at most " +
            std::to_string(kMaxRowPoints), 1);
  if (info.organized) bud.max_scanline = static_cast<std::uint32_t>(std::max<std::size_t>(info.width, 1024));
  const bool feature = cfg.mode == ss::Mode::kFeature;
  if (feature && !info.organized) bud.max_scanline = 8192;  // its line rings are 13 x this a sensor
  SimplifyPipeline pl;
  std::vector<ss::Point> all;
  const auto wall0 = Clock::now();
  if (!ch.slice) {
    // Extras come back from a ring by ordinal: bound how long a cell may live so none is overwritten.
    // (The feature scan holds 3 lines a sensor ring before the window sees them.)
    const std::uint32_t held_lines = 2u + (feature ? ss::feature::ring_lines(bud.feature_line_stride) * bud.feature_rings : 0u);
    // --threads: what each lane's input holds more, and a lane's cell age counts its own points only.
    const std::uint64_t held = bud.calib_points + std::uint64_t{held_lines} * bud.max_scanline + 4096 +
                               (o.threads > 1 ? std::uint64_t{o.threads} * SplitStage::input_points(bud, true) : 0);
    if (held * 2 > kRing)  // the ring must outlive the lines the stage holds, with room for the cells' age
      die(o.in + ": rows of " + std::to_string(bud.max_scanline) + " points are too wide to stream (" + std::to_string(held_lines) +
              " held rows must fit half of a ring of " + std::to_string(kRing) + " points); give --slice-mm to cut slices", 1);
    cfg.max_cell_age_points = static_cast<std::uint32_t>((kRing - held) / o.threads);
    if (o.threads > 1) out.read_ordinal = &in.ordinal;
    if (info.extras_stride) out.ring.resize(kRing * info.extras_stride);
    if (!stream_lines(in, cfg, bud, ch, all, &pl)) {
      ch.slice = true;
      say(o.in + ": " + ch.why + ": cutting the cloud into slices");
      // The ring holds the extras of what was read: move them to ordinal order.
      std::vector<unsigned char> ex_all(in.ordinal * info.extras_stride);
      for (std::uint64_t k = 0; k < in.ordinal && info.extras_stride; ++k)
        std::memcpy(ex_all.data() + k * info.extras_stride, out.ring.data() + (k & (kRing - 1)) * info.extras_stride, info.extras_stride);
      out.ring = std::move(ex_all);
    }
  }
  if (ch.slice) {
    cfg.max_cell_age_points = 0;
    in.read_rest(all, out.ring);
    out.whole = true;
    choose_slicing(ch, cfg, info, all, bud.points_per_cell);
    cfg.feature_grid = true;  // slices have no scanline structure: the feature mode's neighbours from a grid
    // Along a slice there is no range noise to measure (second differences of points sorted by one
    // coordinate are the surface's shape): the feature mode's cell, and so its reach, from spacing.
    if (feature) cfg.feature_curvature = 0.0f;
    pl = make_pipeline(cfg, bud, &out);
    ch.slice_mm = push_slices(pl, all, ch.axis, slice_mm, bud.max_scanline, feature);
  }
  pl.flush();
  out.wall_seconds = std::chrono::duration<double>(Clock::now() - wall0).count();
  progress.done();
  if (out.stale)
    die(o.in + ": " + std::to_string(out.stale) + " kept points came out after their extra properties left the ring (--threads " +
            std::to_string(o.threads) + " with sensors streaming at very different rates?); the output is wrong: use --threads 1", 1);
  if (out.failed) die(out.err, 1);
  if (!out.writer->close(&err)) die(err, 1);
  if (pic && !pic->write(o.picture, &err)) die(err, 1);
  const ss::Stats s = pl.stats();
  if (pl.split && pl.split->split().lines_refused())
    std::fprintf(stderr, "seamstream: %s: %llu scanlines (%llu points) too long for the lanes' input were dropped\n", o.in.c_str(),
                 static_cast<unsigned long long>(pl.split->split().lines_refused()),
                 static_cast<unsigned long long>(pl.split->split().points_refused()));
  if (!s.balanced()) die("internal error: the counters do not add up", 3);
  say_scanlines(o.in, info, ch, s);
  warn_on_loss(s, o.in, std::string("with the ") + (ch.slice ? "slices" : "scanlines") + " taken along " + axis_name(ch.axis) +
                           "; try --travel-axis x|y|z, or --slice-mm to cut the cloud into slices");
  warn_on_target(s, cfg.target_keep, o.in);
  warn_on_full_cells(s, pl.derived().cell_mm, bud.points_per_cell, o.in,
                     "try a smaller --cell-mm, or --units m if the file is in metres");
  const nlohmann::json extra = o.finish ? o.finish() : nlohmann::json();
  if (o.stats) print_stats(pl, cfg, info, out, ch, units, extra);
  return 0;
}

}  // namespace cli
