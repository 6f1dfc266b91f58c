/* The image for QEMU's mps2-an500 (a Cortex-M7 board; mps2_an500.ld): the scan run, its results
 * written over Arm semihosting (qemu-system-arm -semihosting-config enable=on,target=native), and
 * the exit code is the run's status. scripts/check_m7_qemu.sh compares the line with the host
 * build's (tests/c/m7_reference.c). */
#include <stdint.h>

#include "scan_run.h"

/* Semihosting call: operation in r0, argument in r1, BKPT 0xAB on M-profile. */
static uint32_t semihost(uint32_t op, const void* arg) {
  register uint32_t r0 __asm__("r0") = op;
  register const void* r1 __asm__("r1") = arg;
  __asm__ volatile("bkpt 0xAB" : "+r"(r0) : "r"(r1) : "memory");
  return r0;
}

#define SYS_WRITE0 0x04u
#define SYS_EXIT_EXTENDED 0x20u
#define ADP_STOPPED_APPLICATION_EXIT 0x20026u

static char g_text[640];

/* SysTick, counting down at the processor clock; read as a counter that goes up. Under QEMU's
 * -icount shift=0 the virtual clock advances one nanosecond an instruction, so its ticks count
 * instructions (calibrated below against a loop of a known instruction count). */
#define SYST_CSR (*(volatile uint32_t*)0xE000E010u)
#define SYST_RVR (*(volatile uint32_t*)0xE000E014u)
#define SYST_CVR (*(volatile uint32_t*)0xE000E018u)
static uint32_t systick_up(void) { return 0xFFFFFFu - (SYST_CVR & 0xFFFFFFu); }

/* n iterations of two instructions (subs, bne). */
static void spin(uint32_t n) { __asm__ volatile("1: subs %0, %0, #1\n bne 1b" : "+r"(n) : : "cc"); }

static char* put_u64(char* o, uint64_t v) {
  char t[21];
  int k = 0;
  do {
    t[k++] = (char)('0' + (int)(v % 10u));
    v /= 10u;
  } while (v != 0u);
  while (k > 0) *o++ = t[--k];
  return o;
}
static char* put_s(char* o, const char* s) {
  while (*s) *o++ = *s++;
  return o;
}

int main(void) {
  scan_result r;
  scan_cost c = {systick_up, 0xFFFFFFu, 0, 0, 0, 0, 0, 0, 0, 0, 0};
  SYST_RVR = 0xFFFFFFu;
  SYST_CVR = 0u;
  SYST_CSR = 5u; /* enabled, processor clock, no interrupt */
  const uint32_t t0 = systick_up();
  spin(1000000u);
  const uint64_t cal_ticks = (uint64_t)((systick_up() - t0) & 0xFFFFFFu);
  const int status = scan_run_timed(&r, &c);
  const uint32_t exit_block[2] = {ADP_STOPPED_APPLICATION_EXIT, (uint32_t)status};
  scan_format(&r, g_text, sizeof g_text);
  (void)semihost(SYS_WRITE0, "seamstream-m7: ");
  (void)semihost(SYS_WRITE0, g_text);
  {
    /* Instructions a profile (QEMU -icount: ticks x 2,000,000 / the calibration loop's ticks). */
    char* o = g_text;
    const uint64_t p = c.profiles ? c.profiles : 1u, k = cal_ticks ? cal_ticks : 1u;
    o = put_s(o, "\nseamstream-m7-cost: profiles=");
    o = put_u64(o, c.profiles);
    o = put_s(o, " calibration_ticks=");
    o = put_u64(o, cal_ticks);
    o = put_s(o, " seam_instructions_mean=");
    o = put_u64(o, c.seam_total * 2000000u / k / p);
    o = put_s(o, " seam_instructions_max=");
    o = put_u64(o, c.seam_max * 2000000u / k);
    o = put_s(o, " core_instructions_mean=");
    o = put_u64(o, c.core_total * 2000000u / k / p);
    o = put_s(o, " core_instructions_max=");
    o = put_u64(o, c.core_max * 2000000u / k);
    o = put_s(o, " filter_instructions_mean=");
    o = put_u64(o, c.filter_total * 2000000u / k / p);
    o = put_s(o, " filter_instructions_max=");
    o = put_u64(o, c.filter_max * 2000000u / k);
    o = put_s(o, " feature_instructions_mean=");
    o = put_u64(o, c.feature_total * 2000000u / k / p);
    o = put_s(o, " feature_instructions_max=");
    o = put_u64(o, c.feature_max * 2000000u / k);
    o = put_s(o, " feature_instance_bytes=");
    o = put_u64(o, r.feature_bytes);
    o = put_s(o, "\n");
    *o = 0;
    (void)semihost(SYS_WRITE0, g_text);
  }
  (void)semihost(SYS_EXIT_EXTENDED, exit_block);
  return status;
}
