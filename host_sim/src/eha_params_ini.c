/*
 * Plant parameter INI files (eha_params_ini.h).  Host only: stdio.
 *
 * Files are read with eha_ini_parse() (sim/ini_lines.h), the reader of every
 * INI file of the project: it refuses repeated sections and keys, keys before
 * the first section, continuation lines and lines it cannot hold.
 */
#include "sim/eha_params_ini.h"

#include <errno.h>
#include <math.h>
#include "sim/ini_lines.h"
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef enum {
    DOM_POS,     /* > 0 */
    DOM_NONNEG,  /* >= 0 */
    DOM_FRAC,    /* [0, 0.5) */
    DOM_ENUM     /* valve_set name */
} domain_t;

typedef struct {
    const char *section;
    const char *key;
    size_t offset;       /* offsetof the double in eha_params_t (unused for DOM_ENUM) */
    double scale;        /* SI value = printed value * scale */
    eha_param_id_t id;
    domain_t dom;
} param_key_t;

#define F(member) offsetof(eha_params_t, member)

/* Order = order of params/eha_default.ini. */
static const param_key_t KEYS[] = {
    { "cylinder", "piston_diameter_m", F(piston_diameter_m), 1.0, EHA_P_PISTON_DIAMETER, DOM_POS },
    { "cylinder", "rod_diameter_m", F(rod_diameter_m), 1.0, EHA_P_ROD_DIAMETER, DOM_POS },
    { "cylinder", "stroke_m", F(stroke_m), 1.0, EHA_P_STROKE, DOM_POS },
    { "cylinder", "dead_volume_head_m3", F(dead_volume_head_m3), 1.0, EHA_P_DEAD_VOLUME_HEAD, DOM_POS },
    { "cylinder", "dead_volume_rod_m3", F(dead_volume_rod_m3), 1.0, EHA_P_DEAD_VOLUME_ROD, DOM_POS },
    { "cylinder", "internal_leakage_m3_per_s_per_pa", F(cyl_leakage_m3_per_s_pa), 1.0, EHA_P_CYL_LEAKAGE, DOM_NONNEG },
    { "mechanics", "mass_kg", F(mass_kg), 1.0, EHA_P_MASS, DOM_POS },
    { "mechanics", "viscous_friction_n_per_m_per_s", F(viscous_n_s_per_m), 1.0, EHA_P_VISCOUS, DOM_NONNEG },
    { "mechanics", "coulomb_friction_n", F(coulomb_n), 1.0, EHA_P_COULOMB, DOM_NONNEG },
    { "mechanics", "stribeck_friction_n", F(stribeck_n), 1.0, EHA_P_STRIBECK, DOM_NONNEG },
    { "mechanics", "stribeck_velocity_m_per_s", F(stribeck_velocity_m_s), 1.0, EHA_P_STRIBECK_VELOCITY, DOM_POS },
    { "mechanics", "friction_smoothing_velocity_m_per_s", F(friction_smooth_velocity_m_s), 1.0, EHA_P_FRICTION_SMOOTH, DOM_POS },
    { "mechanics", "endstop_stiffness_n_per_mm", F(endstop_stiffness_n_per_m), EHA_NM_PER_N_MM, EHA_P_ENDSTOP_STIFFNESS, DOM_POS },
    { "mechanics", "endstop_damping_n_per_m_per_s", F(endstop_damping_n_s_per_m), 1.0, EHA_P_ENDSTOP_DAMPING, DOM_NONNEG },
    { "mechanics", "ambient_pressure_abs_bar", F(ambient_pressure_pa), EHA_PA_PER_BAR, EHA_P_AMBIENT_PRESSURE, DOM_POS },
    { "fluid", "bulk_modulus_pa", F(bulk_modulus_pa), 1.0, EHA_P_BULK_MODULUS, DOM_POS },
    { "fluid", "free_air_fraction_ratio", F(free_air_fraction), 1.0, EHA_P_FREE_AIR, DOM_FRAC },
    { "fluid", "vapour_pressure_abs_bar", F(vapour_pressure_pa), EHA_PA_PER_BAR, EHA_P_VAPOUR_PRESSURE, DOM_NONNEG },
    { "reservoir", "charge_pressure_abs_bar", F(charge_pressure_pa), EHA_PA_PER_BAR, EHA_P_CHARGE_PRESSURE, DOM_POS },
    { "valves", "valve_set", 0, 1.0, EHA_P_VALVE_SET, DOM_ENUM },
    { "valves", "check_crack_bar", F(check_crack_pa), EHA_PA_PER_BAR, EHA_P_CHECK_CRACK, DOM_NONNEG },
    { "valves", "check_gradient_lpm_per_bar", F(check_gradient_m3_per_s_pa), EHA_M3S_PER_LPM_BAR, EHA_P_CHECK_GRADIENT, DOM_POS },
    { "valves", "relief_crack_bar", F(relief_crack_pa), EHA_PA_PER_BAR, EHA_P_RELIEF_CRACK, DOM_POS },
    { "valves", "relief_gradient_lpm_per_bar", F(relief_gradient_m3_per_s_pa), EHA_M3S_PER_LPM_BAR, EHA_P_RELIEF_GRADIENT, DOM_POS },
    { "valves", "pocv_pilot_ratio", F(pocv_pilot_ratio), 1.0, EHA_P_POCV_PILOT_RATIO, DOM_POS },
    { "valves", "pocv_opening_range_bar", F(pocv_opening_range_pa), EHA_PA_PER_BAR, EHA_P_POCV_OPENING_RANGE, DOM_POS },
    { "valves", "pocv_pilot_time_constant_s", F(pocv_pilot_time_constant_s), 1.0, EHA_P_POCV_PILOT_TIME, DOM_POS },
    { "pump", "displacement_cc_per_rev", F(pump_displacement_m3_per_rad), EHA_M3RAD_PER_CC_REV, EHA_P_PUMP_DISPLACEMENT, DOM_POS },
    { "pump", "leakage_m3_per_s_per_pa", F(pump_leakage_m3_per_s_pa), 1.0, EHA_P_PUMP_LEAKAGE, DOM_NONNEG },
    { "motor", "time_constant_s", F(motor_time_constant_s), 1.0, EHA_P_MOTOR_TIME_CONSTANT, DOM_POS },
    { "motor", "speed_limit_rpm", F(motor_speed_limit_rad_s), EHA_RADS_PER_RPM, EHA_P_MOTOR_SPEED_LIMIT, DOM_POS },
    { "motor", "accel_limit_rad_per_s2", F(motor_accel_limit_rad_s2), 1.0, EHA_P_MOTOR_ACCEL_LIMIT, DOM_POS },
    { "solver", "substep_max_s", F(substep_max_s), 1.0, EHA_P_SUBSTEP_MAX, DOM_POS },
};
#undef F

#define NKEYS (sizeof(KEYS) / sizeof(KEYS[0]))

/* Format a message into err[errlen] if the caller gave a buffer (a macro, not
 * a varargs function: C99 variadic macros keep the format checkable). */
#define msg(err, errlen, ...)                                                   \
    do {                                                                        \
        if ((err) != NULL && (errlen) > 0) {                                    \
            (void)snprintf((err), (errlen), __VA_ARGS__);                       \
        }                                                                       \
    } while (0)

static const param_key_t *find_key(const char *section, const char *key)
{
    size_t i;
    for (i = 0; i < NKEYS; ++i) {
        if (strcmp(KEYS[i].section, section) == 0 && strcmp(KEYS[i].key, key) == 0) {
            return &KEYS[i];
        }
    }
    return NULL;
}

static int known_section(const char *section)
{
    size_t i;
    for (i = 0; i < NKEYS; ++i) {
        if (strcmp(KEYS[i].section, section) == 0) {
            return 1;
        }
    }
    return 0;
}

int eha_params_set(eha_params_t *p, const char *section, const char *key, const char *value,
                   char *err, size_t errlen)
{
    const param_key_t *k;
    double v = 0.0;
    if (p == NULL || section == NULL || key == NULL || value == NULL) {
        msg(err, errlen, "null argument");
        return EHA_ERR_NULL;
    }
    if (!known_section(section)) {
        msg(err, errlen, "[%s] %s: unknown section", section, key);
        return EHA_ERR_ARG;
    }
    k = find_key(section, key);
    if (k == NULL) {
        msg(err, errlen, "[%s] %s: unknown key", section, key);
        return EHA_ERR_ARG;
    }
    if (k->dom == DOM_ENUM) {
        if (strcmp(value, "literal") == 0) {
            p->valve_set = EHA_VALVES_LITERAL;
        } else if (strcmp(value, "pocv") == 0) {
            p->valve_set = EHA_VALVES_POCV;
        } else {
            msg(err, errlen, "[%s] %s: '%s' is not one of: literal, pocv", section, key, value);
            return EHA_ERR_NONFINITE;
        }
        return EHA_OK;
    }
    if (!eha_ini_number(value, &v)) {
        msg(err, errlen, "[%s] %s: '%s' is not a decimal number", section, key, value);
        return EHA_ERR_NONFINITE;
    }
    v *= k->scale;
    if (!isfinite(v)) {
        msg(err, errlen, "[%s] %s: '%s' is not a finite number", section, key, value);
        return EHA_ERR_NONFINITE;
    }
    switch (k->dom) {
    case DOM_POS:
        if (!(v > 0.0)) {
            msg(err, errlen, "[%s] %s: must be > 0 (got %s)", section, key, value);
            return EHA_ERR_RANGE;
        }
        break;
    case DOM_NONNEG:
        if (!(v >= 0.0)) {
            msg(err, errlen, "[%s] %s: must be >= 0 (got %s)", section, key, value);
            return EHA_ERR_RANGE;
        }
        break;
    case DOM_FRAC:
        if (!(v >= 0.0 && v < 0.5)) {
            msg(err, errlen, "[%s] %s: must be in [0, 0.5) (got %s)", section, key, value);
            return EHA_ERR_RANGE;
        }
        break;
    case DOM_ENUM:
    default:
        break;
    }
    memcpy((char *)p + k->offset, &v, sizeof(v));
    return EHA_OK;
}

int eha_params_key_of(eha_param_id_t id, const char **section, const char **key)
{
    size_t i;
    if (section == NULL || key == NULL) {
        return EHA_ERR_NULL;
    }
    for (i = 0; i < NKEYS; ++i) {
        if (KEYS[i].id == id) {
            *section = KEYS[i].section;
            *key = KEYS[i].key;
            return EHA_OK;
        }
    }
    return EHA_ERR_ARG;
}

int eha_params_check_msg(const eha_params_t *p, char *err, size_t errlen)
{
    eha_param_id_t which = EHA_P_NONE;
    const char *why = NULL;
    const char *sec = "?", *key = "?";
    int st;
    if (p == NULL) {
        msg(err, errlen, "null parameter set");
        return EHA_ERR_NULL;
    }
    st = eha_params_check(p, &which, &why);
    if (st != EHA_OK) {
        (void)eha_params_key_of(which, &sec, &key);
        msg(err, errlen, "[%s] %s: %s", sec, key, why);
    }
    return st;
}

/* ------------------------------------------------------------------------- */
/* file loading                                                              */

typedef struct {
    const char *path;
    int line;                  /* line being handled; after parsing, lines read */
    eha_params_t p;
    int line_of[NKEYS];        /* 0 = not seen */
    int status;                /* first error */
    char *err;
    size_t errlen;
} load_t;

static int handler(void *user, const char *section, const char *name, const char *value, int line)
{
    load_t *ld = (load_t *)user;
    const param_key_t *k;
    char why[256];
    int st;
    ld->line = line;
    /* the reader refuses repeated keys and keys before the first section */
    st = eha_params_set(&ld->p, section, name, value, why, sizeof(why));
    if (st != EHA_OK) {
        ld->status = st;
        msg(ld->err, ld->errlen, "%s:%d: %s", ld->path, ld->line, why);
        return 0;
    }
    k = find_key(section, name);
    ld->line_of[k - KEYS] = ld->line;
    return 1;
}

int eha_params_load_ini(const char *path, eha_params_t *out, char *err, size_t errlen)
{
    load_t ld;
    int rc;
    size_t i;
    if (path == NULL || out == NULL) {
        msg(err, errlen, "null argument");
        return EHA_ERR_NULL;
    }
    memset(&ld, 0, sizeof(ld));
    ld.path = path;
    ld.err = err;
    ld.errlen = errlen;
    ld.status = EHA_OK;
    (void)eha_params_default(&ld.p);
    rc = eha_ini_parse(path, handler, &ld, &ld.line, err, errlen);
    if (rc == EHA_INI_ERR_OPEN) {
        msg(err, errlen, "%s: cannot open: %s", path, strerror(errno));
        return EHA_ERR_ARG;
    }
    if (rc == EHA_INI_ERR_HANDLER) {
        return ld.status;
    }
    if (rc != EHA_INI_OK) {
        return EHA_ERR_ARG;
    }
    /* completeness: every section, every key */
    for (i = 0; i < NKEYS; ++i) {
        if (ld.line_of[i] == 0) {
            size_t j;
            int last = 0;
            for (j = 0; j < NKEYS; ++j) {
                if (strcmp(KEYS[j].section, KEYS[i].section) == 0 && ld.line_of[j] > last) {
                    last = ld.line_of[j];
                }
            }
            if (last == 0) {
                msg(err, errlen, "%s:%d: [%s] %s: missing (no section [%s])", path, ld.line,
                    KEYS[i].section, KEYS[i].key, KEYS[i].section);
            } else {
                msg(err, errlen, "%s:%d: [%s] %s: missing (every key is required)", path, last,
                    KEYS[i].section, KEYS[i].key);
            }
            return EHA_ERR_ARG;
        }
    }
    /* cross-parameter rules */
    {
        eha_param_id_t which = EHA_P_NONE;
        const char *why = NULL;
        if (eha_params_check(&ld.p, &which, &why) != EHA_OK) {
            int line = ld.line;
            const char *sec = "?", *key = "?";
            for (i = 0; i < NKEYS; ++i) {
                if (KEYS[i].id == which) {
                    line = ld.line_of[i];
                    sec = KEYS[i].section;
                    key = KEYS[i].key;
                }
            }
            msg(err, errlen, "%s:%d: [%s] %s: %s", path, line, sec, key, why);
            return EHA_ERR_CONFIG;
        }
    }
    *out = ld.p;
    return EHA_OK;
}
