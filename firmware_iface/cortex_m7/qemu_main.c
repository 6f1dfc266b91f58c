/* The image for QEMU's mps2-an500 (a Cortex-M7 board; mps2_an500.ld): the scan run, its results
 * written over Arm semihosting (qemu_io.h), and the exit code is the run's status.
 * scripts/check_m7_qemu.sh compares the line with the host build's (tests/c/m7_reference.c). */
#include <stdint.h>

#include "qemu_io.h"
#include "scan_run.h"

static char g_text[960];

int main(void) {
  scan_result r;
  scan_cost c = {qemu_systick_up, 0xFFFFFFu, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0};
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
    o = qemu_put(o, " seam_instructions_mean=");
    o = qemu_put_u64(o, c.seam_total * 2000000u / k / p);
    o = qemu_put(o, " seam_instructions_max=");
    o = qemu_put_u64(o, c.seam_max * 2000000u / k);
    o = qemu_put(o, " core_instructions_mean=");
    o = qemu_put_u64(o, c.core_total * 2000000u / k / p);
    o = qemu_put(o, " core_instructions_max=");
    o = qemu_put_u64(o, c.core_max * 2000000u / k);
    o = qemu_put(o, " filter_instructions_mean=");
    o = qemu_put_u64(o, c.filter_total * 2000000u / k / p);
    o = qemu_put(o, " filter_instructions_max=");
    o = qemu_put_u64(o, c.filter_max * 2000000u / k);
    o = qemu_put(o, " feature_instructions_mean=");
    o = qemu_put_u64(o, c.feature_total * 2000000u / k / p);
    o = qemu_put(o, " feature_instructions_max=");
    o = qemu_put_u64(o, c.feature_max * 2000000u / k);
    o = qemu_put(o, " split_push_instructions_mean=");
    o = qemu_put_u64(o, c.split_push_total * 2000000u / k / p);
    o = qemu_put(o, " split_push_instructions_max=");
    o = qemu_put_u64(o, c.split_push_max * 2000000u / k);
    o = qemu_put(o, " split_step_instructions_mean=");
    o = qemu_put_u64(o, c.split_step_total * 2000000u / k / p);
    o = qemu_put(o, " split_step_instructions_max=");
    o = qemu_put_u64(o, c.split_step_max * 2000000u / k);
    o = qemu_put(o, " target_instructions_mean=");
    o = qemu_put_u64(o, c.target_total * 2000000u / k / p);
    o = qemu_put(o, " target_instructions_max=");
    o = qemu_put_u64(o, c.target_max * 2000000u / k);
    o = qemu_put(o, " flat_stream_instructions_mean=");
    o = qemu_put_u64(o, c.flat_total * 2000000u / k / p);
    o = qemu_put(o, " flat_stream_instructions_max=");
    o = qemu_put_u64(o, c.flat_max * 2000000u / k);
    o = qemu_put(o, " feature_instance_bytes=");
    o = qemu_put_u64(o, r.feature_bytes);
    o = qemu_put(o, "\n");
    *o = 0;
    qemu_write(g_text);
  }
  qemu_exit(status);
  return status;
}
