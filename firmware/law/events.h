/* Controller events of a mission and their MAVLink mission-item encoding
 * (mirrors controller/law/events.py).
 *
 * Events run on the vehicle's own sequencer at an exact tick of mission time (microseconds
 * since the flight start, the first tick flown armed). On the wire each event is one
 * MISSION_ITEM_INT with a MAV_CMD_USER_* command (frame MAV_FRAME_MISSION); x carries t_us,
 * the params carry the event's values:
 *
 *   AttitudeStep     USER_1 (31010)  roll, pitch, yaw [deg]
 *   RollPulses       USER_2 (31011)  amplitude [deg], width [s], count, gap [s]; z: alternate
 *   AdaptationSwitch USER_3 (31012)  enabled 0/1
 *   HeightStep       USER_4 (31013)  height [m]
 *
 * Angles travel in degrees and are held in radians; durations travel in seconds (float32)
 * and are rounded to whole microseconds on decoding.
 */
#ifndef QUADHIL_EVENTS_H
#define QUADHIL_EVENTS_H

#include <stdint.h>

#define EV_MAV_CMD_USER_1 31010
#define EV_MAV_CMD_USER_2 31011
#define EV_MAV_CMD_USER_3 31012
#define EV_MAV_CMD_USER_4 31013
#define EV_MAV_FRAME_MISSION 2
#define EV_INT32_MAX 2147483647LL

typedef enum {
    EV_ATTITUDE_STEP = 1,
    EV_ROLL_PULSES = 2,
    EV_ADAPTATION = 3,
    EV_HEIGHT_STEP = 4
} ev_kind;

/* One controller event; only the fields of its kind are meaningful. */
typedef struct {
    int32_t kind;          /* ev_kind */
    int64_t t_us;          /* mission time [us] */
    float roll_rad;        /* AttitudeStep */
    float pitch_rad;
    float yaw_rad;
    float amplitude_rad;   /* RollPulses */
    int64_t width_us;
    int32_t count;
    int64_t gap_us;
    int32_t alternate;     /* 0/1 */
    int32_t enabled;       /* AdaptationSwitch 0/1 */
    float height_m;        /* HeightStep, positive up */
} fc_event;

/* The fields of a MISSION_ITEM_INT that carry a controller event. */
typedef struct {
    uint16_t command;
    float param1, param2, param3, param4;
    int32_t x, y;
    float z;
} ev_item;

/* Return codes of ev_decode / ev_encode. */
#define EV_OK 0
#define EV_ERR_NOT_FINITE 1   /* a non-finite parameter */
#define EV_ERR_NEG_TIME 2     /* x < 0 */
#define EV_ERR_PULSES 3       /* count < 1, width <= 0 or gap < 0 */
#define EV_ERR_COMMAND 4      /* not a MAV_CMD_USER_1..4 */
#define EV_ERR_TIME_RANGE 5   /* encode: t_us outside 0..INT32_MAX */
#define EV_ERR_KIND 6         /* encode: not a controller event kind */

/* Mission item -> event (events.decode_event); EV_OK or an EV_ERR_* code. */
int ev_decode(const ev_item *item, fc_event *out);
/* Event -> mission item (events.encode_event); EV_OK or an EV_ERR_* code. */
int ev_encode(const fc_event *ev, ev_item *out);
/* A short text for an EV_* code (for STATUSTEXT / logs). */
const char *ev_error_text(int code);

#endif
