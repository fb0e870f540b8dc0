/*
 * Internal interface between the parts of the GM(1,1) of gm11.h.  Not part
 * of the public API.
 *
 *   gm11_common.c  the public functions: argument and configuration checks,
 *                  the rolling window (eq. 24), the fallback to holding x(n)
 *                  in predict; the same in both number builds
 *   gm11_float.c   the float build's fit and prediction (eqs. 25-31)
 *   gm11_fixed.c   the fixed build's (Q formats, exact integer sums)
 *
 * The build compiles gm11_common.c and the one of gm11_float.c and
 * gm11_fixed.c that matches ASSG_FIXED (the Makefile takes every .c file of
 * lib/assg/src but the other build's "_fixed.c" or "_float.c" ones:
 * LIB_SRC_float, LIB_SRC_fixed); each of the two refuses to compile in the
 * other build.
 *
 * Notation of the three (docs/gm11.md has the derivation and the error bounds):
 *   window x(1..n), x(n) newest; m0 = min x; d(k) = x(k) - m0 >= 0;
 *   L = m0 (SHIFT_NONE) or cfg.level (TO_LEVEL); shifted series
 *   x'(k) = L + d(k) > 0; N = n - 1 regression rows k = 2..n;
 *   D(k) = sum_{i<=k} d(i)                          AGO of d      (eq. 25)
 *   z(k) = (k - 1/2) L + Zd(k), Zd(k) = D(k-1) + d(k)/2            (eq. 26)
 *   y(k) = x'(k) = L + d(k)
 *   a = -Sxy / Sxx over k = 2..n, centred,                    (eqs. 27-29)
 *       z(k) - zbar = (k - kbar) L + (Zd(k) - Zdbar), kbar = (n + 2)/2
 *   c = b - a x'(1) = L + dbar + a (N L / 2 + Zdbar - d(1))
 *   x^(n + delta) = c phi(a) e^(-a m), m = n + delta - 1     (eqs. 30-31)
 *       phi(a) e^(-a m) = sinhc(a/2) e^(-a (m - 1/2)),  so
 *       g = phi(a) e^(-a m) - 1 = E + s + E s,
 *       E = expm1(-a (m - 1/2)), s = sinhc(a/2) - 1 = a^2/24 + a^4/1920 + ...
 *   output = m0 + (c - L) + c g                       (no b/a anywhere)
 * GM2 (eqs. 33-40) is the same model on the residual series.
 */
#ifndef ASSG_GM11_INTERNAL_H
#define ASSG_GM11_INTERNAL_H

#include "assg/gm11.h"

#define ASSG_GM11_MAGIC 0x474D3131u /* "GM11" */

/* small helpers forced inline (the passes of a fit over the two pieces of the ring, the argument checks) */
#if defined(__GNUC__)
#define GM11_INLINE static inline __attribute__((always_inline))
#else
#define GM11_INLINE static inline
#endif

/*
 * The number build's part, called by gm11_common.c once the arguments are
 * checked: g is initialised (magic), its window full for fit, and it holds a
 * fitted model (ASSG_GM11_MODEL_FIT) for the predictions; deltas are finite
 * and within 0..ASSG_GM11_DELTA_MAX, the outputs not NULL.
 */

/*
 * Least-squares fit of the full window (eqs. 25-29).  Sets the model to FIT
 * and returns ASSG_OK, or falls back to HOLD (a = 0, b = x'(n)) and returns
 * ASSG_ERR_RANGE or ASSG_ERR_SINGULAR.
 */
int assg__gm11_fit(assg_gm11_t *g);

/* x^(n + delta) of a FIT model (eqs. 30-31); ASSG_OK or ASSG_ERR_RANGE (saturated *out) */
int assg__gm11_predict(const assg_gm11_t *g, assg_real_t delta, assg_real_t *out);

/* both predictions of a FIT model from one shared part; the first non-OK status, else ASSG_OK */
int assg__gm11_predict2(const assg_gm11_t *g, assg_real_t d1, assg_real_t d2, assg_real_t *o1, assg_real_t *o2);

/* a and b = c + a x'(1) of a FIT or HOLD model, as floats */
void assg__gm11_get_ab(const assg_gm11_t *g, float *a, float *b);

#endif /* ASSG_GM11_INTERNAL_H */
