// The seam stage: the T-joint in one profile and the seam tracker along travel.
//
// Expected values come from outside the code under test: profiles built by hand from straight
// lines and circles whose root, toes and legs are known by construction, and the simulator's
// analytic seam (SimSeamTruth) for scans with noise, dropouts, outliers, spatter, tacks and gaps.
#include <gtest/gtest.h>

#include <cctype>
#include <cmath>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "seamstream/core/arena.hpp"
#include "seamstream/host/seam_eval.hpp"
#include "seamstream/host/sim.hpp"
#include "seamstream/seam/joint.hpp"
#include "seamstream/seam/tracker.hpp"
#include "test_util.hpp"
#include "cross_split.hpp"
#include "seam_crc.hpp"

namespace ss = seamstream;
using ss::seam::Joint;
using ss::seam::JointConfig;
using ss::seam::JointExtractor;
using ss::seam::SeamTracker;
using ss::seam::SeamVertex;
using ss::seam::TrackerConfig;

namespace {

struct Extractor {
  std::vector<unsigned char> mem;
  JointExtractor ex;
  explicit Extractor(std::uint32_t cap, JointConfig c = {}) {
    ss::test::lay_out(ex, mem, cap);
    EXPECT_EQ(ex.configure(c), ss::Status::kOk);
  }
};

// A right-side fillet by hand in (y, z): the flange z = 0 from the toe outward, a straight 45-degree
// bead from (5 + leg, 0) to (5, leg), the web face y = 5 upward; points every `step` mm, x = 0.
std::vector<ss::Point> hand_profile(float leg, float step, float mirror = 1.0f, float gap_open = 0.0f) {
  std::vector<ss::Point> p;
  auto add = [&](float y, float z) { p.push_back(ss::Point{0.0f, mirror * y, z, 100.0f, 0}); };
  if (leg > 0) {
    for (float y = 60.0f; y > 5.0f + leg; y -= step) add(y, 0.0f);
    const float c = leg * std::sqrt(2.0f);
    for (float s = 0.0f; s <= c; s += step) add(5.0f + leg - s / std::sqrt(2.0f), s / std::sqrt(2.0f));
    for (float z = leg + step; z < 50.0f; z += step) add(5.0f, z);
  } else {
    for (float y = 60.0f; y >= 0.0f; y -= step) add(y, 0.0f);  // an open joint: the flange under the gap too
    for (float z = gap_open; z < 50.0f; z += step) add(5.0f, z);
  }
  return p;
}

TEST(SeamJoint, HandBuiltFilletGivesItsRootToesAndLegs) {
  Extractor e(4096);
  for (float mirror : {1.0f, -1.0f}) {
    const auto p = hand_profile(6.0f, 0.2f, mirror);
    Joint j[2];
    ASSERT_EQ(e.ex.extract(p.data(), p.size(), j), 1) << mirror;
    EXPECT_EQ(j[0].side, mirror > 0 ? 1 : -1);
    EXPECT_NEAR(j[0].root[0], mirror * 5.0f, 1e-3);
    EXPECT_NEAR(j[0].root[1], 0.0f, 1e-3);
    // Noise-free straight bead: the toes are exact up to the point spacing (0.2 mm).
    EXPECT_NEAR(j[0].toe_flange[0], mirror * 11.0f, 0.1);
    EXPECT_NEAR(j[0].toe_flange[1], 0.0f, 1e-3);
    EXPECT_NEAR(j[0].toe_web[0], mirror * 5.0f, 1e-3);
    EXPECT_NEAR(j[0].toe_web[1], 6.0f, 0.1);
    EXPECT_NEAR(j[0].leg_flange_mm, 6.0f, 0.1);
    EXPECT_NEAR(j[0].leg_web_mm, 6.0f, 0.1);
    EXPECT_NEAR(j[0].convexity_mm, 0.0f, 0.02);
    EXPECT_TRUE(std::isnan(j[0].root_gap_mm));  // a bead hides the gap
    EXPECT_EQ(j[0].reasons, 0u);
    EXPECT_FLOAT_EQ(j[0].quality, 1.0f);
    // Normals into the air: up for the flange, toward the bead for the web.
    EXPECT_NEAR(j[0].n_flange[1], 1.0f, 1e-4);
    EXPECT_NEAR(j[0].n_web[0], mirror, 1e-4);
  }
}

TEST(SeamJoint, ConvexBeadIsMeasuredAgainstItsChord) {
  // A circular bead through both toes bulging h = 1 mm outward at the chord's middle.
  const float leg = 6.0f, h = 1.0f, c = leg * std::sqrt(2.0f);
  const float r = (c * c / 4 + h * h) / (2 * h);
  const float n = 1.0f / std::sqrt(2.0f);
  const float cy = 5.0f + leg / 2 - n * (r - h), cz = leg / 2 - n * (r - h);
  std::vector<ss::Point> p;
  for (float y = 60.0f; y > 5.0f + leg; y -= 0.2f) p.push_back({0, y, 0, 0, 0});
  const float a0 = std::atan2(0.0f - cz, 5.0f + leg - cy), a1 = std::atan2(leg - cz, 5.0f - cy);
  for (int i = 0; i <= 60; ++i) {
    const float a = a0 + (a1 - a0) * static_cast<float>(i) / 60.0f;
    p.push_back({0, cy + r * std::cos(a), cz + r * std::sin(a), 0, 0});
  }
  for (float z = leg + 0.2f; z < 50.0f; z += 0.2f) p.push_back({0, 5.0f, z, 0, 0});
  Extractor e(4096);
  Joint j[2];
  ASSERT_EQ(e.ex.extract(p.data(), p.size(), j), 1);
  EXPECT_NEAR(j[0].convexity_mm, h, 0.02);
  EXPECT_NEAR(j[0].leg_flange_mm, leg, 0.1);
  EXPECT_NEAR(j[0].leg_web_mm, leg, 0.1);
  EXPECT_GT(j[0].bead_cover, 0.99f);
}

TEST(SeamJoint, OpenJointReportsItsRootGap) {
  Extractor e(4096);
  for (float gap : {0.0f, 1.5f}) {
    const auto p = hand_profile(0.0f, 0.2f, 1.0f, gap);
    Joint j[2];
    ASSERT_EQ(e.ex.extract(p.data(), p.size(), j), 1) << gap;
    EXPECT_NEAR(j[0].root[0], 5.0f, 1e-3);
    EXPECT_NEAR(j[0].root[1], 0.0f, 1e-3);
    EXPECT_NE(j[0].reasons & ss::seam::kReasonNoBead, 0u);
    EXPECT_FLOAT_EQ(j[0].leg_flange_mm, 0.0f);
    EXPECT_NEAR(j[0].root_gap_mm, gap, 0.05);
  }
}

TEST(SeamJoint, UpDirectionFollowsTheMounting) {
  // The same fillet seen by a sensor mounted on its side: the profile rotated by 90 degrees,
  // the flange's normal along -u. Rotating the answer back gives the upright one.
  auto p = hand_profile(6.0f, 0.2f);
  for (auto& q : p) {
    const float y = q.y_mm, z = q.z_mm;
    q.y_mm = -z;
    q.z_mm = y;
  }
  JointConfig c;
  c.up_u = -1.0f;
  c.up_v = 0.0f;
  Extractor e(4096, c);
  Joint j[2];
  ASSERT_EQ(e.ex.extract(p.data(), p.size(), j), 1);
  EXPECT_NEAR(j[0].root[0], 0.0f, 1e-3);
  EXPECT_NEAR(j[0].root[1], 5.0f, 1e-3);
  EXPECT_NEAR(j[0].leg_flange_mm, 6.0f, 0.1);
  EXPECT_NEAR(j[0].n_flange[0], -1.0f, 1e-4);
}

TEST(SeamJoint, NoTJointNoJoint) {
  Extractor e(8192);
  Joint j[2];
  // A flat plate.
  std::vector<ss::Point> flat;
  for (float y = -60; y < 60; y += 0.2f) flat.push_back({0, y, 0.01f * y, 0, 0});
  EXPECT_EQ(e.ex.extract(flat.data(), flat.size(), j), 0);
  // A cloud of scattered points (no lines at all).
  ss::Rng rng(5);
  std::vector<ss::Point> blob;
  for (int i = 0; i < 2000; ++i) blob.push_back({0, 100 * rng.uniform(), 100 * rng.uniform(), 0, 0});
  EXPECT_EQ(e.ex.extract(blob.data(), blob.size(), j), 0);
  // Too few points, and NaN only.
  EXPECT_EQ(e.ex.extract(flat.data(), 10, j), 0);
  std::vector<ss::Point> nan(500, ss::Point{0, std::nanf(""), std::nanf(""), 0, 0});
  EXPECT_EQ(e.ex.extract(nan.data(), nan.size(), j), 0);
  // A vertical wall with no floor: no flange.
  std::vector<ss::Point> wall;
  for (float z = 0; z < 60; z += 0.2f) wall.push_back({0, 5.0f, z, 0, 0});
  EXPECT_EQ(e.ex.extract(wall.data(), wall.size(), j), 0);
}

TEST(SeamJoint, BothFilletsInOneProfileGiveTwoSides) {
  // Two sensors' profiles pooled into one slice: a fillet on each face of a 10 mm web.
  auto p = hand_profile(6.0f, 0.2f, 1.0f);
  auto q = hand_profile(6.0f, 0.2f, -1.0f);
  p.insert(p.end(), q.begin(), q.end());
  Extractor e(8192);
  Joint j[2];
  ASSERT_EQ(e.ex.extract(p.data(), p.size(), j), 2);
  EXPECT_NE(j[0].side, j[1].side);
  for (const Joint& k : j) {
    EXPECT_NEAR(k.root[0], 5.0f * k.side, 1e-3);
    EXPECT_NEAR(k.leg_flange_mm, 6.0f, 0.1);
  }
}

TEST(SeamJoint, PointsPastTheCapacityAreCountedNotRead) {
  const auto p = hand_profile(6.0f, 0.2f);
  Extractor e(100);
  Joint j[2];
  (void)e.ex.extract(p.data(), p.size(), j);
  EXPECT_EQ(e.ex.truncated(), p.size() - 100);
}

// The seam stage's results, bit for bit, as 99875ba (2026-12-25) gave them, before its cost was
// cut (docs/algorithm.md, "The seam stage's cost"): a change there must keep every joint's and
// every vertex's bits. The CRCs are of the simulator's scans through the stage (the simulator's
// points must stay as they are too: a change to it changes these, and says so here).
TEST(SeamJoint, SameBitsAsBeforeTheCostCut) {
#if defined(SEAMSTREAM_CROSS)
  GTEST_SKIP() << "the simulator's points come from the C library's sin and cos, whose last bits differ on other targets; "
                  "the Cortex-M7 check (scripts/check_m7_qemu.sh, crc_seam) compares the seam across targets";
#else
  struct Scan {
    const char* name;
    void (*set)(ss::SimConfig&);
    std::uint32_t crc_joints, crc_vertices;
    std::uint64_t joints, vertices;
  };
  const Scan scans[] = {
      {"default, 1,280 points", [](ss::SimConfig&) {}, 0xe5100997u, 0x812eca24u, 322, 82},
      {"open joint, gap 1.5, tacks",
       [](ss::SimConfig& c) { c.weld_leg_mm = 0.0f, c.root_gap_mm = 1.5f, c.tack_every_mm = 20.0f, c.seed = 6; },
       0x6f5c7f7cu, 0xce847759u, 322, 82},
      {"one sensor, tilt, warp, spatter, reflections",
       [](ss::SimConfig& c) {
         c.sensors = 1, c.tilt_deg = 5.0f, c.warp_mm = 2.0f, c.spatter_per_m = 2000.0f, c.reflection = 0.05f, c.seed = 11;
       },
       0xce71a5e9u, 0x83ee28d9u, 161, 41},
      {"300 points, 0.5 mm, dropouts 20%, outliers 2%",
       [](ss::SimConfig& c) {
         c.points_per_profile = 300, c.travel_step_mm = 0.5f, c.dropout = 0.2f, c.outlier = 0.02f, c.seed = 3;
       },
       0x9e8ca950u, 0x182e71bau, 162, 82},
  };
  for (const Scan& k : scans) {
    ss::SimConfig c;
    c.length_mm = 40.0f;
    c.points_per_profile = 1280;
    k.set(c);
    ss::ProfileSim sim(c);
    std::vector<ss::Point> pts(sim.scanlines() * sim.max_points());
    std::vector<ss::Scanline> lines;
    std::size_t off = 0;
    ss::Scanline l;
    while (sim.next(pts.data() + off, &l)) {
      lines.push_back(l);
      off += l.count;
    }
    const ss::test::SeamCrcs r = ss::test::seam_crcs(lines.data(), lines.size());
    ASSERT_TRUE(r.ok) << k.name;
    EXPECT_EQ(r.joints, k.joints) << k.name;
    EXPECT_EQ(r.vertices, k.vertices) << k.name;
    EXPECT_EQ(r.crc_joints, k.crc_joints) << k.name << ": the joints' bits changed";
    EXPECT_EQ(r.crc_vertices, k.crc_vertices) << k.name << ": the vertices' bits changed";
  }
#endif
}

TEST(SeamJoint, RejectsNonsenseConfiguration) {
  Extractor e(16);
  JointConfig c;
  c.up_u = c.up_v = 0.0f;
  EXPECT_EQ(e.ex.configure(c), ss::Status::kBadArgument);
  c = JointConfig{};
  c.band_mm = -1;
  EXPECT_EQ(e.ex.configure(c), ss::Status::kBadArgument);
  c = JointConfig{};
  c.angle_gate_deg = 80;
  EXPECT_EQ(e.ex.configure(c), ss::Status::kBadArgument);
}

// -- The tracker, on joints made by hand -------------------------------------------------------

struct Tracker {
  std::vector<unsigned char> mem;
  SeamTracker tr;
  std::vector<SeamVertex> out;
  explicit Tracker(TrackerConfig c = {}) {
    ss::test::lay_out(tr, mem, c.capacity);
    EXPECT_EQ(tr.configure(c, &Tracker::on, this), ss::Status::kOk);
  }
  static void on(void* ctx, const SeamVertex& v) { static_cast<Tracker*>(ctx)->out.push_back(v); }
};

// A joint at travel t on a root line u = 5 + 0.01 t, v = 0.02 t, legs `leg`.
Joint line_joint(float t, float leg = 6.0f, int side = 1) {
  Joint j;
  j.side = static_cast<std::int8_t>(side);
  j.travel_mm = t;
  j.root[0] = 5.0f + 0.01f * t;
  j.root[1] = 0.02f * t;
  j.toe_flange[0] = j.root[0] + leg;
  j.toe_flange[1] = j.root[1];
  j.toe_web[0] = j.root[0];
  j.toe_web[1] = j.root[1] + leg;
  j.n_flange[1] = 1.0f;
  j.n_web[0] = 1.0f;
  j.leg_flange_mm = j.leg_web_mm = leg;
  j.root_gap_mm = std::nanf("");
  j.quality = 1.0f;
  return j;
}

TEST(SeamTracker, VerticesEveryStepOnTheRootLineDespiteAnOutlier) {
  Tracker t;
  for (int i = 0; i <= 200; ++i) {
    Joint j = line_joint(0.25f * static_cast<float>(i));
    if (i == 41) j.root[1] += 3.0f;  // spatter on one profile, at travel 10.25
    t.tr.add(j, static_cast<std::uint64_t>(i) * 1000);
  }
  t.tr.flush();
  ASSERT_EQ(t.out.size(), 51u);  // travel 0, 1, ..., 50
  for (std::size_t k = 0; k < t.out.size(); ++k) {
    const SeamVertex& v = t.out[k];
    const float x = static_cast<float>(k);
    EXPECT_FLOAT_EQ(static_cast<float>(v.travel_mm), x);
    EXPECT_NEAR(v.root[0], x, 1e-4);
    EXPECT_NEAR(v.root[1], 5.0f + 0.01f * x, 1e-4) << k;
    EXPECT_NEAR(v.root[2], 0.02f * x, 1e-4) << k;
    // Tangent (1, 0.01, 0.02) normalised; torch direction the bisector (0, 1, 1) / sqrt 2.
    const float tl = std::sqrt(1.0f + 0.0001f + 0.0004f);
    EXPECT_NEAR(v.tangent[0], 1.0f / tl, 1e-5);
    EXPECT_NEAR(v.tangent[2], 0.02f / tl, 1e-4);
    EXPECT_NEAR(v.dir[1], std::sqrt(0.5f), 1e-5);
    EXPECT_NEAR(v.dir[2], std::sqrt(0.5f), 1e-5);
    EXPECT_NEAR(v.leg_flange_mm, 6.0f, 1e-5);
  }
  EXPECT_EQ(t.out.front().events, ss::seam::kSeamStart);
  EXPECT_EQ(t.out.back().events, ss::seam::kSeamEnd);
  EXPECT_GE(t.tr.stats().joints_outliers, 1u);
  // The vertex at travel 10 is stamped with its nearest scanline (travel 10.0: index 40).
  EXPECT_EQ(t.out[10].timestamp_ns, 40000u);
}

TEST(SeamTracker, LatencyIsHalfAWindow) {
  // Vertex 10 (travel 10 mm) may only appear once a joint at 10 + window / 2 arrived.
  TrackerConfig c;
  c.window_mm = 4.0f;
  Tracker t(c);
  for (int i = 0; i <= 47; ++i) t.tr.add(line_joint(0.25f * static_cast<float>(i)), 0);  // up to 11.75
  ASSERT_EQ(t.out.size(), 10u);  // vertices 0..9
  t.tr.add(line_joint(12.0f), 0);
  ASSERT_EQ(t.out.size(), 11u);
  EXPECT_FLOAT_EQ(static_cast<float>(t.out.back().travel_mm), 10.0f);
}

TEST(SeamTracker, TrackingLostAndFoundAgain) {
  Tracker t;
  for (int i = 0; i <= 400; ++i) {
    const float x = 0.25f * static_cast<float>(i);
    if (x > 40.0f && x < 60.0f) continue;  // no joint for 20 mm
    t.tr.add(line_joint(x), 0);
  }
  t.tr.flush();
  int lost = 0, starts = 0;
  for (const auto& v : t.out) {
    lost += (v.events & ss::seam::kSeamLost) != 0;
    starts += (v.events & ss::seam::kSeamStart) != 0;
    if (v.joints != 0) {
      EXPECT_TRUE(v.travel_mm <= 43.0 || v.travel_mm >= 57.0) << v.travel_mm;
    }
  }
  EXPECT_EQ(lost, 1);
  EXPECT_EQ(starts, 2);
  EXPECT_EQ(t.tr.stats().lost, 1u);
}

TEST(SeamTracker, LostIsSaidForEveryHoleTheWindowCannotBridgeOverLostMm) {
  // Joints every 0.25 mm, none between 40 mm and 40 + hole. Vertices smooth over 6 mm (3 a side),
  // so a hole of up to about 6 mm still gives every vertex joints; past that a vertex finds none,
  // and as the hole is over lost_mm (5 mm) tracking is lost, once. The verdict must grow with the
  // hole: the tracker once judged it at the vertex it happened to skip to, and missed holes of
  // 6-8.5 mm and 9.25 mm.
  for (const float hole : {4.0f, 5.0f, 5.5f, 6.0f, 6.5f, 7.0f, 8.0f, 8.5f, 9.25f, 11.0f, 20.0f}) {
    Tracker t;
    for (int i = 0; i <= 400; ++i) {
      const float x = 0.25f * static_cast<float>(i);
      if (x > 40.0f && x < 40.0f + hole) continue;
      t.tr.add(line_joint(x), 0);
    }
    t.tr.flush();
    EXPECT_EQ(t.tr.stats().lost, hole >= 6.0f ? 1u : 0u) << "hole " << hole;
  }
}

TEST(SeamTracker, AGapIsAnEventOverGapLimitMmOnly) {
  // An open joint (no bead) whose root gap is `g` over 10 mm of a 50 mm seam, 0.2 mm elsewhere;
  // gap_limit_mm is 1 mm.
  for (const float g : {0.95f, 1.05f, 1.4f}) {
    Tracker t;
    for (int i = 0; i <= 200; ++i) {
      Joint j = line_joint(0.25f * static_cast<float>(i), 0.0f);
      j.root_gap_mm = (i >= 80 && i < 120) ? g : 0.2f;
      t.tr.add(j, 0);
    }
    t.tr.flush();
    int events = 0;
    for (const auto& v : t.out) events += (v.events & ss::seam::kSeamGap) != 0;
    EXPECT_EQ(events != 0, g > 1.0f) << g;
    EXPECT_EQ(t.tr.stats().gaps, static_cast<std::uint64_t>(events));
  }
}

TEST(SeamTracker, TackWeldIsAnEvent) {
  Tracker t;
  for (int i = 0; i <= 400; ++i) {
    const float x = 0.25f * static_cast<float>(i);
    t.tr.add(line_joint(x, (x >= 50.0f && x < 58.0f) ? 8.0f : 6.0f), 0);
  }
  t.tr.flush();
  for (const auto& v : t.out) {
    const bool tack = (v.events & ss::seam::kSeamTack) != 0;
    // The window's majority decides: a vertex is in the tack when most of its window is.
    EXPECT_EQ(tack, v.travel_mm >= 50.0 && v.travel_mm <= 57.0) << v.travel_mm;
    if (tack) {
      EXPECT_NEAR(v.leg_flange_mm, 8.0f, 1e-4);
    }
  }
}

// A stretch of wrong joints (a bead's flank taken for the web: an open joint, leg 0) once pulled
// the running leg down; the running leg was frozen while the leg stood over it, so the true 6 mm
// bead read as one tack for the rest of the scan (188 tack vertices on a gen_tprofile scan without
// tacks). A leg over the running leg for longer than max_tack_mm is the bead's size, not a tack.
TEST(SeamTracker, ALegOverTheRunningLegForLongerThanATackIsTheBeadNotATack) {
  Tracker t;
  for (int i = 0; i <= 800; ++i) {
    const float x = 0.25f * static_cast<float>(i);
    t.tr.add(line_joint(x, (x >= 20.0f && x < 40.0f) ? 0.0f : 6.0f), 0);
  }
  t.tr.flush();
  // The bead is recognised max_tack_mm after the wrong stretch ends (plus half the 6 mm window):
  // vertices before the stretch and past that point, none of the latter a tack.
  const double recognised = 40.0 + 3.0 + t.tr.config().max_tack_mm;
  int tacks = 0, before = 0, after = 0, tacks_after = 0;
  double last_tack = -1;
  for (const auto& v : t.out) {
    if (v.joints == 0) continue;
    const bool tack = (v.events & ss::seam::kSeamTack) != 0;
    if (tack) ++tacks, last_tack = v.travel_mm;
    before += v.travel_mm < 20.0 - 3.0 ? 1 : 0;
    if (v.travel_mm > recognised) ++after, tacks_after += tack ? 1 : 0;
  }
  EXPECT_LE(last_tack, recognised) << tacks << " tack vertices";
  EXPECT_GE(before, 15);                      // travel 0..16: 17 vertices
  EXPECT_GE(after, 125);                      // travel 74..200: 127 vertices
  EXPECT_EQ(tacks_after, 0);
  EXPECT_EQ(t.tr.stats().tacks, static_cast<std::uint64_t>(tacks));
}

TEST(SeamTracker, ScanTravellingBackwards) {
  Tracker t;
  for (int i = 0; i <= 100; ++i) t.tr.add(line_joint(25.0f - 0.25f * static_cast<float>(i)), 0);
  t.tr.flush();
  ASSERT_EQ(t.out.size(), 26u);
  EXPECT_FLOAT_EQ(static_cast<float>(t.out.front().travel_mm), 25.0f);
  EXPECT_FLOAT_EQ(static_cast<float>(t.out.back().travel_mm), 0.0f);
  EXPECT_LT(t.out[5].tangent[0], 0.0f);
  EXPECT_NEAR(t.out[5].root[1], 5.0f + 0.01f * 20.0f, 1e-4);
}

TEST(SeamTracker, HandEyeTransformMovesVerticesIntoTheRobotFrame) {
  Tracker t;
  // 90 degrees about z, then 100 mm along x: (x, y, z) -> (100 - y, x, z).
  const float m[16] = {0, -1, 0, 100, 1, 0, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};
  t.tr.set_transform(m);
  for (int i = 0; i <= 40; ++i) t.tr.add(line_joint(0.25f * static_cast<float>(i)), 0);
  t.tr.flush();
  ASSERT_FALSE(t.out.empty());
  const SeamVertex& v = t.out[4];  // travel 4: root (4, 5.04, 0.08)
  EXPECT_NEAR(v.root[0], 100.0f - 5.04f, 1e-4);
  EXPECT_NEAR(v.root[1], 4.0f, 1e-4);
  EXPECT_NEAR(v.root[2], 0.08f, 1e-4);
  EXPECT_NEAR(v.dir[0], -std::sqrt(0.5f), 1e-5);  // the direction turns, it does not move
  EXPECT_NEAR(v.dir[1], 0.0f, 1e-5);
}

TEST(SeamTracker, FullRingIsCounted) {
  TrackerConfig c;
  c.capacity = 8;  // a 6 mm window at 0.25 mm holds 24 joints
  Tracker t(c);
  for (int i = 0; i <= 100; ++i) t.tr.add(line_joint(0.25f * static_cast<float>(i)), 0);
  t.tr.flush();
  EXPECT_GT(t.tr.stats().joints_overwritten, 0u);
  EXPECT_FALSE(t.out.empty());
}

TEST(SeamTracker, EventNames) {
  char b[64];
  EXPECT_STREQ(ss::seam::seam_event_names(ss::seam::kSeamStart | ss::seam::kSeamTack, b, sizeof b), "start+tack");
  EXPECT_STREQ(ss::seam::seam_event_names(0, b, sizeof b), "");
  EXPECT_STREQ(ss::seam::seam_event_names(ss::seam::kSeamLost, b, 3), "");  // does not fit: nothing
}

// -- Against the simulator's true seam, over its range ------------------------------------------

struct Case {
  const char* name;
  void (*set)(ss::SimConfig&);
  double root_bound = 0.025;  // mm rms: about twice what was measured (the goal is 0.05)
};

const Case kCases[] = {
    {"default", [](ss::SimConfig&) {}},
    {"seed 11, one sensor", [](ss::SimConfig& c) { c.seed = 11, c.sensors = 1; }},
    {"concave bead", [](ss::SimConfig& c) { c.weld_convexity_mm = -0.8f; }},
    {"flat bead, leg 4", [](ss::SimConfig& c) { c.weld_convexity_mm = 0.0f, c.weld_leg_mm = 4.0f; }},
    {"convex 1.5, leg 10", [](ss::SimConfig& c) { c.weld_convexity_mm = 1.5f, c.weld_leg_mm = 10.0f; }},
    {"root gap 2 under the bead", [](ss::SimConfig& c) { c.root_gap_mm = 2.0f; }},
    {"open joint, gap 1.5, tacks", [](ss::SimConfig& c) { c.weld_leg_mm = 0.0f, c.root_gap_mm = 1.5f, c.tack_every_mm = 60.0f; }},
    {"tack welds on the bead", [](ss::SimConfig& c) { c.tack_every_mm = 50.0f, c.tack_leg_mm = 8.0f; }},
    {"spatter", [](ss::SimConfig& c) { c.spatter_per_m = 200.0f; }},
    {"reflections off the web, 5% near the joint", [](ss::SimConfig& c) { c.reflection = 0.05f; }},
    // The warp bends the flange across the profile: a straight line fits it less well (0.039).
    {"tilted 5 deg, warp 2 mm", [](ss::SimConfig& c) { c.tilt_deg = 5.0f, c.warp_mm = 2.0f; }, 0.05},
    {"dropouts 20%, outliers 2%", [](ss::SimConfig& c) { c.dropout = 0.2f, c.outlier = 0.02f; }},
    {"sparse: 300 points a profile, 0.5 mm", [](ss::SimConfig& c) { c.points_per_profile = 300, c.travel_step_mm = 0.5f; }},
};

// One ctest entry a scan, so that they run side by side.
class SeamRange : public ::testing::TestWithParam<Case> {};

TEST_P(SeamRange, RootAndToesAgainstTheTruth) {
  const Case& k = GetParam();
#if defined(SEAMSTREAM_CROSS)
  // Under qemu a scan costs 2.5-5 s: a scan on each ARM target (aarch64 a gap with tacks, armhf the other
  // scanner layout) guards that the extractor runs there as on the host
  // (SeamSimulator.FromTheReducedCloudAtFifteenPercent runs the default scan on both); the release build
  // runs all 13.
#if defined(__aarch64__)
  const char* const subset = "open joint, gap 1.5, tacks";
#else
  const char* const subset = "seed 11, one sensor";
#endif
  if (std::string(k.name) != subset)
    GTEST_SKIP() << "the cross builds run 1 of the 13 scans each (aarch64 the open joint with tacks, armhf one sensor); the release "
                    "build runs all";
#endif
  {
    ss::SimConfig c;
    c.length_mm = 200.0f;
    k.set(c);
    ss::SeamEvalOptions o;
    const ss::SeamEval r = ss::evaluate_seam(c, o);
    std::printf("[%s] root rms %.4f max %.3f mm, toe rms %.4f max %.3f mm, coverage %.4f, tacks %llu/%llu\n", k.name,
                r.root_rms_mm, r.root_max_mm, r.toe_rms_mm, r.toe_max_mm, r.coverage(),
                static_cast<unsigned long long>(r.tack_found), static_cast<unsigned long long>(r.tack_true));
    // The goals at 0.02 mm range noise are 0.05 (root) and 0.1 (toes); measured 0.003-0.013
    // root (0.039 on the warped plate) and 0.004-0.028 toes.
    EXPECT_LE(r.root_rms_mm, k.root_bound) << k.name;
    EXPECT_LE(r.toe_rms_mm, 0.05) << k.name;
    EXPECT_GE(r.coverage(), 0.99) << k.name;
    EXPECT_EQ(r.lost, 0u) << k.name;
    if (r.tack_true != 0) {
      EXPECT_GE(static_cast<double>(r.tack_found), 0.9 * static_cast<double>(r.tack_true)) << k.name;
    }
    EXPECT_LE(r.tack_vertices - r.tack_found, 2u) << k.name;  // no tack where there is none
    // An open joint's gap is measured; a bead hides it (NaN).
    double gap = 0;
    std::size_t ngap = 0, nan = 0;  // a bead's vertices: NaN
    for (const auto& v : r.seam) {
      if (v.joints == 0) continue;
      if (std::isnan(v.root_gap_mm)) {
        ++nan;
      } else {
        gap += static_cast<double>(v.root_gap_mm);
        ++ngap;
      }
    }
    if (c.weld_leg_mm == 0.0f) {
      ASSERT_GT(ngap, 0u) << k.name;
      // The lowest point seen on the face: up to a point spacing (0.2 mm here) above the gap's
      // bottom (measured 1.655 for 1.5).
      EXPECT_NEAR(gap / static_cast<double>(ngap), c.root_gap_mm + 0.1, 0.1) << k.name;
    } else {
      EXPECT_EQ(ngap, 0u) << k.name;
      EXPECT_GT(nan, 0u) << k.name;
    }
  }
}

INSTANTIATE_TEST_SUITE_P(SeamSimulator, SeamRange, ::testing::ValuesIn(kCases),
                         [](const ::testing::TestParamInfo<Case>& i) {
                           std::string n = i.param.name;
                           for (char& ch : n)
                             if (!std::isalnum(static_cast<unsigned char>(ch))) ch = '_';
                           return n;
                         });

TEST(SeamSimulator, FromTheReducedCloudAtFifteenPercent) {
  SEAMSTREAM_CROSS_AARCH64_ONLY();
  ss::SimConfig c;
  c.length_mm = 200.0f;
  ss::SeamEvalOptions o;
  o.target_keep = 0.15f;
  const ss::SeamEval r = ss::evaluate_seam(c, o);
  std::printf("[reduced 15%%] kept %.3f root rms %.4f toe rms %.4f coverage %.4f\n", r.kept_rate, r.root_rms_mm,
              r.toe_rms_mm, r.coverage());
  EXPECT_NEAR(r.kept_rate, 0.15, 0.01);
  // The goal is 0.1 mm; measured 0.008 (root) and 0.016 (toes).
  EXPECT_LE(r.root_rms_mm, 0.02);
  EXPECT_LE(r.toe_rms_mm, 0.04);
  EXPECT_GE(r.coverage(), 0.99);
}

TEST(SeamSimulator, FlatPlateHasNoSeam) {
  ss::SimConfig c;
  c.length_mm = 100.0f;
  c.web_height_mm = 0.0f;  // no web: a plate
  c.weld_leg_mm = 0.0f;
  const ss::SeamEval r = ss::evaluate_seam(c, {});
  EXPECT_EQ(r.joints, 0u);
  EXPECT_EQ(r.vertices, 0u);
}

}  // namespace
