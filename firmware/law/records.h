/* Records of the HIL link, as the law sees them (mirrors hil_bridge/records.py).
 *
 * Frames and units are in the field names: body FRD, inertial NED, quaternions Hamilton
 * scalar-first (w, x, y, z) rotating body -> NED; SI units except where MAVLink fixes another
 * (gauss, hPa). Times are simulation microseconds (MAVLink time_usec). Plain data: the board
 * side fills them from the decoded MAVLink messages, the law never sees a byte of the wire.
 */
#ifndef QUADHIL_RECORDS_H
#define QUADHIL_RECORDS_H

#include <stdint.h>

/* HIL_SENSOR.fields_updated groups (PX4 SimulatorMavlink.hpp; DESIGN section 2). */
#define FC_FIELDS_ACCEL 0x7u
#define FC_FIELDS_GYRO 0x38u
#define FC_FIELDS_MAG 0x1C0u
#define FC_FIELDS_ABS_PRESSURE (1u << 9)
#define FC_FIELDS_BARO 0x1A00u /* abs_pressure | pressure_alt | temperature */
#define FC_FIELDS_IMU (FC_FIELDS_ACCEL | FC_FIELDS_GYRO)
#define FC_FIELDS_RESET (1u << 31) /* HIL_SENSOR_UPDATED_RESET */

#define FC_MODE_FLAG_CUSTOM_MODE_ENABLED 1u
#define FC_MODE_FLAG_SAFETY_ARMED 128u
#define FC_ACTUATOR_FLAG_LOCKSTEP 1u
#define FC_N_CONTROLS 16

/* One HIL_SENSOR (107) sample, simulator -> autopilot. */
typedef struct {
    int64_t t_us;            /* simulation time [us], strictly increasing */
    float accel_B_m_s2[3];   /* specific force, body FRD (level at rest: 0, 0, -9.81) */
    float gyro_B_rad_s[3];   /* body rate w.r.t. NED, body FRD */
    float mag_B_gauss[3];
    float abs_pressure_hPa;
    float diff_pressure_hPa;
    float pressure_alt_m;
    float temperature_degC;
    uint32_t fields_updated; /* FC_FIELDS_* groups holding a new sample */
} fc_sensor;

/* One HIL_GPS (113) fix: what the estimator uses of it. */
typedef struct {
    int64_t t_us;
    float vel_N_m_s[3]; /* north, east, down */
} fc_gps;

/* One HIL_STATE_QUATERNION (115): the plant's true state, for the "truth" estimator. */
typedef struct {
    int64_t t_us;
    float q_NB[4];
    float omega_B_rad_s[3];
    float alt_m;        /* AMSL [m] */
    float vel_N_m_s[3]; /* NED [m/s] */
} fc_truth;

/* One HIL_ACTUATOR_CONTROLS (93), autopilot -> simulator. */
typedef struct {
    int64_t t_us;                  /* time_usec of the sensor frame this answers */
    float controls[FC_N_CONTROLS]; /* motors 0..3: ESC commands u in [0, 1], profile order */
    uint32_t mode;                 /* MAV_MODE flags (bit 128 armed) */
    uint32_t flags;                /* bit 0: lockstep */
} fc_actuator;

#endif
