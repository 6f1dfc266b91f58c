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

/// (a0 + a1) + (a2 + a3): a fixed order.
inline float lane_sum(F4 a) noexcept { return (a[0] + a[1]) + (a[2] + a[3]); }

inline F4 splat(float v) noexcept { return F4{v, v, v, v}; }

}  // namespace seamstream
