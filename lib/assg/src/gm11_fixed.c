/*
 * GM(1,1) of gm11.h, fixed-point build (ASSG_FIXED): the fit (eqs. 25-29)
 * in exact integers and the prediction (eqs. 30-31) in Q formats.  The
 * notation is in gm11_internal.h; the public functions, their argument
 * checks and the window are in gm11_common.c; the math and the error bounds
 * in docs/gm11.md and docs/notes/gm11_numerics.md.
 *
 * Formats (raw = the integer of a Q16.16 value):
 *   samples, m0, L               Q16.16 int32 (raw)
 *   e = x - x(1), AGO E, P, G, H uint32 words, read as int32, when the window's range is < 2^19
 *   sum P^2                      uint64 (< 2^52) in that case
 *   Spq, Spp                     raw^2, exact: int64 and 96 bits in that case (< 2^62, < 2^83)
 *   d = x - m0, D, P, the sums   otherwise int64, with the products and Spq, Spp in 128 bits
 *   a                            Q4.27 int32, |a| <= 2 (one 64-bit division)
 *   x'(1), L, L' = L + x(1) - m0  raw (L' in uint32)
 *   c, base = m0 + c - L         Q32.32 in int64 (raw * 2^16: 16 guard bits, so
 *                                that e^(-a m) does not amplify their rounding)
 *   t, E, s, g                   Q31.32 in int64 (prediction)
 */
#include "gm11_internal.h"

#if !ASSG_FIXED
#error "gm11_fixed.c is the GM(1,1) of the fixed-point build only: the build compiles it instead of the other one (gm11_internal.h)"
#endif

#define GM11_ONE_Q32   ((int64_t)1 << 32)
#define GM11_Q32(x)    ((int64_t)((x) * 4294967296.0 + 0.5))   /* x > 0 */
#define GM11_T_MAX     ((int64_t)16 << 32)                     /* largest growth exponent */
#define GM11_T_MIN     (-((int64_t)32 << 32))                  /* e^-32 < 2^-46: expm1 = -1 */
#define GM11_A_LIM     ((int64_t)1 << 28)                      /* |a| <= 2 (Q4.27) */
#define GM11_LN2_Q56   ((int64_t)49946518145322874)            /* ln 2 * 2^56 */
#define GM11_INVLN2_Q24 ((int64_t)24204406)                    /* 2^24 / ln 2 */
#define GM11_LN2H_Q32  ((int64_t)1488522236)                   /* ln 2 / 2 * 2^32 */
#define GM11_XF        16u                                     /* guard bits of c and base */
/* -2^b <= x < 2^b, as one unsigned comparison */
#define GM11_IN(x, b)  (((uint64_t)(x) + ((uint64_t)1 << (b))) < ((uint64_t)1 << ((b) + 1u)))

/*
 * floor(x / 2^s), 0 <= s <= 63, for every int64 x.  No negative value is
 * shifted (so nothing implementation-defined); gcc, clang and
 * arm-none-eabi-gcc compile the idiom to one arithmetic shift.
 */
static inline int64_t gm11__sra(int64_t x, unsigned s)
{
    return (x >= 0) ? (x >> s) : ~(~x >> s);
}

/* round(x / 2^s), ties up, for 1 <= s <= 62 and x < 2^63 - 2^(s-1) */
static inline int64_t gm11__rshr(int64_t x, unsigned s)
{
    return gm11__sra(x + ((int64_t)1 << (s - 1u)), s);
}

/* number of significant bits of x (0 for 0) */
static inline unsigned gm11__bitlen(uint64_t x)
{
#if defined(__GNUC__) && !defined(ASSG_GM11_PORTABLE_CLZ)
    return (x == 0u) ? 0u : 64u - (unsigned)__builtin_clzll(x);
#else
    unsigned b = 0u;
    if ((x >> 32) != 0u) {
        b += 32u;
        x >>= 32;
    }
    if ((x >> 16) != 0u) {
        b += 16u;
        x >>= 16;
    }
    if ((x >> 8) != 0u) {
        b += 8u;
        x >>= 8;
    }
    if ((x >> 4) != 0u) {
        b += 4u;
        x >>= 4;
    }
    if ((x >> 2) != 0u) {
        b += 2u;
        x >>= 2;
    }
    if ((x >> 1) != 0u) {
        b += 1u;
        x >>= 1;
    }
    return b + (unsigned)x;
#endif
}

/*
 * round(x / dv) for 1 <= dv <= 255, ties away from zero, by long division in
 * 32-bit steps (no 64-bit division): two steps for |x| < 2^55, else three.
 */
static int64_t gm11__div_small(int64_t x, uint32_t dv)
{
    const uint64_t ux = ((x < 0) ? (uint64_t)0 - (uint64_t)x : (uint64_t)x) + (dv >> 1);
    uint64_t q;
    uint32_t h, r, m;
    if ((ux >> 55) == 0u) {
        h = (uint32_t)(ux >> 24);                            /* < 2^31 */
        r = h % dv;
        m = (r << 24) | (uint32_t)(ux & 0xFFFFFFu);          /* < dv 2^24 <= 2^32 */
        q = ((uint64_t)(h / dv) << 24) + m / dv;
    } else {
        h = (uint32_t)(ux >> 32);
        r = h % dv;
        m = (r << 16) | (uint32_t)((ux >> 16) & 0xFFFFu);   /* < dv 2^16 */
        q = (uint64_t)(h / dv) << 32;
        q += (uint64_t)(m / dv) << 16;
        r = m % dv;
        m = (r << 16) | (uint32_t)(ux & 0xFFFFu);
        q += m / dv;
    }
    return (x < 0) ? -(int64_t)q : (int64_t)q;
}

/* round(q a / 2^11) for |q| < 2^42, |a| <= 2^28: raw * Q4.27 -> Q.32 (< 2^60); two products */
static int64_t gm11__mul_coef_x(int64_t q, int32_t a)
{
    const int64_t hi = gm11__sra(q, 32u);                    /* |hi| <= 2^10 */
    const int64_t lo = q - hi * ((int64_t)1 << 32);          /* 0 <= lo < 2^32 */
    return hi * a * ((int64_t)1 << 21) + gm11__rshr(lo * a, 11u);
}

/*
 * round(c g / 2^32) (Q.32 * Q.32 -> Q.32) for |c| < 2^50, |g| < 2^57; a
 * result beyond 2^61 is clamped and flagged.  |g| < 1/2 and |c| < 2^46
 * (the usual case) take two products and one rounding, otherwise four
 * 32 x 32 products of the magnitudes.
 */
static int64_t gm11__mul_cg(int64_t c, int64_t g, int *hit)
{
    if (GM11_IN(g, 31u) && GM11_IN(c, 46u)) {
        /* c = ch 2^32 + cl, 0 <= cl < 2^32: c g / 2^32 = ch g + cl g / 2^32, one rounding */
        const int32_t ch = (int32_t)gm11__sra(c, 32u);      /* |ch| < 2^14 */
        const uint32_t cl = (uint32_t)((uint64_t)c & 0xFFFFFFFFu);
        const int32_t g32 = (int32_t)g;                      /* |g| < 2^31 */
        const uint64_t p = (uint64_t)cl * (uint32_t)((g32 < 0) ? 0u - (uint32_t)g32 : (uint32_t)g32); /* < 2^63 */
        return (int64_t)ch * g32 + gm11__rshr((g32 < 0) ? -(int64_t)p : (int64_t)p, 32u);
    } else {
        const uint64_t uc = (c < 0) ? (uint64_t)0 - (uint64_t)c : (uint64_t)c;
        const uint64_t ug = (g < 0) ? (uint64_t)0 - (uint64_t)g : (uint64_t)g;
        const uint64_t c1 = uc >> 32, c0 = uc & 0xFFFFFFFFu;
        const uint64_t g1 = ug >> 32, g0 = ug & 0xFFFFFFFFu;
        const uint64_t hh = c1 * g1;
        uint64_t p = (uint64_t)1 << 61;
        if (hh < ((uint64_t)1 << 29)) {
            p = (hh << 32) + c1 * g0 + c0 * g1 + ((c0 * g0 + ((uint64_t)1 << 31)) >> 32);
        }
        if (p >= ((uint64_t)1 << 61)) {
            *hit = 1;
            p = (uint64_t)1 << 61;
        }
        return ((c < 0) != (g < 0)) ? -(int64_t)p : (int64_t)p;
    }
}

/* round(x / 2^s) of a product in 32-bit words, ties up, 1 <= s <= 32, result < 2^31 in magnitude */
static inline int32_t gm11__rnd32(int64_t x, unsigned s)
{
    return (int32_t)gm11__sra(x + ((int64_t)1 << (s - 1u)), s);
}

/* Q.31 constant (0 <= x < 1) */
#define GM11_Q31(x)    ((int32_t)((x) * 2147483648.0 + 0.5))

/*
 * e^t - 1, t and result Q31.32.  Range and scaling: t > 16 is clamped to 16
 * (*hit = 1), t < -32 returns -1 (error < 2^-46).  t = k ln2 + r with
 * k = round(t / ln2) from a multiply by 1/ln2 (|r| <= ln2/2 + 2^-20 < 0.3467)
 * and k ln2 taken from ln2 in Q.56 (error <= 2^-33 + |k| 2^-57); then r fits
 * an int32 in Q.32 (|r| 2^32 < 1.49e9 < 2^31) and
 *   e^r - 1 = r + r^2 q(r),  q = 1/2! + r/3! + ... + r^7/9!
 * (to r^2/4! when |r| < 2^-6, to r^3/5! when |r| < 2^-4: truncation < 2^-36)
 * runs on 32 x 32 -> 64 products (SMULL/SMMULR on the Cortex-M4): q in Q.31
 * (0.42 < q < 0.60), each Horner step round(r q / 2^32) + c_j, r^2 in Q.32
 * (< 0.121), em = r + round(r^2 q / 2^31) in Q.32.  Error of em: each Horner
 * step rounds by <= 2^-32 (product) + 2^-32 (coefficient), damped by |r| < 0.35,
 * so |dq| <= 1.54 2^-31; then |d em| <= 0.6 2^-33 (r^2) + 0.121 |dq| + 2^-33
 * (rounding) + 2^-36 (truncation) < 1.25 2^-32.  The reduction adds at most
 * e^r 2^-33 < 0.71 2^-32 before scaling.  Then 2^k (e^r - 1) + (2^k - 1)
 * exactly (int64).  Absolute error <= 2^-32 2^(k+1) for k >= 0 and <= 2^-31
 * for k < 0 (the shift rounds by 2^-33, ONE >> nk truncates by < 2^-32).
 * No division.
 */
static int64_t gm11__expm1_q32(int64_t t, int *hit)
{
    int64_t k = 0, em;
    int32_t r, q, r2;
    if (t > GM11_T_MAX) {
        *hit = 1;
        t = GM11_T_MAX;
    }
    if (t < GM11_T_MIN) {
        return -GM11_ONE_Q32;
    }
    if (t > GM11_LN2H_Q32 || t < -GM11_LN2H_Q32) {
        k = gm11__rshr(t * GM11_INVLN2_Q24, 56u);          /* |t| <= 2^37 */
        t -= gm11__rshr(k * GM11_LN2_Q56, 24u);             /* |k| <= 47 */
    }
    r = (int32_t)t;                                          /* |r| < 2^30.5 (above) */
    if (GM11_IN(r, 26u)) {                                           /* |r| < 2^-6 */
        q = GM11_Q31(1.0 / 24.0);
        q = GM11_Q31(1.0 / 6.0) + gm11__rnd32((int64_t)r * q, 32u);
        q = GM11_Q31(1.0 / 2.0) + gm11__rnd32((int64_t)r * q, 32u);
    } else if (GM11_IN(r, 28u)) {                                    /* |r| < 2^-4 */
        q = GM11_Q31(1.0 / 120.0);
        q = GM11_Q31(1.0 / 24.0) + gm11__rnd32((int64_t)r * q, 32u);
        q = GM11_Q31(1.0 / 6.0) + gm11__rnd32((int64_t)r * q, 32u);
        q = GM11_Q31(1.0 / 2.0) + gm11__rnd32((int64_t)r * q, 32u);
    } else {
        q = GM11_Q31(1.0 / 362880.0);
        q = GM11_Q31(1.0 / 40320.0) + gm11__rnd32((int64_t)r * q, 32u);
        q = GM11_Q31(1.0 / 5040.0) + gm11__rnd32((int64_t)r * q, 32u);
        q = GM11_Q31(1.0 / 720.0) + gm11__rnd32((int64_t)r * q, 32u);
        q = GM11_Q31(1.0 / 120.0) + gm11__rnd32((int64_t)r * q, 32u);
        q = GM11_Q31(1.0 / 24.0) + gm11__rnd32((int64_t)r * q, 32u);
        q = GM11_Q31(1.0 / 6.0) + gm11__rnd32((int64_t)r * q, 32u);
        q = GM11_Q31(1.0 / 2.0) + gm11__rnd32((int64_t)r * q, 32u);
    }
    r2 = gm11__rnd32((int64_t)r * r, 32u);                   /* r^2, Q.32, < 2^29 */
    em = (int64_t)r + gm11__rnd32((int64_t)r2 * q, 31u);     /* |.| < 2^31 */
    if (k > 0) {
        const int64_t p2 = (int64_t)1 << k;                  /* k <= 24 */
        em = em * p2 + (p2 - 1) * GM11_ONE_Q32;
    } else if (k < 0) {
        const unsigned nk = (unsigned)(-k);                  /* <= 47 */
        em = gm11__rshr(em, nk) + (GM11_ONE_Q32 >> nk) - GM11_ONE_Q32;
    }
    return em;
}

/*
 * Signed 128-bit integers in two's complement, as two 64-bit halves: the
 * exact sums of the fit (|.| < 2^83).  Addition, subtraction and the products
 * are exact modulo 2^128, so they are exact for every value in range.
 */
typedef struct {
    uint64_t lo;
    uint64_t hi;
} gm11_w_t;

static inline gm11_w_t gm11__w(int64_t x)
{
    gm11_w_t r;
    r.lo = (uint64_t)x;
    r.hi = (x < 0) ? ~(uint64_t)0 : 0u;
    return r;
}

static inline gm11_w_t gm11__wadd(gm11_w_t a, gm11_w_t b)
{
    gm11_w_t r;
    r.lo = a.lo + b.lo;
    r.hi = a.hi + b.hi + (uint64_t)(r.lo < a.lo);
    return r;
}

static inline gm11_w_t gm11__wsub(gm11_w_t a, gm11_w_t b)
{
    gm11_w_t r;
    r.lo = a.lo - b.lo;
    r.hi = a.hi - b.hi - (uint64_t)(a.lo < b.lo);
    return r;
}

/* x y, exact, for every int64 x, y: four 32 x 32 -> 64 products, then the signed correction of the high half */
static gm11_w_t gm11__wmul(int64_t x, int64_t y)
{
    const uint64_t ux = (uint64_t)x, uy = (uint64_t)y;
    const uint64_t x0 = ux & 0xFFFFFFFFu, x1 = ux >> 32, y0 = uy & 0xFFFFFFFFu, y1 = uy >> 32;
    const uint64_t p00 = x0 * y0;
    const uint64_t p10 = x1 * y0 + (p00 >> 32);              /* < 2^64 */
    const uint64_t p01 = x0 * y1 + (p10 & 0xFFFFFFFFu);      /* < 2^64 */
    gm11_w_t r;
    r.lo = (p01 << 32) | (p00 & 0xFFFFFFFFu);
    r.hi = x1 * y1 + (p10 >> 32) + (p01 >> 32);
    if (x < 0) {
        r.hi -= uy;
    }
    if (y < 0) {
        r.hi -= ux;
    }
    return r;
}

/* w m for 0 <= m < 2^32 (exact modulo 2^128) */
static inline gm11_w_t gm11__wmul_u(gm11_w_t w, uint32_t m)
{
    const uint64_t l0 = (w.lo & 0xFFFFFFFFu) * m;
    const uint64_t l1 = (w.lo >> 32) * m + (l0 >> 32);       /* < 2^64 */
    gm11_w_t r;
    r.lo = (l1 << 32) | (l0 & 0xFFFFFFFFu);
    r.hi = w.hi * m + (l1 >> 32);
    return r;
}

/* x y for |y| < 2^31, exact: two 32 x 32 -> 64 products of the magnitudes (|x y| < 2^95) */
static gm11_w_t gm11__wmul32(int64_t x, int32_t y)
{
    const uint64_t ux = (x < 0) ? (uint64_t)0 - (uint64_t)x : (uint64_t)x;
    const uint32_t uy = (y < 0) ? 0u - (uint32_t)y : (uint32_t)y;
    const uint64_t p0 = (ux & 0xFFFFFFFFu) * uy;
    const uint64_t p1 = (ux >> 32) * uy + (p0 >> 32);       /* < 2^64 */
    gm11_w_t r;
    r.lo = (p1 << 32) | (p0 & 0xFFFFFFFFu);
    r.hi = p1 >> 32;
    return ((x < 0) != (y < 0)) ? gm11__wsub(gm11__w(0), r) : r;
}

/* model fallback after SINGULAR / RANGE: hold x(n); a = 0, b = x'(n) */
static int gm11__hold(assg_gm11_t *g, int32_t xn, int32_t m0, int64_t L, int status)
{
    g->a = 0;
    g->c = (L + ((int64_t)xn - m0)) * ((int64_t)1 << GM11_XF);
    g->x1 = 0;
    g->m0 = xn;
    g->model = (uint8_t)ASSG_GM11_MODEL_HOLD;
    return status;
}

/*
 * round(u 2^28 / v) for v < 2^32 and u <= v (so the quotient is <= 2^28):
 * a 64 / 32 division by two 32 / 16 digit steps (Hacker's Delight, divlu),
 * with 32-bit UDIV only.
 */
static uint32_t gm11__div_q28(uint64_t u, uint64_t v)
{
    uint64_t num, nn;
    unsigned sh;
    uint32_t vn, vn1, vn0, un32, un10, un1, un0, q1, rhat, q0, un21;
    if (v == 0u) {
        return (uint32_t)GM11_A_LIM;                         /* unreachable: v = Spp / 2^s >= 1 */
    }
    num = (u << 28) + (v >> 1);                              /* < 2^62 */
    sh = 32u - gm11__bitlen(v);                              /* normalise v to [2^31, 2^32) */
    vn = (uint32_t)v << sh;
    vn1 = vn >> 16;
    vn0 = vn & 0xFFFFu;
    nn = num << sh;                                          /* < 2^32 vn: the quotient fits 32 bits */
    un32 = (uint32_t)(nn >> 32);
    un10 = (uint32_t)nn;
    un1 = un10 >> 16;
    un0 = un10 & 0xFFFFu;
    q1 = un32 / vn1;
    rhat = un32 - q1 * vn1;
    while (q1 >= 65536u || q1 * vn0 > ((rhat << 16) | un1)) {
        q1--;
        rhat += vn1;
        if (rhat >= 65536u) {
            break;
        }
    }
    un21 = (un32 << 16) + un1 - q1 * vn;                     /* modulo 2^32: the remainder < vn */
    q0 = un21 / vn1;
    rhat = un21 - q0 * vn1;
    while (q0 >= 65536u || q0 * vn0 > ((rhat << 16) | un0)) {
        q0--;
        rhat += vn1;
        if (rhat >= 65536u) {
            break;
        }
    }
    return (q1 << 16) + q0;
}

/* |w| / 2^s, truncated, for 0 <= s < 128 and a result < 2^64 */
static uint64_t gm11__wabs_shr(gm11_w_t w, unsigned s)
{
    if ((w.hi >> 63) != 0u) {
        w = gm11__wsub(gm11__w(0), w);
    }
    if (s >= 64u) {
        return w.hi >> (s - 64u);
    }
    return (s == 0u) ? w.lo : (w.lo >> s) | (w.hi << (64u - s));
}

#if defined(__GNUC__)
#define GM11_NOINLINE __attribute__((noinline))
#else
#define GM11_NOINLINE
#endif

/* sum u(k)^2 over the rows k = 2..n, u(k) = 2k - n - 2: N (N^2 - 1) / 3, N = n - 1 (<= 1120; a 32-bit division) */
static inline int32_t gm11__suu(unsigned n)
{
    const uint32_t N = n - 1u;
    return (int32_t)((N * (N * N - 1u)) / 3u);
}

/* the int32 whose two's complement is v (no implementation-defined conversion; compiles to nothing) */
static inline int32_t gm11__s32(uint32_t v)
{
    return ((v >> 31) != 0u) ? -(int32_t)(~v) - 1 : (int32_t)v;
}

/* ud = Spp / 2^s and un = |Spq| / 2^s (truncated), s such that ud has 32 significant bits (s = 0 if it has fewer) */
typedef struct {
    uint64_t un, ud;
    int neg;                    /* Spq < 0 */
    int64_t sd;                 /* sum_{k>=2} d(k), d = x - m0 */
    int64_t q;                  /* 2N (zbar' - x'(1)), > 0, < 2^42 */
} gm11_ratio_t;

/*
 * Spq and Spp of windows whose range is 2^19 or more (8 mm of travel within
 * one window: a loop gone unstable, or any data a caller gives): the deviation form with
 * d(k) = x(k) - m0 < 2^32, D its AGO (eq. 25), P(k) = D(k-1) + D(k) = 2 Zd(k)
 * (eq. 26), u(k) = 2k - n - 2 (sum 0), every product exact in 128 bits:
 *   Spq = N sum P d - sum P sum d + L N sum u d
 *   Spp = N sum P^2 - (sum P)^2 + L (2 N sum u P + L N sum u^2)
 * with sum d < 2^36, sum P < 2^42, |sum u d| < 2^40, |sum u P| < 2^46.
 * 0, or 1 if Spp <= 0 (unreachable).
 */
static GM11_NOINLINE int gm11__cross_wide(const assg_gm11_t *g, int32_t m0, int32_t L, gm11_ratio_t *r)
{
    const unsigned n = g->n;
    const int64_t N = (int64_t)n - 1;
    const int32_t *const buf = g->buf;
    const int32_t *const end = buf + n;
    const int32_t *p = buf + g->pos;
    const int64_t d1 = (int64_t)*p - m0;
    int64_t Dp = d1, sd = 0, sP = 0, sud = 0, suP = 0, u = 2 - (int64_t)n;   /* u(2) */
    gm11_w_t sPd = gm11__w(0), sPP = gm11__w(0), spq, spp;
    unsigned k, s;
    for (k = 2u; k <= n; k++) {
        int64_t d, D, P;
        if (++p == end) {
            p = buf;
        }
        d = (int64_t)*p - m0;                                /* 0 <= d < 2^32 */
        D = Dp + d;                                          /* eq. 25, < 2^36 */
        P = Dp + D;                                          /* eq. 26, < 2^37 */
        sd += d;
        sP += P;
        sPd = gm11__wadd(sPd, gm11__wmul(P, d));
        sPP = gm11__wadd(sPP, gm11__wmul(P, P));
        sud += u * d;
        suP += u * P;
        u += 2;
        Dp = D;
    }
    spq = gm11__wadd(gm11__wsub(gm11__wmul_u(sPd, (uint32_t)N), gm11__wmul(sP, sd)), gm11__wmul32(N * sud, L));
    spp = gm11__wadd(gm11__wsub(gm11__wmul_u(sPP, (uint32_t)N), gm11__wmul(sP, sP)),
                     gm11__wmul32(N * (2 * suP + (int64_t)L * gm11__suu(n)), L));
    if ((spp.hi >> 63) != 0u || (spp.hi == 0u && spp.lo == 0u)) {
        return 1;
    }
    k = (spp.hi != 0u) ? 64u + gm11__bitlen(spp.hi) : gm11__bitlen(spp.lo);
    s = (k > 32u) ? k - 32u : 0u;
    r->neg = ((spq.hi >> 63) != 0u);
    r->ud = gm11__wabs_shr(spp, s);
    r->un = gm11__wabs_shr(spq, s);
    r->sd = sd;
    r->q = sP + N * N * L - 2 * N * d1;
    return 0;
}

/* the accumulators of the one pass (assg__gm11_fit) */
typedef struct {
    uint32_t E, G, H;           /* E(k), G = sum E, H = sum G, in 32-bit words (modulo 2^32) */
    uint64_t spp;               /* sum P(k)^2, modulo 2^64 */
    int32_t lo, hi;             /* window minimum and maximum */
} gm11_pass_t;

/* one contiguous piece [p, end) of the ring (the pass runs over two of them) */
GM11_INLINE void gm11__pass(const int32_t *p, const int32_t *end, uint32_t x1, gm11_pass_t *s)
{
    uint32_t E = s->E, G = s->G, H = s->H;
    uint64_t spp = s->spp;
    int32_t lo = s->lo, hi = s->hi;
    for (; p != end; p++) {
        const int32_t x = *p;
        const uint32_t e = (uint32_t)x - x1;                 /* modulo 2^32 */
        const int32_t P = gm11__s32(2u * E + e);             /* eq. 26: 2 Ze(k) = E(k-1) + E(k) */
        lo = (x < lo) ? x : lo;
        hi = (x > hi) ? x : hi;
        E += e;                                              /* eq. 25 */
        G += E;
        H += G;
        spp += (uint64_t)((int64_t)P * P);                   /* each < 2^62: no overflow; the sum modulo 2^64 */
    }
    s->E = E;
    s->G = G;
    s->H = H;
    s->spp = spp;
    s->lo = lo;
    s->hi = hi;
}

/*
 * The fit (eqs. 25-29), exact.  Rows k = 2..n, N = n - 1; the shifted
 * series x'(k) = L + x(k) - m0 (eq. 24 with TO_LEVEL; L = m0 for NONE).
 * The fit depends only on x', and x' = L' + e(k) for any reference: one
 * pass over the ring takes e(k) = x(k) - x(1) (so e(1) = 0, L' = L + x(1) - m0)
 * and the minimum and maximum at the same time.  With E the AGO of e
 * (eq. 25), P(k) = E(k-1) + E(k) = 2 Ze(k) (eq. 26), u(k) = 2k - n - 2, the
 * pass accumulates only G = sum E(k), H = sum_k sum_{j<=k} E(j) and sum P^2,
 * and exact identities give (F = sum k E(k) = (n + 1) G - H)
 *   sum e = E(n),  sum P = 2G - E(n),  sum P e = E(n)^2  (P(k) e(k) = E(k)^2 - E(k-1)^2),
 *   sum u e = n E(n) - 2G,  sum u P = 4F - n E(n) - 2 (n + 1) G = 2 (n + 1) G - 4H - n E(n),
 * and the N-scaled centred cross products of eq. 28,
 *   Spq = N sum (2z' - mean)(x' - mean) = N E(n)^2 - sum P E(n) + L' N sum u e
 *       = sum u e (E(n) + N L')
 *   Spp = N sum (2z' - mean)^2 = N sum P^2 - (sum P)^2 + L' N (2 sum u P + L' sum u^2).
 * Range: if max - min < 2^19 (8 in Q16.16 units: the windows of every
 * tuned loop at its control rate), |e| < 2^19, |E| < 2^23, |G| < 2^26,
 * |H| < 2^30, |P| < 2^24, so the pass runs in 32-bit words (unsigned: the
 * wrapping is defined, and the words are read as int32 only after the range
 * check) with sum P^2 < 2^52 on SMLAL; |sum u e| < 2^26, so |Spq| < 2^62,
 * and Spp < 2^83 is formed in 96 bits.  Otherwise gm11__cross_wide
 * recomputes from the window.  |Spq| < Spp (|a| < 2) and
 * Spp >= L'^2 N sum u^2 > 0 (Popoviciu, docs/gm11.md).  a = -Sxy / Sxx =
 * -2 Spq / Spp: both are cut to the 32 significant bits of Spp (relative
 * error < 2^-31 each), then one 64 / 32 division.  Both ways give the same
 * integers (tests/unit/test_gm11.c checks them against a 128-bit reference).
 */
int assg__gm11_fit(assg_gm11_t *g)
{
    const unsigned n = g->n;
    const int64_t N = (int64_t)n - 1;
    const int32_t *const buf = g->buf;
    const unsigned pos = g->pos;
    const int32_t x1 = buf[pos];                             /* eq. 24: x(1), the oldest sample */
    const int32_t xn = buf[(pos == 0u) ? n - 1u : pos - 1u]; /* x(n), the newest */
    int32_t L, a;
    gm11_pass_t s;
    gm11_ratio_t r;
    s.E = 0u;                                                /* E(1) = e(1) = 0, so G, H and P(1) start at 0 */
    s.G = 0u;
    s.H = 0u;
    s.spp = 0u;
    s.lo = x1;
    s.hi = x1;
    gm11__pass(buf + pos + 1u, buf + n, (uint32_t)x1, &s);   /* x(2) .. the end of the ring */
    gm11__pass(buf, buf + pos, (uint32_t)x1, &s);            /* then the start of the ring .. x(n) */
    if (g->shift == (uint8_t)ASSG_GM11_SHIFT_NONE) {
        if (s.lo <= 0) {
            return gm11__hold(g, xn, s.lo, s.lo, ASSG_ERR_RANGE);
        }
        L = s.lo;
    } else {
        L = g->level;
    }
    if ((uint32_t)s.hi - (uint32_t)s.lo < ((uint32_t)1 << 19)) {
        const int32_t En = gm11__s32(s.E), G = gm11__s32(s.G), H = gm11__s32(s.H);
        const uint32_t Lp = (uint32_t)L + ((uint32_t)x1 - (uint32_t)s.lo);        /* L' = L + x(1) - m0 < 2^32 */
        const int32_t sP = 2 * G - En;                                              /* |.| < 2^27 */
        const int32_t sue = (int32_t)n * En - 2 * G;                                /* sum u e, |.| < 2^26 */
        const int64_t suP = 2 * (int64_t)(n + 1u) * G - 4 * (int64_t)H - (int64_t)n * En;   /* |.| < 2^32 */
        const int64_t Y = N * (2 * suP + (int64_t)Lp * gm11__suu(n));              /* |.| < 2^51 */
        const int64_t spq = (int64_t)sue * (En + N * (int64_t)Lp);                  /* eq. 28 */
        const int64_t C = (int64_t)((uint64_t)N * s.spp) - (int64_t)sP * sP;        /* 0 <= . < 2^56 */
        /* eq. 28: Spp = C + L' Y = M 2^32 + l, Y = Yh 2^32 + Yl */
        const int32_t Yh = (int32_t)gm11__sra(Y, 32u);
        const uint64_t t0 = (uint64_t)Lp * (uint32_t)((uint64_t)Y & 0xFFFFFFFFu) + ((uint64_t)C & 0xFFFFFFFFu);
        const int64_t M = (int64_t)Lp * Yh + (int64_t)(t0 >> 32) + gm11__sra(C, 32u);    /* < 2^51 */
        const uint32_t l = (uint32_t)t0;
        const uint64_t uq = (spq < 0) ? (uint64_t)0 - (uint64_t)spq : (uint64_t)spq;
        if (M < 0 || (M == 0 && l == 0u)) {
            /* unreachable: Spp >= L'^2 N sum u^2 > 0 */
            return gm11__hold(g, xn, s.lo, L, ASSG_ERR_SINGULAR);
        }
        if (M == 0) {
            r.ud = l;
            r.un = uq;
        } else {
            const unsigned sh = gm11__bitlen((uint64_t)M);   /* Spp has 32 + sh bits, 1 <= sh <= 51 */
            r.ud = (sh <= 32u) ? (((uint64_t)M << (32u - sh)) | ((uint64_t)l >> sh)) : ((uint64_t)M >> (sh - 32u));
            r.un = uq >> sh;
        }
        r.neg = (spq < 0);
        r.sd = En + N * ((int64_t)Lp - L);                   /* sum d = sum e + N (L' - L) */
        r.q = sP + N * N * (int64_t)Lp;                      /* sum P + N^2 L' - 2N e(1) */
    } else if (gm11__cross_wide(g, s.lo, L, &r) != 0) {
        /* unreachable: Spp >= L^2 N sum u^2 > 0 */
        return gm11__hold(g, xn, s.lo, L, ASSG_ERR_SINGULAR);
    }
    /* eq. 28: a = -2 Spq / Spp in Q4.27; |a| < 2 means un <= ud */
    if (r.un > r.ud) {                                       /* rounding only */
        assg__sat_hit(&g->sat);
        a = (int32_t)GM11_A_LIM;
    } else {
        a = (int32_t)gm11__div_q28(r.un, r.ud);              /* <= 2^28 */
    }
    a = r.neg ? a : -a;
    /* c - L = (2 sum d + a Q) / 2N, c = b - a x'(1) (eqs. 28, 30); c - L in Q.32 */
    g->c = (int64_t)L * ((int64_t)1 << GM11_XF) +
           gm11__div_small(r.sd * ((int64_t)2 << GM11_XF) + gm11__mul_coef_x(r.q, a), (uint32_t)(2 * N));
    g->a = a;
    g->x1 = x1;
    g->m0 = s.lo;
    g->model = (uint8_t)ASSG_GM11_MODEL_FIT;
    return ASSG_OK;
}

/* what the predictions of one fit share: base = m0 + c - L and s = sinhc(a/2) - 1 */
typedef struct {
    int64_t base;               /* Q.32 */
    uint32_t sv;                /* Q.32, < 0.1753 */
} gm11_pred_t;

GM11_INLINE void gm11__pred_prep(const assg_gm11_t *g, gm11_pred_t *p)
{
    const int32_t a = g->a;                                      /* |a| <= 2^28 */
    /* (a/2)^2 in Q.31, <= 2^31 (|a| <= 2): an unsigned word */
    const uint32_t y = (uint32_t)(((uint64_t)((int64_t)a * a) + ((uint64_t)1 << 24)) >> 25);
    uint32_t sv;
    /* base = m0 + c - L, the prediction for g = 0 (L = m0 for SHIFT_NONE) */
    p->base = g->c + ((g->shift == (uint8_t)ASSG_GM11_SHIFT_NONE) ? 0 :
                      ((int64_t)g->m0 - g->level) * ((int64_t)1 << GM11_XF));
    /*
     * s = sinhc(a/2) - 1 = y/3! + y^2/5! + ... in Q.32 (< 0.1753 < 2^30), Horner
     * on unsigned 32 x 32 -> 64 products (UMULL): sv_j = c_j + round(y sv / 2^31);
     * truncation < 2^-40, rounding <= 2^-33 per step (coefficient and product),
     * damped by y <= 1/(3! 2) per step: |ds| < 2^-31.
     */
    if (GM11_IN(a, 21u)) {                                       /* |a| < 2^-6: truncation < 2^-40 */
        sv = (uint32_t)GM11_Q32(1.0 / 6.0) + (uint32_t)(((uint64_t)y * 35791394u /* 2^32 / 5! */ + (1u << 30)) >> 31);
    } else {                                                     /* to (a/2)^12 / 13!: truncation < 2^-40 */
        sv = (uint32_t)GM11_Q32(1.0 / 6227020800.0);
        sv = (uint32_t)GM11_Q32(1.0 / 39916800.0) + (uint32_t)(((uint64_t)y * sv + (1u << 30)) >> 31);
        sv = (uint32_t)GM11_Q32(1.0 / 362880.0) + (uint32_t)(((uint64_t)y * sv + (1u << 30)) >> 31);
        sv = (uint32_t)GM11_Q32(1.0 / 5040.0) + (uint32_t)(((uint64_t)y * sv + (1u << 30)) >> 31);
        sv = (uint32_t)GM11_Q32(1.0 / 120.0) + (uint32_t)(((uint64_t)y * sv + (1u << 30)) >> 31);
        sv = (uint32_t)GM11_Q32(1.0 / 6.0) + (uint32_t)(((uint64_t)y * sv + (1u << 30)) >> 31);
    }
    sv = (uint32_t)(((uint64_t)y * sv + (1u << 30)) >> 31);     /* s = sinhc(a/2) - 1, Q.32, < 0.1753 */
    p->sv = sv;
}

/* the prediction for one delta (eqs. 30-31) from the shared part */
static int gm11__pred_eval(const assg_gm11_t *g, const gm11_pred_t *p, assg_real_t delta, assg_real_t *out)
{
    /* m - 1/2 = n + delta - 3/2, Q16.16, <= 46.5 * 2^16 < 2^22 */
    const int32_t mh = (int32_t)g->n * 65536 - 98304 + delta;
    const int64_t t = gm11__rshr((int64_t)(-g->a) * mh, 11u);    /* -a (m - 1/2): Q.43 -> Q.32, |.| < 2^50 */
    const uint32_t sv = p->sv;
    int hit = 0;
    int64_t E, eh, gq, o;
    uint32_t el;
    E = gm11__expm1_q32(t, &hit);                                /* eqs. 30-31 */
    eh = gm11__sra(E, 32u);                                      /* E = eh 2^32 + el, 0 <= el < 2^32, |eh| <= 2^24 */
    el = (uint32_t)((uint64_t)E & 0xFFFFFFFFu);
    /* g = E + s + E s: eh s (SMULL, < 2^54) + round(el s / 2^32) (UMULL) */
    gq = E + (int64_t)sv + (int64_t)(int32_t)eh * (int32_t)sv + (int64_t)(((uint64_t)el * sv + ((uint64_t)1 << 31)) >> 32);
    /* output = m0 + (P - L) = base + c g, Q.32 -> Q16.16 */
    o = gm11__rshr(p->base + gm11__mul_cg(g->c, gq, &hit), GM11_XF);
    if (o > INT32_MAX) {
        hit = 1;
        o = INT32_MAX;
    } else if (o < INT32_MIN) {
        hit = 1;
        o = INT32_MIN;
    }
    *out = (assg_real_t)o;
    return hit ? ASSG_ERR_RANGE : ASSG_OK;
}


int assg__gm11_predict(const assg_gm11_t *g, assg_real_t delta, assg_real_t *out)
{
    gm11_pred_t p;
    gm11__pred_prep(g, &p);
    return gm11__pred_eval(g, &p, delta, out);
}

int assg__gm11_predict2(const assg_gm11_t *g, assg_real_t d1, assg_real_t d2, assg_real_t *o1, assg_real_t *o2)
{
    gm11_pred_t p;
    int st1, st2;
    gm11__pred_prep(g, &p);
    st1 = gm11__pred_eval(g, &p, d1, o1);
    st2 = gm11__pred_eval(g, &p, d2, o2);
    return (st1 != ASSG_OK) ? st1 : st2;
}

void assg__gm11_get_ab(const assg_gm11_t *g, float *a, float *b)
{
    /* b = c + a x'(1), x'(1) = L + x(1) - m0 (= x(1) for SHIFT_NONE), Q.32 */
    const int64_t x1s = (g->shift == (uint8_t)ASSG_GM11_SHIFT_NONE) ? (int64_t)g->x1 :
                        (int64_t)g->level + ((int64_t)g->x1 - g->m0);
    const int64_t bq = g->c + gm11__mul_coef_x(x1s, g->a);
    *a = assg_c_to_float(g->a);
    *b = (float)bq * (1.0f / 4294967296.0f);
}
