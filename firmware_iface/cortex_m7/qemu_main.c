/* The image for QEMU's mps2-an500 (a Cortex-M7 board; mps2_an500.ld): the scan run, its results
 * written over Arm semihosting (qemu_io.h), and the exit code is the run's status.
 * scripts/check_m7_qemu.sh compares the line with the host build's (tests/c/m7_reference.c). */
#include <stdint.h>

#include "qemu_io.h"
#include "scan_run.h"

static char g_text[960];

int main(void) {
  scan_result r;
  scan_cost c = {qemu_systick_up, 0xFFFFFFu, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0};
  qemu_systick_start();
  const uint64_t cal_ticks = qemu_calibration_ticks();
  const int status = scan_run_timed(&r, &c);
  scan_format(&r, g_text, sizeof g_text);
  qemu_write("seamstream-m7: ");
  qemu_write(g_text);
  {
    /* Instructions a profile (QEMU -icount: ticks x 2,000,000 / the calibration loop's ticks). */
    char* o = g_text;
    const uint64_t p = c.profiles ? c.profiles : 1u, k = cal_ticks ? cal_ticks : 1u;
    o = qemu_put(o, "\nseamstream-m7-cost: profiles=");
    o = qemu_put_u64(o, c.profiles);
    o = qemu_put(o, " calibration_ticks=");
    o = qemu_put_u64(o, cal_ticks);
    const struct {
      const char *mean, *max;
      uint64_t total, most;
    } rows[] = {
        {" seam_instructions_mean=", " seam_instructions_max=", c.seam_total, c.seam_max},
        {" core_instructions_mean=", " core_instructions_max=", c.core_total, c.core_max},
        {" filter_instructions_mean=", " filter_instructions_max=", c.filter_total, c.filter_max},
        {" feature_instructions_mean=", " feature_instructions_max=", c.feature_total, c.feature_max},
        {" split_push_instructions_mean=", " split_push_instructions_max=", c.split_push_total, c.split_push_max},
        {" split_step_instructions_mean=", " split_step_instructions_max=", c.split_step_total, c.split_step_max},
        {" target_instructions_mean=", " target_instructions_max=", c.target_total, c.target_max},
        {" flat_stream_instructions_mean=", " flat_stream_instructions_max=", c.flat_total, c.flat_max}};
    unsigned i;
    for (i = 0; i < sizeof rows / sizeof rows[0]; ++i) {
      o = qemu_put(o, rows[i].mean);
      o = qemu_put_u64(o, rows[i].total * 2000000u / k / p);
      o = qemu_put(o, rows[i].max);
      o = qemu_put_u64(o, rows[i].most * 2000000u / k);
    }
    o = qemu_put(o, " check_instructions_total=");
    o = qemu_put_u64(o, c.check_total * 2000000u / k);
    o = qemu_put(o, " feature_instance_bytes=");
    o = qemu_put_u64(o, r.feature_bytes);
    o = qemu_put(o, "\n");
    *o = 0;
    qemu_write(g_text);
  }
  qemu_exit(status);
  return status;
}
