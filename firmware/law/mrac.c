/* MRAC augmentation (30)-(43), derived form: see mrac.h (mirrors controller/law/mrac.py). */
#include "mrac.h"

#include <math.h>

float mrac_smelt_petal(const float theta[3])
{
    float t1 = theta[0], t2 = theta[1], t3 = theta[2];
    return t1 * t2 * t3 + t1 + t2 + t3;
}

void mrac_smelt_petal_normal(const float theta[3], float n[3])
{
    float t1 = theta[0], t2 = theta[1], t3 = theta[2];
    float gx = 1.0f + t2 * t3, gy = 1.0f + t1 * t3, gz = 1.0f + t1 * t2;
    float m = sqrtf(gx * gx + gy * gy + gz * gz);
    n[0] = gx / m;
    n[1] = gy / m;
    n[2] = gz / m;
}

void mrac_regressor(const float omega[3], float phi[3])
{
    phi[0] = -omega[1] * omega[2];
    phi[1] = -omega[0] * omega[2];
    phi[2] = -omega[0] * omega[1];
}

static float clipf(float v, float lo, float hi)
{
    return v < lo ? lo : v > hi ? hi : v;
}

int mrac_init(mrac_state *s, const float inertia_kg_m2[3], const mrac_gains *g, float dt_s)
{
    static const float zero[3] = {0.0f, 0.0f, 0.0f};
    float jx = inertia_kg_m2[0], jy = inertia_kg_m2[1], jz = inertia_kg_m2[2];
    int i;
    if (!(g->k_e > 0.0f))
        return 0;
    if (!(0.0f < g->ell_min && g->ell_min < 1.0f && 1.0f <= g->ell_max))
        return 0;
    if (!(0.0f < g->theta_max && g->theta_max < 1.0f))
        return 0;
    s->dt = dt_s;
    for (i = 0; i < 3; i++) {
        s->j_d[i] = inertia_kg_m2[i];
        s->lambda_d[i] = 1.0f / inertia_kg_m2[i];
    }
    s->theta_D[0] = (jz - jy) / jx;
    s->theta_D[1] = (jx - jz) / jy;
    s->theta_D[2] = (jy - jx) / jz;
    for (i = 0; i < 3; i++) {
        s->theta_hat[i] = 0.0f;
        s->ell[i] = 1.0f;
        s->tau_d_hat[i] = 0.0f;
    }
    mrac_set_gains(s, g);
    mrac_reset(s, zero);
    return 1;
}

void mrac_set_gains(mrac_state *s, const mrac_gains *g)
{
    float tm = g->theta_max;
    int i;
    s->g = *g;
    proj_box_init(&s->box_theta, -tm, tm, g->eps);
    proj_box_init(&s->box_ell, g->ell_min, g->ell_max, g->eps);
    proj_box_init(&s->box_tau, -g->tau_d_max, g->tau_d_max, g->eps);
    for (i = 0; i < 3; i++) {
        s->theta_d[i] = clipf(s->theta_D[i], -tm, tm);
        s->theta_hat[i] = clipf(s->theta_hat[i], -tm, tm);
        s->ell[i] = clipf(s->ell[i], g->ell_min, g->ell_max);
        s->tau_d_hat[i] = clipf(s->tau_d_hat[i], -g->tau_d_max, g->tau_d_max);
    }
}

void mrac_reset(mrac_state *s, const float omega[3])
{
    int i;
    for (i = 0; i < 3; i++) {
        s->theta_hat[i] = s->theta_d[i];
        s->ell[i] = 1.0f;
        s->tau_d_hat[i] = 0.0f;
        s->omega_m[i] = omega[i];
        s->e[i] = 0.0f;
        s->phi[i] = 0.0f;
        s->tau_star_prev[i] = 0.0f;
    }
    s->tau_star_prev_valid = 0;
}

void mrac_lambda_hat(const mrac_state *s, float out[3])
{
    out[0] = s->ell[0] * s->lambda_d[0];
    out[1] = s->ell[1] * s->lambda_d[1];
    out[2] = s->ell[2] * s->lambda_d[2];
}

void mrac_idle(mrac_state *s, const float omega[3], const float tau_star[3])
{
    int i;
    for (i = 0; i < 3; i++) {
        s->omega_m[i] = omega[i];
        s->e[i] = 0.0f;
        s->tau_star_prev[i] = tau_star[i];
    }
    s->tau_star_prev_valid = 1;
}

/* theta + dt Proj(theta, rate) clipped to [lo, hi], the projection of projection.h inline */
static float step_box(float theta, float rate, const proj_box_terms *b, float dt, float lo,
                      float hi)
{
    float d = theta - b->c;
    float f = (b->one_eps * d * d - b->r2) / b->eps_r2;
    if (f > 0.0f && rate * d > 0.0f)
        rate = f < 1.0f ? rate * (1.0f - f) : 0.0f;
    return clipf(theta + dt * rate, lo, hi);
}

void mrac_observe(mrac_state *s, const float omega[3])
{
    const mrac_gains *g = &s->g;
    float dt = s->dt;
    float wx = omega[0], wy = omega[1], wz = omega[2];
    float ex = s->omega_m[0] - wx, ey = s->omega_m[1] - wy, ez = s->omega_m[2] - wz;
    float en, t1, t2, t3, f_val, gx, gy, gz, gn, kfn, nvec[3], sth, tmax;
    int i;
    s->e[0] = ex;
    s->e[1] = ey;
    s->e[2] = ez;
    en = sqrtf(ex * ex + ey * ey + ez * ez);
    s->phi[0] = -wy * wz;
    s->phi[1] = -wx * wz;
    s->phi[2] = -wx * wy;
    /* Theta with the smelt-petal pull (43) */
    t1 = s->theta_hat[0];
    t2 = s->theta_hat[1];
    t3 = s->theta_hat[2];
    f_val = t1 * t2 * t3 + t1 + t2 + t3;
    gx = 1.0f + t2 * t3;
    gy = 1.0f + t1 * t3;
    gz = 1.0f + t1 * t2;
    gn = sqrtf(gx * gx + gy * gy + gz * gz);
    kfn = g->k_f * f_val / gn;
    nvec[0] = gx * kfn;
    nvec[1] = gy * kfn;
    nvec[2] = gz * kfn;
    sth = g->sigma_theta * en;
    tmax = g->theta_max;
    for (i = 0; i < 3; i++) {
        float ti = s->theta_hat[i];
        float rate = -g->gamma_theta * (s->phi[i] * s->e[i] + sth * (ti - s->theta_d[i]) + nvec[i]);
        s->theta_hat[i] = step_box(ti, rate, &s->box_theta, dt, -tmax, tmax);
    }
    /* Lambda through l, with the hedged control that produced this w */
    if (s->tau_star_prev_valid) {
        float sl = g->sigma_ell * en;
        for (i = 0; i < 3; i++) {
            float li = s->ell[i];
            float rate =
                -g->gamma_ell * (s->lambda_d[i] * s->tau_star_prev[i] * s->e[i] + sl * (li - 1.0f));
            s->ell[i] = step_box(li, rate, &s->box_ell, dt, g->ell_min, g->ell_max);
        }
    }
    /* tau_d */
    if (g->tau_d_max > 0.0f) {
        float st = g->sigma_tau * en, dmax = g->tau_d_max;
        for (i = 0; i < 3; i++) {
            float di = s->tau_d_hat[i];
            float rate = -g->gamma_tau * (s->e[i] + st * di);
            s->tau_d_hat[i] = step_box(di, rate, &s->box_tau, dt, -dmax, dmax);
        }
    }
}

void mrac_control(const mrac_state *s, const float tau_b[3], float tau_c[3])
{
    int i;
    for (i = 0; i < 3; i++)
        tau_c[i] = (tau_b[i] - s->j_d[i] * ((s->theta_hat[i] - s->theta_d[i]) * s->phi[i]
                                            + s->tau_d_hat[i])) / s->ell[i];
}

void mrac_predict(mrac_state *s, const float tau_star[3])
{
    float dt = s->dt, ke = s->g.k_e;
    int i;
    for (i = 0; i < 3; i++) {
        s->omega_m[i] += dt * (-ke * s->e[i] + s->theta_hat[i] * s->phi[i]
                               + s->ell[i] * s->lambda_d[i] * tau_star[i] + s->tau_d_hat[i]);
        s->tau_star_prev[i] = tau_star[i];
    }
    s->tau_star_prev_valid = 1;
}
