/* The flight core: one tick of the paper's controller (Fig. 2) and the vehicle's state
 * machine, in C (mirrors controller/core/flight_core.py FlightCore; the "paper" law only).
 *
 *   HIL_SENSOR -> estimator -> sequencer (q_r, h_sp) -> trajectory generator (20)
 *              -> baseline (24) -> MRAC (32) -> height hold -> allocation (13), (22)
 *              -> ESC map -> HIL_ACTUATOR_CONTROLS ; PCH motor model (37) -> MRAC (35), (36)
 *
 * Memory: static only. The caller owns one fc_core (e.g. `static fc_core core;`) and passes
 * it to every call; its contents are private (they may change between versions: use the
 * functions). Nothing here allocates, blocks, reads a clock or does I/O: time is the tick
 * time of the sensor records. All calls from one thread, between ticks.
 *
 * Use:
 *   fc_config cfg; fc_config_defaults(&cfg);          (edit cfg.design, cfg.estimator ...)
 *   fc_init(&core, &cfg);                              (FC_OK or an error code)
 *   fc_param_set(&core, P_ADAPTIVE, 1.0f);             (parameters.h indices; any time)
 *   fc_mission_load(&core, events, n); fc_set_mode(&core, FC_MODE_MISSION);
 *   fc_arm(&core);
 *   per HIL_SENSOR: [fc_set_gps(&core, &fix);] fc_step(&core, &sensor, truth_or_0, &act);
 *
 * Arming is accepted before any sensor data; on the first armed tick everything starts from
 * the current estimate (level reference with the current heading, height set point at the
 * current height, adaptive estimates at design values). Disarmed: all-zero controls and
 * mode without bit 128. Mission time = t_us - t_start_us (t_start = first armed tick).
 */
#ifndef QUADHIL_FLIGHT_CORE_H
#define QUADHIL_FLIGHT_CORE_H

#include <stdint.h>

#include "allocation.h"
#include "baseline.h"
#include "estimator.h"
#include "events.h"
#include "hedging.h"
#include "height.h"
#include "mrac.h"
#include "param_table.h"
#include "parameters.h"
#include "params.h"
#include "quat.h"
#include "records.h"
#include "sequencer.h"
#include "trajectory.h"

#define FC_AIRBORNE_HEIGHT_M 0.25f /* above this at arming the motor model starts at hover */
#define FC_TRUTH_STALE_US 20000    /* older ground truth: the complementary filter stands in */

/* Return codes (0 = OK; the command-style calls return FC_OK or why they refused). */
#define FC_OK 0
#define FC_ERR_TIME 1        /* fc_step: t_us does not follow the last tick (no RESET bit) */
#define FC_ERR_DESIGN 2      /* fc_init: design parameters invalid (fc_error_text) */
#define FC_ERR_CONFIG 3      /* fc_init: geometry, estimator or rate invalid */
#define FC_ERR_NO_MRAC 4     /* set_adaptation on a core built without augmentation */
#define FC_ERR_MODE 5        /* set_mode: not a supported mode */
#define FC_ERR_NO_SETPOINT 6 /* set_mode offboard before any set point */
#define FC_ERR_MISSION 7     /* mission load / set_current refused (see fc_error_text) */
#define FC_ERR_PARAM 8       /* parameter set refused (see fc_error_text) */
#define FC_ERR_ARG 9         /* a null or malformed argument */

/* PX4 main/sub modes; custom_mode = (main << 16) | (sub << 24) is what HEARTBEAT carries. */
#define FC_PX4_MAIN_AUTO 4
#define FC_PX4_MAIN_OFFBOARD 6
#define FC_PX4_MAIN_STABILIZED 7
#define FC_PX4_SUB_AUTO_LOITER 3
#define FC_PX4_SUB_AUTO_MISSION 4

typedef struct {
    uint8_t main, sub;
} fc_mode;

#define FC_MODE_STABILIZED ((fc_mode){FC_PX4_MAIN_STABILIZED, 0})
#define FC_MODE_MISSION ((fc_mode){FC_PX4_MAIN_AUTO, FC_PX4_SUB_AUTO_MISSION})
#define FC_MODE_HOLD ((fc_mode){FC_PX4_MAIN_AUTO, FC_PX4_SUB_AUTO_LOITER})
#define FC_MODE_OFFBOARD ((fc_mode){FC_PX4_MAIN_OFFBOARD, 0})

uint32_t fc_mode_custom(fc_mode m); /* (main << 16) | (sub << 24) */

#define FC_EST_FILTER 0 /* complementary filter on HIL_SENSOR */
#define FC_EST_TRUTH 1  /* HIL_STATE_QUATERNION (filter stands in when it is stale) */

/* What one vehicle flies (controller/core/setup.py VehicleSetup without events and parameter
 * overrides: load those with fc_mission_load and fc_param_set). */
typedef struct {
    design_params design;
    int geometry;   /* GEOM_PAPER or GEOM_PX4_QUAD_X */
    int estimator;  /* FC_EST_FILTER or FC_EST_TRUTH */
    int32_t rate_hz; /* [100, 4000], divides 1e6 */
    int augment;    /* 1: MRAC augmentation available (0: the baseline alone) */
} fc_config;

/* An offboard set point (SET_ATTITUDE_TARGET): an attitude or body rates, and the
 * normalized collective in [0, 1] (maps to thrust * 4 c_f,D w_max^2). */
typedef struct {
    int64_t t_us;
    int has_q;
    float q_NB_sp[4];
    int has_rates;
    float omega_B_sp_rad_s[3];
    float thrust;
} fc_offboard;

/* A snapshot for ground telemetry (controller/core/vehicle_api.py VehicleTelemetry); a field with
 * no value yet has its has_* flag 0. SI units, FRD/NED. */
typedef struct {
    int64_t t_us;
    int armed;
    fc_mode mode;
    int hil_connected;
    int has_estimate;
    float q_NB[4];
    float omega_B_rad_s[3];
    int has_command;
    float q_NB_cmd[4];
    float omega_B_cmd_rad_s[3];
    float thrust_cmd; /* normalized collective [0, 1] */
    int has_sensor;
    float accel_B_m_s2[3];
    float gyro_B_rad_s[3];
    float mag_B_gauss[3];
    float abs_pressure_hPa;
    float temperature_degC;
    float pressure_alt_m;
    int has_height;
    float height_m;
    float vz_up_m_s;
    int adaptive;
    float theta_hat[3];
    float lambda_hat[3];
    float tau_d_hat[3];
    int landed;
    int32_t mission_current;
    int32_t mission_count;
} fc_telemetry;

typedef struct {
    uint32_t ticks, bad_sensor_frames, truth_stale_ticks, non_increasing_time, refused_gains;
} fc_counters;

/* The vehicle log row of the last tick: the columns of controller.core.flight_core
 * VEHICLE_LOG_COLUMNS after t_us and mission_t_us (names: fc_log_column(i)). */
#define FC_LOG_N 57

#include "flight_core_state.h"

void fc_config_defaults(fc_config *cfg);
/* Build the core (every parameter at its default). FC_OK, FC_ERR_DESIGN or FC_ERR_CONFIG
 * (fc_error_text(core) says which field). */
int fc_init(fc_core *core, const fc_config *cfg);
/* sizeof(fc_core), for callers that allocate it from outside C (ctypes). */
uint32_t fc_core_size(void);

/* One tick: a HIL_SENSOR record (and the latest ground truth, or 0) in, the actuator record
 * that answers it out. FC_OK, or FC_ERR_TIME (out untouched, counted). */
int fc_step(fc_core *core, const fc_sensor *sensor, const fc_truth *truth, fc_actuator *out);
/* The latest HIL_GPS fix, for the estimator's velocity aiding. */
void fc_set_gps(fc_core *core, const fc_gps *gps);
/* n ticks in one call (replays, timing from outside C): for each k, fc_set_gps(gps + k) when
 * has_gps && has_gps[k], then fc_step(sensors + k, 0, out + k). Each of out (n answers),
 * log_times (2n: t_us, mission_t_us) and log_values (n * FC_LOG_N, fc_log_row) may be 0.
 * Returns the number of ticks stepped (< n: tick n failed, see fc_step). */
int32_t fc_replay(fc_core *core, const fc_sensor *sensors, const fc_gps *gps,
                  const uint8_t *has_gps, int32_t n, fc_actuator *out, int64_t *log_times,
                  float *log_values);

int fc_arm(fc_core *core);
int fc_disarm(fc_core *core);
int fc_is_armed(const fc_core *core);
int fc_set_adaptation(fc_core *core, int enabled);
int fc_set_mode(fc_core *core, fc_mode mode);
fc_mode fc_get_mode(const fc_core *core);
/* FC_ERR_ARG for a set point with neither attitude nor rates. */
int fc_set_offboard_setpoint(fc_core *core, const fc_offboard *sp);

/* Replace the mission (items in upload order, times not decreasing). */
int fc_mission_load(fc_core *core, const fc_event *events, int32_t n);
int fc_mission_clear(fc_core *core);
int fc_mission_set_current(fc_core *core, int32_t seq);
int32_t fc_mission_count(const fc_core *core);
int32_t fc_mission_current(const fc_core *core);
/* Copy of item i of the loaded mission into *out; FC_ERR_ARG when out of range. */
int fc_mission_item(const fc_core *core, int32_t i, fc_event *out);
/* Indices of the mission items run since the last call (MISSION_ITEM_REACHED). */
int32_t fc_mission_pop_reached(fc_core *core, int32_t *out, int32_t max);

/* The parameter table (indices P_* of parameters.h, PARAM_COUNT of them; names and specs:
 * param_index, param_spec_at). A change is applied before the next tick (gains rebuilt,
 * state kept), as FlightCore.params_changed. */
float fc_param_get(const fc_core *core, int index);
/* FC_OK (and *stored the value kept: whole for ints; may be 0), or FC_ERR_PARAM. */
int fc_param_set(fc_core *core, int index, float value, float *stored);
uint32_t fc_params_version(const fc_core *core);

void fc_get_telemetry(const fc_core *core, fc_telemetry *out);
const fc_counters *fc_get_counters(const fc_core *core);
/* The log row of the last tick: t_us, mission_t_us (-1 disarmed) and FC_LOG_N values. */
void fc_log_row(const fc_core *core, int64_t *t_us, int64_t *mission_t_us, float *values);
const char *fc_log_column(int i);
/* What the last refused call refused (a static string; "" when nothing was refused). */
const char *fc_error_text(const fc_core *core);

#endif
