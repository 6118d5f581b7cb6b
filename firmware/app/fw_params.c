/* The MAVLink parameter protocol over the flight core's table (controller/vehicle/ground_link_params.py).
 *
 * PARAM_REQUEST_LIST streams every PARAM_VALUE, a few per poll (a list never stalls the
 * loop); PARAM_REQUEST_READ answers by name (param_index -1) or by index; PARAM_SET is
 * range-checked by the core: an accepted value is stored and echoed, a refused one is
 * answered with the OLD value (so MAVSDK and QGC see the set fail) and a STATUSTEXT saying
 * why. Floats travel as REAL32, ints as INT32 byte-wise (the float whose bits are the int),
 * as PX4 and MAVSDK do. Unknown names are not answered (as PX4), only counted.
 */
#include <math.h>
#include <string.h>

#include "fw_internal.h"

#define PER_POLL 8

static int list_next = -1; /* next index of a list being streamed, -1: none */

int fw_params_pending(void) { return list_next >= 0; }

static float int_to_wire(int32_t v)
{
    float f;
    memcpy(&f, &v, sizeof f);
    return f;
}

/* A PARAM_SET value of an integer type -> the number it means (its low bytes); 0 when the
 * type is not an integer type. */
static int wire_to_int(float raw, uint8_t type, int64_t *out)
{
    uint32_t bits;
    memcpy(&bits, &raw, sizeof bits);
    switch (type) {
    case MAV_PARAM_TYPE_UINT8: *out = (uint8_t)bits; return 1;
    case MAV_PARAM_TYPE_INT8: *out = (int8_t)(uint8_t)bits; return 1;
    case MAV_PARAM_TYPE_UINT16: *out = (uint16_t)bits; return 1;
    case MAV_PARAM_TYPE_INT16: *out = (int16_t)(uint16_t)bits; return 1;
    case MAV_PARAM_TYPE_UINT32: *out = bits; return 1;
    case MAV_PARAM_TYPE_INT32: *out = (int32_t)bits; return 1;
    default: return 0;
    }
}

static void value_msg(int index, mavlink_message_t *m)
{
    const param_spec *spec = param_spec_at(index);
    char id[MAVLINK_MSG_PARAM_VALUE_FIELD_PARAM_ID_LEN] = {0};
    float v = fc_param_get(&fw_core, index);
    float raw = v;
    uint8_t type = MAV_PARAM_TYPE_REAL32;
    fw_copy_name(id, sizeof id, spec->name);
    if (spec->kind == PARAM_INT) {
        raw = int_to_wire((int32_t)v);
        type = MAV_PARAM_TYPE_INT32;
    }
    mavlink_msg_param_value_pack_chan(FW_SYSID, FW_COMPID, (uint8_t)BOARD_LINK_GROUND, m, id,
                                      raw, type, PARAM_COUNT, (uint16_t)index);
}

static void send_value(int index)
{
    mavlink_message_t m;
    value_msg(index, &m);
    fw_send(BOARD_LINK_GROUND, &m);
    fw_count.params_sent++;
}

void fw_params_pump(void)
{
    for (int k = 0; k < PER_POLL && list_next >= 0; k++) {
        send_value(list_next);
        list_next = list_next + 1 < PARAM_COUNT ? list_next + 1 : -1;
    }
}

static void on_read(const mavlink_message_t *msg)
{
    mavlink_param_request_read_t r;
    mavlink_msg_param_request_read_decode(msg, &r);
    int index = r.param_index;
    if (index >= 0) {
        if (index >= PARAM_COUNT) {
            fw_count.params_unknown++;
            return;
        }
    } else {
        index = param_index_n(r.param_id, MAVLINK_MSG_PARAM_REQUEST_READ_FIELD_PARAM_ID_LEN);
        if (index < 0) {
            fw_count.params_unknown++;
            return;
        }
    }
    send_value(index);
}

static void warn(const char *name, const char *what)
{
    fw_warn3("PARAM_SET ", name, " refused: ", what);
}

static void on_set(const mavlink_message_t *msg)
{
    mavlink_param_set_t s;
    char name[MAVLINK_MSG_PARAM_SET_FIELD_PARAM_ID_LEN + 1] = {0};
    mavlink_msg_param_set_decode(msg, &s);
    memcpy(name, s.param_id, MAVLINK_MSG_PARAM_SET_FIELD_PARAM_ID_LEN);
    int index = param_index_n(s.param_id, MAVLINK_MSG_PARAM_SET_FIELD_PARAM_ID_LEN);
    if (index < 0) {
        fw_count.params_unknown++;
        warn(name, "no such parameter");
        return;
    }
    const param_spec *spec = param_spec_at(index);
    float value = s.param_value;
    const char *err = 0;
    if (spec->kind == PARAM_INT) {
        int64_t v = 0;
        if (!wire_to_int(s.param_value, s.param_type, &v))
            err = "an integer parameter (MAV_PARAM_TYPE_INT32) set with a non-integer type";
        value = (float)v;
    } else if (s.param_type != MAV_PARAM_TYPE_REAL32) {
        err = "a float parameter (MAV_PARAM_TYPE_REAL32) set with another type";
    } else if (!isfinite(value)) {
        err = "not a finite number";
    }
    float stored;
    if (!err && fc_param_set(&fw_core, index, value, &stored) != FC_OK) {
        err = fc_error_text(&fw_core);
        if (!err || !err[0])
            err = "outside the allowed range";
    }
    if (err) {
        fw_count.params_rejected++;
        warn(name, err);
        send_value(index); /* the old value: the set did not happen */
        return;
    }
    fw_count.params_set++;
    send_value(index);
}

void fw_params_handle(const mavlink_message_t *msg)
{
    switch (msg->msgid) {
    case MAVLINK_MSG_ID_PARAM_REQUEST_LIST:
        list_next = 0;
        break;
    case MAVLINK_MSG_ID_PARAM_REQUEST_READ:
        on_read(msg);
        break;
    case MAVLINK_MSG_ID_PARAM_SET:
        on_set(msg);
        break;
    default:
        break;
    }
}
