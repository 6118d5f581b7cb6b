/* The board clock: SysTick on the 25 MHz system clock, interrupting at 1 kHz, extended to a
 * 64-bit count of system-clock cycles. Under QEMU's -icount shift=N every guest instruction
 * advances this clock by exactly 2^N ns, so a difference of two readings counts instructions. */
#ifndef QUADHIL_SYSTICK_CLOCK_H
#define QUADHIL_SYSTICK_CLOCK_H

#include <stdint.h>

#define SYSTICK_HZ 1000u

void systick_clock_init(void);
/* System-clock cycles (25 MHz) since systick_clock_init; monotonic. */
uint64_t systick_clock_cycles(void);
/* The same with fewer register accesses (one, when interrupts are enabled). */
uint64_t systick_clock_cycles_fast(void);

#endif
