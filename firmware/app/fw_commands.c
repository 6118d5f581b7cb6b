/* COMMAND_LONG / COMMAND_INT (controller/vehicle/ground_link_commands.py): every command gets a
 * COMMAND_ACK addressed to its sender.
 *
 * Handled: ARM_DISARM (400), DO_SET_MODE (176, from param2 = PX4 main mode and param3 = sub
 * mode only), MISSION_START (300), DO_SET_MISSION_CURRENT (224), MAV_CMD_USER_3 (31012,
 * adaptation on/off with param1 = 1/0, as the mission event), SET_MESSAGE_INTERVAL (511),
 * GET_MESSAGE_INTERVAL (510), REQUEST_MESSAGE (512), REQUEST_AUTOPILOT_CAPABILITIES (520).
 * Anything else: UNSUPPORTED. A used parameter that is NaN or out of range: DENIED and a
 * STATUSTEXT naming it.
 *
 * Retransmissions: MAVSDK re-sends an unanswered command up to 3 more times, identical. The
 * same command from the same sender with the same parameters (bit for bit) within 2 s of the
 * first copy is re-ACKed with the first result and not executed again; queries are always
 * answered again.
 */
#include <math.h>
#include <string.h>

#include "fw_internal.h"

#define DEDUPE_US 2000000u
#define N_SEEN 8
#define MIN_INTERVAL_US 1000

typedef struct {
    int used;
    uint8_t sysid, compid;
    uint16_t command;
    uint8_t key[28 + 9];
    uint8_t result;
    uint64_t t_us;
} seen_cmd;

typedef struct {
    uint8_t sysid, compid;
    uint16_t command;
    float p[7];
    uint8_t key[28 + 9];
} command;

static seen_cmd seen[N_SEEN];
static char why[96];

/* value as a whole number in [lo, hi], or -1 (NaN included). */
static int64_t whole(float v, int64_t lo, int64_t hi)
{
    if (!isfinite(v) || v < (float)lo || v > (float)hi)
        return -1;
    int64_t i = (int64_t)v;
    return (float)i == v ? i : -1;
}

static void ack(const command *c, uint8_t result)
{
    mavlink_message_t m;
    mavlink_msg_command_ack_pack_chan(FW_SYSID, FW_COMPID, (uint8_t)BOARD_LINK_GROUND, &m,
                                      c->command, result, 0, 0, c->sysid, c->compid);
    fw_send(BOARD_LINK_GROUND, &m);
}

static uint8_t refuse(const char *text)
{
    strncpy(why, text, sizeof why - 1);
    why[sizeof why - 1] = '\0';
    return MAV_RESULT_DENIED;
}

static uint8_t from_core(int rc)
{
    if (rc == FC_OK) {
        fw_ground_state_changed();
        return MAV_RESULT_ACCEPTED;
    }
    return refuse(fc_error_text(&fw_core));
}

static int is_query(uint16_t cmd)
{
    return cmd == MAV_CMD_GET_MESSAGE_INTERVAL || cmd == MAV_CMD_REQUEST_MESSAGE ||
           cmd == MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES;
}

/* Execute; *after (a message id to send after the ACK, or 0) for the queries. */
static uint8_t execute(const command *c, uint32_t *after, int *after_interval)
{
    const float *p = c->p;
    *after = 0;
    *after_interval = 0;
    switch (c->command) {
    case MAV_CMD_COMPONENT_ARM_DISARM:
        if (p[0] == 1.0f)
            return from_core(fc_arm(&fw_core));
        if (p[0] == 0.0f)
            return from_core(fc_disarm(&fw_core));
        return refuse("ARM_DISARM param1 must be 1 (arm) or 0 (disarm)");
    case 31012: /* MAV_CMD_USER_3: adaptation switch */
        if (p[0] != 0.0f && p[0] != 1.0f)
            return refuse("adaptation param1 must be 1 (on) or 0 (off)");
        return from_core(fc_set_adaptation(&fw_core, p[0] == 1.0f));
    case MAV_CMD_DO_SET_MODE: {
        int64_t main = whole(p[1], 1, 8);
        int64_t sub = isnan(p[2]) ? 0 : whole(p[2], 0, 255);
        if (main < 0)
            return refuse("DO_SET_MODE param2 (PX4 main mode) is not 1..8");
        if (sub < 0)
            return refuse("DO_SET_MODE param3 (PX4 sub mode) is not 0..255");
        fc_mode mode = {(uint8_t)main, (uint8_t)sub};
        return from_core(fc_set_mode(&fw_core, mode));
    }
    case MAV_CMD_MISSION_START: {
        int32_t count = fc_mission_count(&fw_core);
        if (count == 0)
            return refuse("MISSION_START: no mission loaded");
        if (!isnan(p[0])) {
            int64_t first = whole(p[0], 0, count - 1);
            if (first < 0)
                return refuse("MISSION_START: first item is not an item of the mission");
            const char *err = fw_mission_set_current((int32_t)first);
            if (err)
                return refuse(err);
        }
        return from_core(fc_set_mode(&fw_core, FC_MODE_MISSION));
    }
    case MAV_CMD_DO_SET_MISSION_CURRENT: {
        if (p[0] == -1.0f)
            return MAV_RESULT_ACCEPTED;
        int64_t seq = whole(p[0], 0, 65535);
        if (seq < 0)
            return refuse("DO_SET_MISSION_CURRENT param1 is not an item number");
        const char *err = fw_mission_set_current((int32_t)seq);
        return err ? refuse(err) : MAV_RESULT_ACCEPTED;
    }
    case MAV_CMD_SET_MESSAGE_INTERVAL: {
        int64_t id = whole(p[0], 0, 0xFFFFFF);
        int64_t iv = whole(p[1], -1, 2147483647);
        if (id < 0 || iv < -1 || (iv > 0 && iv < MIN_INTERVAL_US))
            return refuse("SET_MESSAGE_INTERVAL: not a stream, or interval not -1, 0, >= 1000 us");
        if (!fw_ground_set_interval((uint32_t)id, iv))
            return refuse("SET_MESSAGE_INTERVAL: message is not a stream of this vehicle");
        return MAV_RESULT_ACCEPTED;
    }
    case MAV_CMD_GET_MESSAGE_INTERVAL: {
        int64_t id = whole(p[0], 0, 0xFFFFFF);
        if (id < 0)
            return refuse("GET_MESSAGE_INTERVAL: param1 is not a message id");
        *after = (uint32_t)id;
        *after_interval = 1;
        return MAV_RESULT_ACCEPTED;
    }
    case MAV_CMD_REQUEST_MESSAGE: {
        int64_t id = whole(p[0], 0, 0xFFFFFF);
        int32_t iv;
        if (id < 0 || !fw_ground_get_interval((uint32_t)id, &iv))
            return refuse("REQUEST_MESSAGE: message not available");
        *after = (uint32_t)id;
        return MAV_RESULT_ACCEPTED;
    }
    case MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES:
        *after = MAVLINK_MSG_ID_AUTOPILOT_VERSION;
        return MAV_RESULT_ACCEPTED;
    default:
        return MAV_RESULT_UNSUPPORTED;
    }
}

static seen_cmd *remembered(const command *c)
{
    for (int i = 0; i < N_SEEN; i++) {
        seen_cmd *s = &seen[i];
        if (s->used && s->sysid == c->sysid && s->compid == c->compid && s->command == c->command)
            return s;
    }
    return 0;
}

static void remember(const command *c, uint8_t result)
{
    seen_cmd *s = remembered(c);
    if (!s) { /* a free slot, else the oldest */
        s = &seen[0];
        for (int i = 0; i < N_SEEN; i++) {
            if (!seen[i].used) {
                s = &seen[i];
                break;
            }
            if (seen[i].t_us < s->t_us)
                s = &seen[i];
        }
    }
    s->used = 1;
    s->sysid = c->sysid;
    s->compid = c->compid;
    s->command = c->command;
    memcpy(s->key, c->key, sizeof s->key);
    s->result = result;
    s->t_us = fw_now_us;
}

static void handle(const command *c)
{
    fw_count.commands++;
    if (!is_query(c->command)) {
        seen_cmd *s = remembered(c);
        if (s && memcmp(s->key, c->key, sizeof s->key) == 0 && fw_now_us - s->t_us <= DEDUPE_US) {
            fw_count.commands_duplicate++;
            ack(c, s->result);
            return;
        }
    }
    uint32_t after;
    int after_interval;
    why[0] = '\0';
    uint8_t result = execute(c, &after, &after_interval);
    if (!is_query(c->command))
        remember(c, result);
    if (result == MAV_RESULT_UNSUPPORTED) {
        fw_count.commands_unsupported++;
    } else if (result != MAV_RESULT_ACCEPTED) {
        fw_count.commands_refused++;
        fw_warn3("command refused: ", why[0] ? why : "refused by the vehicle", "", "");
    }
    ack(c, result);
    if (result != MAV_RESULT_ACCEPTED)
        return;
    if (after_interval) {
        int32_t iv = 0;
        mavlink_message_t m;
        if (!fw_ground_get_interval(after, &iv))
            iv = 0; /* not available */
        mavlink_msg_message_interval_pack_chan(FW_SYSID, FW_COMPID, (uint8_t)BOARD_LINK_GROUND,
                                               &m, (uint16_t)after, iv);
        fw_send(BOARD_LINK_GROUND, &m);
    } else if (after) {
        fw_ground_send_stream(after);
    }
}

void fw_commands_handle(const mavlink_message_t *msg)
{
    command c;
    memset(&c, 0, sizeof c);
    c.sysid = msg->sysid;
    c.compid = msg->compid;
    if (msg->msgid == MAVLINK_MSG_ID_COMMAND_LONG) {
        mavlink_command_long_t l;
        mavlink_msg_command_long_decode(msg, &l);
        c.command = l.command;
        float p[7] = {l.param1, l.param2, l.param3, l.param4, l.param5, l.param6, l.param7};
        memcpy(c.p, p, sizeof p);
        memcpy(c.key, p, sizeof p);
    } else {
        mavlink_command_int_t i;
        mavlink_msg_command_int_decode(msg, &i);
        c.command = i.command;
        float p[7] = {i.param1, i.param2, i.param3, i.param4, (float)i.x, (float)i.y, i.z};
        memcpy(c.p, p, sizeof p);
        memcpy(c.key, p, 4 * sizeof(float));
        memcpy(c.key + 16, &i.z, sizeof i.z);
        memcpy(c.key + 20, &i.x, sizeof i.x);
        memcpy(c.key + 24, &i.y, sizeof i.y);
        c.key[28] = i.frame;
    }
    handle(&c);
}
