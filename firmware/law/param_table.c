/* Parameter lookup and range checks: see param_table.h (mirrors controller/law/param_table.py). */
#include "parameters.h"

#include <math.h>

static char upper(char c)
{
    return (c >= 'a' && c <= 'z') ? (char)(c - 'a' + 'A') : c;
}

int param_index_n(const char *name, int len)
{
    int i, k;
    if (name == 0)
        return -1;
    if (len > PARAM_NAME_LEN)
        len = PARAM_NAME_LEN;
    for (k = 0; k < len && name[k] != '\0'; k++) {
    }
    len = k;
    for (i = 0; i < PARAM_COUNT; i++) {
        const char *n = PARAM_SPECS[i].name;
        for (k = 0; k < len && n[k] != '\0' && upper(name[k]) == n[k]; k++) {
        }
        if (k == len && n[k] == '\0')
            return i;
    }
    return -1;
}

int param_index(const char *name)
{
    return param_index_n(name, PARAM_NAME_LEN);
}

const param_spec *param_spec_at(int i)
{
    return (i >= 0 && i < PARAM_COUNT) ? &PARAM_SPECS[i] : 0;
}

int param_check(int i, float value, float *out)
{
    const param_spec *s = param_spec_at(i);
    if (s == 0)
        return PARAM_ERR_UNKNOWN;
    if (isnan(value) || isinf(value))
        return PARAM_ERR_NOT_FINITE;
    if (s->kind == PARAM_INT && value != floorf(value))
        return PARAM_ERR_NOT_WHOLE;
    if (!(s->min_value <= value && value <= s->max_value))
        return PARAM_ERR_RANGE;
    if (out != 0)
        *out = value;
    return PARAM_OK;
}

const char *param_error_text(int code)
{
    switch (code) {
    case PARAM_OK:
        return "";
    case PARAM_ERR_UNKNOWN:
        return "unknown parameter";
    case PARAM_ERR_NOT_FINITE:
        return "value is not a finite number";
    case PARAM_ERR_NOT_WHOLE:
        return "value is not a whole number";
    case PARAM_ERR_RANGE:
        return "value outside the allowed range";
    default:
        return "unknown parameter error";
    }
}

void param_defaults(float *values)
{
    int i;
    for (i = 0; i < PARAM_COUNT; i++)
        values[i] = PARAM_SPECS[i].default_value;
}
