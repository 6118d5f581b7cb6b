/* Pseudo-control hedging (37) (mirrors controller/law/hedging.py): the control actually achieved
 * through the DESIGN motor model, (tau*_c, F*_z) = M c_f,D (G_M(s) sqrt(f / c_f,D))^2, the lag
 * (11) integrated exactly over a tick: w <- w + (1 - exp(-dt/T_M)) (w_tar - w).
 */
#ifndef QUADHIL_HEDGING_H
#define QUADHIL_HEDGING_H

#include "allocation.h"

#define HEDGE_TIMING_START 0 /* the speed at the start of the tick carries the thrust */
#define HEDGE_TIMING_END 1
#define HEDGE_TIMING_MID 2

typedef struct {
    float alpha, cf, inv_cf;
    int timing;
    float omega_rad_s[4];
} motor_model;

/* 0 for dt <= 0 or an unknown timing. */
int motor_init(motor_model *m, const design_params *d, float dt_s, int timing);
void motor_reset_to_thrust(motor_model *m, const float f[4]);
void motor_reset_to_speed(motor_model *m, const float omega_rad_s[4]);
void motor_thrusts(const motor_model *m, float f[4]);
/* One tick with target speeds; out = achieved (tau*x, tau*y, tau*z, F*_z). */
void motor_step(motor_model *m, const alloc_state *alloc, const float omega_tar_rad_s[4],
                float out[4]);

#endif
