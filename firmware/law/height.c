/* Height hold: see height.h (mirrors controller/law/height.py). */
#include "height.h"

int hgt_init(hgt_state *s, float mass_kg, float gravity_m_s2, const hgt_gains *g, float dt_s)
{
    if (!(mass_kg > 0.0f) || !(dt_s > 0.0f))
        return 0;
    s->m = mass_kg;
    s->g = gravity_m_s2;
    s->gains = *g;
    s->dt = dt_s;
    hgt_reset(s);
    return 1;
}

void hgt_reset(hgt_state *s)
{
    s->integral = 0.0f;
    s->kappa = 1.0f;
}

void hgt_observe(hgt_state *s, float specific_force_up_m_s2, float thrust_achieved_N)
{
    float tau = s->gains.kappa_tau_s, ratio, k, gain;
    if (!(tau > 0.0f)) {
        s->kappa = 1.0f;
        return;
    }
    if (thrust_achieved_N <= 0.05f * s->m * s->g || specific_force_up_m_s2 <= 0.0f)
        return; /* no thrust to compare (idle, free fall): keep the estimate */
    ratio = s->m * specific_force_up_m_s2 / thrust_achieved_N;
    gain = s->dt / tau;
    k = s->kappa + (gain < 1.0f ? gain : 1.0f) * (ratio - s->kappa);
    s->kappa = k < HGT_KAPPA_MIN ? HGT_KAPPA_MIN : k > HGT_KAPPA_MAX ? HGT_KAPPA_MAX : k;
}

float hgt_thrust(hgt_state *s, float h_sp, float h, float v_up, float tilt_cos, int clipped)
{
    const hgt_gains *gn = &s->gains;
    float err = h_sp - h, ki = gn->k_i, amax = gn->a_max, kd = gn->k_d;
    float ev, pd, a, c;
    if (kd > 0.0f) {
        float v_sp = gn->k_p / kd * err, vmax = gn->v_max;
        v_sp = v_sp > vmax ? vmax : v_sp < -vmax ? -vmax : v_sp;
        ev = v_sp - v_up;
        pd = kd * ev;
    } else {
        ev = err;
        pd = gn->k_p * err;
    }
    a = pd + ki * s->integral;
    /* conditional integration (anti-windup) */
    if (!((clipped > 0 && ev > 0.0f) || (clipped < 0 && ev < 0.0f))
        && !((a >= amax && ev > 0.0f) || (a <= -amax && ev < 0.0f))) {
        s->integral += ev * s->dt;
        if (ki > 0.0f) {
            float lim = gn->i_max / ki;
            if (s->integral > lim)
                s->integral = lim;
            else if (s->integral < -lim)
                s->integral = -lim;
        }
        a = pd + ki * s->integral;
    }
    a = a > amax ? amax : a < -amax ? -amax : a;
    c = tilt_cos > gn->cos_min ? tilt_cos : gn->cos_min;
    return s->m * (s->g + a) / (c * s->kappa);
}
