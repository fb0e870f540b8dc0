/*
 * Internal building blocks shared by the PID-family controllers.
 * Not part of the public API.
 */
#ifndef ASSG_CTL_COMMON_H
#define ASSG_CTL_COMMON_H

#include "assg/scalar.h"
#include "assg/status.h"
#include "assg/types.h"

/*
 * The "initialised" marks of the instances that other modules of the library
 * look into: the ASSG controller has no mark of its own, it is valid when its
 * ASPID and its SGP are (pid_ff, assg_ff: when their parts are).
 */
#define ASSG_PID_MAGIC   0x50494401u
#define ASSG_ASPID_MAGIC 0x41535001u
#define ASSG_SGP_MAGIC   0x53475001u

/* 1 if x is finite (always true in the fixed build, where every bit pattern is a number). */
static inline int assg__ok(assg_real_t x)
{
    return assg_is_finite(x);
}

/*
 * The extended range of a loop: the measurement range widened by its span
 * on each side, [y_min - (y_max - y_min), y_max + (y_max - y_min)] (saturated
 * to the format in the fixed build).  The reference must lie in it
 * (assg__loop_check_input), and the ASSG clamps the grey predictions to it.
 */
void assg__loop_ext_range(const assg_loop_t *l, assg_real_t *lo, assg_real_t *hi);

#if !ASSG_FIXED
/*
 * Float build: the envelope of a step (docs/controller.md, "Input bounds and the
 * envelope").  The library's float arithmetic is plain binary32, so init only
 * accepts a configuration for which, for every input the step accepts, every
 * state and every term of a sum has a bound within ASSG_ENVELOPE; then no sum
 * (fewer than 2^27 terms) can reach infinity and nothing can become NaN.  The
 * only values left unbounded are the arguments of a clamp (a fuzzy input
 * x / scale, clamped to [-1, 1]; S / beta in sat(); k_SG epshat before its
 * clamp), which the clamp maps to its limit if they overflow to +-inf.
 * Bounds are magnitudes (>= 0); a product that overflows is +inf, which fails.
 */
#define ASSG_ENVELOPE 1e30f

/* a b for bounds a, b >= 0: +inf if it overflows, 0 if either is 0 */
float assg__env_mul(float a, float b);

/* ASSG_OK if every bound ab[2 i] ab[2 i + 1], i < n, lies inside the envelope, else ASSG_ERR_OVERFLOW */
int assg__env_all(const float *ab, unsigned n);

/* The input bounds of a standalone loop (initialised by assg__loop_init): |r| <= rb (the extended range), |y| <= yb. */
void assg__loop_input_bounds(const assg_loop_t *l, float *rb, float *yb);

/*
 * The bounds of the error signals for |r| <= rb, |y| <= yb: |e| <= *eb and
 * |de| <= *deb (the raw derivative; the filtered one is a convex combination
 * of raw ones).  The caller checks them with the rest.
 */
void assg__loop_bounds(const assg_loop_t *l, float rb, float yb, float *eb, float *deb);
#endif

/* Validate the part of a configuration that every controller shares. */
int assg__loop_cfg_check(const assg_loop_cfg_t *c);

/* Precompute the derived constants of a loop configuration. */
void assg__loop_init(assg_loop_t *l, const assg_loop_cfg_t *c);

/* Reset the error-dynamics state (the next sample seeds the derivative). */
void assg__loop_reset(assg_loop_t *l);

/*
 * Check a (reference, measurement) pair: non-finite -> ASSG_ERR_NONFINITE,
 * measurement outside [y_min, y_max] or reference outside the extended range
 * (assg__loop_ext_range) -> ASSG_ERR_RANGE.
 */
int assg__loop_check_input(const assg_loop_t *l, assg_real_t r, assg_real_t y);

/*
 * Advance the error dynamics by one sample: e = r - y and the filtered
 * derivative of (w r - y).  The first sample after a reset seeds the filter,
 * so it gives a zero derivative (no derivative kick).
 */
void assg__loop_errors(assg_loop_t *l, assg_real_t r, assg_real_t y,
                       assg_real_t *e, assg_real_t *de);

/*
 * Inlined in every build, ASSG_NO_FORCE_INLINE included: the step cores that two entry points share
 * (pid.c, assg_ctrl.c: with and without a feedforward) and what they call once per step, so that
 * the entry point without the feedforward compiles to the code it had before there were two.
 */
#if defined(__GNUC__)
#define ASSG__ALWAYS_INLINE static inline __attribute__((always_inline))
#else
#define ASSG__ALWAYS_INLINE static inline
#endif

/* acc + x dt: the rectangle rule of every integrator of the library. */
ASSG__ALWAYS_INLINE assg_acc_t assg__loop_integrate(assg_loop_t *l, assg_acc_t acc, assg_real_t x)
{
    return assg_acc_add(acc, assg_acc_mul_coef(assg_acc_from_real(x), l->dt, &l->sat), &l->sat);
}

/* Safe output: 0 clamped into the output limits. */
assg_real_t assg__loop_safe_output(const assg_loop_t *l);

/*
 * Clamp a raw command to the output limits and remember the direction of
 * saturation, for the anti-windup decision of the next sample.
 */
assg_real_t assg__loop_output(assg_loop_t *l, assg_real_t u_raw);

/*
 * Anti-windup by conditional integration: 1 if the integrator may take the
 * increment of sign `e` (the output was not saturated in that direction).
 */
static inline int assg__loop_may_integrate(const assg_loop_t *l, assg_real_t e)
{
    return !((l->sat_dir > 0 && e > ASSG_R(0.0)) || (l->sat_dir < 0 && e < ASSG_R(0.0)));
}

#endif /* ASSG_CTL_COMMON_H */
