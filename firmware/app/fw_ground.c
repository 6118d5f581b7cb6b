/* The ground link: what MAVSDK, QGroundControl and MAVProxy see (controller/vehicle/ground_link.py).
 *
 * Identity: system 1, component 1, MAV_TYPE_QUADROTOR, MAV_AUTOPILOT_PX4, flight modes in
 * PX4's custom-mode layout, parameters byte-wise (notes/mavsdk.md). Telemetry streams are
 * scheduled on the board clock (ground software lives on wall time) at the Python vehicle's
 * default rates, changeable by SET_MESSAGE_INTERVAL; the vehicle's state is sampled at 50 Hz
 * for arm/mode changes (an extra HEARTBEAT), MISSION_CURRENT and MISSION_ITEM_REACHED.
 */
#include <string.h>

#include "fw_internal.h"

#define STATE_PERIOD_US 20000u
#define STAGGER_US 1000u

typedef struct {
    uint32_t msgid;
    uint32_t default_us; /* 0: only on request */
    uint32_t interval_us;
    uint32_t parts;      /* messages per period (one per occurrence) */
    uint64_t due_us;     /* UINT64_MAX: off */
} stream;

static stream streams[] = {
    {MAVLINK_MSG_ID_HEARTBEAT, 500000u, 0, 1, 0},
    {MAVLINK_MSG_ID_SYS_STATUS, 500000u, 0, 1, 0},
    {MAVLINK_MSG_ID_EXTENDED_SYS_STATE, 1000000u, 0, 1, 0},
    {MAVLINK_MSG_ID_ATTITUDE, 20000u, 0, 1, 0},
    {MAVLINK_MSG_ID_ATTITUDE_QUATERNION, 20000u, 0, 1, 0},
    {MAVLINK_MSG_ID_ATTITUDE_TARGET, 20000u, 0, 1, 0},
    {MAVLINK_MSG_ID_HIGHRES_IMU, 20000u, 0, 1, 0},
    {MAVLINK_MSG_ID_NAMED_VALUE_FLOAT, 100000u, 0, FW_TEL_N_ESTIMATES, 0},
    {MAVLINK_MSG_ID_NAMED_VALUE_INT, 500000u, 0, FW_TEL_N_NAMED_INTS, 0},
    {MAVLINK_MSG_ID_MISSION_CURRENT, 1000000u, 0, 1, 0},
    {MAVLINK_MSG_ID_HOME_POSITION, 0, 0, 1, 0},
    {MAVLINK_MSG_ID_AUTOPILOT_VERSION, 0, 0, 1, 0},
};
#define N_STREAMS (sizeof streams / sizeof streams[0])

static uint32_t part_index[N_STREAMS];
static uint64_t state_due_us;
static int state_dirty, mission_dirty;
static int last_armed = -1;
static uint32_t last_custom;
static int32_t last_count = -1, last_current = -1;
static uint8_t statustext_id;

static uint64_t period_us(const stream *s) { return s->interval_us / s->parts; }

void fw_ground_init(void)
{
    uint64_t now = fw_now_us;
    for (size_t i = 0; i < N_STREAMS; i++) {
        stream *s = &streams[i];
        s->interval_us = s->default_us;
        s->due_us = s->interval_us ? now + i * STAGGER_US : UINT64_MAX;
        part_index[i] = 0;
    }
    state_due_us = now;
    state_dirty = mission_dirty = 0;
    last_armed = -1;
    last_count = last_current = -1;
}

void fw_ground_state_changed(void) { state_dirty = 1; }
void fw_ground_mission_changed(void) { mission_dirty = 1; }

static stream *find(uint32_t msgid)
{
    for (size_t i = 0; i < N_STREAMS; i++)
        if (streams[i].msgid == msgid)
            return &streams[i];
    return 0;
}

int fw_ground_set_interval(uint32_t msgid, int64_t interval_us)
{
    stream *s = find(msgid);
    if (!s)
        return 0;
    if (interval_us == -1)
        s->interval_us = 0;
    else if (interval_us == 0)
        s->interval_us = s->default_us;
    else
        s->interval_us = (uint32_t)interval_us;
    s->due_us = s->interval_us ? fw_now_us : UINT64_MAX;
    return 1;
}

int fw_ground_get_interval(uint32_t msgid, int32_t *interval_us)
{
    stream *s = find(msgid);
    if (!s)
        return 0;
    *interval_us = s->interval_us ? (int32_t)s->interval_us : -1;
    return 1;
}

static void statustext_chunk(uint8_t severity, const char *text, size_t n, uint16_t id,
                             uint8_t seq)
{
    char chunk[MAVLINK_MSG_STATUSTEXT_FIELD_TEXT_LEN];
    mavlink_message_t m;
    memset(chunk, 0, sizeof chunk);
    memcpy(chunk, text, n);
    mavlink_msg_statustext_pack_chan(FW_SYSID, FW_COMPID, (uint8_t)BOARD_LINK_GROUND, &m,
                                     severity, chunk, id, seq);
    fw_send(BOARD_LINK_GROUND, &m);
}

/* STATUSTEXT; a text longer than one frame goes out in 50-byte chunks under one id, the
 * last chunk shorter than 50 (an empty one if need be: it carries the terminating NUL). */
void fw_statustext(uint8_t severity, const char *text)
{
    const size_t cap = MAVLINK_MSG_STATUSTEXT_FIELD_TEXT_LEN;
    size_t len = strlen(text);
    fw_count.statustexts++;
    if (len <= cap) {
        statustext_chunk(severity, text, len, 0, 0);
        return;
    }
    statustext_id = (uint8_t)(statustext_id % 255u + 1u);
    uint8_t seq = 0;
    for (size_t off = 0;; seq++) {
        size_t n = len - off < cap ? len - off : cap;
        statustext_chunk(severity, text + off, n, statustext_id, seq);
        off += n;
        if (off >= len) {
            if (n == cap)
                statustext_chunk(severity, "", 0, statustext_id, (uint8_t)(seq + 1u));
            return;
        }
    }
}

void fw_warn3(const char *a, const char *b, const char *c, const char *d)
{
    char text[201];
    const char *parts[4] = {a, b, c, d};
    size_t n = 0;
    for (int i = 0; i < 4; i++)
        for (const char *s = parts[i]; s && *s && n < sizeof text - 1; s++)
            text[n++] = *s;
    text[n] = '\0';
    fw_statustext(MAV_SEVERITY_WARNING, text);
}

static void send_heartbeat(const fc_telemetry *t)
{
    mavlink_message_t m;
    last_armed = t->armed;
    last_custom = fc_mode_custom(t->mode);
    if (fw_tel_build(MAVLINK_MSG_ID_HEARTBEAT, 0, t, &m))
        fw_send(BOARD_LINK_GROUND, &m);
}

int fw_ground_send_stream(uint32_t msgid)
{
    stream *s = find(msgid);
    fc_telemetry t;
    mavlink_message_t m;
    if (!s)
        return 0;
    fc_get_telemetry(&fw_core, &t);
    for (uint32_t p = 0; p < s->parts; p++)
        if (fw_tel_build(s->msgid, p, &t, &m))
            fw_send(BOARD_LINK_GROUND, &m);
    return 1;
}

static void poll_state(const fc_telemetry *t)
{
    int32_t reached[16];
    int32_t n;
    while ((n = fc_mission_pop_reached(&fw_core, reached, 16)) > 0) {
        for (int32_t i = 0; i < n; i++) {
            mavlink_message_t m;
            mavlink_msg_mission_item_reached_pack_chan(FW_SYSID, FW_COMPID,
                                                       (uint8_t)BOARD_LINK_GROUND, &m,
                                                       (uint16_t)reached[i]);
            fw_send(BOARD_LINK_GROUND, &m);
        }
        mission_dirty = 1;
        if (n < 16)
            break;
    }
    (void)t;
}

void fw_ground_periodic(void)
{
    uint64_t now = fw_now_us;
    fc_telemetry t;
    int have = 0;
    if (state_dirty || mission_dirty || now >= state_due_us) {
        fc_get_telemetry(&fw_core, &t);
        have = 1;
        if (now >= state_due_us) {
            state_due_us = now + STATE_PERIOD_US;
            poll_state(&t);
        }
        if (state_dirty || t.armed != last_armed || fc_mode_custom(t.mode) != last_custom) {
            state_dirty = 0;
            send_heartbeat(&t);
        }
        if (mission_dirty || t.mission_count != last_count || t.mission_current != last_current) {
            mavlink_message_t m;
            mission_dirty = 0;
            last_count = t.mission_count;
            last_current = t.mission_current;
            if (fw_tel_build(MAVLINK_MSG_ID_MISSION_CURRENT, 0, &t, &m))
                fw_send(BOARD_LINK_GROUND, &m);
        }
    }
    for (size_t i = 0; i < N_STREAMS; i++) {
        stream *s = &streams[i];
        if (now < s->due_us)
            continue;
        uint64_t period = period_us(s);
        uint64_t next = s->due_us + period;
        if (next <= now) { /* a stall: no burst, keep the stream's phase */
            s->due_us += period * ((now - s->due_us) / period + 1u);
            continue;
        }
        s->due_us = next;
        if (!have) {
            fc_get_telemetry(&fw_core, &t);
            have = 1;
        }
        mavlink_message_t m;
        uint32_t part = part_index[i];
        part_index[i] = (part + 1u) % s->parts;
        if (s->msgid == MAVLINK_MSG_ID_HEARTBEAT) {
            send_heartbeat(&t);
        } else if (fw_tel_build(s->msgid, part, &t, &m)) {
            fw_send(BOARD_LINK_GROUND, &m);
        }
    }
    fw_mission_timer();
    if (fw_params_pending())
        fw_params_pump();
}

uint64_t fw_ground_next_due(void)
{
    if (fw_params_pending() || state_dirty || mission_dirty)
        return 0;
    uint64_t due = state_due_us;
    for (size_t i = 0; i < N_STREAMS; i++)
        if (streams[i].due_us < due)
            due = streams[i].due_us;
    uint64_t md = fw_mission_deadline();
    return md < due ? md : due;
}

/* A message with a target: ours (system 1 or broadcast, component 1 or broadcast)? */
static int for_us(uint8_t sys, uint8_t comp)
{
    if ((sys == 0 || sys == FW_SYSID) && (comp == 0 || comp == FW_COMPID))
        return 1;
    fw_count.link[BOARD_LINK_GROUND].not_for_us++;
    return 0;
}

static void on_ping(const mavlink_message_t *msg)
{
    mavlink_ping_t p;
    mavlink_msg_ping_decode(msg, &p);
    if (p.target_system != 0)
        return; /* an answer to someone's request, not a request */
    mavlink_message_t m;
    mavlink_msg_ping_pack_chan(FW_SYSID, FW_COMPID, (uint8_t)BOARD_LINK_GROUND, &m, p.time_usec,
                               p.seq, msg->sysid, msg->compid);
    fw_send(BOARD_LINK_GROUND, &m);
}

static void on_timesync(const mavlink_message_t *msg)
{
    mavlink_timesync_t ts;
    mavlink_msg_timesync_decode(msg, &ts);
    if (ts.tc1 != 0)
        return;
    mavlink_message_t m;
    mavlink_msg_timesync_pack_chan(FW_SYSID, FW_COMPID, (uint8_t)BOARD_LINK_GROUND, &m,
                                   (int64_t)(fw_now_us * 1000u), ts.ts1);
    fw_send(BOARD_LINK_GROUND, &m);
}

void fw_ground_handle(const mavlink_message_t *msg)
{
    switch (msg->msgid) {
    case MAVLINK_MSG_ID_COMMAND_LONG:
        if (for_us(mavlink_msg_command_long_get_target_system(msg),
                   mavlink_msg_command_long_get_target_component(msg)))
            fw_commands_handle(msg);
        break;
    case MAVLINK_MSG_ID_COMMAND_INT:
        if (for_us(mavlink_msg_command_int_get_target_system(msg),
                   mavlink_msg_command_int_get_target_component(msg)))
            fw_commands_handle(msg);
        break;
    case MAVLINK_MSG_ID_PARAM_REQUEST_LIST:
        if (for_us(mavlink_msg_param_request_list_get_target_system(msg),
                   mavlink_msg_param_request_list_get_target_component(msg)))
            fw_params_handle(msg);
        break;
    case MAVLINK_MSG_ID_PARAM_REQUEST_READ:
        if (for_us(mavlink_msg_param_request_read_get_target_system(msg),
                   mavlink_msg_param_request_read_get_target_component(msg)))
            fw_params_handle(msg);
        break;
    case MAVLINK_MSG_ID_PARAM_SET:
        if (for_us(mavlink_msg_param_set_get_target_system(msg),
                   mavlink_msg_param_set_get_target_component(msg)))
            fw_params_handle(msg);
        break;
    case MAVLINK_MSG_ID_MISSION_COUNT:
    case MAVLINK_MSG_ID_MISSION_ITEM_INT:
    case MAVLINK_MSG_ID_MISSION_ITEM:
    case MAVLINK_MSG_ID_MISSION_REQUEST_LIST:
    case MAVLINK_MSG_ID_MISSION_REQUEST_INT:
    case MAVLINK_MSG_ID_MISSION_REQUEST:
    case MAVLINK_MSG_ID_MISSION_CLEAR_ALL:
    case MAVLINK_MSG_ID_MISSION_SET_CURRENT:
    case MAVLINK_MSG_ID_MISSION_ACK:
        fw_mission_handle(msg);
        break;
    case MAVLINK_MSG_ID_PING:
        on_ping(msg);
        break;
    case MAVLINK_MSG_ID_TIMESYNC:
        on_timesync(msg);
        break;
    case MAVLINK_MSG_ID_HEARTBEAT:
    case MAVLINK_MSG_ID_SYSTEM_TIME:
    case MAVLINK_MSG_ID_STATUSTEXT:
    case MAVLINK_MSG_ID_COMMAND_ACK:
    case MAVLINK_MSG_ID_RADIO_STATUS:
        break; /* known, harmless, nothing to do */
    default:
        fw_count.link[BOARD_LINK_GROUND].unknown++;
        break;
    }
}
