/* The host build of the firmware's work (firmware_iface/cortex_m7/scan_run.c): the line the
 * Cortex-M7 image prints under QEMU must be this one, byte for byte (scripts/check_m7_qemu.sh). */
#include <stdio.h>

#include "../../firmware_iface/cortex_m7/scan_run.h"

int main(void) {
  scan_result r;
  char text[640];
  const int status = scan_run(&r);
  scan_format(&r, text, sizeof text);
  printf("seamstream-m7: %s", text);
  return status;
}
