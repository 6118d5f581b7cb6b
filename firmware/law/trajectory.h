/* Trajectory generator (paper section III-B, eq. 20; mirrors controller/law/trajectory.py):
 *   dq_c/dt = 1/2 q_c (x) (0, w_c)                                   (7)
 *   dw_c/dt = u_c = -2 w0^2 log_v(conj(q_r) (x) q_c)+ - 2 D w0 w_c - nu_h   (20), hedged
 * w_c and dw_c/dt in command-frame (C) components; the feed-forward is the unhedged u_c.
 * w_c by explicit Euler, q_c by the exact exponential of the mean rate over the tick.
 */
#ifndef QUADHIL_TRAJECTORY_H
#define QUADHIL_TRAJECTORY_H

#include "quat.h"

typedef struct {
    float k_q, k_w, dt;
    quat_switch sw;
    float q_c[4];
    float omega_c[3];
} tg_state;

/* Returns 0 for omega0 <= 0, damping <= 0 or dt <= 0. */
int tg_init(tg_state *s, float omega0_rad_s, float damping, float dt_s, const quat_switch *sw);
/* k_q = 2 w0^2, k_w = 2 D w0 (state kept); 0 for non-positive gains (untouched). */
int tg_set_gains(tg_state *s, float omega0_rad_s, float damping);
void tg_reset(tg_state *s, const float q_c[4], const float omega_c_rad_s[3]);
/* u_c of (20) for a given state (no hedge). */
void tg_acceleration(tg_state *s, const float q_r[4], const float q_c[4],
                     const float omega_c[3], float out[3]);
/* The command of this tick (q_c, w_c, dw_c) then the state advanced; hedge_C may be 0. */
void tg_step(tg_state *s, const float q_r[4], const float hedge_C[3], float q_c[4],
             float omega_c[3], float omega_c_dot[3]);

#endif
