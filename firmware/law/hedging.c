/* PCH motor model (37): see hedging.h (mirrors controller/law/hedging.py). */
#include "hedging.h"

#include <math.h>

int motor_init(motor_model *m, const design_params *d, float dt_s, int timing)
{
    float tm = d->motor_time_constant_s;
    int i;
    if (!(dt_s > 0.0f) || timing < HEDGE_TIMING_START || timing > HEDGE_TIMING_MID)
        return 0;
    m->alpha = tm == 0.0f ? 1.0f : -expm1f(-dt_s / tm); /* 1 - exp(-dt/T_M) */
    m->cf = d->thrust_coefficient_N_s2;
    m->inv_cf = 1.0f / m->cf;
    m->timing = timing;
    for (i = 0; i < 4; i++)
        m->omega_rad_s[i] = 0.0f;
    return 1;
}

void motor_reset_to_thrust(motor_model *m, const float f[4])
{
    int i;
    for (i = 0; i < 4; i++)
        m->omega_rad_s[i] = sqrtf((f[i] > 0.0f ? f[i] : 0.0f) * m->inv_cf);
}

void motor_reset_to_speed(motor_model *m, const float omega_rad_s[4])
{
    int i;
    for (i = 0; i < 4; i++)
        m->omega_rad_s[i] = omega_rad_s[i];
}

void motor_thrusts(const motor_model *m, float f[4])
{
    int i;
    for (i = 0; i < 4; i++)
        f[i] = m->cf * m->omega_rad_s[i] * m->omega_rad_s[i];
}

void motor_step(motor_model *m, const alloc_state *alloc, const float omega_tar_rad_s[4],
                float out[4])
{
    float f[4];
    int i;
    for (i = 0; i < 4; i++) {
        float p = m->omega_rad_s[i]; /* the speed at the start of the tick */
        float n = p + m->alpha * (omega_tar_rad_s[i] - p);
        m->omega_rad_s[i] = n;
        if (m->timing == HEDGE_TIMING_START)
            f[i] = m->cf * p * p;
        else if (m->timing == HEDGE_TIMING_END)
            f[i] = m->cf * n * n;
        else
            f[i] = m->cf * 0.5f * (p * p + n * n);
    }
    alloc_wrench(alloc, f, out);
}
