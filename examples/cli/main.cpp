// seamstream command-line tool.
//
//   seamstream simplify IN OUT [options]   reduce a PLY / PCD / XYZ cloud
//   seamstream sim OUT.ply [options]       write a simulated T-profile scan
//   seamstream demo [options]              simulated scan through the pipeline, figures printed
//   seamstream table2 [options]            the paper's Table 2 on the simulator (five methods)
//   seamstream bench-memory --scale N      peak RSS of a streamed scan N times the default length
//
// Run `seamstream help` for the options.
#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <map>
#include <memory>
#include <numeric>
#include <string>
#include <vector>

#include "cli_common.hpp"
#include "picture.hpp"
#include "seamstream/drivers/cloud_io.hpp"
#include "seamstream/host/harness.hpp"
#include "seamstream/host/sim.hpp"
#include "seamstream/simplifier.hpp"

using namespace cli;

namespace {

const char* kUsage = R"(seamstream - scanner-side point cloud simplification for T-profile weld seams

usage:
  seamstream simplify IN OUT [options]   reduce a cloud file (PLY ascii/binary, PCD ascii/binary/
                                         binary_compressed, XYZ text) to OUT (binary PLY, or PCD
                                         when OUT ends in .pcd)
  seamstream sim OUT.ply [sim options]   write a simulated T-profile scan (label, sensor, profile
                                         properties per point)
  seamstream sim --udp HOST:PORT --rate HZ [--encoding int16|xyz] [--loops N] [--intensity] [sim options]
                                         the scanner emulator: the simulated scan as SSPF packets
                                         at a real-time profile rate (per sensor)
  seamstream record --source udp://ADDR:PORT --out FILE.pcap [--seconds S] [--count N] [--idle-ms MS]
                                         record datagrams into a classic pcap file
  seamstream run --source udp://ADDR:PORT | pcap:FILE | file:CLOUD [--out FILE.ply] [--stats]
                 [--speed X] [--seconds S] [--idle-ms MS] [--scanner IP:PORT] [--deliver-incomplete]
                                         live, replayed (paced at X times the recorded timing, 0 for
                                         as fast as possible) or file input through the pipeline;
                                         --stats adds the driver's counters; VLP-16 data packets
                                         (port 2368) in a pcap are decoded too
                 [--sink udp://HOST:PORT [--key FILE] [--budget-bps N] [--frame-bytes N] [--quantum-mm Q]]
                                         send the reduced cloud to the robot (SSRF frames, CRC-32C,
                                         SecOC-style MAC with --key, never more than N bit/s)
  seamstream receive --source udp://ADDR:PORT [--key FILE] [--out FILE.ply] [--stats] [--idle-ms MS]
                                         the robot side: frames checked, authenticated, decoded
  seamstream keygen FILE                 a fresh 32-byte pre-shared key (hex)
  seamstream bench-link [--budget-bps N] [--link can|canfd|udp] [--profile-rate HZ] [sim options]
                                         the simulated scan over a modelled link of that budget
                                         (scan time): what the robot receives, weld retention
  seamstream demo [sim options]          stream the simulated default scan through the pipeline,
                                         print its figures and the five-method comparison
  seamstream table2 [--error] [--target-keep F] [sim options]
                                         the paper's Table 2 on the simulator, as a table
  seamstream bench-memory [--scale N]    stream a scan N times the default length without storing
                                         it and print the peak RSS
  seamstream help

simplify options:
  --mode octree|bbox|random|gravity|curvature   method (default octree, the paper's)
  --cell-mm F        cell side d0 (default: derived from the point spacing)
  --sub-mm F         sub-cube side s of the gravity centres (default: derived per cell)
  --flat-keep F      random keep rate in flat cells (default 0.5)
  --steep-keep F     fraction a steep cell keeps when --sub-mm is not given (default 0.9)
  --threshold F      curvature threshold factor (default 1.0)
  --threshold-mode auto|mean   reference: 4.5 x running median (auto) or the running mean (paper)
  --dilate cross|full|none     neighbours a steep cell makes steep: 8 in its cross-section
                     (default), all 26, or none (the paper's per-cell classification)
  --target-keep F    adapt the rates so the kept fraction converges on F
  --seed N           seed of the random sampling (default 1)
  --travel-axis x|y|z  axis the scanner moves along (default x)
  --slice-mm F       slice thickness when the file has no scanlines (default: about sqrt(N) slices)
  --units mm|m       length unit of the file (default mm; PCL's sample data is in metres). The
                     core works in mm; OUT is written back in the file's unit
  --stats            print one JSON object with the counters on stdout
  --picture FILE.png write a top view of the kept points (blue flat, red steep)
  --quiet            no progress line

sim options:
  --length-mm --flange-width-mm --web-height-mm --weld-leg-mm --convexity-mm --step-mm
  --points-per-profile N --sensors 1|2 --noise-mm --dropout --outlier --tilt-deg --warp-mm
  --sensor-tilt-deg --standoff-mm --seed N
)";

// ------------------------------------------------------------------------------------------------
// simplify

constexpr std::size_t kRingBits = 21;  // extras kept for the newest 2^21 input points
constexpr std::size_t kRing = std::size_t{1} << kRingBits;

struct SimplifyRun {
  std::unique_ptr<ss::io::CloudWriter> writer;
  const ss::io::CloudInfo* info = nullptr;
  std::vector<unsigned char> ring;      // extras by ordinal % kRing (streaming) or by ordinal (whole)
  bool whole = false;                   // extras indexed directly (slice mode)
  std::vector<ss::Point> out_pts;
  std::vector<std::uint8_t> out_cls;
  std::vector<unsigned char> out_ex;
  std::string err;
  bool failed = false;
  int label_prop = -1;
  float from_mm = 1.0f;  // back to the file's unit
  std::uint64_t weld_in = 0, weld_kept = 0;
  Picture* picture = nullptr;

  static void on_emit(void* ctx, const ss::Point* pts, std::size_t n, const ss::CellInfo& cell) {
    auto* r = static_cast<SimplifyRun*>(ctx);
    r->out_pts.insert(r->out_pts.end(), pts, pts + n);
    r->out_cls.insert(r->out_cls.end(), n, static_cast<std::uint8_t>(cell.cls));
  }

  void drain() {
    if (out_pts.empty() || failed) return;
    const std::size_t stride = info->extras_stride;
    out_ex.resize(out_pts.size() * stride);
    for (std::size_t i = 0; i < out_pts.size(); ++i) {
      const std::size_t slot = whole ? out_pts[i].tag : (out_pts[i].tag & (kRing - 1));
      if (stride) std::memcpy(out_ex.data() + i * stride, ring.data() + slot * stride, stride);
      if (label_prop >= 0 && std::lround(ss::io::extra_value(out_ex.data() + i * stride, info->extras[static_cast<std::size_t>(label_prop)])) == 3)
        ++weld_kept;
      if (picture) picture->add(out_pts[i], out_cls[i]);
      if (from_mm != 1.0f) {
        out_pts[i].x_mm *= from_mm;
        out_pts[i].y_mm *= from_mm;
        out_pts[i].z_mm *= from_mm;
      }
    }
    if (!writer->write(out_pts.data(), out_cls.data(), stride ? out_ex.data() : nullptr, out_pts.size(), &err))
      failed = true;
    out_pts.clear();
    out_cls.clear();
  }
};

int cmd_simplify(const Args& a) {
  check_known(a, {"--mode", "--cell-mm", "--sub-mm", "--flat-keep", "--steep-keep", "--threshold", "--threshold-mode",
                  "--target-keep", "--seed", "--travel-axis", "--slice-mm", "--dilate", "--units", "--stats", "--quiet", "--picture"});
  if (a.pos.size() != 2) die("simplify needs IN and OUT (see 'seamstream help')");
  ss::Config cfg = stage_config(a);
  std::string err;
  auto reader = ss::io::CloudReader::open(a.pos[0], &err);
  if (!reader) die(err, 1);
  const ss::io::CloudInfo& info = reader->info();

  SimplifyRun run;
  run.info = &info;
  for (std::size_t i = 0; i < info.extras.size(); ++i)
    if (info.extras[i].name == "label") run.label_prop = static_cast<int>(i);
  run.writer = ss::io::CloudWriter::create(a.pos[1], info.extras, &err);
  if (!run.writer) die(err, 1);
  std::unique_ptr<Picture> pic;
  if (a.has("--picture")) {
    pic = std::make_unique<Picture>();
    run.picture = pic.get();
  }

  const std::string units = a.get("--units", "mm");
  if (units != "mm" && units != "m") die("--units: '" + units + "' is not mm or m");
  const float to_mm = units == "m" ? 1000.0f : 1.0f;
  run.from_mm = 1.0f / to_mm;
  auto scale_in = [&](ss::Point* p, std::size_t n) {
    if (to_mm == 1.0f) return;
    for (std::size_t i = 0; i < n; ++i) {
      p[i].x_mm *= to_mm;
      p[i].y_mm *= to_mm;
      p[i].z_mm *= to_mm;
    }
  };
  ss::Budget bud;
  const std::size_t stride = info.extras_stride;
  // Scanlines: rows of an organized cloud, runs of a profile/scanline property, or slices.
  enum { kRows, kRuns, kSlices } how = info.organized ? kRows : (info.scan_property >= 0 ? kRuns : kSlices);
  if (how == kRows) bud.max_scanline = static_cast<std::uint32_t>(std::max<std::size_t>(info.width, 1024));
  if (how != kSlices) {
    // Extras come back from a ring by ordinal: bound how long a cell may live so none is overwritten.
    const std::size_t hold = bud.calib_points + 2u * bud.max_scanline + 4096;
    cfg.max_cell_age_points = static_cast<std::uint32_t>(kRing - hold);
    if (stride) run.ring.resize(kRing * stride);
  }
  std::string herr;
  auto harness = ss::Harness::make(cfg, bud, &herr, &SimplifyRun::on_emit, &run);
  if (!harness) die(herr);
  ss::Simplifier* stage = &harness->stage();

  Progress progress(!a.has("--quiet"));
  double seconds = 0;
  std::uint64_t ordinal = 0;
  auto push = [&](const ss::Point* pts, std::size_t n, std::uint32_t seq) {
    ss::Scanline l;
    l.header.sequence = seq;
    l.points = pts;
    l.count = n;
    const auto t0 = Clock::now();
    (void)stage->push(l);
    seconds += std::chrono::duration<double>(Clock::now() - t0).count();
    run.drain();
  };
  auto count_weld = [&](const unsigned char* ex, std::size_t n) {
    if (run.label_prop < 0) return;
    for (std::size_t i = 0; i < n; ++i)
      if (std::lround(ss::io::extra_value(ex + i * stride, info.extras[static_cast<std::size_t>(run.label_prop)])) == 3)
        ++run.weld_in;
  };

  if (how != kSlices) {
    const std::size_t batch = how == kRows ? info.width : 4096;
    std::vector<ss::Point> pts(std::max<std::size_t>(batch, 1));
    std::vector<unsigned char> ex(std::max<std::size_t>(batch, 1) * std::max<std::size_t>(stride, 1));
    std::vector<ss::Point> line;
    double cur_scan = std::nan("");
    std::uint32_t seq = 0;
    for (;;) {
      const long got = reader->read(pts.data(), stride ? ex.data() : nullptr, batch, &err);
      if (got < 0) die(err, 1);
      if (got == 0) break;
      const std::size_t n = static_cast<std::size_t>(got);
      count_weld(ex.data(), n);
      scale_in(pts.data(), n);
      for (std::size_t i = 0; i < n; ++i) {
        pts[i].tag = static_cast<std::uint32_t>(ordinal);
        if (stride) std::memcpy(run.ring.data() + (ordinal & (kRing - 1)) * stride, ex.data() + i * stride, stride);
        ++ordinal;
      }
      if (how == kRows) {
        push(pts.data(), n, seq++);
      } else {
        const ss::io::Property& sp = info.extras[static_cast<std::size_t>(info.scan_property)];
        for (std::size_t i = 0; i < n; ++i) {
          const double v = ss::io::extra_value(ex.data() + i * stride, sp);
          if (!line.empty() && v != cur_scan) {
            push(line.data(), line.size(), seq++);
            line.clear();
          }
          cur_scan = v;
          line.push_back(pts[i]);
          if (line.size() >= bud.max_scanline) {
            push(line.data(), line.size(), seq++);
            line.clear();
          }
        }
      }
      progress.update(reader->file_size() ? static_cast<double>(reader->position()) / static_cast<double>(reader->file_size()) : 0.0,
                      ordinal);
      if (run.failed) die(run.err, 1);
    }
    if (!line.empty()) push(line.data(), line.size(), seq++);
  } else {
    // No scanlines in the file: read it whole, sort along the travel axis and cut slices.
    std::vector<ss::Point> all;
    std::vector<unsigned char> ex_all;
    std::vector<ss::Point> pts(65536);
    std::vector<unsigned char> ex(65536 * std::max<std::size_t>(stride, 1));
    for (;;) {
      const long got = reader->read(pts.data(), stride ? ex.data() : nullptr, pts.size(), &err);
      if (got < 0) die(err, 1);
      if (got == 0) break;
      const std::size_t n = static_cast<std::size_t>(got);
      count_weld(ex.data(), n);
      scale_in(pts.data(), n);
      for (std::size_t i = 0; i < n; ++i) pts[i].tag = static_cast<std::uint32_t>(all.size() + i);
      all.insert(all.end(), pts.begin(), pts.begin() + static_cast<long>(n));
      ex_all.insert(ex_all.end(), ex.begin(), ex.begin() + static_cast<long>(n * stride));
      progress.update(reader->file_size() ? static_cast<double>(reader->position()) / static_cast<double>(reader->file_size()) : 0.0,
                      all.size());
    }
    run.ring = std::move(ex_all);
    run.whole = true;
    ordinal = all.size();
    auto tcoord = [&](const ss::Point& p) { return cfg.travel_axis == 0 ? p.x_mm : cfg.travel_axis == 1 ? p.y_mm : p.z_mm; };
    auto bcoord = [&](const ss::Point& p) { return cfg.travel_axis == 0 ? p.y_mm : p.x_mm; };
    // NaN points sort last and go in as their own scanline (they are rejected and counted).
    std::stable_sort(all.begin(), all.end(), [&](const ss::Point& p, const ss::Point& q) {
      const float a1 = tcoord(p), b1 = tcoord(q);
      if (std::isnan(a1)) return false;
      if (std::isnan(b1)) return true;
      return a1 < b1;
    });
    std::size_t finite = 0;
    while (finite < all.size() && !std::isnan(tcoord(all[finite]))) ++finite;
    double slice = num(a, "--slice-mm", 0);
    if (!(slice > 0) && finite > 1) {
      const double extent = static_cast<double>(tcoord(all[finite - 1]) - tcoord(all[0]));
      slice = extent / std::max(1.0, std::sqrt(static_cast<double>(finite)));  // ~sqrt(N) points a slice
      if (!(slice > 0)) slice = 1.0;
    }
    std::uint32_t seq = 0;
    std::size_t i = 0;
    while (i < finite) {
      std::size_t j = i;
      const double lim = static_cast<double>(tcoord(all[i])) + slice;
      while (j < finite && static_cast<double>(tcoord(all[j])) < lim && j - i < bud.max_scanline) ++j;
      std::sort(all.begin() + static_cast<long>(i), all.begin() + static_cast<long>(j),
                [&](const ss::Point& p, const ss::Point& q) { return bcoord(p) < bcoord(q); });
      push(all.data() + i, j - i, seq++);
      i = j;
      if (run.failed) die(run.err, 1);
    }
    for (std::size_t k = finite; k < all.size(); k += bud.max_scanline)
      push(all.data() + k, std::min<std::size_t>(bud.max_scanline, all.size() - k), seq++);
  }
  {
    const auto t0 = Clock::now();
    (void)stage->flush();
    seconds += std::chrono::duration<double>(Clock::now() - t0).count();
    run.drain();
  }
  progress.done();
  if (run.failed) die(run.err, 1);
  if (!run.writer->close(&err)) die(err, 1);
  if (pic && !pic->write(a.get("--picture"), &err)) die(err, 1);
  const ss::Stats& s = stage->stats();
  if (!s.balanced()) die("internal error: the counters do not add up", 3);
  if (a.has("--stats")) {
    std::string extra = ",\"input_format\":\"" + std::string(ss::io::format_name(info.format)) + "\"";
    if (run.label_prop >= 0) {
      char b[160];
      std::snprintf(b, sizeof b, ",\"weld_in\":%llu,\"weld_kept\":%llu,\"weld_retention\":%.6f",
                    static_cast<unsigned long long>(run.weld_in), static_cast<unsigned long long>(run.weld_kept),
                    run.weld_in ? static_cast<double>(run.weld_kept) / static_cast<double>(run.weld_in) : 0.0);
      extra += b;
    }
    print_stats_json(stdout, s, stage->derived(), cfg, seconds, stage->state_bytes(), extra);
  }
  return 0;
}

// ------------------------------------------------------------------------------------------------
// sim

int cmd_sim(const Args& a) {
  if (a.has("--udp")) return cmd_sim_udp(a);
  check_known(a, {SIM_OPTIONS, "--quiet"});
  if (a.pos.size() != 1) die("sim needs OUT.ply");
  const ss::SimConfig sc = sim_config(a);
  ss::ProfileSim sim(sc);
  std::vector<ss::io::Property> props = {{"intensity", {'F', 4}, 0}, {"label", {'U', 1}, 4}, {"sensor", {'U', 1}, 5},
                                         {"profile", {'U', 4}, 6}};
  std::string err;
  auto w = ss::io::CloudWriter::create(a.pos[0], props, &err, false);
  if (!w) die(err, 1);
  std::vector<ss::Point> buf(sim.max_points());
  std::vector<unsigned char> ex(sim.max_points() * 10);
  ss::Scanline l;
  Progress progress(!a.has("--quiet"));
  std::size_t lines = 0;
  while (sim.next(buf.data(), &l)) {
    for (std::size_t i = 0; i < l.count; ++i) {
      unsigned char* e = ex.data() + i * 10;
      std::memcpy(e, &buf[i].intensity, 4);
      e[4] = static_cast<unsigned char>(ss::sim_label(buf[i].tag));
      e[5] = static_cast<unsigned char>(ss::sim_sensor(buf[i].tag));
      const std::uint32_t seq = l.header.sequence;
      std::memcpy(e + 6, &seq, 4);
    }
    if (!w->write(buf.data(), nullptr, ex.data(), l.count, &err)) die(err, 1);
    progress.update(static_cast<double>(++lines) / static_cast<double>(sim.scanlines()), w->written());
  }
  progress.done();
  if (!w->close(&err)) die(err, 1);
  std::fprintf(stderr, "seamstream: wrote %llu points in %zu scanlines to %s\n",
               static_cast<unsigned long long>(w->written()), lines, a.pos[0].c_str());
  return 0;
}

// ------------------------------------------------------------------------------------------------
// demo and table2

void print_table2(const std::vector<ss::MethodResult>& rows, bool with_error) {
  std::printf("%-26s", "method");
  for (const auto& r : rows) std::printf(" %12s", ss::mode_name(r.mode));
  std::printf("\n%-26s", "scanline slots");
  for (const auto& r : rows) std::printf(" %12zu", r.slots);
  std::printf("\n%-26s", "total points (measured)");
  for (const auto& r : rows) std::printf(" %12zu", r.points_in);
  std::printf("\n%-26s", "remaining points");
  for (const auto& r : rows) std::printf(" %12zu", r.points_out);
  std::printf("\n%-26s", "reduction rate");
  for (const auto& r : rows) std::printf(" %11.2f%%", 100.0 * r.reduction_rate);
  std::printf("\n%-26s", "weld-zone retention");
  for (const auto& r : rows) std::printf(" %11.2f%%", 100.0 * r.weld.rate());
  if (with_error) {
    std::printf("\n%-26s", "error max (mm)");
    for (const auto& r : rows) std::printf(" %12.4f", r.error.max_mm);
    std::printf("\n%-26s", "error mean (mm)");
    for (const auto& r : rows) std::printf(" %12.4f", r.error.mean_mm);
    std::printf("\n%-26s", "error RMS (mm)");
    for (const auto& r : rows) std::printf(" %12.4f", r.error.rms_mm);
    std::printf("\n%-26s", "surface error max (mm)");
    for (const auto& r : rows) std::printf(" %12.4f", r.error_surface.max_mm);
    std::printf("\n%-26s", "surface error mean (mm)");
    for (const auto& r : rows) std::printf(" %12.4f", r.error_surface.mean_mm);
    std::printf("\n%-26s", "surface error RMS (mm)");
    for (const auto& r : rows) std::printf(" %12.4f", r.error_surface.rms_mm);
  }
  std::printf("\n%-26s", "pipeline time (s)");
  for (const auto& r : rows) std::printf(" %12.4f", r.seconds);
  std::printf("\n%-26s", "throughput (Mpts/s)");
  for (const auto& r : rows) std::printf(" %12.1f", static_cast<double>(r.points_in) / r.seconds / 1e6);
  std::printf("\n");
}

std::vector<ss::MethodResult> table2(const ss::SimConfig& sc, float target, bool with_error) {
  std::vector<ss::MethodResult> rows;
  for (ss::Mode m : {ss::Mode::kOctreeCurvature, ss::Mode::kBoundingBox, ss::Mode::kRandom, ss::Mode::kGravity,
                     ss::Mode::kCurvatureSampling}) {
    std::fprintf(stderr, "seamstream: running %s...\n", ss::mode_name(m));
    rows.push_back(ss::run_method_on_sim(sc, m, target, with_error));
  }
  return rows;
}

int cmd_table2(const Args& a) {
  check_known(a, {SIM_OPTIONS, "--error", "--target-keep"});
  const ss::SimConfig sc = sim_config(a);
  const float target = static_cast<float>(num(a, "--target-keep", 0.15));
  const auto rows = table2(sc, target, a.has("--error"));
  print_table2(rows, a.has("--error"));
  std::printf("octree / bbox weld-zone retention: %.2fx\n", rows[0].weld.rate() / std::max(1e-9, rows[1].weld.rate()));
  return 0;
}

int cmd_demo(const Args& a) {
  check_known(a, {SIM_OPTIONS, "--no-error", "--picture"});
  const ss::SimConfig sc = sim_config(a);
  std::printf("seamstream demo: simulated T-profile plate, %.0f mm long, flange %.0f mm, web %.0f mm, fillet legs %.1f mm,\n"
              "  %u sensor(s) x %u points per profile, a profile every %.2f mm, range noise %.3f mm\n\n",
              static_cast<double>(sc.length_mm), static_cast<double>(sc.flange_width_mm), static_cast<double>(sc.web_height_mm),
              static_cast<double>(sc.weld_leg_mm), sc.sensors, sc.points_per_profile,
              static_cast<double>(sc.travel_step_mm), static_cast<double>(sc.range_noise_mm));

  // 1. The default configuration, streamed scanline by scanline.
  ss::Config cfg;
  std::string err;
  auto h = ss::Harness::make(cfg, ss::budget_for_sim(sc), &err);
  if (!h) die(err);
  h->collect = a.has("--picture");  // counting only, unless a picture needs the points
  if (h->collect) {
    h->kept.reserve(ss::ProfileSim(sc).scanlines() * sc.points_per_profile);
    h->kept_class.reserve(h->kept.capacity());
  }
  ss::ProfileSim sim(sc);
  std::vector<ss::Point> buf(sim.max_points());
  std::vector<double> lat;
  lat.reserve(sim.scanlines());
  std::uint64_t weld_in = 0;
  ss::Scanline l;
  double seconds = 0;
  while (sim.next(buf.data(), &l)) {
    for (std::size_t i = 0; i < l.count; ++i) weld_in += ss::sim_label(buf[i].tag) == ss::SimLabel::kWeld;
    const auto t0 = Clock::now();
    (void)h->stage().push(l);
    const double dt = std::chrono::duration<double>(Clock::now() - t0).count();
    seconds += dt;
    lat.push_back(dt * 1e6);
  }
  {
    const auto t0 = Clock::now();
    (void)h->stage().flush();
    seconds += std::chrono::duration<double>(Clock::now() - t0).count();
  }
  const std::uint64_t weld_kept = h->emitted_weld;
  const ss::Stats& s = h->stage().stats();
  const ss::Derived& d = h->stage().derived();
  std::sort(lat.begin(), lat.end());
  std::printf("default configuration (paper method: flat keep 0.5, steep cells keep their gravity centres):\n");
  std::printf("  points in %llu, kept %llu (%.1f%%: %llu flat, %llu steep), represented %llu, rejected %llu "
              "(%llu NaN/dropout, %llu outside, %llu late, %llu budget)\n",
              static_cast<unsigned long long>(s.points_in), static_cast<unsigned long long>(s.kept()),
              100.0 * static_cast<double>(s.kept()) / static_cast<double>(s.points_in),
              static_cast<unsigned long long>(s.kept_flat), static_cast<unsigned long long>(s.kept_steep),
              static_cast<unsigned long long>(s.represented), static_cast<unsigned long long>(s.rejected_total()),
              static_cast<unsigned long long>(s.rejected_nonfinite), static_cast<unsigned long long>(s.rejected_outside),
              static_cast<unsigned long long>(s.rejected_late), static_cast<unsigned long long>(s.rejected_budget));
  std::printf("  counters balance: %s\n", s.balanced() ? "yes (in = kept + represented + rejected)" : "NO");
  std::printf("  derived: cell %.3f mm from %.3f mm line spacing and %.3f mm travel step; curvature threshold %.4f /mm "
              "(median %.4f, mean %.4f)\n",
              static_cast<double>(d.cell_mm), static_cast<double>(d.line_spacing_mm), static_cast<double>(d.travel_step_mm),
              static_cast<double>(d.threshold), static_cast<double>(d.curvature_median), static_cast<double>(d.curvature_mean));
  std::printf("  cells: %llu flat, %llu steep, %llu too sparse to fit\n", static_cast<unsigned long long>(s.cells_flat),
              static_cast<unsigned long long>(s.cells_steep), static_cast<unsigned long long>(s.cells_sparse));
  std::printf("  weld-zone retention %.1f%% (%llu of %llu weld-zone points)\n",
              100.0 * static_cast<double>(weld_kept) / static_cast<double>(std::max<std::uint64_t>(weld_in, 1)),
              static_cast<unsigned long long>(weld_kept), static_cast<unsigned long long>(weld_in));
  std::printf("  pipeline %.3f s, %.1f M points/s; per-scanline push latency median %.1f us, p99 %.1f us, max %.1f us\n",
              seconds, static_cast<double>(s.points_in) / seconds / 1e6, lat[lat.size() / 2],
              lat[static_cast<std::size_t>(0.99 * static_cast<double>(lat.size() - 1))], lat.back());
  std::printf("  memory: state %zu bytes (the whole budget, fixed at start-up); peak live cells %llu, live points %llu\n\n",
              h->stage().state_bytes(), static_cast<unsigned long long>(s.peak_live_cells),
              static_cast<unsigned long long>(s.peak_live_points));
  if (a.has("--picture")) {
    Picture pic;
    for (std::size_t i = 0; i < h->kept.size(); ++i) pic.add(h->kept[i], h->kept_class[i]);
    if (!pic.write(a.get("--picture"), &err)) die(err, 1);
    std::printf("  picture of the kept points: %s\n\n", a.get("--picture").c_str());
  }
  h.reset();

  // 2. The paper's Table 2: all five methods at the same reduction rate.
  std::printf("Table 2 on this scan: five methods at the same reduction rate (target 15%%):\n");
  const bool with_error = !a.has("--no-error");
  const auto rows = table2(sc, 0.15f, with_error);
  print_table2(rows, with_error);
  std::printf("octree-curvature retains %.2fx the weld-zone fraction of the bounding-box method (paper: 30.31%% vs 10.61%%, 2.86x)\n",
              rows[0].weld.rate() / std::max(1e-9, rows[1].weld.rate()));
  return 0;
}

// ------------------------------------------------------------------------------------------------
// bench-memory: the pipeline's peak RSS must not grow with the scan's length.

void discard(void* ctx, const ss::Point*, std::size_t n, const ss::CellInfo&) { *static_cast<std::uint64_t*>(ctx) += n; }

int cmd_bench_memory(const Args& a) {
  check_known(a, {"--scale"});
  const double scale = num(a, "--scale", 1);
  if (!(scale > 0)) die("--scale must be positive");
  ss::SimConfig sc;
  sc.length_mm = static_cast<float>(sc.length_mm * scale);
  ss::ProfileSim sim(sc);
  ss::Config cfg;
  const ss::Budget bud = ss::budget_for_sim(sc);
  std::uint64_t kept = 0;
  std::string err;
  auto h = ss::Harness::make(cfg, bud, &err, discard, &kept);
  if (!h) die(err);
  ss::Simplifier* s = &h->stage();
  const std::size_t need = s->state_bytes();
  std::vector<ss::Point> buf(sim.max_points());
  ss::Scanline l;
  while (sim.next(buf.data(), &l)) (void)s->push(l);
  (void)s->flush();
  std::printf("{\"scale\":%g,\"points_in\":%llu,\"points_out\":%llu,\"state_bytes\":%zu,\"peak_rss_mib\":%.1f,\"balanced\":%s}\n",
              scale, static_cast<unsigned long long>(s->stats().points_in), static_cast<unsigned long long>(kept), need,
              peak_rss_mib(), s->stats().balanced() ? "true" : "false");
  return 0;
}

}  // namespace

int cli::cmd_simplify_from(const Args& a) { return cmd_simplify(a); }

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fputs(kUsage, stderr);
    return 2;
  }
  const std::string cmd = argv[1];
  const Args a = parse(argc, argv, 2);
  if (cmd == "simplify") return cmd_simplify(a);
  if (cmd == "run") return cli::cmd_run(a);
  if (cmd == "record") return cli::cmd_record(a);
  if (cmd == "receive") return cli::cmd_receive(a);
  if (cmd == "keygen") return cli::cmd_keygen(a);
  if (cmd == "bench-link") return cli::cmd_bench_link(a);
  if (cmd == "sim") return cmd_sim(a);
  if (cmd == "demo") return cmd_demo(a);
  if (cmd == "table2") return cmd_table2(a);
  if (cmd == "bench-memory") return cmd_bench_memory(a);
  if (cmd == "help" || cmd == "--help" || cmd == "-h") {
    std::fputs(kUsage, stdout);
    return 0;
  }
  die("unknown command '" + cmd + "' (see 'seamstream help')");
}
