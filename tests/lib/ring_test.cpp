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
    std::vector<Rec> mem(cap);
    Ring<Rec, ring::Spsc> r(mem.data(), cap);
    std::atomic<bool> bad{false};
    std::thread producer([&] {
      for (std::uint64_t i = 0; i < kCount;) {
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
    while (expect < kCount) {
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
