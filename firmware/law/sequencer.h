/* The onboard mission sequencer (mirrors controller/law/sequencer.py): controller events at exact
 * ticks of mission time; set points in Euler angles [rad] and height [m].
 */
#ifndef QUADHIL_SEQUENCER_H
#define QUADHIL_SEQUENCER_H

#include <stdint.h>

#include "events.h"

#define SEQ_MAX_ITEMS 128

/* Return codes of seq_load / seq_set_current. */
#define SEQ_OK 0
#define SEQ_ERR_ORDER 1   /* an item before its predecessor in time */
#define SEQ_ERR_KIND 2    /* not a controller event */
#define SEQ_ERR_FULL 3    /* more than SEQ_MAX_ITEMS */
#define SEQ_ERR_RANGE 4   /* set_current outside 0..count */

typedef struct {
    fc_event items[SEQ_MAX_ITEMS];
    int32_t count;
    int32_t current;
    int32_t reached[SEQ_MAX_ITEMS];
    int32_t n_reached;
    uint32_t reached_lost; /* reached indices dropped because nobody popped them */
    float roll_rad, pitch_rad, yaw_rad;
    int height_valid;
    float height_sp_m;
    int train_active;
    fc_event train;
    float train_base;
    float pulse_offset;
    uint32_t version; /* increases whenever the reference attitude changes */
} seq_state;

void seq_init(seq_state *s);
/* Replace the mission; on error *bad is the offending item (untouched mission). */
int seq_load(seq_state *s, const fc_event *events, int32_t n, int32_t *bad);
void seq_clear(seq_state *s);
int seq_set_current(seq_state *s, int32_t seq);
/* Indices of the items run since the last call, at most max; returns how many. */
int32_t seq_pop_reached(seq_state *s, int32_t *out, int32_t max);
int seq_done(const seq_state *s);
void seq_hold(seq_state *s, float roll_rad, float pitch_rad, float yaw_rad, int height_valid,
              float height_sp_m);
void seq_stop_pulses(seq_state *s);
float seq_roll_ref_rad(const seq_state *s);
/* Run the items due at mission_t_us and the pulse edges; the indices of the items run go to
 * ran[0..max) (the flight core acts on EV_ADAPTATION); returns how many ran. */
int32_t seq_step(seq_state *s, int64_t mission_t_us, int32_t *ran, int32_t max);

#endif
