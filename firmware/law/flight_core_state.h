/* The flight core's storage (included by flight_core.h so that callers can own it
 * statically). Private: its fields change without notice; use the fc_* functions. */
#ifndef QUADHIL_FLIGHT_CORE_STATE_H
#define QUADHIL_FLIGHT_CORE_STATE_H

typedef struct fc_core {
    fc_config cfg;
    rotor_geometry geometry;
    float params[PARAM_COUNT];
    uint32_t params_version, params_applied;
    int64_t dt_us;
    float dt;
    alloc_state alloc;
    esc_map esc;
    motor_model motors;
    est_state est;
    seq_state seq;
    tg_state gen;
    bl_state law;
    mrac_state mrac;
    hgt_state height;
    int augment, truth_estimator;
    float hover_f, f_total_max, theta_D[3], lambda_D[3], gnd_alt;
    /* state */
    int armed;
    fc_mode mode;
    int adaptive, adaptive_was, tg_hedge, pch;
    int64_t t_us;
    int64_t t_start_us;
    int flying, have_sensor;
    fc_sensor last_sensor;
    int has_truth;
    fc_truth last_truth;
    int has_offboard;
    fc_offboard offboard;
    float q_r[4];
    int64_t ref_version;
    float tau_star[3], hedge_B[3];
    int thrust_clip;
    float thrust_star;
    fc_counters counters;
    const char *error;
    /* the estimate the tick flew on */
    float q_est[4], w_est[3];
    int h_valid;
    float h_est, vz_est;
    int est_ok;
    /* the last command (q_c, w_c) and the estimate q it was flown against (telemetry) */
    float cmd_q[4], cmd_w[3], cmd_qb[4];
    /* the log row of the last tick */
    int64_t log_t_us, log_mission_t_us;
    float log[FC_LOG_N];
} fc_core;

#endif
