/* The board interface on a POSIX host: two host links (serial device or UDP), the monotonic
 * clock, ppoll for the idle wait. board_init takes the links from argv:
 *   --hil URL      the simulator link (required)
 *   --ground URL   the ground link (optional: without it ground traffic is dropped)
 */
#include <errno.h>
#include <poll.h>
#include <signal.h>
#include <stdio.h>
#include <string.h>
#include <time.h>

#include "board.h"
#include "host_board.h"

static host_link links[2];

host_link *host_board_link(board_link link) { return &links[link]; }

int board_init(int argc, char **argv)
{
    const char *urls[2] = {0, 0};
    for (int i = 1; i + 1 < argc; i++) {
        if (strcmp(argv[i], "--hil") == 0)
            urls[BOARD_LINK_HIL] = argv[++i];
        else if (strcmp(argv[i], "--ground") == 0)
            urls[BOARD_LINK_GROUND] = argv[++i];
    }
    if (!urls[BOARD_LINK_HIL]) {
        fprintf(stderr, "quadhil-fw: --hil URL is required (a serial DEVICE,BAUD or udpin:/udpout:)\n");
        return 1;
    }
    for (int k = 0; k < 2; k++) {
        const char *error = "";
        links[k].fd = -1;
        if (!urls[k])
            continue;
        if (host_link_open(&links[k], urls[k], &error) != 0) {
            fprintf(stderr, "quadhil-fw: %s link %s: %s\n", k == 0 ? "HIL" : "ground", urls[k],
                    error);
            return 1;
        }
    }
    return 0;
}

size_t board_read(board_link link, uint8_t *buf, size_t cap)
{
    return host_link_read(&links[link], buf, cap);
}

size_t board_write(board_link link, const uint8_t *buf, size_t len)
{
    return host_link_write(&links[link], buf, len);
}

uint64_t board_micros(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (uint64_t)ts.tv_sec * 1000000u + (uint64_t)ts.tv_nsec / 1000u;
}

void board_idle(uint32_t max_us)
{
    struct pollfd p[2];
    nfds_t n = 0;
    for (int k = 0; k < 2; k++) {
        if (links[k].fd < 0)
            continue;
        if (host_link_buffered(&links[k]))
            return;
        p[n].fd = links[k].fd;
        p[n].events = POLLIN;
        p[n].revents = 0;
        n++;
    }
    struct timespec ts = {(time_t)(max_us / 1000000u), (long)(max_us % 1000000u) * 1000L};
    if (ppoll(p, n, &ts, 0) < 0 && errno != EINTR)
        return;
    for (nfds_t i = 0; i < n; i++) {
        /* a serial device nobody holds open reports POLLHUP at once: do not spin on it */
        if ((p[i].revents & POLLHUP) && !(p[i].revents & POLLIN)) {
            struct timespec nap = {0, 1000000L};
            nanosleep(&nap, 0);
        }
    }
}

void board_tick_begin(void) {}
void board_tick_end(void) {}

void host_board_close(void)
{
    for (int k = 0; k < 2; k++)
        host_link_close(&links[k]);
}
