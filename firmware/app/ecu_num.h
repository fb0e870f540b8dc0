/**
 * \file ecu_num.h
 * \brief The application's number helpers, built on lib/assg's scalar layer
 *        (assg/scalar.h): time conversions, a fixed-point sine, and the
 *        counter-less forms of the saturating operations the application
 *        uses for limits and configuration.
 *
 * The arithmetic itself (rounded divisions, scaling by a ratio, products with
 * an integer Q factor, conversions) is the scalar layer's; nothing here knows
 * the Q format of assg_real_t.  Both number builds use the same integer
 * algorithms wherever the result feeds a decision (ticks, phases), so the two
 * builds take the same branches.
 *
 * Range and scaling:
 *  - ecu_real_scale(x, num, den) = assg_scale: round(x * num / den), saturated;
 *  - ecu_sin_q30(phase) takes a phase in turns (2^32 = one turn) and returns
 *    sin(2 pi phase) in Q2.30, absolute error below 4e-9 (Taylor polynomials
 *    of degree 9 and 10 on an octant, Horner form in int64, each product
 *    rounded to nearest: assg_i64_mul_round, assg_i64_div_round);
 *  - ecu_real_mul_q30(a, s) = assg_mul_q(a, s, 30): round(a * s / 2^30), saturated.
 * The saturations of these helpers are limits, not signals: not counted.
 * All helpers are pure functions: no state, reentrant.
 */
#ifndef ECU_NUM_H
#define ECU_NUM_H

#include <stdint.h>

#include "assg/scalar.h"

#ifdef __cplusplus
extern "C" {
#endif

/** round(x * num / den), saturated (den == 0 gives 0). */
static inline assg_real_t ecu_real_scale(assg_real_t x, uint32_t num, uint32_t den)
{
    assg_sat_t limit = 0; /* a limit, not counted */
    return assg_scale(x, num, den, &limit);
}

/**
 * round(t_s * 1e6 / period_us): a duration in seconds as a number of ticks,
 * 0 for t_s <= 0, saturated at UINT32_MAX.
 */
static inline uint32_t ecu_seconds_to_ticks(assg_real_t t_s, uint32_t period_us)
{
    assg_sat_t limit = 0;
    int64_t q;
    if (period_us == 0u || !(t_s > ASSG_R(0.0))) {
        return 0u;
    }
    q = assg_to_int_scaled(t_s, 1000000u, period_us, &limit);
    return (q > (int64_t)UINT32_MAX) ? UINT32_MAX : (uint32_t)q;
}

/** round(ms * 1000 / period_us) ticks, at least 1 for ms > 0. */
static inline uint32_t ecu_ms_to_ticks(uint32_t ms, uint32_t period_us)
{
    uint64_t q;
    if (period_us == 0u || ms == 0u) {
        return 0u;
    }
    q = ((uint64_t)ms * 1000u + period_us / 2u) / period_us;
    if (q == 0u) {
        q = 1u;
    }
    return (q > UINT32_MAX) ? UINT32_MAX : (uint32_t)q;
}

/* round(a * b / 2^30) for int64 a, b with |a * b| < 2^62 */
static inline int64_t ecu__mul_q30(int64_t a, int64_t b)
{
    return assg_i64_mul_round(a, b, 30u);
}

/* round(a / b) for 0 < b < 2^16 (a 32-bit UDIV for the Horner terms in [0, 2^30]) */
static inline int64_t ecu__div_round_u16(int64_t a, uint32_t b)
{
    assg_sat_t unused = 0; /* b > 0: never counts */
    return assg_i64_div_round(a, (int64_t)b, &unused);
}

/**
 * sin(2 pi phase / 2^32) in Q2.30.
 * Octant reduction: quadrant q = phase >> 30, x = position in the quadrant
 * (30 bits); for x <= 1/2 the sine polynomial of theta = x pi/2 <= pi/4, else
 * the cosine polynomial of (1 - x) pi/2.  Taylor degree 9 (sine) and 10
 * (cosine): truncation error below 2e-9 on [0, pi/4].
 */
static inline int32_t ecu_sin_q30(uint32_t phase)
{
    const int64_t one = (int64_t)1 << 30;
    const int64_t half_pi_q30 = 1686629713; /* pi/2 * 2^30 */
    const uint32_t quadrant = phase >> 30;
    uint32_t x = phase & 0x3FFFFFFFu;   /* Q30 fraction of the quadrant */
    int use_cos, neg;
    int64_t th, t2, p;
    if (quadrant == 1u || quadrant == 3u) {
        x = 0x40000000u - x;           /* sin(pi/2 + a) = sin(pi/2 - a) */
    }
    neg = (quadrant >= 2u);
    use_cos = (x > 0x20000000u);       /* beyond pi/4: use cos of the complement */
    if (use_cos) {
        x = 0x40000000u - x;
    }
    th = ecu__mul_q30((int64_t)x, half_pi_q30); /* theta in Q30, 0 .. pi/4 */
    t2 = ecu__mul_q30(th, th);
    if (!use_cos) {
        /* sin t = t (1 - t^2/6 (1 - t^2/20 (1 - t^2/42 (1 - t^2/72)))) */
        p = one - ecu__mul_q30(t2, one / 72);
        p = one - ecu__mul_q30(t2, ecu__div_round_u16(p, 42u));
        p = one - ecu__mul_q30(t2, ecu__div_round_u16(p, 20u));
        p = one - ecu__mul_q30(t2, ecu__div_round_u16(p, 6u));
        p = ecu__mul_q30(th, p);
    } else {
        /* cos t = 1 - t^2/2 (1 - t^2/12 (1 - t^2/30 (1 - t^2/56 (1 - t^2/90)))) */
        p = one - ecu__mul_q30(t2, one / 90);
        p = one - ecu__mul_q30(t2, ecu__div_round_u16(p, 56u));
        p = one - ecu__mul_q30(t2, ecu__div_round_u16(p, 30u));
        p = one - ecu__mul_q30(t2, ecu__div_round_u16(p, 12u));
        p = one - ecu__mul_q30(t2, ecu__div_round_u16(p, 2u));
    }
    if (p > one) {
        p = one;
    }
    return (int32_t)(neg ? -p : p);
}

/** a * s / 2^30 for a Q2.30 factor s in [-1, 1], saturated. */
static inline assg_real_t ecu_real_mul_q30(assg_real_t a, int32_t s)
{
    assg_sat_t limit = 0;
    return assg_mul_q(a, s, 30u, &limit);
}

/** |a| (|INT32_MIN| saturates in the fixed build), not counted. */
static inline assg_real_t ecu_real_abs(assg_real_t a)
{
    assg_sat_t limit = 0;
    return assg_abs(a, &limit);
}

/** -a (saturates INT32_MIN in the fixed build), not counted. */
static inline assg_real_t ecu_neg(assg_real_t a)
{
    assg_sat_t limit = 0;
    return assg_neg(a, &limit);
}

/** Saturating a + b and a - b without a counter (limits, not signals). */
static inline assg_real_t ecu_real_add(assg_real_t a, assg_real_t b)
{
    assg_sat_t dummy = 0;
    return assg_add(a, b, &dummy);
}
static inline assg_real_t ecu_real_sub(assg_real_t a, assg_real_t b)
{
    assg_sat_t dummy = 0;
    return assg_sub(a, b, &dummy);
}

/** Move x towards target by at most step (step >= 0). */
static inline assg_real_t ecu_real_approach(assg_real_t x, assg_real_t target, assg_real_t step)
{
    const assg_real_t d = ecu_real_sub(target, x);
    if (d > step) {
        return ecu_real_add(x, step);
    }
    if (d < -step) {
        return ecu_real_sub(x, step);
    }
    return target;
}

#ifdef __cplusplus
}
#endif

#endif /* ECU_NUM_H */
