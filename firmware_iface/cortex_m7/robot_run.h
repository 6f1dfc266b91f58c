/* The robot correction's workload, the same on the host (tests/robot/robot_c_test.c) and on the
 * Cortex-M7 (robot_qemu.c, scripts/check_m7_robot_qemu.sh): a 200-vertex seam that drifts 0.05 mm
 * sideways and rises 0.01 mm a millimetre of travel, a robot model 2 mm beside it moving 0.2 mm a
 * cycle whose corrections show 2 cycles late, 1,000 cycles through the C ABI (seamstream_robot.h). */
#ifndef SEAMSTREAM_ROBOT_RUN_H
#define SEAMSTREAM_ROBOT_RUN_H

#include <stdint.h>

#include "seamstream/seamstream_robot.h"

typedef struct {
  uint32_t (*now)(void); /* a counter that goes up (NULL: untimed) */
  uint32_t wrap_mask;    /* its width */
  uint64_t cycles, cycle_total, cycle_max, pushes, push_total, push_max;
} robot_cost;

typedef struct {
  double max_err_mm, rms_err_mm; /* the TCP's distance from the seam across the motion, 20..198 mm */
  ss_robot_stats stats;
  int lag;                       /* the lag the stage measured */
  int status;                    /* 0, or the first ss_status that was not SS_OK */
} robot_result;

/* Runs the workload; returns result->status. */
int robot_run(robot_result* result, robot_cost* cost);
/* The result as one line of integers (errors in nanometres), the same on every target: what
 * scripts/check_m7_robot_qemu.sh compares. Returns out. */
char* robot_format(const robot_result* result, char* out, unsigned long cap);

#endif
