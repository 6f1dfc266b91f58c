/* See qemu_io.h. */
#include "qemu_io.h"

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

#define SYST_CSR (*(volatile uint32_t*)0xE000E010u)
#define SYST_RVR (*(volatile uint32_t*)0xE000E014u)
#define SYST_CVR (*(volatile uint32_t*)0xE000E018u)

void qemu_systick_start(void) {
  SYST_RVR = 0xFFFFFFu;
  SYST_CVR = 0u;
  SYST_CSR = 5u; /* enabled, processor clock, no interrupt */
}

uint32_t qemu_systick_up(void) { return 0xFFFFFFu - (SYST_CVR & 0xFFFFFFu); }

/* n iterations of two instructions (subs, bne). */
static void spin(uint32_t n) { __asm__ volatile("1: subs %0, %0, #1\n bne 1b" : "+r"(n) : : "cc"); }

uint64_t qemu_calibration_ticks(void) {
  const uint32_t t0 = qemu_systick_up();
  spin(1000000u);
  return (uint64_t)((qemu_systick_up() - t0) & 0xFFFFFFu);
}

void qemu_write(const char* s) { (void)semihost(SYS_WRITE0, s); }

void qemu_exit(int status) {
  const uint32_t exit_block[2] = {ADP_STOPPED_APPLICATION_EXIT, (uint32_t)status};
  (void)semihost(SYS_EXIT_EXTENDED, exit_block);
}

char* qemu_put(char* o, const char* s) {
  while (*s) *o++ = *s++;
  return o;
}

char* qemu_put_u64(char* o, uint64_t v) {
  char t[21];
  int k = 0;
  do {
    t[k++] = (char)('0' + (int)(v % 10u));
    v /= 10u;
  } while (v != 0u);
  while (k > 0) *o++ = t[--k];
  return o;
}
