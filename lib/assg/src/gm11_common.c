/*
 * GM(1,1) of gm11.h, the part both number builds share: the public
 * functions with their argument and configuration checks, the rolling window
 * (eq. 24), the fallback to holding x(n) in predict.  The fit and the
 * prediction of the build are in gm11_float.c or gm11_fixed.c
 * (gm11_internal.h, which also has the notation).
 */
#include <stddef.h>
#include "gm11_internal.h"

GM11_INLINE int gm11__check(const assg_gm11_t *g)
{
    if (g == NULL) {
        return ASSG_ERR_NULL;
    }
    if (g->magic != ASSG_GM11_MAGIC) {
        return ASSG_ERR_STATE;
    }
    return ASSG_OK;
}

/* ========================================================================= */
/*                            public functions                               */
/* ========================================================================= */
int assg_gm11_init(assg_gm11_t *g, const assg_gm11_cfg_t *cfg)
{
    if (g == NULL || cfg == NULL) {
        return ASSG_ERR_NULL;
    }
    g->magic = 0u;
    if (cfg->n < ASSG_GM11_MIN_N || cfg->n > ASSG_GM11_MAX_N) {
        return ASSG_ERR_CONFIG;
    }
    if (cfg->shift != ASSG_GM11_SHIFT_NONE && cfg->shift != ASSG_GM11_SHIFT_TO_LEVEL) {
        return ASSG_ERR_CONFIG;
    }
    if (cfg->shift == ASSG_GM11_SHIFT_TO_LEVEL &&
        (!assg_is_finite(cfg->level) || !(cfg->level > ASSG_R(0.0)))) {
        return ASSG_ERR_CONFIG;
    }
    g->n = cfg->n;
    g->shift = (uint8_t)cfg->shift;
    g->level = (cfg->shift == ASSG_GM11_SHIFT_NONE) ? ASSG_R(0.0) : cfg->level;
    g->magic = ASSG_GM11_MAGIC;
    return assg_gm11_reset(g);
}

int assg_gm11_reset(assg_gm11_t *g)
{
    unsigned i;
    const int st = gm11__check(g);
    if (st != ASSG_OK) {
        return st;
    }
    for (i = 0u; i < ASSG_GM11_MAX_N; i++) {
        g->buf[i] = ASSG_R(0.0);
    }
    g->pos = 0u;
    g->count = 0u;
    g->model = (uint8_t)ASSG_GM11_MODEL_NONE;
    g->a = ASSG_C(0.0);
    g->c = 0;
#if ASSG_FIXED
    g->x1 = 0;
#else
    g->base = 0;
    g->x1s = 0;
#endif
    g->m0 = ASSG_R(0.0);
    g->sat = 0u;
    return ASSG_OK;
}

int assg_gm11_push(assg_gm11_t *g, assg_real_t x)
{
    unsigned p, n;
    const int st = gm11__check(g);
    if (st != ASSG_OK) {
        return st;
    }
    if (!assg_is_finite(x)) {
        return ASSG_ERR_NONFINITE;
    }
    n = g->n;
    p = g->pos;
    g->buf[p] = x;                                           /* eq. 24: rolling window */
    g->pos = (uint8_t)((p + 1u == n) ? 0u : p + 1u);
    if (g->count < n) {
        g->count++;
    }
    return ASSG_OK;
}

int assg_gm11_fit(assg_gm11_t *g)
{
    const int st = gm11__check(g);
    if (st != ASSG_OK) {
        return st;
    }
    if (g->count < g->n) {
        return ASSG_ERR_NOT_READY;
    }
    return assg__gm11_fit(g);
}

/* NONFINITE or ARG for a delta predict refuses */
GM11_INLINE int gm11__delta_check(assg_real_t delta)
{
    if (!assg_is_finite(delta)) {
        return ASSG_ERR_NONFINITE;
    }
    if (delta < ASSG_R(0.0) || delta > ASSG_R(ASSG_GM11_DELTA_MAX)) {
        return ASSG_ERR_ARG;
    }
    return ASSG_OK;
}

/*
 * What predict and predict2 check before they write anything, in this order:
 * the instance, the outputs (outs_ok), the deltas, a model.  predict passes
 * its delta twice (the second test folds into the first).
 */
GM11_INLINE int gm11__pred_check(const assg_gm11_t *g, int outs_ok, assg_real_t delta1, assg_real_t delta2)
{
    int st = gm11__check(g);
    if (st != ASSG_OK) {
        return st;
    }
    if (!outs_ok) {
        return ASSG_ERR_NULL;
    }
    st = gm11__delta_check(delta1);
    if (st == ASSG_OK) {
        st = gm11__delta_check(delta2);
    }
    if (st != ASSG_OK) {
        return st;
    }
    return (g->model == (uint8_t)ASSG_GM11_MODEL_NONE) ? ASSG_ERR_NOT_READY : ASSG_OK;
}

int assg_gm11_predict(const assg_gm11_t *g, assg_real_t delta, assg_real_t *out)
{
    const int st = gm11__pred_check(g, out != NULL, delta, delta);
    if (st != ASSG_OK) {
        return st;
    }
    if (g->model == (uint8_t)ASSG_GM11_MODEL_HOLD) {
        *out = g->m0;
        return ASSG_OK;
    }
    return assg__gm11_predict(g, delta, out);
}

int assg_gm11_predict2(const assg_gm11_t *g, assg_real_t delta1, assg_real_t delta2, assg_real_t *out1,
                       assg_real_t *out2)
{
    const int st = gm11__pred_check(g, out1 != NULL && out2 != NULL, delta1, delta2);
    if (st != ASSG_OK) {
        return st;
    }
    if (g->model == (uint8_t)ASSG_GM11_MODEL_HOLD) {
        *out1 = g->m0;
        *out2 = g->m0;
        return ASSG_OK;
    }
    return assg__gm11_predict2(g, delta1, delta2, out1, out2);
}

int assg_gm11_get_ab(const assg_gm11_t *g, float *a, float *b)
{
    const int st = gm11__check(g);
    if (st != ASSG_OK) {
        return st;
    }
    if (a == NULL || b == NULL) {
        return ASSG_ERR_NULL;
    }
    if (g->model == (uint8_t)ASSG_GM11_MODEL_NONE) {
        return ASSG_ERR_NOT_READY;
    }
    assg__gm11_get_ab(g, a, b);
    return ASSG_OK;
}
