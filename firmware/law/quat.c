/* Quaternion and SO(3) math in float: see quat.h (mirrors controller/law/quat.py). */
#include "quat.h"

#include <math.h>

void quat_mul(const float a[4], const float b[4], float out[4])
{
    float aw = a[0], ax = a[1], ay = a[2], az = a[3];
    float bw = b[0], bx = b[1], by = b[2], bz = b[3];
    out[0] = aw * bw - ax * bx - ay * by - az * bz;
    out[1] = aw * bx + ax * bw + ay * bz - az * by;
    out[2] = aw * by - ax * bz + ay * bw + az * bx;
    out[3] = aw * bz + ax * by - ay * bx + az * bw;
}

void quat_conj(const float q[4], float out[4])
{
    out[0] = q[0];
    out[1] = -q[1];
    out[2] = -q[2];
    out[3] = -q[3];
}

float quat_norm(const float q[4])
{
    return sqrtf(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
}

int quat_normalize(const float q[4], float out[4])
{
    float n = quat_norm(q);
    if (!(n > 0.0f) || isinf(n) || isnan(n))
        return 0;
    out[0] = q[0] / n;
    out[1] = q[1] / n;
    out[2] = q[2] / n;
    out[3] = q[3] / n;
    return 1;
}

void quat_positive(const float q[4], float out[4])
{
    if (q[0] >= 0.0f) {
        out[0] = q[0];
        out[1] = q[1];
        out[2] = q[2];
        out[3] = q[3];
    } else {
        out[0] = -q[0];
        out[1] = -q[1];
        out[2] = -q[2];
        out[3] = -q[3];
    }
}

void quat_dcm(const float q[4], float r[3][3])
{
    float w = q[0], x = q[1], y = q[2], z = q[3];
    r[0][0] = 1.0f - 2.0f * (y * y + z * z);
    r[0][1] = 2.0f * (x * y - w * z);
    r[0][2] = 2.0f * (x * z + w * y);
    r[1][0] = 2.0f * (x * y + w * z);
    r[1][1] = 1.0f - 2.0f * (x * x + z * z);
    r[1][2] = 2.0f * (y * z - w * x);
    r[2][0] = 2.0f * (x * z - w * y);
    r[2][1] = 2.0f * (y * z + w * x);
    r[2][2] = 1.0f - 2.0f * (x * x + y * y);
}

/* v + 2 w (e x v) + 2 e x (e x v) for the quaternion (w, e); (w, -e) gives the transpose. */
static void rotate_signed(float w, float x, float y, float z, const float v[3], float out[3])
{
    float vx = v[0], vy = v[1], vz = v[2];
    float tx = 2.0f * (y * vz - z * vy);
    float ty = 2.0f * (z * vx - x * vz);
    float tz = 2.0f * (x * vy - y * vx);
    out[0] = vx + w * tx + (y * tz - z * ty);
    out[1] = vy + w * ty + (z * tx - x * tz);
    out[2] = vz + w * tz + (x * ty - y * tx);
}

void quat_rotate(const float q[4], const float v[3], float out[3])
{
    rotate_signed(q[0], q[1], q[2], q[3], v, out);
}

void quat_rotate_inv(const float q[4], const float v[3], float out[3])
{
    rotate_signed(q[0], -q[1], -q[2], -q[3], v, out);
}

void quat_command_in_body(const float q[4], const float q_c[4], const float a_C[3],
                          const float b_C[3], float out[10])
{
    float cw = q_c[0], cx = q_c[1], cy = q_c[2], cz = q_c[3];
    float qw = q[0], qx = q[1], qy = q[2], qz = q[3];
    float ew = cw * qw + cx * qx + cy * qy + cz * qz;
    float ex = cw * qx - cx * qw - cy * qz + cz * qy;
    float ey = cw * qy + cx * qz - cy * qw - cz * qx;
    float ez = cw * qz - cx * qy + cy * qx - cz * qw;
    float vx = a_C[0], vy = a_C[1], vz = a_C[2];
    float tx = 2.0f * (ey * vz - ez * vy);
    float ty = 2.0f * (ez * vx - ex * vz);
    float tz = 2.0f * (ex * vy - ey * vx);
    out[0] = ew;
    out[1] = ex;
    out[2] = ey;
    out[3] = ez;
    out[4] = vx - ew * tx + (ey * tz - ez * ty);
    out[5] = vy - ew * ty + (ez * tx - ex * tz);
    out[6] = vz - ew * tz + (ex * ty - ey * tx);
    vx = b_C[0];
    vy = b_C[1];
    vz = b_C[2];
    tx = 2.0f * (ey * vz - ez * vy);
    ty = 2.0f * (ez * vx - ex * vz);
    tz = 2.0f * (ex * vy - ey * vx);
    out[7] = vx - ew * tx + (ey * tz - ez * ty);
    out[8] = vy - ew * ty + (ez * tx - ex * tz);
    out[9] = vz - ew * tz + (ex * ty - ey * tx);
}

void quat_log_v(const float q[4], float out[3])
{
    float w = q[0], x = q[1], y = q[2], z = q[3];
    float s2 = x * x + y * y + z * z;
    float s = sqrtf(s2);
    float f;
    if (s < QUAT_SMALL) {
        if (s == 0.0f) {
            out[0] = out[1] = out[2] = 0.0f;
            return;
        }
        if (w > 0.0f) {
            /* (46): eps/q0 [1 - |eps|^2/(3 q0^2) + ...] */
            f = (1.0f - s2 / (3.0f * w * w)) / w;
            out[0] = f * x;
            out[1] = f * y;
            out[2] = f * z;
            return;
        }
    }
    f = atan2f(s, w) / s;
    out[0] = f * x;
    out[1] = f * y;
    out[2] = f * z;
}

void quat_exp_v(const float v[3], float out[4])
{
    float a2 = v[0] * v[0] + v[1] * v[1] + v[2] * v[2];
    float a = sqrtf(a2);
    float c, f;
    if (a < QUAT_SMALL) {
        c = 1.0f - 0.5f * a2;
        f = 1.0f - a2 / 6.0f;
    } else {
        c = cosf(a);
        f = sinf(a) / a;
    }
    out[0] = c;
    out[1] = f * v[0];
    out[2] = f * v[1];
    out[3] = f * v[2];
}

void quat_from_rotation_vector(const float phi[3], float out[4])
{
    float h[3];
    h[0] = 0.5f * phi[0];
    h[1] = 0.5f * phi[1];
    h[2] = 0.5f * phi[2];
    quat_exp_v(h, out);
}

void quat_to_rotation_vector(const float q[4], float out[3])
{
    float p[4];
    quat_positive(q, p);
    quat_log_v(p, out);
    out[0] *= 2.0f;
    out[1] *= 2.0f;
    out[2] *= 2.0f;
}

int quat_from_axis_angle(const float axis[3], float angle_rad, float out[4])
{
    float n = sqrtf(axis[0] * axis[0] + axis[1] * axis[1] + axis[2] * axis[2]);
    float s;
    if (!(n > 0.0f))
        return 0;
    s = sinf(0.5f * angle_rad) / n;
    out[0] = cosf(0.5f * angle_rad);
    out[1] = s * axis[0];
    out[2] = s * axis[1];
    out[3] = s * axis[2];
    return 1;
}

float quat_distance(const float q[4])
{
    return 2.0f * atan2f(sqrtf(q[1] * q[1] + q[2] * q[2] + q[3] * q[3]), fabsf(q[0]));
}

float quat_angle_between(const float a[4], const float b[4])
{
    float c[4], e[4];
    quat_conj(a, c);
    quat_mul(c, b, e);
    return quat_distance(e);
}

void quat_integrate(const float q[4], const float omega_B_rad_s[3], float dt_s, float out[4])
{
    float h = 0.5f * dt_s, v[3], e[4], p[4];
    v[0] = omega_B_rad_s[0] * h;
    v[1] = omega_B_rad_s[1] * h;
    v[2] = omega_B_rad_s[2] * h;
    quat_exp_v(v, e);
    quat_mul(q, e, p);
    if (!quat_normalize(p, out)) {
        out[0] = p[0];
        out[1] = p[1];
        out[2] = p[2];
        out[3] = p[3];
    }
}

void quat_from_euler_zyx(float roll_rad, float pitch_rad, float yaw_rad, float out[4])
{
    float cr = cosf(0.5f * roll_rad), sr = sinf(0.5f * roll_rad);
    float cp = cosf(0.5f * pitch_rad), sp = sinf(0.5f * pitch_rad);
    float cy = cosf(0.5f * yaw_rad), sy = sinf(0.5f * yaw_rad);
    out[0] = cy * cp * cr + sy * sp * sr;
    out[1] = cy * cp * sr - sy * sp * cr;
    out[2] = cy * sp * cr + sy * cp * sr;
    out[3] = sy * cp * cr - cy * sp * sr;
}

void quat_to_euler_zyx(const float q[4], float rpy[3])
{
    float w = q[0], x = q[1], y = q[2], z = q[3];
    float s = 2.0f * (w * y - z * x);
    rpy[0] = atan2f(2.0f * (w * x + y * z), 1.0f - 2.0f * (x * x + y * y));
    rpy[1] = asinf(s > 1.0f ? 1.0f : s < -1.0f ? -1.0f : s);
    rpy[2] = atan2f(2.0f * (w * z + x * y), 1.0f - 2.0f * (y * y + z * z));
}

float quat_tilt_cos(const float q[4])
{
    return 1.0f - 2.0f * (q[1] * q[1] + q[2] * q[2]);
}

int quat_switch_init(quat_switch *s, int enabled, float delta)
{
    if (enabled && !(delta >= 0.0f && delta < 1.0f))
        return 0;
    s->enabled = enabled ? 1 : 0;
    s->delta = delta;
    s->h = 1.0f;
    s->has_last = 0;
    s->last[0] = 1.0f;
    s->last[1] = s->last[2] = s->last[3] = 0.0f;
    return 1;
}

void quat_switch_reset(quat_switch *s)
{
    s->has_last = 0;
}

void quat_switch_apply(quat_switch *s, const float q[4], float out[4])
{
    float p[4];
    int i;
    if (!s->enabled) {
        quat_positive(q, out);
        return;
    }
    for (i = 0; i < 4; i++)
        p[i] = q[i];
    if (!s->has_last) {
        s->h = 1.0f;
        if (p[0] < 0.0f)
            for (i = 0; i < 4; i++)
                p[i] = -p[i];
    } else if (p[0] * s->last[0] + p[1] * s->last[1] + p[2] * s->last[2] + p[3] * s->last[3]
               < 0.0f) {
        for (i = 0; i < 4; i++)
            p[i] = -p[i];
    }
    for (i = 0; i < 4; i++)
        s->last[i] = p[i];
    s->has_last = 1;
    if (s->h * p[0] < -s->delta)
        s->h = -s->h;
    if (s->h > 0.0f)
        for (i = 0; i < 4; i++)
            out[i] = p[i];
    else
        for (i = 0; i < 4; i++)
            out[i] = -p[i];
}
