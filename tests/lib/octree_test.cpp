#include "seamstream/window/octree.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <set>

namespace oc = seamstream::octree;

TEST(Octree, DigitsFollowEquationFive) {
  // q_m = i_m + 2 j_m + 4 k_m at every level m.
  const std::uint32_t i = 0b1011001, j = 0b0110110, k = 0b1100011;
  const std::uint64_t q = oc::encode(i, j, k);
  for (int m = 0; m < 7; ++m) {
    const unsigned expect = ((i >> m) & 1u) + 2u * ((j >> m) & 1u) + 4u * ((k >> m) & 1u);
    EXPECT_EQ(oc::digit(q, m), expect) << "level " << m;
  }
}

TEST(Octree, RoundTripsAllBits) {
  for (std::uint32_t v : {0u, 1u, 2u, 0x155555u, 0x0AAAAAu, 0x1FFFFFu, 123456u}) {
    const auto d = oc::decode(oc::encode(v, v ^ 0x1FFFFFu, (v * 7u) & 0x1FFFFFu));
    EXPECT_EQ(d.i, v);
    EXPECT_EQ(d.j, v ^ 0x1FFFFFu);
    EXPECT_EQ(d.k, (v * 7u) & 0x1FFFFFu);
  }
}

TEST(Octree, DistinctCellsHaveDistinctCodes) {
  std::set<std::uint64_t> codes;
  for (std::uint32_t i = 0; i < 16; ++i)
    for (std::uint32_t j = 0; j < 16; ++j)
      for (std::uint32_t k = 0; k < 16; ++k) codes.insert(oc::encode(i, j, k));
  EXPECT_EQ(codes.size(), 16u * 16u * 16u);
  // (x, -y, -z) style collisions of XOR hashes do not happen with interleaving.
  EXPECT_NE(oc::encode(3, 5, 9), oc::encode(3, 9, 5));
}

TEST(Octree, FloorNotTruncation) {
  // The cell at the origin must be as wide as any other: -0.5 belongs to cell -1, not 0.
  EXPECT_EQ(oc::cell_index(-0.5f, 0.0f, 1.0f / 4.0f), -1);
  EXPECT_EQ(oc::cell_index(-4.0f, 0.0f, 1.0f / 4.0f), -1);
  EXPECT_EQ(oc::cell_index(-4.001f, 0.0f, 1.0f / 4.0f), -2);
  EXPECT_EQ(oc::cell_index(0.0f, 0.0f, 1.0f / 4.0f), 0);
  EXPECT_EQ(oc::cell_index(3.999f, 0.0f, 1.0f / 4.0f), 0);
  EXPECT_EQ(oc::cell_index(4.0f, 0.0f, 1.0f / 4.0f), 1);
  EXPECT_EQ(oc::cell_index(7.0f, 10.0f, 1.0f / 4.0f), -1);
}

TEST(Octree, HugeAndNanValuesSaturate) {
  EXPECT_EQ(oc::cell_index(3e38f, 0.0f, 1e3f), std::int64_t{1} << 62);
  EXPECT_EQ(oc::cell_index(-3e38f, 0.0f, 1e3f), -(std::int64_t{1} << 62));
  EXPECT_EQ(oc::cell_index(std::nanf(""), 0.0f, 1.0f), -(std::int64_t{1} << 62));
}

TEST(Octree, LevelsOfEquationTwo) {
  EXPECT_EQ(oc::levels_for(4.0, 4.0), 0);
  EXPECT_EQ(oc::levels_for(4.0, 5.0), 1);
  EXPECT_EQ(oc::levels_for(4.0, 1024.0), 8);
  EXPECT_EQ(oc::levels_for(4.0, 1025.0), 9);
}
