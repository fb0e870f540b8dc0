/*
 * Sliding-mode PID (smcpid.h).  Scaling: gains and int(e) are assg_acc_t
 * (Q32.32 in the fixed build); products gain*signal go through the 96-bit
 * split multiply of assg_acc_mul_real, so no precision is lost before the
 * final rounding to Q16.16.
 */
#include <stddef.h>
#include "assg/smcpid.h"
#include "ctl_common.h"

#define ASSG_SMCPID_MAGIC 0x534D4301u

int assg__smcpid_cfg_check(const assg_smcpid_cfg_t *cfg)
{
    int st = assg__loop_cfg_check(&cfg->loop);
    if (st != ASSG_OK) {
        return st;
    }
    if (!assg__ok(cfg->kp) || !assg__ok(cfg->ki) || !assg__ok(cfg->kd) ||
        !assg__ok(cfg->c1) || !assg__ok(cfg->c0) || !assg__ok(cfg->k_max) ||
        !assg__ok(cfg->beta) || !assg__ok(cfg->integ_limit)) {
        return ASSG_ERR_CONFIG;
    }
    if (cfg->kp < ASSG_R(0.0) || cfg->ki < ASSG_R(0.0) || cfg->kd < ASSG_R(0.0) ||
        cfg->k_max < ASSG_R(0.0)) {
        return ASSG_ERR_CONFIG;
    }
    /* eq. 7: s^2 + c1 s + c0 is Hurwitz iff c1 > 0 and c0 > 0 */
    if (!(cfg->c1 > ASSG_R(0.0)) || !(cfg->c0 > ASSG_R(0.0))) {
        return ASSG_ERR_CONFIG;
    }
    /* 1/beta must be representable */
    if (!(cfg->beta >= ASSG_R(1.0 / 32767.0)) || !(cfg->integ_limit > ASSG_R(0.0))) {
        return ASSG_ERR_CONFIG;
    }
    return ASSG_OK;
}

#if !ASSG_FIXED
int assg__smcpid_envelope(const assg_smcpid_t *s, const float k[3], const assg_coef_t *eta, float rb, float yb,
                          float u_add)
{
    float eb, deb, sb, xb, em = 0.0f;
    const float il = s->ie_lim;
    int i;
    assg__loop_bounds(&s->loop, rb, yb, &eb, &deb);
    sb = deb + assg__env_mul(s->c1, eb) + assg__env_mul(s->c0, il);      /* eq. 9 */
    xb = (eb > il) ? eb : il;
    xb = (xb > deb) ? xb : deb;                                            /* |e|, |int(e)|, |de| */
    for (i = 0; eta != NULL && i < 3; i++) {
        em = (eta[i] > em) ? eta[i] : em;
    }
    {
        /* e, de; the terms of S; S (it enters sat() and eq. 21); kp e, ki int(e), kd de, u_sw, u_add (eqs. 15-16);
         * S x and eta (S x) of eq. 21 (em = 0 without adaptation) */
        const float ab[24] = { eb, 1.0f, deb, 1.0f, s->c1, eb, s->c0, il, sb, 1.0f,
                               k[0], eb, k[1], il, k[2], deb, s->k_max, 1.0f, u_add, 1.0f,
                               sb, (em > 0.0f) ? xb : 0.0f, em, assg__env_mul(sb, xb) };
        return assg__env_all(ab, 12u);
    }
}
#endif

int assg_smcpid_init(assg_smcpid_t *s, const assg_smcpid_cfg_t *cfg)
{
    int st;
    assg_sat_t sat = 0;
    if (s == NULL || cfg == NULL) {
        return ASSG_ERR_NULL;
    }
    s->magic = 0;
    st = assg__smcpid_cfg_check(cfg);
    if (st != ASSG_OK) {
        return st;
    }
    assg__loop_init(&s->loop, &cfg->loop);
    s->kp = assg_acc_from_real(cfg->kp);
    s->ki = assg_acc_from_real(cfg->ki);
    s->kd = assg_acc_from_real(cfg->kd);
    s->c1 = cfg->c1;
    s->c0 = cfg->c0;
    s->k_max = cfg->k_max;
    s->inv_beta = assg_div(ASSG_R(1.0), cfg->beta, &sat);
    s->ie = ASSG_ACC_ZERO;
    s->ie_lim = cfg->integ_limit;
#if !ASSG_FIXED
    {
        float rb, yb;
        const float k[3] = { cfg->kp, cfg->ki, cfg->kd };
        assg__loop_input_bounds(&s->loop, &rb, &yb);
        if (assg__smcpid_envelope(s, k, NULL, rb, yb, 0.0f) != ASSG_OK) {
            return ASSG_ERR_OVERFLOW;
        }
    }
#endif
    s->magic = ASSG_SMCPID_MAGIC;
    return ASSG_OK;
}

int assg_smcpid_reset(assg_smcpid_t *s)
{
    if (s == NULL) {
        return ASSG_ERR_NULL;
    }
    if (s->magic != ASSG_SMCPID_MAGIC) {
        return ASSG_ERR_STATE;
    }
    assg__loop_reset(&s->loop);
    s->ie = ASSG_ACC_ZERO;
    return ASSG_OK;
}

int assg__smcpid_step_ex(assg_smcpid_t *s, assg_real_t r, assg_real_t y, assg_real_t u_add,
                         int check_y, assg_real_t *u, assg_smcpid_info_t *info, int gains)
{
    assg_real_t e, de, ie, sv, u_pid, u_sw, u_raw;
    assg_sat_t *sat;
    int st;
    if (s == NULL || u == NULL) {
        if (u != NULL) {
            *u = ASSG_R(0.0);
        }
        return ASSG_ERR_NULL;
    }
    if (s->magic != ASSG_SMCPID_MAGIC) {
        *u = ASSG_R(0.0);
        return ASSG_ERR_STATE;
    }
    if (check_y) {
        st = assg__loop_check_input(&s->loop, r, y);
    } else {
        st = (assg__ok(r) && assg__ok(y) && assg__ok(u_add)) ? ASSG_OK : ASSG_ERR_NONFINITE;
    }
    if (st != ASSG_OK) {
        *u = assg__loop_safe_output(&s->loop);
        return st;
    }
    sat = &s->loop.sat;
    assg__loop_errors(&s->loop, r, y, &e, &de);                    /* eq. 6 */
    if (assg__loop_may_integrate(&s->loop, e)) {
        const assg_acc_t lim = assg_acc_from_real(s->ie_lim);
        s->ie = assg__loop_integrate(&s->loop, s->ie, e);            /* int(e) dt */
        if (s->ie > lim) {
            s->ie = lim;
        } else if (s->ie < -lim) {
            s->ie = -lim;
        }
    }
    ie = assg_acc_to_real(s->ie, sat);
    /* the sums are formed wide and saturated once (scalar.h: assg_wide_t), so that
     * saturated terms cannot reverse their sign */
    {
        assg_sat_t tsat = 0; /* the telemetry copy of u_pid: not counted */
        /* eq. 16: u_eq ~ u_PID = kp e + ki int(e) + kd de */
        const assg_wide_t pid = assg_w_add(assg_w_add(assg_w_acc_mul_real(s->kp, e), assg_w_acc_mul_real(s->ki, ie)),
                                           assg_w_acc_mul_real(s->kd, de));
        /* eq. 9: S = de + c1 e + c0 int(e) */
        sv = assg_w_to_real(assg_w_add(assg_w_add(assg_w_from_real(de), assg_w_mul(s->c1, e)),
                                       assg_w_acc_mul_real(s->ie, s->c0)), sat);
        /* eqs. 22-23: u_sw = k_max sat(S / beta) */
        u_sw = assg_mul(s->k_max, assg_sat_unit(assg_mul(sv, s->inv_beta, sat)), sat);
        /* eq. 15: u = u_eq + u_sw (+ the additive SGP term of eq. 41 in ASSG) */
        u_raw = assg_w_to_real(assg_w_add(assg_w_add(pid, assg_w_from_real(u_sw)), assg_w_from_real(u_add)), sat);
        u_pid = assg_w_to_real(pid, &tsat);
    }
    *u = assg__loop_output(&s->loop, u_raw);
    if (info != NULL) {
        info->e = e;
        info->de = de;
        info->ie = ie;
        info->s = sv;
        info->u_pid = u_pid;
        info->u_sw = u_sw;
        info->u_add = u_add;
        info->u_raw = u_raw;
        info->u = *u;
        if (gains) {
            info->kp = assg_acc_to_real(s->kp, sat);
            info->ki = assg_acc_to_real(s->ki, sat);
            info->kd = assg_acc_to_real(s->kd, sat);
        }
        info->sat_dir = s->loop.sat_dir;
    }
    return ASSG_OK;
}

int assg_smcpid_step(assg_smcpid_t *s, assg_real_t r, assg_real_t y, assg_real_t *u, assg_smcpid_info_t *info)
{
    return assg__smcpid_step_ex(s, r, y, ASSG_R(0.0), 1, u, info, 1);
}
