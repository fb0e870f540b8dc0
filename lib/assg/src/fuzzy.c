/* Two-input Mamdani fuzzy inference: min-max, height defuzzification
 * (fuzzy.h, docs/fuzzy.md).  Used for the paper's APS and AEF systems
 * (eq. 32, Tables 1 and 2) and the fuzzy-PID comparison controller. */
#include "assg/fuzzy.h"

#include <stddef.h>

/* forced inline as the scalar helpers (scalar.h, ASSG__HOT): one call per evaluation */
#if defined(__GNUC__) && !defined(__ARM_ARCH_6M__)
#define FZ_INLINE static inline __attribute__((always_inline))
#else
#define FZ_INLINE static inline
#endif

/* Position of one input on its partition: the two MFs that can be non-zero
 * are lo and lo + 1, with memberships mu_lo = 1 - f and mu_hi = f. */
typedef struct {
    unsigned lo;
    assg_real_t mu_lo;
    assg_real_t mu_hi;
} fz_pos_t;

FZ_INLINE int fz_counts_ok(const assg_fuzzy_rulebase_t *rb)
{
    return (rb->n_in1 >= ASSG_FUZZY_IN_TERMS_MIN) && (rb->n_in1 <= ASSG_FUZZY_TERMS_MAX) &&
           (rb->n_in2 >= ASSG_FUZZY_IN_TERMS_MIN) && (rb->n_in2 <= ASSG_FUZZY_TERMS_MAX) &&
           (rb->n_out >= ASSG_FUZZY_OUT_TERMS_MIN) && (rb->n_out <= ASSG_FUZZY_TERMS_MAX);
}

#if ASSG_FIXED
/* Range and scaling: x is Q16.16, clamped to [-1, 1].  With n MFs the peaks
 * are 2/(n-1) apart, so u = (x + 1) (n - 1) / 2 in [0, n - 1].  The product
 * t = (x + 65536) (n - 1) <= 2^17 * 8 is exact and is u in Q15.17.  The
 * segment is lo = floor(u), except at x = +1, which is the right end of the
 * last segment lo = n - 2; the 17-bit fraction is rounded half up to the
 * Q16.16 membership f in [0, 65536].
 * No division: 1/step = (n - 1)/2 is the integer n - 1 and a shift. */
FZ_INLINE fz_pos_t fz_locate(assg_real_t x, unsigned n)
{
    fz_pos_t p;
    /* x + 1 in [0, 2^17] after clamping; the sum is formed in unsigned
     * arithmetic (wraps, no overflow) and is in range iff x is */
    uint32_t xs = (uint32_t)x + 65536u;
    uint32_t t, f;
    if (xs > 131072u) {
        xs = (x < 0) ? 0u : 131072u;
    }
    t = xs * (uint32_t)(n - 1u);
    f = ((t & 0x1FFFFu) + 1u) >> 1; /* fraction rounded to Q16.16 */
    p.lo = (unsigned)(t >> 17);
    if (p.lo >= n - 1u) { /* x = +1: the right end of the last segment */
        p.lo = n - 2u;
        f = 65536u;
    }
    p.mu_hi = (assg_real_t)f;
    p.mu_lo = (assg_real_t)(65536u - f);
    return p;
}
#else
/* Float build: u = (x + 1) * (n - 1)/2, lo = floor(u) (u >= 0, so the cast
 * truncates to the floor), f = u - lo in [0, 1]. */
FZ_INLINE fz_pos_t fz_locate(assg_real_t x, unsigned n)
{
    fz_pos_t p;
    const float u = (assg_clamp(x, -1.0f, 1.0f) + 1.0f) * (0.5f * (float)(n - 1u));
    float f;
    p.lo = (unsigned)u;
    if (p.lo >= n - 1u) {
        p.lo = n - 2u;
    }
    f = u - (float)p.lo;
    p.mu_hi = f;
    p.mu_lo = 1.0f - f;
    return p;
}
#endif

/* The four candidate rules k = 2a + b = (lo1 + a, lo2 + b): their
 * consequents t[k] and firing strengths w[k] = min(mu1, mu2) (AND). */
typedef struct {
    fz_pos_t p1;
    fz_pos_t p2;
    unsigned t[ASSG_FUZZY_FIRED_MAX];
    assg_real_t w[ASSG_FUZZY_FIRED_MAX];
} fz_fired_t;

/* Pointers and counts; ASSG_OK, ASSG_ERR_NULL or ASSG_ERR_CONFIG. */
FZ_INLINE int fz_check_args(const assg_fuzzy_rulebase_t *rb, const assg_real_t *c,
                                const assg_real_t *y, const assg_sat_t *sat)
{
    if ((rb == NULL) || (rb->rules == NULL) || (c == NULL) || (y == NULL) || (sat == NULL)) {
        return ASSG_ERR_NULL;
    }
    return fz_counts_ok(rb) ? ASSG_OK : ASSG_ERR_CONFIG;
}

/* Non-finite inputs (float build) are replaced by the centre of the
 * universe, so the output is the documented safe value F(0, 0). */
FZ_INLINE int fz_sanitise(assg_real_t *x1, assg_real_t *x2)
{
    if (!assg_is_finite(*x1) || !assg_is_finite(*x2)) {
        *x1 = ASSG_R(0.0);
        *x2 = ASSG_R(0.0);
        return ASSG_ERR_NONFINITE;
    }
    return ASSG_OK;
}

/* Locate both inputs and read the 2 x 2 block of fired rules (the only
 * rules with a non-zero strength).  ASSG_ERR_CONFIG if one of them names a
 * term >= n_out. */
FZ_INLINE int fz_fire(const assg_fuzzy_rulebase_t *rb, assg_real_t x1, assg_real_t x2,
                          fz_fired_t *f)
{
    const uint8_t *r0;
    const uint8_t *r1;
    f->p1 = fz_locate(x1, rb->n_in1);
    f->p2 = fz_locate(x2, rb->n_in2);
    r0 = rb->rules + ((size_t)f->p1.lo * rb->n_in2 + f->p2.lo);
    r1 = r0 + rb->n_in2;
    f->t[0] = r0[0];
    f->t[1] = r0[1];
    f->t[2] = r1[0];
    f->t[3] = r1[1];
    if ((f->t[0] >= rb->n_out) || (f->t[1] >= rb->n_out) || (f->t[2] >= rb->n_out) ||
        (f->t[3] >= rb->n_out)) {
        return ASSG_ERR_CONFIG;
    }
    f->w[0] = assg_min(f->p1.mu_lo, f->p2.mu_lo);
    f->w[1] = assg_min(f->p1.mu_lo, f->p2.mu_hi);
    f->w[2] = assg_min(f->p1.mu_hi, f->p2.mu_lo);
    f->w[3] = assg_min(f->p1.mu_hi, f->p2.mu_hi);
    return ASSG_OK;
}

/* Aggregation and height defuzzification.
 * Rules with the same consequent are folded into the first of them (max
 * aggregation: h_j = max of their strengths); afterwards each term has at
 * most one non-zero height and y = sum h_j c_j / sum h_j is a plain
 * weighted sum over the four rules.  Exactly one division.
 * *height_sum receives sum h_j. */
FZ_INLINE assg_real_t fz_defuzz(const fz_fired_t *f, const assg_real_t *c,
                                    assg_real_t *height_sum, assg_sat_t *sat)
{
    const unsigned t0 = f->t[0], t1 = f->t[1], t2 = f->t[2], t3 = f->t[3];
    assg_real_t w0 = f->w[0], w1 = f->w[1], w2 = f->w[2], w3 = f->w[3];
    if (t1 == t0) {
        w0 = assg_max(w0, w1);
        w1 = ASSG_R(0.0);
    }
    if (t2 == t0) {
        w0 = assg_max(w0, w2);
        w2 = ASSG_R(0.0);
    } else if (t2 == t1) { /* here t1 != t0: rule 1 still holds term t1 */
        w1 = assg_max(w1, w2);
        w2 = ASSG_R(0.0);
    }
    if (t3 == t0) {
        w0 = assg_max(w0, w3);
        w3 = ASSG_R(0.0);
    } else if (t3 == t1) { /* t1 != t0 */
        w1 = assg_max(w1, w3);
        w3 = ASSG_R(0.0);
    } else if (t3 == t2) { /* t2 != t0 and t2 != t1 */
        w2 = assg_max(w2, w3);
        w3 = ASSG_R(0.0);
    }
    {
#if ASSG_FIXED
        /* Q16.16 x Q16.16 products, exact in int64 (|.| <= 2^16 * 2^31 each);
         * 2^15 <= den <= 2^17 (the strongest rule has w >= 1/2, and
         * sum w <= 2); Q32.32 / Q16.16 = Q16.16, rounded to nearest, ties
         * away from zero. */
        const int64_t num = (int64_t)w0 * c[t0] + (int64_t)w1 * c[t1] + (int64_t)w2 * c[t2] +
                            (int64_t)w3 * c[t3];
        const uint32_t den = (uint32_t)(w0 + w1 + w2 + w3);
        /* round(|num| / den), ties away from zero, by long division in
         * 32-bit steps (den <= 2^17 and |num| < 2^50: the remainders stay
         * below 2^17, so each partial dividend fits 32 bits) */
        const uint64_t un = ((num < 0) ? (uint64_t)0 - (uint64_t)num : (uint64_t)num) + (den >> 1);
        const uint32_t h = (uint32_t)(un >> 20);              /* < 2^32 */
        uint32_t m;
        uint64_t uq = (uint64_t)(h / den) << 20;
        m = ((h % den) << 15) | (uint32_t)((un >> 5) & 0x7FFFu);
        uq += (uint64_t)(m / den) << 5;
        m = ((m % den) << 5) | (uint32_t)(un & 0x1Fu);
        uq += m / den;
        {
            const int64_t q = (num < 0) ? -(int64_t)uq : (int64_t)uq;
            *height_sum = (assg_real_t)den;
            return assg__sat32(q, sat);
        }
#else
        const float num = w0 * c[t0] + w1 * c[t1] + w2 * c[t2] + w3 * c[t3];
        const float den = (w0 + w1) + (w2 + w3);
        (void)sat;
        *height_sum = den;
        return num / den; /* den >= 1/2 */
#endif
    }
}

int assg_fuzzy_rulebase_check(const assg_fuzzy_rulebase_t *rb)
{
    unsigned k, n;
    if ((rb == NULL) || (rb->rules == NULL)) {
        return ASSG_ERR_NULL;
    }
    if (!fz_counts_ok(rb)) {
        return ASSG_ERR_CONFIG;
    }
    n = (unsigned)rb->n_in1 * (unsigned)rb->n_in2;
    for (k = 0; k < n; k++) {
        if (rb->rules[k] >= rb->n_out) {
            return ASSG_ERR_CONFIG;
        }
    }
    return ASSG_OK;
}

int assg_fuzzy_eval(const assg_fuzzy_rulebase_t *rb, const assg_real_t *out_centres,
                    assg_real_t x1, assg_real_t x2, assg_real_t *y, assg_sat_t *sat)
{
    fz_fired_t f;
    assg_real_t hsum;
    int st = fz_check_args(rb, out_centres, y, sat);
    if (st != ASSG_OK) {
        if (st == ASSG_ERR_CONFIG) {
            *y = ASSG_R(0.0);
        }
        return st;
    }
    st = fz_sanitise(&x1, &x2);
    if (fz_fire(rb, x1, x2, &f) != ASSG_OK) {
        *y = ASSG_R(0.0);
        return ASSG_ERR_CONFIG;
    }
    *y = fz_defuzz(&f, out_centres, &hsum, sat);
    return st;
}

int assg_fuzzy_eval_info(const assg_fuzzy_rulebase_t *rb, const assg_real_t *out_centres,
                         assg_real_t x1, assg_real_t x2, assg_real_t *y,
                         assg_fuzzy_info_t *info, assg_sat_t *sat)
{
    fz_fired_t f;
    unsigned k;
    int st;
    if (info == NULL) {
        return ASSG_ERR_NULL;
    }
    st = fz_check_args(rb, out_centres, y, sat);
    if (st != ASSG_OK) {
        if (st == ASSG_ERR_CONFIG) {
            *y = ASSG_R(0.0);
        }
        return st;
    }
    st = fz_sanitise(&x1, &x2);
    if (fz_fire(rb, x1, x2, &f) != ASSG_OK) {
        *y = ASSG_R(0.0);
        return ASSG_ERR_CONFIG;
    }
    *y = fz_defuzz(&f, out_centres, &info->height_sum, sat);
    for (k = 0; k < ASSG_FUZZY_FIRED_MAX; k++) {
        info->i1[k] = (uint8_t)(f.p1.lo + (k >> 1));
        info->i2[k] = (uint8_t)(f.p2.lo + (k & 1u));
        info->term[k] = (uint8_t)f.t[k];
        info->w[k] = f.w[k];
    }
    info->mu1[0] = f.p1.mu_lo;
    info->mu1[1] = f.p1.mu_hi;
    info->mu2[0] = f.p2.mu_lo;
    info->mu2[1] = f.p2.mu_hi;
    return st;
}
