/* CMSDK APB UART driver (ARM DDI0479C; QEMU hw/char/cmsdk-apb-uart.c). The UART holds one byte
 * each way; the RX interrupt moves each byte into a ring, the TX interrupt feeds the next one. */
#include "cmsdk_uart.h"

#include "mps2_an386.h"

#define UART_DATA(b)      MPS2_REG((b) + 0x00u)
#define UART_STATE(b)     MPS2_REG((b) + 0x04u)
#define UART_CTRL(b)      MPS2_REG((b) + 0x08u)
#define UART_INTSTATUS(b) MPS2_REG((b) + 0x0Cu)
#define UART_BAUDDIV(b)   MPS2_REG((b) + 0x10u)

#define STATE_TXFULL    (1u << 0)
#define STATE_RXFULL    (1u << 1)
#define STATE_RXOVERRUN (1u << 3)
#define CTRL_TX_EN      (1u << 0)
#define CTRL_RX_EN      (1u << 1)
#define CTRL_TX_INTEN   (1u << 2)
#define CTRL_RX_INTEN   (1u << 3)
#define INT_TX          (1u << 0)
#define INT_RX          (1u << 1)

#define RX_MASK (CMSDK_UART_RX_RING - 1u)
#define TX_MASK (CMSDK_UART_TX_RING - 1u)

static inline uint32_t irq_save(void)
{
    uint32_t primask;
    __asm volatile("mrs %0, primask\n\tcpsid i" : "=r"(primask)::"memory");
    return primask;
}

static inline void irq_restore(uint32_t primask)
{
    __asm volatile("msr primask, %0" ::"r"(primask) : "memory");
}

void cmsdk_uart_init(const cmsdk_uart *u, uint32_t baud)
{
    uint32_t div = MPS2_SYSCLK_HZ / baud;
    UART_BAUDDIV(u->base) = div < 16u ? 16u : div; /* the UART's minimum divisor is 16 */
    UART_INTSTATUS(u->base) = INT_TX | INT_RX;
    UART_CTRL(u->base) = CTRL_TX_EN | CTRL_RX_EN | CTRL_TX_INTEN | CTRL_RX_INTEN;
    NVIC_ISER0 = (1u << u->irq_rx) | (1u << u->irq_tx);
}

size_t cmsdk_uart_rx_available(const cmsdk_uart *u)
{
    return (size_t)(u->rings->rx_head - u->rings->rx_tail);
}

size_t cmsdk_uart_read(const cmsdk_uart *u, uint8_t *buf, size_t cap)
{
    cmsdk_uart_rings *r = u->rings;
    uint32_t tail = r->rx_tail;
    size_t n = 0;
    while (n < cap && tail != r->rx_head)
        buf[n++] = r->rx[tail++ & RX_MASK];
    r->rx_tail = tail;
    return n;
}

size_t cmsdk_uart_tx_free(const cmsdk_uart *u)
{
    return (size_t)(CMSDK_UART_TX_RING - (u->rings->tx_head - u->rings->tx_tail));
}

size_t cmsdk_uart_write(const cmsdk_uart *u, const uint8_t *buf, size_t len)
{
    cmsdk_uart_rings *r = u->rings;
    size_t free_bytes = cmsdk_uart_tx_free(u);
    size_t n = len < free_bytes ? len : free_bytes;
    uint32_t head = r->tx_head;
    for (size_t i = 0; i < n; ++i)
        r->tx[head++ & TX_MASK] = buf[i];
    uint32_t primask = irq_save();
    r->tx_head = head;
    if (!r->tx_busy && r->tx_tail != r->tx_head) {
        /* Idle transmitter: start it; the TX interrupt sends the rest. */
        r->tx_busy = 1u;
        UART_DATA(u->base) = r->tx[r->tx_tail++ & TX_MASK];
        r->tx_bytes++;
    }
    irq_restore(primask);
    return n;
}

void cmsdk_uart_rx_isr(const cmsdk_uart *u)
{
    /* Few register accesses a byte (each is a trip through the emulator's I/O path): clear the
     * interrupt, then take bytes while the holding register is full. The interrupt may come
     * again for a byte this loop already took: then the register is empty and nothing is read. */
    cmsdk_uart_rings *r = u->rings;
    UART_INTSTATUS(u->base) = INT_RX;
    uint32_t state = UART_STATE(u->base);
    while (state & STATE_RXFULL) {
        uint8_t byte = (uint8_t)UART_DATA(u->base);
        r->rx_bytes++;
        if (r->rx_head - r->rx_tail < CMSDK_UART_RX_RING)
            r->rx[r->rx_head++ & RX_MASK] = byte;
        else
            r->rx_dropped++;
        state = UART_STATE(u->base);
    }
    if (state & STATE_RXOVERRUN) {
        UART_STATE(u->base) = STATE_RXOVERRUN;
        r->rx_overrun++;
    }
}

void cmsdk_uart_tx_isr(const cmsdk_uart *u)
{
    cmsdk_uart_rings *r = u->rings;
    UART_INTSTATUS(u->base) = INT_TX;
    if (r->tx_tail != r->tx_head && !(UART_STATE(u->base) & STATE_TXFULL)) {
        UART_DATA(u->base) = r->tx[r->tx_tail++ & TX_MASK];
        r->tx_bytes++;
    } else if (r->tx_tail == r->tx_head) {
        r->tx_busy = 0u;
    }
}

void mps2_console_putc_polled(char c)
{
    UART_CTRL(MPS2_UART2_BASE) |= CTRL_TX_EN;
    if (UART_BAUDDIV(MPS2_UART2_BASE) < 16u)
        UART_BAUDDIV(MPS2_UART2_BASE) = 16u;
    while (UART_STATE(MPS2_UART2_BASE) & STATE_TXFULL) {
    }
    UART_DATA(MPS2_UART2_BASE) = (uint8_t)c;
}
