/* The MAVLink mission protocol carrying the controller events (controller/vehicle/ground_link_mission.py).
 *
 * Upload: MISSION_COUNT, then the vehicle asks for each item with MISSION_REQUEST_INT
 * (again after 0.25 s, up to 5 times, then MISSION_ACK OPERATION_CANCELLED), the ground
 * answers MISSION_ITEM_INT (or the float MISSION_ITEM), the vehicle closes with MISSION_ACK.
 * Each item is checked as it arrives; the first bad one ends the upload with the MISSION_ACK
 * error that names it and a STATUSTEXT, and the loaded mission stays as it was.
 * Download, MISSION_CLEAR_ALL and MISSION_SET_CURRENT are answered at once. Only the MISSION
 * type is held (fence and rally: empty; their uploads UNSUPPORTED).
 */
#include <math.h>
#include <string.h>

#include "fw_internal.h"

#define ITEM_TIMEOUT_US 250000u
#define RETRIES 5

typedef struct {
    int active;
    uint8_t sysid, compid;
    int32_t count, received;
    int requests;
    uint64_t deadline_us;
    int32_t current_flag; /* seq uploaded with current = 1, or -1 */
} upload;

static upload up;
static fc_event events[SEQ_MAX_ITEMS];

void fw_mission_init(void) { up.active = 0; }

uint64_t fw_mission_deadline(void) { return up.active ? up.deadline_us : UINT64_MAX; }

static void ack(uint8_t sys, uint8_t comp, uint8_t code, uint8_t type)
{
    mavlink_message_t m;
    mavlink_msg_mission_ack_pack_chan(FW_SYSID, FW_COMPID, (uint8_t)BOARD_LINK_GROUND, &m, sys,
                                      comp, code, type);
    fw_send(BOARD_LINK_GROUND, &m);
}

static void request(int32_t seq)
{
    mavlink_message_t m;
    mavlink_msg_mission_request_int_pack_chan(FW_SYSID, FW_COMPID, (uint8_t)BOARD_LINK_GROUND,
                                              &m, up.sysid, up.compid, (uint16_t)seq,
                                              MAV_MISSION_TYPE_MISSION);
    fw_send(BOARD_LINK_GROUND, &m);
}

static void refuse(uint8_t code, const char *text)
{
    up.active = 0;
    fw_count.mission_rejected++;
    ack(up.sysid, up.compid, code, MAV_MISSION_TYPE_MISSION);
    fw_warn3("mission upload refused: ", text, "", "");
}

void fw_mission_timer(void)
{
    if (!up.active || fw_now_us < up.deadline_us)
        return;
    if (up.requests > RETRIES) {
        up.active = 0;
        fw_count.mission_rejected++;
        ack(up.sysid, up.compid, MAV_MISSION_OPERATION_CANCELLED, MAV_MISSION_TYPE_MISSION);
        fw_warn3("mission upload abandoned: an item never came; mission unchanged", "", "", "");
        return;
    }
    up.requests++;
    up.deadline_us = fw_now_us + ITEM_TIMEOUT_US;
    request(up.received);
}

static void finish(uint8_t sys, uint8_t comp, int rc)
{
    if (rc == FC_OK) {
        ack(sys, comp, MAV_MISSION_ACCEPTED, MAV_MISSION_TYPE_MISSION);
        fw_ground_mission_changed();
    } else {
        fw_count.mission_rejected++;
        ack(sys, comp, MAV_MISSION_DENIED, MAV_MISSION_TYPE_MISSION);
        fw_warn3("mission refused by the vehicle: ", fc_error_text(&fw_core), "", "");
    }
}

static void on_count(const mavlink_message_t *msg)
{
    mavlink_mission_count_t c;
    mavlink_msg_mission_count_decode(msg, &c);
    if (c.mission_type != MAV_MISSION_TYPE_MISSION) {
        ack(msg->sysid, msg->compid, MAV_MISSION_UNSUPPORTED, c.mission_type);
        return;
    }
    if (up.active && (up.sysid != msg->sysid || up.compid != msg->compid)) {
        ack(msg->sysid, msg->compid, MAV_MISSION_DENIED, MAV_MISSION_TYPE_MISSION);
        fw_warn3("mission upload refused: another is running", "", "", "");
        return;
    }
    up.active = 0;
    if (c.count == 0) {
        finish(msg->sysid, msg->compid, fc_mission_clear(&fw_core));
        return;
    }
    if (c.count > SEQ_MAX_ITEMS) {
        fw_count.mission_rejected++;
        ack(msg->sysid, msg->compid, MAV_MISSION_NO_SPACE, MAV_MISSION_TYPE_MISSION);
        fw_warn3("mission refused: more items than the vehicle holds (128)", "", "", "");
        return;
    }
    fw_count.mission_uploads++;
    up.active = 1;
    up.sysid = msg->sysid;
    up.compid = msg->compid;
    up.count = c.count;
    up.received = 0;
    up.requests = 1;
    up.current_flag = -1;
    up.deadline_us = fw_now_us + ITEM_TIMEOUT_US;
    request(0);
}

typedef struct {
    uint16_t seq, command;
    uint8_t frame, current, mission_type;
    float p[4];
    double x; /* MISSION_ITEM_INT: int32 exactly; MISSION_ITEM: float32 */
    float z;
} item_in;

/* The fields each event uses (1..4: param1..4, 7: z); unused ones are ignored. */
static int used_fields(uint16_t command, int used[8])
{
    memset(used, 0, 8 * sizeof used[0]);
    switch (command) {
    case EV_MAV_CMD_USER_1: used[1] = used[2] = used[3] = 1; return 1;
    case EV_MAV_CMD_USER_2: used[1] = used[2] = used[3] = used[4] = used[7] = 1; return 1;
    case EV_MAV_CMD_USER_3: used[1] = 1; return 1;
    case EV_MAV_CMD_USER_4: used[1] = 1; return 1;
    default: return 0;
    }
}

static const uint8_t INVALID_PARAM[8] = {0, MAV_MISSION_INVALID_PARAM1,
                                         MAV_MISSION_INVALID_PARAM2, MAV_MISSION_INVALID_PARAM3,
                                         MAV_MISSION_INVALID_PARAM4, MAV_MISSION_INVALID_PARAM5_X,
                                         0, MAV_MISSION_INVALID_PARAM7};

/* One uploaded item -> its event; MAV_MISSION_ACCEPTED or the error code, *text why. */
static uint8_t check_item(const item_in *it, int64_t previous_t_us, fc_event *out,
                          const char **text)
{
    int used[8];
    float values[8] = {0, it->p[0], it->p[1], it->p[2], it->p[3], 0, 0, it->z};
    if (it->frame != EV_MAV_FRAME_MISSION) {
        *text = "frame unsupported (controller events use MAV_FRAME_MISSION = 2)";
        return MAV_MISSION_UNSUPPORTED_FRAME;
    }
    if (!used_fields(it->command, used)) {
        *text = "command is not a controller event (31010..31013)";
        return MAV_MISSION_UNSUPPORTED;
    }
    for (int k = 1; k < 8; k++) {
        if (used[k] && !isfinite(values[k])) {
            *text = "a parameter the event uses is not finite";
            return INVALID_PARAM[k];
        }
    }
    if (!isfinite(it->x) || it->x < 0.0 || it->x > (double)EV_INT32_MAX) {
        *text = "time x outside 0..2147483647 us";
        return MAV_MISSION_INVALID_PARAM5_X;
    }
    int64_t t_us = (int64_t)llround(it->x);
    if (t_us < previous_t_us) {
        *text = "time before the previous item's (items must be in time order)";
        return MAV_MISSION_INVALID_PARAM5_X;
    }
    const float *p = it->p;
    if (it->command == EV_MAV_CMD_USER_2) {
        if (p[1] <= 0.0f) {
            *text = "roll pulses: width must be > 0 s";
            return MAV_MISSION_INVALID_PARAM2;
        }
        if (p[2] < 1.0f || p[2] != floorf(p[2])) {
            *text = "roll pulses: count must be a whole number >= 1";
            return MAV_MISSION_INVALID_PARAM3;
        }
        if (p[3] < 0.0f) {
            *text = "roll pulses: gap must be >= 0 s";
            return MAV_MISSION_INVALID_PARAM4;
        }
        if (it->z != 0.0f && it->z != 1.0f) {
            *text = "roll pulses: alternate (z) must be 0 or 1";
            return MAV_MISSION_INVALID_PARAM7;
        }
    } else if (it->command == EV_MAV_CMD_USER_3 && p[0] != 0.0f && p[0] != 1.0f) {
        *text = "adaptation switch: enabled (param1) must be 0 or 1";
        return MAV_MISSION_INVALID_PARAM1;
    } else if (it->command == EV_MAV_CMD_USER_4 && p[0] < 0.0f) {
        *text = "height step: height must be >= 0 m";
        return MAV_MISSION_INVALID_PARAM1;
    }
    ev_item clean;
    memset(&clean, 0, sizeof clean);
    clean.command = it->command;
    clean.param1 = used[1] ? p[0] : 0.0f;
    clean.param2 = used[2] ? p[1] : 0.0f;
    clean.param3 = used[3] ? p[2] : 0.0f;
    clean.param4 = used[4] ? p[3] : 0.0f;
    clean.x = (int32_t)t_us;
    clean.z = used[7] ? it->z : 0.0f;
    int rc = ev_decode(&clean, out);
    if (rc != EV_OK) {
        *text = ev_error_text(rc);
        return MAV_MISSION_INVALID;
    }
    return MAV_MISSION_ACCEPTED;
}

/* The fields of a MISSION_ITEM_INT or MISSION_ITEM (same names, x an int32 or a float). */
#define ITEM_IN(it, m)                                                                        \
    do {                                                                                      \
        (it).seq = (m).seq;                                                                   \
        (it).command = (m).command;                                                           \
        (it).frame = (m).frame;                                                               \
        (it).current = (m).current;                                                           \
        (it).mission_type = (m).mission_type;                                                 \
        (it).p[0] = (m).param1;                                                               \
        (it).p[1] = (m).param2;                                                               \
        (it).p[2] = (m).param3;                                                               \
        (it).p[3] = (m).param4;                                                               \
        (it).x = (double)(m).x;                                                               \
        (it).z = (m).z;                                                                       \
    } while (0)

static void on_item(const mavlink_message_t *msg)
{
    item_in it;
    if (msg->msgid == MAVLINK_MSG_ID_MISSION_ITEM_INT) {
        mavlink_mission_item_int_t m;
        mavlink_msg_mission_item_int_decode(msg, &m);
        ITEM_IN(it, m);
    } else {
        mavlink_mission_item_t m;
        mavlink_msg_mission_item_decode(msg, &m);
        ITEM_IN(it, m);
    }
    if (!up.active || up.sysid != msg->sysid || up.compid != msg->compid ||
        it.mission_type != MAV_MISSION_TYPE_MISSION) {
        fw_count.link[BOARD_LINK_GROUND].unknown++; /* an item nobody asked for */
        return;
    }
    if (it.seq < up.received) {
        fw_count.mission_duplicates++; /* the answer to a repeated request */
        return;
    }
    if (it.seq > up.received) {
        fw_count.mission_duplicates++;
        up.deadline_us = fw_now_us + ITEM_TIMEOUT_US;
        request(up.received);
        return;
    }
    const char *text = "";
    int64_t previous = up.received ? events[up.received - 1].t_us : 0;
    uint8_t code = check_item(&it, previous, &events[up.received], &text);
    if (code != MAV_MISSION_ACCEPTED) {
        refuse(code, text);
        return;
    }
    fw_count.mission_items_in++;
    if (it.current)
        up.current_flag = it.seq;
    up.received++;
    if (up.received < up.count) {
        up.requests = 1;
        up.deadline_us = fw_now_us + ITEM_TIMEOUT_US;
        request(up.received);
        return;
    }
    up.active = 0;
    int rc = fc_mission_load(&fw_core, events, up.count);
    if (rc == FC_OK && up.current_flag > 0)
        fc_mission_set_current(&fw_core, up.current_flag);
    finish(up.sysid, up.compid, rc);
}

static void on_request_list(const mavlink_message_t *msg)
{
    mavlink_mission_request_list_t r;
    mavlink_msg_mission_request_list_decode(msg, &r);
    uint16_t n = r.mission_type == MAV_MISSION_TYPE_MISSION
                     ? (uint16_t)fc_mission_count(&fw_core) : 0;
    mavlink_message_t m;
    mavlink_msg_mission_count_pack_chan(FW_SYSID, FW_COMPID, (uint8_t)BOARD_LINK_GROUND, &m,
                                        msg->sysid, msg->compid, n, r.mission_type);
    fw_send(BOARD_LINK_GROUND, &m);
}

static void on_request_item(const mavlink_message_t *msg)
{
    uint16_t seq;
    uint8_t type;
    int as_int = msg->msgid == MAVLINK_MSG_ID_MISSION_REQUEST_INT;
    if (as_int) {
        mavlink_mission_request_int_t r;
        mavlink_msg_mission_request_int_decode(msg, &r);
        seq = r.seq;
        type = r.mission_type;
    } else {
        mavlink_mission_request_t r;
        mavlink_msg_mission_request_decode(msg, &r);
        seq = r.seq;
        type = r.mission_type;
    }
    fc_event ev;
    ev_item f;
    if (type != MAV_MISSION_TYPE_MISSION || fc_mission_item(&fw_core, seq, &ev) != FC_OK ||
        ev_encode(&ev, &f) != EV_OK) {
        ack(msg->sysid, msg->compid, MAV_MISSION_INVALID_SEQUENCE, type);
        return;
    }
    uint8_t current = seq == fc_mission_current(&fw_core) ? 1 : 0;
    mavlink_message_t m;
    if (as_int)
        mavlink_msg_mission_item_int_pack_chan(
            FW_SYSID, FW_COMPID, (uint8_t)BOARD_LINK_GROUND, &m, msg->sysid, msg->compid, seq,
            EV_MAV_FRAME_MISSION, f.command, current, 1, f.param1, f.param2, f.param3, f.param4,
            f.x, f.y, f.z, MAV_MISSION_TYPE_MISSION);
    else
        mavlink_msg_mission_item_pack_chan(
            FW_SYSID, FW_COMPID, (uint8_t)BOARD_LINK_GROUND, &m, msg->sysid, msg->compid, seq,
            EV_MAV_FRAME_MISSION, f.command, current, 1, f.param1, f.param2, f.param3, f.param4,
            (float)f.x, (float)f.y, f.z, MAV_MISSION_TYPE_MISSION);
    fw_send(BOARD_LINK_GROUND, &m);
}

const char *fw_mission_set_current(int32_t seq)
{
    int32_t count = fc_mission_count(&fw_core);
    if (seq < 0 || seq >= count)
        return "mission item does not exist";
    if (fc_mission_set_current(&fw_core, seq) != FC_OK)
        return fc_error_text(&fw_core);
    fw_ground_mission_changed();
    return 0;
}

static int ours(uint8_t sys, uint8_t comp)
{
    if ((sys == 0 || sys == FW_SYSID) && (comp == 0 || comp == FW_COMPID))
        return 1;
    fw_count.link[BOARD_LINK_GROUND].not_for_us++;
    return 0;
}

void fw_mission_handle(const mavlink_message_t *msg)
{
    switch (msg->msgid) {
    case MAVLINK_MSG_ID_MISSION_COUNT:
        if (ours(mavlink_msg_mission_count_get_target_system(msg),
                 mavlink_msg_mission_count_get_target_component(msg)))
            on_count(msg);
        break;
    case MAVLINK_MSG_ID_MISSION_ITEM_INT:
        if (ours(mavlink_msg_mission_item_int_get_target_system(msg),
                 mavlink_msg_mission_item_int_get_target_component(msg)))
            on_item(msg);
        break;
    case MAVLINK_MSG_ID_MISSION_ITEM:
        if (ours(mavlink_msg_mission_item_get_target_system(msg),
                 mavlink_msg_mission_item_get_target_component(msg)))
            on_item(msg);
        break;
    case MAVLINK_MSG_ID_MISSION_REQUEST_LIST:
        if (ours(mavlink_msg_mission_request_list_get_target_system(msg),
                 mavlink_msg_mission_request_list_get_target_component(msg)))
            on_request_list(msg);
        break;
    case MAVLINK_MSG_ID_MISSION_REQUEST_INT:
        if (ours(mavlink_msg_mission_request_int_get_target_system(msg),
                 mavlink_msg_mission_request_int_get_target_component(msg)))
            on_request_item(msg);
        break;
    case MAVLINK_MSG_ID_MISSION_REQUEST:
        if (ours(mavlink_msg_mission_request_get_target_system(msg),
                 mavlink_msg_mission_request_get_target_component(msg)))
            on_request_item(msg);
        break;
    case MAVLINK_MSG_ID_MISSION_CLEAR_ALL: {
        mavlink_mission_clear_all_t c;
        mavlink_msg_mission_clear_all_decode(msg, &c);
        if (!ours(c.target_system, c.target_component))
            break;
        if (c.mission_type != MAV_MISSION_TYPE_MISSION && c.mission_type != MAV_MISSION_TYPE_ALL) {
            ack(msg->sysid, msg->compid, MAV_MISSION_ACCEPTED, c.mission_type);
            break;
        }
        if (up.active) {
            up.active = 0;
            fw_warn3("mission upload aborted by MISSION_CLEAR_ALL", "", "", "");
        }
        finish(msg->sysid, msg->compid, fc_mission_clear(&fw_core));
        break;
    }
    case MAVLINK_MSG_ID_MISSION_SET_CURRENT: {
        mavlink_mission_set_current_t c;
        mavlink_msg_mission_set_current_decode(msg, &c);
        if (!ours(c.target_system, c.target_component))
            break;
        const char *err = fw_mission_set_current(c.seq);
        if (err) {
            fw_warn3("MISSION_SET_CURRENT: ", err, "", "");
            fw_ground_mission_changed();
        }
        break;
    }
    case MAVLINK_MSG_ID_MISSION_ACK: {
        mavlink_mission_ack_t a;
        mavlink_msg_mission_ack_decode(msg, &a);
        if (!ours(a.target_system, a.target_component))
            break;
        if (up.active && up.sysid == msg->sysid && up.compid == msg->compid) {
            up.active = 0;
            fw_count.mission_rejected++;
            fw_warn3("mission upload cancelled by the ground station", "", "", "");
        }
        break;
    }
    default:
        break;
    }
}
