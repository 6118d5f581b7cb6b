/* Complementary filter with gyro bias, GPS aiding, heading and height: see estimator.h
 * (mirrors controller/law/estimator.py line by line, in float). */
#include "estimator.h"

#include <math.h>

#include "quat.h"

/* ISA (as PX4): h = T1/a (1 - (p/p1)^(aR/g)); the two constants as float pairs hi + lo
 * (T1/a = 288.15/0.0065, aR/g = 0.0065 * 287.05/9.80665), so that their float rounding (a
 * few 1e-8 relative, i.e. ~5e-5 m at 500 m AMSL, constant) does not bias the height. */
#define ISA_P1_HPA 1013.25f
#define ISA_EXP_HI 0.1902612f
#define ISA_EXP_LO 2.37573156e-10f
#define ISA_SCALE_HI 44330.7695f
#define ISA_SCALE_LO (-0.00030048078f)

float est_baro_altitude_m(float abs_pressure_hPa)
{
    /* T1/a (1 - (p/p1)^e) = -T1/a expm1(e log1p((p - p1)/p1)): no cancellation near p1 */
    float l = log1pf((abs_pressure_hPa - ISA_P1_HPA) / ISA_P1_HPA);
    float y = -expm1f(ISA_EXP_HI * l + ISA_EXP_LO * l);
    return ISA_SCALE_HI * y + ISA_SCALE_LO * y;
}

static float wrap(float a)
{
    return atan2f(sinf(a), cosf(a));
}

static float clip(float v, float lim)
{
    return v < -lim ? -lim : v > lim ? lim : v;
}

static int32_t round_ticks(float x)
{
    return (int32_t)floorf(x + 0.5f);
}

void est_init(est_state *s, const est_gains *gains, float gravity_m_s2, float dt_s)
{
    s->gains = *gains;
    s->g = gravity_m_s2;
    s->dt = dt_s;
    s->max_gap_us = (int64_t)floorf((float)EST_MAX_GAP_TICKS * dt_s * 1e6f + 0.5f);
    s->fast_heading_ticks_init = round_ticks(EST_FAST_HEADING_S / dt_s);
    est_reset(s);
}

void est_reset(est_state *s)
{
    int i;
    s->ready = 0;
    s->q[0] = 1.0f;
    s->q[1] = s->q[2] = s->q[3] = 0.0f;
    for (i = 0; i < 3; i++) {
        s->omega[i] = 0.0f;
        s->bias[i] = 0.0f;
        s->v_N[i] = 0.0f;
        s->gyro_prev[i] = 0.0f;
    }
    s->height_valid = 0;
    s->height_m = 0.0f;
    s->vz_up_m_s = 0.0f;
    s->v_N_valid = 0;
    s->mode = EST_MODE_GYRO;
    s->t_prev_us = 0;
    s->acc_bias_up = 0.0f;
    s->baro_t_us = 0;
    s->gyro_prev_valid = 0;
    s->mag_err = 0.0f;
    s->yaw_from_mag = 0;
    s->fast_heading_ticks = 0;
    s->gps_t_valid = 0;
    s->gps_t_us = 0;
    s->gps_pending = 0;
    s->tilt_rate_N[0] = s->tilt_rate_N[1] = 0.0f;
    s->tilt_rate_ticks = 0;
}

void est_set_gains(est_state *s, const est_gains *gains)
{
    s->gains = *gains;
}

void est_gps(est_state *s, const fc_gps *fix)
{
    if (fix != 0 && !(s->gps_t_valid && fix->t_us == s->gps_t_us)) {
        s->gps_fix = *fix;
        s->gps_pending = 1;
    }
}

/* Heading psi = decl - atan2(m_h,y, m_h,x), m_h the field de-tilted by roll/pitch. */
static float mag_yaw(const est_state *s, float roll, float pitch, const float mag[3])
{
    float cr = cosf(roll), sr = sinf(roll), cp = cosf(pitch), sp = sinf(pitch);
    float hx = cp * mag[0] + sp * sr * mag[1] + sp * cr * mag[2];
    float hy = cr * mag[1] - sr * mag[2];
    return wrap(s->gains.mag_decl_rad - atan2f(hy, hx));
}

static void align(est_state *s, const float accel[3], const float *mag)
{
    float ax = accel[0], ay = accel[1], az = accel[2];
    float n = sqrtf(ax * ax + ay * ay + az * az);
    float dx, dy, dz, roll, pitch, yaw = 0.0f;
    if (n < 0.5f * s->g)
        return;
    dx = -ax / n;
    dy = -ay / n;
    dz = -az / n;
    roll = atan2f(dy, dz);
    pitch = atan2f(-dx, sqrtf(dy * dy + dz * dz));
    if (mag != 0 && (mag[0] != 0.0f || mag[1] != 0.0f || mag[2] != 0.0f)) {
        yaw = mag_yaw(s, roll, pitch, mag);
        s->yaw_from_mag = 1;
        s->fast_heading_ticks = s->fast_heading_ticks_init;
    }
    quat_from_euler_zyx(roll, pitch, yaw, s->q);
    s->ready = 1;
}

static void magnetometer(est_state *s, const float mag[3])
{
    float mx = mag[0], my = mag[1], mz = mag[2];
    float qw = s->q[0], qx = s->q[1], qy = s->q[2], qz = s->q[3];
    float tx, ty, tz, hx, hy, err, c, sn;
    if (mx == 0.0f && my == 0.0f && mz == 0.0f)
        return;
    tx = 2.0f * (qy * mz - qz * my);
    ty = 2.0f * (qz * mx - qx * mz);
    tz = 2.0f * (qx * my - qy * mx);
    hx = mx + qw * tx + (qy * tz - qz * ty);
    hy = my + qw * ty + (qz * tx - qx * tz);
    err = wrap(atan2f(hy, hx) - s->gains.mag_decl_rad);
    if (!s->yaw_from_mag) {
        c = cosf(-0.5f * err);
        sn = sinf(-0.5f * err);
        s->q[0] = c * qw - sn * qz;
        s->q[1] = c * qx - sn * qy;
        s->q[2] = c * qy + sn * qx;
        s->q[3] = c * qz + sn * qw;
        s->yaw_from_mag = 1;
        s->mag_err = 0.0f;
        s->fast_heading_ticks = s->fast_heading_ticks_init;
        return;
    }
    s->mag_err = err;
}

static void gps_epoch(est_state *s, const fc_gps *fix)
{
    const float *v = fix->vel_N_m_s;
    int had_last = s->gps_t_valid;
    int64_t last = s->gps_t_us;
    float w = s->gains.vel_w_rad_s;
    float period, nu_n, nu_e, nu_d, kv, kt, pnx, pny, qw, qx, qy, qz, tx, ty, tz, d[3], kb,
        bmax;
    int i;
    s->gps_t_us = fix->t_us;
    s->gps_t_valid = 1;
    if (!s->v_N_valid || !had_last || !(w > 0.0f)) {
        for (i = 0; i < 3; i++)
            s->v_N[i] = v[i];
        s->v_N_valid = 1;
        return;
    }
    period = (float)(fix->t_us - last) * 1e-6f;
    if (!(period > 0.0f && period < (float)EST_GPS_STALE_US * 1e-6f)) {
        for (i = 0; i < 3; i++)
            s->v_N[i] = v[i];
        return;
    }
    nu_n = v[0] - s->v_N[0];
    nu_e = v[1] - s->v_N[1];
    nu_d = v[2] - s->v_N[2];
    kv = 3.0f * w * period;
    if (kv > 1.0f)
        kv = 1.0f;
    s->v_N[0] += kv * nu_n;
    s->v_N[1] += kv * nu_e;
    s->v_N[2] += kv * nu_d;
    kt = 3.0f * w * w * period / s->g;
    pnx = kt * nu_e;
    pny = -kt * nu_n;
    s->tilt_rate_N[0] = pnx / period;
    s->tilt_rate_N[1] = pny / period;
    s->tilt_rate_ticks = round_ticks(period / s->dt);
    if (s->tilt_rate_ticks < 1)
        s->tilt_rate_ticks = 1;
    qw = s->q[0];
    qx = s->q[1];
    qy = s->q[2];
    qz = s->q[3];
    tx = 2.0f * (-qz * pny);
    ty = 2.0f * (qz * pnx);
    tz = 2.0f * (qx * pny - qy * pnx);
    d[0] = pnx - qw * tx + (qy * tz - qz * ty);
    d[1] = pny - qw * ty + (qz * tx - qx * tz);
    d[2] = 0.0f - qw * tz + (qx * ty - qy * tx);
    kb = w / 3.0f;
    bmax = s->gains.bias_max;
    for (i = 0; i < 3; i++)
        s->bias[i] = clip(s->bias[i] - kb * d[i], bmax);
}

static void height(est_state *s, const fc_sensor *sensor, uint32_t fields, float a_up, float dt)
{
    float hb, dtb, w, nu, a, k;
    if (s->height_valid) {
        float h = s->height_m, v = s->vz_up_m_s;
        a = a_up - s->acc_bias_up;
        h += dt * v + 0.5f * dt * dt * a;
        v += dt * a;
        s->height_m = h;
        s->vz_up_m_s = v;
    }
    if ((fields & FC_FIELDS_ABS_PRESSURE) && sensor->abs_pressure_hPa > 0.0f) {
        hb = est_baro_altitude_m(sensor->abs_pressure_hPa) - s->gains.ground_alt_m;
        if (!s->height_valid) {
            s->height_m = hb;
            s->vz_up_m_s = 0.0f;
            s->height_valid = 1;
            s->baro_t_us = sensor->t_us;
            return;
        }
        dtb = (float)(sensor->t_us - s->baro_t_us) * 1e-6f;
        s->baro_t_us = sensor->t_us;
        if (dtb <= 0.0f)
            return;
        w = s->gains.height_w_rad_s;
        nu = hb - s->height_m;
        k = 3.0f * w * dtb;
        s->height_m += (k < 1.0f ? k : 1.0f) * nu;
        s->vz_up_m_s += 3.0f * w * w * dtb * nu;
        s->acc_bias_up -= w * w * w * dtb * nu;
    }
}

void est_update(est_state *s, const fc_sensor *sensor)
{
    uint32_t fields = sensor->fields_updated;
    const float *accel = sensor->accel_B_m_s2;
    const float *mag = (fields & FC_FIELDS_MAG) ? sensor->mag_B_gauss : 0;
    const est_gains *gn;
    int64_t t_us = sensor->t_us, gap;
    float dt, g, qw, qx, qy, qz, ax, ay, az, cx, cy, cz, fx, fy, fz, gc[3], gx, gy, gz, px, py,
        pz, h, vx, vy, vz, nw, nx, ny, nz, n, tx, ty, tz, fnz;
    int gps_mode;
    if (fields & FC_FIELDS_RESET)
        est_reset(s);
    if (!s->ready) {
        if (fields & FC_FIELDS_ACCEL)
            align(s, accel, mag);
        s->gyro_prev[0] = sensor->gyro_B_rad_s[0];
        s->gyro_prev[1] = sensor->gyro_B_rad_s[1];
        s->gyro_prev[2] = sensor->gyro_B_rad_s[2];
        s->gyro_prev_valid = 1;
        s->t_prev_us = t_us;
        if (!s->ready)
            return;
    }
    gn = &s->gains;
    gap = t_us - s->t_prev_us;
    s->t_prev_us = t_us;
    if (gap == 0)
        dt = 0.0f;
    else
        dt = (gap > 0 && gap <= s->max_gap_us) ? (float)gap * 1e-6f : s->dt;
    g = s->g;
    qw = s->q[0];
    qx = s->q[1];
    qy = s->q[2];
    qz = s->q[3];
    ax = accel[0];
    ay = accel[1];
    az = accel[2];
    gps_mode = gn->vel_w_rad_s > 0.0f && s->gps_t_valid && t_us - s->gps_t_us < EST_GPS_STALE_US;
    cx = cy = cz = 0.0f;
    gc[0] = gc[1] = gc[2] = 0.0f;
    if (gps_mode) {
        s->mode = EST_MODE_GPS;
        if (s->tilt_rate_ticks > 0) {
            float rx = s->tilt_rate_N[0], ry = s->tilt_rate_N[1];
            s->tilt_rate_ticks -= 1;
            tx = 2.0f * (-qz * ry);
            ty = 2.0f * (qz * rx);
            tz = 2.0f * (qx * ry - qy * rx);
            gc[0] = rx - qw * tx + (qy * tz - qz * ty);
            gc[1] = ry - qw * ty + (qz * tx - qx * tz);
            gc[2] = 0.0f - qw * tz + (qx * ty - qy * tx);
        }
    } else if ((fields & FC_FIELDS_ACCEL) && gn->k_p > 0.0f) {
        float an = sqrtf(ax * ax + ay * ay + az * az);
        int ok = an > 0.0f && fabsf(an - g) <= gn->acc_gate * g;
        if (ok && gn->tilt_gate_rad > 0.0f)
            ok = 1.0f - 2.0f * (qx * qx + qy * qy) >= cosf(gn->tilt_gate_rad);
        if (ok) {
            float vax = -ax / an, vay = -ay / an, vaz = -az / an;
            float vhx = 2.0f * (qx * qz - qw * qy);
            float vhy = 2.0f * (qy * qz + qw * qx);
            float vhz = 1.0f - 2.0f * (qx * qx + qy * qy);
            float kp = gn->k_p;
            cx = kp * (vay * vhz - vaz * vhy);
            cy = kp * (vaz * vhx - vax * vhz);
            cz = kp * (vax * vhy - vay * vhx);
            s->mode = EST_MODE_ACCEL;
        } else {
            s->mode = EST_MODE_GYRO;
        }
    } else {
        s->mode = EST_MODE_GYRO;
    }
    if (mag != 0)
        magnetometer(s, mag);
    fx = fy = fz = 0.0f;
    if (s->yaw_from_mag && gn->k_mag > 0.0f) {
        float k = -gn->k_mag * s->mag_err;
        float mx_ = k * 2.0f * (qx * qz - qw * qy);
        float my_ = k * 2.0f * (qy * qz + qw * qx);
        float mz_ = k * (1.0f - 2.0f * (qx * qx + qy * qy));
        cx += mx_;
        cy += my_;
        cz += mz_;
        if (s->fast_heading_ticks > 0) {
            s->fast_heading_ticks -= 1;
            fx = EST_FAST_HEADING_GAIN * mx_;
            fy = EST_FAST_HEADING_GAIN * my_;
            fz = EST_FAST_HEADING_GAIN * mz_;
        }
    }
    if (gn->k_i > 0.0f && (cx != 0.0f || cy != 0.0f || cz != 0.0f)) {
        float ki = gn->k_i * dt, bmax = gn->bias_max;
        s->bias[0] = clip(s->bias[0] - ki * cx, bmax);
        s->bias[1] = clip(s->bias[1] - ki * cy, bmax);
        s->bias[2] = clip(s->bias[2] - ki * cz, bmax);
    }
    cx += fx;
    cy += fy;
    cz += fz;
    if (gps_mode) {
        cx += gc[0];
        cy += gc[1];
        cz += gc[2];
    }
    gx = sensor->gyro_B_rad_s[0];
    gy = sensor->gyro_B_rad_s[1];
    gz = sensor->gyro_B_rad_s[2];
    if (s->gyro_prev_valid) {
        px = s->gyro_prev[0];
        py = s->gyro_prev[1];
        pz = s->gyro_prev[2];
    } else {
        px = gx;
        py = gy;
        pz = gz;
    }
    s->gyro_prev[0] = gx;
    s->gyro_prev[1] = gy;
    s->gyro_prev[2] = gz;
    s->gyro_prev_valid = 1;
    s->omega[0] = gx - s->bias[0];
    s->omega[1] = gy - s->bias[1];
    s->omega[2] = gz - s->bias[2];
    /* q (x) exp_v((w_mean - b + c) dt / 2) */
    h = 0.5f * dt;
    vx = (0.5f * (gx + px) - s->bias[0] + cx) * h;
    vy = (0.5f * (gy + py) - s->bias[1] + cy) * h;
    vz = (0.5f * (gz + pz) - s->bias[2] + cz) * h;
    {
        /* from the q read at the top of the tick, as the Python filter */
        float v[3] = {vx, vy, vz}, q0[4] = {qw, qx, qy, qz}, e[4], p[4];
        quat_exp_v(v, e);
        quat_mul(q0, e, p);
        nw = p[0];
        nx = p[1];
        ny = p[2];
        nz = p[3];
    }
    n = 1.0f / sqrtf(nw * nw + nx * nx + ny * ny + nz * nz);
    if (nw < 0.0f)
        n = -n;
    qw = nw * n;
    qx = nx * n;
    qy = ny * n;
    qz = nz * n;
    s->q[0] = qw;
    s->q[1] = qx;
    s->q[2] = qy;
    s->q[3] = qz;
    /* specific force in NED: R f_B */
    tx = 2.0f * (qy * az - qz * ay);
    ty = 2.0f * (qz * ax - qx * az);
    tz = 2.0f * (qx * ay - qy * ax);
    fnz = az + qw * tz + (qx * ty - qy * tx);
    if (s->v_N_valid) {
        float fnx = ax + qw * tx + (qy * tz - qz * ty);
        float fny = ay + qw * ty + (qz * tx - qx * tz);
        s->v_N[0] += dt * fnx;
        s->v_N[1] += dt * fny;
        s->v_N[2] += dt * (fnz + g);
    }
    if (s->gps_pending) {
        s->gps_pending = 0;
        gps_epoch(s, &s->gps_fix);
    }
    height(s, sensor, fields, -(fnz + g), dt);
}
