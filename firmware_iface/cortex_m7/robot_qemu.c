/* The robot correction on QEMU's mps2-an500 (a Cortex-M7; mps2_an500.ld): robot_run.c's workload,
 * its result line and its cost over Arm semihosting (qemu_io.h); the exit code is its status.
 * scripts/check_m7_robot_qemu.sh compares the line with the host's (tests/robot/robot_c_test.c). */
#include <stdint.h>

#include "qemu_io.h"
#include "robot_run.h"

static char g_text[400];

int main(void) {
  robot_result r;
  robot_cost c = {qemu_systick_up, 0xFFFFFFu, 0, 0, 0, 0, 0, 0};
  uint64_t k;
  char* o;
  qemu_systick_start();
  k = qemu_calibration_ticks();
  if (k == 0) k = 1;
  (void)robot_run(&r, &c);
  qemu_write("seamstream-m7-robot: ");
  qemu_write(robot_format(&r, g_text, sizeof g_text));
  o = qemu_put(g_text, "\nseamstream-m7-robot-cost: cycle_instructions_mean=");
  o = qemu_put_u64(o, c.cycles ? c.cycle_total * 2000000u / k / c.cycles : 0);
  o = qemu_put(o, " cycle_instructions_max=");
  o = qemu_put_u64(o, c.cycle_max * 2000000u / k);
  o = qemu_put(o, " push_instructions_mean=");
  o = qemu_put_u64(o, c.pushes ? c.push_total * 2000000u / k / c.pushes : 0);
  o = qemu_put(o, " push_instructions_max=");
  o = qemu_put_u64(o, c.push_max * 2000000u / k);
  o = qemu_put(o, "\n");
  *o = 0;
  qemu_write(g_text);
  qemu_exit(r.status);
  return r.status;
}
