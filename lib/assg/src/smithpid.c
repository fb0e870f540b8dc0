/*
 * PID with a filtered Smith predictor (smithpid.h).
 *
 * Scaling (fixed build): Kv T, a = exp(-T / tau_m), Kv tau_m (1 - a) and c are
 * Q4.27; the lag state l is Q32.32 (its increments at a close to 1 are far
 * below one Q16.16 LSB); the sum of the last d commands is exact in Q32.32 and
 * multiplied by Kv T once; y_p is summed wide and saturated once.  Init refuses
 * (ASSG_ERR_OVERFLOW) a configuration for which a coefficient saturated.
 */
#include <stddef.h>
#include "assg/smithpid.h"
#include "ctl_common.h"

#define ASSG_SMITHPID_MAGIC 0x534D5001u

static assg_acc_t sp_acc_of_coef(assg_coef_t c, assg_sat_t *sat)
{
    return assg_acc_mul_coef(assg_acc_from_real(ASSG_R(1.0)), c, sat);
}

static assg_coef_t sp_coef_of_acc(assg_acc_t a, assg_sat_t *sat)
{
    return assg_c_div_acc(a, assg_acc_from_real(ASSG_R(1.0)), sat);
}

/* exp(-T / tau) for tau > 0 (T / tau saturates at 16 in the fixed build: exp(-16) < 1.2e-7);
 * *one_minus = 1 - exp(-T / tau), *x = T / tau (both coefficients) */
static assg_coef_t sp_pole(const assg_loop_t *l, assg_real_t tau, assg_coef_t *one_minus, assg_coef_t *x,
                           assg_sat_t *sat)
{
    assg_sat_t lim = 0; /* T / tau beyond the coefficient range: the pole is 0 to the format's precision */
    *x = assg_c_div_acc(sp_acc_of_coef(l->dt, sat), assg_acc_from_real(tau), &lim);
    *one_minus = assg_c_sub(ASSG_C(0.0), assg_c_expm1(assg_c_sub(ASSG_C(0.0), *x, sat), sat), sat);
    return (lim != 0u) ? ASSG_C(0.0) : assg_c_sub(ASSG_C(1.0), *one_minus, sat);
}

int assg_smithpid_init(assg_smithpid_t *s, const assg_smithpid_cfg_t *cfg)
{
    assg_smithpid_cfg_t c;
    assg_sat_t sat = 0;
    assg_coef_t om, x;
    int st;
    if (s == NULL || cfg == NULL) {
        return ASSG_ERR_NULL;
    }
    s->magic = 0;
    st = assg__loop_cfg_check(&cfg->pid.loop);
    if (st != ASSG_OK) {
        return st;
    }
    if (!assg__ok(cfg->kv) || !assg__ok(cfg->tau_m) || !assg__ok(cfg->t_f) ||
        !(cfg->kv > ASSG_R(0.0)) || cfg->tau_m < ASSG_R(0.0) || cfg->t_f < ASSG_R(0.0) ||
        cfg->delay > ASSG_SMITHPID_DELAY_MAX) {
        return ASSG_ERR_CONFIG;
    }
    assg__loop_init(&s->meas, &cfg->pid.loop);
    /* the PID sees y_p in the extended range of the caller's loop */
    c = *cfg;
    assg__loop_ext_range(&s->meas, &c.pid.loop.y_min, &c.pid.loop.y_max);
    st = assg_pid_init(&s->pid, &c.pid);
    if (st != ASSG_OK) {
        return st;
    }
    s->d = cfg->delay;
    s->kvt = sp_coef_of_acc(assg_acc_mul_coef(assg_acc_from_real(cfg->kv), s->meas.dt, &sat), &sat);
    if (cfg->tau_m > ASSG_R(0.0)) {
        s->a = sp_pole(&s->meas, cfg->tau_m, &om, &x, &sat);
        if (s->a > ASSG_C(0.0)) {
            /* Kv tau_m (1 - a) = Kv T (1 - a) / (T / tau_m) */
            s->gl = assg_c_mul(s->kvt, assg_c_div_acc(sp_acc_of_coef(om, &sat), sp_acc_of_coef(x, &sat), &sat), &sat);
        } else {
            s->gl = assg_c_from_real(assg_mul(cfg->kv, cfg->tau_m, &sat), &sat); /* tau_m < T / 16: a = 0 */
        }
    } else {
        s->a = ASSG_C(0.0); /* a pure integrator: no lag */
        s->gl = ASSG_C(0.0);
    }
    if (cfg->t_f > ASSG_R(0.0)) {
        s->c = sp_pole(&s->meas, cfg->t_f, &om, &x, &sat);
    } else {
        s->c = ASSG_C(0.0);
    }
    /* the filter gain d (1 - c) of F_r = 1 + d (1 - c) (1 - z^-1) / (1 - c z^-1) */
    s->kq = assg_c_mul_real(assg_c_sub(ASSG_C(1.0), s->c, &sat), assg_from_int((int32_t)s->d, &sat), &sat);
    if (sat != 0u) {
        return ASSG_ERR_OVERFLOW;
    }
#if !ASSG_FIXED
    {
        /* the envelope (docs/controller.md): the model's terms for |u| <= ub, |y| <= yb */
        float rb, yb;
        const float ub = fmaxf(fabsf(s->meas.u_min), fabsf(s->meas.u_max));
        const float df = (float)s->d;
        const float lb = assg__env_mul(assg__env_mul(cfg->kv, cfg->tau_m), ub); /* |l| <= Kv tau_m ub */
        const float sb = assg__env_mul(assg__env_mul(s->kvt, ub), df);           /* Kv T sum u */
        float deb, yp;
        assg__loop_input_bounds(&s->meas, &rb, &yb);
        deb = 2.0f * yb + assg__env_mul(s->kvt, ub) + 2.0f * lb;
        yp = yb + sb + 2.0f * lb + assg__env_mul(df, deb);
        {
            const float ab[12] = { lb, 1.0f, sb, 1.0f, deb, 1.0f, s->kq, deb, df, deb, yp, 1.0f };
            if (assg__env_all(ab, 6u) != ASSG_OK) {
                return ASSG_ERR_OVERFLOW;
            }
        }
    }
#endif
    s->magic = ASSG_SMITHPID_MAGIC;
    return assg_smithpid_reset(s);
}

int assg_smithpid_reset(assg_smithpid_t *s)
{
    uint32_t i;
    if (s == NULL) {
        return ASSG_ERR_NULL;
    }
    if (s->magic != ASSG_SMITHPID_MAGIC) {
        return ASSG_ERR_STATE;
    }
    (void)assg_pid_reset(&s->pid);
    for (i = 0; i <= ASSG_SMITHPID_DELAY_MAX; i++) {
        s->u_hist[i] = ASSG_R(0.0);
        s->l_hist[i] = ASSG_R(0.0);
    }
    s->head = 0u;
    s->l = ASSG_ACC_ZERO;
    s->p = ASSG_R(0.0);
    s->y_prev = ASSG_R(0.0);
    s->primed = 0u;
    return ASSG_OK;
}

int assg_smithpid_step(assg_smithpid_t *s, assg_real_t r, assg_real_t y, assg_real_t *u,
                       assg_smithpid_info_t *info)
{
    assg_sat_t *sat;
    assg_real_t lnow, ld, u_old, l_old, y_sp, p, y_p;
    uint32_t n, old;
    int st;
    if (s == NULL || u == NULL) {
        if (u != NULL) {
            *u = ASSG_R(0.0);
        }
        return ASSG_ERR_NULL;
    }
    if (s->magic != ASSG_SMITHPID_MAGIC) {
        *u = ASSG_R(0.0);
        return ASSG_ERR_STATE;
    }
    st = assg__loop_check_input(&s->meas, r, y);
    if (st != ASSG_OK) {
        *u = assg__loop_safe_output(&s->meas);
        return st;
    }
    sat = &s->pid.loop.sat;
    n = s->d + 1u;                     /* ring length: u(k-1) .. u(k-d-1) */
    old = (s->head + 1u) % n;          /* u(k-d-1), l(k-d-1) */
    lnow = assg_acc_to_real(s->l, sat);
    ld = (s->d == 0u) ? lnow : s->l_hist[(s->head + 2u) % n]; /* l(k-d) */
    u_old = s->u_hist[old];
    l_old = s->l_hist[old];
    {
        /* classic part: yhat(k) - yhat(k-d) = Kv T sum_{j=1..d} u(k-j) + l(k) - l(k-d) */
        assg_acc_t sum = ASSG_ACC_ZERO;
        uint32_t i;
        for (i = 0; i < n; i++) {
            if (i != old) {
                sum = assg_acc_add(sum, assg_acc_from_real(s->u_hist[i]), sat);
            }
        }
        y_sp = assg_w_to_real(assg_w_add(assg_w_from_real(assg_acc_to_real(assg_acc_mul_coef(sum, s->kvt, sat), sat)),
                                         assg_w_add(assg_w_from_real(lnow), -assg_w_from_real(ld))), sat);
    }
    {
        /* increment of the prediction error y - yhat(k-d), and p = (F_r - 1) of it */
        const assg_real_t dy = s->primed ? assg_sub(y, s->y_prev, sat) : ASSG_R(0.0);
        const assg_real_t de = assg_w_to_real(assg_w_add(assg_w_from_real(dy),
                                       -assg_w_add(assg_w_from_real(assg_c_mul_real(s->kvt, u_old, sat)),
                                                   assg_w_add(assg_w_from_real(ld), -assg_w_from_real(l_old)))),
                            sat);
        p = assg_w_to_real(assg_w_add(assg_w_from_real(assg_c_mul_real(s->c, s->p, sat)),
                                      assg_w_mul(s->kq, de)), sat);
    }
    {
        assg_real_t lo, hi;
        assg__loop_ext_range(&s->meas, &lo, &hi);
        y_p = assg_clamp(assg_w_to_real(assg_w_add(assg_w_from_real(y), assg_w_add(assg_w_from_real(y_sp),
                                                                                   assg_w_from_real(p))), sat),
                         lo, hi);
    }
    st = assg_pid_step(&s->pid, r, y_p, u, (info != NULL) ? &info->pid : NULL);
    if (st != ASSG_OK) { /* not reached: r and y_p lie in the PID's ranges */
        *u = assg__loop_safe_output(&s->meas);
        return st;
    }
    /* the model advances with the saturated command: l(k+1) = a l(k) - Kv tau_m (1 - a) u(k) */
    s->l = assg_acc_sub(assg_acc_mul_coef(s->l, s->a, sat), assg_acc_mul_coef(assg_acc_from_real(*u), s->gl, sat), sat);
    s->u_hist[old] = *u;
    s->l_hist[old] = lnow;
    s->head = old;
    s->p = p;
    s->y_prev = y;
    s->primed = 1u;
    if (info != NULL) {
        info->y_p = y_p;
        info->y_sp = y_sp;
        info->p = p;
    }
    return ASSG_OK;
}
