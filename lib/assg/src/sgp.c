/*
 * Smart grey predictor (sgp.h).
 */
#include <stddef.h>
#include "assg/sgp.h"
#include "assg/fuzzy.h"
#include "assg/fuzzy_rules.h"
#include "ctl_common.h"


/* ramp weight j / ASSG_SGP_RAMP, exact in both builds (R is a power of 2) */
static assg_real_t sgp__ramp_weight(unsigned j)
{
#if ASSG_FIXED
    return (assg_real_t)(j * (65536u / ASSG_SGP_RAMP));
#else
    return (float)j * (1.0f / (float)ASSG_SGP_RAMP);
#endif
}

/*
 * A prediction the SGP uses: OK, or RANGE (it left the number range or the
 * growth limit; the output holds the saturated value), which the clamp to
 * the forecast bound then takes in both builds alike.
 */
static int sgp__pred_ok(int st)
{
    return (st == ASSG_OK || st == ASSG_ERR_RANGE) ? 1 : 0;
}

static int pos(assg_real_t x)
{
    return assg_is_finite(x) && x > ASSG_R(0.0);
}

#if !ASSG_FIXED
int assg__sgp_envelope(const assg_sgp_t *s, float rb, float yb)
{
    /* e = r - y and its filtered derivative (a state); rhat (step 6); the residual is bounded by the
     * forecast clamp, and the fuzzy inputs and k_SG epshat are arguments of clamps */
    const float eb = rb + yb;
    const float ab[6] = { eb, 1.0f, 2.0f * eb, s->inv_dt,
                          rb + assg__env_mul(assg__env_mul(s->preview, (float)ASSG_GM11_DELTA_MAX), 2.0f * rb), 1.0f };
    return assg__env_all(ab, 3u);
}
#endif

int assg_sgp_init(assg_sgp_t *s, const assg_sgp_cfg_t *cfg)
{
    assg_sat_t sat = 0;
    int st, i;
    if (s == NULL || cfg == NULL) {
        return ASSG_ERR_NULL;
    }
    s->magic = 0;
    if (cfg->dt_us < 31u || cfg->dt_us > 10000000u) {
        return ASSG_ERR_CONFIG;
    }
    if (!pos(cfg->delta_min) || !assg_is_finite(cfg->delta_max) || !(cfg->delta_min < cfg->delta_max) ||
        cfg->delta_max > ASSG_R(32.0) || !assg_is_finite(cfg->delta_init) ||
        cfg->delta_init < cfg->delta_min || cfg->delta_init > cfg->delta_max) {
        return ASSG_ERR_CONFIG;
    }
    for (i = 0; i < 4; i++) {
        if (!assg_is_finite(cfg->gamma_c[i]) || cfg->gamma_c[i] < ASSG_R(0.0) ||
            !(cfg->gamma_c[i] < ASSG_R(1.0)) || (i > 0 && !(cfg->gamma_c[i - 1] < cfg->gamma_c[i]))) {
            return ASSG_ERR_CONFIG;
        }
    }
    if (!pos(cfg->e_scale) || !pos(cfg->de_scale) || !pos(cfg->r_scale) || !pos(cfg->dr_scale) ||
        !assg_is_finite(cfg->de_tau) || cfg->de_tau < ASSG_R(0.0) || !assg_is_finite(cfg->k_sg) ||
        !assg_is_finite(cfg->comp_limit) || cfg->comp_limit < ASSG_R(0.0) ||
        !assg_is_finite(cfg->preview) || cfg->preview < ASSG_R(0.0) || cfg->preview > ASSG_R(1.0) ||
        !assg_is_finite(cfg->pred_weight) || cfg->pred_weight < ASSG_R(0.0) || cfg->pred_weight > ASSG_R(1.0)) {
        return ASSG_ERR_CONFIG;
    }
    st = assg_gm11_init(&s->gm1, &cfg->gm1);
    if (st != ASSG_OK) {
        return st;
    }
    st = assg_gm11_init(&s->gm2, &cfg->gm2);
    if (st != ASSG_OK) {
        return st;
    }
    /* APS output terms ES, S, M, L, EL evenly spaced over [delta_min, delta_max] */
    for (i = 0; i < 5; i++) {
        s->delta_c[i] = assg_add(cfg->delta_min,
                                 assg_div(assg_mul_int(assg_sub(cfg->delta_max, cfg->delta_min, &sat), i, &sat),
                                          ASSG_R(4.0), &sat), &sat);
    }
    for (i = 0; i < 4; i++) {
        s->gamma_c[i] = cfg->gamma_c[i];
    }
    s->delta_init = cfg->delta_init;
    s->inv_e_scale = assg_div(ASSG_R(1.0), cfg->e_scale, &sat);
    s->inv_de_scale = assg_div(ASSG_R(1.0), cfg->de_scale, &sat);
    s->inv_r_scale = assg_div(ASSG_R(1.0), cfg->r_scale, &sat);
    s->inv_dr_scale = assg_div(ASSG_R(1.0), cfg->dr_scale, &sat);
#if ASSG_FIXED
    s->inv_dt = (assg_real_t)((65536000000u + (uint64_t)cfg->dt_us / 2u) / cfg->dt_us);
#else
    s->inv_dt = 1e6f / (float)cfg->dt_us;
#endif
    s->de_alpha = assg_div(ASSG_R(1.0), assg_add(ASSG_R(1.0), assg_mul(cfg->de_tau, s->inv_dt, &sat), &sat), &sat);
    s->k_sg = cfg->k_sg;
    s->comp_limit = cfg->comp_limit;
    s->preview = cfg->preview;
    s->pred_weight = cfg->pred_weight;
    if (sat != 0u) {
        return ASSG_ERR_CONFIG; /* a scale too small for the number format */
    }
#if !ASSG_FIXED
    if (assg__sgp_envelope(s, ASSG_SGP_IN_MAX, ASSG_SGP_IN_MAX) != ASSG_OK) {
        return ASSG_ERR_OVERFLOW;
    }
#endif
    s->magic = ASSG_SGP_MAGIC;
    return assg_sgp_reset(s);
}

int assg_sgp_reset(assg_sgp_t *s)
{
    int st;
    if (s == NULL) {
        return ASSG_ERR_NULL;
    }
    if (s->magic != ASSG_SGP_MAGIC) {
        return ASSG_ERR_STATE;
    }
    st = assg_gm11_reset(&s->gm1);
    if (st == ASSG_OK) {
        st = assg_gm11_reset(&s->gm2);
    }
    s->delta = s->delta_init;
    s->prev_e = ASSG_R(0.0);
    s->de = ASSG_R(0.0);
    s->prev_r = ASSG_R(0.0);
    s->prev_resid = ASSG_R(0.0);
    s->y_hat1 = ASSG_R(0.0);
    s->have_y_hat1 = 0;
    s->primed = 0;
    s->ramp1 = 0;
    s->ramp2 = 0;
    s->sat = 0;
    return st;
}

int assg_sgp_step(assg_sgp_t *s, assg_real_t r, assg_real_t y, assg_real_t *y_hat,
                  assg_real_t *r_hat, assg_real_t *du, assg_sgp_info_t *info)
{
    if (s == NULL || y_hat == NULL || r_hat == NULL || du == NULL) {
        return ASSG_ERR_NULL;
    }
    *y_hat = y;
    *r_hat = r;
    *du = ASSG_R(0.0);
    if (s->magic != ASSG_SGP_MAGIC) {
        return ASSG_ERR_STATE;
    }
    if (!assg_is_finite(r) || !assg_is_finite(y)) {
        return ASSG_ERR_NONFINITE;
    }
    if (r < ASSG_SGP_IN_MIN || r > ASSG_SGP_IN_MAX || y < ASSG_SGP_IN_MIN || y > ASSG_SGP_IN_MAX) {
        return ASSG_ERR_RANGE;
    }
    assg__sgp_step_in(s, r, y, ASSG_SGP_IN_MIN, ASSG_SGP_IN_MAX, y_hat, r_hat, du, info);
    return ASSG_OK;
}

void assg__sgp_step_in(assg_sgp_t *s, assg_real_t r, assg_real_t y, assg_real_t lo, assg_real_t hi,
                       assg_real_t *y_hat, assg_real_t *r_hat, assg_real_t *du, assg_sgp_info_t *info)
{
    assg_sat_t *sat;
    assg_real_t e, resid, dresid, x1, x2, delta_as, gamma, yh, rh, eh, d, eh_lim;
    int st1, st2;
    sat = &s->sat;
    *du = ASSG_R(0.0);
    {
        assg_sat_t lsat = 0; /* a limit (saturated to the format), not counted */
        eh_lim = assg_sub(hi, lo, &lsat); /* |y - yhat(k | k-1)| <= hi - lo: the bound of the residual */
    }
    /* 1. residual of the one-step prediction made at k-1 (eqs. 33-34) */
    if (s->have_y_hat1) {
        resid = assg_sub(y, s->y_hat1, sat);
        (void)assg_gm11_push(&s->gm2, resid);
    } else {
        resid = ASSG_R(0.0);
    }
    /* 2. the output enters the GM1 window (eq. 24) */
    (void)assg_gm11_push(&s->gm1, y);
    /* 3. fuzzy step size: APS on (e, de), AEF on (eps, deps) */
    e = assg_sub(r, y, sat);
    if (!s->primed) {
        s->prev_e = e;
        s->prev_r = r;
        s->prev_resid = resid;
        s->de = ASSG_R(0.0);
        s->primed = 1;
    } else {
        const assg_real_t raw = assg_mul(assg_sub(e, s->prev_e, sat), s->inv_dt, sat);
        s->de = assg_add(s->de, assg_mul(s->de_alpha, assg_sub(raw, s->de, sat), sat), sat);
    }
    dresid = assg_mul(assg_sub(resid, s->prev_resid, sat), s->inv_dt, sat);
    x1 = assg_mul(e, s->inv_e_scale, sat);
    x2 = assg_mul(s->de, s->inv_de_scale, sat);
    if (assg_fuzzy_eval(&assg_fuzzy_aps, s->delta_c, x1, x2, &delta_as, sat) != ASSG_OK) {
        delta_as = s->delta;
    }
    x1 = assg_mul(resid, s->inv_r_scale, sat);
    x2 = assg_mul(dresid, s->inv_dr_scale, sat);
    if (assg_fuzzy_eval(&assg_fuzzy_aef, s->gamma_c, x1, x2, &gamma, sat) != ASSG_OK) {
        gamma = s->gamma_c[3];
    }
    if (s->ramp1 < ASSG_SGP_RAMP) {
        /* ramp-in (sgp.h): the AEF's judgement of a young model enters with the
         * weight w1 = ramp1 / R, from gamma_L, its value for a zero residual */
        gamma = assg_add(s->gamma_c[3], assg_mul(sgp__ramp_weight(s->ramp1), assg_sub(gamma, s->gamma_c[3], sat), sat),
                         sat);
    }
    /* eq. 32: delta(k) = gamma delta(k-1) + (1 - gamma) delta_AS */
    d = assg_add(assg_mul(gamma, s->delta, sat),
                 assg_mul(assg_sub(ASSG_R(1.0), gamma, sat), delta_as, sat), sat);
    s->delta = assg_clamp(d, s->delta_c[0], s->delta_c[4]);
    /* 4. GM1: yhat(k + delta) and yhat(k + 1) (eqs. 25-31) */
    st1 = assg_gm11_fit(&s->gm1);
    if (st1 == ASSG_OK && sgp__pred_ok(assg_gm11_predict2(&s->gm1, s->delta, ASSG_R(1.0), &yh, &s->y_hat1))) {
        /* both predictions clamped to [lo, hi] (sgp.h: the forecast bound) */
        yh = assg_clamp(yh, lo, hi);
        s->y_hat1 = assg_clamp(s->y_hat1, lo, hi);
        s->have_y_hat1 = 1;
        s->ramp1 = (uint8_t)((s->ramp1 < ASSG_SGP_RAMP) ? s->ramp1 + 1u : ASSG_SGP_RAMP);
    } else {
        yh = y;
        s->have_y_hat1 = 0;
        s->ramp1 = 0;
    }
    /* 5. GM2: epshat(k + 1) (eqs. 35-40), compensation (eq. 41) */
    st2 = assg_gm11_fit(&s->gm2);
    if (st2 == ASSG_OK && sgp__pred_ok(assg_gm11_predict(&s->gm2, ASSG_R(1.0), &eh))) {
        assg_real_t c;
        eh = assg_clamp(eh, -eh_lim, eh_lim); /* eh_lim >= 0: -eh_lim is exact */
        c = assg_mul(s->k_sg, eh, sat);
        s->ramp2 = (uint8_t)((s->ramp2 < ASSG_SGP_RAMP) ? s->ramp2 + 1u : ASSG_SGP_RAMP);
        if (s->ramp2 < ASSG_SGP_RAMP) {
            c = assg_mul(sgp__ramp_weight(s->ramp2), c, sat);             /* ramp-in, w2 = ramp2 / R */
        }
        *du = assg_clamp(c, assg_neg(s->comp_limit, sat), s->comp_limit);
    } else {
        eh = ASSG_R(0.0);
        s->ramp2 = 0;
    }
    /* ramp-in: the prediction enters with the weight w1 = ramp1 / R (sgp.h) */
    if (s->ramp1 < ASSG_SGP_RAMP && s->ramp1 != 0u) {
        yh = assg_add(y, assg_mul(sgp__ramp_weight(s->ramp1), assg_sub(yh, y, sat), sat), sat);
    }
    /* not in the paper: yhat = y + pred_weight (yhat - y) (sgp.h); 1 leaves the paper's yhat, 0 gives y */
    if (s->pred_weight == ASSG_R(0.0)) {
        yh = y;
    } else if (s->pred_weight != ASSG_R(1.0)) {
        yh = assg_add(y, assg_mul(s->pred_weight, assg_sub(yh, y, sat), sat), sat);
    }
    /* 6. the reference at the same horizon */
    rh = assg_add(r, assg_mul(assg_mul(s->preview, s->delta, sat), assg_sub(r, s->prev_r, sat), sat), sat);
    s->prev_e = e;
    s->prev_r = r;
    s->prev_resid = resid;
    *y_hat = yh;
    *r_hat = rh;
    if (info != NULL) {
        info->delta = s->delta;
        info->delta_as = delta_as;
        info->gamma = gamma;
        info->y_hat = yh;
        info->r_hat = rh;
        info->resid = resid;
        info->resid_hat = eh;
        info->du = *du;
        info->gm1_status = (int8_t)st1;
        info->gm2_status = (int8_t)st2;
    }
}
