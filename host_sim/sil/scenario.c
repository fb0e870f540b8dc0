/*
 * SIL scenario files (scenario.h).
 */
#include "scenario.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <stddef.h>
#include <string.h>
#include "sim/ini_lines.h"

#define SIL_PI 3.14159265358979323846

typedef struct {
    sil_scenario_t *s;
    char *err;
    size_t errlen;
    int failed;
    unsigned seen; /* bit per required field */
    int sensor_delay_line, actuator_delay_line;
    int shape_line, duration_line, noise_sine_line;
    int traj_line[32]; /* line of each key of traj_keys (0: not given) */
    int limiter_line;  /* line of [trajectory] limiter (0: not given) */
} ctx_t;

static const char *const drift_keys[SIL_DRIFT_COUNT] = {
    "bulk_modulus_factor", "mass_factor", "cyl_leakage_factor", "pump_leakage_factor",
    "friction_factor", "viscous_factor", "motor_time_constant_factor",
};

enum { REQ_DURATION = 1u, REQ_DT = 2u, REQ_SHAPE = 4u, REQ_SEED = 8u };

static int fail(ctx_t *c, int line, const char *sec, const char *key, const char *fmt, const char *val)
{
    char msg[256], shown[64];
    /* a long value (64 load groups) shown by its start, so that the reason fits */
    if (strlen(val) >= sizeof shown) {
        memcpy(shown, val, sizeof shown - 4u);
        memcpy(shown + sizeof shown - 4u, "...", 4u);
    } else {
        memcpy(shown, val, strlen(val) + 1u);
    }
    snprintf(msg, sizeof msg, fmt, shown);
    snprintf(c->err, c->errlen, "%s:%d: [%s] %s: %s", c->s->path, line, sec, key, msg);
    c->failed = 1;
    return 0;
}

/* a decimal number (sim/ini_lines.h: no hex, no inf or nan), finite */
static int parse_num(const char *val, double *out)
{
    double x = 0.0;
    if (!eha_ini_number(val, &x) || !isfinite(x)) {
        return -1;
    }
    *out = x;
    return 0;
}

/* "a:b:c a:b:c ..." (commas or blanks between groups) into up to max groups of n numbers */
static int parse_groups(const char *val, int n, int max, double *out, int *count)
{
    const char *p = val;
    int g = 0;
    while (*p != '\0') {
        int i;
        while (*p == ' ' || *p == '\t' || *p == ',') {
            p++;
        }
        if (*p == '\0') {
            break;
        }
        if (g >= max) {
            return -1;
        }
        for (i = 0; i < n; i++) {
            double x = 0.0;
            const char *end = eha_ini_scan_number(p, &x);
            if (end == NULL || !isfinite(x)) {
                return -1;
            }
            out[g * n + i] = x;
            p = end;
            if (i < n - 1) {
                if (*p != ':') {
                    return -1;
                }
                p++;
            }
        }
        if (*p != '\0' && *p != ' ' && *p != '\t' && *p != ',') {
            return -1;
        }
        g++;
    }
    *count = g;
    return 0;
}

#define KEY(sec_, key_) (strcmp(sec, sec_) == 0 && strcmp(key, key_) == 0)

/* number with a closed range check */
static int num_in(ctx_t *c, int line, const char *sec, const char *key, const char *val, double lo, double hi,
                  double *dst)
{
    double x;
    if (parse_num(val, &x) != 0) {
        return fail(c, line, sec, key, "'%s' is not a finite decimal number", val);
    }
    if (x < lo || x > hi) {
        char msg[96];
        snprintf(msg, sizeof msg, "%%s is outside the physical range [%g, %g]", lo, hi);
        return fail(c, line, sec, key, msg, val);
    }
    *dst = x;
    return 1;
}

/* each section's handler: 1 (taken), 0 (failed: c->err says why) or NO_KEY (not a key of the section) */
enum { NO_KEY = -1 };

/* [scenario]: the run: name, duration, control period, seed */
static int on_scenario(ctx_t *c, const char *sec, const char *key, const char *val, int line)
{
    sil_scenario_t *s = c->s;
    double x;
    if (KEY("scenario", "name")) {
        const char *ch;
        if (strlen(val) >= sizeof s->name || strlen(val) == 0) {
            return fail(c, line, sec, key, "'%s' must be 1..63 characters", val);
        }
        for (ch = val; *ch != '\0'; ch++) {
            if ((unsigned char)*ch < 0x20u || (unsigned char)*ch >= 0x7fu) {
                return fail(c, line, sec, key, "'%s': printable ASCII characters only", val);
            }
        }
        memcpy(s->name, val, strlen(val) + 1u);
        return 1;
    }
    if (KEY("scenario", "duration_s")) {
        c->seen |= REQ_DURATION;
        c->duration_line = line;
        return num_in(c, line, sec, key, val, 0.01, 3600.0, &s->duration_s);
    }
    if (KEY("scenario", "control_period_us")) {
        c->seen |= REQ_DT;
        if (!num_in(c, line, sec, key, val, 31.0, 100000.0, &x)) {
            return 0;
        }
        if (x != floor(x)) {
            return fail(c, line, sec, key, "'%s' must be an integer number of microseconds", val);
        }
        s->dt_us = (uint32_t)x;
        return 1;
    }
    if (KEY("scenario", "seed")) {
        c->seen |= REQ_SEED;
        if (!num_in(c, line, sec, key, val, 0.0, 4294967295.0, &x)) {
            return 0;
        }
        if (x != floor(x)) {
            return fail(c, line, sec, key, "'%s' must be a non-negative integer", val);
        }
        s->seed = (uint32_t)x;
        return 1;
    }
    return NO_KEY;
}

/* [trajectory] keys: which shapes use them (bits 1 << sil_traj_shape_t), which need them */
#define SH(x) (1u << (unsigned)(SIL_TRAJ_##x))
typedef struct {
    const char *key;
    unsigned used, required;
    double lo, hi;
    size_t offset; /* of the double in sil_traj_t; unused for sines */
} traj_key_t;

static const traj_key_t traj_keys[] = {
    { "offset_m", SH(SINE) | SH(MULTISINE) | SH(CHIRP) | SH(HOLD) | SH(STEP),
      SH(SINE) | SH(MULTISINE) | SH(CHIRP) | SH(HOLD) | SH(STEP), 0.0, 1.0, offsetof(sil_traj_t, offset_m) },
    { "amplitude_m", SH(SINE) | SH(CHIRP), SH(SINE) | SH(CHIRP), 0.0, 0.5, offsetof(sil_traj_t, amplitude_m) },
    { "frequency_hz", SH(SINE), SH(SINE), 1e-3, 50.0, offsetof(sil_traj_t, frequency_hz) },
    { "phase_rad", SH(SINE), 0u, -10.0, 10.0, offsetof(sil_traj_t, phase_rad) },
    { "low_m", SH(TRAPEZOID), SH(TRAPEZOID), 0.0, 1.0, offsetof(sil_traj_t, low_m) },
    { "high_m", SH(TRAPEZOID), SH(TRAPEZOID), 0.0, 1.0, offsetof(sil_traj_t, high_m) },
    { "start_s", SH(TRAPEZOID) | SH(STEP), 0u, 0.0, 3600.0, offsetof(sil_traj_t, start_s) },
    { "rise_s", SH(TRAPEZOID), SH(TRAPEZOID), 1e-3, 3600.0, offsetof(sil_traj_t, rise_s) },
    { "fall_s", SH(TRAPEZOID), SH(TRAPEZOID), 1e-3, 3600.0, offsetof(sil_traj_t, fall_s) },
    { "hold_high_s", SH(TRAPEZOID), 0u, 0.0, 3600.0, offsetof(sil_traj_t, hold_high_s) },
    { "hold_low_s", SH(TRAPEZOID), 0u, 0.0, 3600.0, offsetof(sil_traj_t, hold_low_s) },
    { "step_to_m", SH(STEP), SH(STEP), 0.0, 1.0, offsetof(sil_traj_t, step_to_m) },
    { "sines", SH(MULTISINE), SH(MULTISINE), 0.0, 0.0, 0u },
    { "f0_hz", SH(CHIRP), SH(CHIRP), 1e-3, 50.0, offsetof(sil_traj_t, f0_hz) },
    { "f1_hz", SH(CHIRP), SH(CHIRP), 1e-3, 50.0, offsetof(sil_traj_t, f1_hz) },
    { "sweep_s", SH(CHIRP), SH(CHIRP), 0.01, 3600.0, offsetof(sil_traj_t, sweep_s) },
    /* limiter = ecu (the string key is handled before the table): the ECU's generator and limiter */
    { "start_m", SH(SINE) | SH(TRAPEZOID) | SH(STEP) | SH(HOLD), 0u, 0.0, 1.0, offsetof(sil_traj_t, start_m) },
    { "v_max_mm_s", SH(SINE) | SH(TRAPEZOID) | SH(STEP) | SH(HOLD), 0u, 0.0, 30000.0,
      offsetof(sil_traj_t, v_max_mm_s) },
    { "a_max_mm_s2", SH(SINE) | SH(TRAPEZOID) | SH(STEP) | SH(HOLD), 0u, 0.0, 30000.0,
      offsetof(sil_traj_t, a_max_mm_s2) },
};
#undef SH
#define N_TRAJ_KEYS (sizeof traj_keys / sizeof traj_keys[0])
/* ctx_t.traj_line holds one line per key */
typedef char traj_line_fits_t[(N_TRAJ_KEYS <= sizeof(((ctx_t *)0)->traj_line) / sizeof(int)) ? 1 : -1];
static const char *const shape_names[] = { "sine", "trapezoid", "step", "hold", "multisine", "chirp" };

/* [trajectory]: the reference */
static int on_trajectory(ctx_t *c, const char *sec, const char *key, const char *val, int line)
{
    sil_scenario_t *s = c->s;
    sil_traj_t *t = &s->traj;
    size_t k;
    if (KEY("trajectory", "shape")) {
        int i;
        c->seen |= REQ_SHAPE;
        c->shape_line = line;
        s->traj_line = line;
        for (i = 0; i < (int)(sizeof shape_names / sizeof shape_names[0]); i++) {
            if (strcmp(val, shape_names[i]) == 0) {
                t->shape = (sil_traj_shape_t)i;
                return 1;
            }
        }
        return fail(c, line, sec, key, "'%s' is not one of sine, trapezoid, step, hold, multisine, chirp", val);
    }
    if (KEY("trajectory", "limiter")) {
        c->limiter_line = line;
        if (strcmp(val, "ecu") == 0) {
            t->limiter = 1;
        } else if (strcmp(val, "none") == 0) {
            t->limiter = 0;
        } else {
            return fail(c, line, sec, key, "'%s' is not one of none, ecu", val);
        }
        return 1;
    }
    for (k = 0; k < N_TRAJ_KEYS && strcmp(key, traj_keys[k].key) != 0; k++) {
    }
    if (k == N_TRAJ_KEYS) {
        return NO_KEY;
    }
    c->traj_line[k] = line;
    if (strcmp(key, "start_m") == 0) {
        t->has_start = 1;
    }
    if (strcmp(key, "sines") == 0) {
        double g[2 * SIL_MAX_SINES];
        int n = 0;
        size_t i;
        if (parse_groups(val, 2, SIL_MAX_SINES, g, &n) != 0 || n == 0) {
            return fail(c, line, sec, key, "'%s' must be 1..4 groups amplitude_m:frequency_hz", val);
        }
        for (i = 0; i < (size_t)n; i++) {
            if (g[2 * i] < 0.0 || g[2 * i] > 0.5 || g[2 * i + 1] <= 0.0 || g[2 * i + 1] > 50.0) {
                return fail(c, line, sec, key, "'%s': amplitude in [0, 0.5] m, frequency in (0, 50] Hz", val);
            }
            t->sine_amp_m[i] = g[2 * i];
            t->sine_freq_hz[i] = g[2 * i + 1];
        }
        t->n_sines = n;
        return 1;
    }
    return num_in(c, line, sec, key, val, traj_keys[k].lo, traj_keys[k].hi,
                  (double *)(void *)((char *)t + traj_keys[k].offset));
}

/* the line of a [trajectory] key of traj_keys, 0 when not given */
static int traj_key_line(const ctx_t *c, const char *key)
{
    size_t k;
    for (k = 0; k < N_TRAJ_KEYS; k++) {
        if (strcmp(traj_keys[k].key, key) == 0) {
            return c->traj_line[k];
        }
    }
    return 0;
}

/* every key the shape needs is given, and no key it does not use: 0, or -1 with the message */
static int check_traj_keys(const ctx_t *c, int last_line, char *err, size_t errlen)
{
    const sil_traj_t *t = &c->s->traj;
    const unsigned bit = 1u << (unsigned)t->shape;
    size_t k;
    for (k = 0; k < N_TRAJ_KEYS; k++) {
        if (c->traj_line[k] != 0 && (traj_keys[k].used & bit) == 0u) {
            snprintf(err, errlen, "%s:%d: [trajectory] %s: not a key of shape = %s (line %d): remove it",
                     c->s->path, c->traj_line[k], traj_keys[k].key, shape_names[t->shape], c->shape_line);
            return -1;
        }
    }
    for (k = 0; k < N_TRAJ_KEYS; k++) {
        if (c->traj_line[k] == 0 && (traj_keys[k].required & bit) != 0u) {
            snprintf(err, errlen, "%s:%d: [trajectory] %s: missing (shape = %s needs it)", c->s->path,
                     c->shape_line > 0 ? c->shape_line : last_line, traj_keys[k].key, shape_names[t->shape]);
            return -1;
        }
    }
    return 0;
}

/* [load]: the external load profile */
static int on_load(ctx_t *c, const char *sec, const char *key, const char *val, int line)
{
    sil_scenario_t *s = c->s;
    if (KEY("load", "points")) {
        double g[2 * SIL_MAX_POINTS];
        int n = 0;
        size_t i;
        if (parse_groups(val, 2, SIL_MAX_POINTS, g, &n) != 0 || n == 0) {
            return fail(c, line, sec, key, "'%s' must be 1..64 groups t_s:force_n", val);
        }
        for (i = 0; i < (size_t)n; i++) {
            if (g[2 * i] < 0.0 || (i > 0 && g[2 * i] < g[2 * i - 2])) {
                return fail(c, line, sec, key, "'%s': times must be >= 0 and non-decreasing", val);
            }
            if (fabs(g[2 * i + 1]) > 5000.0) {
                return fail(c, line, sec, key, "'%s': |force| above 5000 N exceeds what the pneumatic "
                            "load cylinder and the relief valves allow", val);
            }
            s->load_t_s[i] = g[2 * i];
            s->load_n[i] = g[2 * i + 1];
        }
        s->n_load = n;
        return 1;
    }
    return NO_KEY;
}

/* [noise]: the sensor noise */
static int on_noise(ctx_t *c, const char *sec, const char *key, const char *val, int line)
{
    sil_scenario_t *s = c->s;
    if (KEY("noise", "quantisation_m")) return num_in(c, line, sec, key, val, 0.0, 1e-3, &s->noise_quant_m);
    if (KEY("noise", "white_std_m")) return num_in(c, line, sec, key, val, 0.0, 1e-2, &s->noise_white_m);
    if (KEY("noise", "sine_amp_m") || KEY("noise", "sine_freq_hz")) {
        c->noise_sine_line = line;
    }
    if (KEY("noise", "sine_amp_m")) return num_in(c, line, sec, key, val, 0.0, 1e-2, &s->noise_sine_m);
    if (KEY("noise", "sine_freq_hz")) return num_in(c, line, sec, key, val, 0.0, 10000.0, &s->noise_sine_hz);
    return NO_KEY;
}

/* [disturbance]: the force pulses */
static int on_disturbance(ctx_t *c, const char *sec, const char *key, const char *val, int line)
{
    sil_scenario_t *s = c->s;
    if (KEY("disturbance", "pulses")) {
        double g[3 * SIL_MAX_PULSES];
        int n = 0;
        size_t i;
        if (parse_groups(val, 3, SIL_MAX_PULSES, g, &n) != 0) {
            return fail(c, line, sec, key, "'%s' must be up to 32 groups start_s:duration_s:force_n", val);
        }
        for (i = 0; i < (size_t)n; i++) {
            if (g[3 * i] < 0.0 || g[3 * i + 1] <= 0.0 || fabs(g[3 * i + 2]) > 5000.0) {
                return fail(c, line, sec, key, "'%s': start >= 0, duration > 0, |force| <= 5000 N", val);
            }
            s->pulse_t_s[i] = g[3 * i];
            s->pulse_len_s[i] = g[3 * i + 1];
            s->pulse_n[i] = g[3 * i + 2];
        }
        s->n_pulses = n;
        return 1;
    }
    return NO_KEY;
}

/* [sensor] and [actuator]: delay_s */
static int on_delay(ctx_t *c, const char *sec, const char *key, const char *val, int line)
{
    sil_scenario_t *s = c->s;
    if (strcmp(key, "delay_s") == 0) {
        const int is_sensor = (strcmp(sec, "sensor") == 0);
        double *dst = is_sensor ? &s->sensor_delay_s : &s->actuator_delay_s;
        if (is_sensor) {
            c->sensor_delay_line = line;
        } else {
            c->actuator_delay_line = line;
        }
        return num_in(c, line, sec, key, val, 0.0, SIL_MAX_DELAY_S, dst);
    }
    return NO_KEY;
}

/* [drift]: the slow parameter drifts */
static int on_drift(ctx_t *c, const char *sec, const char *key, const char *val, int line)
{
    sil_scenario_t *s = c->s;
    int kind;
    for (kind = 0; kind < SIL_DRIFT_COUNT; kind++) {
        if (strcmp(key, drift_keys[kind]) == 0) {
            break;
        }
    }
    if (kind < SIL_DRIFT_COUNT) {
        sil_drift_t *d = &s->drift[kind];
        double g[2 * SIL_MAX_DRIFT_POINTS];
        int n = 0;
        size_t i;
        if (parse_groups(val, 2, SIL_MAX_DRIFT_POINTS, g, &n) != 0 || n == 0) {
            return fail(c, line, sec, key, "'%s' must be 1..16 groups t_s:factor", val);
        }
        for (i = 0; i < (size_t)n; i++) {
            if (g[2 * i] < 0.0 || (i > 0 && g[2 * i] < g[2 * i - 2])) {
                return fail(c, line, sec, key, "'%s': times must be >= 0 and non-decreasing", val);
            }
            if (i > 1 && g[2 * i] == g[2 * i - 4]) {
                return fail(c, line, sec, key, "'%s': at most two points at the same time (a step)", val);
            }
            /* leakage may drift to 0 (none); every other factor must stay > 0 */
            if (!(g[2 * i + 1] <= SIL_DRIFT_FACTOR_MAX) ||
                !((kind == SIL_DRIFT_CYL_LEAKAGE || kind == SIL_DRIFT_PUMP_LEAKAGE) ? g[2 * i + 1] >= 0.0
                                                                                     : g[2 * i + 1] > 0.0)) {
                return fail(c, line, sec, key, "'%s': each factor must be in (0, 100] ([0, 100] for leakage)",
                            val);
            }
            d->t_s[i] = g[2 * i];
            d->factor[i] = g[2 * i + 1];
        }
        d->n = n;
        d->line = line;
        s->n_drift++;
        return 1;
    }
    return fail(c, line, sec, key, "unknown key (bulk_modulus_factor, mass_factor, cyl_leakage_factor, "
                "pump_leakage_factor, friction_factor, viscous_factor, motor_time_constant_factor)%s", "");
}

/* [plant]: plant overrides, "section.key = value": checked against the plant's own loader later */
static int on_plant(ctx_t *c, const char *sec, const char *key, const char *val, int line)
{
    sil_scenario_t *s = c->s;
    const char *dot = strchr(key, '.');
    int n = s->n_overrides;
    if (dot == NULL || dot == key || dot[1] == '\0' || (size_t)(dot - key) >= sizeof s->ov_sec[0] ||
        strlen(dot + 1) >= sizeof s->ov_key[0] || strlen(val) >= sizeof s->ov_val[0]) {
        return fail(c, line, sec, key, "'%s': expected plant_section.key = value", key);
    }
    if (n >= SIL_MAX_OVERRIDES) {
        return fail(c, line, sec, key, "%s: more than 32 overrides", key);
    }
    memcpy(s->ov_sec[n], key, (size_t)(dot - key));
    s->ov_sec[n][dot - key] = '\0';
    memcpy(s->ov_key[n], dot + 1, strlen(dot + 1) + 1u);
    memcpy(s->ov_val[n], val, strlen(val) + 1u);
    s->ov_line[n] = line;
    s->n_overrides = n + 1;
    return 1;
}

static int on_entry(void *user, const char *sec, const char *key, const char *val, int line)
{
    ctx_t *c = (ctx_t *)user;
    int rc;
    if (c->failed) {
        return 0;
    }
    if (strcmp(sec, "scenario") == 0) {
        rc = on_scenario(c, sec, key, val, line);
    } else if (strcmp(sec, "trajectory") == 0) {
        rc = on_trajectory(c, sec, key, val, line);
    } else if (strcmp(sec, "load") == 0) {
        rc = on_load(c, sec, key, val, line);
    } else if (strcmp(sec, "noise") == 0) {
        rc = on_noise(c, sec, key, val, line);
    } else if (strcmp(sec, "disturbance") == 0) {
        rc = on_disturbance(c, sec, key, val, line);
    } else if (strcmp(sec, "sensor") == 0 || strcmp(sec, "actuator") == 0) {
        rc = on_delay(c, sec, key, val, line);
    } else if (strcmp(sec, "drift") == 0) {
        rc = on_drift(c, sec, key, val, line);
    } else if (strcmp(sec, "plant") == 0) {
        rc = on_plant(c, sec, key, val, line);
    } else {
        return fail(c, line, sec, key, "unknown section%s", "");
    }
    return (rc != NO_KEY) ? rc : fail(c, line, sec, key, "unknown key%s", "");
}

int sil_scenario_load(const char *path, sil_scenario_t *s, char *err, size_t errlen)
{
    ctx_t c;
    int rc, last = 0;
    memset(s, 0, sizeof *s);
    s->traj.v_max_mm_s = 1000.0; /* the ECU's defaults (firmware/app/ecu_params.c) */
    s->traj.a_max_mm_s2 = 2000.0;
    snprintf(s->path, sizeof s->path, "%s", path);
    strcpy(s->name, "unnamed");
    memset(&c, 0, sizeof c);
    c.s = s;
    c.err = err;
    c.errlen = errlen;
    rc = eha_ini_parse(path, on_entry, &c, &last, err, errlen);
    if (rc == EHA_INI_ERR_OPEN) {
        snprintf(err, errlen, "%s: cannot open: %s", path, strerror(errno));
        return -1;
    }
    if (rc != EHA_INI_OK) {
        return -1; /* the reader's or the handler's message is in err */
    }
    if (!(c.seen & REQ_DURATION)) {
        snprintf(err, errlen, "%s:%d: [scenario] duration_s: missing (required)", path, last);
        return -1;
    }
    if (!(c.seen & REQ_DT)) {
        snprintf(err, errlen, "%s:%d: [scenario] control_period_us: missing (required)", path, last);
        return -1;
    }
    if (!(c.seen & REQ_SEED)) {
        snprintf(err, errlen, "%s:%d: [scenario] seed: missing (required)", path, last);
        return -1;
    }
    if (!(c.seen & REQ_SHAPE)) {
        snprintf(err, errlen, "%s:%d: [trajectory] shape: missing (required)", path, last);
        return -1;
    }
    if (check_traj_keys(&c, last, err, errlen) != 0) {
        return -1;
    }
    if (s->traj.limiter && (s->traj.shape == SIL_TRAJ_MULTISINE || s->traj.shape == SIL_TRAJ_CHIRP)) {
        snprintf(err, errlen, "%s:%d: [trajectory] limiter: the ECU has no %s (sine, trapezoid, step, hold)",
                 path, c.limiter_line, shape_names[s->traj.shape]);
        return -1;
    }
    if (!s->traj.limiter && (traj_key_line(&c, "v_max_mm_s") != 0 || traj_key_line(&c, "a_max_mm_s2") != 0)) {
        const int l = traj_key_line(&c, "v_max_mm_s");
        snprintf(err, errlen, "%s:%d: [trajectory] %s: needs limiter = ecu (the analytic shape has no limits)", path,
                 (l != 0) ? l : traj_key_line(&c, "a_max_mm_s2"), (l != 0) ? "v_max_mm_s" : "a_max_mm_s2");
        return -1;
    }
    if (s->traj.has_start && !s->traj.limiter) {
        snprintf(err, errlen, "%s:%d: [trajectory] start_m: needs limiter = ecu (without it the run starts on the shape)",
                 path, traj_key_line(&c, "start_m"));
        return -1;
    }
    if (s->noise_sine_m > 0.0 && !(s->noise_sine_hz > 0.0)) {
        snprintf(err, errlen, "%s:%d: [noise] sine_freq_hz: sine_amp_m > 0 needs sine_freq_hz > 0", path,
                 c.noise_sine_line);
        return -1;
    }
    {
        /* the run is a whole number of control periods, the nearest to the duration (the runner
         * reports the duration it ran) */
        const double n = floor(s->duration_s / ((double)s->dt_us * 1e-6) + 0.5);
        if (n < 1.0) {
            snprintf(err, errlen, "%s:%d: [scenario] duration_s: %g s is less than half a control period of %u us: "
                     "a run needs at least one", path, c.duration_line, s->duration_s, (unsigned)s->dt_us);
            return -1;
        }
    }
    {
        /* delays rounded to whole control periods (the period is known only now) */
        const double dt_s = (double)s->dt_us * 1e-6;
        const double ns = floor(s->sensor_delay_s / dt_s + 0.5), na = floor(s->actuator_delay_s / dt_s + 0.5);
        if (ns > (double)SIL_MAX_DELAY_TICKS) {
            snprintf(err, errlen, "%s:%d: [sensor] delay_s: %g s is %.0f control periods of %u us, more than %d",
                     path, c.sensor_delay_line, s->sensor_delay_s, ns, (unsigned)s->dt_us, SIL_MAX_DELAY_TICKS);
            return -1;
        }
        if (na > (double)SIL_MAX_DELAY_TICKS) {
            snprintf(err, errlen, "%s:%d: [actuator] delay_s: %g s is %.0f control periods of %u us, more than %d",
                     path, c.actuator_delay_line, s->actuator_delay_s, na, (unsigned)s->dt_us, SIL_MAX_DELAY_TICKS);
            return -1;
        }
        s->sensor_delay_ticks = (long)ns;
        s->actuator_delay_ticks = (long)na;
    }
    return 0;
}

const char *sil_drift_key(sil_drift_kind_t kind)
{
    return ((int)kind >= 0 && kind < SIL_DRIFT_COUNT) ? drift_keys[kind] : "?";
}

double sil_drift_factor(const sil_drift_t *d, double time_s)
{
    int i;
    if (d->n == 0) {
        return 1.0;
    }
    if (time_s < d->t_s[0]) {
        return d->factor[0];
    }
    for (i = 1; i < d->n; i++) {
        if (time_s < d->t_s[i]) {
            const double span = d->t_s[i] - d->t_s[i - 1];
            const double w = (span > 0.0) ? (time_s - d->t_s[i - 1]) / span : 1.0;
            return d->factor[i - 1] + w * (d->factor[i] - d->factor[i - 1]);
        }
    }
    return d->factor[d->n - 1];
}

void sil_drift_apply(const sil_scenario_t *s, const eha_params_t *base, double time_s, eha_params_t *out)
{
    const sil_drift_t *d = s->drift;
    double f;
    *out = *base;
    out->bulk_modulus_pa = base->bulk_modulus_pa * sil_drift_factor(&d[SIL_DRIFT_BULK_MODULUS], time_s);
    out->mass_kg = base->mass_kg * sil_drift_factor(&d[SIL_DRIFT_MASS], time_s);
    out->cyl_leakage_m3_per_s_pa = base->cyl_leakage_m3_per_s_pa * sil_drift_factor(&d[SIL_DRIFT_CYL_LEAKAGE], time_s);
    out->pump_leakage_m3_per_s_pa =
        base->pump_leakage_m3_per_s_pa * sil_drift_factor(&d[SIL_DRIFT_PUMP_LEAKAGE], time_s);
    f = sil_drift_factor(&d[SIL_DRIFT_FRICTION], time_s);
    out->coulomb_n = base->coulomb_n * f;
    out->stribeck_n = base->stribeck_n * f;
    out->viscous_n_s_per_m = base->viscous_n_s_per_m * sil_drift_factor(&d[SIL_DRIFT_VISCOUS], time_s);
    out->motor_time_constant_s = base->motor_time_constant_s * sil_drift_factor(&d[SIL_DRIFT_MOTOR_TAU], time_s);
}

int sil_drift_check(const sil_scenario_t *s, const eha_params_t *base, char *err, size_t errlen)
{
    int k, i;
    for (k = 0; k < SIL_DRIFT_COUNT; k++) {
        const sil_drift_t *d = &s->drift[k];
        for (i = 0; i < d->n; i++) {
            eha_params_t p;
            const char *why = NULL;
            eha_param_id_t which = EHA_P_NONE;
            sil_drift_apply(s, base, d->t_s[i], &p);
            if (eha_params_check(&p, &which, &why) != EHA_OK) {
                snprintf(err, errlen, "%s:%d: [drift] %s: at t = %g s the plant parameters are rejected: %s",
                         s->path, d->line, drift_keys[k], d->t_s[i], why != NULL ? why : "invalid");
                return -1;
            }
        }
    }
    return 0;
}

enum { TRAP_LOW = 0, TRAP_RISE, TRAP_HIGH, TRAP_FALL };

/* the segment of the trapezoid at time t, and the time *tau since the segment began (rise, fall) */
static int trap_segment(const sil_traj_t *t, double time_s, double *tau)
{
    const double period = t->rise_s + t->hold_high_s + t->fall_s + t->hold_low_s;
    *tau = 0.0;
    if (time_s < t->start_s) {
        return TRAP_LOW;
    }
    *tau = fmod(time_s - t->start_s, period);
    if (*tau < t->rise_s) {
        return TRAP_RISE;
    }
    *tau -= t->rise_s;
    if (*tau < t->hold_high_s) {
        return TRAP_HIGH;
    }
    *tau -= t->hold_high_s;
    return (*tau < t->fall_s) ? TRAP_FALL : TRAP_LOW;
}

/* the chirp's phase [rad] and instantaneous frequency [Hz] and its slope [Hz/s] at time t >= 0: the frequency is a
 * triangle between f0 and f1 of period 2 sweep_s, the phase its integral (one up-and-down cycle adds
 * 2 pi (f0 + f1) sweep_s) */
static void chirp_phase(const sil_traj_t *t, double time_s, double *phase, double *f_hz, double *df_hz_s)
{
    const double T = t->sweep_s, k = (t->f1_hz - t->f0_hz) / T;
    const double tt = (time_s > 0.0) ? time_s : 0.0;
    const double cycles = floor(tt / (2.0 * T));
    const double tau = tt - cycles * 2.0 * T;
    double cyc_phase = cycles * (t->f0_hz + t->f1_hz) * T; /* in turns */
    if (tau < T) {
        cyc_phase += t->f0_hz * tau + 0.5 * k * tau * tau;
        *f_hz = t->f0_hz + k * tau;
        *df_hz_s = k;
    } else {
        const double u = tau - T;
        cyc_phase += 0.5 * (t->f0_hz + t->f1_hz) * T + t->f1_hz * u - 0.5 * k * u * u;
        *f_hz = t->f1_hz - k * u;
        *df_hz_s = -k;
    }
    /* whole turns dropped before the multiplication by 2 pi: sin() of a small argument */
    *phase = 2.0 * SIL_PI * (cyc_phase - floor(cyc_phase));
}

double sil_traj_eval(const sil_traj_t *t, double time_s)
{
    switch (t->shape) {
    case SIL_TRAJ_CHIRP: {
        double ph, f, df;
        chirp_phase(t, time_s, &ph, &f, &df);
        return t->offset_m + t->amplitude_m * sin(ph);
    }
    case SIL_TRAJ_SINE:
        return t->offset_m + t->amplitude_m * sin(2.0 * SIL_PI * t->frequency_hz * time_s + t->phase_rad);
    case SIL_TRAJ_MULTISINE: {
        double y = t->offset_m;
        int i;
        for (i = 0; i < t->n_sines; i++) {
            y += t->sine_amp_m[i] * sin(2.0 * SIL_PI * t->sine_freq_hz[i] * time_s);
        }
        return y;
    }
    case SIL_TRAJ_TRAPEZOID: {
        double tau;
        switch (trap_segment(t, time_s, &tau)) {
        case TRAP_RISE:
            return t->low_m + (t->high_m - t->low_m) * tau / t->rise_s;
        case TRAP_HIGH:
            return t->high_m;
        case TRAP_FALL:
            return t->high_m - (t->high_m - t->low_m) * tau / t->fall_s;
        default:
            return t->low_m;
        }
    }
    case SIL_TRAJ_STEP:
        return (time_s < t->start_s) ? t->offset_m : t->step_to_m;
    case SIL_TRAJ_HOLD:
    default:
        return t->offset_m;
    }
}

void sil_traj_eval3(const sil_traj_t *t, double time_s, double *r, double *rd, double *rdd)
{
    *r = sil_traj_eval(t, time_s); /* today's reference, bit for bit */
    *rd = 0.0;
    *rdd = 0.0;
    switch (t->shape) {
    case SIL_TRAJ_SINE: {
        const double w = 2.0 * SIL_PI * t->frequency_hz, ph = w * time_s + t->phase_rad;
        *rd = t->amplitude_m * w * cos(ph);
        *rdd = -t->amplitude_m * w * w * sin(ph);
        break;
    }
    case SIL_TRAJ_CHIRP: {
        /* r = A sin(phi), phi' = 2 pi f, phi'' = 2 pi f' (f' jumps at the turning points) */
        double ph, f, df;
        chirp_phase(t, time_s, &ph, &f, &df);
        *rd = t->amplitude_m * 2.0 * SIL_PI * f * cos(ph);
        *rdd = t->amplitude_m * (2.0 * SIL_PI * df * cos(ph) - 4.0 * SIL_PI * SIL_PI * f * f * sin(ph));
        break;
    }
    case SIL_TRAJ_MULTISINE: {
        int i;
        for (i = 0; i < t->n_sines; i++) {
            const double w = 2.0 * SIL_PI * t->sine_freq_hz[i];
            *rd += t->sine_amp_m[i] * w * cos(w * time_s);
            *rdd -= t->sine_amp_m[i] * w * w * sin(w * time_s);
        }
        break;
    }
    case SIL_TRAJ_TRAPEZOID: {
        double tau; /* the segment sil_traj_eval() takes */
        const int seg = trap_segment(t, time_s, &tau);
        if (seg == TRAP_RISE) {
            *rd = (t->high_m - t->low_m) / t->rise_s;
        } else if (seg == TRAP_FALL) {
            *rd = -(t->high_m - t->low_m) / t->fall_s;
        }
        break;
    }
    case SIL_TRAJ_STEP:
    case SIL_TRAJ_HOLD:
    default:
        break;
    }
}

void sil_traj_range(const sil_traj_t *t, double duration_s, double *lo, double *hi)
{
    long k;
    *lo = *hi = sil_traj_eval(t, 0.0);
    for (k = 0; (double)k * 1e-3 <= duration_s; k++) { /* every millisecond */
        const double y = sil_traj_eval(t, (double)k * 1e-3);
        if (y < *lo) *lo = y;
        if (y > *hi) *hi = y;
    }
}

int sil_traj_envelope(const sil_traj_t *t, double *lo, double *hi)
{
    int i;
    /* |sin| <= 1 in floating point too, and rounding is monotonic: with the terms
     * summed in sil_traj_eval()'s order, every sample lies within [lo, hi] */
    *lo = *hi = t->offset_m;
    switch (t->shape) {
    case SIL_TRAJ_SINE:
    case SIL_TRAJ_CHIRP:
        *lo -= fabs(t->amplitude_m);
        *hi += fabs(t->amplitude_m);
        return 0;
    case SIL_TRAJ_MULTISINE:
        for (i = 0; i < t->n_sines; i++) {
            *lo -= fabs(t->sine_amp_m[i]);
            *hi += fabs(t->sine_amp_m[i]);
        }
        return 0;
    default:
        return -1; /* no sine: sil_traj_range() is cheap */
    }
}

double sil_load_eval(const sil_scenario_t *s, double time_s)
{
    int i;
    if (s->n_load == 0) {
        return 0.0;
    }
    if (time_s <= s->load_t_s[0]) {
        return s->load_n[0];
    }
    for (i = 1; i < s->n_load; i++) {
        if (time_s < s->load_t_s[i]) {
            const double span = s->load_t_s[i] - s->load_t_s[i - 1];
            const double w = (span > 0.0) ? (time_s - s->load_t_s[i - 1]) / span : 1.0;
            return s->load_n[i - 1] + w * (s->load_n[i] - s->load_n[i - 1]);
        }
    }
    return s->load_n[s->n_load - 1];
}

double sil_dist_eval(const sil_scenario_t *s, double time_s)
{
    double f = 0.0;
    int i;
    for (i = 0; i < s->n_pulses; i++) {
        if (time_s >= s->pulse_t_s[i] && time_s < s->pulse_t_s[i] + s->pulse_len_s[i]) {
            f += s->pulse_n[i];
        }
    }
    return f;
}
