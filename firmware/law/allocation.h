/* Control allocation (13) with prioritized saturation (22), in thrust space (mirrors
 * controller/law/allocation.py): 1. roll/pitch scaled (direction kept) until a collective fits
 * every rotor; 2. the collective clipped to what roll/pitch leaves; 3. yaw scaled by the
 * largest k in [0, 1] that keeps every rotor inside [f_min, f_max]. Then the ESC map.
 */
#ifndef QUADHIL_ALLOCATION_H
#define QUADHIL_ALLOCATION_H

#include "params.h"

#define SAT_ROLL_PITCH 1
#define SAT_THRUST 2
#define SAT_YAW 4

typedef struct {
    float thrust_N[4];    /* per-rotor thrust commands, profile order */
    float tau_N_m[3];     /* saturated torque (22), body FRD */
    float thrust_total_N; /* saturated collective */
    int saturation;       /* SAT_* bits */
} alloc_result;

typedef struct {
    float M[4][4]; /* (13): rows tau_x, tau_y, tau_z, F_z; columns the rotors */
    float mx[4], my[4], mz[4], mf[4]; /* columns of M^-1 */
    float fmin[4], fmax[4];
    float lo[4], hi[4];
    float span;
} alloc_state;

/* M of (13) for a geometry. */
void alloc_mixer_matrix(const rotor_geometry *g, float moment_coefficient_m, float m[4][4]);
/* 0 for limits not 0 <= min < max, a singular M or a thrust column not raising every rotor. */
int alloc_init(alloc_state *a, const rotor_geometry *g, float moment_coefficient_m,
               const float thrust_min_N[4], const float thrust_max_N[4]);
int alloc_from_design(alloc_state *a, const design_params *d, const rotor_geometry *g);
void alloc_wrench(const alloc_state *a, const float f[4], float out[4]);
void alloc_unsaturated(const alloc_state *a, float tau_x, float tau_y, float tau_z,
                       float thrust, float f[4]);
void alloc_allocate(const alloc_state *a, float tau_x, float tau_y, float tau_z, float thrust,
                    alloc_result *r);

/* ESC map: w_tar = sqrt(f / c_f,D), u = (w_tar - c_u0) / c_u1 in [0, 1] (section II-B). */
typedef struct {
    float inv_cf, c0, inv_c1;
} esc_map;

void esc_init(esc_map *e, const design_params *d);
void esc_rotor_speed(const esc_map *e, const float f[4], float omega[4]);
void esc_command(const esc_map *e, const float omega_tar[4], float u[4]);

#endif
