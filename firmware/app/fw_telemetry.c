/* Ground telemetry built from the flight core's snapshot (controller/vehicle/ground_link_telemetry.py).
 * time_boot_ms / time_usec are the vehicle's simulation time (its clock in HIL, as PX4 in
 * SITL stamps with the lockstep clock). A builder returns 0 when the snapshot has no value
 * for its message yet: nothing is sent rather than zeros.
 */
#include <math.h>
#include <string.h>

#include "fw_internal.h"

#define HOME_LAT_E7 473977420  /* PX4 SITL's default home, the plant's GPS origin */
#define HOME_LON_E7 85455940
#define HOME_ALT_MM 488000
#define FW_VERSION ((0u << 24) | (1u << 16)) /* 0.1.0, PX4 layout (type 0: dev) */

static const uint8_t CHAN = (uint8_t)BOARD_LINK_GROUND;

static const char *const estimate_names[FW_TEL_N_ESTIMATES] = {
    "theta1", "theta2", "theta3", "lambda1", "lambda2", "lambda3", "taud1", "taud2", "taud3"};
static const char *const int_names[FW_TEL_N_NAMED_INTS] = {
    "adaptive", "hil_bad", "gnd_bad", "hil_dup", "hil_stale"};

static uint64_t load_prev_us, load_prev_busy;

static uint32_t ms(int64_t t_us) { return (uint32_t)((uint64_t)t_us / 1000u); }

/* ZYX Euler angles (roll, pitch, yaw) [rad] of q_NB (controller.law.quat.to_euler_zyx). */
static void euler_zyx(const float q[4], float out[3])
{
    float w = q[0], x = q[1], y = q[2], z = q[3];
    float s = 2.0f * (w * y - z * x);
    s = s > 1.0f ? 1.0f : s < -1.0f ? -1.0f : s;
    out[0] = atan2f(2.0f * (w * x + y * z), 1.0f - 2.0f * (x * x + y * y));
    out[1] = asinf(s);
    out[2] = atan2f(2.0f * (w * z + x * y), 1.0f - 2.0f * (y * y + z * z));
}

static void heartbeat(const fc_telemetry *t, mavlink_message_t *m)
{
    uint8_t base = MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | (t->armed ? MAV_MODE_FLAG_SAFETY_ARMED : 0);
    uint8_t state = t->armed ? (t->hil_connected ? MAV_STATE_ACTIVE : MAV_STATE_CRITICAL)
                             : MAV_STATE_STANDBY;
    mavlink_msg_heartbeat_pack_chan(FW_SYSID, FW_COMPID, CHAN, m, MAV_TYPE_QUADROTOR,
                                    MAV_AUTOPILOT_PX4, base, fc_mode_custom(t->mode), state);
}

static void mission_current(const fc_telemetry *t, mavlink_message_t *m)
{
    int32_t n = t->mission_count, cur = t->mission_current;
    fc_mode md = t->mode;
    int in_mission = md.main == FC_PX4_MAIN_AUTO && md.sub == FC_PX4_SUB_AUTO_MISSION;
    uint16_t seq = 0, total = UINT16_MAX;
    uint8_t state = MISSION_STATE_NO_MISSION;
    if (n > 0) {
        seq = (uint16_t)(cur < n - 1 ? cur : n - 1);
        total = (uint16_t)n;
        if (cur >= n)
            state = MISSION_STATE_COMPLETE;
        else if (in_mission)
            state = MISSION_STATE_ACTIVE;
        else if (cur == 0)
            state = MISSION_STATE_NOT_STARTED;
        else
            state = MISSION_STATE_PAUSED;
    }
    mavlink_msg_mission_current_pack_chan(FW_SYSID, FW_COMPID, CHAN, m, seq, total, state,
                                          (uint8_t)(in_mission ? 1 : 2));
}

static int highres_imu(const fc_telemetry *t, mavlink_message_t *m)
{
    if (!t->has_sensor)
        return 0;
    const float *a = t->accel_B_m_s2, *g = t->gyro_B_rad_s, *b = t->mag_B_gauss;
    uint16_t bits = 0x7 | 0x38 | 0x1C0 | (1u << 9) | (1u << 11) | (1u << 12);
    mavlink_msg_highres_imu_pack_chan(FW_SYSID, FW_COMPID, CHAN, m, (uint64_t)t->t_us, a[0], a[1],
                                      a[2], g[0], g[1], g[2], b[0], b[1], b[2],
                                      t->abs_pressure_hPa, NAN, t->pressure_alt_m,
                                      t->temperature_degC, bits, 0);
    return 1;
}

static void autopilot_version(mavlink_message_t *m)
{
    static const uint8_t zeros8[8] = {0};
    static const uint8_t zeros18[18] = {0};
    uint64_t caps = MAV_PROTOCOL_CAPABILITY_MISSION_FLOAT | MAV_PROTOCOL_CAPABILITY_MISSION_INT |
                    MAV_PROTOCOL_CAPABILITY_COMMAND_INT |
                    MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE |
                    MAV_PROTOCOL_CAPABILITY_MAVLINK2;
    mavlink_msg_autopilot_version_pack_chan(FW_SYSID, FW_COMPID, CHAN, m, caps, FW_VERSION, 0, 0,
                                            0, zeros8, zeros8, zeros8, 0, 0, 0, zeros18);
}

static void named_float(const fc_telemetry *t, uint32_t i, mavlink_message_t *m)
{
    const float *v = i < 3 ? t->theta_hat : i < 6 ? t->lambda_hat : t->tau_d_hat;
    char name[MAVLINK_MSG_NAMED_VALUE_FLOAT_FIELD_NAME_LEN] = {0};
    fw_copy_name(name, sizeof name, estimate_names[i]);
    mavlink_msg_named_value_float_pack_chan(FW_SYSID, FW_COMPID, (uint8_t)BOARD_LINK_GROUND, m,
                                            (uint32_t)(t->t_us / 1000), name, v[i % 3]);
}

static int32_t saturate(uint64_t v) { return v > INT32_MAX ? INT32_MAX : (int32_t)v; }

static void named_int(const fc_telemetry *t, uint32_t i, mavlink_message_t *m)
{
    const fw_link_counters *h = &fw_count.link[BOARD_LINK_HIL];
    const fw_link_counters *g = &fw_count.link[BOARD_LINK_GROUND];
    uint64_t values[FW_TEL_N_NAMED_INTS] = {
        (uint64_t)(t->adaptive ? 1 : 0),
        (uint64_t)h->crc_errors + h->parse_errors + h->foreign_system,
        (uint64_t)g->crc_errors + g->parse_errors + g->foreign_system,
        fw_count.duplicate_sensor,
        fw_count.stale_sensor,
    };
    char name[MAVLINK_MSG_NAMED_VALUE_INT_FIELD_NAME_LEN] = {0};
    fw_copy_name(name, sizeof name, int_names[i]);
    mavlink_msg_named_value_int_pack_chan(FW_SYSID, FW_COMPID, (uint8_t)BOARD_LINK_GROUND, m,
                                          (uint32_t)(t->t_us / 1000), name, saturate(values[i]));
}

static uint16_t load_permille(void)
{
    uint64_t busy = fw_count.tick_us_total;
    uint64_t dt = fw_now_us - load_prev_us;
    uint16_t load = 0;
    if (dt > 0) {
        uint64_t l = 1000u * (busy - load_prev_busy) / dt;
        load = (uint16_t)(l > 1000u ? 1000u : l);
    }
    load_prev_us = fw_now_us;
    load_prev_busy = busy;
    return load;
}

static void sys_status(const fc_telemetry *t, mavlink_message_t *m)
{
    const fw_link_counters *h = &fw_count.link[BOARD_LINK_HIL];
    const fw_link_counters *g = &fw_count.link[BOARD_LINK_GROUND];
    uint32_t present = MAV_SYS_STATUS_SENSOR_ANGULAR_RATE_CONTROL |
                       MAV_SYS_STATUS_SENSOR_ATTITUDE_STABILIZATION |
                       MAV_SYS_STATUS_SENSOR_Z_ALTITUDE_CONTROL |
                       MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS | MAV_SYS_STATUS_AHRS |
                       MAV_SYS_STATUS_PREARM_CHECK;
    uint32_t control = MAV_SYS_STATUS_SENSOR_ANGULAR_RATE_CONTROL |
                       MAV_SYS_STATUS_SENSOR_ATTITUDE_STABILIZATION |
                       MAV_SYS_STATUS_SENSOR_Z_ALTITUDE_CONTROL |
                       MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS;
    uint32_t sensors = MAV_SYS_STATUS_SENSOR_3D_GYRO | MAV_SYS_STATUS_SENSOR_3D_ACCEL |
                       MAV_SYS_STATUS_SENSOR_3D_MAG | MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE;
    if (t->has_sensor)
        present |= sensors;
    uint32_t enabled = MAV_SYS_STATUS_PREARM_CHECK | (present & sensors);
    if (t->has_estimate)
        enabled |= MAV_SYS_STATUS_AHRS;
    if (t->armed)
        enabled |= control;
    uint32_t health = MAV_SYS_STATUS_PREARM_CHECK | (t->hil_connected ? enabled : 0);
    uint64_t good = (uint64_t)h->frames_in + g->frames_in;
    uint64_t bad = fw_tel_bad_input();
    uint16_t drop = (uint16_t)(good + bad ? 10000u * bad / (good + bad) : 0);
    uint16_t e1 = (uint16_t)(h->crc_errors + h->parse_errors > 65535u ? 65535u
                                                                      : h->crc_errors + h->parse_errors);
    uint16_t e2 = (uint16_t)(g->crc_errors + g->parse_errors > 65535u ? 65535u
                                                                      : g->crc_errors + g->parse_errors);
    uint32_t f = h->foreign_system + g->foreign_system;
    uint32_t d = fw_count.duplicate_sensor + fw_count.stale_sensor;
    mavlink_msg_sys_status_pack_chan(
        FW_SYSID, FW_COMPID, (uint8_t)BOARD_LINK_GROUND, m, present, enabled, health,
        load_permille(), UINT16_MAX, -1, -1, drop, (uint16_t)(bad > 65535u ? 65535u : bad), e1, e2,
        (uint16_t)(f > 65535u ? 65535u : f), (uint16_t)(d > 65535u ? 65535u : d), 0, 0, 0);
}

int fw_tel_build(uint32_t msgid, uint32_t part, const fc_telemetry *t, mavlink_message_t *m)
{
    switch (msgid) {
    case MAVLINK_MSG_ID_NAMED_VALUE_FLOAT:
        named_float(t, part % FW_TEL_N_ESTIMATES, m);
        return 1;
    case MAVLINK_MSG_ID_NAMED_VALUE_INT:
        named_int(t, part % FW_TEL_N_NAMED_INTS, m);
        return 1;
    case MAVLINK_MSG_ID_SYS_STATUS:
        sys_status(t, m);
        return 1;
    case MAVLINK_MSG_ID_HEARTBEAT:
        heartbeat(t, m);
        return 1;
    case MAVLINK_MSG_ID_EXTENDED_SYS_STATE:
        mavlink_msg_extended_sys_state_pack_chan(
            FW_SYSID, FW_COMPID, CHAN, m, MAV_VTOL_STATE_UNDEFINED,
            t->landed ? MAV_LANDED_STATE_ON_GROUND : MAV_LANDED_STATE_IN_AIR);
        return 1;
    case MAVLINK_MSG_ID_ATTITUDE: {
        if (!t->has_estimate)
            return 0;
        float e[3];
        const float *w = t->omega_B_rad_s;
        euler_zyx(t->q_NB, e);
        mavlink_msg_attitude_pack_chan(FW_SYSID, FW_COMPID, CHAN, m, ms(t->t_us), e[0], e[1], e[2],
                                       w[0], w[1], w[2]);
        return 1;
    }
    case MAVLINK_MSG_ID_ATTITUDE_QUATERNION: {
        if (!t->has_estimate)
            return 0;
        static const float repr[4] = {0.0f, 0.0f, 0.0f, 0.0f};
        const float *q = t->q_NB, *w = t->omega_B_rad_s;
        mavlink_msg_attitude_quaternion_pack_chan(FW_SYSID, FW_COMPID, CHAN, m, ms(t->t_us), q[0],
                                                  q[1], q[2], q[3], w[0], w[1], w[2], repr);
        return 1;
    }
    case MAVLINK_MSG_ID_ATTITUDE_TARGET: {
        if (!t->has_command)
            return 0;
        const float *w = t->omega_B_cmd_rad_s;
        mavlink_msg_attitude_target_pack_chan(FW_SYSID, FW_COMPID, CHAN, m, ms(t->t_us), 0,
                                              t->q_NB_cmd, w[0], w[1], w[2], t->thrust_cmd);
        return 1;
    }
    case MAVLINK_MSG_ID_HIGHRES_IMU:
        return highres_imu(t, m);
    case MAVLINK_MSG_ID_MISSION_CURRENT:
        mission_current(t, m);
        return 1;
    case MAVLINK_MSG_ID_HOME_POSITION: {
        static const float level[4] = {1.0f, 0.0f, 0.0f, 0.0f};
        mavlink_msg_home_position_pack_chan(FW_SYSID, FW_COMPID, CHAN, m, HOME_LAT_E7,
                                            HOME_LON_E7, HOME_ALT_MM, 0, 0, 0, level, 0, 0, 0,
                                            (uint64_t)t->t_us);
        return 1;
    }
    case MAVLINK_MSG_ID_AUTOPILOT_VERSION:
        autopilot_version(m);
        return 1;
    default:
        return 0;
    }
}

uint32_t fw_tel_bad_input(void)
{
    uint32_t bad = 0;
    for (int i = 0; i < 2; i++) {
        const fw_link_counters *c = &fw_count.link[i];
        bad += c->crc_errors + c->parse_errors + c->foreign_system;
    }
    return bad;
}
