/* The onboard mission sequencer: see sequencer.h (mirrors controller/law/sequencer.py). */
#include "sequencer.h"

void seq_init(seq_state *s)
{
    s->count = 0;
    s->current = 0;
    s->n_reached = 0;
    s->reached_lost = 0;
    s->roll_rad = s->pitch_rad = s->yaw_rad = 0.0f;
    s->height_valid = 0;
    s->height_sp_m = 0.0f;
    s->train_active = 0;
    s->train_base = 0.0f;
    s->pulse_offset = 0.0f;
    s->version = 0;
}

int seq_load(seq_state *s, const fc_event *events, int32_t n, int32_t *bad)
{
    int32_t i;
    if (bad != 0)
        *bad = -1;
    if (n < 0 || n > SEQ_MAX_ITEMS) {
        if (bad != 0)
            *bad = SEQ_MAX_ITEMS;
        return SEQ_ERR_FULL;
    }
    for (i = 1; i < n; i++)
        if (events[i].t_us < events[i - 1].t_us) {
            if (bad != 0)
                *bad = i;
            return SEQ_ERR_ORDER;
        }
    for (i = 0; i < n; i++)
        if (events[i].kind < EV_ATTITUDE_STEP || events[i].kind > EV_HEIGHT_STEP) {
            if (bad != 0)
                *bad = i;
            return SEQ_ERR_KIND;
        }
    for (i = 0; i < n; i++)
        s->items[i] = events[i];
    s->count = n;
    s->current = 0;
    s->n_reached = 0;
    return SEQ_OK;
}

void seq_clear(seq_state *s)
{
    seq_load(s, 0, 0, 0);
    seq_stop_pulses(s);
}

int seq_set_current(seq_state *s, int32_t seq)
{
    if (seq < 0 || seq > s->count)
        return SEQ_ERR_RANGE;
    s->current = seq;
    return SEQ_OK;
}

int32_t seq_pop_reached(seq_state *s, int32_t *out, int32_t max)
{
    int32_t n = s->n_reached < max ? s->n_reached : max, i;
    for (i = 0; i < n; i++)
        out[i] = s->reached[i];
    for (i = n; i < s->n_reached; i++) /* the rest stays for the next call */
        s->reached[i - n] = s->reached[i];
    s->n_reached -= n;
    return n;
}

int seq_done(const seq_state *s)
{
    return s->current >= s->count && !s->train_active;
}

void seq_hold(seq_state *s, float roll_rad, float pitch_rad, float yaw_rad, int height_valid,
              float height_sp_m)
{
    seq_stop_pulses(s);
    s->roll_rad = roll_rad;
    s->pitch_rad = pitch_rad;
    s->yaw_rad = yaw_rad;
    s->height_valid = height_valid;
    s->height_sp_m = height_sp_m;
    s->version += 1;
}

void seq_stop_pulses(seq_state *s)
{
    if (s->train_active || s->pulse_offset != 0.0f) {
        s->train_active = 0;
        s->pulse_offset = 0.0f;
        s->roll_rad = s->train_base;
        s->version += 1;
    }
}

float seq_roll_ref_rad(const seq_state *s)
{
    return s->roll_rad + s->pulse_offset;
}

static int64_t floor_div(int64_t a, int64_t b)
{
    int64_t q = a / b;
    if ((a % b != 0) && ((a < 0) != (b < 0)))
        q -= 1;
    return q;
}

int32_t seq_step(seq_state *s, int64_t mission_t_us, int32_t *ran, int32_t max)
{
    int32_t n_ran = 0;
    while (s->current < s->count && s->items[s->current].t_us <= mission_t_us) {
        const fc_event *ev = &s->items[s->current];
        if (s->n_reached < SEQ_MAX_ITEMS)
            s->reached[s->n_reached++] = s->current;
        else
            s->reached_lost += 1;
        if (n_ran < max)
            ran[n_ran++] = s->current;
        s->current += 1;
        if (ev->kind == EV_ATTITUDE_STEP) {
            seq_stop_pulses(s);
            s->roll_rad = ev->roll_rad;
            s->pitch_rad = ev->pitch_rad;
            s->yaw_rad = ev->yaw_rad;
            s->version += 1;
        } else if (ev->kind == EV_ROLL_PULSES) {
            seq_stop_pulses(s);
            s->train = *ev;
            s->train_active = 1;
            s->train_base = s->roll_rad;
        } else if (ev->kind == EV_HEIGHT_STEP) {
            s->height_valid = 1;
            s->height_sp_m = ev->height_m;
        }
    }
    if (s->train_active) {
        const fc_event *tr = &s->train;
        float offset = 0.0f;
        int64_t dt = mission_t_us - tr->t_us;
        int64_t period = tr->width_us + tr->gap_us;
        int64_t k = period > 0 ? floor_div(dt, period) : 0;
        if (dt >= (int64_t)(tr->count - 1) * period + tr->width_us) {
            s->train_active = 0; /* the last pulse has ended */
        } else if (dt - k * period < tr->width_us) {
            float sign = (tr->alternate && (k % 2 != 0)) ? -1.0f : 1.0f;
            offset = sign * tr->amplitude_rad;
        }
        if (offset != s->pulse_offset) {
            s->pulse_offset = offset;
            s->version += 1;
        }
        if (!s->train_active)
            s->roll_rad = s->train_base;
    }
    return n_ran;
}
