/* seamstream robot correction, C ABI (C99; no C++ in this header). docs/robot_interfaces.md.
 *
 * The correction stage of lib/ (seamstream/robot/correction.hpp) for firmware that talks to the robot
 * controller itself: seam vertices in (ss_seam_vertex, in the robot's base frame), and each robot
 * cycle the actual TCP position in; out the correction that brings the TCP onto the seam at its own
 * travel: only across the direction of motion, relative steps against the sum already sent (the
 * robot's 0-5 cycles of lag measured or given), clamped per cycle and in total, with a deadband and a
 * gain; held (or ramped to zero) where there is no seam yet, the seam is lost, or the source ended.
 * Pure numbers: the caller speaks RSI's XML or EGM's protobuf.
 *
 *   ss_robot_config c; ss_robot_default_config(&c);
 *   static unsigned char mem[...] __attribute__((aligned(16)));   // >= ss_robot_required_bytes(&c)
 *   ss_robot* r; ss_robot_init(mem, sizeof mem, &c, &r);
 *   ss_robot_push_vertex(r, &v);                                  // as the seam stage gives them
 *   ss_robot_cycle(r, tcp_mm, now_ns, &out);                      // every robot cycle: send out.corr_mm
 *
 * Every call: no allocation, no exception, no global state.
 * Cost on the Cortex-M7 (QEMU mps2-an500 with -icount shift=0, instructions; MinSizeRel;
 * scripts/check_m7_robot_qemu.sh at 2026-12-24, firmware_iface/cortex_m7/robot_run.c's workload: a
 * 200-vertex seam, a robot 2 cycles late, 1,000 cycles): ss_robot_cycle 29,100 instructions a cycle on
 * average, 29,600 at most (the lag estimate over 6 lags x 24 cycles in doubles is most of it: about
 * 75 us at 400 MHz, 2% of RSI's 4 ms); ss_robot_push_vertex 216 on average, 240 at most.
 * Worst stack on the Cortex-M7 (MinSizeRel, scripts/stack_usage.py build-m7): ss_robot_cycle 512 bytes,
 * ss_robot_init 160, ss_robot_push_vertex 144, ss_robot_required_bytes 96, the rest under 24.
 * Memory (ss_robot_required_bytes on a 64-bit host): 3,456 bytes + 64 a vertex of vertex_capacity:
 * 19,840 bytes for 256 vertices (the image's), 265,600 with the default 4,096.
 */
#ifndef SEAMSTREAM_ROBOT_H
#define SEAMSTREAM_ROBOT_H

#include <stddef.h>
#include <stdint.h>

#include "seamstream/seamstream.h"
#include "seamstream/seamstream_seam.h"

#ifdef __cplusplus
extern "C" {
#endif

#define SS_ROBOT_RELATIVE 0u /* each cycle's step (RSI RSI_ON(#RELATIVE)) */
#define SS_ROBOT_ABSOLUTE 1u /* the total offset (RSI #ABSOLUTE, EGM path correction) */
#define SS_ROBOT_HOLD 0u     /* without seam: keep the total */
#define SS_ROBOT_RAMP 1u     /* without seam: bring the total to zero at ramp_mm a cycle */

typedef struct {
  int8_t side;             /* the seam side tracked: -1 or 1 (-1) */
  uint8_t mode;            /* SS_ROBOT_RELATIVE (default) or SS_ROBOT_ABSOLUTE */
  uint8_t on_loss;         /* SS_ROBOT_HOLD (default) or SS_ROBOT_RAMP */
  int8_t lag_cycles;       /* the robot's lag 0..5; -1: measured (default) */
  float gain;              /* (0, 1] (1) */
  float deadband_mm;       /* (0.002) */
  float max_step_mm;       /* longest step a cycle (0.5) */
  float max_total_mm;      /* longest total offset (20) */
  float torch_offset_mm;   /* aim along the torch direction (0) */
  float cross_offset_mm;   /* aim along tangent x torch direction (0) */
  float ramp_mm;           /* SS_ROBOT_RAMP's decrease a cycle (0.05) */
  float min_motion_mm;     /* travel the direction of motion needs (0.5) */
  float max_gap_mm;        /* vertices farther apart: the seam is lost between (5) */
  uint32_t max_age_ms;     /* older vertices are lost; 0: no limit (0) */
  uint32_t vertex_capacity; /* vertices held (4096) */
  double quantum_mm;       /* the wire's resolution, steps rounded to it; 0: none (0) */
} ss_robot_config;

/* Why a cycle held instead of tracking (ss_robot_output.state). */
#define SS_ROBOT_TRACKING 0u
#define SS_ROBOT_NO_SEAM_YET 1u
#define SS_ROBOT_LOST 2u
#define SS_ROBOT_ENDED 3u
#define SS_ROBOT_NO_MOTION 4u
#define SS_ROBOT_LAG_UNKNOWN 5u

typedef struct {
  double corr_mm[3];   /* to send: relative, this cycle's step; absolute, the total (base frame) */
  double total_mm[3];  /* the total offset after this cycle */
  double dir[3];       /* the direction of motion (0 while unknown) */
  uint32_t age_ms;     /* now - the aim's vertex time (EGM's age) */
  uint8_t state;       /* SS_ROBOT_* */
  uint8_t clamped;     /* 1 when the step or the total was clamped */
  int8_t lag;          /* the lag in use, -1 while unknown */
} ss_robot_output;

typedef struct {
  uint64_t cycles, tracking, held_no_seam, held_lost, held_ended, held_no_motion, held_lag;
  uint64_t clamped_step, clamped_total, deadband;
  uint64_t vertices, vertices_lost, vertices_other_side, vertices_bad, vertices_dropped;
  uint64_t stale, resyncs, lag_changes;
  double largest_mm;
} ss_robot_stats;

typedef struct ss_robot ss_robot;

void ss_robot_default_config(ss_robot_config* c);
/* Bytes an instance needs; 0 when the configuration is invalid. O(1). */
size_t ss_robot_required_bytes(const ss_robot_config* c);
/* Places an instance in [mem, mem + len) (16-byte aligned, len >= ss_robot_required_bytes()).
 * SS_OK, SS_ERR_ARGUMENT, SS_ERR_TOO_SMALL or SS_ERR_MISALIGNED. O(1). */
ss_status ss_robot_init(void* mem, size_t len, const ss_robot_config* c, ss_robot** out);
/* A seam vertex (base frame); other sides counted and skipped, a lost one breaks the seam. O(1). */
ss_status ss_robot_push_vertex(ss_robot* r, const ss_seam_vertex* v);
/* The source ended: past its last vertex the correction is held. */
ss_status ss_robot_end_of_source(ss_robot* r);
/* One robot cycle: the actual TCP (mm, base frame) and now in the vertices' clock (ns).
 * O(log vertex_capacity) plus the lag estimate's fixed 6 x 24 cycles. */
ss_status ss_robot_cycle(ss_robot* r, const double tcp_mm[3], uint64_t now_ns, ss_robot_output* out);
/* Cycles were missed (the robot silent or restarted): the position history starts again. */
ss_status ss_robot_resync(ss_robot* r);
void ss_robot_get_stats(const ss_robot* r, ss_robot_stats* out);

#ifdef __cplusplus
}
#endif

#endif /* SEAMSTREAM_ROBOT_H */
