// The allocation counter (tests/alloc_counter.hpp) for the C test of the two-core ABI
// (tests/c/split_test.c): arming and reading it from C.
#include "../alloc_counter.hpp"

extern "C" void split_alloc_arm(int on) {
  if (on) g_allocs.store(0, std::memory_order_relaxed);
  g_armed.store(on != 0, std::memory_order_seq_cst);
}
extern "C" long split_alloc_count(void) { return g_allocs.load(std::memory_order_relaxed); }
