/*
 * Controller parameter files of the SIL (ctl_params.h).
 */
#include "ctl_params.h"

#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "sim/ini_lines.h"

typedef struct {
    const char *sec;
    const char *key;
    double lo, hi;
    unsigned users;
} sil_pdef_t;

static const sil_pdef_t defs[SIL_P_COUNT] = {
#define SIL_X_DEF(id, sec, key, lo, hi, users) { sec, key, lo, hi, users },
    SIL_CTL_PARAMS(SIL_X_DEF)
#undef SIL_X_DEF
};

static const char *const kind_names[SIL_CTL_COUNT] = { "pid", "fpid", "smcpid", "assg" };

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

/* Parse, range-check and store one value; 0 or -1 with a message (without location) in err. */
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
            char *end = NULL;
            double x;
            if ((defs[i].users & user_bit(p->kind)) == 0u) {
                snprintf(err, errlen, "[%s] %s is not a parameter of controller %s", sec, key,
                         sil_ctl_kind_name(p->kind));
                return -1;
            }
            errno = 0;
            x = strtod(val, &end);
            while (end != NULL && (*end == ' ' || *end == '\t')) {
                end++;
            }
            if (end == val || end == NULL || *end != '\0' || errno != 0 || !isfinite(x)) {
                snprintf(err, errlen, "[%s] %s: '%s' is not a finite number", sec, key, val);
                return -1;
            }
            if (x < defs[i].lo || x > defs[i].hi) {
                snprintf(err, errlen, "[%s] %s = %g is outside [%g, %g]", sec, key, x, defs[i].lo, defs[i].hi);
                return -1;
            }
            p->v[i] = x;
            p->seen[i] = 1;
            return 0;
        }
    }
    if (!sec_known) {
        snprintf(err, errlen, "unknown section [%s]", sec);
    } else {
        snprintf(err, errlen, "unknown key '%s' in [%s]", key, sec);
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
    if (c->failed) {
        return 0;
    }
    if (set_value(c->p, sec, key, val, msg, sizeof msg) != 0) {
        snprintf(c->err, c->errlen, "%s:%d: %s", c->path, line, msg);
        c->failed = 1;
        return 0;
    }
    return 1;
}

int sil_ctl_params_load(const char *path, sil_ctl_kind_t kind, sil_ctl_params_t *out, char *err, size_t errlen)
{
    load_ctx_t c;
    int rc, i;
    memset(out, 0, sizeof *out);
    out->kind = kind;
    c.p = out;
    c.path = path;
    c.err = err;
    c.errlen = errlen;
    c.failed = 0;
    rc = eha_ini_parse(path, on_entry, &c, NULL);
    if (rc == -1) {
        snprintf(err, errlen, "%s: cannot open: %s", path, strerror(errno));
        return -1;
    }
    if (c.failed) {
        return -1;
    }
    if (rc > 0) {
        snprintf(err, errlen, "%s:%d: syntax error", path, rc);
        return -1;
    }
    for (i = 0; i < (int)SIL_P_COUNT; i++) {
        if ((defs[i].users & user_bit(kind)) != 0u && !out->seen[i]) {
            snprintf(err, errlen, "%s: missing [%s] %s (required by controller %s)", path, defs[i].sec,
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
    if (set_value(p, buf, dot + 1, eq + 1, err, errlen) != 0) {
        char msg[256];
        snprintf(msg, sizeof msg, "--set %s: %s", assignment, err);
        snprintf(err, errlen, "%s", msg);
        return -1;
    }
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

#define V(id) (p->v[SIL_P_##id])
#define RR(id) to_real(&cv, V(id), defs[SIL_P_##id].key)

static int finish(const conv_t *cv, char *err, size_t errlen)
{
    if (cv->bad) {
        snprintf(err, errlen, "parameter %s cannot be represented in the %s build", cv->what,
                 ASSG_FIXED ? "fixed-point" : "float");
        return -1;
    }
    return 0;
}

static int loop_cfg(const sil_ctl_params_t *p, uint32_t dt_us, assg_loop_cfg_t *l, conv_t *cv_out,
                    char *err, size_t errlen)
{
    conv_t cv = { 0, NULL };
    if (!(V(Y_MIN) < V(Y_MAX))) {
        snprintf(err, errlen, "[loop] y_min_mm must be below y_max_mm");
        return -1;
    }
    memset(l, 0, sizeof *l);
    l->dt_us = dt_us;
    l->u_max = RR(U_MAX);
    l->u_min = to_real(&cv, -V(U_MAX), "u_max_rpm");
    l->y_min = RR(Y_MIN);
    l->y_max = RR(Y_MAX);
    l->d_tau = RR(D_TAU);
    l->d_ref_weight = RR(D_W);
    *cv_out = cv;
    return 0;
}

int sil_ctl_params_to_pid(const sil_ctl_params_t *p, uint32_t dt_us, assg_pid_cfg_t *c, char *err, size_t errlen)
{
    conv_t cv;
    memset(c, 0, sizeof *c);
    if (loop_cfg(p, dt_us, &c->loop, &cv, err, errlen) != 0) {
        return -1;
    }
    c->kp = RR(KP);
    c->ki = RR(KI);
    c->kd = RR(KD);
    c->i_max = RR(I_MAX);
    c->i_min = to_real(&cv, -V(I_MAX), "i_max_rpm");
    return finish(&cv, err, errlen);
}

int sil_ctl_params_to_fpid(const sil_ctl_params_t *p, uint32_t dt_us, assg_fpid_cfg_t *c, char *err, size_t errlen)
{
    conv_t cv = { 0, NULL };
    memset(c, 0, sizeof *c);
    if (sil_ctl_params_to_pid(p, dt_us, &c->pid, err, errlen) != 0) {
        return -1;
    }
    c->e_scale = RR(F_ESCALE);
    c->de_scale = RR(F_DESCALE);
    c->dkp_max = RR(F_DKP);
    c->dki_max = RR(F_DKI);
    c->dkd_max = RR(F_DKD);
    return finish(&cv, err, errlen);
}

int sil_ctl_params_to_smcpid(const sil_ctl_params_t *p, uint32_t dt_us, assg_smcpid_cfg_t *c, char *err,
                             size_t errlen)
{
    conv_t cv;
    memset(c, 0, sizeof *c);
    if (loop_cfg(p, dt_us, &c->loop, &cv, err, errlen) != 0) {
        return -1;
    }
    c->kp = RR(KP);
    c->ki = RR(KI);
    c->kd = RR(KD);
    c->c1 = RR(C1);
    c->c0 = RR(C0);
    c->k_max = RR(KMAX);
    c->beta = RR(BETA);
    c->integ_limit = RR(ILIM);
    return finish(&cv, err, errlen);
}

int sil_ctl_params_to_assg(const sil_ctl_params_t *p, uint32_t dt_us, assg_ctrl_cfg_t *c, char *err, size_t errlen)
{
    conv_t cv = { 0, NULL };
    memset(c, 0, sizeof *c);
    if (sil_ctl_params_to_smcpid(p, dt_us, &c->aspid.smc, err, errlen) != 0) {
        return -1;
    }
    if (!(V(KP_MIN) <= V(KP) && V(KP) <= V(KP_MAX) && V(KI_MIN) <= V(KI) && V(KI) <= V(KI_MAX) &&
          V(KD_MIN) <= V(KD) && V(KD) <= V(KD_MAX))) {
        snprintf(err, errlen, "[adapt] the bounds must contain the nominal gains of [pid]");
        return -1;
    }
    if (!(V(DELTA_MIN) < V(DELTA_MAX)) || V(DELTA_INIT) < V(DELTA_MIN) || V(DELTA_INIT) > V(DELTA_MAX)) {
        snprintf(err, errlen, "[sgp] need delta_min < delta_max and delta_init between them");
        return -1;
    }
    if (!(V(GAMMA_ES) < V(GAMMA_S) && V(GAMMA_S) < V(GAMMA_M) && V(GAMMA_M) < V(GAMMA_L))) {
        snprintf(err, errlen, "[sgp] gamma_es < gamma_s < gamma_m < gamma_l is required");
        return -1;
    }
    if (V(G1_N) != floor(V(G1_N)) || V(G2_N) != floor(V(G2_N))) {
        snprintf(err, errlen, "[sgp] gm1_n and gm2_n must be integers");
        return -1;
    }
    c->aspid.eta_p = to_coef(&cv, V(ETA_P), "eta_p");
    c->aspid.eta_i = to_coef(&cv, V(ETA_I), "eta_i");
    c->aspid.eta_d = to_coef(&cv, V(ETA_D), "eta_d");
    c->aspid.kp_min = RR(KP_MIN);
    c->aspid.kp_max = RR(KP_MAX);
    c->aspid.ki_min = RR(KI_MIN);
    c->aspid.ki_max = RR(KI_MAX);
    c->aspid.kd_min = RR(KD_MIN);
    c->aspid.kd_max = RR(KD_MAX);
    c->aspid.s_dead = RR(S_DEAD);
    c->aspid.leak = to_coef(&cv, V(LEAK), "leak");
    c->sgp.gm1.n = (uint8_t)V(G1_N);
    c->sgp.gm1.shift = ASSG_GM11_SHIFT_TO_LEVEL;
    c->sgp.gm1.level = RR(G1_LEVEL);
    c->sgp.gm2.n = (uint8_t)V(G2_N);
    c->sgp.gm2.shift = ASSG_GM11_SHIFT_TO_LEVEL;
    c->sgp.gm2.level = RR(G2_LEVEL);
    c->sgp.dt_us = dt_us;
    c->sgp.delta_min = RR(DELTA_MIN);
    c->sgp.delta_max = RR(DELTA_MAX);
    c->sgp.delta_init = RR(DELTA_INIT);
    c->sgp.gamma_c[0] = RR(GAMMA_ES);
    c->sgp.gamma_c[1] = RR(GAMMA_S);
    c->sgp.gamma_c[2] = RR(GAMMA_M);
    c->sgp.gamma_c[3] = RR(GAMMA_L);
    c->sgp.e_scale = RR(S_ESCALE);
    c->sgp.de_scale = RR(S_DESCALE);
    c->sgp.r_scale = RR(S_RSCALE);
    c->sgp.dr_scale = RR(S_DRSCALE);
    c->sgp.de_tau = RR(S_DETAU);
    c->sgp.k_sg = RR(K_SG);
    c->sgp.comp_limit = RR(COMP_LIM);
    c->sgp.preview = RR(PREVIEW);
    c->sgp.pred_weight = RR(PRED_W);
    return finish(&cv, err, errlen);
}
