/* The design model and rotor geometries: see params.h (mirrors controller/law/params.py). */
#include "params.h"

#include <math.h>

void design_defaults(design_params *d)
{
    d->mass_kg = 0.80f;
    d->inertia_kg_m2[0] = 6.5e-3f;
    d->inertia_kg_m2[1] = 6.5e-3f;
    d->inertia_kg_m2[2] = 1.2e-2f;
    d->thrust_coefficient_N_s2 = 5.57e-6f;
    d->moment_coefficient_m = 0.0244f;
    d->motor_time_constant_s = 0.05f;
    d->esc_gain_rad_s = 738.0f;
    d->esc_offset_rad_s = 100.0f;
    d->rotor_speed_min_rad_s = 100.0f;
    d->rotor_speed_max_rad_s = 838.0f;
    d->arm_length_m = 0.175f;
    d->gravity_m_s2 = 9.80665f;
}

static int in_range(float v, float lo, float hi)
{
    return !isnan(v) && lo <= v && v <= hi;
}

int design_check(const design_params *d, const char **field)
{
    static const char *names[] = {"mass_kg", "inertia_kg_m2", "thrust_coefficient_N_s2",
                                  "moment_coefficient_m", "motor_time_constant_s",
                                  "esc_gain_rad_s", "esc_offset_rad_s",
                                  "rotor_speed_min_rad_s", "rotor_speed_max_rad_s",
                                  "arm_length_m", "gravity_m_s2"};
    const float *j = d->inertia_kg_m2;
    int bad = 0;
    if (!in_range(d->mass_kg, 0.05f, 20.0f))
        bad = 1;
    else if (!in_range(j[0], 1e-5f, 1.0f) || !in_range(j[1], 1e-5f, 1.0f)
             || !in_range(j[2], 1e-5f, 1.0f))
        bad = 2;
    else if (!in_range(d->thrust_coefficient_N_s2, 1e-8f, 1e-3f))
        bad = 3;
    else if (!in_range(d->moment_coefficient_m, 1e-4f, 0.5f))
        bad = 4;
    else if (!in_range(d->motor_time_constant_s, 0.0f, 1.0f)
             || (d->motor_time_constant_s != 0.0f && d->motor_time_constant_s < 1e-3f))
        bad = 5;
    else if (!in_range(d->esc_gain_rad_s, 1.0f, 20000.0f))
        bad = 6;
    else if (!in_range(d->esc_offset_rad_s, 0.0f, 5000.0f))
        bad = 7;
    else if (!in_range(d->rotor_speed_min_rad_s, 0.0f, 20000.0f))
        bad = 8;
    else if (!in_range(d->rotor_speed_max_rad_s, 1.0f, 20000.0f))
        bad = 9;
    else if (!in_range(d->arm_length_m, 0.01f, 2.0f))
        bad = 10;
    else if (!in_range(d->gravity_m_s2, 9.0f, 10.5f))
        bad = 11;
    else if (j[0] + j[1] < j[2] || j[1] + j[2] < j[0] || j[2] + j[0] < j[1])
        bad = 2; /* the triangle inequality of principal moments */
    else if (!(d->esc_offset_rad_s <= d->rotor_speed_min_rad_s
               && d->rotor_speed_min_rad_s < d->rotor_speed_max_rad_s
               && d->rotor_speed_max_rad_s <= d->esc_offset_rad_s + d->esc_gain_rad_s))
        bad = 9; /* inside the ESC range */
    else if (4.0f * design_thrust_max_N(d) <= design_weight_N(d))
        bad = 3; /* does not lift its weight */
    if (field != 0)
        *field = bad ? names[bad - 1] : "";
    return bad;
}

int design_geometry(int profile, float arm_length_m, rotor_geometry *g)
{
    float l = arm_length_m / sqrtf(2.0f);
    int i;
    static const float paper_x[4] = {-1, 1, -1, 1}, paper_y[4] = {1, 1, -1, -1},
                       paper_s[4] = {1, -1, -1, 1};
    static const float px4_x[4] = {1, -1, 1, -1}, px4_y[4] = {1, -1, -1, 1},
                       px4_s[4] = {1, 1, -1, -1};
    const float *x, *y, *s;
    if (profile == GEOM_PAPER) {
        x = paper_x;
        y = paper_y;
        s = paper_s;
    } else if (profile == GEOM_PX4_QUAD_X) {
        x = px4_x;
        y = px4_y;
        s = px4_s;
    } else {
        return 0;
    }
    g->profile = profile;
    for (i = 0; i < 4; i++) {
        g->x_m[i] = x[i] * l;
        g->y_m[i] = y[i] * l;
        g->yaw_sign[i] = s[i];
    }
    return 1;
}

void design_lambda_D(const design_params *d, float out[3])
{
    out[0] = 1.0f / d->inertia_kg_m2[0];
    out[1] = 1.0f / d->inertia_kg_m2[1];
    out[2] = 1.0f / d->inertia_kg_m2[2];
}

void design_theta_of_inertia(const float j[3], float out[3])
{
    out[0] = (j[2] - j[1]) / j[0];
    out[1] = (j[0] - j[2]) / j[1];
    out[2] = (j[1] - j[0]) / j[2];
}

void design_theta_D(const design_params *d, float out[3])
{
    design_theta_of_inertia(d->inertia_kg_m2, out);
}

float design_thrust_min_N(const design_params *d)
{
    return d->thrust_coefficient_N_s2 * d->rotor_speed_min_rad_s * d->rotor_speed_min_rad_s;
}

float design_thrust_max_N(const design_params *d)
{
    return d->thrust_coefficient_N_s2 * d->rotor_speed_max_rad_s * d->rotor_speed_max_rad_s;
}

float design_weight_N(const design_params *d)
{
    return d->mass_kg * d->gravity_m_s2;
}
