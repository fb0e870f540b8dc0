/*
 * Velocity and acceleration feedforward (feedforward.h).  Scaling: the products are
 * rounded to the real format and summed wide; the bound of init keeps the sum in range.
 */
#include <stddef.h>
#include "assg/feedforward.h"
#include "ctl_common.h"

#define ASSG_FEEDFORWARD_MAGIC 0x46464601u

/* k_v rd_max + k_a rdd_max, the largest |u_ff| (monotone rounding: no accepted input gives more) */
static assg_wide_t ff_peak(assg_real_t k_v, assg_real_t k_a, assg_real_t rd_max, assg_real_t rdd_max)
{
    return assg_w_add(assg_w_mul(k_v, rd_max), assg_w_mul(k_a, rdd_max));
}

/* 1 if k_v, k_a are finite, >= 0 and their peak output within ASSG_FF_U_MAX */
static int ff_gains_ok(assg_real_t k_v, assg_real_t k_a, assg_real_t rd_max, assg_real_t rdd_max)
{
    if (!assg__ok(k_v) || !assg__ok(k_a) || k_v < ASSG_R(0.0) || k_a < ASSG_R(0.0)) {
        return 0;
    }
    /* float build: an infinite product compares false, so it is refused too */
    return (ff_peak(k_v, k_a, rd_max, rdd_max) <= assg_w_from_real(ASSG_R(ASSG_FF_U_MAX))) ? 1 : 0;
}

int assg_feedforward_init(assg_feedforward_t *s, const assg_feedforward_cfg_t *cfg)
{
    if (s == NULL || cfg == NULL) {
        return ASSG_ERR_NULL;
    }
    s->magic = 0u;
    if (!assg__ok(cfg->rd_max) || !assg__ok(cfg->rdd_max) ||
        !(cfg->rd_max > ASSG_R(0.0)) || !(cfg->rdd_max > ASSG_R(0.0)) ||
        !ff_gains_ok(cfg->k_v, cfg->k_a, cfg->rd_max, cfg->rdd_max)) {
        return ASSG_ERR_CONFIG;
    }
    s->k_v = cfg->k_v;
    s->k_a = cfg->k_a;
    s->rd_max = cfg->rd_max;
    s->rdd_max = cfg->rdd_max;
    s->magic = ASSG_FEEDFORWARD_MAGIC;
    return ASSG_OK;
}

int assg__feedforward_ready(const assg_feedforward_t *s)
{
    return (s->magic == ASSG_FEEDFORWARD_MAGIC) ? 1 : 0;
}

int assg_feedforward_reset(assg_feedforward_t *s)
{
    if (s == NULL) {
        return ASSG_ERR_NULL;
    }
    return assg__feedforward_ready(s) ? ASSG_OK : ASSG_ERR_STATE;
}

int assg_feedforward_set_gains(assg_feedforward_t *s, assg_real_t k_v, assg_real_t k_a)
{
    if (s == NULL) {
        return ASSG_ERR_NULL;
    }
    if (s->magic != ASSG_FEEDFORWARD_MAGIC) {
        return ASSG_ERR_STATE;
    }
    if (!ff_gains_ok(k_v, k_a, s->rd_max, s->rdd_max)) {
        return ASSG_ERR_ARG;
    }
    s->k_v = k_v;
    s->k_a = k_a;
    return ASSG_OK;
}

int assg__feedforward_term(const assg_feedforward_t *s, assg_real_t rd, assg_real_t rdd, assg_wide_t *w)
{
    *w = assg_w_from_real(ASSG_R(0.0));
    if (s->magic != ASSG_FEEDFORWARD_MAGIC) {
        return ASSG_ERR_STATE;
    }
    if (!assg__ok(rd) || !assg__ok(rdd)) {
        return ASSG_ERR_NONFINITE;
    }
    if (rd > s->rd_max || rd < -s->rd_max || rdd > s->rdd_max || rdd < -s->rdd_max) {
        return ASSG_ERR_RANGE;
    }
    /* u_ff = k_v r' + k_a r'' (Ellis, "Feed-Forward"; Astrom and Hagglund, ch. 5): the inverse
     * of y/u = Kv / (s (tau_m s + 1)) applied to the reference, with k_v = 1/Kv, k_a = tau_m/Kv */
    *w = assg_w_add(assg_w_mul(s->k_v, rd), assg_w_mul(s->k_a, rdd));
    return ASSG_OK;
}

int assg_feedforward_step(const assg_feedforward_t *s, assg_real_t rd, assg_real_t rdd, assg_real_t *u_ff)
{
    assg_wide_t w;
    assg_sat_t unused = 0; /* the bound of init: the sum is inside the format */
    int st;
    if (s == NULL || u_ff == NULL) {
        if (u_ff != NULL) {
            *u_ff = ASSG_R(0.0);
        }
        return ASSG_ERR_NULL;
    }
    st = assg__feedforward_term(s, rd, rdd, &w);
    *u_ff = assg_w_to_real(w, &unused);
    return st;
}
