/*
 * Controller parameter files of the SIL (ctl_params.h).
 */
#include "ctl_params.h"

#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "sim/ini_lines.h"
#include "ecu_ctl_cfg.h" /* the mapping from a page to the configuration, shared with the firmware */

typedef struct {
    const char *sec;
    const char *key;
    double lo, hi;
    unsigned users;
} sil_pdef_t;

static const sil_pdef_t defs[SIL_P_COUNT] = {
#define SIL_X_DEF(id, sec, key, lo, hi, users, type) { sec, key, lo, hi, users },
    CTL_SCHEMA_PARAMS(SIL_X_DEF)
#undef SIL_X_DEF
};

static const char *const kind_names[SIL_CTL_COUNT] = {
#define SIL_X_NAME(NAME, name) name,
    CTL_SCHEMA_CONTROLLERS(SIL_X_NAME)
#undef SIL_X_NAME
};

int sil_ctl_kind_from_name(const char *name)
{
    int i;
    for (i = 0; i < (int)SIL_CTL_COUNT; i++) {
        if (name != NULL && strcmp(name, kind_names[i]) == 0) {
            return i;
        }
    }
    return -1;
}

const char *sil_ctl_kind_name(sil_ctl_kind_t kind)
{
    return ((unsigned)kind < SIL_CTL_COUNT) ? kind_names[kind] : "?";
}

static unsigned user_bit(sil_ctl_kind_t kind)
{
    return 1u << (unsigned)kind;
}

/* Parse, range-check and store one value: its index, or -1 with a message (without location) in err. */
static int set_value(sil_ctl_params_t *p, const char *sec, const char *key, const char *val,
                     char *err, size_t errlen)
{
    int i, sec_known = 0;
    for (i = 0; i < (int)SIL_P_COUNT; i++) {
        if (strcmp(defs[i].sec, sec) != 0) {
            continue;
        }
        sec_known = 1;
        if (strcmp(defs[i].key, key) == 0) {
            double x = 0.0;
            if ((defs[i].users & user_bit(p->kind)) == 0u) {
                snprintf(err, errlen, "[%s] %s: not a parameter of controller %s", sec, key,
                         sil_ctl_kind_name(p->kind));
                return -1;
            }
            if (!eha_ini_number(val, &x) || !isfinite(x)) {
                snprintf(err, errlen, "[%s] %s: '%s' is not a finite decimal number", sec, key, val);
                return -1;
            }
            if (x < defs[i].lo || x > defs[i].hi) {
                snprintf(err, errlen, "[%s] %s: %g is outside [%g, %g]", sec, key, x, defs[i].lo, defs[i].hi);
                return -1;
            }
            p->v[i] = x;
            p->seen[i] = 1;
            return i;
        }
    }
    if (!sec_known) {
        snprintf(err, errlen, "[%s] %s: unknown section", sec, key);
    } else {
        snprintf(err, errlen, "[%s] %s: unknown key", sec, key);
    }
    return -1;
}

typedef struct {
    sil_ctl_params_t *p;
    const char *path;
    char *err;
    size_t errlen;
    int failed;
} load_ctx_t;

static int on_entry(void *user, const char *sec, const char *key, const char *val, int line)
{
    load_ctx_t *c = (load_ctx_t *)user;
    char msg[256];
    int id;
    if (c->failed) {
        return 0;
    }
    id = set_value(c->p, sec, key, val, msg, sizeof msg);
    if (id < 0) {
        snprintf(c->err, c->errlen, "%s:%d: %s", c->path, line, msg);
        c->failed = 1;
        return 0;
    }
    c->p->line[id] = line;
    return 1;
}

int sil_ctl_params_load(const char *path, sil_ctl_kind_t kind, sil_ctl_params_t *out, char *err, size_t errlen)
{
    load_ctx_t c;
    int rc, i;
    int last = 0;
    memset(out, 0, sizeof *out);
    out->kind = kind;
    (void)snprintf(out->path, sizeof out->path, "%s", path);
    c.p = out;
    c.path = path;
    c.err = err;
    c.errlen = errlen;
    c.failed = 0;
    rc = eha_ini_parse(path, on_entry, &c, &last, err, errlen);
    if (rc == EHA_INI_ERR_OPEN) {
        snprintf(err, errlen, "%s: cannot open: %s", path, strerror(errno));
        return -1;
    }
    if (rc != EHA_INI_OK) {
        return -1; /* the reader's or on_entry's message is in err */
    }
    for (i = 0; i < (int)SIL_P_COUNT; i++) {
        if ((defs[i].users & user_bit(kind)) != 0u && !out->seen[i]) {
            snprintf(err, errlen, "%s:%d: [%s] %s: missing (required by controller %s)", path, last, defs[i].sec,
                     defs[i].key, sil_ctl_kind_name(kind));
            return -1;
        }
    }
    return 0;
}

int sil_ctl_params_set(sil_ctl_params_t *p, const char *assignment, char *err, size_t errlen)
{
    char buf[256];
    char *dot, *eq;
    int id;
    size_t len = strlen(assignment);
    if (len >= sizeof buf) {
        snprintf(err, errlen, "--set %s: too long", assignment);
        return -1;
    }
    memcpy(buf, assignment, len + 1u);
    dot = strchr(buf, '.');
    eq = strchr(buf, '=');
    if (dot == NULL || eq == NULL || dot > eq) {
        snprintf(err, errlen, "--set '%s': expected section.key=value", assignment);
        return -1;
    }
    *dot = '\0';
    *eq = '\0';
    id = set_value(p, buf, dot + 1, eq + 1, err, errlen);
    if (id < 0) {
        char msg[256];
        snprintf(msg, sizeof msg, "--set %s: %s", assignment, err);
        snprintf(err, errlen, "%s", msg);
        return -1;
    }
    p->set_arg[id] = assignment;
    return 0;
}

/* ---- conversion into the library's number types ------------------------- */
typedef struct {
    int bad;
    const char *what;
} conv_t;

/* x as assg_real_t; a value the build cannot hold (out of range, NaN) is refused */
static assg_real_t to_real(conv_t *cv, double x, const char *what)
{
    assg_sat_t sat = 0;
    const assg_real_t r = assg_from_double(x, &sat);
    if (sat != 0u) {
        cv->bad = 1;
        cv->what = what;
        return ASSG_R(0.0);
    }
    return r;
}

/* x as assg_coef_t; refused also when a non-zero value would round to 0 (the fixed build cannot represent it) */
static assg_coef_t to_coef(conv_t *cv, double x, const char *what)
{
    assg_sat_t sat = 0;
    const assg_coef_t c = assg_c_from_double(x, &sat);
    if (sat != 0u || (x != 0.0 && c == ASSG_C(0.0))) {
        cv->bad = 1;
        cv->what = what;
        return ASSG_C(0.0);
    }
    return c;
}

/* x in the type of its page member (the schema's TYPE of the parameter) */
static void put_REAL(conv_t *cv, assg_real_t *dst, double x, const char *what)
{
    *dst = to_real(cv, x, what);
}

static void put_COEF(conv_t *cv, assg_coef_t *dst, double x, const char *what)
{
    *dst = to_coef(cv, x, what);
}

static void put_U32(conv_t *cv, uint32_t *dst, double x, const char *what)
{
    (void)cv;
    (void)what;
    *dst = (uint32_t)x; /* an integer in its range: the reader's and the cross-field checks hold */
}

#define V(id) (p->v[SIL_P_##id])
/* one row of CTL_SCHEMA_FW_<NAME>: the value into the firmware page struct pg */
#define SIL_X_PUT(id, name, page, ptype, member, type, lo, hi, def) \
    put_##type(&cv, &pg.member, V(id), defs[SIL_P_##id].key);
/* one row of CTL_SCHEMA_SILONLY_<NAME>: a parameter without a firmware id, into the cfg */
#define SIL_X_ONLY(id, type, ctype, field) put_##type(&cv, &c->field, V(id), defs[SIL_P_##id].key);

static int finish(const sil_ctl_params_t *p, const conv_t *cv, char *err, size_t errlen)
{
    if (cv->bad) {
        snprintf(err, errlen, "%s: %s: cannot be represented in the %s build", p->path, cv->what,
                 ASSG_FIXED ? "fixed-point" : "float");
        return -1;
    }
    return 0;
}

/* A cross-field rule is broken by the values ids[0..n-1]: "where: [section] key: why" for the
 * first of them an option --set gave (the option), else for ids[0] (its line of the file). */
static int xfail(const sil_ctl_params_t *p, const int *ids, int n, const char *why, char *err, size_t errlen)
{
    int i, id = ids[0];
    for (i = 0; i < n; i++) {
        if (p->set_arg[ids[i]] != NULL) {
            id = ids[i];
            break;
        }
    }
    if (p->set_arg[id] != NULL) {
        snprintf(err, errlen, "--set %s: [%s] %s: %s", p->set_arg[id], defs[id].sec, defs[id].key, why);
    } else {
        snprintf(err, errlen, "%s:%d: [%s] %s: %s", p->path, p->line[id], defs[id].sec, defs[id].key, why);
    }
    return -1;
}

#define XFAIL(why, ...)                                                                  \
    do {                                                                                 \
        const int ids_[] = { __VA_ARGS__ };                                              \
        return xfail(p, ids_, (int)(sizeof ids_ / sizeof ids_[0]), (why), err, errlen);  \
    } while (0)

/* the rule every controller's [loop] has */
static int loop_check(const sil_ctl_params_t *p, char *err, size_t errlen)
{
    if (!(V(Y_MIN) < V(Y_MAX))) {
        XFAIL("must be below y_max_mm", SIL_P_Y_MIN, SIL_P_Y_MAX);
    }
    return 0;
}

/* The configurations: the cross-field checks here, then the values into the controller's
 * firmware page (CTL_SCHEMA_FW_<NAME>: the members and types of params/schema.toml) and
 * the firmware's own mapping from the page (firmware/app/ecu_ctl_cfg.c), so that the SIL
 * and the ECU build a configuration alike; last, the parameters the firmware lacks. */
int sil_ctl_params_to_pid(const sil_ctl_params_t *p, uint32_t dt_us, assg_pid_cfg_t *c, char *err, size_t errlen)
{
    conv_t cv = { 0, NULL };
    ecu_page_pid_t pg;
    memset(c, 0, sizeof *c);
    memset(&pg, 0, sizeof pg);
    if (loop_check(p, err, errlen) != 0) {
        return -1;
    }
    CTL_SCHEMA_FW_PID(SIL_X_PUT)
    if (finish(p, &cv, err, errlen) != 0) {
        return -1;
    }
    (void)ecu_ctl_pid_cfg(&pg, dt_us, c);
    CTL_SCHEMA_SILONLY_PID(SIL_X_ONLY)
    return finish(p, &cv, err, errlen);
}

/* the feedforward's bound (feedforward.h): its largest output k_v rd_max + k_a rdd_max <= ASSG_FF_U_MAX */
static int ff_check(const sil_ctl_params_t *p, char *err, size_t errlen)
{
    if (!(V(FF_KV) * V(FF_RDMAX) + V(FF_KA) * V(FF_RDDMAX) <= ASSG_FF_U_MAX)) {
        char why[160];
        snprintf(why, sizeof why, "k_v rd_max + k_a rdd_max = %g rpm exceeds the feedforward's %g rpm",
                 V(FF_KV) * V(FF_RDMAX) + V(FF_KA) * V(FF_RDDMAX), ASSG_FF_U_MAX);
        XFAIL(why, SIL_P_FF_KV, SIL_P_FF_KA, SIL_P_FF_RDMAX, SIL_P_FF_RDDMAX);
    }
    return 0;
}

int sil_ctl_params_to_pid_ff(const sil_ctl_params_t *p, uint32_t dt_us, assg_pid_ff_cfg_t *c, char *err,
                             size_t errlen)
{
    conv_t cv = { 0, NULL };
    ecu_page_pid_ff_t pg;
    memset(c, 0, sizeof *c);
    memset(&pg, 0, sizeof pg);
    if (loop_check(p, err, errlen) != 0 || ff_check(p, err, errlen) != 0) {
        return -1;
    }
    CTL_SCHEMA_FW_PID_FF(SIL_X_PUT)
    if (finish(p, &cv, err, errlen) != 0) {
        return -1;
    }
    (void)ecu_ctl_pid_ff_cfg(&pg, dt_us, c);
    CTL_SCHEMA_SILONLY_PID_FF(SIL_X_ONLY)
    return finish(p, &cv, err, errlen);
}

int sil_ctl_params_to_smithpid(const sil_ctl_params_t *p, uint32_t dt_us, assg_smithpid_cfg_t *c, char *err,
                               size_t errlen)
{
    conv_t cv = { 0, NULL };
    ecu_page_smithpid_t pg;
    const double t_s = (double)dt_us * 1e-6;
    memset(c, 0, sizeof *c);
    memset(&pg, 0, sizeof pg);
    if (loop_check(p, err, errlen) != 0) {
        return -1;
    }
    if (V(SP_DELAY) != floor(V(SP_DELAY))) {
        XFAIL("must be a whole number of control periods", SIL_P_SP_DELAY);
    }
    if (!(V(SP_KV) * t_s < 16.0)) {
        char why[160];
        snprintf(why, sizeof why, "Kv T = %g at the %g s period must be below 16 (smithpid.h)", V(SP_KV) * t_s, t_s);
        XFAIL(why, SIL_P_SP_KV);
    }
    CTL_SCHEMA_FW_SMITHPID(SIL_X_PUT)
    if (finish(p, &cv, err, errlen) != 0) {
        return -1;
    }
    (void)ecu_ctl_smithpid_cfg(&pg, dt_us, c);
    CTL_SCHEMA_SILONLY_SMITHPID(SIL_X_ONLY)
    return finish(p, &cv, err, errlen);
}

int sil_ctl_params_to_adrc(const sil_ctl_params_t *p, uint32_t dt_us, assg_adrc_cfg_t *c, char *err, size_t errlen)
{
    conv_t cv = { 0, NULL };
    ecu_page_adrc_t pg;
    const double t_s = (double)dt_us * 1e-6;
    char why[160];
    memset(c, 0, sizeof *c);
    memset(&pg, 0, sizeof pg);
    if (loop_check(p, err, errlen) != 0) {
        return -1;
    }
    if (!(V(ADRC_WO) * t_s <= ASSG_ADRC_WT_MAX)) {
        snprintf(why, sizeof why, "omega_o T = %g at the %g s period exceeds %g (adrc.h)", V(ADRC_WO) * t_s, t_s,
                 ASSG_ADRC_WT_MAX);
        XFAIL(why, SIL_P_ADRC_WO);
    }
    if (!(V(ADRC_WC) * t_s <= ASSG_ADRC_WT_MAX)) {
        snprintf(why, sizeof why, "omega_c T = %g at the %g s period exceeds %g (adrc.h)", V(ADRC_WC) * t_s, t_s,
                 ASSG_ADRC_WT_MAX);
        XFAIL(why, SIL_P_ADRC_WC);
    }
    CTL_SCHEMA_FW_ADRC(SIL_X_PUT)
    if (finish(p, &cv, err, errlen) != 0) {
        return -1;
    }
    (void)ecu_ctl_adrc_cfg(&pg, dt_us, c);
    CTL_SCHEMA_SILONLY_ADRC(SIL_X_ONLY)
    return finish(p, &cv, err, errlen);
}

int sil_ctl_params_to_fpid(const sil_ctl_params_t *p, uint32_t dt_us, assg_fpid_cfg_t *c, char *err, size_t errlen)
{
    conv_t cv = { 0, NULL };
    ecu_page_fpid_t pg;
    memset(c, 0, sizeof *c);
    memset(&pg, 0, sizeof pg);
    if (loop_check(p, err, errlen) != 0) {
        return -1;
    }
    CTL_SCHEMA_FW_FPID(SIL_X_PUT)
    if (finish(p, &cv, err, errlen) != 0) {
        return -1;
    }
    (void)ecu_ctl_fpid_cfg(&pg, dt_us, c);
    CTL_SCHEMA_SILONLY_FPID(SIL_X_ONLY)
    return finish(p, &cv, err, errlen);
}

int sil_ctl_params_to_smcpid(const sil_ctl_params_t *p, uint32_t dt_us, assg_smcpid_cfg_t *c, char *err,
                             size_t errlen)
{
    conv_t cv = { 0, NULL };
    ecu_page_smcpid_t pg;
    memset(c, 0, sizeof *c);
    memset(&pg, 0, sizeof pg);
    if (loop_check(p, err, errlen) != 0) {
        return -1;
    }
    CTL_SCHEMA_FW_SMCPID(SIL_X_PUT)
    if (finish(p, &cv, err, errlen) != 0) {
        return -1;
    }
    (void)ecu_ctl_smcpid_cfg(&pg, dt_us, c);
    CTL_SCHEMA_SILONLY_SMCPID(SIL_X_ONLY)
    return finish(p, &cv, err, errlen);
}

/* the cross-field rules of ASSG's sections (assg and assg_ff) */
static int assg_checks(const sil_ctl_params_t *p, char *err, size_t errlen)
{
    if (!(V(KP_MIN) <= V(KP) && V(KP) <= V(KP_MAX))) {
        XFAIL("the [adapt] bounds kp_min..kp_max must contain it", SIL_P_KP, SIL_P_KP_MIN, SIL_P_KP_MAX);
    }
    if (!(V(KI_MIN) <= V(KI) && V(KI) <= V(KI_MAX))) {
        XFAIL("the [adapt] bounds ki_min..ki_max must contain it", SIL_P_KI, SIL_P_KI_MIN, SIL_P_KI_MAX);
    }
    if (!(V(KD_MIN) <= V(KD) && V(KD) <= V(KD_MAX))) {
        XFAIL("the [adapt] bounds kd_min..kd_max must contain it", SIL_P_KD, SIL_P_KD_MIN, SIL_P_KD_MAX);
    }
    if (!(V(DELTA_MIN) < V(DELTA_MAX)) || V(DELTA_INIT) < V(DELTA_MIN) || V(DELTA_INIT) > V(DELTA_MAX)) {
        XFAIL("need delta_min < delta_max and delta_init between them", SIL_P_DELTA_INIT, SIL_P_DELTA_MIN,
              SIL_P_DELTA_MAX);
    }
    if (!(V(GAMMA_ES) < V(GAMMA_S) && V(GAMMA_S) < V(GAMMA_M) && V(GAMMA_M) < V(GAMMA_L))) {
        XFAIL("gamma_es < gamma_s < gamma_m < gamma_l is required", SIL_P_GAMMA_ES, SIL_P_GAMMA_S, SIL_P_GAMMA_M,
              SIL_P_GAMMA_L);
    }
    if (V(G1_N) != floor(V(G1_N))) {
        XFAIL("must be an integer", SIL_P_G1_N);
    }
    if (V(G2_N) != floor(V(G2_N))) {
        XFAIL("must be an integer", SIL_P_G2_N);
    }
    if (V(LAW) != floor(V(LAW))) {
        XFAIL("must be 0 (eq. 21) or 1 (sigma-modification)", SIL_P_LAW);
    }
    return 0;
}

int sil_ctl_params_to_assg(const sil_ctl_params_t *p, uint32_t dt_us, assg_ctrl_cfg_t *c, char *err, size_t errlen)
{
    conv_t cv = { 0, NULL };
    ecu_page_assg_t pg;
    memset(c, 0, sizeof *c);
    memset(&pg, 0, sizeof pg);
    if (loop_check(p, err, errlen) != 0) {
        return -1;
    }
    if (assg_checks(p, err, errlen) != 0) {
        return -1;
    }
    CTL_SCHEMA_FW_ASSG(SIL_X_PUT)
    CTL_SCHEMA_FW2_ASSG(SIL_X_PUT)
    if (finish(p, &cv, err, errlen) != 0) {
        return -1;
    }
    (void)ecu_ctl_assg_cfg(&pg, dt_us, c);
    CTL_SCHEMA_SILONLY_ASSG(SIL_X_ONLY)
    return finish(p, &cv, err, errlen);
}

int sil_ctl_params_to_assg_ff(const sil_ctl_params_t *p, uint32_t dt_us, assg_ff_cfg_t *c, char *err, size_t errlen)
{
    conv_t cv = { 0, NULL };
    ecu_page_assg_ff_t pg;
    memset(c, 0, sizeof *c);
    memset(&pg, 0, sizeof pg);
    if (loop_check(p, err, errlen) != 0 || assg_checks(p, err, errlen) != 0 || ff_check(p, err, errlen) != 0) {
        return -1;
    }
    /* assg_ff_init's comp_limit < ASSG_FF_U_MAX holds by the schema's range of sgp.comp_limit_rpm */
    CTL_SCHEMA_FW_ASSG_FF(SIL_X_PUT)
    CTL_SCHEMA_FW2_ASSG_FF(SIL_X_PUT)
    if (finish(p, &cv, err, errlen) != 0) {
        return -1;
    }
    (void)ecu_ctl_assg_ff_cfg(&pg, dt_us, c);
    CTL_SCHEMA_SILONLY_ASSG_FF(SIL_X_ONLY)
    return finish(p, &cv, err, errlen);
}
