// The one ring (core/ring.hpp): FIFO order, full and empty at every capacity (not only powers of
// two) across many wraps of its indices, drop-oldest, in-place slots, and the SPSC policy under two
// threads (every element arrives once, in order, with the contents written before it was published).
#include <gtest/gtest.h>

#include <atomic>
#include <cstdint>
#include <deque>
#include <thread>
#include <vector>

#include "seamstream/core/ring.hpp"

using seamstream::Ring;
namespace ring = seamstream::ring;

namespace {

// Against std::deque as the model: a pseudo-random mix of pushes and pops over many wraps.
template <class Policy>
void against_model(std::size_t cap) {
  std::vector<int> mem(cap + 1, -7);
  Ring<int, Policy> r(mem.data(), cap);
  std::deque<int> model;
  std::uint32_t x = 12345;
  int next = 0;
  for (int step = 0; step < 20000; ++step) {
    x = x * 1664525u + 1013904223u;
    if ((x >> 16) % 3 != 0) {
      const bool ok = r.push(next);
      ASSERT_EQ(ok, model.size() < cap) << "cap " << cap << " step " << step;
      if (ok) model.push_back(next);
      ++next;
    } else {
      int got = -1;
      const bool ok = r.pop(&got);
      ASSERT_EQ(ok, !model.empty());
      if (ok) {
        ASSERT_EQ(got, model.front());
        model.pop_front();
      }
    }
    ASSERT_EQ(r.size(), model.size());
    ASSERT_EQ(r.full(), model.size() == cap);
    ASSERT_EQ(r.empty(), model.empty());
    if (!model.empty()) ASSERT_EQ(*r.peek(), model.front());
    else ASSERT_EQ(r.peek(), nullptr);
  }
  ASSERT_EQ(mem[cap], -7) << "wrote past the storage";
}

}  // namespace

TEST(Ring, FifoAgainstModelEveryCapacity) {
  for (std::size_t cap : {1u, 2u, 3u, 5u, 7u, 8u, 31u, 64u, 100u}) {
    against_model<ring::SingleThread>(cap);
    against_model<ring::Spsc>(cap);
  }
}

TEST(Ring, CapacityZeroAndNoStorageTakeNothing) {
  Ring<int> r;
  EXPECT_EQ(r.capacity(), 0u);
  EXPECT_FALSE(r.push(1));
  EXPECT_FALSE(r.pop());
  EXPECT_EQ(r.peek(), nullptr);
  EXPECT_TRUE(r.full());
  EXPECT_FALSE(r.push_overwrite(1));
  EXPECT_EQ(r.size(), 0u);
  EXPECT_EQ(Ring<double>::required_bytes(10), 10 * sizeof(double));
}

TEST(Ring, PushOverwriteDropsTheOldest) {
  int mem[3];
  Ring<int> r(mem, 3);
  EXPECT_FALSE(r.push_overwrite(1));
  EXPECT_FALSE(r.push_overwrite(2));
  EXPECT_FALSE(r.push_overwrite(3));
  EXPECT_TRUE(r.push_overwrite(4));  // 1 goes
  EXPECT_TRUE(r.push_overwrite(5));  // 2 goes
  ASSERT_EQ(r.size(), 3u);
  EXPECT_EQ(r.at(0), 3);
  EXPECT_EQ(r.at(1), 4);
  EXPECT_EQ(r.at(2), 5);
  r.truncate(1);  // keeps the oldest
  ASSERT_EQ(r.size(), 1u);
  EXPECT_EQ(*r.peek(), 3);
  EXPECT_TRUE(r.push(6));
  EXPECT_EQ(r.at(1), 6);
  r.clear();
  EXPECT_TRUE(r.empty());
}

TEST(Ring, SlotsKeepTheirOwnState) {
  // Each slot points at its own part of a pool; push_slot writes in place, pop leaves the pointer.
  struct Slot {
    char* bytes;
    std::size_t len;
  };
  char pool[4 * 8];
  Slot slots[4];
  for (int i = 0; i < 4; ++i) slots[i] = {pool + i * 8, 0};
  Ring<Slot> r(slots, 4);
  for (int round = 0; round < 10; ++round) {
    Slot* s = r.push_slot();
    ASSERT_NE(s, nullptr);
    s->bytes[0] = static_cast<char>('a' + round);
    s->len = 1;
    r.commit();
    ASSERT_EQ(r.peek()->bytes[0], 'a' + round);
    ASSERT_TRUE(r.pop());
  }
  for (int i = 0; i < 4; ++i) {
    ASSERT_NE(r.push_slot(), nullptr);
    r.commit();
  }
  EXPECT_EQ(r.push_slot(), nullptr);
  for (const Slot& s : slots) EXPECT_TRUE(s.bytes >= pool && s.bytes < pool + sizeof pool);
}

// Two threads: a producer publishes 300,000 records a capacity whose payload is written before commit; the
// consumer must see each once, in order, with its payload whole. A ring whose indices are not
// published with release / read with acquire, or that reuses a slot before it is popped, fails
// here (under TSan at once; without it, as torn payloads).
TEST(Ring, SpscTwoThreadStress) {
  struct Rec {
    std::uint64_t seq;
    std::uint64_t check[6];
  };
  constexpr std::uint64_t kCount = 300000;
  for (std::size_t cap : {1u, 7u, 64u}) {
    // A one-slot ring hands over every record alone: on a loaded machine (the test command runs two tests
    // at once) each hand-over is a switch between the threads, 12.6 s for 300,000 (2026-12-25); 30,000
    // there, 300,000 through the larger rings.
    const std::uint64_t count = cap == 1 ? kCount / 10 : kCount;
    std::vector<Rec> mem(cap);
    Ring<Rec, ring::Spsc> r(mem.data(), cap);
    std::atomic<bool> bad{false};
    std::thread producer([&] {
      for (std::uint64_t i = 0; i < count;) {
        Rec* s = r.push_slot();
        if (s == nullptr) {
          std::this_thread::yield();
          continue;
        }
        s->seq = i;
        for (std::uint64_t k = 0; k < 6; ++k) s->check[k] = i * 31 + k;
        r.commit();
        ++i;
      }
    });
    std::uint64_t expect = 0;
    while (expect < count) {
      const Rec* p = r.peek();
      if (p == nullptr) {
        std::this_thread::yield();
        continue;
      }
      if (p->seq != expect) bad = true;
      for (std::uint64_t k = 0; k < 6; ++k)
        if (p->check[k] != expect * 31 + k) bad = true;
      ASSERT_TRUE(r.pop());
      ++expect;
    }
    producer.join();
    EXPECT_FALSE(bad.load()) << "cap " << cap;
    EXPECT_TRUE(r.empty());
  }
}

// PointChannel (core/point_channel.hpp), the split simplifier's hand-over: runs never wrap around
// the pool's end (the tail is skipped and counted as used until the consumer passes it), room is
// refused rather than overwritten, and a producer and a consumer thread see every run whole and in order.
#include <thread>

#include "seamstream/core/point_channel.hpp"

namespace ss = seamstream;

namespace {
struct RunRec {
  std::uint32_t start;
  std::uint32_t count;
  std::uint32_t seq;
};
}  // namespace

TEST(PointChannel, RunsSkipTheTailAndRoomIsRefused) {
  std::vector<RunRec> recs(4);
  std::vector<ss::Point> pool(10);
  ss::PointChannel<RunRec> ch;
  ch.reset(recs.data(), recs.size(), pool.data(), pool.size());
  EXPECT_EQ(ch.reserve(11), nullptr) << "a run longer than the pool";
  ss::Point* p = ch.reserve(6);
  ASSERT_EQ(p, pool.data());
  for (int i = 0; i < 6; ++i) p[i].tag = static_cast<std::uint32_t>(100 + i);
  ch.commit(RunRec{0, 0, 1}, 6);
  EXPECT_EQ(ch.reserve(6), nullptr) << "6 + 6 points in a pool of 10";
  ss::Point* q = ch.reserve(4);  // fits the tail exactly
  ASSERT_EQ(q, pool.data() + 6);
  for (int i = 0; i < 4; ++i) q[i].tag = static_cast<std::uint32_t>(200 + i);
  ch.commit(RunRec{0, 0, 2}, 4);
  const ss::Point* got = nullptr;
  const RunRec* r = ch.peek(&got);
  ASSERT_NE(r, nullptr);
  EXPECT_EQ(r->seq, 1u);
  EXPECT_EQ(r->count, 6u);
  EXPECT_EQ(got[5].tag, 105u);
  ch.pop();
  ss::Point* w = ch.reserve(5);  // the pool's front is free again (positions 0-5 consumed)
  ASSERT_EQ(w, pool.data());
  for (int i = 0; i < 5; ++i) w[i].tag = static_cast<std::uint32_t>(300 + i);
  ch.commit(RunRec{0, 0, 3}, 5);
  r = ch.peek(&got);
  ASSERT_NE(r, nullptr);
  EXPECT_EQ(r->seq, 2u);
  EXPECT_EQ(got[0].tag, 200u);
  EXPECT_EQ(got[3].tag, 203u);
  ch.pop();
  // Now 5 used at the front, read at 10: a run of 4 at position 5 fits without a skip; one of 6 does not.
  EXPECT_EQ(ch.reserve(6), nullptr);
  r = ch.peek(&got);
  ASSERT_NE(r, nullptr);
  EXPECT_EQ(r->seq, 3u);
  EXPECT_EQ(got[4].tag, 304u);
  ch.pop();
  EXPECT_EQ(ch.peek(&got), nullptr);
}

// An empty channel takes any run up to the pool's size, wherever its write position stands: a run
// longer than the free tail and than the position once waited for ever (push kOutputFull for good).
TEST(PointChannel, AnEmptyChannelTakesAnyRunThatFitsThePool) {
  std::vector<RunRec> recs(4);
  std::vector<ss::Point> pool(10);
  ss::PointChannel<RunRec> ch;
  ch.reset(recs.data(), recs.size(), pool.data(), pool.size());
  ASSERT_NE(ch.reserve(5), nullptr);
  ch.commit(RunRec{0, 0, 1}, 5);
  const ss::Point* got = nullptr;
  ASSERT_NE(ch.peek(&got), nullptr);
  ch.pop();
  ss::Point* p = ch.reserve(6);  // position 5, tail of 5: from the front
  ASSERT_EQ(p, pool.data());
  for (int i = 0; i < 6; ++i) p[i].tag = static_cast<std::uint32_t>(600 + i);
  ch.commit(RunRec{0, 0, 2}, 6);
  EXPECT_EQ(ch.reserve(1), nullptr) << "the skipped tail counts until the run is consumed";
  const RunRec* r = ch.peek(&got);
  ASSERT_NE(r, nullptr);
  EXPECT_EQ(got, pool.data());
  EXPECT_EQ(got[5].tag, 605u);
  ch.pop();
  EXPECT_EQ(ch.reserve(10), pool.data()) << "empty again: the whole pool, from the front";
}

TEST(PointChannel, TwoThreadsSeeEveryRunWholeAndInOrder) {
  std::vector<RunRec> recs(8);
  std::vector<ss::Point> pool(1000);
  ss::PointChannel<RunRec> ch;
  ch.reset(recs.data(), recs.size(), pool.data(), pool.size());
  constexpr std::uint32_t kRuns = 20000;
  std::thread producer([&] {
    std::uint32_t x = 12345;
    for (std::uint32_t k = 0; k < kRuns; ++k) {
      x = x * 1103515245u + 12345u;
      const std::size_t n = (x >> 16) % 400;  // 0..399 points, often past the pool's end
      ss::Point* p;
      while ((p = ch.reserve(n)) == nullptr) std::this_thread::yield();
      for (std::size_t i = 0; i < n; ++i) p[i].tag = k * 1000u + static_cast<std::uint32_t>(i);
      ch.commit(RunRec{0, 0, k}, n);
    }
  });
  std::uint32_t bad = 0;
  for (std::uint32_t k = 0; k < kRuns;) {
    const ss::Point* got = nullptr;
    const RunRec* r = ch.peek(&got);
    if (r == nullptr) {
      std::this_thread::yield();
      continue;
    }
    bad += r->seq != k;
    for (std::uint32_t i = 0; i < r->count; ++i) bad += got[i].tag != k * 1000u + i;
    ch.pop();
    ++k;
  }
  producer.join();
  EXPECT_EQ(bad, 0u);
}
