// Zero heap allocations after init: global operator new and malloc are replaced by counting
// versions, and streaming a million points through the stage must not call them.
// Built without sanitizers (they interpose malloc themselves).
#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <new>
#include <vector>

#include "seamstream/host/sim.hpp"
#include "seamstream/simplifier.hpp"

extern "C" void* __libc_malloc(std::size_t);
extern "C" void* __libc_calloc(std::size_t, std::size_t);
extern "C" void* __libc_realloc(void*, std::size_t);
extern "C" void __libc_free(void*);

namespace {
std::atomic<bool> g_armed{false};
std::atomic<long> g_allocs{0};
inline void note() {
  if (g_armed.load(std::memory_order_relaxed)) g_allocs.fetch_add(1, std::memory_order_relaxed);
}
}  // namespace

extern "C" void* malloc(std::size_t n) {
  note();
  return __libc_malloc(n);
}
extern "C" void* calloc(std::size_t a, std::size_t b) {
  note();
  return __libc_calloc(a, b);
}
extern "C" void* realloc(void* p, std::size_t n) {
  note();
  return __libc_realloc(p, n);
}
extern "C" void free(void* p) { __libc_free(p); }

void* operator new(std::size_t n) {
  note();
  void* p = __libc_malloc(n ? n : 1);
  if (!p) std::abort();
  return p;
}
void* operator new[](std::size_t n) { return operator new(n); }
void operator delete(void* p) noexcept { __libc_free(p); }
void operator delete[](void* p) noexcept { __libc_free(p); }
void operator delete(void* p, std::size_t) noexcept { __libc_free(p); }
void operator delete[](void* p, std::size_t) noexcept { __libc_free(p); }

namespace ss = seamstream;

namespace {
void sink(void* ctx, const ss::Point*, std::size_t n, const ss::CellInfo&) { *static_cast<std::uint64_t*>(ctx) += n; }
}  // namespace

TEST(ZeroAllocation, CountersWork) {
  g_allocs = 0;
  g_armed = true;
  void* p = std::malloc(16);
  auto* q = new int(3);
  g_armed = false;
  std::free(p);
  delete q;
  EXPECT_EQ(g_allocs.load(), 2) << "the counting replacements are not in effect";
}

TEST(ZeroAllocation, StreamingAMillionPointsAllocatesNothing) {
  for (ss::Mode mode : {ss::Mode::kOctreeCurvature, ss::Mode::kBoundingBox, ss::Mode::kCurvatureSampling}) {
    ss::SimConfig sc;
    sc.length_mm = 160.0f;  // 2 sensors x 800 points x 641 profiles = 1.03 M points
    ss::ProfileSim sim(sc);
    ss::Config cfg;
    cfg.mode = mode;
    cfg.target_keep = 0.15f;
    ss::Budget bud;
    std::vector<unsigned char> raw(ss::Simplifier::required_bytes(cfg, bud) + 16);
    std::vector<ss::Point> buf(sim.max_points());
    void* arena = reinterpret_cast<void*>((reinterpret_cast<std::uintptr_t>(raw.data()) + 15) / 16 * 16);
    std::uint64_t kept = 0;
    ss::Status st;
    g_allocs = 0;
    g_armed = true;
    ss::Simplifier* s = ss::Simplifier::create(cfg, bud, arena, raw.size() - 16, sink, &kept, &st);
    ss::Scanline l;
    std::uint64_t in = 0;
    while (s && sim.next(buf.data(), &l)) {
      (void)s->push(l);
      in += l.count;
    }
    if (s) (void)s->flush();
    g_armed = false;
    ASSERT_NE(s, nullptr);
    EXPECT_GE(in, 1000000u);
    EXPECT_EQ(g_allocs.load(), 0) << ss::mode_name(mode) << ": the stage allocated";
    EXPECT_GT(kept, 0u);
    EXPECT_TRUE(s->stats().balanced());
  }
}
