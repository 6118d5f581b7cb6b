/* The controller's design model (mirrors controller/law/params.py): J_D, c_f,D, c_m,D, T_M,D,
 * ESC map, rotor limits, m_D, and the rotor geometry profiles. The controller's OWN copy of
 * the vehicle: "roughly estimated" design values are a mission's [design] table.
 */
#ifndef QUADHIL_PARAMS_H
#define QUADHIL_PARAMS_H

#define GEOM_PAPER 0      /* motors 1 RR, 2 FR, 3 RL, 4 FL (the paper's M (13)) */
#define GEOM_PX4_QUAD_X 1 /* motors 1 FR, 2 RL, 3 FL, 4 RR */

typedef struct {
    float mass_kg;
    float inertia_kg_m2[3];
    float thrust_coefficient_N_s2;
    float moment_coefficient_m;
    float motor_time_constant_s;
    float esc_gain_rad_s;
    float esc_offset_rad_s;
    float rotor_speed_min_rad_s;
    float rotor_speed_max_rad_s;
    float arm_length_m;
    float gravity_m_s2;
} design_params;

typedef struct {
    int profile;   /* GEOM_* */
    float x_m[4];  /* rotor positions, body FRD */
    float y_m[4];
    float yaw_sign[4];
} rotor_geometry;

/* The reference vehicle of DESIGN section 5. */
void design_defaults(design_params *d);
/* 0 if valid; else the number of the first failed check, *field its name (the ranges of
 * params.py, the motor time constant, the triangle inequality, the ESC range, the lift). */
int design_check(const design_params *d, const char **field);
/* 0 for an unknown profile. */
int design_geometry(int profile, float arm_length_m, rotor_geometry *g);
void design_lambda_D(const design_params *d, float out[3]);
void design_theta_D(const design_params *d, float out[3]);
void design_theta_of_inertia(const float j[3], float out[3]);
float design_thrust_min_N(const design_params *d);
float design_thrust_max_N(const design_params *d);
float design_weight_N(const design_params *d);

#endif
