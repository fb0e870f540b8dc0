/**
 * \file gm11.h
 * \brief GM(1,1) grey model on a rolling window: eqs. 24-31 (GM1) and
 *        33-40 (GM2) of the paper, in a form that does not cancel.
 *
 * The window holds the last n samples x(1..n) (x(n) is the newest).  A fit
 * shifts the window to x'(k) = L + d(k), d(k) = x(k) - min(window) >= 0,
 * with L = min(window) (ASSG_GM11_SHIFT_NONE: x' = x) or L = cfg.level
 * (ASSG_GM11_SHIFT_TO_LEVEL), and solves x'(k) + a z(k) = b for k = 2..n by
 * least squares (eqs. 25-29), centred (float build: from the deviations
 * from x(1); fixed build: from exact integer sums, docs/gm11.md).
 * A prediction evaluates eqs. 30-31,
 *
 *     x^(n + delta) = c * phi(a) * e^(-a (n + delta - 1)),  c = b - a x'(1),
 *     phi(a) = expm1(a) / a,
 *
 * as (P - L) = (c - L) + c g with g = phi(a) e^(-a m) - 1 computed without
 * b/a, and returns it in the original units (the shift removed).  The math,
 * the Q formats and the measured error bounds are in docs/gm11.md.
 *
 * Cost: fixed build: push writes the ring; a fit is one pass over the
 * window (its minimum, maximum and three sums, in 32-bit words), exact
 * identities and one 64 / 32 division by 32-bit UDIV steps (windows whose
 * range is 2^19 raw, 8 units, or more take a second pass with exact 128-bit
 * products).  Float build: a fit makes two passes over the ring in place.
 * A prediction is O(1) and division-free (float build: below |t| = 1/4,
 * where e^t - 1 is a series).  No heap,
 * no static state: everything lives in assg_gm11_t.
 */
#ifndef ASSG_GM11_H
#define ASSG_GM11_H

#include <stdint.h>
#include "assg/scalar.h"
#include "assg/status.h"

#ifdef __cplusplus
extern "C" {
#endif

#define ASSG_GM11_MIN_N 4u        /*!< smallest window (the paper: n >= 4) */
#define ASSG_GM11_MAX_N 16u       /*!< largest window */
#define ASSG_GM11_DELTA_MAX 32    /*!< largest prediction step, in samples */

/** \brief How a window is made positive before the fit. */
typedef enum {
    ASSG_GM11_SHIFT_NONE = 0,     /*!< use the data as they are; they must be > 0 */
    ASSG_GM11_SHIFT_TO_LEVEL = 1  /*!< shift each window so that its minimum equals cfg.level */
} assg_gm11_shift_t;

/** \brief GM(1,1) configuration. */
typedef struct {
    uint8_t n;                    /*!< window length, ASSG_GM11_MIN_N..ASSG_GM11_MAX_N */
    assg_gm11_shift_t shift;      /*!< NONE: data must be > 0 (else ASSG_ERR_RANGE from fit); TO_LEVEL: each window is shifted so its minimum equals `level` */
    assg_real_t level;            /*!< positivity level L > 0 for TO_LEVEL (ignored for NONE) */
} assg_gm11_cfg_t;

/** \brief What the last fit left for assg_gm11_predict (assg_gm11_t.model). */
typedef enum {
    ASSG_GM11_MODEL_NONE = 0,     /*!< no fit since init/reset: predict returns ASSG_ERR_NOT_READY */
    ASSG_GM11_MODEL_FIT = 1,      /*!< the last fit succeeded */
    ASSG_GM11_MODEL_HOLD = 2      /*!< the last fit failed (SINGULAR or RANGE): predict holds x(n) */
} assg_gm11_model_t;

#if ASSG_FIXED
typedef int64_t assg_gm11_wide_t; /*!< a Q16.16 value in 64 bits (range +-2^47), for values that may leave Q16.16 */
#else
typedef float assg_gm11_wide_t;   /*!< float build: plain float */
#endif

/**
 * \brief GM(1,1) instance: window and last fit, owned by the caller.
 *
 * Invariants after init: 0 <= pos < n, count <= n; the window from oldest
 * to newest is buf[pos .. n - 1] followed by buf[0 .. pos - 1] once it is
 * full (before that, buf[0 .. count - 1]).
 *
 * Fixed build: push only writes the ring; a fit makes one pass over the
 * window in exact integers, relative to its oldest sample (docs/gm11.md),
 * so nothing is carried from one window to the next.
 */
typedef struct {
    assg_real_t buf[ASSG_GM11_MAX_N]; /*!< ring of the last n samples */
    assg_gm11_wide_t c;           /*!< c = b - a x'(1) (FIT); x'(n) (HOLD); fixed build: Q32.32 (16 guard bits) */
#if !ASSG_FIXED
    assg_gm11_wide_t base;        /*!< m0 + c - L, the prediction for g = 0 (FIT); x(n) (HOLD) */
    assg_gm11_wide_t x1s;         /*!< x'(1) = L + x(1) - m0 of the last fit (for b = c + a x'(1)); 0 (HOLD) */
#endif
    assg_real_t level;            /*!< cfg.level for TO_LEVEL, 0 for NONE */
    assg_coef_t a;                /*!< development coefficient a of the last fit, |a| <= 2 (Q4.27 in the fixed build) */
#if ASSG_FIXED
    assg_real_t x1;               /*!< x(1) of the last fit (for b = c + a x'(1), x'(1) = L + x(1) - m0); 0 (HOLD) */
#endif
    assg_real_t m0;               /*!< window minimum of the last fit (FIT); x(n) (HOLD) */
    assg_sat_t sat;               /*!< saturations counted by fit (|a| outside Q4.27, sums out of range) */
    uint32_t magic;               /*!< set by init */
    uint8_t n;                    /*!< cfg.n, the window length */
    uint8_t shift;                /*!< cfg.shift, an assg_gm11_shift_t */
    uint8_t pos;                  /*!< slot of the oldest sample = slot the next push overwrites, 0..n-1 */
    uint8_t count;                /*!< samples pushed since init/reset, saturates at n */
    uint8_t model;                /*!< an assg_gm11_model_t */
} assg_gm11_t;

/**
 * \brief Validate \p cfg and initialise \p g with an empty window.
 * \param g   instance to initialise
 * \param cfg n in 4..16, shift NONE or TO_LEVEL, level > 0 (and finite) for TO_LEVEL
 * \return ASSG_OK, ASSG_ERR_NULL, or ASSG_ERR_CONFIG (then \p g is unusable: ASSG_ERR_STATE)
 */
int assg_gm11_init(assg_gm11_t *g, const assg_gm11_cfg_t *cfg);

/**
 * \brief Empty the window, forget the fit, clear the saturation counter.
 * \param g initialised instance
 * \return ASSG_OK, ASSG_ERR_NULL or ASSG_ERR_STATE
 */
int assg_gm11_reset(assg_gm11_t *g);

/**
 * \brief Append the newest sample; once the window is full the oldest drops out.
 *
 * The fit of the previous window (if any) stays valid for predict.
 * \param g initialised instance
 * \param x sample (float build: finite)
 * \return ASSG_OK, ASSG_ERR_NULL, ASSG_ERR_STATE, or ASSG_ERR_NONFINITE (window unchanged)
 */
int assg_gm11_push(assg_gm11_t *g, assg_real_t x);

/**
 * \brief Least-squares GM(1,1) fit on the current window (eqs. 25-29).
 *
 * On ASSG_ERR_SINGULAR and ASSG_ERR_RANGE the model falls back to holding the
 * newest sample (a = 0, b = x'(n)): predict then returns x(n) for every
 * delta, with ASSG_OK.  On ASSG_ERR_NOT_READY the previous model is kept.
 * \param g initialised instance
 * \return ASSG_OK;
 *         ASSG_ERR_NOT_READY before n samples;
 *         ASSG_ERR_RANGE for data <= 0 with SHIFT_NONE (float build: also
 *         for data so large that the sums overflow binary32: |x'| above
 *         about 6e17 for n = 16, 7e18 for n = 4);
 *         ASSG_ERR_SINGULAR when the normal matrix is singular at the
 *         precision of the build (see docs/gm11.md; unreachable for normal data);
 *         ASSG_ERR_NULL, ASSG_ERR_STATE
 */
int assg_gm11_fit(assg_gm11_t *g);

/**
 * \brief Prediction x^(n + delta) of the last fitted window (eqs. 30-31), in the original units.
 * \param g     instance with a model (a fit returned OK, SINGULAR or RANGE)
 * \param delta step in samples, 0 <= delta <= 32, non-integer allowed (1 = the next sample, 0 = the fitted x(n))
 * \param out   prediction; on an error other than ASSG_ERR_RANGE it is left unchanged
 * \return ASSG_OK; ASSG_ERR_RANGE if the prediction left the number range or
 *         the growth exponent -a (m - 1/2) exceeded its limit (16 in the fixed
 *         build, 88 in the float build): *out holds the saturated value; ASSG_ERR_ARG for delta out of range; ASSG_ERR_NONFINITE for
 *         a non-finite delta; ASSG_ERR_NOT_READY without a model; ASSG_ERR_NULL, ASSG_ERR_STATE
 */
int assg_gm11_predict(const assg_gm11_t *g, assg_real_t delta, assg_real_t *out);

/**
 * \brief Two predictions of the same fit: the same values and statuses as
 *        assg_gm11_predict(g, delta1, out1) and assg_gm11_predict(g, delta2, out2),
 *        for less than the cost of two calls (the fixed build computes the part
 *        they share once).
 * \return ASSG_ERR_NULL, ASSG_ERR_STATE, ASSG_ERR_NONFINITE, ASSG_ERR_ARG or
 *         ASSG_ERR_NOT_READY with neither output written (a bad delta2 refuses
 *         both); otherwise the status of the first prediction if it is not
 *         ASSG_OK, else that of the second (each output as its single call
 *         would leave it).
 */
int assg_gm11_predict2(const assg_gm11_t *g, assg_real_t delta1, assg_real_t delta2, assg_real_t *out1,
                       assg_real_t *out2);

/**
 * \brief Development coefficient a and grey input b of the (shifted) series x' of the last fit.
 *
 * For SHIFT_NONE x' is the data itself; for TO_LEVEL x' = x - min + level.
 * After a fallback (HOLD) a = 0 and b = x'(n).  For tests and telemetry.
 * \param g instance with a model
 * \param a development coefficient (the paper's tau)
 * \param b grey input (the paper's rho)
 * \return ASSG_OK, ASSG_ERR_NOT_READY without a model, ASSG_ERR_NULL, ASSG_ERR_STATE
 */
int assg_gm11_get_ab(const assg_gm11_t *g, float *a, float *b);

#ifdef __cplusplus
}
#endif

#endif /* ASSG_GM11_H */
