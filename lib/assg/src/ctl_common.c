/*
 * Shared error dynamics of the PID-family controllers (see ctl_common.h).
 */
#include "ctl_common.h"

int assg__loop_cfg_check(const assg_loop_cfg_t *c)
{
    if (!assg__ok(c->u_min) || !assg__ok(c->u_max) ||
        !assg__ok(c->y_min) || !assg__ok(c->y_max) || !assg__ok(c->d_tau) ||
        !assg__ok(c->d_ref_weight)) {
        return ASSG_ERR_CONFIG;
    }
    /* 1/dt must be representable in Q16.16: dt >= 31 us */
    if (c->dt_us < 31u || c->dt_us > 10000000u) {
        return ASSG_ERR_CONFIG;
    }
    if (!(c->u_min < c->u_max) || !(c->y_min < c->y_max)) {
        return ASSG_ERR_CONFIG;
    }
    if (c->d_tau < ASSG_R(0.0) || c->d_ref_weight < ASSG_R(0.0) || c->d_ref_weight > ASSG_R(1.0)) {
        return ASSG_ERR_CONFIG;
    }
    return ASSG_OK;
}

void assg__loop_init(assg_loop_t *l, const assg_loop_cfg_t *c)
{
    assg_sat_t s = 0;
    l->u_min = c->u_min;
    l->u_max = c->u_max;
    l->y_min = c->y_min;
    l->y_max = c->y_max;
    l->d_ref_weight = c->d_ref_weight;
#if ASSG_FIXED
    /* exact integer arithmetic: dt = dt_us 2^27 / 1e6, 1/dt = 1e6 2^16 / dt_us */
    l->dt = (assg_coef_t)(((uint64_t)c->dt_us * 134217728u + 500000u) / 1000000u);
    l->inv_dt = (assg_real_t)((65536000000u + (uint64_t)c->dt_us / 2u) / c->dt_us);
#else
    l->dt = (float)c->dt_us * 1e-6f;
    l->inv_dt = 1e6f / (float)c->dt_us;
#endif
    /* filter gain dt / (tau + dt) = 1 / (1 + tau / dt) */
    l->d_alpha = assg_div(ASSG_R(1.0), assg_add(ASSG_R(1.0), assg_mul(c->d_tau, l->inv_dt, &s), &s), &s);
    l->sat = 0;
    assg__loop_reset(l);
}

void assg__loop_reset(assg_loop_t *l)
{
    l->prev_dsig = ASSG_R(0.0);
    l->de = ASSG_R(0.0);
    l->sat_dir = 0;
    l->primed = 0;
}

void assg__loop_ext_range(const assg_loop_t *l, assg_real_t *lo, assg_real_t *hi)
{
#if ASSG_FIXED
    /* exact in int64, clamped to the format (a limit, not a saturation of the step: not counted) */
    const int64_t span = (int64_t)l->y_max - (int64_t)l->y_min;
    const int64_t a = (int64_t)l->y_min - span, b = (int64_t)l->y_max + span;
    *lo = (a < INT32_MIN) ? INT32_MIN : (int32_t)a;
    *hi = (b > INT32_MAX) ? INT32_MAX : (int32_t)b;
#else
    const float span = l->y_max - l->y_min; /* finite: the envelope of init */
    *lo = l->y_min - span;
    *hi = l->y_max + span;
#endif
}

int assg__loop_check_input(const assg_loop_t *l, assg_real_t r, assg_real_t y)
{
    assg_real_t r_lo, r_hi;
    if (!assg__ok(r) || !assg__ok(y)) {
        return ASSG_ERR_NONFINITE;
    }
    if (y < l->y_min || y > l->y_max) {
        return ASSG_ERR_RANGE;
    }
    assg__loop_ext_range(l, &r_lo, &r_hi);
    if (r < r_lo || r > r_hi) {
        return ASSG_ERR_RANGE;
    }
    return ASSG_OK;
}

#if !ASSG_FIXED
float assg__env_mul(float a, float b)
{
    return (a == 0.0f || b == 0.0f) ? 0.0f : a * b;
}

int assg__env_all(const float *ab, unsigned n)
{
    const float *p = ab;
    unsigned i;
    for (i = 0; i < n; i++, p += 2) {
        if (!(assg__env_mul(p[0], p[1]) <= ASSG_ENVELOPE)) { /* false for +inf and NaN */
            return ASSG_ERR_OVERFLOW;
        }
    }
    return ASSG_OK;
}

void assg__loop_input_bounds(const assg_loop_t *l, float *rb, float *yb)
{
    const float lo = fabsf(l->y_min), hi = fabsf(l->y_max);
    *yb = (lo > hi) ? lo : hi;
    *rb = *yb + (l->y_max - l->y_min); /* |r| <= max(|y_min - span|, |y_max + span|) */
}

void assg__loop_bounds(const assg_loop_t *l, float rb, float yb, float *eb, float *deb)
{
    *eb = rb + yb;                                                        /* e = r - y */
    /* w r - y, and the raw derivative (dsig(k) - dsig(k-1)) / dt */
    *deb = assg__env_mul(2.0f * (assg__env_mul(l->d_ref_weight, rb) + yb), l->inv_dt);
}
#endif

void assg__loop_errors(assg_loop_t *l, assg_real_t r, assg_real_t y,
                       assg_real_t *e, assg_real_t *de)
{
    /* eq. 6: the tracking error */
    const assg_real_t err = assg_sub(r, y, &l->sat);
    const assg_real_t dsig = assg_sub(assg_mul(l->d_ref_weight, r, &l->sat), y, &l->sat);
    if (!l->primed) {
        l->prev_dsig = dsig; /* seed: zero derivative on the first sample */
        l->de = ASSG_R(0.0);
        l->primed = 1;
    } else {
        const assg_real_t raw = assg_mul(assg_sub(dsig, l->prev_dsig, &l->sat), l->inv_dt, &l->sat);
        /* first-order low-pass: de += alpha (raw - de) */
        l->de = assg_add(l->de, assg_mul(l->d_alpha, assg_sub(raw, l->de, &l->sat), &l->sat), &l->sat);
        l->prev_dsig = dsig;
    }
    *e = err;
    *de = l->de;
}

assg_real_t assg__loop_safe_output(const assg_loop_t *l)
{
    return assg_clamp(ASSG_R(0.0), l->u_min, l->u_max);
}

assg_real_t assg__loop_output(assg_loop_t *l, assg_real_t u_raw)
{
    if (u_raw > l->u_max) {
        l->sat_dir = 1;
        return l->u_max;
    }
    if (u_raw < l->u_min) {
        l->sat_dir = -1;
        return l->u_min;
    }
    l->sat_dir = 0;
    return u_raw;
}
