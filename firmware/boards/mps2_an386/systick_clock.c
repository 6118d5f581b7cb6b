/* SysTick clock (ARMv7-M SysTick: CSR, RVR, CVR; ICSR.PENDSTSET tells a wrap not yet counted). */
#include "systick_clock.h"

#include "mps2_an386.h"

#define SCB_ICSR MPS2_REG(0xE000ED04u)
#define ICSR_PENDSTSET (1u << 26)
#define CSR_ENABLE (1u << 0)
#define CSR_TICKINT (1u << 1)
#define CSR_CLKSOURCE_CPU (1u << 2)

#define CYCLES_PER_TICK (MPS2_SYSCLK_HZ / SYSTICK_HZ)

static volatile uint32_t systick_wraps;

void SysTick_Handler(void);
void SysTick_Handler(void)
{
    systick_wraps++;
}

void systick_clock_init(void)
{
    systick_wraps = 0u;
    SYST_RVR = CYCLES_PER_TICK - 1u;
    SYST_CVR = 0u;
    SYST_CSR = CSR_ENABLE | CSR_TICKINT | CSR_CLKSOURCE_CPU;
}

uint64_t systick_clock_cycles_fast(void)
{
    /* With interrupts enabled a wrap is counted by the interrupt at once: read the count on
     * both sides of the counter and retry if it moved (one register access as a rule). */
    uint32_t primask;
    __asm volatile("mrs %0, primask" : "=r"(primask));
    if (primask)
        return systick_clock_cycles();
    uint32_t wraps, value;
    do {
        wraps = systick_wraps;
        value = SYST_CVR;
    } while (wraps != systick_wraps);
    uint32_t elapsed_in_tick = (CYCLES_PER_TICK - 1u) - value;
    /* Just after a wrap its interrupt may not have run yet: then it is still pending. */
    if (elapsed_in_tick < CYCLES_PER_TICK / 16u && (SCB_ICSR & ICSR_PENDSTSET))
        wraps++;
    return (uint64_t)wraps * CYCLES_PER_TICK + elapsed_in_tick;
}

uint64_t systick_clock_cycles(void)
{
    uint32_t primask;
    __asm volatile("mrs %0, primask\n\tcpsid i" : "=r"(primask)::"memory");
    uint32_t wraps = systick_wraps;
    uint32_t value = SYST_CVR;
    /* A wrap between the interrupt mask and the read is pending, not yet in systick_wraps:
     * re-read the counter after the wrap so the two agree. */
    if (SCB_ICSR & ICSR_PENDSTSET) {
        value = SYST_CVR;
        wraps++;
    }
    __asm volatile("msr primask, %0" ::"r"(primask) : "memory");
    uint32_t elapsed_in_tick = (CYCLES_PER_TICK - 1u) - value;
    return (uint64_t)wraps * CYCLES_PER_TICK + elapsed_in_tick;
}
