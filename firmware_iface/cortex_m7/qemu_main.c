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

static char g_text[400];

int main(void) {
  scan_result r;
  const int status = scan_run(&r);
  const uint32_t exit_block[2] = {ADP_STOPPED_APPLICATION_EXIT, (uint32_t)status};
  scan_format(&r, g_text, sizeof g_text);
  (void)semihost(SYS_WRITE0, "seamstream-m7: ");
  (void)semihost(SYS_WRITE0, g_text);
  (void)semihost(SYS_EXIT_EXTENDED, exit_block);
  return status;
}
