// The real organized stereo scan streams through the core: rows as scanlines, NaN slots
// counted as rejected, the counters adding up after every row.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <vector>

#include "seamstream/drivers/cloud_io.hpp"
#include "seamstream/host/harness.hpp"

namespace ss = seamstream;

TEST(MugReplay, RowsStreamThroughWithCountersAddingUp) {
  std::string err;
  auto r = ss::io::CloudReader::open((std::filesystem::path(SEAMSTREAM_TEST_DATA) / "table_scene_mug_stereo_textured.pcd").string(), &err);
  ASSERT_TRUE(r) << err;
  const std::size_t w = r->info().width;
  for (std::uint8_t axis : {std::uint8_t{0}, std::uint8_t{1}}) {
    auto rr = ss::io::CloudReader::open((std::filesystem::path(SEAMSTREAM_TEST_DATA) / "table_scene_mug_stereo_textured.pcd").string(), &err);
    ss::Config cfg;
    cfg.travel_axis = axis;  // y follows the rows; x is the wrong axis and must still be safe
    ss::Budget bud;
    auto h = ss::Harness::make(cfg, bud, &err);
    ASSERT_TRUE(h) << err;
    std::vector<ss::Point> row(w);
    std::vector<unsigned char> ex(w * rr->info().extras_stride);
    std::size_t nan = 0, total = 0;
    std::uint32_t seq = 0;
    for (;;) {
      const long n = rr->read(row.data(), ex.data(), w, &err);
      ASSERT_GE(n, 0) << err;
      if (n == 0) break;
      for (long i = 0; i < n; ++i) {
        auto& p = row[static_cast<std::size_t>(i)];
        p.x_mm *= 1000.0f;  // PCL data is in metres, the core in millimetres
        p.y_mm *= 1000.0f;
        p.z_mm *= 1000.0f;
        nan += std::isnan(p.x_mm);
        row[static_cast<std::size_t>(i)].tag = static_cast<std::uint32_t>(total + static_cast<std::size_t>(i));
      }
      total += static_cast<std::size_t>(n);
      ss::Scanline l;
      l.header.sequence = seq++;
      l.points = row.data();
      l.count = static_cast<std::size_t>(n);
      ASSERT_EQ(h->stage().push(l), ss::Status::kOk);
      ASSERT_TRUE(h->stage().stats().balanced()) << "row " << seq;
    }
    ASSERT_EQ(h->stage().flush(), ss::Status::kOk);
    const auto& s = h->stage().stats();
    EXPECT_EQ(total, 307200u);
    EXPECT_EQ(s.points_in, 307200u);
    EXPECT_EQ(s.scanlines, 480u);
    EXPECT_EQ(s.rejected_nonfinite, nan);
    EXPECT_TRUE(s.balanced());
    EXPECT_EQ(s.live_points, 0u);
    EXPECT_GT(s.kept(), 0u);
    EXPECT_LT(s.kept(), total - nan);
    EXPECT_TRUE(h->stage().self_check());
    // Kept points are original, finite points.
    for (const auto& p : h->kept) ASSERT_FALSE(std::isnan(p.x_mm));
  }
}
