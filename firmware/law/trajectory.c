/* Trajectory generator (20): see trajectory.h (mirrors controller/law/trajectory.py). */
#include "trajectory.h"

#include <math.h>

int tg_set_gains(tg_state *s, float omega0_rad_s, float damping)
{
    if (!(omega0_rad_s > 0.0f) || !(damping > 0.0f))
        return 0;
    s->k_q = 2.0f * omega0_rad_s * omega0_rad_s;
    s->k_w = 2.0f * damping * omega0_rad_s;
    return 1;
}

int tg_init(tg_state *s, float omega0_rad_s, float damping, float dt_s, const quat_switch *sw)
{
    if (!(dt_s > 0.0f) || !tg_set_gains(s, omega0_rad_s, damping))
        return 0;
    s->dt = dt_s;
    if (sw != 0)
        s->sw = *sw;
    else
        quat_switch_init(&s->sw, 0, 0.0f);
    s->q_c[0] = 1.0f;
    s->q_c[1] = s->q_c[2] = s->q_c[3] = 0.0f;
    s->omega_c[0] = s->omega_c[1] = s->omega_c[2] = 0.0f;
    return 1;
}

void tg_reset(tg_state *s, const float q_c[4], const float omega_c_rad_s[3])
{
    quat_positive(q_c, s->q_c);
    s->omega_c[0] = omega_c_rad_s[0];
    s->omega_c[1] = omega_c_rad_s[1];
    s->omega_c[2] = omega_c_rad_s[2];
    quat_switch_reset(&s->sw);
}

void tg_acceleration(tg_state *s, const float q_r[4], const float q_c[4],
                     const float omega_c[3], float out[3])
{
    float rw = q_r[0], rx = q_r[1], ry = q_r[2], rz = q_r[3];
    float cw = q_c[0], cx = q_c[1], cy = q_c[2], cz = q_c[3];
    float e[4], l[3];
    /* conj(q_r) (x) q_c */
    e[0] = rw * cw + rx * cx + ry * cy + rz * cz;
    e[1] = rw * cx - rx * cw - ry * cz + rz * cy;
    e[2] = rw * cy + rx * cz - ry * cw - rz * cx;
    e[3] = rw * cz - rx * cy + ry * cx - rz * cw;
    quat_switch_apply(&s->sw, e, e);
    quat_log_v(e, l);
    out[0] = -s->k_q * l[0] - s->k_w * omega_c[0];
    out[1] = -s->k_q * l[1] - s->k_w * omega_c[1];
    out[2] = -s->k_q * l[2] - s->k_w * omega_c[2];
}

void tg_step(tg_state *s, const float q_r[4], const float hedge_C[3], float q_c[4],
             float omega_c[3], float omega_c_dot[3])
{
    float wx = s->omega_c[0], wy = s->omega_c[1], wz = s->omega_c[2];
    float u[3], nx, ny, nz, h, vx, vy, vz, nw, nqx, nqy, nqz, n;
    float dt = s->dt;
    int i;
    tg_acceleration(s, q_r, s->q_c, s->omega_c, u);
    for (i = 0; i < 4; i++)
        q_c[i] = s->q_c[i];
    omega_c[0] = wx;
    omega_c[1] = wy;
    omega_c[2] = wz;
    omega_c_dot[0] = u[0];
    omega_c_dot[1] = u[1];
    omega_c_dot[2] = u[2];
    /* the state integrates u_c - nu_h; the feed-forward stays the unhedged u_c */
    if (hedge_C != 0) {
        u[0] -= hedge_C[0];
        u[1] -= hedge_C[1];
        u[2] -= hedge_C[2];
    }
    nx = wx + dt * u[0];
    ny = wy + dt * u[1];
    nz = wz + dt * u[2];
    s->omega_c[0] = nx;
    s->omega_c[1] = ny;
    s->omega_c[2] = nz;
    /* q_c (x) exp_v(w_mean dt / 2) */
    h = 0.25f * dt;
    vx = (wx + nx) * h;
    vy = (wy + ny) * h;
    vz = (wz + nz) * h;
    {
        float v[3] = {vx, vy, vz}, e[4], p[4];
        quat_exp_v(v, e);
        quat_mul(q_c, e, p);
        nw = p[0];
        nqx = p[1];
        nqy = p[2];
        nqz = p[3];
    }
    n = 1.0f / sqrtf(nw * nw + nqx * nqx + nqy * nqy + nqz * nqz);
    s->q_c[0] = nw * n;
    s->q_c[1] = nqx * n;
    s->q_c[2] = nqy * n;
    s->q_c[3] = nqz * n;
}
