/*
 * GM(1,1) of gm11.h, float build: the fit (eqs. 25-29) in two passes over
 * the ring, relative to its oldest sample, and the prediction (eqs. 30-31)
 * without b/a.  The notation is in gm11_internal.h; the public functions,
 * their argument checks and the window are in gm11_common.c; the math and
 * the error bounds in docs/gm11.md and docs/notes/gm11_numerics.md.
 */
#include <float.h>
#include "gm11_internal.h"

#if ASSG_FIXED
#error "gm11_float.c is the GM(1,1) of the float build only: the build compiles it instead of the other one (gm11_internal.h)"
#endif

#define GM11_SXX_MIN 1e-30f   /* Sxx below this (data level and range < ~1e-15) is singular */
#define GM11_T_MAX   88.0f    /* largest growth exponent: e^88 < FLT_MAX */

/* model fallback after SINGULAR / RANGE: hold x(n); a = 0, b = x'(n) */
static int gm11__hold(assg_gm11_t *g, float xn, float m0, float L, int status)
{
    g->a = 0.0f;
    g->c = L + (xn - m0);
    g->base = xn;
    g->x1s = 0.0f;
    g->m0 = xn;
    g->model = (uint8_t)ASSG_GM11_MODEL_HOLD;
    return status;
}

/* the running sums of the float fit's two passes (assg__gm11_fit) */
typedef struct {
    float E;                    /* E(k), the AGO of e (eq. 25) */
    float se, sz, lo;           /* pass 1: sum e, sum Ze, the window minimum */
    float u, lp, ebar, zbar;    /* pass 2: u(k) = k - (n + 2)/2, L', the means */
    float sxy, sxx;             /* pass 2: the centred cross products (eq. 28) */
} gm11_fsum_t;

/* pass 1 over one contiguous piece [p, end) of the ring: the minimum and the sums of e and Ze */
GM11_INLINE void gm11__fpass1(const float *p, const float *end, float x1, gm11_fsum_t *s)
{
    float E = s->E, se = s->se, sz = s->sz, lo = s->lo;
    for (; p != end; p++) {
        const float x = *p;
        const float e = x - x1;
        lo = (x < lo) ? x : lo;
        sz += E + 0.5f * e;                                  /* eq. 26: Ze(k) = E(k-1) + e(k)/2 */
        E += e;                                              /* eq. 25 */
        se += e;
    }
    s->E = E;
    s->se = se;
    s->sz = sz;
    s->lo = lo;
}

/* pass 2 over one piece: w = z' - zbar' = u L' + (Ze - Zebar), v = x' - xbar' = e - ebar */
GM11_INLINE void gm11__fpass2(const float *p, const float *end, float x1, gm11_fsum_t *s)
{
    float E = s->E, u = s->u, sxy = s->sxy, sxx = s->sxx;
    const float lp = s->lp, ebar = s->ebar, zbar = s->zbar;
    for (; p != end; p++) {
        const float e = *p - x1;
        const float w = u * lp + ((E + 0.5f * e) - zbar);
        const float v = e - ebar;
        E += e;
        sxy += w * v;
        sxx += w * w;
        u += 1.0f;
    }
    s->E = E;
    s->u = u;
    s->sxy = sxy;
    s->sxx = sxx;
}

/*
 * The fit (eqs. 25-29) in two passes over the ring, relative to the oldest
 * sample: e(k) = x(k) - x(1), so x'(k) = L' + e(k) with L' = L + x(1) - m0
 * (= x'(1)), and z'(k) = (k - 1/2) L' + Ze(k), Ze(k) = E(k-1) + e(k)/2 with
 * E the AGO of e (eqs. 25-26).  Pass 1 takes the minimum and the means,
 * pass 2 the centred cross products of eq. 28 with
 * z' - zbar' = u L' + (Ze - Zebar), u(k) = k - (n + 2)/2, and
 * x' - xbar' = e - ebar; then
 * c - L = ebar + (x(1) - m0) + a (N L' / 2 + Zebar) (docs/gm11.md).
 */
int assg__gm11_fit(assg_gm11_t *g)
{
    const unsigned n = g->n;
    const unsigned pos = g->pos;
    const float N = (float)(n - 1u);
    const float *const buf = g->buf;
    const float x1 = buf[pos];                               /* eq. 24: x(1), the oldest sample */
    const float xn = buf[(pos == 0u) ? n - 1u : pos - 1u];   /* x(n), the newest */
    float L, lo, sxy, sxx, a, cml;
    gm11_fsum_t s;
    s.E = 0.0f;                                              /* E(1) = e(1) = 0 */
    s.se = 0.0f;
    s.sz = 0.0f;
    s.lo = x1;
    s.u = 0.0f;                                              /* pass 2's fields, set after pass 1 */
    s.lp = 0.0f;
    s.ebar = 0.0f;
    s.zbar = 0.0f;
    s.sxy = 0.0f;
    s.sxx = 0.0f;
    gm11__fpass1(buf + pos + 1u, buf + n, x1, &s);           /* x(2) .. the end of the ring */
    gm11__fpass1(buf, buf + pos, x1, &s);                    /* then the start of the ring .. x(n) */
    lo = s.lo;
    if (g->shift == (uint8_t)ASSG_GM11_SHIFT_NONE) {
        if (!(lo > 0.0f)) {
            return gm11__hold(g, xn, lo, lo, ASSG_ERR_RANGE);
        }
        L = lo;
    } else {
        L = g->level;
    }
    s.lp = L + (x1 - lo);                                    /* L' = x'(1) */
    s.ebar = s.se / N;
    s.zbar = s.sz / N;
    s.E = 0.0f;
    s.u = 1.0f - 0.5f * (float)n;                            /* u(2) = 2 - (n + 2)/2 */
    gm11__fpass2(buf + pos + 1u, buf + n, x1, &s);
    gm11__fpass2(buf, buf + pos, x1, &s);
    sxy = s.sxy;
    sxx = s.sxx;
    if (!isfinite(sxx) || !isfinite(sxy)) {
        assg__sat_hit(&g->sat);
        return gm11__hold(g, xn, lo, L, ASSG_ERR_RANGE);
    }
    if (!(sxx >= GM11_SXX_MIN)) {
        return gm11__hold(g, xn, lo, L, ASSG_ERR_SINGULAR);
    }
    a = -sxy / sxx;                                          /* eqs. 28-29 */
    if (a > 2.0f || a < -2.0f) {                             /* |a| < 2 for x' > 0: rounding only */
        assg__sat_hit(&g->sat);
        a = (a > 0.0f) ? 2.0f : -2.0f;
    }
    cml = (s.ebar + (x1 - lo)) + a * (0.5f * N * s.lp + s.zbar);   /* c - L, c = b - a x'(1) (eqs. 28, 30) */
    if (!isfinite(cml)) {
        assg__sat_hit(&g->sat);
        return gm11__hold(g, xn, lo, L, ASSG_ERR_RANGE);
    }
    g->a = a;
    g->c = L + cml;
    g->base = lo + cml;
    g->x1s = s.lp;
    g->m0 = lo;
    g->model = (uint8_t)ASSG_GM11_MODEL_FIT;
    return ASSG_OK;
}

/* s = sinhc(a/2) - 1 = y/3! + y^2/5! + ..., y = (a/2)^2 <= 1, to y^6/13!: what the predictions of one fit share */
static float gm11__fsinhc1(float a)
{
    const float y = 0.25f * a * a;
    if (y < 0x1p-14f) {                                      /* |a| < 2^-6: the rest < y^3/7! < 2^-54 */
        return y * (1.0f / 6.0f + y * (1.0f / 120.0f));
    }
    return y * (1.0f / 6.0f + y * (1.0f / 120.0f + y * (1.0f / 5040.0f + y * (1.0f / 362880.0f +
           y * (1.0f / 39916800.0f + y * (1.0f / 6227020800.0f))))));
}

/*
 * e^t - 1 (eqs. 30-31): for |t| <= 1/4 the series to t^8/8! (the terms left
 * out sum to less than 4.4e-11 |t|, 1/1000 of a float rounding), which is
 * every prediction of a slowly changing window (|a| (n + delta) small);
 * expm1f beyond.
 */
static float gm11__fexpm1(float t)
{
    if (t > 0.25f || t < -0.25f) {
        return expm1f(t);
    }
    return t * (1.0f + t * (1.0f / 2.0f + t * (1.0f / 6.0f + t * (1.0f / 24.0f + t * (1.0f / 120.0f +
           t * (1.0f / 720.0f + t * (1.0f / 5040.0f + t * (1.0f / 40320.0f))))))));
}

/* the prediction for one delta from s = sinhc(a/2) - 1 */
static int gm11__fpred(const assg_gm11_t *g, float s, assg_real_t delta, assg_real_t *out)
{
    const float mh = (float)g->n - 1.5f + delta;        /* m - 1/2 */
    float t = -g->a * mh, E, gg, o;
    int hit = 0;
    if (t > GM11_T_MAX) {
        hit = 1;
        t = GM11_T_MAX;
    }
    E = gm11__fexpm1(t);                                     /* eqs. 30-31 */
    gg = E + s + E * s;                                      /* g = phi(a) e^(-a m) - 1 */
    o = g->base + g->c * gg;                                 /* m0 + (P - L) */
    if (!isfinite(o)) {
        hit = 1;
        o = (o < 0.0f) ? -FLT_MAX : FLT_MAX;
    }
    *out = o;
    return hit ? ASSG_ERR_RANGE : ASSG_OK;
}

int assg__gm11_predict(const assg_gm11_t *g, assg_real_t delta, assg_real_t *out)
{
    return gm11__fpred(g, gm11__fsinhc1(g->a), delta, out);
}

int assg__gm11_predict2(const assg_gm11_t *g, assg_real_t d1, assg_real_t d2, assg_real_t *o1, assg_real_t *o2)
{
    const float s = gm11__fsinhc1(g->a);
    const int st1 = gm11__fpred(g, s, d1, o1);
    const int st2 = gm11__fpred(g, s, d2, o2);
    return (st1 != ASSG_OK) ? st1 : st2;
}

void assg__gm11_get_ab(const assg_gm11_t *g, float *a, float *b)
{
    *a = g->a;
    *b = g->c + g->a * g->x1s;                               /* b = c + a x'(1) */
}
