/* State estimation (mirrors controller/law/estimator.py): a quaternion complementary filter with
 * gyro-bias estimation (Mahony, Hamel, Pflimlin 2008, eq. 48; PX4 attitude_estimator_q),
 * GPS-velocity aided tilt, magnetometer heading, and a baro + accelerometer height filter.
 * See the Python module for the equations; this is the same arithmetic in float.
 */
#ifndef QUADHIL_ESTIMATOR_H
#define QUADHIL_ESTIMATOR_H

#include <stdint.h>

#include "records.h"

#define EST_GPS_STALE_US 500000
#define EST_FAST_HEADING_S 0.5f
#define EST_FAST_HEADING_GAIN 9.0f
#define EST_MAX_GAP_TICKS 20

#define EST_MODE_GYRO 0
#define EST_MODE_ACCEL 1
#define EST_MODE_GPS 2

typedef struct {
    float k_p, k_i, k_mag, bias_max, acc_gate, tilt_gate_rad, vel_w_rad_s, mag_decl_rad,
        height_w_rad_s, ground_alt_m;
} est_gains;

typedef struct {
    est_gains gains;
    float g, dt;
    int64_t max_gap_us;
    int32_t fast_heading_ticks_init;
    /* outputs */
    int ready;
    float q[4];          /* q_NB */
    float omega[3];      /* bias-corrected body rate [rad/s] */
    float bias[3];       /* gyro bias [rad/s] */
    int height_valid;    /* height_m, vz_up_m_s valid (after the first baro sample) */
    float height_m, vz_up_m_s;
    int mode;            /* EST_MODE_* of the tick */
    /* state */
    int v_N_valid;
    float v_N[3];
    int64_t t_prev_us;
    float acc_bias_up;
    int64_t baro_t_us;
    int gyro_prev_valid;
    float gyro_prev[3];
    float mag_err;
    int yaw_from_mag;
    int32_t fast_heading_ticks;
    int gps_t_valid;
    int64_t gps_t_us;
    int gps_pending;
    fc_gps gps_fix;
    float tilt_rate_N[2];
    int32_t tilt_rate_ticks;
} est_state;

/* Pressure altitude AMSL [m] of a static pressure [hPa] (ISA troposphere, as PX4);
 * evaluated as -expm1(a log1p(dp/p1)) so that float keeps ~0.1 mm near the ground. */
float est_baro_altitude_m(float abs_pressure_hPa);
void est_init(est_state *s, const est_gains *gains, float gravity_m_s2, float dt_s);
void est_reset(est_state *s);
void est_set_gains(est_state *s, const est_gains *gains);
/* The latest GPS fix (a repeat of the last one is ignored); used at the next update. */
void est_gps(est_state *s, const fc_gps *fix);
void est_update(est_state *s, const fc_sensor *sensor);

#endif
