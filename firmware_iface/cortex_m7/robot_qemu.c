/* The robot correction on QEMU's mps2-an500 (a Cortex-M7; mps2_an500.ld): robot_run.c's workload,
 * its result line and its cost over Arm semihosting; the exit code is its status.
 * scripts/check_m7_robot_qemu.sh compares the line with the host's (tests/robot/robot_c_test.c). */
#include <stdint.h>

#include "robot_run.h"

static uint32_t semihost(uint32_t op, const void* arg) {
  register uint32_t r0 __asm__("r0") = op;
  register const void* r1 __asm__("r1") = arg;
  __asm__ volatile("bkpt 0xAB" : "+r"(r0) : "r"(r1) : "memory");
  return r0;
}
#define SYS_WRITE0 0x04u
#define SYS_EXIT_EXTENDED 0x20u
#define ADP_STOPPED_APPLICATION_EXIT 0x20026u

/* SysTick counting down at the processor clock, read as a counter that goes up; under -icount
 * shift=0 its ticks count instructions (calibrated against a loop of known length). */
#define SYST_CSR (*(volatile uint32_t*)0xE000E010u)
#define SYST_RVR (*(volatile uint32_t*)0xE000E014u)
#define SYST_CVR (*(volatile uint32_t*)0xE000E018u)
static uint32_t systick_up(void) { return 0xFFFFFFu - (SYST_CVR & 0xFFFFFFu); }
static void spin(uint32_t n) { __asm__ volatile("1: subs %0, %0, #1\n bne 1b" : "+r"(n) : : "cc"); }

static char* put(char* o, const char* s) {
  while (*s) *o++ = *s++;
  return o;
}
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

static char g_text[400];

int main(void) {
  robot_result r;
  robot_cost c = {systick_up, 0xFFFFFFu, 0, 0, 0, 0, 0, 0};
  uint32_t t0;
  uint64_t k;
  char* o;
  SYST_RVR = 0xFFFFFFu;
  SYST_CVR = 0u;
  SYST_CSR = 5u;
  t0 = systick_up();
  spin(1000000u);
  k = (uint64_t)((systick_up() - t0) & 0xFFFFFFu);
  if (k == 0) k = 1;
  (void)robot_run(&r, &c);
  (void)semihost(SYS_WRITE0, "seamstream-m7-robot: ");
  (void)semihost(SYS_WRITE0, robot_format(&r, g_text, sizeof g_text));
  o = put(g_text, "\nseamstream-m7-robot-cost: cycle_instructions_mean=");
  o = put_u64(o, c.cycles ? c.cycle_total * 2000000u / k / c.cycles : 0);
  o = put(o, " cycle_instructions_max=");
  o = put_u64(o, c.cycle_max * 2000000u / k);
  o = put(o, " push_instructions_mean=");
  o = put_u64(o, c.pushes ? c.push_total * 2000000u / k / c.pushes : 0);
  o = put(o, " push_instructions_max=");
  o = put_u64(o, c.push_max * 2000000u / k);
  o = put(o, "\n");
  *o = 0;
  (void)semihost(SYS_WRITE0, g_text);
  {
    const uint32_t exit_block[2] = {ADP_STOPPED_APPLICATION_EXIT, (uint32_t)r.status};
    (void)semihost(SYS_EXIT_EXTENDED, exit_block);
  }
  return r.status;
}
