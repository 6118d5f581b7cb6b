/* Prioritized allocation (13), (22) and the ESC map: see allocation.h (mirrors
 * controller/law/allocation.py). */
#include "allocation.h"

#include <math.h>

void alloc_mixer_matrix(const rotor_geometry *g, float moment_coefficient_m, float m[4][4])
{
    int i;
    for (i = 0; i < 4; i++) {
        m[0][i] = -g->y_m[i];
        m[1][i] = g->x_m[i];
        m[2][i] = moment_coefficient_m * g->yaw_sign[i];
        m[3][i] = 1.0f;
    }
}

/* Gauss-Jordan with partial pivoting; 0 if singular (|pivot| relative below 1e-6). */
static int invert4(const float m[4][4], float inv[4][4])
{
    float a[4][8];
    int i, j, k;
    float scale = 0.0f;
    for (i = 0; i < 4; i++)
        for (j = 0; j < 4; j++) {
            a[i][j] = m[i][j];
            a[i][j + 4] = i == j ? 1.0f : 0.0f;
            if (fabsf(m[i][j]) > scale)
                scale = fabsf(m[i][j]);
        }
    for (k = 0; k < 4; k++) {
        int p = k;
        float piv;
        for (i = k + 1; i < 4; i++)
            if (fabsf(a[i][k]) > fabsf(a[p][k]))
                p = i;
        if (!(fabsf(a[p][k]) > 1e-6f * scale))
            return 0;
        if (p != k)
            for (j = 0; j < 8; j++) {
                float t = a[k][j];
                a[k][j] = a[p][j];
                a[p][j] = t;
            }
        piv = a[k][k];
        for (j = 0; j < 8; j++)
            a[k][j] /= piv;
        for (i = 0; i < 4; i++)
            if (i != k) {
                float f = a[i][k];
                for (j = 0; j < 8; j++)
                    a[i][j] -= f * a[k][j];
            }
    }
    for (i = 0; i < 4; i++)
        for (j = 0; j < 4; j++)
            inv[i][j] = a[i][j + 4];
    return 1;
}

int alloc_init(alloc_state *a, const rotor_geometry *g, float moment_coefficient_m,
               const float thrust_min_N[4], const float thrust_max_N[4])
{
    float minv[4][4];
    int i, j;
    for (i = 0; i < 4; i++)
        if (!(0.0f <= thrust_min_N[i] && thrust_min_N[i] < thrust_max_N[i]))
            return 0;
    alloc_mixer_matrix(g, moment_coefficient_m, a->M);
    if (!invert4(a->M, minv))
        return 0;
    for (i = 0; i < 4; i++) {
        a->mx[i] = minv[i][0];
        a->my[i] = minv[i][1];
        a->mz[i] = minv[i][2];
        a->mf[i] = minv[i][3];
        if (!(a->mf[i] > 0.0f))
            return 0;
    }
    for (i = 0; i < 4; i++) {
        a->fmin[i] = thrust_min_N[i];
        a->fmax[i] = thrust_max_N[i];
        a->lo[i] = thrust_min_N[i] / a->mf[i];
        a->hi[i] = thrust_max_N[i] / a->mf[i];
    }
    a->span = a->hi[0] - a->lo[0];
    for (i = 0; i < 4; i++)
        for (j = 0; j < 4; j++)
            if (a->hi[j] - a->lo[i] < a->span)
                a->span = a->hi[j] - a->lo[i];
    return 1;
}

int alloc_from_design(alloc_state *a, const design_params *d, const rotor_geometry *g)
{
    float fmin = design_thrust_min_N(d), fmax = design_thrust_max_N(d);
    float lo[4], hi[4];
    int i;
    for (i = 0; i < 4; i++) {
        lo[i] = fmin;
        hi[i] = fmax;
    }
    return alloc_init(a, g, d->moment_coefficient_m, lo, hi);
}

void alloc_wrench(const alloc_state *a, const float f[4], float out[4])
{
    int r;
    for (r = 0; r < 3; r++)
        out[r] = a->M[r][0] * f[0] + a->M[r][1] * f[1] + a->M[r][2] * f[2] + a->M[r][3] * f[3];
    out[3] = f[0] + f[1] + f[2] + f[3];
}

void alloc_unsaturated(const alloc_state *a, float tau_x, float tau_y, float tau_z,
                       float thrust, float f[4])
{
    int i;
    for (i = 0; i < 4; i++)
        f[i] = a->mx[i] * tau_x + a->my[i] * tau_y + a->mz[i] * tau_z + a->mf[i] * thrust;
}

static float max4(const float v[4])
{
    float m = v[0];
    int i;
    for (i = 1; i < 4; i++)
        if (v[i] > m)
            m = v[i];
    return m;
}

static float min4(const float v[4])
{
    float m = v[0];
    int i;
    for (i = 1; i < 4; i++)
        if (v[i] < m)
            m = v[i];
    return m;
}

void alloc_allocate(const alloc_state *a, float tau_x, float tau_y, float tau_z, float thrust,
                    alloc_result *r)
{
    float u[4], av[4], b[4], lo_m[4], hi_m[4], f_lo, f_hi;
    int sat = 0, i, j;
    /* 1. roll/pitch part, in units of F per rotor: a_i = u_i / m_F,i */
    for (i = 0; i < 4; i++) {
        u[i] = a->mx[i] * tau_x + a->my[i] * tau_y;
        av[i] = u[i] / a->mf[i];
    }
    if (!(max4(av) - min4(av) < a->span)) { /* (or NaN) */
        /* k (a_j - a_i) <= hi_j - lo_i for every pair with a_j > a_i */
        float k = 1.0f;
        for (i = 0; i < 4; i++)
            for (j = 0; j < 4; j++) {
                float d = av[j] - av[i];
                if (d > 0.0f) {
                    float kk = (a->hi[j] - a->lo[i]) / d;
                    if (kk < k)
                        k = kk;
                }
            }
        if (k < 1.0f) {
            sat |= SAT_ROLL_PITCH;
            if (k < 0.0f)
                k = 0.0f;
            for (i = 0; i < 4; i++) {
                u[i] *= k;
                av[i] *= k;
            }
            tau_x *= k;
            tau_y *= k;
        }
    }
    /* 2. collective thrust inside what roll/pitch leaves */
    for (i = 0; i < 4; i++) {
        lo_m[i] = a->lo[i] - av[i];
        hi_m[i] = a->hi[i] - av[i];
    }
    f_lo = max4(lo_m);
    f_hi = min4(hi_m);
    if (thrust < f_lo) {
        thrust = f_lo;
        sat |= SAT_THRUST;
    } else if (thrust > f_hi) {
        thrust = f_hi;
        sat |= SAT_THRUST;
    }
    for (i = 0; i < 4; i++)
        b[i] = a->mf[i] * thrust + u[i];
    /* 3. yaw with what is left: the largest ky <= 1 keeping every rotor inside */
    if (tau_z != 0.0f) {
        float ky = 1.0f;
        for (i = 0; i < 4; i++) {
            float w = a->mz[i] * tau_z;
            float kk = w > 0.0f ? (a->fmax[i] - b[i]) / w
                       : w < 0.0f ? (a->fmin[i] - b[i]) / w : 1.0f;
            if (kk < ky)
                ky = kk;
        }
        if (ky < 1.0f) {
            sat |= SAT_YAW;
            if (ky < 0.0f)
                ky = 0.0f;
            tau_z *= ky;
        }
    }
    /* round-off only: the steps above keep every rotor inside its limits */
    for (i = 0; i < 4; i++) {
        float f = b[i] + a->mz[i] * tau_z;
        r->thrust_N[i] = f < a->fmin[i] ? a->fmin[i] : f > a->fmax[i] ? a->fmax[i] : f;
    }
    r->tau_N_m[0] = tau_x;
    r->tau_N_m[1] = tau_y;
    r->tau_N_m[2] = tau_z;
    r->thrust_total_N = thrust;
    r->saturation = sat;
}

void esc_init(esc_map *e, const design_params *d)
{
    e->inv_cf = 1.0f / d->thrust_coefficient_N_s2;
    e->c0 = d->esc_offset_rad_s;
    e->inv_c1 = 1.0f / d->esc_gain_rad_s;
}

void esc_rotor_speed(const esc_map *e, const float f[4], float omega[4])
{
    int i;
    for (i = 0; i < 4; i++)
        omega[i] = sqrtf(f[i] * e->inv_cf);
}

void esc_command(const esc_map *e, const float omega_tar[4], float u[4])
{
    int i;
    for (i = 0; i < 4; i++) {
        float v = (omega_tar[i] - e->c0) * e->inv_c1;
        u[i] = v < 0.0f ? 0.0f : v > 1.0f ? 1.0f : v;
    }
}
