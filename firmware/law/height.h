/* Height hold (mirrors controller/law/height.py):
 *   v_sp = clip((k_p/k_d)(h_sp - h), +-v_max), a = k_d (v_sp - v) + k_i int(v_sp - v)
 *   F_z = m_D (g + a) / (kappa max(cos tilt, cos_min)), kappa the thrust effectiveness
 * estimated from the accelerometer; conditional integration (anti-windup).
 */
#ifndef QUADHIL_HEIGHT_H
#define QUADHIL_HEIGHT_H

#define HGT_KAPPA_MIN 0.5f
#define HGT_KAPPA_MAX 2.0f

typedef struct {
    float k_p, k_d, k_i, i_max, a_max, v_max, cos_min, kappa_tau_s;
} hgt_gains;

typedef struct {
    float m, g, dt;
    hgt_gains gains;
    float integral; /* int(v_sp - v) dt [m] */
    float kappa;
} hgt_state;

/* 0 for mass <= 0 or dt <= 0. */
int hgt_init(hgt_state *s, float mass_kg, float gravity_m_s2, const hgt_gains *g, float dt_s);
void hgt_reset(hgt_state *s);
void hgt_observe(hgt_state *s, float specific_force_up_m_s2, float thrust_achieved_N);
/* clipped: +1 the allocation cut the last thrust from above, -1 from below, 0 not. */
float hgt_thrust(hgt_state *s, float h_sp, float h, float v_up, float tilt_cos, int clipped);

#endif
