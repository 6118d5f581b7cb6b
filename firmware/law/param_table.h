/* The parameter table: every gain and switch by MAVLink name (mirrors
 * controller/law/param_table.py). The specs are generated from controller/core/parameters.py into
 * parameters.c (firmware/tools/gen_params.py); the values live in the caller's storage
 * (the flight core owns one array of PARAM_COUNT floats). Names are at most 16 characters,
 * matched without regard to case; int parameters take whole numbers (booleans 0/1).
 */
#ifndef QUADHIL_PARAM_TABLE_H
#define QUADHIL_PARAM_TABLE_H

#define PARAM_NAME_LEN 16
#define PARAM_FLOAT 0
#define PARAM_INT 1

typedef struct {
    const char *name;      /* MAVLink param_id, upper case */
    float default_value;
    float min_value;
    float max_value;
    int kind;              /* PARAM_FLOAT or PARAM_INT */
    const char *unit;
    const char *description; /* UTF-8 */
} param_spec;

/* Return codes of param_check / fc_param_set. */
#define PARAM_OK 0
#define PARAM_ERR_UNKNOWN 1    /* no such name or index */
#define PARAM_ERR_NOT_FINITE 2 /* NaN or infinite */
#define PARAM_ERR_NOT_WHOLE 3  /* int parameter, fractional value */
#define PARAM_ERR_RANGE 4      /* outside [min, max] */

/* Index of ``name`` (NUL-terminated or up to 16 characters, case-insensitive), or -1. */
int param_index(const char *name);
/* Index of the first ``len`` characters of ``name`` (MAVLink param_id: 16 bytes, NUL-padded
 * only when shorter), or -1. */
int param_index_n(const char *name, int len);
/* The spec of index i, or 0 when out of range. */
const param_spec *param_spec_at(int i);
/* Check ``value`` for parameter i: PARAM_OK and *out the stored value (whole for ints), or
 * a PARAM_ERR_* code. */
int param_check(int i, float value, float *out);
/* A short text for a PARAM_* code. */
const char *param_error_text(int code);
/* Every default into values[PARAM_COUNT]. */
void param_defaults(float *values);

#endif
