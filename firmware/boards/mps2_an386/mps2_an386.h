/* Memory map and register addresses of QEMU's mps2-an386 (hw/arm/mps2.c, ARM AN386). */
#ifndef QUADHIL_MPS2_AN386_H
#define QUADHIL_MPS2_AN386_H

#include <stdint.h>

#define MPS2_REG(addr) (*(volatile uint32_t *)(addr))

/* System control space (ARMv7-M). */
#define SCB_CPACR  MPS2_REG(0xE000ED88u)
#define SCB_CFSR   MPS2_REG(0xE000ED28u)
#define NVIC_ISER0 MPS2_REG(0xE000E100u)
#define SYST_CSR   MPS2_REG(0xE000E010u)
#define SYST_RVR   MPS2_REG(0xE000E014u)
#define SYST_CVR   MPS2_REG(0xE000E018u)

/* The FPGA's system clock: SysTick (processor clock source) and the UARTs run on it. */
#define MPS2_SYSCLK_HZ 25000000u

/* CMSDK APB UARTs: UART n RX interrupt 2n, TX interrupt 2n + 1 (hw/arm/mps2.c). */
#define MPS2_UART0_BASE 0x40004000u
#define MPS2_UART1_BASE 0x40005000u
#define MPS2_UART2_BASE 0x40006000u
#define MPS2_IRQ_UART0_RX 0
#define MPS2_IRQ_UART0_TX 1
#define MPS2_IRQ_UART1_RX 2
#define MPS2_IRQ_UART1_TX 3
#define MPS2_IRQ_UART2_RX 4
#define MPS2_IRQ_UART2_TX 5
#define MPS2_NUM_IRQ 32

#define MPS2_STACK_PAINT 0xC0FFEE5Au

/* Implemented in cmsdk_uart.c: polled output on the console UART, for the fault handler. */
void mps2_console_putc_polled(char c);
/* Implemented in board_mps2.c: one console line, prefix then text. */
void mps2_console_line(const char *prefix, const char *text);
/* The build's configuration of the application, called between board_init and fw_app_init
 * (default_config.c, a mission's generated one, or the self-test's). */
void mps2_configure(void);
/* Implemented in startup.c: painted-stack high-water mark and the stack block's size. */
uint32_t board_stack_used_bytes(void);
uint32_t board_stack_size_bytes(void);

#endif
