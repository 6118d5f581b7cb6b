/* Controller events <-> mission items: see events.h (mirrors controller/law/events.py). */
#include "events.h"

#include <math.h>

#define DEG_PER_RAD 57.2957795130823f
#define RAD_PER_DEG 0.0174532925199433f

static int64_t us_of_seconds(float s)
{
    return (int64_t)floorf(s * 1e6f + 0.5f);
}

static int32_t round_i(float v)
{
    return (int32_t)floorf(v + 0.5f);
}

int ev_decode(const ev_item *item, fc_event *out)
{
    const float v[5] = {item->param1, item->param2, item->param3, item->param4, item->z};
    fc_event e = {0, 0, 0.0f, 0.0f, 0.0f, 0.0f, 0, 0, 0, 0, 0, 0.0f};
    int i;
    for (i = 0; i < 5; i++)
        if (isnan(v[i]) || isinf(v[i]))
            return EV_ERR_NOT_FINITE;
    if (item->x < 0)
        return EV_ERR_NEG_TIME;
    e.t_us = item->x;
    switch (item->command) {
    case EV_MAV_CMD_USER_1:
        e.kind = EV_ATTITUDE_STEP;
        e.roll_rad = item->param1 * RAD_PER_DEG;
        e.pitch_rad = item->param2 * RAD_PER_DEG;
        e.yaw_rad = item->param3 * RAD_PER_DEG;
        break;
    case EV_MAV_CMD_USER_2:
        e.count = round_i(item->param3);
        if (e.count < 1 || item->param2 <= 0.0f || item->param4 < 0.0f)
            return EV_ERR_PULSES;
        e.kind = EV_ROLL_PULSES;
        e.amplitude_rad = item->param1 * RAD_PER_DEG;
        e.width_us = us_of_seconds(item->param2);
        e.gap_us = us_of_seconds(item->param4);
        e.alternate = item->z >= 0.5f;
        break;
    case EV_MAV_CMD_USER_3:
        e.kind = EV_ADAPTATION;
        e.enabled = item->param1 >= 0.5f;
        break;
    case EV_MAV_CMD_USER_4:
        e.kind = EV_HEIGHT_STEP;
        e.height_m = item->param1;
        break;
    default:
        return EV_ERR_COMMAND;
    }
    *out = e;
    return EV_OK;
}

int ev_encode(const fc_event *ev, ev_item *out)
{
    ev_item it = {0, 0.0f, 0.0f, 0.0f, 0.0f, 0, 0, 0.0f};
    if (ev->t_us < 0 || ev->t_us > EV_INT32_MAX)
        return EV_ERR_TIME_RANGE;
    it.x = (int32_t)ev->t_us;
    switch (ev->kind) {
    case EV_ATTITUDE_STEP:
        it.command = EV_MAV_CMD_USER_1;
        it.param1 = ev->roll_rad * DEG_PER_RAD;
        it.param2 = ev->pitch_rad * DEG_PER_RAD;
        it.param3 = ev->yaw_rad * DEG_PER_RAD;
        break;
    case EV_ROLL_PULSES:
        it.command = EV_MAV_CMD_USER_2;
        it.param1 = ev->amplitude_rad * DEG_PER_RAD;
        it.param2 = (float)ev->width_us * 1e-6f;
        it.param3 = (float)ev->count;
        it.param4 = (float)ev->gap_us * 1e-6f;
        it.z = ev->alternate ? 1.0f : 0.0f;
        break;
    case EV_ADAPTATION:
        it.command = EV_MAV_CMD_USER_3;
        it.param1 = ev->enabled ? 1.0f : 0.0f;
        break;
    case EV_HEIGHT_STEP:
        it.command = EV_MAV_CMD_USER_4;
        it.param1 = ev->height_m;
        break;
    default:
        return EV_ERR_KIND;
    }
    *out = it;
    return EV_OK;
}

const char *ev_error_text(int code)
{
    switch (code) {
    case EV_OK:
        return "";
    case EV_ERR_NOT_FINITE:
        return "mission item: non-finite parameter";
    case EV_ERR_NEG_TIME:
        return "mission item: negative time";
    case EV_ERR_PULSES:
        return "roll pulses: count >= 1, width > 0 s, gap >= 0 s";
    case EV_ERR_COMMAND:
        return "mission item command is not a controller event (31010..31013)";
    case EV_ERR_TIME_RANGE:
        return "event time outside 0..2147483647 us";
    case EV_ERR_KIND:
        return "not a controller event";
    default:
        return "unknown event error";
    }
}
