/* C unit tests of the law, beside it: analytic cases of each module (the same cases as the
 * Python law's tests where they apply, with float32 tolerances). Exit status 0 when all pass;
 * each failure prints file:line and the expression. Run by `make -C firmware test`. */
#include <math.h>
#include <stdio.h>

#include "flight_core.h"
#include "test_grid.h"

static int failures, checks;

#define CHECK(cond)                                                                       \
    do {                                                                                  \
        checks++;                                                                         \
        if (!(cond)) {                                                                    \
            failures++;                                                                   \
            printf("%s:%d: FAILED %s\n", __FILE__, __LINE__, #cond);                      \
        }                                                                                 \
    } while (0)
#define NEAR(a, b, tol) CHECK(fabsf((a) - (b)) <= (tol))

static float norm3(const float v[3])
{
    return sqrtf(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
}

static void test_quat(void)
{
    static const float axis[3] = {0.36f, -0.48f, 0.8f};
    float q[4], l[3], e[4], c[4], qc[4], qe[4], out[10], a[3] = {0.5f, -0.4f, 0.3f};
    float angle;
    int i;
    /* log_v of the identity and of its antipode is exactly zero */
    const float id[4] = {1, 0, 0, 0}, mid[4] = {-1, 0, 0, 0};
    quat_log_v(id, l);
    CHECK(l[0] == 0.0f && l[1] == 0.0f && l[2] == 0.0f);
    quat_log_v(mid, l);
    CHECK(l[0] == 0.0f && l[1] == 0.0f && l[2] == 0.0f);
    /* tiny rotations: |log_v| = angle/2 to float precision, along the axis (series 46) */
    for (angle = 1e-8f; angle < 1e-2f; angle *= 10.0f) {
        quat_from_axis_angle(axis, angle, q);
        quat_log_v(q, l);
        NEAR(norm3(l) / (0.5f * angle), 1.0f, 3e-7f);
        for (i = 0; i < 3; i++)
            NEAR(l[i] / norm3(l), axis[i], 3e-7f);
    }
    /* near pi: atan2 keeps the angle */
    angle = 3.14159265f - 1e-3f;
    quat_from_axis_angle(axis, angle, q);
    quat_log_v(q, l);
    NEAR(norm3(l), 0.5f * angle, 4e-7f);
    /* exp_v inverts log_v */
    quat_from_euler_zyx(0.3f, -1.1f, 2.0f, q);
    quat_positive(q, q);
    quat_log_v(q, l);
    quat_exp_v(l, e);
    for (i = 0; i < 4; i++)
        NEAR(e[i], q[i], 3e-7f);
    /* command_in_body: the error quaternion (14) and R_BC a = rho(q_e)^T a */
    quat_from_euler_zyx(0.2f, 0.1f, -0.4f, qc);
    quat_conj(qc, c);
    quat_mul(c, q, qe);
    quat_command_in_body(q, qc, a, a, out);
    for (i = 0; i < 4; i++)
        NEAR(out[i], qe[i], 3e-7f);
    quat_rotate_inv(qe, a, l);
    for (i = 0; i < 3; i++)
        NEAR(out[4 + i], l[i], 5e-7f);
}

static void test_switch(void)
{
    quat_switch s;
    float q[4], nq[4], out[4], out2[4];
    int i;
    CHECK(!quat_switch_init(&s, 1, 1.0f));
    CHECK(quat_switch_init(&s, 1, 0.2f));
    /* a flip of the representation changes nothing */
    quat_from_euler_zyx(2.8f, 0.0f, 0.0f, q); /* q0 ~ 0.17 */
    quat_switch_apply(&s, q, out);
    for (i = 0; i < 4; i++)
        nq[i] = -q[i];
    quat_switch_apply(&s, nq, out2);
    for (i = 0; i < 4; i++)
        CHECK(out[i] == out2[i]);
    /* passing q0 = 0 does not switch until -delta */
    quat_from_euler_zyx(3.3f, 0.0f, 0.0f, q); /* q0 ~ -0.08 */
    quat_switch_apply(&s, q, out);
    CHECK(out[0] < 0.0f && s.h > 0.0f);
    quat_from_euler_zyx(3.7f, 0.0f, 0.0f, q); /* q0 ~ -0.28 < -0.2 */
    quat_switch_apply(&s, q, out);
    CHECK(out[0] > 0.0f && s.h < 0.0f);
}

static void test_mrac_pieces(void)
{
    static const float inertias[4][3] = {
        {6.5e-3f, 6.5e-3f, 1.2e-2f}, {3.9e-3f, 3.9e-3f, 7.2e-3f}, {1e-2f, 2e-2f, 2.5e-2f},
        {0.3f, 0.4f, 0.5f}};
    float th[3], n[3], t1[3], t2[3];
    int i, k;
    for (k = 0; k < 4; k++) {
        design_theta_of_inertia(inertias[k], th);
        NEAR(mrac_smelt_petal(th), 0.0f, 1e-6f); /* (40): F = 0 for every diagonal J */
        mrac_smelt_petal_normal(th, n);
        NEAR(norm3(n), 1.0f, 1e-6f);
        /* n is the gradient direction: F(th + h n) - F(th - h n) = 2 h |grad F| */
        for (i = 0; i < 3; i++) {
            t1[i] = th[i] + 1e-3f * n[i];
            t2[i] = th[i] - 1e-3f * n[i];
        }
        CHECK(mrac_smelt_petal(t1) - mrac_smelt_petal(t2) > 0.0f);
    }
    /* projection: inside the inner set nothing changes; it never leaves the box */
    NEAR(proj_scalar(0.1f, 5.0f, -1.0f, 1.0f, 0.1f), 5.0f, 0.0f);
    CHECK(proj_scalar(0.999f, 5.0f, -1.0f, 1.0f, 0.1f) < 5.0f * 0.1f);
    NEAR(proj_scalar(0.999f, -5.0f, -1.0f, 1.0f, 0.1f), -5.0f, 0.0f); /* inward: untouched */
    NEAR(proj_euler_box(0.99f, 1e6f, 1.0f, -1.0f, 1.0f, 0.1f), 1.0f, 0.0f);
}

static void test_allocation(void)
{
    design_params d;
    rotor_geometry g;
    alloc_state a;
    alloc_result r;
    float f[4], w[4];
    int i;
    design_defaults(&d);
    CHECK(design_check(&d, 0) == 0);
    CHECK(design_geometry(GEOM_PAPER, d.arm_length_m, &g));
    CHECK(alloc_from_design(&a, &d, &g));
    /* inside the limits the allocation inverts M (13) */
    alloc_allocate(&a, 0.05f, -0.03f, 0.01f, 8.0f, &r);
    CHECK(r.saturation == 0);
    alloc_wrench(&a, r.thrust_N, w);
    NEAR(w[0], 0.05f, 1e-6f);
    NEAR(w[1], -0.03f, 1e-6f);
    NEAR(w[2], 0.01f, 1e-6f);
    NEAR(w[3], 8.0f, 1e-5f);
    /* too much roll: scaled with its direction kept, never outside the rotor limits */
    alloc_allocate(&a, 3.0f, 1.0f, 0.0f, 8.0f, &r);
    CHECK(r.saturation & SAT_ROLL_PITCH);
    NEAR(r.tau_N_m[0] / r.tau_N_m[1], 3.0f, 1e-5f);
    for (i = 0; i < 4; i++)
        CHECK(r.thrust_N[i] >= a.fmin[i] && r.thrust_N[i] <= a.fmax[i]);
    /* yaw is given up first: full roll/pitch and thrust, yaw reduced */
    alloc_allocate(&a, 0.3f, 0.0f, 0.5f, 8.0f, &r);
    CHECK(r.saturation == SAT_YAW);
    NEAR(r.tau_N_m[0], 0.3f, 1e-6f);
    CHECK(r.tau_N_m[2] < 0.5f);
    alloc_unsaturated(&a, 0.0f, 0.0f, 0.0f, 4.0f, f);
    for (i = 0; i < 4; i++)
        NEAR(f[i], 1.0f, 1e-6f);
}

static void test_sequencer_events(void)
{
    seq_state s;
    fc_event ev = {EV_ROLL_PULSES, 1000000, 0, 0, 0, 0.35f, 350000, 3, 1000000, 1, 0, 0};
    fc_event back;
    ev_item it;
    int32_t ran[4], reached[8];
    seq_init(&s);
    CHECK(seq_load(&s, &ev, 1, 0) == SEQ_OK);
    seq_step(&s, 999999, ran, 4);
    CHECK(seq_roll_ref_rad(&s) == 0.0f);
    CHECK(seq_step(&s, 1000000, ran, 4) == 1 && ran[0] == 0);
    CHECK(seq_roll_ref_rad(&s) == 0.35f);
    seq_step(&s, 1349999, ran, 4);
    CHECK(seq_roll_ref_rad(&s) == 0.35f);
    seq_step(&s, 1350000, ran, 4);
    CHECK(seq_roll_ref_rad(&s) == 0.0f);
    seq_step(&s, 2350000, ran, 4); /* the second pulse: alternating sign */
    CHECK(seq_roll_ref_rad(&s) == -0.35f);
    seq_step(&s, 3700000, ran, 4); /* the third pulse, + again */
    CHECK(seq_roll_ref_rad(&s) == 0.35f && !seq_done(&s));
    seq_step(&s, 4050000, ran, 4); /* its end ends the train */
    CHECK(seq_roll_ref_rad(&s) == 0.0f && seq_done(&s));
    CHECK(seq_pop_reached(&s, reached, 8) == 1 && reached[0] == 0);
    CHECK(seq_pop_reached(&s, reached, 8) == 0);
    /* mission items round trip; a foreign command is refused */
    CHECK(ev_encode(&ev, &it) == EV_OK && it.command == EV_MAV_CMD_USER_2);
    CHECK(ev_decode(&it, &back) == EV_OK);
    CHECK(back.kind == EV_ROLL_PULSES && back.t_us == ev.t_us && back.width_us == 350000
          && back.gap_us == 1000000 && back.count == 3 && back.alternate == 1);
    NEAR(back.amplitude_rad, 0.35f, 1e-7f);
    it.command = 16;
    CHECK(ev_decode(&it, &back) == EV_ERR_COMMAND);
    it.command = EV_MAV_CMD_USER_2;
    it.param3 = 0.0f;
    CHECK(ev_decode(&it, &back) == EV_ERR_PULSES);
    it.param3 = NAN;
    CHECK(ev_decode(&it, &back) == EV_ERR_NOT_FINITE);
}

static void test_params(void)
{
    float v;
    CHECK(param_index("att_kq") == P_ATT_KQ);
    CHECK(param_index("ATT_KQ") == P_ATT_KQ);
    CHECK(param_index("ATT_K") == -1);
    CHECK(param_index_n("MRAC_PROJ_EPSXXXX", 13) == P_MRAC_PROJ_EPS);
    CHECK(param_check(P_ATT_KQ, 20001.0f, &v) == PARAM_ERR_RANGE);
    CHECK(param_check(P_ADAPTIVE, 0.5f, &v) == PARAM_ERR_NOT_WHOLE);
    CHECK(param_check(P_ATT_KQ, NAN, &v) == PARAM_ERR_NOT_FINITE);
    CHECK(param_check(P_ATT_KQ, 150.0f, &v) == PARAM_OK && v == 150.0f);
}

static fc_core core;

static void test_flight_core(void)
{
    fc_config cfg;
    fc_sensor s = {1000, {0.0f, 0.0f, -9.80665f}, {0, 0, 0}, {0.21f, 0.01f, 0.43f},
                   955.0f, 0.0f, 0.0f, 20.0f, FC_FIELDS_IMU | FC_FIELDS_BARO | FC_FIELDS_MAG};
    fc_actuator act;
    fc_telemetry t;
    int k, i;
    fc_config_defaults(&cfg);
    cfg.design.mass_kg = 0.0f;
    CHECK(fc_init(&core, &cfg) == FC_ERR_DESIGN);
    fc_config_defaults(&cfg);
    CHECK(fc_init(&core, &cfg) == FC_OK);
    /* disarmed: zero controls, no armed bit */
    CHECK(fc_step(&core, &s, 0, &act) == FC_OK);
    CHECK(act.t_us == 1000 && act.mode == FC_MODE_FLAG_CUSTOM_MODE_ENABLED);
    for (i = 0; i < FC_N_CONTROLS; i++)
        CHECK(act.controls[i] == 0.0f);
    /* the same time again is refused and counted */
    CHECK(fc_step(&core, &s, 0, &act) == FC_ERR_TIME);
    CHECK(fc_get_counters(&core)->non_increasing_time == 1);
    /* armed, level and still: hover thrust on every rotor (the height held) */
    CHECK(fc_arm(&core) == FC_OK);
    for (k = 0; k < 500; k++) {
        s.t_us += 1000;
        s.fields_updated = FC_FIELDS_IMU | (k % 20 == 0 ? FC_FIELDS_BARO : 0u);
        CHECK(fc_step(&core, &s, 0, &act) == FC_OK);
    }
    CHECK(act.mode == (FC_MODE_FLAG_CUSTOM_MODE_ENABLED | FC_MODE_FLAG_SAFETY_ARMED));
    {
        /* u of the hover thrust m g / 4 through the ESC map */
        float w = sqrtf(0.8f * 9.80665f / 4.0f / 5.57e-6f), u = (w - 100.0f) / 738.0f;
        for (i = 0; i < 4; i++)
            NEAR(act.controls[i], u, 2e-3f);
    }
    fc_get_telemetry(&core, &t);
    CHECK(t.armed && t.has_estimate && t.has_command && !t.adaptive);
    /* a non-finite IMU sample is counted and skipped: the answer stays finite */
    s.t_us += 1000;
    s.gyro_B_rad_s[0] = NAN;
    CHECK(fc_step(&core, &s, 0, &act) == FC_OK);
    CHECK(fc_get_counters(&core)->bad_sensor_frames == 1);
    for (i = 0; i < 4; i++)
        CHECK(isfinite(act.controls[i]) && act.controls[i] >= 0.0f && act.controls[i] <= 1.0f);
    s.gyro_B_rad_s[0] = 0.0f;
    /* parameters: range-checked, applied before the next tick */
    CHECK(fc_param_set(&core, P_ATT_KQ, -1.0f, 0) == FC_ERR_PARAM);
    CHECK(fc_param_set(&core, P_ADAPTIVE, 1.0f, 0) == FC_OK);
    s.t_us += 1000;
    CHECK(fc_step(&core, &s, 0, &act) == FC_OK);
    fc_get_telemetry(&core, &t);
    CHECK(t.adaptive);
}

static void report(const char *what, int i, int bad)
{
    printf("%s: case %d FAILED (bits %d: 1 V increased, 2 unwound, 4 no convergence)\n", what,
           i, bad);
}

int main(void)
{
    test_quat();
    test_switch();
    test_mrac_pieces();
    test_allocation();
    test_sequencer_events();
    test_params();
    test_flight_core();
    test_grid(&checks, &failures, report);
    printf("law tests: %d checks, %d failed\n", checks, failures);
    return failures != 0;
}
