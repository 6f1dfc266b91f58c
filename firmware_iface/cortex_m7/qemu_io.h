/* What the QEMU mps2-an500 images share (qemu_main.c, robot_qemu.c): Arm semihosting for their
 * output and exit code (qemu-system-arm -semihosting-config enable=on,target=native), and SysTick
 * as an instruction counter. Under QEMU's -icount shift=0 the virtual clock advances one
 * nanosecond an instruction, so SysTick's ticks count instructions, calibrated against a loop of a
 * known instruction count (qemu_calibration_ticks). */
#ifndef SEAMSTREAM_M7_QEMU_IO_H
#define SEAMSTREAM_M7_QEMU_IO_H

#include <stdint.h>

/* SysTick started: counting down at the processor clock, from 2^24 - 1, no interrupt. */
void qemu_systick_start(void);
/* SysTick read as a 24-bit counter that goes up. */
uint32_t qemu_systick_up(void);
/* The ticks of 1,000,000 iterations of a two-instruction loop (2,000,000 instructions); may be 0. */
uint64_t qemu_calibration_ticks(void);

/* s to the semihosting console. */
void qemu_write(const char* s);
/* The end of the run: its status as QEMU's exit code. */
void qemu_exit(int status);

/* s, and v in decimal, appended at o (no terminator); return the end. */
char* qemu_put(char* o, const char* s);
char* qemu_put_u64(char* o, uint64_t v);

#endif /* SEAMSTREAM_M7_QEMU_IO_H */
