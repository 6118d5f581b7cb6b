/* CMSDK APB UART driver: interrupt-driven receive and transmit through ring buffers, so a
 * burst on one UART never stalls another (each has its own buffers and interrupts). */
#ifndef QUADHIL_CMSDK_UART_H
#define QUADHIL_CMSDK_UART_H

#include <stddef.h>
#include <stdint.h>

/* Ring sizes in bytes (powers of two). RX holds a burst between two polls of the main loop; a
 * full RX ring drops the new byte and counts it (rx_dropped), never blocks the interrupt. */
#define CMSDK_UART_RX_RING 512u
#define CMSDK_UART_TX_RING 2048u

typedef struct {
    volatile uint8_t rx[CMSDK_UART_RX_RING];
    volatile uint8_t tx[CMSDK_UART_TX_RING];
    volatile uint32_t rx_head, rx_tail; /* head written by the RX interrupt, tail by the reader */
    volatile uint32_t tx_head, tx_tail; /* head written by the writer, tail by the TX interrupt */
    volatile uint32_t rx_bytes, tx_bytes, rx_dropped, rx_overrun;
    volatile uint8_t tx_busy;           /* a byte is in the UART's TX holding register */
} cmsdk_uart_rings;

typedef struct {
    uint32_t base;
    int irq_rx, irq_tx;
    cmsdk_uart_rings *rings;
} cmsdk_uart;

/* Set the baud divisor, enable RX/TX and their interrupts in the UART and the NVIC. */
void cmsdk_uart_init(const cmsdk_uart *u, uint32_t baud);
/* Bytes waiting in the RX ring. */
size_t cmsdk_uart_rx_available(const cmsdk_uart *u);
/* Copy at most cap received bytes out of the RX ring; never waits. */
size_t cmsdk_uart_read(const cmsdk_uart *u, uint8_t *buf, size_t cap);
/* Queue at most len bytes into the TX ring (what fits); never waits. */
size_t cmsdk_uart_write(const cmsdk_uart *u, const uint8_t *buf, size_t len);
/* Free bytes in the TX ring. */
size_t cmsdk_uart_tx_free(const cmsdk_uart *u);
/* The interrupt bodies (the vector table's handlers call them). */
void cmsdk_uart_rx_isr(const cmsdk_uart *u);
void cmsdk_uart_tx_isr(const cmsdk_uart *u);

#endif
