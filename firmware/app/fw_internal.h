/* What the application's modules share (not for boards: they use fw_app.h). */
#ifndef QUADHIL_FW_INTERNAL_H
#define QUADHIL_FW_INTERNAL_H

#include <stdint.h>

#include "flight_core.h"
#include "fw_counters.h"
#include "fw_mav.h"

extern fc_core fw_core;
extern fw_counters fw_count;
extern uint64_t fw_now_us; /* board_micros() at the start of this fw_app_poll */

/* A NUL-padded fixed-size MAVLink name field (not NUL-terminated when src fills it). */
void fw_copy_name(char *dst, size_t cap, const char *src);

/* fw_hil.c: the HIL link. */
void fw_hil_init(void);
void fw_hil_handle(const mavlink_message_t *msg);
void fw_hil_periodic(void);
uint64_t fw_hil_next_due(void);
void fw_hil_tick_hook(void (*hook)(const fc_core *core));
void fw_hil_set_link_timeout(uint32_t us);

/* fw_ground.c: the ground link. */
void fw_ground_init(void);
void fw_ground_handle(const mavlink_message_t *msg);
void fw_ground_periodic(void);
uint64_t fw_ground_next_due(void);
void fw_ground_state_changed(void);   /* arm state or mode changed: HEARTBEAT now */
void fw_ground_mission_changed(void); /* mission or current item changed: MISSION_CURRENT */
void fw_statustext(uint8_t severity, const char *text); /* to the ground link */
/* A WARNING STATUSTEXT of the four pieces joined (cut at 200 bytes). */
void fw_warn3(const char *a, const char *b, const char *c, const char *d);
/* Send stream (message id) msgid once now; 0 if it is not a stream. */
int fw_ground_send_stream(uint32_t msgid);
/* The stream table: SET/GET_MESSAGE_INTERVAL. interval_us -1 off, 0 default. */
int fw_ground_set_interval(uint32_t msgid, int64_t interval_us);
int fw_ground_get_interval(uint32_t msgid, int32_t *interval_us);

/* fw_commands.c: COMMAND_LONG / COMMAND_INT. */
void fw_commands_handle(const mavlink_message_t *msg);

/* fw_params.c: the parameter protocol. */
void fw_params_handle(const mavlink_message_t *msg);
void fw_params_pump(void);
int fw_params_pending(void);

/* fw_mission.c: the mission protocol. */
void fw_mission_init(void);
void fw_mission_handle(const mavlink_message_t *msg);
void fw_mission_timer(void);
uint64_t fw_mission_deadline(void);
/* Skip to item seq: 0 when done, else a static text saying why not. */
const char *fw_mission_set_current(int32_t seq);

/* fw_telemetry.c: stream messages from the core's telemetry snapshot; 0 if nothing to
 * send yet (no estimate, no command: nothing is sent rather than zeros). */
#define FW_TEL_N_ESTIMATES 9  /* theta1..3, lambda1..3, taud1..3 */
#define FW_TEL_N_NAMED_INTS 5 /* adaptive and the bad-input counters */
/* part: which one of a stream of several messages (NAMED_VALUE_FLOAT: one per estimate). */
int fw_tel_build(uint32_t msgid, uint32_t part, const fc_telemetry *t, mavlink_message_t *msg);
uint32_t fw_tel_bad_input(void); /* every bad-input counter of both links, summed */

#endif
