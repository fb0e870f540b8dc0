/*
 * Second-order linear ADRC (adrc.h): Gao 2003's bandwidth parameterisation,
 * Herbst 2013's discrete current observer (ZOH), the saturated command fed
 * back to the observer.
 *
 * Scaling (fixed build): the states z1 [y], z2 [y/s] and w = z3 / b0 [u] are
 * Q16.16; the small coefficients T, b0 T, b0 T^2 / 2, 1 - beta^3 and 1 / b0 are
 * Q4.27; l2 [1/s], l3 / b0 and the PD gains over b0 are Q16.16.  Each sum is
 * formed wide and saturated once (scalar.h: assg_wide_t).  The coefficients are
 * computed at init through Q32.32 intermediates; init refuses (ASSG_ERR_OVERFLOW)
 * a configuration for which one of them saturated.
 */
#include <stddef.h>
#include "assg/adrc.h"
#include "ctl_common.h"

#define ASSG_ADRC_MAGIC 0x41445201u

/* the coefficient format of an accumulator value (an init-time conversion) */
static assg_coef_t adrc_coef_of_acc(assg_acc_t a, assg_sat_t *sat)
{
    return assg_c_div_acc(a, assg_acc_from_real(ASSG_R(1.0)), sat);
}

#if !ASSG_FIXED
/* Float build: the envelope of a step (docs/controller.md); the states are bounded by their clamps. */
static int adrc_envelope(const assg_adrc_t *s)
{
    float rb, yb;
    const float ub = fmaxf(fabsf(s->loop.u_min), fabsf(s->loop.u_max));
    const float vb = s->w_max + ub;                                  /* |w + u_sat| */
    float x1b, innb, e1b, u0b;
    assg__loop_input_bounds(&s->loop, &rb, &yb);                      /* |z1| <= rb (the extended range) */
    x1b = rb + assg__env_mul(s->t, s->z2_max) + assg__env_mul(s->g1, vb);
    innb = yb + x1b;
    e1b = 2.0f * rb;
    u0b = assg__env_mul(s->kp_b, e1b) + assg__env_mul(s->kd_b, s->rd_max + s->z2_max) +
          assg__env_mul(s->inv_b0, s->rdd_max);
    {
        const float ab[24] = { s->z2_max, 1.0f, vb, 1.0f, s->t, s->z2_max, s->g1, vb, s->g2, vb, x1b, 1.0f,
                               innb, 1.0f, s->l1, innb, s->l2, innb, s->l3b, innb, s->kp_b, e1b,
                               u0b + s->w_max, 1.0f };
        return assg__env_all(ab, 12u);
    }
}
#endif

int assg_adrc_init(assg_adrc_t *s, const assg_adrc_cfg_t *cfg)
{
    assg_sat_t sat = 0;  /* saturations of the coefficients: the configuration is refused */
    assg_sat_t bnd = 0;  /* the state bounds clip to the format: a limit, not a fault */
    int st;
    if (s == NULL || cfg == NULL) {
        return ASSG_ERR_NULL;
    }
    s->magic = 0;
    st = assg__loop_cfg_check(&cfg->loop);
    if (st != ASSG_OK) {
        return st;
    }
    if (!assg__ok(cfg->omega_o) || !assg__ok(cfg->omega_c) || !assg__ok(cfg->b0) ||
        !assg__ok(cfg->rd_max) || !assg__ok(cfg->rdd_max)) {
        return ASSG_ERR_CONFIG;
    }
    if (!(cfg->omega_o > ASSG_R(0.0)) || !(cfg->omega_c > ASSG_R(0.0)) || !(cfg->b0 > ASSG_R(0.0)) ||
        cfg->rd_max < ASSG_R(0.0) || cfg->rdd_max < ASSG_R(0.0)) {
        return ASSG_ERR_CONFIG;
    }
    assg__loop_init(&s->loop, &cfg->loop);
    {
        const assg_acc_t wt_max = assg_acc_from_real(ASSG_R(ASSG_ADRC_WT_MAX));
        const assg_acc_t wot = assg_acc_mul_coef(assg_acc_from_real(cfg->omega_o), s->loop.dt, &sat);
        const assg_acc_t wct = assg_acc_mul_coef(assg_acc_from_real(cfg->omega_c), s->loop.dt, &sat);
        assg_coef_t ob, beta, ob2, ob3;
        assg_real_t q;
        if (assg_acc_lt(wt_max, wot) || assg_acc_lt(wt_max, wct)) {
            return ASSG_ERR_CONFIG; /* omega T > ASSG_ADRC_WT_MAX: outside the discretisation's range */
        }
        /* Herbst 2013: beta = exp(-omega_o T); 1 - beta = -expm1(-omega_o T), exact for small omega_o T */
        ob = assg_c_sub(ASSG_C(0.0), assg_c_expm1(assg_c_sub(ASSG_C(0.0), adrc_coef_of_acc(wot, &sat), &sat), &sat),
                        &sat);
        beta = assg_c_sub(ASSG_C(1.0), ob, &sat);
        ob2 = assg_c_mul(ob, ob, &sat);
        ob3 = assg_c_mul(ob2, ob, &sat);
        s->t = s->loop.dt;
        /* L1 = 1 - beta^3 = 3 (1 - beta) - 3 (1 - beta)^2 + (1 - beta)^3 */
        s->l1 = assg_c_add(assg_c_sub(assg_c_mul_int(ob, 3, &sat), assg_c_mul_int(ob2, 3, &sat), &sat), ob3, &sat);
        /* L2 = (3 / (2 T)) (1 - beta)^2 (1 + beta) */
        s->l2 = assg_c_mul_real(assg_c_mul(assg_c_mul(ob2, assg_c_add(ASSG_C(1.0), beta, &sat), &sat),
                                           ASSG_C(1.5), &sat),
                                s->loop.inv_dt, &sat);
        /* L3 / b0 = (1 - beta)^3 / (T^2 b0) = ((1 - beta)^3 / T) (1 / (T b0)) */
        q = assg_div(s->loop.inv_dt, cfg->b0, &sat);
        s->l3b = assg_acc_mul_real(assg_acc_mul_coef(assg_acc_from_real(s->loop.inv_dt), ob3, &sat), q, &sat);
        /* Gamma of the ZOH: b0 T and b0 T^2 / 2 */
        s->g2 = adrc_coef_of_acc(assg_acc_mul_coef(assg_acc_from_real(cfg->b0), s->loop.dt, &sat), &sat);
        s->g1 = assg_c_mul(s->g2, assg_c_mul(s->loop.dt, ASSG_C(0.5), &sat), &sat);
        /* Gao 2003: u = (omega_c^2 (r - z1) + 2 omega_c (rd - z2) + rdd - z3) / b0 */
        q = assg_div(cfg->omega_c, cfg->b0, &sat);
        s->kp_b = assg_mul(q, cfg->omega_c, &sat);
        s->kd_b = assg_mul_int(q, 2, &sat);
        s->inv_b0 = assg_c_div_real(ASSG_R(1.0), cfg->b0, &sat);
    }
    s->rd_max = cfg->rd_max;
    s->rdd_max = cfg->rdd_max;
    {
        const assg_real_t span = assg_sub(s->loop.y_max, s->loop.y_min, &bnd);
        s->z2_max = assg_w_to_real(assg_w_mul(span, s->loop.inv_dt), &bnd);          /* span / T */
        s->w_max = assg_mul_int(assg_sub(s->loop.u_max, s->loop.u_min, &bnd), 2, &bnd); /* 2 (u_max - u_min) */
    }
    if (sat != 0u) {
        return ASSG_ERR_OVERFLOW;
    }
#if !ASSG_FIXED
    if (adrc_envelope(s) != ASSG_OK) {
        return ASSG_ERR_OVERFLOW;
    }
#endif
    s->z1 = ASSG_R(0.0);
    s->z2 = ASSG_R(0.0);
    s->w = ASSG_R(0.0);
    s->u_prev = ASSG_R(0.0);
    s->magic = ASSG_ADRC_MAGIC;
    return ASSG_OK;
}

int assg_adrc_reset(assg_adrc_t *s)
{
    if (s == NULL) {
        return ASSG_ERR_NULL;
    }
    if (s->magic != ASSG_ADRC_MAGIC) {
        return ASSG_ERR_STATE;
    }
    assg__loop_reset(&s->loop);
    s->z1 = ASSG_R(0.0);
    s->z2 = ASSG_R(0.0);
    s->w = ASSG_R(0.0);
    s->u_prev = ASSG_R(0.0);
    return ASSG_OK;
}

/* x clamped to [lo, hi]; *hit set if it bound */
static assg_real_t adrc_bound(assg_real_t x, assg_real_t lo, assg_real_t hi, uint8_t *hit)
{
    if (x < lo || x > hi) {
        *hit = 1u;
    }
    return assg_clamp(x, lo, hi);
}

int assg_adrc_step(assg_adrc_t *s, assg_real_t r, assg_real_t rd, assg_real_t rdd, assg_real_t y,
                   assg_real_t *u, assg_adrc_info_t *info)
{
    assg_sat_t *sat;
    assg_real_t innov = ASSG_R(0.0);
    assg_real_t u0, u_raw;
    uint8_t hit = 0u;
    int st;
    if (s == NULL || u == NULL) {
        if (u != NULL) {
            *u = ASSG_R(0.0);
        }
        return ASSG_ERR_NULL;
    }
    if (s->magic != ASSG_ADRC_MAGIC) {
        *u = ASSG_R(0.0);
        return ASSG_ERR_STATE;
    }
    st = assg__loop_check_input(&s->loop, r, y);
    if (st == ASSG_OK && (!assg__ok(rd) || !assg__ok(rdd))) {
        st = ASSG_ERR_NONFINITE;
    }
    if (st == ASSG_OK) {
        assg_sat_t chk = 0; /* -rd_max, -rdd_max cannot saturate (both >= 0); not the instance's counter */
        if (rd < assg_neg(s->rd_max, &chk) || rd > s->rd_max || rdd < assg_neg(s->rdd_max, &chk) ||
            rdd > s->rdd_max) {
            st = ASSG_ERR_RANGE;
        }
    }
    if (st != ASSG_OK) {
        *u = assg__loop_safe_output(&s->loop);
        return st;
    }
    sat = &s->loop.sat;
    if (!s->loop.primed) {
        /* the first sample after a reset: the observer starts at rest at the measurement */
        s->z1 = y;
        s->z2 = ASSG_R(0.0);
        s->w = ASSG_R(0.0);
        s->loop.primed = 1u;
    } else {
        assg_real_t lo, hi, x1, x2;
        /* Herbst 2013, prediction: x- = Phi z(k-1) + Gamma u_sat(k-1), with z3 = b0 w */
        const assg_real_t v = assg_add(s->w, s->u_prev, sat);
        x1 = assg_w_to_real(assg_w_add(assg_w_add(assg_w_from_real(s->z1), assg_w_from_real(assg_c_mul_real(s->t, s->z2, sat))),
                                       assg_w_from_real(assg_c_mul_real(s->g1, v, sat))), sat);
        x2 = assg_add(s->z2, assg_c_mul_real(s->g2, v, sat), sat);
        /* correction: z(k) = x- + L (y(k) - x1-) */
        innov = assg_sub(y, x1, sat);
        assg__loop_ext_range(&s->loop, &lo, &hi);
        s->z1 = adrc_bound(assg_add(x1, assg_c_mul_real(s->l1, innov, sat), sat), lo, hi, &hit);
        s->z2 = adrc_bound(assg_add(x2, assg_mul(s->l2, innov, sat), sat), assg_neg(s->z2_max, sat), s->z2_max, &hit);
        s->w = adrc_bound(assg_add(s->w, assg_mul(s->l3b, innov, sat), sat), assg_neg(s->w_max, sat), s->w_max, &hit);
    }
    /* Gao 2003: u0 / b0 = (omega_c^2 / b0) (r - z1) + (2 omega_c / b0) (rd - z2) + rdd / b0; u = u0 / b0 - z3 / b0 */
    {
        assg_sat_t tsat = 0; /* the telemetry copy: not counted */
        const assg_wide_t u0w = assg_w_add(assg_w_add(assg_w_mul(s->kp_b, assg_sub(r, s->z1, sat)),
                                                      assg_w_mul(s->kd_b, assg_sub(rd, s->z2, sat))),
                                           assg_w_from_real(assg_c_mul_real(s->inv_b0, rdd, sat)));
        u_raw = assg_w_to_real(assg_w_add(u0w, -assg_w_from_real(s->w)), sat);
        u0 = assg_w_to_real(u0w, &tsat);
    }
    *u = assg__loop_output(&s->loop, u_raw);
    s->u_prev = *u; /* the saturated command, fed back to the observer */
    if (info != NULL) {
        info->z1 = s->z1;
        info->z2 = s->z2;
        info->w = s->w;
        info->innov = innov;
        info->u0 = u0;
        info->u_raw = u_raw;
        info->u = *u;
        info->sat_dir = s->loop.sat_dir;
        info->clamped = hit;
    }
    return ASSG_OK;
}
