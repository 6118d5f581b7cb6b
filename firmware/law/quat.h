/* Quaternion and SO(3) math in float (mirrors controller/law/quat.py; paper section II-A and
 * the Appendix).
 *
 * Hamilton convention, scalar first q = (w, x, y, z) = (q0, eps); q_NB rotates body (FRD)
 * vectors to NED: v_N = q (x) v_B (x) conj(q). Quaternions are float[4], vectors float[3];
 * outputs may alias inputs. Paper equations: product (2), rotation matrix (1), rotation (3),
 * short-way operator (5), geodesic distance (6), kinematics (7), logarithm (44)-(46).
 * log_v q = (alpha/2) n is HALF the rotation angle times the axis (paper_errata.md note 4).
 */
#ifndef QUADHIL_QUAT_H
#define QUADHIL_QUAT_H

/* Below this |eps| the logarithm uses the series (46) and the exponential its Taylor form,
 * as in the Python law (in float both forms agree to the last bit there). */
#define QUAT_SMALL 1e-6f

void quat_mul(const float a[4], const float b[4], float out[4]);   /* a (x) b  (2) */
void quat_conj(const float q[4], float out[4]);
float quat_norm(const float q[4]);
/* q/|q|; returns 0 for a zero or non-finite q (out untouched), 1 otherwise. */
int quat_normalize(const float q[4], float out[4]);
void quat_positive(const float q[4], float out[4]);                 /* q+ (5) */
void quat_dcm(const float q[4], float r[3][3]);                     /* rho(q) (1) */
void quat_rotate(const float q[4], const float v[3], float out[3]);     /* Ad_q v (3) */
void quat_rotate_inv(const float q[4], const float v[3], float out[3]); /* rho(q)^T v */
/* The error quaternion (14) q_e = conj(q_c) (x) q and R_BC a, R_BC b (rho(q_e)^T v):
 * out = (e0, e1, e2, e3, (R_BC a)xyz, (R_BC b)xyz). */
void quat_command_in_body(const float q[4], const float q_c[4], const float a_C[3],
                          const float b_C[3], float out[10]);
void quat_log_v(const float q[4], float out[3]);                    /* (44), (46) */
void quat_exp_v(const float v[3], float out[4]);
void quat_from_rotation_vector(const float phi[3], float out[4]);
void quat_to_rotation_vector(const float q[4], float out[3]);
/* Rotation by angle about axis (normalized here); returns 0 for a zero axis. */
int quat_from_axis_angle(const float axis[3], float angle_rad, float out[4]);
float quat_distance(const float q[4]);                              /* (6), [0, pi] */
float quat_angle_between(const float a[4], const float b[4]);
/* One step of (7) for a constant body rate: q (x) exp_v(omega dt/2), renormalized. */
void quat_integrate(const float q[4], const float omega_B_rad_s[3], float dt_s, float out[4]);
void quat_from_euler_zyx(float roll_rad, float pitch_rad, float yaw_rad, float out[4]);
void quat_to_euler_zyx(const float q[4], float rpy[3]);
float quat_tilt_cos(const float q[4]);

/* Mayhew-Sanfelice-Teel hysteresis for (.)+ (paper section III-D1, ref. [19]); a disabled
 * switch is the memoryless (5). */
typedef struct {
    int enabled;   /* 0: memoryless positive() */
    float delta;   /* half-width in q0, 0 <= delta < 1 */
    float h;       /* logic state +1 / -1 */
    int has_last;
    float last[4];
} quat_switch;

/* enabled with delta in [0, 1): returns 0 (switch untouched) for a delta outside. */
int quat_switch_init(quat_switch *s, int enabled, float delta);
void quat_switch_reset(quat_switch *s);
void quat_switch_apply(quat_switch *s, const float q[4], float out[4]);

#endif
