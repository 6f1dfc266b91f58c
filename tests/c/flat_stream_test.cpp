// The C ABI's flat_stream (0.8) against the C++ Simplifier: the same configuration on the same scan
// gives the same points, byte for byte and in the same order, and ss_required_bytes moves by what
// Simplifier::required_bytes does. ctest runs it as CAbi.FlatStream.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <vector>

#include "seamstream/host/sim.hpp"
#include "seamstream/simplifier.hpp"

extern "C" {
#include "seamstream/seamstream.h"
}

namespace ss = seamstream;

namespace {

// What came out: the point and its cell's class, as bytes.
struct Out {
  ss::Point p;
  std::uint8_t steep;
};
bool same(const std::vector<Out>& a, const std::vector<Out>& b, std::size_t* first_diff) {
  const std::size_t n = std::min(a.size(), b.size());
  for (std::size_t i = 0; i < n; ++i)
    if (std::memcmp(&a[i].p, &b[i].p, sizeof(ss::Point)) != 0 || a[i].steep != b[i].steep) {
      *first_diff = i;
      return false;
    }
  *first_diff = n;
  return a.size() == b.size();
}

struct Scan {
  std::vector<ss::ScanlineHeader> headers;
  std::vector<std::vector<ss::Point>> lines;
  explicit Scan(const ss::SimConfig& sc) {
    ss::ProfileSim sim(sc);
    std::vector<ss::Point> buf(sim.max_points());
    ss::Scanline l;
    while (sim.next(buf.data(), &l)) {
      headers.push_back(l.header);
      lines.emplace_back(buf.data(), buf.data() + l.count);
    }
  }
};

// ss_default_budget, in C++.
ss::Budget c_default_budget() {
  ss_budget b;
  ss_default_budget(&b);
  ss::Budget bud;
  bud.live_cells = b.live_cells;
  bud.points_per_cell = b.points_per_cell;
  bud.window_points = b.window_points;
  bud.calib_points = b.calib_points;
  bud.travel_slabs = b.travel_slabs;
  bud.max_scanline = b.max_scanline;
  bud.feature_rings = b.feature_rings;
  bud.feature_line_stride = b.feature_line_stride;
  return bud;
}

void* align16(std::vector<unsigned char>& raw) {
  return reinterpret_cast<void*>((reinterpret_cast<std::uintptr_t>(raw.data()) + 15) / 16 * 16);
}

void collect(void* ctx, const ss::Point* pts, std::size_t n, const ss::CellInfo& cell) {
  auto* v = static_cast<std::vector<Out>*>(ctx);
  for (std::size_t i = 0; i < n; ++i) v->push_back(Out{pts[i], cell.cls == ss::PointClass::kSteep ? std::uint8_t{1} : std::uint8_t{0}});
}

std::vector<Out> run_cpp(const ss::Config& cfg, const Scan& scan, ss::Stats* st) {
  const ss::Budget bud = c_default_budget();
  std::vector<unsigned char> raw(ss::Simplifier::required_bytes(cfg, bud) + 16);
  std::vector<Out> out;
  ss::Status status;
  ss::Simplifier* s = ss::Simplifier::create(cfg, bud, align16(raw), raw.size() - 16, collect, &out, &status);
  EXPECT_NE(s, nullptr) << ss::status_name(status);
  if (s == nullptr) return out;
  for (std::size_t k = 0; k < scan.lines.size(); ++k) {
    ss::Scanline l;
    l.header = scan.headers[k];
    l.points = scan.lines[k].data();
    l.count = scan.lines[k].size();
    EXPECT_EQ(s->push(l), ss::Status::kOk);
  }
  EXPECT_EQ(s->flush(), ss::Status::kOk);
  *st = s->stats();
  return out;
}

std::vector<Out> run_c(const ss_config& cfg, const Scan& scan, ss_stats* st) {
  ss_budget bud;
  ss_default_budget(&bud);
  std::vector<unsigned char> raw(ss_required_bytes(&cfg, &bud) + 16);
  std::vector<Out> out;
  ss_instance* s = nullptr;
  EXPECT_EQ(ss_init(align16(raw), raw.size() - 16, &cfg, &bud, &s), SS_OK);
  if (s == nullptr) return out;
  std::vector<ss_out_point> buf(256);
  auto drain = [&] {
    std::size_t n;
    while ((n = ss_poll_points(s, buf.data(), buf.size())) != 0)
      for (std::size_t i = 0; i < n; ++i) {
        const ss_point& p = buf[i].p;
        out.push_back(Out{ss::Point{p.x_mm, p.y_mm, p.z_mm, p.intensity, p.tag}, buf[i].steep});
      }
  };
  for (std::size_t k = 0; k < scan.lines.size(); ++k) {
    const ss::ScanlineHeader& g = scan.headers[k];
    const ss_scanline_header h{g.sensor_id, g.sequence, g.timestamp_ns, g.travel_mm, g.flags};
    ss_status r;
    while ((r = ss_push(s, &h, reinterpret_cast<const ss_point*>(scan.lines[k].data()), scan.lines[k].size())) ==
           SS_ERR_OUTPUT_FULL)
      drain();
    EXPECT_EQ(r, SS_OK);
    drain();
  }
  ss_status r;
  while ((r = ss_flush(s)) == SS_ERR_OUTPUT_FULL) drain();
  EXPECT_EQ(r, SS_OK);
  drain();
  ss_get_stats(s, st);
  return out;
}

// The C configuration and its C++ twin: ss_default_config with a target, flat_stream on.
void configs(float target, float slack, ss_config* c, ss::Config* cpp) {
  ss_default_config(c);
  c->target_keep = target;
  c->flat_stream = 1;
  c->flat_stream_slack = slack;
  *cpp = ss::Config{};
  cpp->target_keep = target;
  cpp->flat_stream = true;
  cpp->flat_stream_slack = slack;
}

void compare(const ss::SimConfig& sc, float target, float slack, const char* what) {
  if (!ss::Simplifier::flat_stream_built()) GTEST_SKIP() << "built without flat_stream (CAbi.Core checks the refusal)";
  const Scan scan(sc);
  ss_config c;
  ss::Config cpp;
  configs(target, slack, &c, &cpp);
  ss::Stats ref_st;
  ss_stats st;
  const std::vector<Out> ref = run_cpp(cpp, scan, &ref_st);
  const std::vector<Out> got = run_c(c, scan, &st);
  std::size_t diff = 0;
  EXPECT_TRUE(same(ref, got, &diff)) << what << ": " << ref.size() << " points from C++, " << got.size()
                                     << " from the C ABI, first difference at " << diff;
  // The thinning happened, and the C counters are the C++ ones.
  EXPECT_GT(ref_st.cells_thinned, 0u) << what;
  EXPECT_GT(ref_st.thinned_points, 0u) << what;
  EXPECT_EQ(st.thinned_points, ref_st.thinned_points) << what;
  EXPECT_EQ(st.cells_thinned, ref_st.cells_thinned) << what;
  EXPECT_EQ(st.thinned_steep, ref_st.thinned_steep) << what;
  EXPECT_EQ(st.peak_live_points, ref_st.peak_live_points) << what;
  EXPECT_EQ(st.represented, ref_st.represented) << what;
  // Counters add up: every point in is kept, represented (the thinned ones among them) or rejected.
  const std::uint64_t rejected = st.rejected_nonfinite + st.rejected_outside + st.rejected_late + st.rejected_budget;
  EXPECT_EQ(st.points_in, st.kept_flat + st.kept_steep + st.represented + rejected) << what;
  EXPECT_EQ(st.live_points, 0u) << what;
  EXPECT_LE(st.thinned_points + st.cell_overflow_points, st.represented) << what;
  EXPECT_EQ(got.size(), st.kept_flat + st.kept_steep) << what;
}

}  // namespace

TEST(CAbiFlatStream, TheDefaultScanComesOutAsFromTheCppSimplifier) {
  ss::SimConfig sc;
  sc.length_mm = 120.0f;
  compare(sc, 0.15f, 4.0f, "two sensors, target 0.15, slack 4");
}

TEST(CAbiFlatStream, OneTiltedSensorWithoutTargetAndATightSlack) {
  ss::SimConfig sc;
  sc.length_mm = 80.0f;
  sc.sensors = 1;
  sc.tilt_deg = 3.0f;
  sc.travel_step_mm = 0.1f;
  compare(sc, 0.0f, 1.5f, "one sensor, tilt 3 deg, no target, slack 1.5");
}

// ss_required_bytes with it on minus off is Simplifier::required_bytes's difference (the hint
// table), for budgets whose live cells round differently to the table's power of two.
TEST(CAbiFlatStream, RequiredBytesGrowByTheCppHintTable) {
  if (!ss::Simplifier::flat_stream_built()) GTEST_SKIP() << "built without flat_stream";
  for (std::uint32_t cells : {16u, 512u, 700u, 4096u}) {
    ss_config c;
    ss::Config cpp;
    configs(0.15f, 4.0f, &c, &cpp);
    ss_budget b;
    ss_default_budget(&b);
    b.live_cells = cells;
    ss::Budget bud = c_default_budget();
    bud.live_cells = cells;
    const std::size_t c_on = ss_required_bytes(&c, &b);
    c.flat_stream = 0;
    const std::size_t c_off = ss_required_bytes(&c, &b);
    ss::Config cpp_off = cpp;
    cpp_off.flat_stream = false;
    const std::size_t cpp_on = ss::Simplifier::required_bytes(cpp, bud), cpp_off_b = ss::Simplifier::required_bytes(cpp_off, bud);
    ASSERT_GT(c_off, 0u) << cells;
    EXPECT_GT(c_on, c_off) << cells;
    EXPECT_EQ(c_on - c_off, cpp_on - cpp_off_b) << cells << " live cells";
  }
}

// Either build: with flat_stream built it is accepted; compiled out (cmake -DSEAMSTREAM_FLAT_STREAM=OFF)
// asking for it is refused by the C++ create (kBadArgument, required_bytes 0) and the C ABI
// (SS_ERR_ARGUMENT, ss_required_bytes 0), never ignored; off is accepted in both.
TEST(CAbiFlatStream, AskedForItIsAcceptedOnlyWhenBuilt) {
  const bool built = ss::Simplifier::flat_stream_built();
  EXPECT_EQ(ss_flat_stream_built(), built ? 1 : 0);
  ss_config c;
  ss::Config cpp;
  configs(0.15f, 4.0f, &c, &cpp);
  const ss::Budget bud = c_default_budget();
  ss::Config cpp_off = cpp;
  cpp_off.flat_stream = false;
  const std::size_t off_bytes = ss::Simplifier::required_bytes(cpp_off, bud);
  ASSERT_GT(off_bytes, 0u);
  std::vector<unsigned char> raw(off_bytes + 64 * 1024 + 16);
  ss::Status st = ss::Status::kOk;
  ss::Simplifier* s = ss::Simplifier::create(cpp, bud, align16(raw), raw.size() - 16, nullptr, nullptr, &st);
  ss_budget b;
  ss_default_budget(&b);
  std::vector<unsigned char> craw(ss_required_bytes(&c, &b) + (built ? 16 : 4 << 20));
  ss_instance* inst = nullptr;
  const ss_status cs = ss_init(align16(craw), craw.size() - 16, &c, &b, &inst);
  if (built) {
    EXPECT_NE(s, nullptr) << ss::status_name(st);
    EXPECT_GT(ss::Simplifier::required_bytes(cpp, bud), off_bytes);
    EXPECT_EQ(cs, SS_OK);
  } else {
    EXPECT_EQ(s, nullptr);
    EXPECT_EQ(st, ss::Status::kBadArgument);
    EXPECT_EQ(ss::Simplifier::required_bytes(cpp, bud), 0u);
    EXPECT_EQ(ss_required_bytes(&c, &b), 0u);
    EXPECT_EQ(cs, SS_ERR_ARGUMENT);
  }
  EXPECT_NE(ss::Simplifier::create(cpp_off, bud, align16(raw), raw.size() - 16, nullptr, nullptr, &st), nullptr);
  c.flat_stream = 0;
  EXPECT_EQ(ss_init(align16(craw), craw.size() - 16, &c, &b, &inst), SS_OK);
}
