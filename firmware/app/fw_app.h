/* The portable firmware: the flight core (firmware/law) on the HIL link, the ground link for
 * MAVSDK / QGroundControl, over the board interface (firmware/board/board.h).
 *
 * Each board's main():
 *     if (board_init(argc, argv) != 0) return 1;
 *     [edit *fw_app_config() (design model, geometry, estimator, rate); fw_app_set_tick_hook]
 *     fw_app_init();            (fw_app_error() != 0: the core refused the configuration)
 *     for (;;) { board_idle(fw_app_idle_us()); fw_app_poll(); }
 */
#ifndef QUADHIL_FW_APP_H
#define QUADHIL_FW_APP_H

#include <stdint.h>

#include "flight_core.h"
#include "fw_counters.h"

/* The configuration fw_app_init builds the core from (defaults: the reference vehicle,
 * paper geometry, complementary filter, 1 kHz); a board may edit it before fw_app_init. */
fc_config *fw_app_config(void);
void fw_app_init(void);
/* Read and handle everything pending on both links, send what is due. Never blocks. */
void fw_app_poll(void);
/* How long the board may idle before the next fw_app_poll has something due [us]. */
uint32_t fw_app_idle_us(void);
/* 0, or why fw_app_init could not build the flight core (it then stays disarmed). */
const char *fw_app_error(void);

/* Wall time without HIL_SENSOR, once it flowed, after which the HIL link counts as lost
 * and the vehicle disarms [us] (default 1 s, as quadhil vehicle's --link-timeout-s). */
void fw_app_set_link_timeout_us(uint32_t us);

/* Called after every tick with the core that flew it (the host board's tick log). */
typedef void (*fw_tick_hook)(const fc_core *core);
void fw_app_set_tick_hook(fw_tick_hook hook);

const fw_counters *fw_app_counters(void);
const fc_core *fw_app_core(void);

#endif
