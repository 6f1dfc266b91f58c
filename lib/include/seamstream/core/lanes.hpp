// Four float lanes for the core's inner loops, as a compiler vector type: GCC and Clang lower it to
// SSE on x86-64, NEON on aarch64 and armhf with NEON, and to plain scalar code on a Cortex-M7 (no
// vector unit), so the core keeps one source and no intrinsics. Each lane sums its own subset of the
// points in a fixed order and the lanes are added in a fixed order at the end, so a result is the
// same on every target that evaluates float the IEEE way (the core is built without -ffast-math and
// with -ffp-contract=off where the target has a fused multiply-add).
#pragma once

namespace seamstream {

typedef float F4 __attribute__((vector_size(16)));  // NOLINT(modernize-use-using): attribute syntax

inline constexpr int kLanes = 4;

/// Whether F4 maps to a vector unit (SSE2, NEON). Without one (Cortex-M7) each lane is a scalar
/// register, and the few loops that go wide only to break a latency chain keep their plain form.
#if defined(__SSE2__) || defined(__ARM_NEON)
inline constexpr bool kVectorUnit = true;
#else
inline constexpr bool kVectorUnit = false;
#endif

/// Whether the core's hottest functions (the curvature fit, the placing loop) also have a build for
/// AVX2, chosen at run time where the CPU has it. Their float operations are the same in the same
/// order (no FMA), so the results are bit for bit those of the SSE2 build; the VEX three-operand
/// forms only drop register copies. SEAMSTREAM_NO_AVX2 leaves the SSE2 build alone.
#if defined(__x86_64__)
/// Whether this CPU has AVX2, asked once: the one query behind has_avx2() below and the laser line's
/// choice of its AVX2 scan (optics/laser_line.cpp).
inline bool cpu_has_avx2() noexcept {
  static const bool yes = __builtin_cpu_supports("avx2") != 0;
  return yes;
}
#endif
#if defined(__x86_64__) && !defined(SEAMSTREAM_NO_AVX2)
#define SEAMSTREAM_AVX2_KERNELS 1
/// Set to true, has_avx2() answers false and the SSE2 builds run: the test suite runs on AVX2 CPUs, so
/// this is how it checks, in one binary, that both builds keep the same points. Flip it only while no
/// simplifier is running (it is read once a call of each dispatched function).
inline bool g_avx2_disabled = false;
inline bool has_avx2() noexcept { return cpu_has_avx2() && !g_avx2_disabled; }
#else
#define SEAMSTREAM_AVX2_KERNELS 0
#endif

/// (a0 + a1) + (a2 + a3): a fixed order.
inline float lane_sum(F4 a) noexcept { return (a[0] + a[1]) + (a[2] + a[3]); }

/// {lane_sum(a), lane_sum(b), lane_sum(c), lane_sum(d)}, bit for bit, by a 4 x 4 transpose: three
/// additions for four sums instead of three shuffles and three additions for each.
[[gnu::always_inline]] inline F4 lane_sums(F4 a, F4 b, F4 c, F4 d) noexcept {
  if constexpr (!kVectorUnit) return F4{lane_sum(a), lane_sum(b), lane_sum(c), lane_sum(d)};
  const F4 ab_lo = __builtin_shufflevector(a, b, 0, 4, 1, 5), ab_hi = __builtin_shufflevector(a, b, 2, 6, 3, 7);
  const F4 cd_lo = __builtin_shufflevector(c, d, 0, 4, 1, 5), cd_hi = __builtin_shufflevector(c, d, 2, 6, 3, 7);
  const F4 l0 = __builtin_shufflevector(ab_lo, cd_lo, 0, 1, 4, 5), l1 = __builtin_shufflevector(ab_lo, cd_lo, 2, 3, 6, 7);
  const F4 l2 = __builtin_shufflevector(ab_hi, cd_hi, 0, 1, 4, 5), l3 = __builtin_shufflevector(ab_hi, cd_hi, 2, 3, 6, 7);
  return (l0 + l1) + (l2 + l3);
}

inline F4 splat(float v) noexcept { return F4{v, v, v, v}; }

}  // namespace seamstream
