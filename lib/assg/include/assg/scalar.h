/**
 * \file scalar.h
 * \brief The number types of lib/assg and their saturating arithmetic.
 *
 * One source serves two builds:
 *  - float build (default): every type is IEEE-754 binary32 (`float`);
 *  - fixed build (`-DASSG_FIXED=1`, `make FIXED=1`): three Q formats.
 *
 * | type          | fixed build            | range             | LSB       | used for                              |
 * |---------------|------------------------|-------------------|-----------|---------------------------------------|
 * | assg_real_t   | Q16.16 in int32_t      | [-32768, 32768)   | 1.53e-5   | signals, gains, limits                |
 * | assg_coef_t   | Q4.27 in int32_t       | [-16, 16)         | 7.45e-9   | small dimensionless factors: grey     |
 * |               |                        |                   |           | development coefficient, exp results, |
 * |               |                        |                   |           | adaptation rates                      |
 * | assg_acc_t    | Q32.32 in int64_t      | [-2^31, 2^31)     | 2.33e-10  | sums of products, integrator states,  |
 * |               |                        |                   |           | adaptive gains                        |
 *
 * Scaling and overflow behaviour (fixed build):
 *  - every operation computes in 64-bit intermediates and saturates to the
 *    range of its result type; none wraps;
 *  - every saturation increments the caller's counter `*sat` (an
 *    assg_sat_t owned by the instance, so the code stays reentrant);
 *  - rounding is to nearest, ties away from zero for multiplications and
 *    divisions; conversions from float round to nearest;
 *  - right shifts of negative values are written as floor shifts on the
 *    complement, so nothing depends on implementation-defined behaviour.
 *
 * Float build: add, sub and mul are plain IEEE operations (bounded inputs
 * cannot overflow binary32); division by zero and the conversions saturate
 * and count, exactly as in the fixed build.
 *
 * Conversions (the one API for every user of the number types outside lib/,
 * after libfixmath's fix16_from_dbl / fix16_to_dbl; nobody else knows the scale):
 *  - assg_from_double / assg_c_from_double: round to nearest (fixed: ties away
 *    from zero, exact: no double rounding; float: the IEEE conversion, ties to
 *    even), out of range saturates and counts, NaN is refused: 0, counted;
 *    assg_to_double / assg_c_to_double / assg_acc_to_double: exact (acc: 53 bits);
 *  - ASSG_REAL_LSB, ASSG_COEF_LSB: one LSB as a double (float build: FLT_EPSILON),
 *    for tolerances stated in LSB;
 *  - integer scalings for integer formats of the caller (ticks, CAN raw values,
 *    Q30 factors): assg_scale, assg_from_ratio, assg_to_int_scaled, assg_mul_q,
 *    assg_to_q, assg_from_q, assg_i64_div_round, assg_i64_mul_round; all round
 *    to nearest, ties away from zero, and saturate (counted).
 *
 * `sat` pointers must not be NULL.  These inline helpers are internal
 * building blocks; public functions check their own arguments.
 */
#ifndef ASSG_SCALAR_H
#define ASSG_SCALAR_H

#include <stdint.h>
#include <string.h>
#include <math.h>

#ifdef __cplusplus
extern "C" {
#endif

#ifndef ASSG_FIXED
#define ASSG_FIXED 0
#endif

/** Fraction bits of the fixed build's assg_real_t (Q16.16), in both builds: for data that
 *  one build writes and the other reads (recorded runs), with assg_from_q / assg_to_q. */
#define ASSG_FIXED_REAL_FRAC 16

/** Saturation counter: incremented by every operation that had to clip. */
typedef uint32_t assg_sat_t;

/*
 * The helpers of this file are the inner loop of every controller.  Their fast
 * paths (no saturation) are forced inline where the compiler allows it, and
 * the saturating branches are out of line (ASSG__COLD), so that the -Os
 * builds of the firmware do not pay a call per addition.  Not on ARMv6-M
 * (Cortex-M0+), which has no 32 x 32 -> 64 multiply: there the inline copies
 * cost flash the product image does not have, and the compiler decides.
 * Code outside the control step (the firmware's application and protocol
 * layer) may define ASSG_NO_FORCE_INLINE to let the compiler decide there too.
 * Results and saturation counts do not depend on this.
 */
#if defined(__GNUC__) && !defined(__ARM_ARCH_6M__) && !defined(ASSG_NO_FORCE_INLINE)
#define ASSG__HOT  static inline __attribute__((always_inline))
#else
#define ASSG__HOT  static inline
#endif
/* the 64 x 32-bit product of the wide sums (assg_w_acc_mul_real): one out-of-line copy where the
 * compiler decides, since its inline copies cost flash the product image does not have */
#if defined(__GNUC__) && (defined(__ARM_ARCH_6M__) || defined(ASSG_NO_FORCE_INLINE))
#define ASSG__WIDE static __attribute__((noinline, unused))
#else
#define ASSG__WIDE ASSG__HOT
#endif
#if defined(__GNUC__)
#define ASSG__COLD static __attribute__((noinline, cold, unused))
#else
#define ASSG__COLD static inline
#endif

static inline void assg__sat_hit(assg_sat_t *sat)
{
    if (*sat != UINT32_MAX) {
        (*sat)++;
    }
}

/* ---- integer helpers (the same in both builds) ---------------------------- */
/**
 * round(a / b), ties away from zero, for b > 0 (b <= 0 gives 0, counted); |a| < 2^63 - b.
 * For 0 <= a < 2^31 and b < 2^31 one 32-bit division (no call to the run-time
 * library's 64-bit division on a 32-bit core): the same quotient.
 */
static inline int64_t assg_i64_div_round(int64_t a, int64_t b, assg_sat_t *sat)
{
    if (b <= 0) {
        assg__sat_hit(sat);
        return 0;
    }
    if (a >= 0 && a < ((int64_t)1 << 31) && b < ((int64_t)1 << 31)) {
        return (int64_t)(((uint32_t)a + (uint32_t)b / 2u) / (uint32_t)b);
    }
    return (a >= 0) ? (a + b / 2) / b : -((-a + b / 2) / b);
}

/** floor(x / 2^n), 0 <= n <= 63, without shifting a negative value (~x >= 0 for x < 0). */
static inline int64_t assg_i64_floor_shift(int64_t x, unsigned n)
{
    return (x >= 0) ? (x >> n) : ~(~x >> n);
}

/** round(a * b / 2^n), ties away from zero, 1 <= n <= 62, |a * b| < 2^63 - 2^(n-1) (integer Q arithmetic of callers). */
static inline int64_t assg_i64_mul_round(int64_t a, int64_t b, unsigned n)
{
    const int64_t p = a * b;
    const int64_t half = (int64_t)1 << (n - 1u);
    return (p >= 0) ? (p + half) / ((int64_t)1 << n) : -((-p + half) / ((int64_t)1 << n));
}

#if ASSG_FIXED
/* ========================================================================= */
/*                          fixed-point build                                */
/* ========================================================================= */
typedef int32_t assg_real_t; /*!< Q16.16 */
typedef int32_t assg_coef_t; /*!< Q4.27 */
typedef int64_t assg_acc_t;  /*!< Q32.32 */

#define ASSG_REAL_FRAC ASSG_FIXED_REAL_FRAC
#define ASSG_COEF_FRAC 27
#define ASSG_ACC_FRAC  32
#define ASSG_REAL_MAX  INT32_MAX
#define ASSG_REAL_MIN  INT32_MIN
#define ASSG_REAL_EPS  ((assg_real_t)1)
#define ASSG_COEF_MAX  INT32_MAX
#define ASSG_COEF_MIN  INT32_MIN
/** One LSB of assg_real_t / assg_coef_t as a double (for tolerances stated in LSB). */
#define ASSG_REAL_LSB  (1.0 / 65536.0)
#define ASSG_COEF_LSB  (1.0 / 134217728.0)

/** Compile-time constant: a double literal to Q16.16 (round to nearest). */
#define ASSG_R(x) ((assg_real_t)((x) * 65536.0 + (((x) >= 0) ? 0.5 : -0.5)))
/** Compile-time constant: a double literal to Q4.27 (round to nearest). */
#define ASSG_C(x) ((assg_coef_t)((x) * 134217728.0 + (((x) >= 0) ? 0.5 : -0.5)))
#define ASSG_ACC_ZERO ((assg_acc_t)0)

/* floor(x / 2^n) without shifting a negative value (~x >= 0 for x < 0); gcc, clang and
 * arm-none-eabi-gcc compile the idiom to one arithmetic shift */
ASSG__HOT int64_t assg__asr64(int64_t x, unsigned n)
{
    return (x >= 0) ? (x >> n) : ~(~x >> n);
}

/*
 * round(x / 2^n), ties away from zero, 1 <= n <= 62, |x| < 2^63 - 2^(n-1).
 * For x < 0, -floor((-x + h) / 2^n) = ceil((x - h) / 2^n) = floor((x + h - 1) / 2^n)
 * with h = 2^(n-1), so one floor shift serves both signs.
 */
ASSG__HOT int64_t assg__rshift_round(int64_t x, unsigned n)
{
    return assg__asr64(x + (((int64_t)1 << (n - 1u)) - (int64_t)(x < 0)), n);
}

ASSG__COLD int32_t assg__sat32_hit(int64_t x, assg_sat_t *sat)
{
    assg__sat_hit(sat);
    return (x > 0) ? INT32_MAX : INT32_MIN;
}

/* x clamped to int32, counted; in range iff x + 2^31 < 2^32 (unsigned, so no overflow) */
ASSG__HOT int32_t assg__sat32(int64_t x, assg_sat_t *sat)
{
    if ((((uint64_t)x + 0x80000000u) >> 32) != 0u) {
        return assg__sat32_hit(x, sat);
    }
    return (int32_t)x;
}

ASSG__COLD int64_t assg__sadd64_hit(int64_t b, assg_sat_t *sat)
{
    assg__sat_hit(sat);
    return (b > 0) ? INT64_MAX : INT64_MIN;
}

/* a + b clamped to int64, counted: the unsigned sum wrapped iff both operands differ in sign from it */
ASSG__HOT int64_t assg__sadd64(int64_t a, int64_t b, assg_sat_t *sat)
{
    const uint64_t s = (uint64_t)a + (uint64_t)b;
    if (((((uint64_t)a ^ s) & ((uint64_t)b ^ s)) >> 63) != 0u) {
        return assg__sadd64_hit(b, sat);
    }
    return ((s >> 63) != 0u) ? -(int64_t)(~s) - 1 : (int64_t)s; /* the int64 of s; compiles to nothing */
}

ASSG__COLD int64_t assg__sat64_hit(int64_t x, assg_sat_t *sat)
{
    assg__sat_hit(sat);
    return (x > 0) ? INT64_MAX : INT64_MIN;
}

/* a - b clamped to int64, counted: the unsigned difference wrapped iff a and b differ in sign and s differs from a */
ASSG__HOT int64_t assg__ssub64(int64_t a, int64_t b, assg_sat_t *sat)
{
    const uint64_t s = (uint64_t)a - (uint64_t)b;
    if (((((uint64_t)a ^ (uint64_t)b) & ((uint64_t)a ^ s)) >> 63) != 0u) {
        return assg__sadd64_hit((b < 0) ? 1 : -1, sat); /* towards the sign of -b */
    }
    return ((s >> 63) != 0u) ? -(int64_t)(~s) - 1 : (int64_t)s;
}

/* x * 2^n for |x| <= INT64_MAX / 2^n; saturates (counted) otherwise (no left shift of negatives).
 * |x| <= lim iff x + lim, taken unsigned, is <= 2 lim. */
ASSG__HOT int64_t assg__lshift_sat64(int64_t x, unsigned n, assg_sat_t *sat)
{
    const int64_t lim = INT64_MAX >> n;
    if ((uint64_t)x + (uint64_t)lim > 2u * (uint64_t)lim) {
        return assg__sat64_hit(x, sat);
    }
    return x * ((int64_t)1 << n);
}

/**
 * round(num * 2^frac / den), ties away from zero, saturated to int64.
 * Bitwise long division after one integer division, so |num| and |den| may
 * use the whole int64 range without overflow.  frac <= 32.
 */
static inline int64_t assg__div_q64(int64_t num, int64_t den, unsigned frac, assg_sat_t *sat)
{
    uint64_t un, ud, qi, rem, q;
    unsigned i;
    int neg;
    neg = ((num < 0) != (den < 0));
    un = (num < 0) ? (uint64_t)0 - (uint64_t)num : (uint64_t)num;
    ud = (den < 0) ? (uint64_t)0 - (uint64_t)den : (uint64_t)den;
    if (ud == 0u) {
        assg__sat_hit(sat);
        return (num > 0) ? INT64_MAX : ((num < 0) ? INT64_MIN : 0);
    }
    if (un < ((uint64_t)1 << (62u - frac))) {
        /* fast path: num * 2^frac fits, one 64-bit division rounds exactly as the long division below */
        q = ((un << frac) + ud / 2u) / ud;
        return neg ? -(int64_t)q : (int64_t)q;
    }
    qi = un / ud;
    rem = un % ud;
    if (qi >= ((uint64_t)1 << (62u - frac))) {
        assg__sat_hit(sat);
        return neg ? INT64_MIN : INT64_MAX;
    }
    q = qi;
    for (i = 0; i < frac; i++) {
        /* rem < ud <= 2^63, so 2*rem cannot overflow */
        rem <<= 1;
        q <<= 1;
        if (rem >= ud) {
            rem -= ud;
            q |= 1u;
        }
    }
    if (rem >= ud - rem) { /* rem / ud >= 1/2: round away from zero */
        q++;
    }
    return neg ? -(int64_t)q : (int64_t)q;
}

/** round(num * 2^frac / den) saturated to int32 (see assg__div_q64). */
static inline int32_t assg__div_q(int64_t num, int64_t den, unsigned frac, assg_sat_t *sat)
{
    assg_sat_t once = 0; /* one saturation event counts once */
    const int32_t q = assg__sat32(assg__div_q64(num, den, frac, &once), &once);
    if (once != 0u) {
        assg__sat_hit(sat);
    }
    return q;
}

/* ---- assg_real_t (Q16.16) ------------------------------------------------ */
ASSG__HOT assg_real_t assg_add(assg_real_t a, assg_real_t b, assg_sat_t *sat)
{
    return assg__sat32((int64_t)a + (int64_t)b, sat);
}
ASSG__HOT assg_real_t assg_sub(assg_real_t a, assg_real_t b, assg_sat_t *sat)
{
    return assg__sat32((int64_t)a - (int64_t)b, sat);
}
ASSG__HOT assg_real_t assg_mul(assg_real_t a, assg_real_t b, assg_sat_t *sat)
{
    return assg__sat32(assg__rshift_round((int64_t)a * (int64_t)b, 16u), sat);
}
/** a / b; b == 0 saturates towards the sign of a (0 / 0 = 0) and counts. */
static inline assg_real_t assg_div(assg_real_t a, assg_real_t b, assg_sat_t *sat)
{
    return assg__div_q((int64_t)a, (int64_t)b, 16u, sat);
}
/** -a; only -INT32_MIN (2^31) saturates (counted): a 32-bit compare, no 64-bit negation. */
ASSG__HOT assg_real_t assg_neg(assg_real_t a, assg_sat_t *sat)
{
    if (a == INT32_MIN) {
        return assg__sat32_hit(1, sat);
    }
    return -a;
}
ASSG__HOT assg_real_t assg_abs(assg_real_t a, assg_sat_t *sat)
{
    return (a < 0) ? assg_neg(a, sat) : a;
}
ASSG__HOT assg_real_t assg_mul_int(assg_real_t a, int32_t k, assg_sat_t *sat)
{
    return assg__sat32((int64_t)a * (int64_t)k, sat);
}
static inline assg_real_t assg_half(assg_real_t a)
{
    return (assg_real_t)assg__rshift_round((int64_t)a, 1u);
}
static inline assg_real_t assg_from_int(int32_t k, assg_sat_t *sat)
{
    return assg__sat32((int64_t)k * 65536, sat);
}
/* round(x * 2^frac) in int32, ties away from zero; NaN gives 0, a result outside int32
 * saturates; both count.  x * 2^frac is exact (a power of two), and so is the remainder
 * s - trunc(s) for |s| < 2^53, so no double rounding. */
static inline int32_t assg__q_from_double(double x, unsigned frac, assg_sat_t *sat)
{
    double s;
    int64_t t;
    if (!(x == x)) {
        assg__sat_hit(sat);
        return 0;
    }
    s = x * (double)((int64_t)1 << frac);
    if (s >= 2147483647.5) {
        assg__sat_hit(sat);
        return INT32_MAX;
    }
    if (s <= -2147483648.5) {
        assg__sat_hit(sat);
        return INT32_MIN;
    }
    t = (int64_t)s; /* towards zero */
    if (s - (double)t >= 0.5) {
        t++;
    } else if (s - (double)t <= -0.5) {
        t--;
    }
    return (int32_t)t;
}

/** Float to Q16.16, round to nearest (ties away from zero); NaN gives 0, out of range saturates; both count.
 *  (float to double is exact, so this is assg_from_double's exact rounding.) */
static inline assg_real_t assg_from_float(float f, assg_sat_t *sat)
{
    return assg__q_from_double((double)f, 16u, sat);
}
static inline float assg_to_float(assg_real_t a)
{
    return (float)a * (1.0f / 65536.0f);
}
static inline int assg_is_finite(assg_real_t a)
{
    (void)a;
    return 1;
}
/** Square root of a >= 0 (negative input gives 0). Exact floor of sqrt in Q16.16. */
static inline assg_real_t assg_sqrt(assg_real_t a)
{
    uint64_t x, r = 0, bit = (uint64_t)1 << 62;
    if (a <= 0) {
        return 0;
    }
    x = (uint64_t)a << 16;
    while (bit > x) {
        bit >>= 2;
    }
    while (bit != 0u) {
        if (x >= r + bit) {
            x -= r + bit;
            r = (r >> 1) + bit;
        } else {
            r >>= 1;
        }
        bit >>= 2;
    }
    return (assg_real_t)r;
}

/* ---- assg_coef_t (Q4.27) ------------------------------------------------- */
static inline assg_coef_t assg_c_add(assg_coef_t a, assg_coef_t b, assg_sat_t *sat)
{
    return assg__sat32((int64_t)a + (int64_t)b, sat);
}
static inline assg_coef_t assg_c_sub(assg_coef_t a, assg_coef_t b, assg_sat_t *sat)
{
    return assg__sat32((int64_t)a - (int64_t)b, sat);
}
static inline assg_coef_t assg_c_mul(assg_coef_t a, assg_coef_t b, assg_sat_t *sat)
{
    return assg__sat32(assg__rshift_round((int64_t)a * (int64_t)b, 27u), sat);
}
static inline assg_coef_t assg_c_mul_int(assg_coef_t a, int32_t k, assg_sat_t *sat)
{
    return assg__sat32((int64_t)a * (int64_t)k, sat);
}
/** coef * real -> real */
ASSG__HOT assg_real_t assg_c_mul_real(assg_coef_t c, assg_real_t r, assg_sat_t *sat)
{
    return assg__sat32(assg__rshift_round((int64_t)c * (int64_t)r, 27u), sat);
}
static inline assg_coef_t assg_c_from_real(assg_real_t r, assg_sat_t *sat)
{
    return assg__sat32((int64_t)r * 2048, sat);
}
static inline assg_real_t assg_c_to_real(assg_coef_t c)
{
    return (assg_real_t)assg__rshift_round((int64_t)c, 11u);
}
/** real / real -> coef */
static inline assg_coef_t assg_c_div_real(assg_real_t num, assg_real_t den, assg_sat_t *sat)
{
    return assg__div_q((int64_t)num, (int64_t)den, 27u, sat);
}
/** Float to Q4.27 (as assg_from_float). */
static inline assg_coef_t assg_c_from_float(float f, assg_sat_t *sat)
{
    return assg__q_from_double((double)f, 27u, sat);
}
static inline float assg_c_to_float(assg_coef_t c)
{
    return (float)c * (1.0f / 134217728.0f);
}

/**
 * e^x - 1 for x in Q4.27.
 * Range and scaling: x is reduced as x = k ln2 + r with |r| <= ln2/2 (+ 1e-9); the
 * polynomial for e^r - 1 (Taylor, degree 9, error < 2e-10) runs in Q2.30
 * int64 Horner form; the result is 2^k (e^r - 1) + (2^k - 1), rounded to
 * Q4.27.  x > ln 17 saturates to the Q4.27 maximum (counted); the whole
 * negative range [-16, 0) is exact to 2 LSB.  Absolute error <= 2 LSB of Q4.27 for results below 1.
 */
static inline assg_coef_t assg_c_expm1(assg_coef_t x, assg_sat_t *sat)
{
    const int64_t ln2_q30 = 744261118;      /* ln 2 * 2^30 */
    const int64_t one_q30 = 1073741824;     /* 2^30 */
    int64_t x30, k, r, p, res;
    if (x > ASSG_C(2.833213344056216)) {           /* ln 17 */
        assg__sat_hit(sat);
        return INT32_MAX;
    }
    x30 = (int64_t)x * 8;                           /* Q4.27 -> Q2.30 */
    /* k = round(x / ln2) by a multiply with 1/ln2 in Q30 (no division):
     * |x| < 2^31 in Q27 times 1549082005 < 2^31 stays below 2^62 */
    k = assg__rshift_round((int64_t)x * 1549082005, 57u);
    r = x30 - k * ln2_q30;
    p = (int64_t)(1073741824.0 / 362880.0 + 0.5);   /* 1/9! */
    p = (int64_t)(1073741824.0 / 40320.0 + 0.5) + assg__rshift_round(r * p, 30u);
    p = (int64_t)(1073741824.0 / 5040.0 + 0.5) + assg__rshift_round(r * p, 30u);
    p = (int64_t)(1073741824.0 / 720.0 + 0.5) + assg__rshift_round(r * p, 30u);
    p = (int64_t)(1073741824.0 / 120.0 + 0.5) + assg__rshift_round(r * p, 30u);
    p = (int64_t)(1073741824.0 / 24.0 + 0.5) + assg__rshift_round(r * p, 30u);
    p = (int64_t)(1073741824.0 / 6.0 + 0.5) + assg__rshift_round(r * p, 30u);
    p = (int64_t)(1073741824.0 / 2.0 + 0.5) + assg__rshift_round(r * p, 30u);
    p = one_q30 + assg__rshift_round(r * p, 30u);
    p = assg__rshift_round(r * p, 30u);             /* e^r - 1 in Q30 */
    if (k >= 0) {
        res = p * ((int64_t)1 << k) + (((int64_t)1 << k) - 1) * one_q30;
    } else {
        res = assg__rshift_round(p, (unsigned)(-k)) - one_q30 + assg__asr64(one_q30, (unsigned)(-k));
    }
    return assg__sat32(assg__rshift_round(res, 3u), sat);
}
/** e^x for x in Q4.27; saturates (counted) above ln 16. */
static inline assg_coef_t assg_c_exp(assg_coef_t x, assg_sat_t *sat)
{
    return assg__sat32((int64_t)assg_c_expm1(x, sat) + ASSG_C(1.0), sat);
}

/* ---- assg_acc_t (Q32.32) ------------------------------------------------- */
/** acc + a * b (the product of two Q16.16 values is exact in Q32.32). */
ASSG__HOT assg_acc_t assg_acc_mac(assg_acc_t acc, assg_real_t a, assg_real_t b, assg_sat_t *sat)
{
    return assg__sadd64(acc, (int64_t)a * (int64_t)b, sat);
}
ASSG__HOT assg_acc_t assg_acc_add(assg_acc_t a, assg_acc_t b, assg_sat_t *sat)
{
    return assg__sadd64(a, b, sat);
}
ASSG__HOT assg_acc_t assg_acc_sub(assg_acc_t a, assg_acc_t b, assg_sat_t *sat)
{
    return assg__ssub64(a, b, sat);
}
ASSG__HOT assg_acc_t assg_acc_from_real(assg_real_t r)
{
    return (int64_t)r * 65536;
}
ASSG__HOT assg_real_t assg_acc_to_real(assg_acc_t a, assg_sat_t *sat)
{
    return assg__sat32(assg__rshift_round(a, 16u), sat);
}
/** acc * coef -> acc, via a 64 x 32 -> 96-bit split product. */
ASSG__HOT assg_acc_t assg_acc_mul_coef(assg_acc_t a, assg_coef_t c, assg_sat_t *sat)
{
    const int64_t hi = assg__asr64(a, 32u);               /* signed high word */
    const int64_t lo = (int64_t)((uint64_t)a & 0xFFFFFFFFu); /* unsigned low word */
    const int64_t p_hi = hi * (int64_t)c;                 /* |.| < 2^62 */
    const int64_t p_lo = lo * (int64_t)c;                 /* |.| < 2^63 */
    /* result = (p_hi * 2^32 + p_lo) / 2^27 = p_hi * 2^5 + p_lo / 2^27 */
    const int64_t part = assg__rshift_round(p_lo, 27u);
    return assg__sadd64(assg__lshift_sat64(p_hi, 5u, sat), part, sat);
}
/** acc * real -> real, via a 64 x 32 -> 96-bit split product (no precision lost before rounding). */
ASSG__HOT assg_real_t assg_acc_mul_real(assg_acc_t a, assg_real_t r, assg_sat_t *sat)
{
    const int64_t hi = assg__asr64(a, 32u);
    const int64_t lo = (int64_t)((uint64_t)a & 0xFFFFFFFFu);
    /* (hi 2^32 + lo) r / 2^32 = hi r + lo r / 2^32 */
    const int64_t p_hi = hi * (int64_t)r;                 /* |.| < 2^62 */
    const int64_t part = assg__rshift_round(lo * (int64_t)r, 32u);
    return assg__sat32(p_hi + part, sat);
}
/** acc / n for a positive count n. */
static inline assg_acc_t assg_acc_div_int(assg_acc_t a, int32_t n)
{
    if (n <= 0) {
        return a;
    }
    return (a >= 0) ? (a + n / 2) / n : -((-a + n / 2) / n);
}
/** acc / acc -> coef */
static inline assg_coef_t assg_c_div_acc(assg_acc_t num, assg_acc_t den, assg_sat_t *sat)
{
    return assg__div_q(num, den, 27u, sat);
}
/** acc / acc -> real */
static inline assg_real_t assg_div_acc(assg_acc_t num, assg_acc_t den, assg_sat_t *sat)
{
    return assg__div_q(num, den, 16u, sat);
}
/** real / real -> acc (a ratio kept at Q32.32 precision) */
static inline assg_acc_t assg_acc_ratio(assg_real_t num, assg_real_t den, assg_sat_t *sat)
{
    return assg__div_q64((int64_t)num, (int64_t)den, 32u, sat);
}
/** sqrt(acc) -> real, for acc >= 0 (sqrt of Q32.32 is Q16.16 exactly). */
static inline assg_real_t assg_acc_sqrt(assg_acc_t a, assg_sat_t *sat)
{
    uint64_t x, r = 0, bit = (uint64_t)1 << 62;
    if (a <= 0) {
        return 0;
    }
    x = (uint64_t)a;
    while (bit > x) {
        bit >>= 2;
    }
    while (bit != 0u) {
        if (x >= r + bit) {
            x -= r + bit;
            r = (r >> 1) + bit;
        } else {
            r >>= 1;
        }
        bit >>= 2;
    }
    return assg__sat32((int64_t)r, sat);
}
static inline float assg_acc_to_float(assg_acc_t a)
{
    return (float)a * (1.0f / 4294967296.0f);
}

/* ---- assg_wide_t: sums saturated once ------------------------------------- */
/*
 * A sum of terms that may each leave the range of assg_real_t, formed without
 * saturating the terms and saturated once at the end (assg_w_to_real): a term
 * saturated on its own could cancel a smaller one of the other sign and
 * reverse the sign of the sum (kp e at +32768 and kd de at -32768 summed to
 * about 0 for a command that should clip at u_min).  Range and scaling:
 * Q16.16 in int64_t; every term is the rounded product of two Q16.16 values
 * (|.| <= 2^46) or of a Q32.32 accumulator of a Q16.16 value and a Q16.16
 * value (|.| <= 2^46 + 1), so a sum of fewer than 2^16 terms is exact.
 * The rounding of each term is that of assg_mul / assg_acc_mul_real, so a sum
 * whose terms and partial sums stay in range gives the same bits as the chain
 * of saturating assg_add.
 */
typedef int64_t assg_wide_t;
/** a as a wide term. */
ASSG__HOT assg_wide_t assg_w_from_real(assg_real_t a)
{
    return (assg_wide_t)a;
}
/** round(a b) as a wide term (the rounding of assg_mul, not saturated). */
ASSG__WIDE assg_wide_t assg_w_mul(assg_real_t a, assg_real_t b)
{
    return assg__rshift_round((int64_t)a * (int64_t)b, 16u);
}
/** acc r as a wide term (the rounding of assg_acc_mul_real, not saturated); |acc| <= 2^47. */
ASSG__WIDE assg_wide_t assg_w_acc_mul_real(assg_acc_t a, assg_real_t r)
{
    const int64_t hi = assg__asr64(a, 32u);
    const int64_t lo = (int64_t)((uint64_t)a & 0xFFFFFFFFu);
    return hi * (int64_t)r + assg__rshift_round(lo * (int64_t)r, 32u);
}
/** a + b (exact for the bounded terms above). */
ASSG__HOT assg_wide_t assg_w_add(assg_wide_t a, assg_wide_t b)
{
    return a + b;
}
/** The sum saturated once to assg_real_t (counted). */
ASSG__HOT assg_real_t assg_w_to_real(assg_wide_t w, assg_sat_t *sat)
{
    return assg__sat32(w, sat);
}
static inline int assg_acc_lt(assg_acc_t a, assg_acc_t b)
{
    return a < b;
}

/* ---- conversions and integer scalings (fixed build) ---------------------- */
/** double to Q16.16, round to nearest (ties away from zero); NaN gives 0, out of range saturates; both count. */
static inline assg_real_t assg_from_double(double x, assg_sat_t *sat)
{
    return assg__q_from_double(x, (unsigned)ASSG_REAL_FRAC, sat);
}
/** Q16.16 to double (exact). */
static inline double assg_to_double(assg_real_t a)
{
    return (double)a * ASSG_REAL_LSB;
}
/** double to Q4.27, round to nearest (ties away from zero); NaN gives 0, out of range saturates; both count. */
static inline assg_coef_t assg_c_from_double(double x, assg_sat_t *sat)
{
    return assg__q_from_double(x, (unsigned)ASSG_COEF_FRAC, sat);
}
/** Q4.27 to double (exact). */
static inline double assg_c_to_double(assg_coef_t c)
{
    return (double)c * ASSG_COEF_LSB;
}
/** Q32.32 to double (rounded to 53 bits). */
static inline double assg_acc_to_double(assg_acc_t a)
{
    return (double)a * (1.0 / 4294967296.0);
}

/**
 * round(x * num / den) as assg_real_t, ties away from zero, saturated (counted); den == 0 gives 0 (counted).
 * Range and scaling: x * num is exact in int64 (|x| <= 2^31, num < 2^32); when den divides num
 * the result is the exact product x * (num / den), without a 64-bit division.
 */
static inline assg_real_t assg_scale(assg_real_t x, uint32_t num, uint32_t den, assg_sat_t *sat)
{
    if (den == 0u) {
        assg__sat_hit(sat);
        return 0;
    }
    if ((num % den) == 0u) {
        return assg__sat32((int64_t)x * (int64_t)(num / den), sat);
    }
    return assg__sat32(assg_i64_div_round((int64_t)x * (int64_t)num, (int64_t)den, sat), sat);
}

/** num / den as assg_real_t, round to nearest (ties away from zero), saturated; den == 0 saturates towards the sign of num (counted). */
static inline assg_real_t assg_from_ratio(int32_t num, int32_t den, assg_sat_t *sat)
{
    return assg__div_q((int64_t)num, (int64_t)den, (unsigned)ASSG_REAL_FRAC, sat);
}

/**
 * round(x * num / den) as an integer (int64), ties away from zero; den == 0 gives 0 (counted).
 * |x * num| < 2^63, den * 2^16 < 2^48: exact in int64, one rounded division; den == 1
 * is a rounded shift (no division).
 */
static inline int64_t assg_to_int_scaled(assg_real_t x, uint32_t num, uint32_t den, assg_sat_t *sat)
{
    if (den == 0u) {
        assg__sat_hit(sat);
        return 0;
    }
    if (den == 1u) {
        return assg__rshift_round((int64_t)x * (int64_t)num, (unsigned)ASSG_REAL_FRAC);
    }
    return assg__div_q64((int64_t)x * (int64_t)num, (int64_t)den * ((int64_t)1 << ASSG_REAL_FRAC), 0u, sat);
}

/** x * q / 2^frac for an integer fixed-point factor q (Q(31-frac).frac), round to nearest, saturated; 1 <= frac <= 31. */
static inline assg_real_t assg_mul_q(assg_real_t x, int32_t q, unsigned frac, assg_sat_t *sat)
{
    return assg__sat32(assg__rshift_round((int64_t)x * (int64_t)q, frac), sat);
}

/** round(x * 2^frac) as int32 (an integer Q format of the caller), ties away from zero, saturated; frac <= 30. */
static inline int32_t assg_to_q(assg_real_t x, unsigned frac, assg_sat_t *sat)
{
    if (frac >= (unsigned)ASSG_REAL_FRAC) {
        return assg__sat32(assg__lshift_sat64((int64_t)x, frac - (unsigned)ASSG_REAL_FRAC, sat), sat);
    }
    return assg__sat32(assg__rshift_round((int64_t)x, (unsigned)ASSG_REAL_FRAC - frac), sat);
}

/** q / 2^frac (an integer Q format of the caller) as assg_real_t, round to nearest, saturated; frac <= 30. */
static inline assg_real_t assg_from_q(int32_t q, unsigned frac, assg_sat_t *sat)
{
    if (frac > (unsigned)ASSG_REAL_FRAC) {
        return assg__sat32(assg__rshift_round((int64_t)q, frac - (unsigned)ASSG_REAL_FRAC), sat);
    }
    return assg__sat32(assg__lshift_sat64((int64_t)q, (unsigned)ASSG_REAL_FRAC - frac, sat), sat);
}
/* q / 2^frac as binary32, rounded to nearest, ties to even (|q| < 2^31). */
static inline uint32_t assg__q_to_f32(int32_t q, int frac)
{
    uint32_t sign = 0u, mag, m;
    int msb = 31, e;
    if (q == 0) {
        return 0u;
    }
    if (q < 0) {
        sign = 0x80000000u;
        mag = (uint32_t)(-(int64_t)q);
    } else {
        mag = (uint32_t)q;
    }
    while ((mag & (1u << msb)) == 0u) {
        msb--;
    }
    if (msb > 23) {
        const int sh = msb - 23;
        const uint32_t rem = mag & ((1u << sh) - 1u), half = 1u << (sh - 1);
        m = mag >> sh;
        if (rem > half || (rem == half && (m & 1u) != 0u)) {
            m++;
            if (m == (1u << 24)) {
                m >>= 1;
                msb++;
            }
        }
    } else {
        m = mag << (23 - msb);
    }
    e = msb - frac + 127; /* 100..157 for frac 16..27: always a normal number */
    return sign | ((uint32_t)e << 23) | (m & 0x7FFFFFu);
}

/* binary32 -> round(v * 2^frac) in int32; -1 for NaN, inf or out of range. */
static inline int assg__f32_to_q(uint32_t b, int frac, int32_t *q)
{
    const uint32_t ex = (b >> 23) & 0xFFu;
    const uint32_t m = (b & 0x7FFFFFu) | 0x800000u;
    const int neg = (b & 0x80000000u) != 0u;
    int sh;
    uint64_t mag;
    if (ex == 0xFFu) {
        return -1;
    }
    if (ex == 0u) {
        *q = 0; /* zero or subnormal: below every format's resolution */
        return 0;
    }
    sh = (int)ex - 150 + frac; /* v * 2^frac = m * 2^sh */
    if (sh > 8) {
        return -1; /* >= 2^32 */
    }
    if (sh >= 0) {
        mag = (uint64_t)m << sh;
    } else if (sh < -25) {
        mag = 0u;
    } else {
        mag = ((uint64_t)m + (1u << (-sh - 1))) >> (-sh); /* round half away from zero */
    }
    if (mag > (neg ? 0x80000000u : 0x7FFFFFFFu)) {
        return -1;
    }
    *q = neg ? (int32_t)(-(int64_t)mag) : (int32_t)mag;
    return 0;
}

/* binary32 bits -> round(v * 2^frac); NaN gives 0, infinities and values out of range saturate; counted */
static inline int32_t assg__q_from_f32_bits(uint32_t b, int frac, assg_sat_t *sat)
{
    int32_t q = 0;
    if (assg__f32_to_q(b, frac, &q) != 0) {
        assg__sat_hit(sat);
        if (((b >> 23) & 0xFFu) == 0xFFu && (b & 0x7FFFFFu) != 0u) {
            return 0; /* NaN */
        }
        return ((b & 0x80000000u) != 0u) ? INT32_MIN : INT32_MAX;
    }
    return q;
}

/** The IEEE-754 binary32 bits of x (a CAN signal, a file), rounded to nearest, ties to even: exact integer arithmetic, no FPU. */
static inline uint32_t assg_to_f32_bits(assg_real_t x)
{
    return assg__q_to_f32(x, (int)ASSG_REAL_FRAC);
}
/** binary32 bits to Q16.16, round to nearest; NaN gives 0, infinities and out of range saturate; counted. */
static inline assg_real_t assg_from_f32_bits(uint32_t bits, assg_sat_t *sat)
{
    return assg__q_from_f32_bits(bits, (int)ASSG_REAL_FRAC, sat);
}
/** The binary32 bits of a Q4.27 value (as assg_to_f32_bits). */
static inline uint32_t assg_c_to_f32_bits(assg_coef_t c)
{
    return assg__q_to_f32(c, (int)ASSG_COEF_FRAC);
}
/** binary32 bits to Q4.27 (as assg_from_f32_bits). */
static inline assg_coef_t assg_c_from_f32_bits(uint32_t bits, assg_sat_t *sat)
{
    return assg__q_from_f32_bits(bits, (int)ASSG_COEF_FRAC, sat);
}

#else
/* ========================================================================= */
/*                              float build                                  */
/* ========================================================================= */
#include <float.h>
typedef float assg_real_t;
typedef float assg_coef_t;
typedef float assg_acc_t;

#define ASSG_REAL_MAX  FLT_MAX
#define ASSG_REAL_MIN  (-FLT_MAX)
#define ASSG_REAL_EPS  FLT_EPSILON
#define ASSG_COEF_MAX  FLT_MAX
#define ASSG_COEF_MIN  (-FLT_MAX)
/** The resolution of binary32 at magnitude 1 (FLT_EPSILON) as a double: relative, not absolute. */
#define ASSG_REAL_LSB  ((double)FLT_EPSILON)
#define ASSG_COEF_LSB  ((double)FLT_EPSILON)
#define ASSG_R(x) ((assg_real_t)(x))
#define ASSG_C(x) ((assg_coef_t)(x))
#define ASSG_ACC_ZERO 0.0f

static inline float assg__fdiv(float a, float b, assg_sat_t *sat)
{
    if (b == 0.0f) {
        assg__sat_hit(sat);
        return (a > 0.0f) ? FLT_MAX : ((a < 0.0f) ? -FLT_MAX : 0.0f);
    }
    {
        const float q = a / b;
        if (q > FLT_MAX) {
            assg__sat_hit(sat);
            return FLT_MAX;
        }
        if (q < -FLT_MAX) {
            assg__sat_hit(sat);
            return -FLT_MAX;
        }
        return q;
    }
}

static inline assg_real_t assg_add(assg_real_t a, assg_real_t b, assg_sat_t *sat) { (void)sat; return a + b; }
static inline assg_real_t assg_sub(assg_real_t a, assg_real_t b, assg_sat_t *sat) { (void)sat; return a - b; }
static inline assg_real_t assg_mul(assg_real_t a, assg_real_t b, assg_sat_t *sat) { (void)sat; return a * b; }
static inline assg_real_t assg_div(assg_real_t a, assg_real_t b, assg_sat_t *sat) { return assg__fdiv(a, b, sat); }
static inline assg_real_t assg_neg(assg_real_t a, assg_sat_t *sat) { (void)sat; return -a; }
static inline assg_real_t assg_abs(assg_real_t a, assg_sat_t *sat) { (void)sat; return fabsf(a); }
static inline assg_real_t assg_mul_int(assg_real_t a, int32_t k, assg_sat_t *sat) { (void)sat; return a * (float)k; }
static inline assg_real_t assg_half(assg_real_t a) { return 0.5f * a; }
static inline assg_real_t assg_from_int(int32_t k, assg_sat_t *sat) { (void)sat; return (float)k; }
/** NaN gives 0 and counts; infinities clip to +-FLT_MAX and count. */
static inline assg_real_t assg_from_float(float f, assg_sat_t *sat)
{
    if (!(f == f)) {
        assg__sat_hit(sat);
        return 0.0f;
    }
    if (f > FLT_MAX) {
        assg__sat_hit(sat);
        return FLT_MAX;
    }
    if (f < -FLT_MAX) {
        assg__sat_hit(sat);
        return -FLT_MAX;
    }
    return f;
}
static inline float assg_to_float(assg_real_t a) { return a; }
static inline int assg_is_finite(assg_real_t a) { return isfinite(a) ? 1 : 0; }
static inline assg_real_t assg_sqrt(assg_real_t a) { return (a > 0.0f) ? sqrtf(a) : 0.0f; }

static inline assg_coef_t assg_c_add(assg_coef_t a, assg_coef_t b, assg_sat_t *sat) { (void)sat; return a + b; }
static inline assg_coef_t assg_c_sub(assg_coef_t a, assg_coef_t b, assg_sat_t *sat) { (void)sat; return a - b; }
static inline assg_coef_t assg_c_mul(assg_coef_t a, assg_coef_t b, assg_sat_t *sat) { (void)sat; return a * b; }
static inline assg_coef_t assg_c_mul_int(assg_coef_t a, int32_t k, assg_sat_t *sat) { (void)sat; return a * (float)k; }
static inline assg_real_t assg_c_mul_real(assg_coef_t c, assg_real_t r, assg_sat_t *sat) { (void)sat; return c * r; }
static inline assg_coef_t assg_c_from_real(assg_real_t r, assg_sat_t *sat) { (void)sat; return r; }
static inline assg_real_t assg_c_to_real(assg_coef_t c) { return c; }
static inline assg_coef_t assg_c_div_real(assg_real_t num, assg_real_t den, assg_sat_t *sat) { return assg__fdiv(num, den, sat); }
static inline assg_coef_t assg_c_from_float(float f, assg_sat_t *sat) { return assg_from_float(f, sat); }
static inline float assg_c_to_float(assg_coef_t c) { return c; }
/** e^x - 1; saturates (counted) where binary32 overflows. */
static inline assg_coef_t assg_c_expm1(assg_coef_t x, assg_sat_t *sat)
{
    if (x > 88.0f) {
        assg__sat_hit(sat);
        return FLT_MAX;
    }
    return expm1f(x);
}
static inline assg_coef_t assg_c_exp(assg_coef_t x, assg_sat_t *sat)
{
    if (x > 88.0f) {
        assg__sat_hit(sat);
        return FLT_MAX;
    }
    return expf(x);
}

static inline assg_acc_t assg_acc_mac(assg_acc_t acc, assg_real_t a, assg_real_t b, assg_sat_t *sat) { (void)sat; return acc + a * b; }
static inline assg_acc_t assg_acc_add(assg_acc_t a, assg_acc_t b, assg_sat_t *sat) { (void)sat; return a + b; }
static inline assg_acc_t assg_acc_sub(assg_acc_t a, assg_acc_t b, assg_sat_t *sat) { (void)sat; return a - b; }
static inline assg_acc_t assg_acc_from_real(assg_real_t r) { return r; }
static inline assg_real_t assg_acc_to_real(assg_acc_t a, assg_sat_t *sat) { (void)sat; return a; }
static inline assg_acc_t assg_acc_mul_coef(assg_acc_t a, assg_coef_t c, assg_sat_t *sat) { (void)sat; return a * c; }
static inline assg_real_t assg_acc_mul_real(assg_acc_t a, assg_real_t r, assg_sat_t *sat) { (void)sat; return a * r; }
static inline assg_acc_t assg_acc_div_int(assg_acc_t a, int32_t n) { return (n > 0) ? a / (float)n : a; }
static inline assg_coef_t assg_c_div_acc(assg_acc_t num, assg_acc_t den, assg_sat_t *sat) { return assg__fdiv(num, den, sat); }
static inline assg_real_t assg_div_acc(assg_acc_t num, assg_acc_t den, assg_sat_t *sat) { return assg__fdiv(num, den, sat); }
static inline assg_acc_t assg_acc_ratio(assg_real_t num, assg_real_t den, assg_sat_t *sat) { return assg__fdiv(num, den, sat); }
static inline assg_real_t assg_acc_sqrt(assg_acc_t a, assg_sat_t *sat) { (void)sat; return (a > 0.0f) ? sqrtf(a) : 0.0f; }
static inline float assg_acc_to_float(assg_acc_t a) { return a; }
static inline int assg_acc_lt(assg_acc_t a, assg_acc_t b) { return a < b; }

/* assg_wide_t (see the fixed build): plain float; the envelope checks of the
 * controllers' init keep every term and sum finite */
typedef float assg_wide_t;
static inline assg_wide_t assg_w_from_real(assg_real_t a) { return a; }
static inline assg_wide_t assg_w_mul(assg_real_t a, assg_real_t b) { return a * b; }
static inline assg_wide_t assg_w_acc_mul_real(assg_acc_t a, assg_real_t r) { return a * r; }
static inline assg_wide_t assg_w_add(assg_wide_t a, assg_wide_t b) { return a + b; }
static inline assg_real_t assg_w_to_real(assg_wide_t w, assg_sat_t *sat) { (void)sat; return w; }

/* ---- conversions and integer scalings (float build) ---------------------- */
/* round(f) to int64, ties away from zero; NaN gives 0, beyond +-2^62 saturates; both count.
 * f - trunc(f) is exact in binary32, so no double rounding. */
static inline int64_t assg__f_round_i64(float f, assg_sat_t *sat)
{
    int64_t t;
    if (!(f == f)) {
        assg__sat_hit(sat);
        return 0;
    }
    if (f >= 4611686018427387904.0f) {
        assg__sat_hit(sat);
        return INT64_MAX;
    }
    if (f <= -4611686018427387904.0f) {
        assg__sat_hit(sat);
        return INT64_MIN;
    }
    if (f < 2147483648.0f && f > -2147483648.0f) {
        t = (int64_t)(int32_t)f; /* inside int32: a 32-bit conversion */
    } else {
        t = (int64_t)f;
    }
    if (f - (float)t >= 0.5f) {
        t++;
    } else if (f - (float)t <= -0.5f) {
        t--;
    }
    return t;
}

/**
 * double to binary32, round to nearest (ties to even, the conversion of IEEE 754);
 * NaN gives 0 (refused), beyond +-FLT_MAX (and the infinities) saturates to +-FLT_MAX; both count.
 */
static inline assg_real_t assg_from_double(double x, assg_sat_t *sat)
{
    if (!(x == x)) {
        assg__sat_hit(sat);
        return 0.0f;
    }
    if (x > (double)FLT_MAX) {
        assg__sat_hit(sat);
        return FLT_MAX;
    }
    if (x < -(double)FLT_MAX) {
        assg__sat_hit(sat);
        return -FLT_MAX;
    }
    return (float)x;
}
static inline double assg_to_double(assg_real_t a) { return (double)a; }
static inline assg_coef_t assg_c_from_double(double x, assg_sat_t *sat) { return assg_from_double(x, sat); }
static inline double assg_c_to_double(assg_coef_t c) { return (double)c; }
static inline double assg_acc_to_double(assg_acc_t a) { return (double)a; }

/** x * (num / den); den == 0 gives 0 (counted). */
static inline assg_real_t assg_scale(assg_real_t x, uint32_t num, uint32_t den, assg_sat_t *sat)
{
    if (den == 0u) {
        assg__sat_hit(sat);
        return 0.0f;
    }
    return x * ((float)num / (float)den);
}
/** num / den; den == 0 saturates towards the sign of num (counted). */
static inline assg_real_t assg_from_ratio(int32_t num, int32_t den, assg_sat_t *sat)
{
    return assg__fdiv((float)num, (float)den, sat);
}
/** round(x * (num / den)) as an integer (int64), ties away from zero; NaN gives 0; den == 0 gives 0; counted. */
static inline int64_t assg_to_int_scaled(assg_real_t x, uint32_t num, uint32_t den, assg_sat_t *sat)
{
    if (den == 0u) {
        assg__sat_hit(sat);
        return 0;
    }
    return assg__f_round_i64((den == 1u) ? x * (float)num : x * ((float)num / (float)den), sat);
}
/** x * q / 2^frac for an integer fixed-point factor q. */
static inline assg_real_t assg_mul_q(assg_real_t x, int32_t q, unsigned frac, assg_sat_t *sat)
{
    (void)sat;
    return x * ((float)q * (1.0f / (float)((int64_t)1 << frac)));
}
/** round(x * 2^frac) as int32 (an integer Q format of the caller), ties away from zero, saturated (NaN: 0, counted). */
static inline int32_t assg_to_q(assg_real_t x, unsigned frac, assg_sat_t *sat)
{
    const int64_t q = assg__f_round_i64(x * (float)((int64_t)1 << frac), sat);
    if (q > INT32_MAX) {
        assg__sat_hit(sat);
        return INT32_MAX;
    }
    if (q < INT32_MIN) {
        assg__sat_hit(sat);
        return INT32_MIN;
    }
    return (int32_t)q;
}
/** q / 2^frac (an integer Q format of the caller), rounded to binary32. */
static inline assg_real_t assg_from_q(int32_t q, unsigned frac, assg_sat_t *sat)
{
    (void)sat;
    return (float)q * (1.0f / (float)((int64_t)1 << frac));
}

/** The IEEE-754 binary32 bits of x. */
static inline uint32_t assg_to_f32_bits(assg_real_t x)
{
    uint32_t b;
    memcpy(&b, &x, sizeof b);
    return b;
}
/** binary32 bits as a float; NaN gives 0, the infinities +-FLT_MAX; both count. */
static inline assg_real_t assg_from_f32_bits(uint32_t bits, assg_sat_t *sat)
{
    float x;
    if (((bits >> 23) & 0xFFu) == 0xFFu) {
        assg__sat_hit(sat);
        if ((bits & 0x7FFFFFu) != 0u) {
            return 0.0f; /* NaN */
        }
        return ((bits & 0x80000000u) != 0u) ? -FLT_MAX : FLT_MAX;
    }
    memcpy(&x, &bits, sizeof x);
    return x;
}
static inline uint32_t assg_c_to_f32_bits(assg_coef_t c) { return assg_to_f32_bits(c); }
static inline assg_coef_t assg_c_from_f32_bits(uint32_t bits, assg_sat_t *sat) { return assg_from_f32_bits(bits, sat); }
#endif

/* ---- build-independent helpers ------------------------------------------ */
static inline assg_real_t assg_min(assg_real_t a, assg_real_t b) { return (a < b) ? a : b; }
static inline assg_real_t assg_max(assg_real_t a, assg_real_t b) { return (a > b) ? a : b; }
/** Clamp x into [lo, hi] (lo <= hi assumed).  A limit, not a format saturation: not counted.
 *  Total: the result lies in [lo, hi] for every x.  A NaN x (float build only; it compares false
 *  with everything) gives clamp(0, lo, hi), the value the controllers use as their safe output, so
 *  a NaN can never pass a clamp (docs/controller.md, "Input bounds and the envelope"). */
static inline assg_real_t assg_clamp(assg_real_t x, assg_real_t lo, assg_real_t hi)
{
#if !ASSG_FIXED
    if (isnan(x)) {
        return (ASSG_R(0.0) < lo) ? lo : ((ASSG_R(0.0) > hi) ? hi : ASSG_R(0.0));
    }
#endif
    if (x < lo) {
        return lo;
    }
    if (x > hi) {
        return hi;
    }
    return x;
}
/** sgn(x) in {-1, 0, 1}: eq. 14. */
static inline assg_real_t assg_sign(assg_real_t x)
{
    return (x > ASSG_R(0.0)) ? ASSG_R(1.0) : ((x < ASSG_R(0.0)) ? ASSG_R(-1.0) : ASSG_R(0.0));
}
/** Boundary-layer saturation sat(x) = clamp(x, -1, 1): eq. 22 with x = S/beta. */
static inline assg_real_t assg_sat_unit(assg_real_t x)
{
    return assg_clamp(x, ASSG_R(-1.0), ASSG_R(1.0)); /* NaN gives 0, like assg_clamp */
}

#ifdef __cplusplus
}
#endif

#endif /* ASSG_SCALAR_H */
