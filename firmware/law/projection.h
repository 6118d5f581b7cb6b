/* Projection operator for the adaptive laws (Lavretsky & Gibson, arXiv:1112.4232; paper
 * (35); mirrors controller/law/projection.py), box form per component:
 *   f(t) = ((1+eps)(t - c)^2 - r^2) / (eps r^2)
 *   Proj(t, y) = y (1 - f) if f > 0 and y (t - c) > 0 (0 once f >= 1), else y.
 */
#ifndef QUADHIL_PROJECTION_H
#define QUADHIL_PROJECTION_H

typedef struct {
    float c, one_eps, r2, eps_r2;
} proj_box_terms;

void proj_box_init(proj_box_terms *b, float lo, float hi, float eps);
float proj_box(float theta, float y, const proj_box_terms *b);
float proj_scalar(float theta, float y, float lo, float hi, float eps);
/* theta + dt Proj(theta, y), clipped to [lo, hi]. */
float proj_euler_box(float theta, float y, float dt, float lo, float hi, float eps);
/* Ball form (vector, n components): rate for theta bounded to |theta - c| <= radius. */
void proj_ball(int n, const float *theta, const float *y, const float *center, float radius,
               float eps, float *out);
void proj_euler_ball(int n, const float *theta, const float *y, float dt, const float *center,
                     float radius, float eps, float *out);

#endif
