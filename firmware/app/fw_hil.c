/* The HIL link (DESIGN section 2, PX4's simulator protocol): HIL_SENSOR drives the flight
 * core, one HIL_ACTUATOR_CONTROLS answers each sensor frame (lockstep), HIL_GPS feeds the
 * estimator, HIL_STATE_QUATERNION the "truth" estimator.
 *
 * Each distinct time_usec is flown once, in order; a repeated one (the simulator re-sent a
 * frame whose answer it lost) is answered again with the same reply, not flown again; an
 * older one is counted and not answered. Until sensor data flows a HEARTBEAT goes out every
 * 0.5 s (so a UDP server learns our address, as PX4 does). No HIL_SENSOR for the link
 * timeout (1 s unless the board sets another) once it flowed: the link is lost, the vehicle
 * disarms and says so on the ground link.
 */
#include <string.h>

#include "fw_internal.h"

#define HELLO_INTERVAL_US 500000u
#define TRUTH_REQUEST_US 1000000u
#define MSG_ID_HIL_STATE_QUATERNION 115

static int flowing;
static uint64_t next_hello_us, truth_request_us;
/* Silence since the last HIL_SENSOR, counted in the loop's own steps of at most
 * SILENCE_STEP_US: a process that was not scheduled for a while (a loaded host) does not
 * count the time it did not run as silence of the link. */
#define SILENCE_STEP_US 100000u
static uint64_t silence_us, prev_poll_us;
static int answered; /* last_t_us has been flown and last_reply holds its answer */
static uint64_t last_t_us;
static mavlink_message_t last_reply;
static int has_truth;
static fc_truth truth;
static void (*tick_hook)(const fc_core *core);
static uint32_t link_timeout_us = 1000000u;

void fw_hil_set_link_timeout(uint32_t us) { link_timeout_us = us ? us : 1u; }

void fw_hil_tick_hook(void (*hook)(const fc_core *core)) { tick_hook = hook; }

void fw_hil_init(void)
{
    flowing = 0;
    answered = 0;
    has_truth = 0;
    silence_us = 0;
    prev_poll_us = fw_now_us;
    next_hello_us = 0;
    truth_request_us = 0;
}

static void send_reply(void)
{
    fw_send(BOARD_LINK_HIL, &last_reply);
}

/* Fly one new sensor frame and answer it. */
static int fly(const mavlink_hil_sensor_t *s)
{
    fc_sensor in;
    fc_actuator act;
    in.t_us = (int64_t)s->time_usec;
    in.accel_B_m_s2[0] = s->xacc;
    in.accel_B_m_s2[1] = s->yacc;
    in.accel_B_m_s2[2] = s->zacc;
    in.gyro_B_rad_s[0] = s->xgyro;
    in.gyro_B_rad_s[1] = s->ygyro;
    in.gyro_B_rad_s[2] = s->zgyro;
    in.mag_B_gauss[0] = s->xmag;
    in.mag_B_gauss[1] = s->ymag;
    in.mag_B_gauss[2] = s->zmag;
    in.abs_pressure_hPa = s->abs_pressure;
    in.diff_pressure_hPa = s->diff_pressure;
    in.pressure_alt_m = s->pressure_alt;
    in.temperature_degC = s->temperature;
    in.fields_updated = s->fields_updated;
    const fc_truth *tr = has_truth ? &truth : 0;
    if (fc_step(&fw_core, &in, tr, &act) != FC_OK) {
        fw_count.refused_ticks++;
        return 0;
    }
    mavlink_msg_hil_actuator_controls_pack_chan(
        FW_SYSID, FW_COMPID, (uint8_t)BOARD_LINK_HIL, &last_reply, (uint64_t)act.t_us,
        act.controls, (uint8_t)act.mode, (uint64_t)act.flags);
    send_reply();
    answered = 1;
    last_t_us = s->time_usec;
    fw_count.sensor_frames++;
    return 1;
}

static void on_sensor(const mavlink_message_t *msg)
{
    mavlink_hil_sensor_t s;
    int flew = 0;
    board_tick_begin();
    uint64_t t0 = board_micros();
    mavlink_msg_hil_sensor_decode(msg, &s);
    if (s.id != 0) {
        fw_count.other_sensor_id++;
    } else if (answered && !(s.fields_updated & FC_FIELDS_RESET) && s.time_usec <= last_t_us) {
        if (s.time_usec == last_t_us) {
            fw_count.duplicate_sensor++;
            send_reply();
        } else {
            fw_count.stale_sensor++;
        }
    } else {
        flew = fly(&s);
    }
    board_tick_end();
    uint64_t dt = board_micros() - t0;
    if (s.id == 0) {
        flowing = 1;
        silence_us = 0;
    }
    if (flew) {
        fw_count.tick_us_total += dt;
        if (dt > fw_count.tick_us_max)
            fw_count.tick_us_max = (uint32_t)dt;
        if (tick_hook)
            tick_hook(&fw_core);
    }
}

static void on_gps(const mavlink_message_t *msg)
{
    mavlink_hil_gps_t g;
    fc_gps fix;
    mavlink_msg_hil_gps_decode(msg, &g);
    if (g.id != 0)
        return;
    fix.t_us = (int64_t)g.time_usec;
    fix.vel_N_m_s[0] = (float)g.vn * 0.01f;
    fix.vel_N_m_s[1] = (float)g.ve * 0.01f;
    fix.vel_N_m_s[2] = (float)g.vd * 0.01f;
    fc_set_gps(&fw_core, &fix);
    fw_count.gps_frames++;
}

static void on_truth(const mavlink_message_t *msg)
{
    mavlink_hil_state_quaternion_t h;
    mavlink_msg_hil_state_quaternion_decode(msg, &h);
    truth.t_us = (int64_t)h.time_usec;
    memcpy(truth.q_NB, h.attitude_quaternion, sizeof truth.q_NB);
    truth.omega_B_rad_s[0] = h.rollspeed;
    truth.omega_B_rad_s[1] = h.pitchspeed;
    truth.omega_B_rad_s[2] = h.yawspeed;
    truth.alt_m = (float)h.alt * 1e-3f;
    truth.vel_N_m_s[0] = (float)h.vx * 0.01f;
    truth.vel_N_m_s[1] = (float)h.vy * 0.01f;
    truth.vel_N_m_s[2] = (float)h.vz * 0.01f;
    has_truth = 1;
    fw_count.truth_frames++;
}

void fw_hil_handle(const mavlink_message_t *msg)
{
    switch (msg->msgid) {
    case MAVLINK_MSG_ID_HIL_SENSOR:
        on_sensor(msg);
        break;
    case MAVLINK_MSG_ID_HIL_GPS:
        on_gps(msg);
        break;
    case MAVLINK_MSG_ID_HIL_STATE_QUATERNION:
        on_truth(msg);
        break;
    case MAVLINK_MSG_ID_HEARTBEAT:
    case MAVLINK_MSG_ID_COMMAND_ACK:
        break; /* the simulator's own; nothing to do */
    default:
        fw_count.link[BOARD_LINK_HIL].unknown++;
        break;
    }
}

static void hello(void)
{
    mavlink_message_t m;
    mavlink_msg_heartbeat_pack_chan(FW_SYSID, FW_COMPID, (uint8_t)BOARD_LINK_HIL, &m,
                                    MAV_TYPE_QUADROTOR, MAV_AUTOPILOT_GENERIC, 0, 0,
                                    MAV_STATE_BOOT);
    fw_send(BOARD_LINK_HIL, &m);
}

/* With the truth estimator: ask for HIL_STATE_QUATERNION at the tick rate while none comes. */
static void want_truth(void)
{
    if (fw_core.cfg.estimator != FC_EST_TRUTH)
        return;
    if (has_truth && answered && last_t_us - (uint64_t)truth.t_us <= 2u * (uint64_t)fw_core.dt_us)
        return;
    if (fw_now_us < truth_request_us)
        return;
    truth_request_us = fw_now_us + TRUTH_REQUEST_US;
    mavlink_message_t m;
    mavlink_msg_command_long_pack_chan(FW_SYSID, FW_COMPID, (uint8_t)BOARD_LINK_HIL, &m, 1, 200,
                                       MAV_CMD_SET_MESSAGE_INTERVAL, 0,
                                       (float)MSG_ID_HIL_STATE_QUATERNION,
                                       (float)fw_core.dt_us, 0, 0, 0, 0, 0);
    fw_send(BOARD_LINK_HIL, &m);
}

void fw_hil_periodic(void)
{
    uint64_t step = fw_now_us - prev_poll_us;
    prev_poll_us = fw_now_us;
    silence_us += step < SILENCE_STEP_US ? step : SILENCE_STEP_US;
    if (!flowing) {
        if (fw_now_us >= next_hello_us) {
            next_hello_us = fw_now_us + HELLO_INTERVAL_US;
            hello();
        }
        return;
    }
    want_truth();
    if (silence_us > link_timeout_us) {
        flowing = 0;
        answered = 0; /* a new simulator may start its clock again */
        fw_count.links_lost++;
        if (fc_is_armed(&fw_core)) {
            fc_disarm(&fw_core);
            fw_ground_state_changed();
            fw_statustext(MAV_SEVERITY_WARNING, "HIL link lost: no HIL_SENSOR, disarmed");
        } else {
            fw_statustext(MAV_SEVERITY_WARNING, "HIL link lost: no HIL_SENSOR");
        }
    }
}

uint64_t fw_hil_next_due(void)
{
    if (!flowing)
        return next_hello_us;
    uint64_t left = silence_us < link_timeout_us ? link_timeout_us - silence_us : 0;
    uint64_t due = fw_now_us + (left < SILENCE_STEP_US ? left : SILENCE_STEP_US) + 1u;
    if (fw_core.cfg.estimator == FC_EST_TRUTH && truth_request_us < due)
        due = truth_request_us;
    return due;
}
