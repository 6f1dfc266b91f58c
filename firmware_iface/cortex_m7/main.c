/* The hardware image (link.ld, an STM32H7-class part): the scan run, its results left in memory
 * for a debugger. No heap, no stdio. The QEMU image (qemu_main.c) prints the same results. */
#include <stdint.h>

#include "scan_run.h"

volatile scan_result g_result;

int main(void) {
  scan_result r;
  const int status = scan_run(&r);
  g_result = r;
  return status;
}
