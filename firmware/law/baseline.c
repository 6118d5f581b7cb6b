/* Baseline law (24), derived form: see baseline.h (mirrors controller/law/baseline.py). */
#include "baseline.h"

int bl_init(bl_state *s, const float inertia_kg_m2[3], float k_q, float k_w,
            const quat_switch *sw)
{
    int i;
    if (!(k_q >= 0.0f) || !(k_w >= 0.0f))
        return 0;
    for (i = 0; i < 3; i++) {
        s->j[i] = inertia_kg_m2[i];
        s->log_e[i] = s->omega_bc[i] = s->nu[i] = 0.0f;
    }
    s->k_q = k_q;
    s->k_w = k_w;
    if (sw != 0)
        s->sw = *sw;
    else
        quat_switch_init(&s->sw, 0, 0.0f);
    return 1;
}

void bl_reset(bl_state *s)
{
    quat_switch_reset(&s->sw);
}

void bl_torque(bl_state *s, const float q[4], const float omega_B[3], const float q_c[4],
               const float omega_c_C[3], const float omega_c_dot_C[3], float tau_b[3])
{
    float cb[10], qe[4], l[3];
    float wx = omega_B[0], wy = omega_B[1], wz = omega_B[2];
    float bcx, bcy, bcz, adx, ady, adz, ox, oy, oz, nx, ny, nz, hx, hy, hz;
    float kq = s->k_q, kw = s->k_w, jx = s->j[0], jy = s->j[1], jz = s->j[2];
    /* (14) q_e = conj(q_c) (x) q; R_BC w_C and R_BC dw_C */
    quat_command_in_body(q, q_c, omega_c_C, omega_c_dot_C, cb);
    qe[0] = cb[0];
    qe[1] = cb[1];
    qe[2] = cb[2];
    qe[3] = cb[3];
    bcx = cb[4];
    bcy = cb[5];
    bcz = cb[6];
    adx = cb[7];
    ady = cb[8];
    adz = cb[9];
    quat_switch_apply(&s->sw, qe, qe);
    quat_log_v(qe, l);
    /* (16) w_BC = w - R_BC w_C */
    ox = wx - bcx;
    oy = wy - bcy;
    oz = wz - bcz;
    /* nu = R_BC dw_C - w x (R_BC w_C) - k_q log_v q_e+ - k_w w_BC  (errata note 3) */
    nx = adx - (wy * bcz - wz * bcy) - kq * l[0] - kw * ox;
    ny = ady - (wz * bcx - wx * bcz) - kq * l[1] - kw * oy;
    nz = adz - (wx * bcy - wy * bcx) - kq * l[2] - kw * oz;
    s->log_e[0] = l[0];
    s->log_e[1] = l[1];
    s->log_e[2] = l[2];
    s->omega_bc[0] = ox;
    s->omega_bc[1] = oy;
    s->omega_bc[2] = oz;
    s->nu[0] = nx;
    s->nu[1] = ny;
    s->nu[2] = nz;
    /* tau_b = w x J_D w + J_D nu */
    hx = jx * wx;
    hy = jy * wy;
    hz = jz * wz;
    tau_b[0] = (wy * hz - wz * hy) + jx * nx;
    tau_b[1] = (wz * hx - wx * hz) + jy * ny;
    tau_b[2] = (wx * hy - wy * hx) + jz * nz;
}
