/* The flight core: see flight_core.h (mirrors controller/core/flight_core.py FlightCore, the
 * paper's law; line by line where the arithmetic matters, in float). */
#include "flight_core.h"

#include <math.h>

static const char *const LOG_COLUMNS[FC_LOG_N] = {
    "armed", "adaptive",
    "est_qw", "est_qx", "est_qy", "est_qz", "est_p_rad_s", "est_q_rad_s", "est_r_rad_s",
    "cmd_qw", "cmd_qx", "cmd_qy", "cmd_qz", "cmd_p_rad_s", "cmd_q_rad_s", "cmd_r_rad_s",
    "ref_qw", "ref_qx", "ref_qy", "ref_qz",
    "height_sp_m", "height_est_m", "vz_up_est_m_s",
    "u1", "u2", "u3", "u4",
    "theta1_hat", "theta2_hat", "theta3_hat",
    "lambda1_hat", "lambda2_hat", "lambda3_hat",
    "taud1_hat", "taud2_hat", "taud3_hat",
    "e1_rad_s", "e2_rad_s", "e3_rad_s",
    "tau_b1_N_m", "tau_b2_N_m", "tau_b3_N_m", "tau_c1_N_m", "tau_c2_N_m", "tau_c3_N_m",
    "tau_sat1_N_m", "tau_sat2_N_m", "tau_sat3_N_m", "tau_ach1_N_m", "tau_ach2_N_m",
    "tau_ach3_N_m",
    "thrust_cmd_N", "thrust_ach_N", "saturation",
    "gyro_bias1_rad_s", "gyro_bias2_rad_s", "gyro_bias3_rad_s",
};

/* log column offsets (values[] index) */
enum {
    L_ARMED = 0, L_ADAPTIVE = 1, L_EST_Q = 2, L_EST_W = 6, L_CMD_Q = 9, L_CMD_W = 13,
    L_REF_Q = 16, L_H_SP = 20, L_H_EST = 21, L_VZ = 22, L_U = 23, L_THETA = 27,
    L_LAMBDA = 30, L_TAUD = 33, L_E = 36, L_TAU_B = 39, L_TAU_C = 42, L_TAU_SAT = 45,
    L_TAU_ACH = 48, L_THRUST_CMD = 51, L_THRUST_ACH = 52, L_SAT = 53, L_BIAS = 54
};

const char *fc_log_column(int i)
{
    return (i >= 0 && i < FC_LOG_N) ? LOG_COLUMNS[i] : 0;
}

uint32_t fc_mode_custom(fc_mode m)
{
    return ((uint32_t)m.main << 16) | ((uint32_t)m.sub << 24);
}

uint32_t fc_core_size(void)
{
    return (uint32_t)sizeof(fc_core);
}

static void copy(float *dst, const float *src, int n)
{
    int i;
    for (i = 0; i < n; i++)
        dst[i] = src[i];
}

static float P(const fc_core *c, int i)
{
    return c->params[i];
}

void fc_config_defaults(fc_config *cfg)
{
    design_defaults(&cfg->design);
    cfg->geometry = GEOM_PAPER;
    cfg->estimator = FC_EST_FILTER;
    cfg->rate_hz = 1000;
    cfg->augment = 1;
}

/* -- gains from the table ------------------------------------------------------------- */
static void estimator_gains(const fc_core *c, est_gains *g)
{
    g->k_p = P(c, P_EST_KP);
    g->k_i = P(c, P_EST_KI);
    g->k_mag = P(c, P_EST_KMAG);
    g->bias_max = P(c, P_EST_BIAS_MAX);
    g->acc_gate = P(c, P_EST_ACC_GATE);
    g->tilt_gate_rad = P(c, P_EST_TILT_GATE);
    g->vel_w_rad_s = P(c, P_EST_VEL_W);
    g->mag_decl_rad = P(c, P_EST_MAG_DECL);
    g->height_w_rad_s = P(c, P_EST_HGT_W);
    g->ground_alt_m = P(c, P_EST_GND_ALT);
}

static void mrac_gains_of(const fc_core *c, mrac_gains *g)
{
    g->k_e = P(c, P_MRAC_KE);
    g->gamma_theta = P(c, P_MRAC_G_THETA);
    g->gamma_ell = P(c, P_MRAC_G_LAMBDA);
    g->gamma_tau = P(c, P_MRAC_G_TAU);
    g->sigma_theta = P(c, P_MRAC_S_THETA);
    g->sigma_ell = P(c, P_MRAC_S_LAMBDA);
    g->sigma_tau = P(c, P_MRAC_S_TAU);
    g->k_f = P(c, P_MRAC_KF);
    g->theta_max = P(c, P_MRAC_TH_MAX);
    g->ell_min = P(c, P_MRAC_L_MIN);
    g->ell_max = P(c, P_MRAC_L_MAX);
    g->tau_d_max = P(c, P_MRAC_TAUD_MAX);
    g->eps = P(c, P_MRAC_PROJ_EPS);
}

static void height_gains(const fc_core *c, hgt_gains *g)
{
    g->k_p = P(c, P_HGT_KP);
    g->k_d = P(c, P_HGT_KD);
    g->k_i = P(c, P_HGT_KI);
    g->i_max = P(c, P_HGT_I_MAX);
    g->a_max = P(c, P_HGT_ACC_MAX);
    g->v_max = P(c, P_HGT_V_MAX);
    g->cos_min = P(c, P_HGT_COS_MIN);
    g->kappa_tau_s = P(c, P_HGT_KAPPA_TAU);
}

static void new_switch(const fc_core *c, quat_switch *s)
{
    quat_switch_init(s, P(c, P_ATT_HYST) != 0.0f, P(c, P_ATT_HYST_DLT));
}

/* the switch kept (with its memory) while it matches ATT_HYST and ATT_HYST_DLT */
static void retune_switch(const fc_core *c, quat_switch *s)
{
    if (!(s->enabled && P(c, P_ATT_HYST) != 0.0f && s->delta == P(c, P_ATT_HYST_DLT)))
        new_switch(c, s);
}

/* FlightCore.params_changed: gains rebuilt, state kept */
static void params_changed(fc_core *c)
{
    est_gains eg;
    mrac_gains mg;
    c->params_applied = c->params_version;
    estimator_gains(c, &eg);
    est_set_gains(&c->est, &eg);
    c->gnd_alt = P(c, P_EST_GND_ALT);
    tg_set_gains(&c->gen, P(c, P_ATT_W0), P(c, P_ATT_D));
    retune_switch(c, &c->gen.sw);
    c->law.k_q = P(c, P_ATT_KQ);
    c->law.k_w = P(c, P_ATT_KW);
    retune_switch(c, &c->law.sw);
    if (c->augment) {
        mrac_gains_of(c, &mg);
        mrac_set_gains(&c->mrac, &mg);
    }
    height_gains(c, &c->height.gains);
    c->tg_hedge = P(c, P_ATT_TG_HEDGE) != 0.0f;
    c->pch = P(c, P_MRAC_PCH) != 0.0f;
    c->adaptive = P(c, P_ADAPTIVE) != 0.0f && c->augment;
}

static void idle_row(fc_core *c, int64_t t);

int fc_init(fc_core *c, const fc_config *cfg)
{
    const char *field = "";
    est_gains eg;
    mrac_gains mg;
    hgt_gains hg;
    quat_switch sw;
    const design_params *d = &cfg->design;
    int i;
    c->error = "";
    if (design_check(d, &field) != 0) {
        c->error = field;
        return FC_ERR_DESIGN;
    }
    if (cfg->rate_hz < 100 || cfg->rate_hz > 4000 || 1000000 % cfg->rate_hz != 0) {
        c->error = "rate_hz: a whole number in [100, 4000] that divides 1e6";
        return FC_ERR_CONFIG;
    }
    if (cfg->estimator != FC_EST_FILTER && cfg->estimator != FC_EST_TRUTH) {
        c->error = "estimator: FC_EST_FILTER or FC_EST_TRUTH";
        return FC_ERR_CONFIG;
    }
    if (!design_geometry(cfg->geometry, d->arm_length_m, &c->geometry)) {
        c->error = "geometry: GEOM_PAPER or GEOM_PX4_QUAD_X";
        return FC_ERR_CONFIG;
    }
    c->cfg = *cfg;
    param_defaults(c->params);
    c->params_version = 0;
    c->params_applied = 0;
    c->dt_us = 1000000 / cfg->rate_hz;
    c->dt = (float)c->dt_us * 1e-6f;
    if (!alloc_from_design(&c->alloc, d, &c->geometry)) {
        c->error = "geometry: singular mixer matrix";
        return FC_ERR_CONFIG;
    }
    esc_init(&c->esc, d);
    motor_init(&c->motors, d, c->dt, HEDGE_TIMING_START);
    c->augment = cfg->augment ? 1 : 0;
    c->truth_estimator = cfg->estimator == FC_EST_TRUTH;
    estimator_gains(c, &eg);
    est_init(&c->est, &eg, d->gravity_m_s2, c->dt);
    seq_init(&c->seq);
    new_switch(c, &sw);
    tg_init(&c->gen, P(c, P_ATT_W0), P(c, P_ATT_D), c->dt, &sw);
    new_switch(c, &sw);
    bl_init(&c->law, d->inertia_kg_m2, P(c, P_ATT_KQ), P(c, P_ATT_KW), &sw);
    mrac_gains_of(c, &mg);
    mrac_init(&c->mrac, d->inertia_kg_m2, &mg, c->dt);
    height_gains(c, &hg);
    hgt_init(&c->height, d->mass_kg, d->gravity_m_s2, &hg, c->dt);
    c->hover_f = design_weight_N(d) / 4.0f;
    c->f_total_max = 4.0f * design_thrust_max_N(d);
    design_theta_D(d, c->theta_D);
    design_lambda_D(d, c->lambda_D);
    c->gnd_alt = P(c, P_EST_GND_ALT);
    c->armed = 0;
    c->mode = FC_MODE_STABILIZED;
    c->adaptive = P(c, P_ADAPTIVE) != 0.0f && c->augment;
    c->adaptive_was = 0;
    c->tg_hedge = P(c, P_ATT_TG_HEDGE) != 0.0f;
    c->pch = P(c, P_MRAC_PCH) != 0.0f;
    c->t_us = 0;
    c->t_start_us = 0;
    c->flying = 0;
    c->have_sensor = 0;
    c->has_truth = 0;
    c->has_offboard = 0;
    c->q_r[0] = 1.0f;
    c->q_r[1] = c->q_r[2] = c->q_r[3] = 0.0f;
    c->ref_version = -1;
    for (i = 0; i < 3; i++) {
        c->tau_star[i] = 0.0f;
        c->hedge_B[i] = 0.0f;
        c->w_est[i] = 0.0f;
        c->cmd_w[i] = 0.0f;
    }
    c->thrust_clip = 0;
    c->thrust_star = 0.0f;
    c->counters.ticks = c->counters.bad_sensor_frames = c->counters.truth_stale_ticks = 0;
    c->counters.non_increasing_time = c->counters.refused_gains = 0;
    for (i = 0; i < 4; i++)
        c->q_est[i] = c->cmd_q[i] = c->cmd_qb[i] = i == 0 ? 1.0f : 0.0f;
    c->h_valid = 0;
    c->h_est = 0.0f;
    c->vz_est = 0.0f;
    c->est_ok = 0;
    idle_row(c, 0);
    return FC_OK;
}

/* -- commands ------------------------------------------------------------------------- */
int fc_arm(fc_core *c)
{
    c->error = "";
    if (c->armed) {
        c->error = "already armed";
        return FC_OK;
    }
    c->armed = 1;
    c->flying = 0; /* initialised on the next tick */
    return FC_OK;
}

int fc_disarm(fc_core *c)
{
    c->error = "";
    c->armed = 0;
    c->flying = 0;
    c->t_start_us = 0;
    return FC_OK;
}

int fc_is_armed(const fc_core *c)
{
    return c->armed;
}

static void set_param_value(fc_core *c, int i, float v)
{
    if (c->params[i] != v) {
        c->params[i] = v;
        c->params_version += 1;
    }
}

int fc_set_adaptation(fc_core *c, int enabled)
{
    if (!c->augment) {
        c->error = "law 'paper' built without MRAC augmentation";
        return FC_ERR_NO_MRAC;
    }
    c->error = "";
    set_param_value(c, P_ADAPTIVE, enabled ? 1.0f : 0.0f);
    c->params_applied = c->params_version;
    c->adaptive = enabled ? 1 : 0;
    return FC_OK;
}

static int mode_eq(fc_mode a, fc_mode b)
{
    return a.main == b.main && a.sub == b.sub;
}

static void hold_here(fc_core *c)
{
    float rpy[3];
    quat_to_euler_zyx(c->gen.q_c, rpy);
    seq_hold(&c->seq, 0.0f, 0.0f, rpy[2], c->h_valid, c->h_est);
}

int fc_set_mode(fc_core *c, fc_mode mode)
{
    if (!mode_eq(mode, FC_MODE_STABILIZED) && !mode_eq(mode, FC_MODE_MISSION)
        && !mode_eq(mode, FC_MODE_HOLD) && !mode_eq(mode, FC_MODE_OFFBOARD)) {
        c->error = "mode not supported (stabilized, mission, hold, offboard)";
        return FC_ERR_MODE;
    }
    if (mode_eq(mode, FC_MODE_OFFBOARD) && !c->has_offboard) {
        c->error = "offboard needs a set point first (SET_ATTITUDE_TARGET)";
        return FC_ERR_NO_SETPOINT;
    }
    c->error = "";
    if (!mode_eq(mode, c->mode) && c->flying)
        hold_here(c);
    c->mode = mode;
    return FC_OK;
}

fc_mode fc_get_mode(const fc_core *c)
{
    return c->mode;
}

int fc_set_offboard_setpoint(fc_core *c, const fc_offboard *sp)
{
    if (sp == 0 || (!sp->has_q && !sp->has_rates)) {
        c->error = "offboard set point without attitude and without rates";
        return FC_ERR_ARG;
    }
    c->error = "";
    c->offboard = *sp;
    c->has_offboard = 1;
    return FC_OK;
}

static const char *seq_error_text(int code)
{
    switch (code) {
    case SEQ_ERR_ORDER:
        return "mission items must be in time order";
    case SEQ_ERR_KIND:
        return "mission item is not a controller event";
    case SEQ_ERR_FULL:
        return "mission too long (at most SEQ_MAX_ITEMS = 128 items)";
    case SEQ_ERR_RANGE:
        return "mission item index out of range";
    default:
        return "";
    }
}

int fc_mission_load(fc_core *c, const fc_event *events, int32_t n)
{
    int32_t bad;
    int rc = seq_load(&c->seq, events, n, &bad);
    c->error = seq_error_text(rc);
    return rc == SEQ_OK ? FC_OK : FC_ERR_MISSION;
}

int fc_mission_clear(fc_core *c)
{
    seq_clear(&c->seq);
    c->error = "";
    return FC_OK;
}

int fc_mission_set_current(fc_core *c, int32_t seq)
{
    int rc = seq_set_current(&c->seq, seq);
    c->error = seq_error_text(rc);
    return rc == SEQ_OK ? FC_OK : FC_ERR_MISSION;
}

int32_t fc_mission_count(const fc_core *c)
{
    return c->seq.count;
}

int32_t fc_mission_current(const fc_core *c)
{
    return c->seq.current;
}

int fc_mission_item(const fc_core *c, int32_t i, fc_event *out)
{
    if (i < 0 || i >= c->seq.count || out == 0)
        return FC_ERR_ARG;
    *out = c->seq.items[i];
    return FC_OK;
}

int32_t fc_mission_pop_reached(fc_core *c, int32_t *out, int32_t max)
{
    return seq_pop_reached(&c->seq, out, max);
}

/* -- parameters ----------------------------------------------------------------------- */
float fc_param_get(const fc_core *c, int index)
{
    return (index >= 0 && index < PARAM_COUNT) ? c->params[index] : NAN;
}

int fc_param_set(fc_core *c, int index, float value, float *stored)
{
    float v;
    int rc = param_check(index, value, &v);
    if (rc != PARAM_OK) {
        c->error = param_error_text(rc);
        return FC_ERR_PARAM;
    }
    c->error = "";
    set_param_value(c, index, v);
    if (stored != 0)
        *stored = v;
    return FC_OK;
}

uint32_t fc_params_version(const fc_core *c)
{
    return c->params_version;
}

const char *fc_error_text(const fc_core *c)
{
    return c->error != 0 ? c->error : "";
}

const fc_counters *fc_get_counters(const fc_core *c)
{
    return &c->counters;
}

/* -- telemetry ------------------------------------------------------------------------ */
void fc_get_telemetry(const fc_core *c, fc_telemetry *t)
{
    int have = c->have_sensor && c->est.ready;
    float qe[4], cq[4];
    int i;
    t->t_us = c->t_us;
    t->armed = c->armed;
    t->mode = c->mode;
    t->hil_connected = c->have_sensor;
    t->has_estimate = have;
    copy(t->q_NB, c->q_est, 4);
    copy(t->omega_B_rad_s, c->w_est, 3);
    t->has_command = c->flying;
    copy(t->q_NB_cmd, c->cmd_q, 4); /* the q_c of the last tick (gen.q_c is the next one) */
    /* the command rate of the last tick in body components */
    quat_conj(c->cmd_q, cq);
    quat_mul(cq, c->cmd_qb, qe);
    quat_rotate_inv(qe, c->cmd_w, t->omega_B_cmd_rad_s);
    t->thrust_cmd = c->flying ? c->log[L_THRUST_CMD] / c->f_total_max : 0.0f;
    t->has_sensor = c->have_sensor;
    copy(t->accel_B_m_s2, c->last_sensor.accel_B_m_s2, 3);
    copy(t->gyro_B_rad_s, c->last_sensor.gyro_B_rad_s, 3);
    copy(t->mag_B_gauss, c->last_sensor.mag_B_gauss, 3);
    t->abs_pressure_hPa = c->last_sensor.abs_pressure_hPa;
    t->temperature_degC = c->last_sensor.temperature_degC;
    t->pressure_alt_m = c->last_sensor.pressure_alt_m;
    t->has_height = c->h_valid;
    t->height_m = c->h_est;
    t->vz_up_m_s = c->vz_est;
    t->adaptive = c->adaptive;
    if (c->augment) {
        copy(t->theta_hat, c->mrac.theta_hat, 3);
        mrac_lambda_hat(&c->mrac, t->lambda_hat);
        copy(t->tau_d_hat, c->mrac.tau_d_hat, 3);
    } else {
        for (i = 0; i < 3; i++)
            t->theta_hat[i] = t->tau_d_hat[i] = 0.0f;
        copy(t->lambda_hat, c->lambda_D, 3);
    }
    t->landed = !c->flying || (c->h_valid && c->h_est < 0.1f);
    t->mission_current = c->seq.current;
    t->mission_count = c->seq.count;
}

void fc_log_row(const fc_core *c, int64_t *t_us, int64_t *mission_t_us, float *values)
{
    if (t_us != 0)
        *t_us = c->log_t_us;
    if (mission_t_us != 0)
        *mission_t_us = c->log_mission_t_us;
    if (values != 0)
        copy(values, c->log, FC_LOG_N);
}

/* -- the tick ------------------------------------------------------------------------- */
static void idle_row(fc_core *c, int64_t t)
{
    int i;
    c->log_t_us = t;
    c->log_mission_t_us = -1;
    c->log[L_ARMED] = 0.0f;
    c->log[L_ADAPTIVE] = c->adaptive ? 1.0f : 0.0f;
    copy(&c->log[L_EST_Q], c->q_est, 4);
    copy(&c->log[L_EST_W], c->w_est, 3);
    for (i = L_CMD_Q; i < L_BIAS; i++)
        c->log[i] = NAN;
    for (i = 0; i < 4; i++)
        c->log[L_U + i] = 0.0f;
    c->log[L_SAT] = 0.0f;
    copy(&c->log[L_BIAS], c->est.bias, 3);
}

static void estimate(fc_core *c, const fc_sensor *s, const fc_truth *truth)
{
    const float *a = s->accel_B_m_s2, *w = s->gyro_B_rad_s;
    const est_state *est = &c->est;
    if (!isfinite(a[0] + a[1] + a[2] + w[0] + w[1] + w[2]))
        c->counters.bad_sensor_frames += 1;
    else
        est_update(&c->est, s);
    if (c->truth_estimator) {
        int64_t age;
        if (truth != 0) {
            c->last_truth = *truth;
            c->has_truth = 1;
        }
        age = s->t_us - c->last_truth.t_us;
        if (c->has_truth && age >= 0 && age <= FC_TRUTH_STALE_US) {
            const fc_truth *tr = &c->last_truth;
            float q[4], lag = (float)age * 1e-6f;
            copy(q, tr->q_NB, 4);
            if (lag > 0.0f)
                quat_integrate(q, tr->omega_B_rad_s, lag, q);
            quat_positive(q, c->q_est);
            copy(c->w_est, tr->omega_B_rad_s, 3);
            c->h_valid = 1;
            c->h_est = tr->alt_m - c->gnd_alt;
            c->vz_est = -tr->vel_N_m_s[2];
            c->est_ok = 1;
            return;
        }
        c->counters.truth_stale_ticks += 1;
    }
    c->est_ok = est->ready;
    copy(c->q_est, est->q, 4);
    copy(c->w_est, est->omega, 3);
    c->h_valid = est->height_valid;
    c->h_est = est->height_m;
    c->vz_est = est->height_valid ? est->vz_up_m_s : 0.0f;
}

void fc_set_gps(fc_core *c, const fc_gps *gps)
{
    est_gps(&c->est, gps);
}

static void start_flight(fc_core *c, int64_t t)
{
    static const float zero[3] = {0.0f, 0.0f, 0.0f};
    float rpy[3], f[4], w0[4];
    int i;
    c->t_start_us = t;
    c->flying = 1;
    quat_to_euler_zyx(c->q_est, rpy);
    seq_hold(&c->seq, 0.0f, 0.0f, rpy[2], c->h_valid, c->h_est);
    c->ref_version = -1;
    tg_reset(&c->gen, c->q_est, zero);
    bl_reset(&c->law);
    if (c->augment)
        mrac_reset(&c->mrac, c->w_est);
    hgt_reset(&c->height);
    c->adaptive_was = 0;
    for (i = 0; i < 3; i++) {
        c->tau_star[i] = 0.0f;
        c->hedge_B[i] = 0.0f;
    }
    c->thrust_clip = 0;
    c->thrust_star = 0.0f;
    if (c->h_valid && c->h_est > FC_AIRBORNE_HEIGHT_M) {
        for (i = 0; i < 4; i++)
            f[i] = c->hover_f;
        motor_reset_to_thrust(&c->motors, f);
    } else {
        for (i = 0; i < 4; i++)
            w0[i] = c->cfg.design.esc_offset_rad_s;
        motor_reset_to_speed(&c->motors, w0);
    }
}

static void reference(fc_core *c, int64_t mission_t)
{
    seq_state *seq = &c->seq;
    if (mode_eq(c->mode, FC_MODE_MISSION)) {
        int32_t ran[SEQ_MAX_ITEMS], n, i;
        n = seq_step(seq, mission_t, ran, SEQ_MAX_ITEMS);
        for (i = 0; i < n; i++)
            if (seq->items[ran[i]].kind == EV_ADAPTATION)
                fc_set_adaptation(c, seq->items[ran[i]].enabled);
    }
    if ((int64_t)seq->version != c->ref_version) {
        c->ref_version = (int64_t)seq->version;
        quat_from_euler_zyx(seq_roll_ref_rad(seq), seq->pitch_rad, seq->yaw_rad, c->q_r);
    }
}

static void fly(fc_core *c, int64_t t, fc_actuator *out)
{
    static const float zero[3] = {0.0f, 0.0f, 0.0f};
    float dt = c->dt;
    int64_t mission_t = t - c->t_start_us;
    const float *q = c->q_est, *w = c->w_est;
    float q_r[4], hedge_C[3], cmd_q[4], cmd_w[3], cmd_wd[3], tau_b[3], tau_c[3], thrust;
    float omega_tar[4], u[4], ach[4], tau_star[3];
    const fc_offboard *offboard = 0;
    alloc_result res;
    int adaptive = c->adaptive, i;
    mrac_state *mr = &c->mrac;
    reference(c, mission_t);
    copy(q_r, c->q_r, 4);
    if (mode_eq(c->mode, FC_MODE_OFFBOARD)) {
        offboard = c->has_offboard ? &c->offboard : 0;
        if (offboard != 0 && offboard->has_q)
            quat_normalize(offboard->q_NB_sp, q_r);
    }
    adaptive = c->adaptive; /* a mission event may have switched it */
    /* hedge nu_h of the generator (previous tick's unachieved acceleration), C components */
    if (c->tg_hedge) {
        float cq[4], qe[4];
        quat_conj(c->gen.q_c, cq);
        quat_mul(cq, q, qe);
        quat_rotate(qe, c->hedge_B, hedge_C);
    } else {
        hedge_C[0] = hedge_C[1] = hedge_C[2] = 0.0f;
    }
    if (offboard != 0 && !offboard->has_q) {
        /* body-rate set point: the command integrates the rates, no generator dynamics */
        const float *wr = offboard->omega_B_sp_rad_s;
        copy(cmd_q, c->gen.q_c, 4);
        quat_integrate(cmd_q, wr, dt, c->gen.q_c);
        copy(c->gen.omega_c, wr, 3);
        copy(cmd_w, wr, 3);
        copy(cmd_wd, zero, 3);
    } else {
        tg_step(&c->gen, q_r, hedge_C, cmd_q, cmd_w, cmd_wd);
    }
    bl_torque(&c->law, q, w, cmd_q, cmd_w, cmd_wd, tau_b);
    /* MRAC (32) */
    if (c->augment && adaptive) {
        if (!c->adaptive_was)
            mrac_idle(mr, w, c->tau_star);
        mrac_observe(mr, w);
        mrac_control(mr, tau_b, tau_c);
    } else {
        copy(tau_c, tau_b, 3);
    }
    c->adaptive_was = adaptive;
    /* collective thrust */
    if (offboard != 0) {
        thrust = offboard->thrust * c->f_total_max;
    } else if (!c->h_valid) {
        float tc = quat_tilt_cos(q);
        thrust = design_weight_N(&c->cfg.design) / (tc > 0.5f ? tc : 0.5f);
    } else {
        float tilt_cos;
        if (!c->seq.height_valid) {
            c->seq.height_valid = 1;
            c->seq.height_sp_m = c->h_est;
        }
        hgt_observe(&c->height, -c->last_sensor.accel_B_m_s2[2], c->thrust_star);
        tilt_cos = 1.0f - 2.0f * (q[1] * q[1] + q[2] * q[2]);
        thrust = hgt_thrust(&c->height, c->seq.height_sp_m, c->h_est, c->vz_est, tilt_cos,
                            c->thrust_clip);
    }
    /* allocation (13), (22), ESC map */
    alloc_allocate(&c->alloc, tau_c[0], tau_c[1], tau_c[2], thrust, &res);
    if (res.saturation & SAT_THRUST)
        c->thrust_clip = thrust > res.thrust_total_N ? 1 : -1;
    else
        c->thrust_clip = 0;
    esc_rotor_speed(&c->esc, res.thrust_N, omega_tar);
    esc_command(&c->esc, omega_tar, u);
    /* PCH (37): achieved control through the design motor model */
    motor_step(&c->motors, &c->alloc, omega_tar, ach);
    if (c->pch)
        copy(tau_star, ach, 3);
    else
        copy(tau_star, res.tau_N_m, 3);
    copy(c->tau_star, tau_star, 3);
    c->thrust_star = ach[3];
    if (c->augment) {
        if (adaptive)
            mrac_predict(mr, tau_star);
        else
            mrac_idle(mr, w, tau_star);
    }
    if (c->tg_hedge) {
        float lam[3];
        if (c->augment && adaptive)
            mrac_lambda_hat(mr, lam);
        else
            copy(lam, c->lambda_D, 3);
        for (i = 0; i < 3; i++)
            c->hedge_B[i] = lam[i] * (tau_c[i] - ach[i]);
    }
    copy(c->cmd_q, cmd_q, 4);
    copy(c->cmd_w, cmd_w, 3);
    copy(c->cmd_qb, q, 4);
    /* the log row */
    c->log_t_us = t;
    c->log_mission_t_us = mission_t;
    c->log[L_ARMED] = 1.0f;
    c->log[L_ADAPTIVE] = c->adaptive ? 1.0f : 0.0f;
    copy(&c->log[L_EST_Q], q, 4);
    copy(&c->log[L_EST_W], w, 3);
    copy(&c->log[L_CMD_Q], cmd_q, 4);
    copy(&c->log[L_CMD_W], cmd_w, 3);
    copy(&c->log[L_REF_Q], q_r, 4);
    c->log[L_H_SP] = c->seq.height_valid ? c->seq.height_sp_m : NAN;
    c->log[L_H_EST] = c->h_valid ? c->h_est : NAN;
    c->log[L_VZ] = c->vz_est;
    copy(&c->log[L_U], u, 4);
    if (c->augment) {
        copy(&c->log[L_THETA], mr->theta_hat, 3);
        mrac_lambda_hat(mr, &c->log[L_LAMBDA]);
        copy(&c->log[L_TAUD], mr->tau_d_hat, 3);
        copy(&c->log[L_E], mr->e, 3);
    } else {
        copy(&c->log[L_THETA], c->theta_D, 3);
        copy(&c->log[L_LAMBDA], c->lambda_D, 3);
        copy(&c->log[L_TAUD], zero, 3);
        copy(&c->log[L_E], zero, 3);
    }
    copy(&c->log[L_TAU_B], tau_b, 3);
    copy(&c->log[L_TAU_C], tau_c, 3);
    copy(&c->log[L_TAU_SAT], res.tau_N_m, 3);
    copy(&c->log[L_TAU_ACH], ach, 3);
    c->log[L_THRUST_CMD] = res.thrust_total_N;
    c->log[L_THRUST_ACH] = ach[3];
    c->log[L_SAT] = (float)res.saturation;
    copy(&c->log[L_BIAS], c->est.bias, 3);
    /* the answer */
    out->t_us = t;
    for (i = 0; i < FC_N_CONTROLS; i++)
        out->controls[i] = i < 4 ? u[i] : 0.0f;
    out->mode = FC_MODE_FLAG_CUSTOM_MODE_ENABLED | FC_MODE_FLAG_SAFETY_ARMED;
    out->flags = FC_ACTUATOR_FLAG_LOCKSTEP;
}

int fc_step(fc_core *c, const fc_sensor *sensor, const fc_truth *truth, fc_actuator *out)
{
    int64_t t = sensor->t_us;
    int i;
    if (c->have_sensor && t <= c->t_us && !(sensor->fields_updated & FC_FIELDS_RESET)) {
        c->counters.non_increasing_time += 1;
        c->error = "sensor frame does not follow the last one (each tick once, in time order)";
        return FC_ERR_TIME;
    }
    if (c->params_version != c->params_applied)
        params_changed(c);
    c->t_us = t;
    c->have_sensor = 1;
    c->last_sensor = *sensor;
    c->counters.ticks += 1;
    estimate(c, sensor, truth);
    if (!c->armed || !c->est_ok) {
        idle_row(c, t);
        out->t_us = t;
        for (i = 0; i < FC_N_CONTROLS; i++)
            out->controls[i] = 0.0f;
        out->mode = FC_MODE_FLAG_CUSTOM_MODE_ENABLED;
        out->flags = FC_ACTUATOR_FLAG_LOCKSTEP;
        return FC_OK;
    }
    if (!c->flying)
        start_flight(c, t);
    fly(c, t, out);
    return FC_OK;
}

int32_t fc_replay(fc_core *c, const fc_sensor *sensors, const fc_gps *gps,
                  const uint8_t *has_gps, int32_t n, fc_actuator *out, int64_t *log_times,
                  float *log_values)
{
    fc_actuator scratch;
    int32_t k;
    for (k = 0; k < n; k++) {
        if (gps != 0 && has_gps != 0 && has_gps[k])
            fc_set_gps(c, gps + k);
        if (fc_step(c, sensors + k, 0, out != 0 ? out + k : &scratch) != FC_OK)
            return k;
        if (log_times != 0 || log_values != 0)
            fc_log_row(c, log_times != 0 ? log_times + 2 * k : 0,
                       log_times != 0 ? log_times + 2 * k + 1 : 0,
                       log_values != 0 ? log_values + (int64_t)k * FC_LOG_N : 0);
    }
    return n;
}
