/* The firmware's own counters: bad input on each link (counted and skipped, never acted
 * on), the lockstep bookkeeping and the ground protocols. Read with fw_app_counters(); the
 * host board prints them as JSON when it stops; the ground link streams the bad-input sums
 * in SYS_STATUS (errors_comm, drop_rate_comm, errors_count1..4).
 */
#ifndef QUADHIL_FW_COUNTERS_H
#define QUADHIL_FW_COUNTERS_H

#include <stdint.h>

typedef struct {
    uint32_t bytes_in, frames_in;          /* good frames */
    uint32_t bytes_out, frames_out;
    uint32_t bytes_dropped;                /* board_write could not take them */
    uint32_t crc_errors;                   /* frames with a wrong checksum (or unknown id) */
    uint32_t parse_errors;                 /* garbage: bad length, flags, buffer overrun */
    uint32_t foreign_system;               /* frames from another system than the link's peer */
    uint32_t not_for_us;                   /* addressed to another system or component */
    uint32_t unknown;                      /* message types this link does not handle */
} fw_link_counters;

typedef struct {
    fw_link_counters link[2]; /* board_link order: HIL, GROUND */
    /* HIL link */
    uint32_t sensor_frames;    /* distinct HIL_SENSOR (id 0) frames answered */
    uint32_t duplicate_sensor; /* a repeated time_usec: answered again with the same reply */
    uint32_t stale_sensor;     /* older than the last: not answered */
    uint32_t other_sensor_id;  /* HIL_SENSOR of another instance (id != 0): ignored */
    uint32_t refused_ticks;    /* the flight core refused the frame (FC_ERR_TIME) */
    uint32_t gps_frames, truth_frames;
    uint32_t links_lost;       /* no HIL_SENSOR for FW_LINK_TIMEOUT_US once it flowed */
    uint32_t tick_us_max;      /* longest tick, decode .. encode [us of board_micros] */
    uint64_t tick_us_total;
    /* ground link */
    uint32_t commands, commands_duplicate, commands_unsupported, commands_refused;
    uint32_t params_sent, params_set, params_rejected, params_unknown;
    uint32_t mission_uploads, mission_items_in, mission_rejected, mission_duplicates;
    uint32_t statustexts;
} fw_counters;

#endif
