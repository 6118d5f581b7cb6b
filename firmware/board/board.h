/* The board interface: everything the portable firmware (firmware/app/) needs of a board.
 *
 * A board is a few functions: bytes in and out of two links, a microsecond clock, a wait
 * for input, and the two budget hooks around a control tick. Each board's main() calls
 * board_init, fw_app_init, then loops board_idle + fw_app_poll (firmware/app/fw_app.h).
 *
 *   BOARD_LINK_HIL     the simulator (plant) link: HIL_SENSOR / HIL_GPS in,
 *                      HIL_ACTUATOR_CONTROLS out, one per sensor frame (lockstep);
 *   BOARD_LINK_GROUND  the ground link: MAVSDK, QGroundControl, MAVProxy.
 *
 * Boards: firmware/boards/host (POSIX, links on serial devices or UDP), firmware/boards/
 * mps2_an386 (the emulated Cortex-M4F, links on UARTs). All calls are made from the one
 * loop; none may block except board_idle.
 */
#ifndef QUADHIL_BOARD_H
#define QUADHIL_BOARD_H

#include <stddef.h>
#include <stdint.h>

typedef enum { BOARD_LINK_HIL = 0, BOARD_LINK_GROUND = 1 } board_link;

/* 0 on success; host: parses the two link URLs from argv. */
int board_init(int argc, char **argv);
/* Non-blocking; the number of bytes read into buf (at most cap), 0 when none are pending. */
size_t board_read(board_link link, uint8_t *buf, size_t cap);
/* The number of bytes written: all of them, or counted by the board as dropped. */
size_t board_write(board_link link, const uint8_t *buf, size_t len);
/* Monotonic microseconds since an arbitrary start. */
uint64_t board_micros(void);
/* Wait until input is pending on any link, at most max_us microseconds. */
void board_idle(uint32_t max_us);
/* Around one whole control tick (decode .. encode): the budget hooks a board may use to
 * count cycles or instructions; empty where nothing is counted. */
void board_tick_begin(void);
void board_tick_end(void);

#endif
