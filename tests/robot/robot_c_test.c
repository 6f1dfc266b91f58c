/* The robot correction's C ABI (seamstream_robot.h) from C99: its argument checks, and the workload
 * the Cortex-M7 image runs (firmware_iface/cortex_m7/robot_run.c) against a robot model 2 cycles late:
 * the TCP on the seam within 1 um past 20 mm, the lag measured, the counters adding up. */
#include <stdio.h>
#include <string.h>

#include "robot_run.h"

static int fails = 0;
#define CHECK(c)                                                   \
  do {                                                             \
    if (!(c)) {                                                    \
      fprintf(stderr, "robot_c_test:%d: failed: %s\n", __LINE__, #c); \
      ++fails;                                                     \
    }                                                              \
  } while (0)

static unsigned char mem[300 * 1024] __attribute__((aligned(16)));

int main(void) {
  ss_robot_config c;
  ss_robot* r = 0;
  robot_result res;
  robot_cost cost;
  double tcp[3] = {0, 0, 0};
  ss_robot_output o;
  ss_robot_default_config(&c);
  CHECK(c.side == -1 && c.mode == SS_ROBOT_RELATIVE && c.lag_cycles == -1);
  CHECK(ss_robot_required_bytes(&c) > 0 && ss_robot_required_bytes(&c) <= sizeof mem);
  c.vertex_capacity = 256;
  printf("robot_c_test: ss_robot_required_bytes %lu (256 vertices)\n", (unsigned long)ss_robot_required_bytes(&c));
  c.vertex_capacity = 4096;
  printf("robot_c_test: ss_robot_required_bytes %lu (4096 vertices)\n", (unsigned long)ss_robot_required_bytes(&c));
  CHECK(ss_robot_init(mem + 1, sizeof mem - 1, &c, &r) == SS_ERR_MISALIGNED);
  CHECK(ss_robot_init(mem, 100, &c, &r) == SS_ERR_TOO_SMALL);
  c.side = 0;
  CHECK(ss_robot_required_bytes(&c) == 0);
  CHECK(ss_robot_init(mem, sizeof mem, &c, &r) == SS_ERR_ARGUMENT);
  c.side = 1;
  c.mode = 7;
  CHECK(ss_robot_init(mem, sizeof mem, &c, &r) == SS_ERR_ARGUMENT);
  c.mode = SS_ROBOT_ABSOLUTE;
  CHECK(ss_robot_init(mem, sizeof mem, &c, &r) == SS_OK && r != 0);
  CHECK(ss_robot_cycle(r, 0, 0, &o) == SS_ERR_ARGUMENT);
  CHECK(ss_robot_push_vertex(r, 0) == SS_ERR_ARGUMENT);
  CHECK(ss_robot_cycle(r, tcp, 0, &o) == SS_OK && o.state == SS_ROBOT_NO_MOTION && o.corr_mm[1] == 0.0);

  memset(&cost, 0, sizeof cost);
  CHECK(robot_run(&res, &cost) == 0);
  printf("robot_c_test: rms %.6f mm, max %.6f mm past 20 mm, lag %d, cycles %llu tracking %llu clamped %llu\n",
         res.rms_err_mm, res.max_err_mm, res.lag, (unsigned long long)res.stats.cycles,
         (unsigned long long)res.stats.tracking, (unsigned long long)res.stats.clamped_step);
  {
    char line[400];
    printf("seamstream-m7-robot: %s\n", robot_format(&res, line, sizeof line));
  }
  CHECK(res.max_err_mm < 1e-3);
  CHECK(res.lag == 2);
  CHECK(res.stats.cycles == 1000);
  CHECK(res.stats.cycles == res.stats.tracking + res.stats.held_no_seam + res.stats.held_lost + res.stats.held_ended +
                                res.stats.held_no_motion + res.stats.held_lag);
  CHECK(res.stats.vertices == 200);
  CHECK(res.stats.held_ended > 0); /* the seam ends at 199 mm, the robot at 200 */
  return fails == 0 ? 0 : 1;
}
