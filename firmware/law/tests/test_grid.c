/* The 64-pair convergence grid (PX4 AttitudeControlTest style, as
 * tests/controller/test_ctl_baseline.py) flown with the C baseline (24): the rigid body is
 * integrated in double by RK4 (test code, not the law), the torque comes from bl_torque in
 * float32, both memoryless and hysteretic (.)+, the sign of q flipped every tick.
 *
 * Float32 tolerances: the law sees q rounded to float32, so its error quaternion carries an
 * absolute error of a few eps = 1.2e-7 per component and V = k_q |log_v q_e+|^2 + |w_BC|^2/2
 * a noise floor of about 2 k_q |log_v| 1e-7 (below 1e-9 of V(0) near convergence): "V never
 * increases" is checked to 1e-6 V(0) + 1e-9 (the double law: 1e-12 V(0)); convergence to
 * 1e-4 rad after 1.5 s and no unwinding to 1e-6 rad, as for the double law. */
#include <math.h>

#include "baseline.h"
#include "test_grid.h"

#define J_X 6.5e-3
#define J_Y 6.5e-3
#define J_Z 1.2e-2
#define GRID_DT 2e-3
#define GRID_STEPS 750

static const double JD[3] = {J_X, J_Y, J_Z};

static void axis_angle(double x, double y, double z, double deg, double q[4])
{
    double n = sqrt(x * x + y * y + z * z), a = deg * 3.14159265358979323846 / 180.0;
    q[0] = cos(0.5 * a);
    q[1] = sin(0.5 * a) * x / n;
    q[2] = sin(0.5 * a) * y / n;
    q[3] = sin(0.5 * a) * z / n;
}

static void euler(double r, double p, double y, double q[4])
{
    double k = 3.14159265358979323846 / 360.0;
    double cr = cos(r * k), sr = sin(r * k), cp = cos(p * k), sp = sin(p * k), cy = cos(y * k),
           sy = sin(y * k);
    q[0] = cy * cp * cr + sy * sp * sr;
    q[1] = cy * cp * sr - sy * sp * cr;
    q[2] = cy * sp * cr + sy * cp * sr;
    q[3] = sy * cp * cr - cy * sp * sr;
}

static void attitudes(double a[8][4])
{
    a[0][0] = 1.0;
    a[0][1] = a[0][2] = a[0][3] = 0.0;
    axis_angle(1, 0, 0, 179.0, a[1]);
    axis_angle(0, 1, 0, -179.0, a[2]);
    axis_angle(0, 0, 1, 179.0, a[3]);
    axis_angle(1, 1, 1, 120.0, a[4]);
    euler(30, -60, 100, a[5]);
    euler(-150, 20, -45, a[6]);
    axis_angle(0.2, -0.7, 0.4, 90.0, a[7]);
}

/* geodesic distance between a and b [rad] */
static double angle_between(const double a[4], const double b[4])
{
    double w = a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3];
    double x = a[0] * b[1] - a[1] * b[0] - a[2] * b[3] + a[3] * b[2];
    double y = a[0] * b[2] + a[1] * b[3] - a[2] * b[0] - a[3] * b[1];
    double z = a[0] * b[3] - a[1] * b[2] + a[2] * b[1] - a[3] * b[0];
    return 2.0 * atan2(sqrt(x * x + y * y + z * z), fabs(w));
}

static void torque(bl_state *law, const float goal[4], const double q[4], const double w[3],
                   double tau[3])
{
    static const float zero[3] = {0.0f, 0.0f, 0.0f};
    float qf[4], wf[3], t[3];
    int i;
    for (i = 0; i < 4; i++)
        qf[i] = (float)q[i];
    for (i = 0; i < 3; i++)
        wf[i] = (float)w[i];
    bl_torque(law, qf, wf, goal, zero, zero, t);
    for (i = 0; i < 3; i++)
        tau[i] = (double)t[i];
}

static double lyapunov(const bl_state *law)
{
    double v = 0.0;
    int i;
    for (i = 0; i < 3; i++)
        v += (double)law->k_q * (double)law->log_e[i] * (double)law->log_e[i]
             + 0.5 * (double)law->omega_bc[i] * (double)law->omega_bc[i];
    return v;
}

/* derivative of (q, w) under torque tau (held over the step, as the tick's zero-order hold) */
static void deriv(const double q[4], const double w[3], const double tau[3], double dq[4],
                  double dw[3])
{
    double h[3];
    int k;
    dq[0] = 0.5 * (-q[1] * w[0] - q[2] * w[1] - q[3] * w[2]);
    dq[1] = 0.5 * (q[0] * w[0] + q[2] * w[2] - q[3] * w[1]);
    dq[2] = 0.5 * (q[0] * w[1] - q[1] * w[2] + q[3] * w[0]);
    dq[3] = 0.5 * (q[0] * w[2] + q[1] * w[1] - q[2] * w[0]);
    for (k = 0; k < 3; k++)
        h[k] = JD[k] * w[k];
    dw[0] = (tau[0] - (w[1] * h[2] - w[2] * h[1])) / JD[0];
    dw[1] = (tau[1] - (w[2] * h[0] - w[0] * h[2])) / JD[1];
    dw[2] = (tau[2] - (w[0] * h[1] - w[1] * h[0])) / JD[2];
}

/* One case: returns 0 when V, convergence and no-unwinding hold. */
static int fly_case(const double start[4], const double goal[4], int hysteretic,
                    double *d0_out)
{
    static const float j[3] = {6.5e-3f, 6.5e-3f, 1.2e-2f};
    bl_state law;
    quat_switch sw;
    float goal_f[4];
    double q[4], w[3] = {0, 0, 0}, tau[3], v0, v_prev, v, d0, d, n;
    double k1q[4], k2q[4], k3q[4], k4q[4], k1w[3], k2w[3], k3w[3], k4w[3], tq[4], tw[3];
    int step, i, bad = 0;
    quat_switch_init(&sw, hysteretic, 0.2f);
    bl_init(&law, j, 300.0f, 17.0f, &sw);
    for (i = 0; i < 4; i++) {
        goal_f[i] = (float)goal[i];
        q[i] = start[i];
    }
    torque(&law, goal_f, q, w, tau);
    v0 = v_prev = lyapunov(&law);
    d0 = angle_between(goal, q);
    *d0_out = d0;
    for (step = 0; step < GRID_STEPS; step++) {
        /* RK4 with the law evaluated at each stage (as the Python grid) */
        torque(&law, goal_f, q, w, tau);
        deriv(q, w, tau, k1q, k1w);
        for (i = 0; i < 4; i++)
            tq[i] = q[i] + 0.5 * GRID_DT * k1q[i];
        for (i = 0; i < 3; i++)
            tw[i] = w[i] + 0.5 * GRID_DT * k1w[i];
        torque(&law, goal_f, tq, tw, tau);
        deriv(tq, tw, tau, k2q, k2w);
        for (i = 0; i < 4; i++)
            tq[i] = q[i] + 0.5 * GRID_DT * k2q[i];
        for (i = 0; i < 3; i++)
            tw[i] = w[i] + 0.5 * GRID_DT * k2w[i];
        torque(&law, goal_f, tq, tw, tau);
        deriv(tq, tw, tau, k3q, k3w);
        for (i = 0; i < 4; i++)
            tq[i] = q[i] + GRID_DT * k3q[i];
        for (i = 0; i < 3; i++)
            tw[i] = w[i] + GRID_DT * k3w[i];
        torque(&law, goal_f, tq, tw, tau);
        deriv(tq, tw, tau, k4q, k4w);
        for (i = 0; i < 4; i++)
            q[i] += GRID_DT / 6.0 * (k1q[i] + 2.0 * k2q[i] + 2.0 * k3q[i] + k4q[i]);
        for (i = 0; i < 3; i++)
            w[i] += GRID_DT / 6.0 * (k1w[i] + 2.0 * k2w[i] + 2.0 * k3w[i] + k4w[i]);
        n = sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
        for (i = 0; i < 4; i++)
            q[i] = -q[i] / n; /* the same rotation, the other representation */
        torque(&law, goal_f, q, w, tau);
        v = lyapunov(&law);
        if (v - v_prev > 1e-6 * v0 + 1e-9)
            bad |= 1;
        v_prev = v;
        d = angle_between(goal, q);
        if (d > d0 + 1e-6)
            bad |= 2;
    }
    if (!(angle_between(goal, q) < 1e-4))
        bad |= 4;
    return bad;
}

void test_grid(int *checks, int *failures, void (*report)(const char *what, int i, int bad))
{
    double a[8][4], d0, d0_max = 0.0;
    int s, g, h;
    attitudes(a);
    for (h = 0; h < 2; h++)
        for (s = 0; s < 8; s++)
            for (g = 0; g < 8; g++) {
                int bad = fly_case(a[s], a[g], h, &d0);
                *checks += 1;
                if (d0 > d0_max)
                    d0_max = d0;
                if (bad) {
                    *failures += 1;
                    report(h ? "grid (hysteretic)" : "grid (memoryless)", s * 8 + g, bad);
                }
            }
    *checks += 1;
    if (!(d0_max > 178.9 * 3.14159265358979323846 / 180.0)) {
        *failures += 1;
        report("grid: no case starts 179 deg away", 0, 0);
    }
}
