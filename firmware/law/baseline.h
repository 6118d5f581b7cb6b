/* Baseline attitude law (paper section III-D1, eq. 24, derived form; mirrors
 * controller/law/baseline.py). With q_e = conj(q_c) (x) q (14), w_BC = w - R_BC w_C (16):
 *   tau_b = w x J_D w + J_D (R_BC dw_C - w x (R_BC w_C) - k_q log_v q_e+ - k_w w_BC)
 * (paper_errata.md note 3: the transport term's sign is the opposite of the printed (24)).
 */
#ifndef QUADHIL_BASELINE_H
#define QUADHIL_BASELINE_H

#include "quat.h"

typedef struct {
    float j[3];
    float k_q, k_w;
    quat_switch sw;
    float log_e[3];    /* log_v q_e+ of the last torque */
    float omega_bc[3]; /* w_BC */
    float nu[3];       /* J_D^-1 (tau_b - w x J_D w) */
} bl_state;

/* Returns 0 for negative gains. */
int bl_init(bl_state *s, const float inertia_kg_m2[3], float k_q, float k_w,
            const quat_switch *sw);
void bl_reset(bl_state *s);
void bl_torque(bl_state *s, const float q[4], const float omega_B[3], const float q_c[4],
               const float omega_c_C[3], const float omega_c_dot_C[3], float tau_b[3]);

#endif
