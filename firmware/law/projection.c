/* Projection operator, box and ball forms: see projection.h (mirrors
 * controller/law/projection.py). */
#include "projection.h"

#include <math.h>

void proj_box_init(proj_box_terms *b, float lo, float hi, float eps)
{
    float r = 0.5f * (hi - lo);
    b->c = 0.5f * (lo + hi);
    b->one_eps = 1.0f + eps;
    b->r2 = r * r;
    b->eps_r2 = eps * r * r;
}

float proj_box(float theta, float y, const proj_box_terms *b)
{
    float d = theta - b->c;
    float f = (b->one_eps * d * d - b->r2) / b->eps_r2;
    if (f > 0.0f && y * d > 0.0f)
        return f < 1.0f ? y * (1.0f - f) : 0.0f;
    return y;
}

float proj_scalar(float theta, float y, float lo, float hi, float eps)
{
    proj_box_terms b;
    proj_box_init(&b, lo, hi, eps);
    return proj_box(theta, y, &b);
}

float proj_euler_box(float theta, float y, float dt, float lo, float hi, float eps)
{
    float t = theta + dt * proj_scalar(theta, y, lo, hi, eps);
    return t < lo ? lo : t > hi ? hi : t;
}

void proj_ball(int n, const float *theta, const float *y, const float *center, float radius,
               float eps, float *out)
{
    float d2 = 0.0f, yd = 0.0f, r2 = radius * radius, f, g;
    int i;
    for (i = 0; i < n; i++) {
        float d = theta[i] - center[i];
        d2 += d * d;
        yd += y[i] * d;
    }
    f = ((1.0f + eps) * d2 - r2) / (eps * r2);
    if (f > 0.0f && yd > 0.0f && d2 > 0.0f) {
        g = (f < 1.0f ? f : 1.0f) * yd / d2; /* (grad f grad f^T / |grad f|^2) y = d (d.y)/|d|^2 */
        for (i = 0; i < n; i++)
            out[i] = y[i] - g * (theta[i] - center[i]);
        return;
    }
    for (i = 0; i < n; i++)
        out[i] = y[i];
}

void proj_euler_ball(int n, const float *theta, const float *y, float dt, const float *center,
                     float radius, float eps, float *out)
{
    float p[16], nn = 0.0f, s;
    int i;
    if (n > 16)
        n = 16;
    proj_ball(n, theta, y, center, radius, eps, p);
    for (i = 0; i < n; i++) {
        float d;
        out[i] = theta[i] + dt * p[i];
        d = out[i] - center[i];
        nn += d * d;
    }
    nn = sqrtf(nn);
    if (nn > radius) {
        s = radius / nn;
        for (i = 0; i < n; i++)
            out[i] = center[i] + s * (out[i] - center[i]);
    }
}
