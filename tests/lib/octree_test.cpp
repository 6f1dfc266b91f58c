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

#include "seamstream/core/rng.hpp"
#include "seamstream/window/cell_window.hpp"

TEST(Octree, CellCodeIsTheEncoding) {
  // CellWindow::code (by bit deposits where the CPU has BMI2) is octree::encode of the cell's
  // indices' low 21 bits, with the feature bit of its key: negative travel indices, every bit of
  // each axis, and random cells.
  namespace win = seamstream::window;
  seamstream::Rng rng(38);
  for (int t = 0; t < 20000; ++t) {
    win::Cell c{};
    c.ti = t < 64 ? (std::int64_t{1} << (t % 42)) - (t >= 42 ? 3 : 0) : static_cast<std::int64_t>(rng.next()) >> 23;
    c.cj = static_cast<std::int32_t>(t < 64 ? (1u << (t % 21)) : rng.next() >> 43);
    c.ck = static_cast<std::int32_t>(t < 64 ? oc::kAxisMask >> (t % 21) : rng.next() >> 43);
    c.key = (t % 3 == 0) ? oc::kFeatureBit : 0;
    const std::uint64_t want = oc::encode(static_cast<std::uint32_t>(static_cast<std::uint64_t>(c.ti)),
                                          static_cast<std::uint32_t>(c.cj), static_cast<std::uint32_t>(c.ck)) |
                               c.key;
    ASSERT_EQ(win::CellWindow::code(c), want) << t << " " << c.ti << " " << c.cj << " " << c.ck;
  }
}
