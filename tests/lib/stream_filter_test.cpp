// The stream's filters (filter/stream_filter.hpp): the counters add up, pass-through limits by
// hand, and the outlier test on the scan grid against the simulator's truth (its spurious returns
// are labelled) and against the whole-cloud form (host/filters.hpp).
#include <gtest/gtest.h>

#include <algorithm>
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

TEST(StreamFilter, WhatTheOutlierTestCannotJudgeGoesThroughCountedAsUntested) {
  // K 4, 1 sigma, lines of at most 8 points, one sensor. Line A: 12 points 1 mm apart on a line;
  // the 8 that fit are held for the test, the other 4 go out at once, untested. Line B comes from
  // sensor 3, which has no ring: all 5 of its points go out at once, untested. At the flush A's 8
  // are judged on their own line (within k / 2 + 2 = 4 places): by hand their mean distances to
  // their 4 nearest are 2.5, 1.75, 1.5, 1.5, 1.5, 1.5, 1.75, 2.5, mean 1.8125 and sample deviation
  // 0.438, so the threshold is 2.251 and the two ends are outliers.
  sf::StreamFilterConfig cfg;
  cfg.sor_k = 4;
  cfg.sor_mult = 1.0f;
  cfg.max_scanline = 8;
  cfg.max_sensors = 1;
  Out out;
  Filter f(cfg, &out);
  ASSERT_TRUE(f.ok);
  std::vector<Point> a(12), b(5);
  for (std::size_t i = 0; i < a.size(); ++i) a[i] = Point{static_cast<float>(i), 0, 0, 0, static_cast<std::uint32_t>(i)};
  for (std::size_t i = 0; i < b.size(); ++i) b[i] = Point{static_cast<float>(i), 50, 0, 0, static_cast<std::uint32_t>(100 + i)};
  seamstream::Scanline l;
  l.points = a.data();
  l.count = a.size();
  f.f.push(l);
  EXPECT_EQ(f.f.stats().out, 4u);
  EXPECT_EQ(f.f.stats().untested, 4u);
  ASSERT_EQ(out.pts.size(), 4u);
  EXPECT_EQ(out.pts[0].tag, 8u);  // the 4 that did not fit: the line's last
  l.header.sensor_id = 3;
  l.points = b.data();
  l.count = b.size();
  f.f.push(l);
  EXPECT_EQ(f.f.stats().out, 9u);
  EXPECT_EQ(f.f.stats().untested, 9u);
  f.f.flush();
  const auto& st = f.f.stats();
  EXPECT_EQ(st.in, 17u);
  EXPECT_EQ(st.outliers, 2u);
  EXPECT_EQ(st.untested, 9u);
  EXPECT_EQ(st.out, 15u);
  EXPECT_NEAR(st.mean, 1.8125, 1e-6);
  EXPECT_NEAR(st.stddev, std::sqrt(1.34375 / 7.0), 1e-6);
  EXPECT_TRUE(st.balanced());
  std::set<std::uint32_t> tags;
  for (const Point& p : out.pts) tags.insert(p.tag);
  EXPECT_EQ(tags.count(0u), 0u);
  EXPECT_EQ(tags.count(7u), 0u);
  EXPECT_EQ(tags.size(), 15u);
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
  // two, at two seeds (one a layout in the sanitizer build): the outlier test on the scan grid (K 10,
  // 1 sigma) against the whole-cloud test with the same parameters, both judged by the simulator's labels.
  for (unsigned sensors : {1u, 2u})
    for (std::uint64_t seed : {3u, 19u}) {
#if defined(SEAMSTREAM_RANGE_SUBSET)
      // The sanitizer build: one seed a layout (one sensor seed 3, two seed 19; 6 s a case there).
      if ((sensors == 1) != (seed == 3)) continue;
#endif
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
      for (const Point& p : out.pts)  // the finite ones: a NaN key breaks the set's ordering
        if (seamstream::is_finite(p)) kept.insert(key(p));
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
      std::printf("stream outliers: %zu spurious, caught %.3f (whole cloud %.3f), good points lost %.5f, agreement %.5f\n", spurious,
                  recall, recall_whole, static_cast<double>(good_lost) / static_cast<double>(good),
                  static_cast<double>(agree) / static_cast<double>(finite));
      ASSERT_GT(spurious, 100u);
      // A spurious return lies off the surface, far from its grid neighbours: the scan grid
      // catches as many as the whole cloud's k-d tree or more (measured 0.989-0.992 against
      // 0.976-0.985; with the two sensors' lines taken as neighbours of each other it was 0.91,
      // and 0.7% of the good points went), loses no good point, and the two keep the same points
      // but for 0.009-0.014%. (Until 2026-12-22 (3798e34) the kept set held the scans' NaN points as keys,
      // whose ordering NaN breaks, and read 0.967-0.981 and 0.03%.)
      EXPECT_GE(recall, 0.98);
      EXPECT_GE(recall, recall_whole);
      EXPECT_LE(static_cast<double>(good_lost) / static_cast<double>(good), 0.0001);
      EXPECT_GE(static_cast<double>(agree) / static_cast<double>(finite), 0.9998);
    }
}

namespace {

// The outlier rule of docs/filters.md, written out plainly for a reference: each sensor's lines in
// order; a line is decided when its sensor's next line comes (or at the end, with no next line);
// a point's candidates are the points of its own line within K / 2 + 2 places of it and those of the
// previous and next lines within K / 2 + 2 places of its scaled place; its K nearest finite ones
// give the mean distance (squared distances in float, their roots summed in double, nearest first,
// the mean kept as a float, as the whole-cloud form does it after PCL); a point with fewer than K is
// untested. The running mean and deviation (Welford, each mean beyond ten times the running mean
// entering as ten times it once 100 are in) take the whole line in before it is judged.
// Two sensors' scans of the same plate can return the same coordinates: the whole record is the key.
using Whole = std::tuple<float, float, float, float, std::uint32_t>;
Whole whole(const Point& p) { return {p.x_mm, p.y_mm, p.z_mm, p.intensity, p.tag}; }

struct ReferenceOutliers {
  unsigned k;
  double mult;
  std::size_t outliers = 0, untested = 0;
  std::multiset<Whole> removed;
  double count = 0, mean = 0, m2 = 0;

  void decide(const std::vector<Point>* prev, const std::vector<Point>& cur, const std::vector<Point>* next) {
    const std::size_t w = k / 2 + 2, n = cur.size();
    std::vector<float> dist(n, -1.0f);
    for (std::size_t i = 0; i < n; ++i) {
      const Point& p = cur[i];
      if (!seamstream::is_finite(p)) continue;
      std::vector<float> d2;
      const auto add = [&](const std::vector<Point>& line, std::size_t place, bool own) {
        const std::size_t lo = place >= w ? place - w : 0, hi = std::min(line.size() - 1, place + w);
        for (std::size_t j = lo; j <= hi; ++j) {
          const Point& o = line[j];
          if ((own && j == place) || !seamstream::is_finite(o)) continue;
          const float dx = p.x_mm - o.x_mm, dy = p.y_mm - o.y_mm, dz = p.z_mm - o.z_mm;
          d2.push_back(dx * dx + dy * dy + dz * dz);
        }
      };
      add(cur, i, true);
      for (const std::vector<Point>* other : {prev, next})
        if (other != nullptr && !other->empty()) add(*other, i * other->size() / n, false);
      if (d2.size() < k) {
        ++untested;
        continue;
      }
      std::sort(d2.begin(), d2.end());
      double s = 0;
      for (unsigned q = 0; q < k; ++q) s += std::sqrt(static_cast<double>(d2[q]));
      dist[i] = static_cast<float>(s / k);
      const double v = count > 100 && dist[i] > 10 * mean ? 10 * mean : static_cast<double>(dist[i]);
      count += 1;
      const double delta = v - mean;
      mean += delta / count;
      m2 += delta * (v - mean);
    }
    const double threshold = mean + mult * (count > 1 ? std::sqrt(m2 / (count - 1)) : 0.0);
    for (std::size_t i = 0; i < n; ++i)
      if (dist[i] >= 0 && count > 1 && dist[i] > threshold) {
        ++outliers;
        removed.insert(whole(cur[i]));
      }
  }
};

}  // namespace

// The filter keeps exactly what its documented rule keeps (ReferenceOutliers above), point for point,
// on scans with spurious returns, one sensor and two, at two K and two MULT: the labelled-returns test
// above allows a few per cent either way and let a threshold 10% too wide pass.
TEST(StreamFilter, OutliersAreExactlyWhatTheDocumentedRuleRemoves) {
  for (unsigned sensors : {1u, 2u})
    for (unsigned k : {5u, 10u})
      for (float mult : {1.0f, 2.0f}) {
        SCOPED_TRACE(testing::Message() << sensors << " sensors, K " << k << ", MULT " << mult);
        seamstream::SimConfig sc;
        sc.length_mm = 40;
        sc.outlier = 0.01f;
        sc.sensors = sensors;
        sc.seed = 5 + k;
        seamstream::ProfileSim sim(sc);
        sf::StreamFilterConfig cfg;
        cfg.sor_k = k;
        cfg.sor_mult = mult;
        Out out;
        Filter f(cfg, &out);
        ASSERT_TRUE(f.ok);
        ReferenceOutliers ref;
        ref.k = k;
        ref.mult = static_cast<double>(mult);
        std::vector<Point> buf(sim.max_points());
        std::vector<std::vector<Point>> held(sensors), before(sensors);
        std::vector<bool> have(sensors, false), have_before(sensors, false);
        seamstream::Scanline l;
        while (sim.next(buf.data(), &l)) {
          f.f.push(l);
          const unsigned s = l.header.sensor_id;
          ASSERT_LT(s, sensors);
          std::vector<Point> line(l.points, l.points + l.count);
          if (have[s]) {
            ref.decide(have_before[s] ? &before[s] : nullptr, held[s], &line);
            before[s] = held[s];
            have_before[s] = true;
          }
          held[s] = line;
          have[s] = true;
        }
        f.f.flush();
        for (unsigned s = 0; s < sensors; ++s)
          if (have[s]) ref.decide(have_before[s] ? &before[s] : nullptr, held[s], nullptr);
        const auto& st = f.f.stats();
        EXPECT_TRUE(st.balanced());
        ASSERT_GT(ref.outliers, 20u);
        EXPECT_EQ(st.outliers, ref.outliers);
        EXPECT_EQ(st.untested, ref.untested);
        std::multiset<Whole> kept;  // the finite ones: NaN breaks a set's ordering
        for (const Point& p : out.pts)
          if (seamstream::is_finite(p)) kept.insert(whole(p));
        std::size_t wrong = 0;
        for (const auto& r : ref.removed) wrong += kept.count(r);
        EXPECT_EQ(wrong, 0u) << "points the rule removes that the filter kept";
        EXPECT_EQ(out.pts.size() + ref.outliers, st.in);
      }
}
