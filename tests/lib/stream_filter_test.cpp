// The stream's filters (filter/stream_filter.hpp): the counters add up, pass-through limits by
// hand, and the outlier test on the scan grid against the simulator's truth (its spurious returns
// are labelled) and against the whole-cloud form (host/filters.hpp).
#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <set>
#include <tuple>
#include <vector>

#include "seamstream/filter/stream_filter.hpp"
#include "seamstream/host/filters.hpp"
#include "seamstream/host/sim.hpp"

namespace sf = seamstream::filter;
using seamstream::Point;

namespace {

struct Out {
  std::vector<Point> pts;
  std::size_t lines = 0;
  static void fn(void* c, const seamstream::Scanline& l) {
    auto* o = static_cast<Out*>(c);
    o->pts.insert(o->pts.end(), l.points, l.points + l.count);
    ++o->lines;
  }
};

struct Filter {
  std::unique_ptr<unsigned char[]> raw;
  sf::StreamFilter f;
  bool ok = false;
  Filter(const sf::StreamFilterConfig& cfg, Out* out) {
    const std::size_t need = sf::StreamFilter::required_bytes(cfg);
    raw.reset(new unsigned char[need + 16]);
    void* mem = reinterpret_cast<void*>((reinterpret_cast<std::uintptr_t>(raw.get()) + 15) / 16 * 16);
    ok = need != 0 && f.init(mem, need, cfg, &Out::fn, out);
  }
};

std::tuple<float, float, float> key(const Point& p) { return {p.x_mm, p.y_mm, p.z_mm}; }

}  // namespace

TEST(StreamFilter, PassThroughByHand) {
  sf::StreamFilterConfig cfg;
  cfg.limits[0] = {2, -1.0f, 1.0f};
  cfg.limits[1] = {0, 0.0f, 10.0f};
  cfg.n_limits = 2;
  cfg.max_scanline = 3;  // lines longer than this go out in pieces
  Out out;
  Filter f(cfg, &out);
  ASSERT_TRUE(f.ok);
  const Point line[] = {{0, 0, 0, 0, 0}, {5, 0, 1, 0, 0}, {5, 0, 1.01f, 0, 0}, {-0.01f, 0, 0, 0, 0}, {10, 0, -1, 0, 0}, {NAN, 0, 0, 0, 0}, {1, 1, 1, 0, 0}};
  seamstream::Scanline l;
  l.points = line;
  l.count = 7;
  f.f.push(l);
  f.f.flush();
  EXPECT_EQ(out.pts.size(), 5u);  // NaN goes through: the simplifier rejects and counts it
  EXPECT_EQ(f.f.stats().outside, 2u);
  EXPECT_EQ(out.lines, 2u);
  EXPECT_TRUE(f.f.stats().balanced());
}

TEST(StreamFilter, RejectsUnusableConfigurations) {
  sf::StreamFilterConfig cfg;
  cfg.sor_k = 65;
  EXPECT_EQ(sf::StreamFilter::required_bytes(cfg), 0u);
  cfg.sor_k = 10;
  cfg.sor_mult = NAN;
  EXPECT_EQ(sf::StreamFilter::required_bytes(cfg), 0u);
  cfg.sor_mult = 1;
  cfg.n_limits = 1;
  cfg.limits[0] = {2, 1.0f, 0.0f};
  EXPECT_EQ(sf::StreamFilter::required_bytes(cfg), 0u);
  cfg.limits[0] = {3, 0.0f, 1.0f};
  EXPECT_EQ(sf::StreamFilter::required_bytes(cfg), 0u);
}

TEST(StreamFilter, OutliersOnTheScanGridFindTheSimulatorsSpuriousReturns) {
  // A 100 mm scan with 1% spurious returns (each at a random range on its ray), one sensor and
  // two, at two seeds: the outlier test on the scan grid (K 10, 1 sigma) against the whole-cloud
  // test with the same parameters, both judged by the simulator's labels.
  for (unsigned sensors : {1u, 2u})
    for (std::uint64_t seed : {3u, 19u}) {
      SCOPED_TRACE(testing::Message() << sensors << " sensors, seed " << seed);
      seamstream::SimConfig sc;
      sc.length_mm = 100;
      sc.outlier = 0.01f;
      sc.sensors = sensors;
      sc.seed = seed;
      seamstream::ProfileSim sim(sc);
      sf::StreamFilterConfig cfg;
      cfg.sor_k = 10;
      cfg.sor_mult = 1.0f;
      Out out;
      Filter f(cfg, &out);
      ASSERT_TRUE(f.ok);
      std::vector<Point> buf(sim.max_points()), all;
      seamstream::Scanline l;
      std::size_t lines = 0;
      while (sim.next(buf.data(), &l)) {
        f.f.push(l);
        all.insert(all.end(), l.points, l.points + l.count);
        ++lines;
      }
      f.f.flush();
      const auto& st = f.f.stats();
      EXPECT_TRUE(st.balanced());
      EXPECT_EQ(st.in, all.size());
      EXPECT_EQ(out.lines, lines);
      std::set<std::tuple<float, float, float>> kept;
      for (const Point& p : out.pts) kept.insert(key(p));
      std::vector<Point> whole;
      seamstream::filters::Counts wc;
      double thr = 0;
      std::string err;
      ASSERT_TRUE(seamstream::filters::statistical_outliers(all, 10, 1.0, &whole, &wc, &thr, &err)) << err;
      std::set<std::tuple<float, float, float>> whole_kept;
      for (const Point& p : whole) whole_kept.insert(key(p));
      std::size_t spurious = 0, caught = 0, caught_whole = 0, good = 0, good_lost = 0, agree = 0, finite = 0;
      for (const Point& p : all) {
        if (!std::isfinite(p.x_mm)) continue;
        ++finite;
        const bool s_kept = kept.count(key(p)) != 0, w_kept = whole_kept.count(key(p)) != 0;
        agree += s_kept == w_kept;
        if (seamstream::sim_label(p.tag) == seamstream::SimLabel::kOutlier) {
          ++spurious;
          caught += !s_kept;
          caught_whole += !w_kept;
        } else {
          ++good;
          good_lost += !s_kept;
        }
      }
      const double recall = static_cast<double>(caught) / static_cast<double>(spurious);
      const double recall_whole = static_cast<double>(caught_whole) / static_cast<double>(spurious);
      std::printf("stream outliers: %zu spurious, caught %.3f (whole cloud %.3f), good points lost %.4f, agreement %.4f\n", spurious,
                  recall, recall_whole, static_cast<double>(good_lost) / static_cast<double>(good),
                  static_cast<double>(agree) / static_cast<double>(finite));
      ASSERT_GT(spurious, 100u);
      // A spurious return lies off the surface, far from its grid neighbours: the scan grid
      // catches about as many as the whole cloud's k-d tree (measured 0.967-0.981 against
      // 0.976-0.985; with the two sensors' lines taken as neighbours of each other it was 0.91,
      // and 0.7% of the good points went), and the two keep the same points but for 0.03%.
      EXPECT_GE(recall, 0.95);
      EXPECT_GE(recall, recall_whole - 0.02);
      EXPECT_LE(static_cast<double>(good_lost) / static_cast<double>(good), 0.001);
      EXPECT_GE(static_cast<double>(agree) / static_cast<double>(finite), 0.999);
    }
}
