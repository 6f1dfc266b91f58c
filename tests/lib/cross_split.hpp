// The heavy figure tests under qemu-user: each runs on one of the two ARM targets (its figures and
// bounds the same), the host runs every one. armhf takes those where a 32-bit target differs (counters,
// sizes, the packed encoding's bit arithmetic); aarch64 the float-heavy whole-scan figures. Together
// they cost the two ARM stages about 30 s of wall clock less (docs/testing.md, "Under qemu").
#pragma once

#include <gtest/gtest.h>

#if defined(SEAMSTREAM_CROSS) && defined(__aarch64__)
#define SEAMSTREAM_CROSS_ARMHF_ONLY() \
  GTEST_SKIP() << "under qemu this figure test runs on armhf only (32-bit: counters, sizes, bit packing); the host runs it too"
#else
#define SEAMSTREAM_CROSS_ARMHF_ONLY() static_cast<void>(0)
#endif

#if defined(SEAMSTREAM_CROSS) && defined(__arm__)
#define SEAMSTREAM_CROSS_AARCH64_ONLY() \
  GTEST_SKIP() << "under qemu this whole-scan figure test runs on aarch64 only; the host runs it too"
#else
#define SEAMSTREAM_CROSS_AARCH64_ONLY() static_cast<void>(0)
#endif
