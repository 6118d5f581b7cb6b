/* The board interface (firmware/board/board.h) on QEMU's mps2-an386, a Cortex-M4F:
 *
 *   BOARD_LINK_HIL     UART0 (0x40004000, IRQ 0/1)   QEMU's first  -serial
 *   BOARD_LINK_GROUND  UART1 (0x40005000, IRQ 2/3)   QEMU's second -serial
 *   console            UART2 (0x40006000, IRQ 4/5)   QEMU's third  -serial: the budget lines
 *
 * Each UART has its own RX and TX rings filled and drained by its own interrupts, so a burst
 * on one link never stalls the other. The clock is SysTick (systick_clock.c). The tick hooks
 * measure each control tick in system-clock cycles and write one console line per tick:
 *
 *   "T <cycles, hex>"                           after every tick
 *   "S <ticks> <worst cycles> <stack bytes> <HIL RX dropped> <HIL TX dropped> <ground RX
 *    dropped> <ground TX dropped>"   every 1000 ticks (decimal; dropped: bytes).
 * Under QEMU's -icount shift=N a cycle of this 25 MHz clock is 40 ns of virtual
 * time and an instruction 2^N ns, so instructions = cycles * 40 / 2^N (missions/qemu_budget.py). */
#include "board.h"

#include "cmsdk_uart.h"
#include "mps2_an386.h"
#include "systick_clock.h"

#define HIL_BAUD     1562500u /* divisor 16, the fastest this UART runs; 1 kHz HIL needs > 1.03 M */
#define GROUND_BAUD  921600u
#define CONSOLE_BAUD 921600u

static cmsdk_uart_rings hil_rings, ground_rings, console_rings;
static const cmsdk_uart uarts[3] = {
    {MPS2_UART0_BASE, MPS2_IRQ_UART0_RX, MPS2_IRQ_UART0_TX, &hil_rings},
    {MPS2_UART1_BASE, MPS2_IRQ_UART1_RX, MPS2_IRQ_UART1_TX, &ground_rings},
    {MPS2_UART2_BASE, MPS2_IRQ_UART2_RX, MPS2_IRQ_UART2_TX, &console_rings},
};
#define CONSOLE (&uarts[2])

static uint32_t tx_dropped[2];
static uint64_t tick_start_cycles;
static uint32_t ticks, worst_tick_cycles;

void uart0_rx_handler(void) { cmsdk_uart_rx_isr(&uarts[0]); }
void uart0_tx_handler(void) { cmsdk_uart_tx_isr(&uarts[0]); }
void uart1_rx_handler(void) { cmsdk_uart_rx_isr(&uarts[1]); }
void uart1_tx_handler(void) { cmsdk_uart_tx_isr(&uarts[1]); }
void uart2_rx_handler(void) { cmsdk_uart_rx_isr(&uarts[2]); }
void uart2_tx_handler(void) { cmsdk_uart_tx_isr(&uarts[2]); }

static void console_text(const char *s)
{
    size_t n = 0;
    while (s[n])
        ++n;
    (void)cmsdk_uart_write(CONSOLE, (const uint8_t *)s, n);
}

void mps2_console_line(const char *prefix, const char *text)
{
    console_text(prefix);
    console_text(text);
    console_text("\n");
}

static char *put_dec(char *p, uint32_t v)
{
    char digits[10];
    int n = 0;
    do {
        digits[n++] = (char)('0' + v % 10u);
        v /= 10u;
    } while (v);
    while (n)
        *p++ = digits[--n];
    return p;
}

static char *put_hex(char *p, uint32_t v)
{
    int shift = 28;
    while (shift > 0 && !((v >> shift) & 0xFu))
        shift -= 4;
    for (; shift >= 0; shift -= 4)
        *p++ = "0123456789abcdef"[(v >> shift) & 0xFu];
    return p;
}

int board_init(int argc, char **argv)
{
    (void)argc;
    (void)argv;
    systick_clock_init();
    cmsdk_uart_init(&uarts[0], HIL_BAUD);
    cmsdk_uart_init(&uarts[1], GROUND_BAUD);
    cmsdk_uart_init(&uarts[2], CONSOLE_BAUD);
    __asm volatile("cpsie i" ::: "memory");
    char line[64] = "B mps2-an386 sysclk=", *p = line + 20;
    p = put_dec(p, MPS2_SYSCLK_HZ);
    *p++ = '\n';
    *p = '\0';
    console_text(line);
    return 0;
}

size_t board_read(board_link link, uint8_t *buf, size_t cap)
{
    return cmsdk_uart_read(&uarts[link == BOARD_LINK_GROUND], buf, cap);
}

/* Never waits: what does not fit in the TX ring is dropped and counted (S line). */
size_t board_write(board_link link, const uint8_t *buf, size_t len)
{
    int i = link == BOARD_LINK_GROUND;
    size_t n = cmsdk_uart_write(&uarts[i], buf, len);
    tx_dropped[i] += (uint32_t)(len - n);
    return len;
}

uint64_t board_micros(void)
{
    return systick_clock_cycles_fast() / (MPS2_SYSCLK_HZ / 1000000u);
}

static int rx_pending(void)
{
    return cmsdk_uart_rx_available(&uarts[0]) || cmsdk_uart_rx_available(&uarts[1]);
}

void board_idle(uint32_t max_us)
{
    if (rx_pending())
        return;
    uint64_t deadline = board_micros() + max_us;
    while (!rx_pending() && board_micros() < deadline) {
        /* Masked check-then-sleep: an interrupt arriving between the check and WFI still
         * wakes the core (WFI wakes on a pending interrupt even with PRIMASK set). Wakes: a
         * received byte, or the 1 kHz SysTick. */
        __asm volatile("cpsid i" ::: "memory");
        if (!rx_pending())
            __asm volatile("wfi" ::: "memory");
        __asm volatile("cpsie i" ::: "memory");
    }
}

void board_tick_begin(void)
{
    tick_start_cycles = systick_clock_cycles();
}

void board_tick_end(void)
{
    uint32_t cycles = (uint32_t)(systick_clock_cycles() - tick_start_cycles);
    ticks++;
    if (cycles > worst_tick_cycles)
        worst_tick_cycles = cycles;
    char line[96], *p = line;
    *p++ = 'T';
    *p++ = ' ';
    p = put_hex(p, cycles);
    *p++ = '\n';
    if (ticks % 1000u == 0u) {
        const uint32_t fields[] = {ticks, worst_tick_cycles, board_stack_used_bytes(),
                                   hil_rings.rx_dropped, tx_dropped[0], ground_rings.rx_dropped,
                                   tx_dropped[1]};
        *p++ = 'S';
        for (size_t i = 0; i < sizeof fields / sizeof fields[0]; ++i) {
            *p++ = ' ';
            p = put_dec(p, fields[i]);
        }
        *p++ = '\n';
    }
    (void)cmsdk_uart_write(CONSOLE, (const uint8_t *)line, (size_t)(p - line));
}
