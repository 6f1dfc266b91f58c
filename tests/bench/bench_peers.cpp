// seamstream against PCL 1.13 on the same cloud, in the same process: PCL's VoxelGrid (at the same
// keep rate: the leaf is searched until VoxelGrid keeps what seamstream kept), UniformSampling (the
// same leaf) and NormalEstimation (k = 20, the per-point work a curvature method would do with a
// k-d tree). PCL is a benchmark dependency only; scripts/bench_peers.sh installs it.
//
//   seamstream_peers CLOUD [--units m] [--target-keep 0.15] [--repeat 3] [--seamstream-only] [--mode octree] [--threads 2|1]
//   seamstream_peers --sim [sim overrides: length=, points=, step=, seed=, sensors=, noise=, warp=]
//
// Prints one JSON object per cloud: points, seamstream's time and keep, each peer's time, and the
// ratios. Times are the best of --repeat runs of the computation alone (no file I/O).
// window_floor: the same cell window in random mode against the same VoxelGrid (what the window
// itself costs). seamstream_threads2 (clouds of two or more sensors; --threads 1 leaves it out): the
// SplitSimplifier of lib/ with two lanes (scanlines by sensor), this thread pushing (copies; the
// `_borrowed` row: push_borrowed, the lanes read the cloud in memory) and merging and, when its
// push finds a lane's input full, stepping whichever lane is free (step_any), a second thread
// stepping whichever lane is free, wall clock from the first push to the merge's end, best of --repeat,
// with its ratio to the one-thread time of the same run. --seamstream-only skips the peers and the floor (for a profiler: perf record ...
// --seamstream-only --repeat 200); --mode times another Table 2 method in seamstream's place.
#include <pcl/common/common.h>
#include <pcl/features/normal_3d.h>
#include <pcl/filters/uniform_sampling.h>
#include <pcl/filters/voxel_grid.h>
#include <pcl/point_types.h>
#include <pcl/search/kdtree.h>

#include <malloc.h>
#include <time.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <functional>
#include <limits>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "seamstream/calibrate/travel_axis.hpp"
#include "seamstream/drivers/cloud_io.hpp"
#include "seamstream/host/harness.hpp"
#include "seamstream/host/metrics.hpp"
#include "seamstream/host/sim.hpp"
#include "seamstream/split_simplifier.hpp"

namespace ss = seamstream;
using Clock = std::chrono::steady_clock;

namespace {

struct Cloud {
  std::string name;
  std::vector<ss::Point> pts;          // every slot, NaN included, in scan order
  std::vector<std::size_t> line_start;  // scanline boundaries (size lines + 1)
  std::vector<ss::ScanlineHeader> headers;  // each line's header (sensor, sequence, ...); empty: defaults
  std::vector<ss::Point> weld;          // ground-truth weld-zone points (simulator only)
};

double best_of(int repeat, const std::function<void()>& f) {
  double best = 1e30;
  for (int r = 0; r < repeat; ++r) {
    const auto t0 = Clock::now();
    f();
    best = std::min(best, std::chrono::duration<double>(Clock::now() - t0).count());
  }
  return best;
}

Cloud from_sim(const ss::SimConfig& sc, const std::string& name) {
  Cloud c;
  c.name = name;
  ss::ProfileSim sim(sc);
  c.pts.resize(sim.scanlines() * sim.max_points());
  std::size_t off = 0;
  ss::Scanline l;
  c.line_start.push_back(0);
  while (sim.next(c.pts.data() + off, &l)) {
    off += l.count;
    c.line_start.push_back(off);
    c.headers.push_back(l.header);  // as a scanner would send them: the sensor id, the sequence
  }
  c.pts.resize(off);
  return c;
}

// A cloud file: scanlines from its rows or profile property, else slices of sqrt(N) points.
Cloud from_file(const std::string& path, float to_mm) {
  Cloud c;
  c.name = path;
  std::string err;
  auto rd = ss::io::CloudReader::open(path, &err);
  if (!rd) {
    std::fprintf(stderr, "%s\n", err.c_str());
    std::exit(1);
  }
  const auto& info = rd->info();
  std::vector<ss::Point> buf(65536);
  std::vector<unsigned char> ex(65536 * std::max<std::size_t>(info.extras_stride, 1));
  std::vector<double> scan;
  for (;;) {
    const long n = rd->read(buf.data(), ex.data(), buf.size(), &err);
    if (n <= 0) break;
    for (long i = 0; i < n; ++i) {
      ss::Point p = buf[static_cast<std::size_t>(i)];
      p.x_mm *= to_mm;
      p.y_mm *= to_mm;
      p.z_mm *= to_mm;
      c.pts.push_back(p);
      if (info.scan_property >= 0)
        scan.push_back(ss::io::extra_value(ex.data() + static_cast<std::size_t>(i) * info.extras_stride,
                                           info.extras[static_cast<std::size_t>(info.scan_property)]));
    }
  }
  c.line_start.push_back(0);
  const std::size_t step = info.organized ? info.width : std::max<std::size_t>(1, static_cast<std::size_t>(std::sqrt(c.pts.size())));
  for (std::size_t i = 1; i < c.pts.size(); ++i) {
    const bool cut = info.scan_property >= 0 ? scan[i] != scan[i - 1] : (i % step == 0);
    if (cut) c.line_start.push_back(i);
  }
  c.line_start.push_back(c.pts.size());
  return c;
}

pcl::PointCloud<pcl::PointXYZ>::Ptr to_pcl(const Cloud& c) {
  auto pc = std::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
  pc->reserve(c.pts.size());
  for (const auto& p : c.pts)
    if (ss::is_finite(p)) pc->push_back({p.x_mm, p.y_mm, p.z_mm});
  return pc;
}

std::size_t voxel_keep(const pcl::PointCloud<pcl::PointXYZ>::Ptr& pc, float leaf) {
  pcl::VoxelGrid<pcl::PointXYZ> vg;
  vg.setInputCloud(pc);
  vg.setLeafSize(leaf, leaf, leaf);
  pcl::PointCloud<pcl::PointXYZ> out;
  vg.filter(out);
  return out.size();
}

// Bisection on log l: narrows [lo, hi] for `steps` steps around where too_fine(l) turns false.
template <class T, class TooFine>
std::pair<T, T> log_bisect(T lo, T hi, int steps, TooFine too_fine) {
  for (int i = 0; i < steps; ++i) {
    const T mid = std::sqrt(lo * hi);
    (too_fine(mid) ? lo : hi) = mid;
  }
  return {lo, hi};
}

// Leaf at which VoxelGrid keeps `want` points. The search starts at the finest leaf whose voxel
// count fits VoxelGrid's int32 indices (below it VoxelGrid warns and copies its input, which keeps
// more than `want` as a too-fine leaf would).
float leaf_for(const pcl::PointCloud<pcl::PointXYZ>::Ptr& pc, std::size_t want) {
  pcl::PointXYZ mn, mx;
  pcl::getMinMax3D(*pc, mn, mx);
  const double ext[3] = {mx.x - mn.x, mx.y - mn.y, mx.z - mn.z};
  const double fits = log_bisect(1e-4, 50.0, 60, [&](double l) {
    return (ext[0] / l + 2) * (ext[1] / l + 2) * (ext[2] / l + 2) > 2147483647.0;
  }).second;
  const auto [lo, hi] = log_bisect(std::max(0.01f, static_cast<float>(fits)), 50.0f, 30,
                                   [&](float l) { return voxel_keep(pc, l) > want; });
  return std::sqrt(lo * hi);
}

// This thread's CPU time, and the part of it spent yielding to the other thread (idle): on a shared
// machine the wall clock waits for the scheduler, a thread's busy CPU time does not.
double thread_cpu() {
  timespec t{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) + static_cast<double>(t.tv_nsec) * 1e-9;
}
thread_local double t_idle = 0;
void idle_yield() {
  const double c0 = thread_cpu();
  std::this_thread::yield();
  t_idle += thread_cpu() - c0;
}

// Best of `repeat` runs of the pipeline alone (the arena is set up at start-up, outside the timing).
double time_pipeline(const Cloud& c, const ss::Config& cfg, const ss::Budget& bud, int repeat, std::uint64_t* kept,
                     double* best_cpu = nullptr) {
  double best = 1e30;
  if (best_cpu) *best_cpu = 1e30;
  for (int r = 0; r < repeat; ++r) {
    std::string err;
    auto h = ss::Harness::make(cfg, bud, &err, [](void* k, const ss::Point*, std::size_t n, const ss::CellInfo&) {
      *static_cast<std::uint64_t*>(k) += n;
    }, kept);
    *kept = 0;
    const auto t0 = Clock::now();
    const double c0 = thread_cpu();
    for (std::size_t l = 0; l + 1 < c.line_start.size(); ++l) {
      ss::Scanline s;
      if (l < c.headers.size()) s.header = c.headers[l];
      s.points = c.pts.data() + c.line_start[l];
      s.count = c.line_start[l + 1] - c.line_start[l];
      (void)h->stage().push(s);
    }
    (void)h->stage().flush();
    if (best_cpu) *best_cpu = std::min(*best_cpu, thread_cpu() - c0);
    best = std::min(best, std::chrono::duration<double>(Clock::now() - t0).count());
  }
  return best;
}

// The sensors the cloud's scanlines carry.
std::size_t sensor_count(const Cloud& c) {
  std::vector<std::uint32_t> ids;
  for (const auto& h : c.headers)
    if (std::find(ids.begin(), ids.end(), h.sensor_id) == ids.end()) ids.push_back(h.sensor_id);
  return ids.size();
}

// A stepping thread whose lane's output is full: the merger is behind (a merger's step merges by itself).
void wait_yield(void*, std::uint32_t) { idle_yield(); }

// Best of `repeat` runs of a two-lane SplitSimplifier on two threads (the arena and create outside
// the timing; the second thread is started inside it, as a caller starting a scan would), the
// balanced drive: this thread pushes and merges and, when a push finds its lane's input full, steps
// whichever lane is free (step_any as the merger); the second thread steps whichever lane is free.
// *busier_cpu: the least over the runs of the busier thread's busy CPU time (its CPU time less its yields);
// *both_cpu: the least over the runs of the two threads' busy CPU time added (the work the split did).
double time_split(const Cloud& c, const ss::Config& cfg, const ss::Budget& bud, int repeat, bool borrow, std::uint64_t* kept,
                  double* busier_cpu, double* both_cpu) {
  *busier_cpu = *both_cpu = 1e30;
  ss::SplitBudget sb;
  sb.lanes = 2;
  sb.in_lines = 256;
  sb.in_points = std::max<std::uint32_t>(65536, 2 * bud.max_scanline);
  const std::size_t need = ss::SplitSimplifier::required_bytes(cfg, bud, sb);
  if (need == 0) {
    std::fprintf(stderr, "seamstream_peers: the split's budget is refused\n");
    std::exit(1);
  }
  std::vector<unsigned char> raw(need + ss::kArenaAlignment);
  void* arena = ss::align_up(raw.data(), ss::kArenaAlignment);
  double best = 1e30;
  for (int r = 0; r < repeat; ++r) {
    *kept = 0;
    ss::Status st = ss::Status::kOk;
    ss::SplitSimplifier* sp = ss::SplitSimplifier::create(cfg, bud, sb, arena, need, [](void* k, const ss::Point*, std::size_t n, const ss::CellInfo&) {
      *static_cast<std::uint64_t*>(k) += n;
    }, kept, ss::SplitHooks{&wait_yield, nullptr, nullptr}, &st);
    if (sp == nullptr) {
      std::fprintf(stderr, "seamstream_peers: SplitSimplifier::create: %s\n", ss::status_name(st));
      std::exit(1);
    }
    std::atomic<bool> stop{false};
    double helper_cpu = 0;
    const auto t0 = Clock::now();
    const double c0 = thread_cpu();
    t_idle = 0;
    std::thread helper([sp, &stop, &helper_cpu] {
      const double h0 = thread_cpu();
      t_idle = 0;
      for (unsigned idle = 0; !stop.load(std::memory_order_relaxed);)
        if (sp->step_any() == ss::Status::kOk) idle = 0;
        else if (++idle > 64) idle_yield();
      helper_cpu = thread_cpu() - h0 - t_idle;
    });
    // The lanes are both held (or empty): let the other thread run.
    const auto help = [sp] {
      if (sp->step_any(ss::StepAs::kMerger) == ss::Status::kEmpty && sp->poll() == ss::Status::kEmpty) idle_yield();
    };
    for (std::size_t l = 0; l + 1 < c.line_start.size(); ++l) {
      ss::Scanline s;
      if (l < c.headers.size()) s.header = c.headers[l];
      s.points = c.pts.data() + c.line_start[l];
      s.count = c.line_start[l + 1] - c.line_start[l];
      while ((borrow ? sp->push_borrowed(s) : sp->push(s)) == ss::Status::kOutputFull) help();
      (void)sp->poll();
    }
    while (sp->finish() == ss::Status::kOutputFull) help();
    while (!sp->done()) help();
    const double t = std::chrono::duration<double>(Clock::now() - t0).count();
    const double main_cpu = thread_cpu() - c0 - t_idle;
    stop = true;
    helper.join();
    best = std::min(best, t);
    *busier_cpu = std::min(*busier_cpu, std::max(main_cpu, helper_cpu));
    *both_cpu = std::min(*both_cpu, main_cpu + helper_cpu);
  }
  return best;
}

nlohmann::json run(const Cloud& c, float target, int repeat, bool only_seamstream, ss::Mode mode, std::uint32_t threads) {
  ss::Config cfg;
  cfg.mode = mode;
  cfg.target_keep = target;
  // The travel axis from how the first scanlines advance, as `seamstream simplify` finds it.
  ss::calibrate::TravelAxisDetector det;
  for (std::size_t l = 0; l + 1 < c.line_start.size() && !det.full(); ++l)
    det.add(c.pts.data() + c.line_start[l], c.line_start[l + 1] - c.line_start[l]);
  if (det.verdict().advances) cfg.travel_axis = det.verdict().axis;
  ss::Budget bud;
  std::size_t longest = 0;
  for (std::size_t l = 0; l + 1 < c.line_start.size(); ++l) longest = std::max(longest, c.line_start[l + 1] - c.line_start[l]);
  bud.max_scanline = static_cast<std::uint32_t>(std::max<std::size_t>(longest, 1024));
  std::uint64_t kept = 0, kept_random = 0;
  double cpu_ss = 0;
  const double t_ss = time_pipeline(c, cfg, bud, repeat, &kept, &cpu_ss);
  // The same cell window with the cheapest reduction there is (random sampling, no fit, no
  // sub-cubes): what the window itself costs, the floor under any method run through it.
  ss::Config floor_cfg = cfg;
  floor_cfg.mode = ss::Mode::kRandom;
  const double t_floor = only_seamstream ? 0.0 : time_pipeline(c, floor_cfg, bud, repeat, &kept_random);
  const double n = static_cast<double>(c.pts.size());
  nlohmann::json j;
  j["cloud"] = c.name;
  j["points"] = c.pts.size();
  j["scanlines"] = c.line_start.size() - 1;
  j["travel_axis"] = cfg.travel_axis;
  j["mode"] = ss::mode_name(mode);
  j["seamstream"] = {{"seconds", t_ss}, {"mpts_per_s", n / t_ss / 1e6}, {"kept", kept}, {"cpu_seconds", cpu_ss}};
  double t_sp = 0, t_spb = 0;
  std::uint64_t kept_sp = 0, kept_spb = 0;
  j["sensors"] = sensor_count(c);
  if (threads > 1 && sensor_count(c) > 1) {
    double cpu_sp = 0, cpu_spb = 0, both_sp = 0, both_spb = 0;
    t_sp = time_split(c, cfg, bud, repeat, false, &kept_sp, &cpu_sp, &both_sp);
    t_spb = time_split(c, cfg, bud, repeat, true, &kept_spb, &cpu_spb, &both_spb);
    // cpu_ratio_to_1thread: the one thread's CPU time over the busier thread's (what two free cores would give).
    // both_cpu_ratio_to_1thread: both threads' busy CPU over the one thread's (the split's extra work and the
    // cores slowing each other); 2 / it bounds cpu_ratio_to_1thread even with perfectly shared work.
    j["seamstream_threads2"] = {{"seconds", t_sp}, {"mpts_per_s", n / t_sp / 1e6}, {"kept", kept_sp}, {"ratio_to_1thread", t_ss / t_sp},
                                {"busier_cpu_seconds", cpu_sp}, {"cpu_ratio_to_1thread", cpu_ss / cpu_sp},
                                {"both_cpu_seconds", both_sp}, {"both_cpu_ratio_to_1thread", both_sp / cpu_ss}};
    j["seamstream_threads2_borrowed"] = {{"seconds", t_spb}, {"mpts_per_s", n / t_spb / 1e6}, {"kept", kept_spb}, {"ratio_to_1thread", t_ss / t_spb},
                                         {"busier_cpu_seconds", cpu_spb}, {"cpu_ratio_to_1thread", cpu_ss / cpu_spb},
                                         {"both_cpu_seconds", both_spb}, {"both_cpu_ratio_to_1thread", both_spb / cpu_ss}};
  }
  if (only_seamstream) return j;  // for a profiler: no PCL in the samples
  auto pc = to_pcl(c);
  const float leaf = leaf_for(pc, kept);
  std::size_t vg_kept = 0, us_kept = 0;
  const double t_vg = best_of(repeat, [&] { vg_kept = voxel_keep(pc, leaf); });
  const double t_us = best_of(repeat, [&] {
    pcl::UniformSampling<pcl::PointXYZ> us;
    us.setInputCloud(pc);
    us.setRadiusSearch(leaf);
    pcl::PointCloud<pcl::PointXYZ> out;
    us.filter(out);
    us_kept = out.size();
  });
  const double t_ne = best_of(1, [&] {
    pcl::NormalEstimation<pcl::PointXYZ, pcl::Normal> ne;
    ne.setInputCloud(pc);
    ne.setSearchMethod(std::make_shared<pcl::search::KdTree<pcl::PointXYZ>>());
    ne.setKSearch(20);
    pcl::PointCloud<pcl::Normal> normals;
    ne.compute(normals);
  });
  j["finite_points"] = pc->size();
  j["pcl_voxel_grid"] = {{"seconds", t_vg}, {"leaf_mm", leaf}, {"kept", vg_kept}, {"ratio", t_vg / t_ss}};
  if (t_sp > 0) {
    j["seamstream_threads2"]["voxel_grid_ratio"] = t_vg / t_sp;
    j["seamstream_threads2_borrowed"]["voxel_grid_ratio"] = t_vg / t_spb;
  }
  j["window_floor"] = {{"mode", "random"}, {"seconds", t_floor}, {"kept", kept_random}, {"voxel_grid_ratio", t_vg / t_floor}};
  j["pcl_uniform_sampling"] = {{"seconds", t_us}, {"kept", us_kept}, {"ratio", t_us / t_ss}};
  j["pcl_normal_estimation_k20"] = {{"seconds", t_ne}, {"ratio", t_ne / t_ss}};
  return j;
}

}  // namespace

int main(int argc, char** argv) {
  // Every allocation from the heap, and the heap kept: PCL's repeated runs reuse memory instead of
  // page-faulting fresh mappings in each (glibc maps blocks over its adaptive threshold, and PCL's
  // index vector of a 2 M point cloud is one: its time moved by 1.6x with what ran before it).
  // seamstream allocates nothing while it is timed.
  mallopt(M_MMAP_MAX, 0);
  mallopt(M_TRIM_THRESHOLD, std::numeric_limits<int>::max());
  std::vector<std::string> args(argv + 1, argv + argc);
  float target = 0.15f, to_mm = 1.0f;
  int repeat = 3;
  std::vector<Cloud> clouds;
  std::vector<std::string> files;  // read once every option is known (--units may follow them)
  ss::SimConfig sc;
  bool sim = false, only = false;
  ss::Mode mode = ss::Mode::kOctreeCurvature;
  std::uint32_t threads = 2;
  for (std::size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    auto val = [&](const std::string& key) { return std::stod(a.substr(key.size())); };
    if (a == "--units" && i + 1 < args.size()) to_mm = args[++i] == "m" ? 1000.0f : 1.0f;
    else if (a == "--target-keep" && i + 1 < args.size()) target = std::stof(args[++i]);
    else if (a == "--repeat" && i + 1 < args.size()) repeat = std::stoi(args[++i]);
    else if (a == "--threads" && i + 1 < args.size()) threads = static_cast<std::uint32_t>(std::stoul(args[++i]));
    else if (a == "--sim") sim = true;
    else if (a == "--seamstream-only") only = true;
    else if (a == "--mode" && i + 1 < args.size()) {
      if (!ss::parse_mode(args[++i].c_str(), &mode)) {
        std::fprintf(stderr, "seamstream_peers: unknown mode %s\n", args[i].c_str());
        return 2;
      }
    }
    else if (a.rfind("length=", 0) == 0) sc.length_mm = static_cast<float>(val("length="));
    else if (a.rfind("points=", 0) == 0) sc.points_per_profile = static_cast<std::uint32_t>(val("points="));
    else if (a.rfind("step=", 0) == 0) sc.travel_step_mm = static_cast<float>(val("step="));
    else if (a.rfind("seed=", 0) == 0) sc.seed = static_cast<std::uint64_t>(val("seed="));
    else if (a.rfind("sensors=", 0) == 0) sc.sensors = static_cast<std::uint32_t>(val("sensors="));
    else if (a.rfind("noise=", 0) == 0) sc.range_noise_mm = static_cast<float>(val("noise="));
    else if (a.rfind("warp=", 0) == 0) sc.warp_mm = static_cast<float>(val("warp="));
    else if (a.rfind("--", 0) != 0) files.push_back(a);
    else {
      std::fprintf(stderr, "seamstream_peers: unknown argument %s\n", a.c_str());
      return 2;
    }
  }
  for (const auto& f : files) clouds.push_back(from_file(f, to_mm));
  if (sim) {
    char name[160];
    std::snprintf(name, sizeof name, "sim length=%g points=%u step=%g seed=%llu sensors=%u", static_cast<double>(sc.length_mm),
                  sc.points_per_profile, static_cast<double>(sc.travel_step_mm), static_cast<unsigned long long>(sc.seed), sc.sensors);
    clouds.push_back(from_sim(sc, name));
  }
  if (clouds.empty()) {
    std::fprintf(stderr, "usage: seamstream_peers CLOUD... [--units m] [--target-keep F] [--repeat N] [--seamstream-only] [--mode M] [--threads 2|1]"
                         " | --sim [length= points= step= seed= sensors= noise= warp=]\n");
    return 2;
  }
  for (const auto& c : clouds) std::printf("%s\n", run(c, target, repeat, only, mode, threads).dump().c_str());
  return 0;
}
