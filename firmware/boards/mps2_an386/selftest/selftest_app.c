/* Board self-test application for the mps2-an386 board, used through the board interface only
 * (tests/firmware_qemu/test_mps2_board.py drives it under QEMU):
 *
 *   HIL link     every byte read is written back (echo).
 *   ground link  one-byte commands, each answered with one text line:
 *     'f'  "F <hex>"        float32 bits of fpu_probe() (hardware single-precision FPU)
 *     'b' / 'B'             a busy loop of 50000 / 100000 iterations of two instructions,
 *                           inside board_tick_begin/_end (its cycles appear on the console)
 *     'c'  "C <hil> <gnd> <other>"  bytes read so far on each link; other: non-command bytes
 *     'm'  "M <us>"         board_micros()
 *   any other byte is counted (other) and ignored, so a flood of junk exercises the RX path. */
#include <math.h>
#include <stdint.h>
#include <string.h>

#include "board.h"
#include "fw_app.h"

static uint32_t hil_bytes, ground_bytes, other_bytes;

/* A fixed float32 recurrence of multiply, add, sqrt and divide (ISO C: no contraction into
 * fused multiply-adds), so numpy float32 recomputes it bit for bit. */
static float fpu_probe(void)
{
    volatile float seed = 1.25f;
    float x = seed;
    for (int i = 0; i < 16; ++i)
        x = sqrtf(x * 3.0f + 0.5f) / (1.0f + x * 0.125f);
    return x;
}

static void busy_loop(uint32_t iterations)
{
    board_tick_begin();
    __asm volatile("1: subs %0, %0, #1\n\tbne 1b" : "+r"(iterations)::"cc");
    board_tick_end();
}

static void reply(const char *tag, const uint32_t *values, int n, int hex)
{
    char line[80];
    size_t p = strlen(tag);
    memcpy(line, tag, p);
    for (int k = 0; k < n; ++k) {
        char digits[12];
        int d = 0;
        uint32_t v = values[k];
        do {
            digits[d++] = hex ? "0123456789abcdef"[v & 0xFu] : (char)('0' + v % 10u);
            v = hex ? v >> 4 : v / 10u;
        } while (v);
        line[p++] = ' ';
        while (d)
            line[p++] = digits[--d];
    }
    line[p++] = '\n';
    (void)board_write(BOARD_LINK_GROUND, (const uint8_t *)line, p);
}

uint32_t fw_app_idle_us(void)
{
    return 1000u;
}

const char *fw_app_error(void)
{
    return 0;
}

void fw_app_init(void)
{
    static const char hello[] = "READY\n";
    (void)board_write(BOARD_LINK_GROUND, (const uint8_t *)hello, sizeof hello - 1u);
}

void fw_app_poll(void)
{
    uint8_t buf[128];
    size_t n;
    while ((n = board_read(BOARD_LINK_HIL, buf, sizeof buf)) > 0) {
        hil_bytes += (uint32_t)n;
        (void)board_write(BOARD_LINK_HIL, buf, n);
    }
    while ((n = board_read(BOARD_LINK_GROUND, buf, sizeof buf)) > 0) {
        ground_bytes += (uint32_t)n;
        for (size_t i = 0; i < n; ++i) {
            uint32_t v[3];
            switch (buf[i]) {
            case 'f': {
                float x = fpu_probe();
                memcpy(&v[0], &x, sizeof x);
                reply("F", v, 1, 1);
                break;
            }
            case 'b': busy_loop(50000u); reply("K", v, 0, 0); break;
            case 'B': busy_loop(100000u); reply("K", v, 0, 0); break;
            case 'c':
                v[0] = hil_bytes;
                v[1] = ground_bytes;
                v[2] = other_bytes;
                reply("C", v, 3, 0);
                break;
            case 'm': {
                uint64_t us = board_micros();
                v[0] = (uint32_t)(us >> 32);
                v[1] = (uint32_t)us;
                reply("M", v, 2, 0);
                break;
            }
            default: other_bytes++; break;
            }
        }
    }
}
