/* MRAC augmentation of the baseline (paper section III-D2, eqs. 27-43, derived form;
 * mirrors controller/law/mrac.py). Plant model (28): dw/dt = Theta Phi(w) + Lambda tau_c + tau_d.
 *   tau_c = Lambda^-1 [J_D^-1 tau_b - (Theta - Theta_D) Phi - tau_d]          (32), note 5
 *   dw_m/dt = -k_e e + Theta Phi + Lambda tau*_c + tau_d,  e = w_m - w       (36), notes 2, 6
 *   dTheta/dt = Proj(-G_T [Phi . e + s_T |e| (Theta - Theta_D) + k_F F n])    (35), (43), note 1
 *   dl/dt = Proj(-g_l [Lambda_D tau*_c . e + s_L |e| (l - 1)]), Lambda = l Lambda_D
 *   dtau_d/dt = Proj(-g_t [e + s_t |e| tau_d])
 * Forward Euler per tick, projection per component, then a hard clip.
 */
#ifndef QUADHIL_MRAC_H
#define QUADHIL_MRAC_H

#include "projection.h"

typedef struct {
    float k_e, gamma_theta, gamma_ell, gamma_tau, sigma_theta, sigma_ell, sigma_tau, k_f,
        theta_max, ell_min, ell_max, tau_d_max, eps;
} mrac_gains;

typedef struct {
    mrac_gains g;
    float dt;
    float j_d[3], lambda_d[3], theta_D[3]; /* design J_D, Lambda_D = J_D^-1, Theta_D (27) */
    float theta_d[3];                       /* Theta_D clipped into the cube */
    proj_box_terms box_theta, box_ell, box_tau;
    float theta_hat[3], ell[3], tau_d_hat[3], omega_m[3];
    float e[3], phi[3];
    int tau_star_prev_valid;
    float tau_star_prev[3];
} mrac_state;

float mrac_smelt_petal(const float theta[3]);                    /* F (40) */
void mrac_smelt_petal_normal(const float theta[3], float n[3]);  /* n (42) */
void mrac_regressor(const float omega[3], float phi[3]);         /* Phi (28) */
/* 0 if k_e <= 0, the bounds of l are not 0 < min < 1 <= max, or theta_max not in (0, 1). */
int mrac_init(mrac_state *s, const float inertia_kg_m2[3], const mrac_gains *g, float dt_s);
void mrac_set_gains(mrac_state *s, const mrac_gains *g);
void mrac_reset(mrac_state *s, const float omega[3]);
void mrac_lambda_hat(const mrac_state *s, float out[3]);
void mrac_idle(mrac_state *s, const float omega[3], const float tau_star[3]);
void mrac_observe(mrac_state *s, const float omega[3]);
void mrac_control(const mrac_state *s, const float tau_b[3], float tau_c[3]);
void mrac_predict(mrac_state *s, const float tau_star[3]);

#endif
