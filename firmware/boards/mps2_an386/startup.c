/* Reset and exception entry of the mps2-an386 board: vector table, .data copy, .bss zero,
 * FPU enable (CPACR), stack painting, then main(). No C library start-up code is used. */
#include <stdint.h>

#include "mps2_an386.h"

extern uint32_t _sidata, _sdata, _edata, _sbss, _ebss, _sstack, _estack;
extern int main(void);

void reset_handler(void);
void default_handler(void);
void fault_handler(void);

/* The peripheral handlers of this board (cmsdk_uart.c, systick_clock.c). */
void SysTick_Handler(void);
void uart0_rx_handler(void);
void uart0_tx_handler(void);
void uart1_rx_handler(void);
void uart1_tx_handler(void);
void uart2_rx_handler(void);
void uart2_tx_handler(void);

typedef void (*vector)(void);

/* Cortex-M4 system exceptions, then the external interrupts numbered as QEMU's hw/arm/mps2.c
 * wires them: UART n RX on IRQ 2n, TX on IRQ 2n + 1 (n = 0, 1, 2). */
__attribute__((section(".isr_vector"), used))
static const vector vector_table[16 + MPS2_NUM_IRQ] = {
    (vector)(uintptr_t)&_estack,
    reset_handler,
    fault_handler, /* NMI */
    fault_handler, /* HardFault */
    fault_handler, /* MemManage */
    fault_handler, /* BusFault */
    fault_handler, /* UsageFault */
    0, 0, 0, 0,
    default_handler, /* SVCall */
    default_handler, /* DebugMonitor */
    0,
    default_handler, /* PendSV */
    SysTick_Handler,
    [16 + MPS2_IRQ_UART0_RX] = uart0_rx_handler,
    [16 + MPS2_IRQ_UART0_TX] = uart0_tx_handler,
    [16 + MPS2_IRQ_UART1_RX] = uart1_rx_handler,
    [16 + MPS2_IRQ_UART1_TX] = uart1_tx_handler,
    [16 + MPS2_IRQ_UART2_RX] = uart2_rx_handler,
    [16 + MPS2_IRQ_UART2_TX] = uart2_tx_handler,
};

void reset_handler(void)
{
    /* FPU first: CP10 and CP11 full access (CPACR bits 20..23), before any float instruction. */
    SCB_CPACR |= (0xFu << 20);
    __asm volatile("dsb\n\tisb" ::: "memory");

    const uint32_t *src = &_sidata;
    for (uint32_t *dst = &_sdata; dst < &_edata;)
        *dst++ = *src++;
    for (uint32_t *dst = &_sbss; dst < &_ebss;)
        *dst++ = 0u;

    /* Paint the stack below the current frame; the deepest overwritten word is the high-water. */
    uint32_t *sp;
    __asm volatile("mov %0, sp" : "=r"(sp));
    for (uint32_t *w = &_sstack; w < sp - 16; ++w)
        *w = MPS2_STACK_PAINT;

    (void)main();
    for (;;)
        __asm volatile("wfi");
}

uint32_t board_stack_used_bytes(void)
{
    const uint32_t *w = &_sstack;
    while (w < &_estack && *w == MPS2_STACK_PAINT)
        ++w;
    return (uint32_t)((uintptr_t)&_estack - (uintptr_t)w);
}

uint32_t board_stack_size_bytes(void)
{
    return (uint32_t)((uintptr_t)&_estack - (uintptr_t)&_sstack);
}

void default_handler(void)
{
    for (;;)
        __asm volatile("wfi");
}

/* A fault says so on the console UART (polled: interrupts may be what failed) and stops. */
void fault_handler(void)
{
    static const char msg[] = "\nFAULT cfsr=";
    uint32_t cfsr = SCB_CFSR;
    for (const char *c = msg; *c; ++c)
        mps2_console_putc_polled(*c);
    for (int shift = 28; shift >= 0; shift -= 4)
        mps2_console_putc_polled("0123456789abcdef"[(cfsr >> shift) & 0xFu]);
    mps2_console_putc_polled('\n');
    for (;;)
        __asm volatile("wfi");
}
