/*
 * GM(1,1): configuration and state errors, the published vectors V1/V2
 * (tests/reference/README.md, with their sources), agreement with an independent long-double
 * textbook implementation (eqs. 25-31 with the normal equations and the b/a
 * form) on 1 kHz sinusoids, ramps and noisy data, the TO_LEVEL shift,
 * fallbacks and saturation.  Runs unchanged in the float and the fixed build.
 */
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <stdint.h>
#include <cmocka.h>
#include <float.h>
#include <math.h>
#include <string.h>
#include "assg/gm11.h"

/* The window oldest-first, rebuilt from the instance's ring (buf[pos..n-1], buf[0..pos-1]). */
static const assg_real_t *window_of(const assg_gm11_t *g)
{
    static assg_real_t w[ASSG_GM11_MAX_N];
    unsigned i, j = 0u;
    for (i = g->pos; i < g->n; i++) {
        w[j++] = g->buf[i];
    }
    for (i = 0u; i < g->pos; i++) {
        w[j++] = g->buf[i];
    }
    return w;
}

/* ---- number conversion (the tests think in double): the scalar layer's checked API */
static assg_real_t to_real(double v)
{
    assg_sat_t sat = 0;
    return assg_from_double(v, &sat);
}
static double to_dbl(assg_real_t x)
{
    return assg_to_double(x);
}
#if ASSG_FIXED
#define LSB ASSG_REAL_LSB
#endif

/* ---- tolerances (measured values in docs/gm11.md) ------------------------ */
#if ASSG_FIXED
/* |prediction - reference| <= TOL_ABS_LSB LSB + TOL_REL * max|x'| (a in Q4.27) */
#define TOL_ABS_LSB 3.0
#define TOL_REL     4e-8
#define TOL_A       2e-8    /* |a - a_ref| <= TOL_A + TOL_A_SCALE sqrt(Syy/Szz), same (quantised) inputs */
#define TOL_A_SCALE 4e-9
#else
/* |prediction - reference| <= TOL_REL * max|x'| (+ 2^-20 for values near 0) */
#define TOL_ABS_LSB 0.0
#define TOL_REL     2e-7
#define TOL_A       1e-10   /* |a - a_ref| <= TOL_A + TOL_A_SCALE sqrt(Syy/Szz) */
#define TOL_A_SCALE 1e-6
#endif

static const double k_deltas[4] = { 0.5, 1.0, 2.7, 5.0 };
static const uint8_t k_ns[3] = { 4u, 8u, 16u };

/* ---- independent reference: the textbook GM(1,1) in long double ----------- */
typedef struct {
    long double a;
    long double b;
    long double x0_1;
    long double ascale; /* sqrt(Syy / Szz), centred: the scale of the rounding error of a */
} ref_fit_t;

/* eqs. 25-29: AGO, background values, normal equations (D^T D)^-1 D^T E */
static ref_fit_t ref_fit(const long double *x, unsigned n)
{
    ref_fit_t r;
    long double x1 = x[0], sz = 0.0L, sy = 0.0L, szz = 0.0L, szy = 0.0L, det;
    const long double nn = (long double)(n - 1u);
    unsigned k;
    for (k = 1u; k < n; k++) {
        const long double x1p = x1;
        long double z;
        x1 += x[k];
        z = 0.5L * (x1 + x1p);
        sz += z;
        sy += x[k];
        szz += z * z;
        szy += z * x[k];
    }
    det = nn * szz - sz * sz;
    r.a = (sz * sy - nn * szy) / det;
    r.b = (szz * sy - sz * szy) / det;
    r.x0_1 = x[0];
    {
        /* error scale of a: sqrt(sum (y - ybar)^2 / sum (z - zbar)^2) */
        long double syy = 0.0L, szc = 0.0L;
        x1 = x[0];
        for (k = 1u; k < n; k++) {
            const long double x1p = x1;
            long double z;
            x1 += x[k];
            z = 0.5L * (x1 + x1p) - sz / nn;
            szc += z * z;
            syy += (x[k] - sy / nn) * (x[k] - sy / nn);
        }
        r.ascale = sqrtl(syy / szc);
    }
    return r;
}

/* eq. 30: x1^(k) = (x0(1) - b/a) e^(-a (k-1)) + b/a */
static long double ref_x1hat(const ref_fit_t *r, long double k)
{
    const long double ba = r->b / r->a;
    return (r->x0_1 - ba) * expl(-r->a * (k - 1.0L)) + ba;
}

/* eq. 31: x0^(n + delta) = x1^(n + delta) - x1^(n + delta - 1) */
static long double ref_predict(const ref_fit_t *r, unsigned n, long double delta)
{
    const long double k = (long double)n + delta;
    if (fabsl(r->a) < 1e-13L) {
        return r->b; /* a = 0: the model is constant */
    }
    return ref_x1hat(r, k) - ref_x1hat(r, k - 1.0L);
}

/* Shift as the module does (x' = x - min + level for TO_LEVEL), fit, predict, shift back. */
static long double ref_case(const assg_real_t *xs, unsigned n, assg_gm11_shift_t shift, double level,
                            long double delta, long double *a, long double *xmax, long double *ascale)
{
    long double x[ASSG_GM11_MAX_N] = { 0.0L }, m0, off = 0.0L, mx;
    ref_fit_t r;
    unsigned i;
    for (i = 0u; i < n; i++) {
        x[i] = (long double)to_dbl(xs[i]);
    }
    m0 = x[0];
    for (i = 1u; i < n; i++) {
        m0 = (x[i] < m0) ? x[i] : m0;
    }
    if (shift == ASSG_GM11_SHIFT_TO_LEVEL) {
        off = (long double)to_dbl(to_real(level)) - m0; /* the level as the module stores it */
        for (i = 0u; i < n; i++) {
            x[i] += off;
        }
    }
    mx = 0.0L;
    for (i = 0u; i < n; i++) {
        mx = (fabsl(x[i]) > mx) ? fabsl(x[i]) : mx;
    }
    r = ref_fit(x, n);
    if (a != NULL) {
        *a = r.a;
    }
    if (xmax != NULL) {
        *xmax = mx;
    }
    if (ascale != NULL) {
        *ascale = r.ascale;
    }
    return ref_predict(&r, n, delta) - off;
}

/* ---- helpers -------------------------------------------------------------- */
static void init_gm(assg_gm11_t *g, unsigned n, assg_gm11_shift_t shift, double level)
{
    assg_gm11_cfg_t c;
    memset(&c, 0, sizeof c);
    c.n = (uint8_t)n;
    c.shift = shift;
    c.level = to_real(level);
    assert_int_equal(assg_gm11_init(g, &c), ASSG_OK);
}

static void push_all(assg_gm11_t *g, const double *x, unsigned count)
{
    unsigned i;
    for (i = 0u; i < count; i++) {
        assert_int_equal(assg_gm11_push(g, to_real(x[i])), ASSG_OK);
    }
}

static double predict_d(const assg_gm11_t *g, double delta)
{
    assg_real_t out;
    assert_int_equal(assg_gm11_predict(g, to_real(delta), &out), ASSG_OK);
    return to_dbl(out);
}

typedef struct {
    double worst;      /* largest error / allowed error */
    double max_abs;    /* largest |error| */
    double max_rel;    /* largest |error| / max|x'| */
    double max_da;     /* largest |a - a_ref| */
    double max_da_rel; /* largest |a - a_ref| / sqrt(Syy / Szz) */
    unsigned cases;
} err_t;

/* deterministic uniform noise in [-1, 1) */
static double lcg_unit(uint32_t *s)
{
    *s = *s * 1664525u + 1013904223u;
    return (double)(*s >> 8) / 8388608.0 - 1.0;
}

/*
 * Stream `count` samples through a model of window n, fit after every push
 * once full and compare a and the four predictions with the reference.
 */
static void run_stream(const double *x, unsigned count, unsigned n, assg_gm11_shift_t shift, double level,
                       err_t *e)
{
    assg_gm11_t g;
    unsigned i, j;
    init_gm(&g, n, shift, level);
    for (i = 0u; i < count; i++) {
        assert_int_equal(assg_gm11_push(&g, to_real(x[i])), ASSG_OK);
        if (i + 1u < n) {
            continue;
        }
        assert_int_equal(assg_gm11_fit(&g), ASSG_OK);
        {
            const assg_real_t *w = window_of(&g);
            float fa, fb;
            long double ra, xmax, sc;
            (void)ref_case(w, n, shift, level, 1.0L, &ra, &xmax, &sc);
            assert_int_equal(assg_gm11_get_ab(&g, &fa, &fb), ASSG_OK);
            {
                const double da = fabs((double)fa - (double)ra);
                const double lim_a = TOL_A + TOL_A_SCALE * (double)sc;
                e->max_da = fmax(e->max_da, da);
                e->max_da_rel = fmax(e->max_da_rel, da / (double)sc);
                if (da > lim_a) {
                    print_error("a = %.12g, ref %.12g (n %u, i %u)\n", (double)fa, (double)ra, n, i);
                }
                assert_true(da <= lim_a);
            }
            for (j = 0u; j < 4u; j++) {
                const long double ref = ref_case(w, n, shift, level, (long double)k_deltas[j], NULL, NULL, NULL);
                const double p = predict_d(&g, k_deltas[j]);
                const double err = fabs(p - (double)ref);
#if ASSG_FIXED
                const double allowed = TOL_ABS_LSB * LSB + TOL_REL * (double)xmax;
#else
                const double allowed = TOL_REL * fmax((double)xmax, fabs((double)ref)) + 1e-6;
#endif
                e->max_abs = fmax(e->max_abs, err);
                e->max_rel = fmax(e->max_rel, err / (double)xmax);
                e->worst = fmax(e->worst, err / allowed);
                e->cases++;
                if (err > allowed) {
                    print_error("n %u i %u delta %g: %.9f vs ref %.9Lf (err %.3g, allowed %.3g)\n", n, i,
                                k_deltas[j], p, ref, err, allowed);
                }
                assert_true(err <= allowed);
            }
        }
    }
}

static void report(const char *what, const err_t *e)
{
#if ASSG_FIXED
    print_message("  [fixed] %-28s %6u cases: max |err| %.3g (%.2f LSB), max |err|/max|x'| %.3g, "
                  "max |da| %.3g (%.3g scale), worst/allowed %.2f\n",
                  what, e->cases, e->max_abs, e->max_abs / LSB, e->max_rel, e->max_da, e->max_da_rel, e->worst);
#else
    print_message("  [float] %-28s %6u cases: max |err| %.3g, max |err|/max|x'| %.3g, max |da| %.3g "
                  "(%.3g scale), worst/allowed %.2f\n",
                  what, e->cases, e->max_abs, e->max_rel, e->max_da, e->max_da_rel, e->worst);
#endif
}

/* ---- configuration and state --------------------------------------------- */
static void test_gm11_init_should_reject_invalid_configs(void **state)
{
    assg_gm11_t g;
    assg_gm11_cfg_t c;
    (void)state;
    memset(&c, 0, sizeof c);
    c.n = 8u;
    c.shift = ASSG_GM11_SHIFT_NONE;
    assert_int_equal(assg_gm11_init(NULL, &c), ASSG_ERR_NULL);
    assert_int_equal(assg_gm11_init(&g, NULL), ASSG_ERR_NULL);
    c.n = 3u;
    assert_int_equal(assg_gm11_init(&g, &c), ASSG_ERR_CONFIG);
    assert_int_equal(assg_gm11_push(&g, to_real(1.0)), ASSG_ERR_STATE);
    c.n = 17u;
    assert_int_equal(assg_gm11_init(&g, &c), ASSG_ERR_CONFIG);
    c.n = 0u;
    assert_int_equal(assg_gm11_init(&g, &c), ASSG_ERR_CONFIG);
    c.n = 8u;
    c.shift = (assg_gm11_shift_t)2;
    assert_int_equal(assg_gm11_init(&g, &c), ASSG_ERR_CONFIG);
    c.shift = ASSG_GM11_SHIFT_TO_LEVEL;
    c.level = to_real(0.0);
    assert_int_equal(assg_gm11_init(&g, &c), ASSG_ERR_CONFIG);
    c.level = to_real(-1.0);
    assert_int_equal(assg_gm11_init(&g, &c), ASSG_ERR_CONFIG);
#if !ASSG_FIXED
    c.level = NAN;
    assert_int_equal(assg_gm11_init(&g, &c), ASSG_ERR_CONFIG);
    c.level = INFINITY;
    assert_int_equal(assg_gm11_init(&g, &c), ASSG_ERR_CONFIG);
#endif
    c.level = to_real(1.0);
    assert_int_equal(assg_gm11_init(&g, &c), ASSG_OK);
    c.n = 4u;
    assert_int_equal(assg_gm11_init(&g, &c), ASSG_OK);
    c.n = 16u;
    assert_int_equal(assg_gm11_init(&g, &c), ASSG_OK);
    c.shift = ASSG_GM11_SHIFT_NONE; /* level is ignored without shift */
    c.level = to_real(-5.0);
    assert_int_equal(assg_gm11_init(&g, &c), ASSG_OK);
}

static void test_gm11_functions_should_refuse_null_and_uninitialised_instances(void **state)
{
    assg_gm11_t g;
    assg_real_t out = to_real(7.0);
    float a, b;
    (void)state;
    memset(&g, 0, sizeof g);
    assert_int_equal(assg_gm11_reset(NULL), ASSG_ERR_NULL);
    assert_int_equal(assg_gm11_push(NULL, to_real(1.0)), ASSG_ERR_NULL);
    assert_int_equal(assg_gm11_fit(NULL), ASSG_ERR_NULL);
    assert_int_equal(assg_gm11_predict(NULL, to_real(1.0), &out), ASSG_ERR_NULL);
    assert_int_equal(assg_gm11_get_ab(NULL, &a, &b), ASSG_ERR_NULL);
    assert_int_equal(assg_gm11_reset(&g), ASSG_ERR_STATE);
    assert_int_equal(assg_gm11_push(&g, to_real(1.0)), ASSG_ERR_STATE);
    assert_int_equal(assg_gm11_fit(&g), ASSG_ERR_STATE);
    assert_int_equal(assg_gm11_predict(&g, to_real(1.0), &out), ASSG_ERR_STATE);
    assert_int_equal(assg_gm11_get_ab(&g, &a, &b), ASSG_ERR_STATE);
    init_gm(&g, 4u, ASSG_GM11_SHIFT_NONE, 0.0);
    assert_int_equal(assg_gm11_predict(&g, to_real(1.0), NULL), ASSG_ERR_NULL);
    assert_int_equal(assg_gm11_get_ab(&g, NULL, &b), ASSG_ERR_NULL);
    assert_int_equal(assg_gm11_get_ab(&g, &a, NULL), ASSG_ERR_NULL);
    assert_true(out == to_real(7.0));
}

static void test_gm11_fit_should_return_not_ready_until_the_window_is_full(void **state)
{
    static const double x[5] = { 2.874, 3.278, 3.337, 3.390, 3.679 };
    assg_gm11_t g;
    assg_real_t out = to_real(9.0);
    float a, b;
    unsigned i;
    (void)state;
    init_gm(&g, 5u, ASSG_GM11_SHIFT_NONE, 0.0);
    assert_int_equal(assg_gm11_fit(&g), ASSG_ERR_NOT_READY);
    for (i = 0u; i < 4u; i++) {
        assert_int_equal(assg_gm11_push(&g, to_real(x[i])), ASSG_OK);
        assert_int_equal(assg_gm11_fit(&g), ASSG_ERR_NOT_READY);
    }
    assert_int_equal(assg_gm11_predict(&g, to_real(1.0), &out), ASSG_ERR_NOT_READY);
    assert_int_equal(assg_gm11_get_ab(&g, &a, &b), ASSG_ERR_NOT_READY);
    assert_int_equal(assg_gm11_push(&g, to_real(x[4])), ASSG_OK);
    assert_int_equal(assg_gm11_fit(&g), ASSG_OK);
    /* reset forgets window and model */
    assert_int_equal(assg_gm11_reset(&g), ASSG_OK);
    assert_int_equal(assg_gm11_fit(&g), ASSG_ERR_NOT_READY);
    assert_int_equal(assg_gm11_predict(&g, to_real(1.0), &out), ASSG_ERR_NOT_READY);
    assert_true(out == to_real(9.0));
}

static void test_gm11_predict_should_fail_before_the_first_fit(void **state)
{
    static const double x[5] = { 2.874, 3.278, 3.337, 3.390, 3.679 };
    assg_gm11_t g;
    assg_real_t out = to_real(9.0);
    (void)state;
    init_gm(&g, 5u, ASSG_GM11_SHIFT_NONE, 0.0);
    push_all(&g, x, 5u);
    assert_int_equal(assg_gm11_predict(&g, to_real(1.0), &out), ASSG_ERR_NOT_READY);
    assert_true(out == to_real(9.0));
}

static void test_gm11_predict_should_reject_delta_out_of_range(void **state)
{
    static const double x[5] = { 2.874, 3.278, 3.337, 3.390, 3.679 };
    assg_gm11_t g;
    assg_real_t out = to_real(9.0);
    (void)state;
    init_gm(&g, 5u, ASSG_GM11_SHIFT_NONE, 0.0);
    push_all(&g, x, 5u);
    assert_int_equal(assg_gm11_fit(&g), ASSG_OK);
#if ASSG_FIXED
    assert_int_equal(assg_gm11_predict(&g, -1, &out), ASSG_ERR_ARG);
    assert_int_equal(assg_gm11_predict(&g, ASSG_R(32.0) + 1, &out), ASSG_ERR_ARG);
#else
    assert_int_equal(assg_gm11_predict(&g, -1e-6f, &out), ASSG_ERR_ARG);
    assert_int_equal(assg_gm11_predict(&g, 32.0001f, &out), ASSG_ERR_ARG);
    assert_int_equal(assg_gm11_predict(&g, NAN, &out), ASSG_ERR_NONFINITE);
    assert_int_equal(assg_gm11_predict(&g, INFINITY, &out), ASSG_ERR_NONFINITE);
#endif
    assert_true(out == to_real(9.0));
    assert_int_equal(assg_gm11_predict(&g, to_real(0.0), &out), ASSG_OK);
    assert_int_equal(assg_gm11_predict(&g, to_real(32.0), &out), ASSG_OK);
}

#if !ASSG_FIXED /* every Q16.16 value is finite */
static void test_gm11_push_should_reject_non_finite_input_and_keep_the_window(void **state)
{
    static const double x[5] = { 2.874, 3.278, 3.337, 3.390, 3.679 };
    assg_gm11_t g, ref;
    (void)state;
    init_gm(&g, 5u, ASSG_GM11_SHIFT_NONE, 0.0);
    push_all(&g, x, 5u);
    memcpy(&ref, &g, sizeof g);
    assert_int_equal(assg_gm11_push(&g, NAN), ASSG_ERR_NONFINITE);
    assert_int_equal(assg_gm11_push(&g, INFINITY), ASSG_ERR_NONFINITE);
    assert_int_equal(assg_gm11_push(&g, -INFINITY), ASSG_ERR_NONFINITE);
    assert_memory_equal(&g, &ref, sizeof g);
    assert_int_equal(assg_gm11_fit(&g), ASSG_OK);
}
#endif

static void test_gm11_push_should_keep_only_the_last_n_samples(void **state)
{
    double x[40];
    assg_gm11_t g1, g2;
    unsigned i;
    float a1, b1, a2, b2;
    uint32_t seed = 7u;
    (void)state;
    for (i = 0u; i < 40u; i++) {
        x[i] = 200.0 + 30.0 * lcg_unit(&seed);
    }
    init_gm(&g1, 8u, ASSG_GM11_SHIFT_NONE, 0.0);
    init_gm(&g2, 8u, ASSG_GM11_SHIFT_NONE, 0.0);
    push_all(&g1, x, 37u);
    push_all(&g2, &x[29], 8u);
    assert_int_equal(assg_gm11_fit(&g1), ASSG_OK);
    assert_int_equal(assg_gm11_fit(&g2), ASSG_OK);
    assert_int_equal(assg_gm11_get_ab(&g1, &a1, &b1), ASSG_OK);
    assert_int_equal(assg_gm11_get_ab(&g2, &a2, &b2), ASSG_OK);
    assert_true(a1 == a2 && b1 == b2);
    assert_true(predict_d(&g1, 2.7) == predict_d(&g2, 2.7));
}

/*
 * A fit depends only on the window: after 200000 pushes of data over the
 * whole range (so both the short and the wide path of the fixed build's fit
 * run, docs/gm11.md) the fit must equal, bit for bit, the fit of a fresh
 * instance that saw only the last n samples.  Nothing is carried from one
 * window to the next in either build.
 */
static void test_gm11_fit_should_depend_only_on_the_window_after_long_streams(void **state)
{
    static const uint8_t ns[3] = { 4u, 9u, 16u };
    static const double scale[3] = { 0.001, 20.0, 30000.0 };
    unsigned t;
    uint32_t seed = 99u;
    (void)state;
    for (t = 0u; t < 3u; t++) {
        const unsigned n = ns[t];
        double x[ASSG_GM11_MAX_N];
        assg_gm11_t g1, g2;
        unsigned i, j;
        init_gm(&g1, n, ASSG_GM11_SHIFT_TO_LEVEL, 3.0);
        init_gm(&g2, n, ASSG_GM11_SHIFT_TO_LEVEL, 3.0);
        for (i = 0u; i < 200000u; i++) {
            double v = 1000.0 * lcg_unit(&seed) + scale[t] * lcg_unit(&seed);
            if ((i % 7919u) == 0u) {
                v = 32767.0 * lcg_unit(&seed); /* now and then a jump across the range */
            }
            v = fmax(-32767.0, fmin(32767.0, v));
            x[i % n] = v;
            assert_int_equal(assg_gm11_push(&g1, to_real(v)), ASSG_OK);
            if ((i % 50000u) == 49999u) {
                assert_int_equal(assg_gm11_fit(&g1), ASSG_OK);
            }
        }
        for (j = 0u; j < n; j++) {
            assert_int_equal(assg_gm11_push(&g2, to_real(x[(i + j) % n])), ASSG_OK);
        }
        assert_int_equal(assg_gm11_fit(&g1), ASSG_OK);
        assert_int_equal(assg_gm11_fit(&g2), ASSG_OK);
        {
            float a1, b1, a2, b2;
            assert_int_equal(assg_gm11_get_ab(&g1, &a1, &b1), ASSG_OK);
            assert_int_equal(assg_gm11_get_ab(&g2, &a2, &b2), ASSG_OK);
            assert_true(a1 == a2 && b1 == b2);
            assert_true(predict_d(&g1, 2.7) == predict_d(&g2, 2.7));
            assert_true(predict_d(&g1, 0.0) == predict_d(&g2, 0.0));
        }
    }
}

#if ASSG_FIXED && defined(__SIZEOF_INT128__)
/*
 * The fixed build's fit is exact integer arithmetic with one documented cut
 * (docs/gm11.md): Spq and Spp of eq. 28 exactly, both cut to the 32
 * significant bits of Spp, a = -round(un 2^28 / ud) (Q4.27), and
 * c - L = round((2 sum d 2^16 + round(Q a / 2^11)) / 2N).  This reference
 * recomputes those integers in 128-bit arithmetic straight from the shifted
 * series x' (eq. 24), its AGO (eq. 25) and z' (eq. 26), with none of the
 * library's identities, so every path of the library (short windows, wide
 * ranges, large levels) must give the same a and c, bit for bit.
 */
__extension__ typedef __int128 i128_t;
__extension__ typedef unsigned __int128 u128_t;

static i128_t floor_div(i128_t x, i128_t d) /* d > 0 */
{
    i128_t q = x / d;
    if ((x % d) != 0 && x < 0) {
        q -= 1;
    }
    return q;
}

static void exact_fit(const int32_t *x, unsigned n, int shift, int32_t level, int32_t *a_out, int64_t *c_out)
{
    const i128_t N = (i128_t)n - 1;
    i128_t xs[ASSG_GM11_MAX_N], X = 0, z2[ASSG_GM11_MAX_N];
    i128_t m0 = x[0], L, sx = 0, sz = 0, sxz = 0, szz = 0, spq, spp, sd = 0, q;
    u128_t un, ud, num;
    unsigned k, bits = 0u, sh;
    int64_t a;
    for (k = 1u; k < n; k++) {
        m0 = (x[k] < m0) ? x[k] : m0;
    }
    L = (shift == (int)ASSG_GM11_SHIFT_NONE) ? m0 : (i128_t)level;
    for (k = 0u; k < n; k++) {
        xs[k] = L + (x[k] - m0);                    /* eq. 24 shifted: x'(k) */
        z2[k] = 2 * X + xs[k];                      /* eq. 26: 2 z'(k) = X'(k-1) + X'(k) */
        X += xs[k];                                 /* eq. 25 */
    }
    for (k = 1u; k < n; k++) {                      /* rows k = 2..n */
        sx += xs[k];
        sz += z2[k];
        sxz += xs[k] * z2[k];
        szz += z2[k] * z2[k];
        sd += x[k] - m0;
    }
    spq = N * sxz - sz * sx;                        /* N-scaled centred cross products */
    spp = N * szz - sz * sz;
    for (ud = (u128_t)spp; ud != 0u; ud >>= 1) {
        bits++;
    }
    sh = (bits > 32u) ? bits - 32u : 0u;
    ud = (u128_t)spp >> sh;
    un = (u128_t)(spq < 0 ? -spq : spq) >> sh;
    if (un > ud) {
        a = (int64_t)1 << 28;
    } else {
        num = (un << 28) + (ud >> 1);
        a = (int64_t)(num / ud);
    }
    a = (spq < 0) ? a : -a;
    q = sz - 2 * N * xs[0];                          /* 2N (zbar' - x'(1)) */
    {
        const i128_t t = floor_div(q * a + ((i128_t)1 << 10), (i128_t)1 << 11);
        const i128_t v = sd * ((i128_t)2 << ASSG_REAL_FRAC) + t;
        const i128_t mag = ((v < 0 ? -v : v) + N) / (2 * N);     /* round half away from zero */
        const i128_t cml = (v < 0) ? -mag : mag;
        *a_out = (int32_t)a;
        *c_out = (int64_t)(L * ((i128_t)1 << ASSG_REAL_FRAC) + cml);
    }
}

static void test_gm11_fixed_fit_should_equal_the_exact_integer_reference(void **state)
{
    uint32_t seed = 2024u;
    unsigned t, paths[3] = { 0u, 0u, 0u };
    (void)state;
    for (t = 0u; t < 60000u; t++) {
        const unsigned n = 4u + (t % 13u);
        const unsigned rbits = (t / 13u) % 33u;    /* window ranges from 1 raw unit to 2^32 */
        const int shift = ((t / 429u) % 3u == 0u) ? (int)ASSG_GM11_SHIFT_NONE : (int)ASSG_GM11_SHIFT_TO_LEVEL;
        const int32_t level = (int32_t)(1.0 + (lcg_unit(&seed) + 1.0) * 0.5 * (double)((1u << (t % 31u)) - 1u) +
                                        (double)(t % 31u == 30u) * 1073741823.0); /* 1 .. 2^31 - 1 */
        int32_t w[ASSG_GM11_MAX_N], a_ref, lo = INT32_MAX, hi = INT32_MIN;
        int64_t c_ref, base, span;
        assg_gm11_t g;
        unsigned k;
        span = (rbits == 0u) ? 0 : (((int64_t)1 << rbits) - 1);
        base = (shift == (int)ASSG_GM11_SHIFT_NONE) ? 1 + (int64_t)((lcg_unit(&seed) + 1.0) * 1e9) :
                                                       (int64_t)(lcg_unit(&seed) * 2147483647.0);
        for (k = 0u; k < n; k++) {
            int64_t v = base + (int64_t)((lcg_unit(&seed) + 1.0) * 0.5 * (double)span);
            if ((t % 7u) == 0u) {
                v = base + (int64_t)k * (span / (int64_t)n); /* a clean ramp */
            }
            v = (v > INT32_MAX) ? INT32_MAX : ((v < INT32_MIN + 1) ? INT32_MIN + 1 : v);
            if (shift == (int)ASSG_GM11_SHIFT_NONE && v < 1) {
                v = 1;
            }
            w[k] = (int32_t)v;
            lo = (w[k] < lo) ? w[k] : lo;
            hi = (w[k] > hi) ? w[k] : hi;
        }
        {
            assg_gm11_cfg_t c;
            memset(&c, 0, sizeof c);
            c.n = (uint8_t)n;
            c.shift = (assg_gm11_shift_t)shift;
            c.level = (shift == (int)ASSG_GM11_SHIFT_NONE) ? 0 : level;
            assert_int_equal(assg_gm11_init(&g, &c), ASSG_OK);
        }
        for (k = 0u; k < t % n; k++) {              /* rotate the ring */
            assert_int_equal(assg_gm11_push(&g, 12345), ASSG_OK);
        }
        for (k = 0u; k < n; k++) {
            assert_int_equal(assg_gm11_push(&g, w[k]), ASSG_OK);
        }
        assert_int_equal(assg_gm11_fit(&g), ASSG_OK);
        exact_fit(w, n, shift, level, &a_ref, &c_ref);
        if (g.a != a_ref || g.c != c_ref) {
            print_message("n %u range 2^%u shift %d level %d: a %d ref %d, c %lld ref %lld\n", n, rbits, shift,
                          (int)level, (int)g.a, (int)a_ref, (long long)g.c, (long long)c_ref);
        }
        assert_int_equal(g.a, a_ref);
        assert_true(g.c == c_ref);
        paths[((uint32_t)hi - (uint32_t)lo < (1u << 19)) ? 0 : 1]++;
        if (shift != (int)ASSG_GM11_SHIFT_NONE && level > (1 << 26)) {
            paths[2]++;
        }
    }
    print_message("  exact reference: %u short-path windows, %u wide-range windows, %u with level > 2^26\n",
                  paths[0], paths[1], paths[2]);
    assert_true(paths[0] > 10000u && paths[1] > 10000u && paths[2] > 3000u);
}
#endif

/* ---- published vectors ---------------------------------------------------- */
static void check_published(const double *x, unsigned n, double a_pub, double b_pub, const double *p_pub,
                            double p_res)
{
    assg_gm11_t g;
    float a, b;
    long double ra;
    unsigned j;
    init_gm(&g, n, ASSG_GM11_SHIFT_NONE, 0.0);
    push_all(&g, x, n);
    assert_int_equal(assg_gm11_fit(&g), ASSG_OK);
    assert_int_equal(assg_gm11_get_ab(&g, &a, &b), ASSG_OK);
    (void)ref_case(window_of(&g), n, ASSG_GM11_SHIFT_NONE, 0.0, 1.0L, &ra, NULL, NULL);
#if ASSG_FIXED
    /* inputs are rounded to Q16.16 (<= 7.6e-6): against the published a that moves a by < 2e-7 */
    print_message("  [fixed] a %.10f (pub %.10f, ref-on-Q16.16 %.10Lf), b %.7f (pub %.7f)\n", (double)a, a_pub,
                  ra, (double)b, b_pub);
    assert_true(fabs((double)a - (double)ra) <= TOL_A);
    assert_true(fabs((double)a - a_pub) <= 3e-7);
    assert_true(fabs((double)b - b_pub) <= 2e-5 * fabs(b_pub));
#else
    /* inputs are rounded to float (<= 2.4e-6 at 71): against the published a that moves a by ~3e-6 relative */
    print_message("  [float] a %.10f (pub %.10f, ref-on-float %.10Lf), b %.7f (pub %.7f)\n", (double)a, a_pub, ra,
                  (double)b, b_pub);
    assert_true(fabs((double)a - (double)ra) <= 1e-6 * fabs((double)ra));
    assert_true(fabs((double)a - a_pub) <= 1e-5 * fabs(a_pub));
    assert_true(fabs((double)b - b_pub) <= 1e-6 * fabs(b_pub));
#endif
    for (j = 0u; j < 3u; j++) {
        const double p = predict_d(&g, (double)(j + 1u));
        const long double ref = ref_case(window_of(&g), n, ASSG_GM11_SHIFT_NONE, 0.0, (long double)(j + 1u),
                                         NULL, NULL, NULL);
        print_message("          x^(n+%u) = %.7f (pub %.6f, ref %.7Lf)\n", j + 1u, p, p_pub[j], ref);
        /* the published values carry p_res/2 of rounding */
        assert_true(fabs(p - p_pub[j]) <= 0.5 * p_res + 2e-6 * fabs(p_pub[j]));
#if ASSG_FIXED
        assert_true(fabs(p - (double)ref) <= 2.0 * LSB);
#else
        assert_true(fabs(p - (double)ref) <= 1e-6 * fabs(p_pub[j]));
#endif
    }
}

static void test_gm11_fit_should_reproduce_published_vector_v1(void **state)
{
    static const double x[5] = { 2.874, 3.278, 3.337, 3.390, 3.679 };
    static const double p[3] = { 3.75066, 3.89282, 4.04038 };
    (void)state;
    check_published(x, 5u, -0.03720438194, 3.065363313, p, 1e-5);
}

static void test_gm11_fit_should_reproduce_published_vector_v2(void **state)
{
    static const double x[7] = { 71.1, 72.4, 72.4, 72.1, 71.4, 72.0, 71.6 };
    static const double p[3] = { 71.3946, 71.2275, 71.0608 };
    (void)state;
    check_published(x, 7u, 0.002343786479, 72.6572696, p, 1e-4);
}

/* ---- independent reference on 1 kHz data ---------------------------------- */
#define NS 1000u

static void test_gm11_predict_should_match_the_reference_on_a_1khz_sinusoid(void **state)
{
    static double x[NS];
    unsigned i, j;
    (void)state;
    for (j = 0u; j < 3u; j++) {
        err_t e;
        static const double f[3] = { 0.5, 1.0, 5.0 };
        memset(&e, 0, sizeof e);
        for (i = 0u; i < NS; i++) {
            x[i] = 250.0 + 100.0 * sin(2.0 * 3.14159265358979323846 * f[j] * (double)i / 1000.0 + 0.3);
        }
        for (i = 0u; i < 3u; i++) {
            run_stream(x, NS, k_ns[i], ASSG_GM11_SHIFT_NONE, 0.0, &e);
        }
        report(j == 0u ? "sinusoid 0.5 Hz" : (j == 1u ? "sinusoid 1 Hz" : "sinusoid 5 Hz"), &e);
    }
}

static void test_gm11_predict_should_match_the_reference_on_ramps(void **state)
{
    static double x[NS];
    static const double slope[4] = { 0.05, -0.2, 3.0, 1e-4 };
    static const double base[4] = { 100.0, 300.0, 20.0, 250.0 };
    unsigned i, j;
    err_t e;
    (void)state;
    memset(&e, 0, sizeof e);
    for (j = 0u; j < 4u; j++) {
        for (i = 0u; i < 400u; i++) {
            x[i] = base[j] + slope[j] * (double)i;
        }
        for (i = 0u; i < 3u; i++) {
            run_stream(x, 400u, k_ns[i], ASSG_GM11_SHIFT_NONE, 0.0, &e);
        }
    }
    report("ramps", &e);
}

static void test_gm11_predict_should_match_the_reference_on_noisy_data(void **state)
{
    static double x[NS];
    uint32_t seed = 12345u;
    unsigned i;
    err_t e;
    (void)state;
    memset(&e, 0, sizeof e);
    for (i = 0u; i < NS; i++) {
        x[i] = 250.0 + 100.0 * sin(2.0 * 3.14159265358979323846 * 2.0 * (double)i / 1000.0) + 0.5 * lcg_unit(&seed);
    }
    for (i = 0u; i < 3u; i++) {
        run_stream(x, NS, k_ns[i], ASSG_GM11_SHIFT_NONE, 0.0, &e);
    }
    report("noisy sinusoid", &e);
}

static void test_gm11_predict_should_match_the_reference_with_to_level_shift(void **state)
{
    static double x[NS];
    uint32_t seed = 99u;
    unsigned i;
    err_t e;
    (void)state;
    memset(&e, 0, sizeof e);
    /* a residual-like signal around 0 (GM2, eqs. 33-34), and negative data */
    for (i = 0u; i < NS; i++) {
        x[i] = 0.8 * sin(2.0 * 3.14159265358979323846 * 3.0 * (double)i / 1000.0) + 0.05 * lcg_unit(&seed);
    }
    for (i = 0u; i < 3u; i++) {
        run_stream(x, NS, k_ns[i], ASSG_GM11_SHIFT_TO_LEVEL, 1.0, &e);
    }
    for (i = 0u; i < NS; i++) {
        x[i] = -300.0 + 100.0 * sin(2.0 * 3.14159265358979323846 * 1.0 * (double)i / 1000.0);
    }
    for (i = 0u; i < 3u; i++) {
        run_stream(x, NS, k_ns[i], ASSG_GM11_SHIFT_TO_LEVEL, 10.0, &e);
    }
    report("TO_LEVEL (residual, negative)", &e);
}

/* ---- shift, degenerate data, fallbacks ------------------------------------ */
static void test_gm11_predict_should_translate_with_the_data_under_to_level(void **state)
{
    double x[16], y[16];
    assg_gm11_t g1, g2;
    uint32_t seed = 5u;
    unsigned i, j;
    (void)state;
    for (i = 0u; i < 16u; i++) {
        /* on a 2^-10 grid: exact in Q16.16 and in float, so is x + T */
        x[i] = floor((40.0 + 2.0 * (double)i + 3.0 * lcg_unit(&seed)) * 1024.0) / 1024.0;
        y[i] = x[i] + 1000.25;
    }
    init_gm(&g1, 16u, ASSG_GM11_SHIFT_TO_LEVEL, 5.0);
    init_gm(&g2, 16u, ASSG_GM11_SHIFT_TO_LEVEL, 5.0);
    push_all(&g1, x, 16u);
    push_all(&g2, y, 16u);
    assert_int_equal(assg_gm11_fit(&g1), ASSG_OK);
    assert_int_equal(assg_gm11_fit(&g2), ASSG_OK);
    for (j = 0u; j < 4u; j++) {
        const double p1 = predict_d(&g1, k_deltas[j]);
        const double p2 = predict_d(&g2, k_deltas[j]);
#if ASSG_FIXED
        assert_true(p2 - p1 == 1000.25); /* integer arithmetic: exact */
#else
        assert_true(fabs((p2 - p1) - 1000.25) <= 2.0 * 1.2e-4); /* two roundings at |p2| ~ 1100 */
#endif
    }
    {
        float a1, b1, a2, b2;
        assert_int_equal(assg_gm11_get_ab(&g1, &a1, &b1), ASSG_OK);
        assert_int_equal(assg_gm11_get_ab(&g2, &a2, &b2), ASSG_OK);
        assert_true(a1 == a2 && b1 == b2); /* the shifted series is identical */
    }
}

static void test_gm11_fit_should_predict_constant_data_exactly(void **state)
{
    double x[8];
    assg_gm11_t g;
    float a, b;
    unsigned i;
    (void)state;
    for (i = 0u; i < 8u; i++) {
        x[i] = 250.0;
    }
    init_gm(&g, 8u, ASSG_GM11_SHIFT_NONE, 0.0);
    push_all(&g, x, 8u);
    assert_int_equal(assg_gm11_fit(&g), ASSG_OK); /* L = 250 > 0: Sxx = L^2 Suu > 0 */
    assert_int_equal(assg_gm11_get_ab(&g, &a, &b), ASSG_OK);
    assert_true(a == 0.0f);
    assert_true(fabs((double)b - 250.0) <= 1e-4);
    assert_true(predict_d(&g, 0.0) == 250.0);
    assert_true(predict_d(&g, 5.0) == 250.0);
    assert_true(predict_d(&g, 32.0) == 250.0);
    /* all zeros are fine with a shift */
    for (i = 0u; i < 8u; i++) {
        x[i] = 0.0;
    }
    init_gm(&g, 8u, ASSG_GM11_SHIFT_TO_LEVEL, 1.0);
    push_all(&g, x, 8u);
    assert_int_equal(assg_gm11_fit(&g), ASSG_OK);
    assert_true(predict_d(&g, 2.7) == 0.0);
    /* the smallest positive value without shift */
    for (i = 0u; i < 8u; i++) {
#if ASSG_FIXED
        x[i] = LSB;
#else
        x[i] = 1e-12;
#endif
    }
    init_gm(&g, 8u, ASSG_GM11_SHIFT_NONE, 0.0);
    push_all(&g, x, 8u);
    assert_int_equal(assg_gm11_fit(&g), ASSG_OK);
    assert_true(fabs(predict_d(&g, 1.0) - x[0]) <= 1e-6 * x[0]);
}

static void test_gm11_fit_should_reject_non_positive_data_without_shift_and_hold(void **state)
{
    static const double x[6] = { 3.0, 2.0, 1.0, 0.0, 1.0, 2.5 };
    static const double y[6] = { 3.0, 2.0, -1.0, 4.0, 1.0, -2.5 };
    assg_gm11_t g;
    float a, b;
    (void)state;
    init_gm(&g, 6u, ASSG_GM11_SHIFT_NONE, 0.0);
    push_all(&g, x, 6u);
    assert_int_equal(assg_gm11_fit(&g), ASSG_ERR_RANGE);
    /* fallback: hold the newest sample */
    assert_true(predict_d(&g, 1.0) == 2.5);
    assert_true(predict_d(&g, 7.0) == 2.5);
    assert_int_equal(assg_gm11_get_ab(&g, &a, &b), ASSG_OK);
    assert_true(a == 0.0f && b == 2.5f);
    push_all(&g, y, 6u);
    assert_int_equal(assg_gm11_fit(&g), ASSG_ERR_RANGE);
    assert_true(predict_d(&g, 1.0) == -2.5);
    /* the same data are fine with a shift */
    init_gm(&g, 6u, ASSG_GM11_SHIFT_TO_LEVEL, 1.0);
    push_all(&g, y, 6u);
    assert_int_equal(assg_gm11_fit(&g), ASSG_OK);
}

static void test_gm11_fit_should_report_singular_only_below_the_precision_of_the_build(void **state)
{
    assg_gm11_t g;
    (void)state;
#if ASSG_FIXED
    /*
     * Fixed build: Sxx >= L^2 Suu with L >= 1 LSB and the block shift keeps
     * the largest z deviation at >= 28 bits, so the determinant is never 0:
     * the nastiest input (tiny level, one huge first sample, the rest equal)
     * still fits, with a = 0 and the prediction equal to the window minimum.
     */
    static const double x[8] = { 32767.0, -32768.0, -32768.0, -32768.0, -32768.0, -32768.0, -32768.0, -32768.0 };
    float a, b;
    init_gm(&g, 8u, ASSG_GM11_SHIFT_TO_LEVEL, LSB);
    push_all(&g, x, 8u);
    assert_int_equal(assg_gm11_fit(&g), ASSG_OK);
    assert_int_equal(assg_gm11_get_ab(&g, &a, &b), ASSG_OK);
    assert_true(a == 0.0f);
    assert_true(predict_d(&g, 3.0) == -32768.0);
#else
    /* float build: data whose level and range are ~1e-17 give Sxx < 1e-30 */
    double x[8];
    float a, b;
    unsigned i;
    for (i = 0u; i < 8u; i++) {
        x[i] = 1e-17 * (1.0 + 0.1 * (double)i);
    }
    init_gm(&g, 8u, ASSG_GM11_SHIFT_NONE, 0.0);
    push_all(&g, x, 8u);
    assert_int_equal(assg_gm11_fit(&g), ASSG_ERR_SINGULAR);
    assert_true(predict_d(&g, 1.0) == (double)(float)x[7]);
    assert_int_equal(assg_gm11_get_ab(&g, &a, &b), ASSG_OK);
    assert_true(a == 0.0f && b == (float)x[7]);
#endif
}

/*
 * predict2 is two predictions of one fit for less: on random windows of
 * every kind (growing, decaying, noisy, constant; in range and saturating)
 * its outputs and status equal those of two assg_gm11_predict calls, bit for
 * bit; bad arguments write nothing; HOLD and NOT_READY behave as predict.
 */
static void test_gm11_predict2_should_equal_two_single_predictions(void **state)
{
    uint32_t seed = 77u;
    unsigned t, ranged = 0u;
    assg_gm11_t g;
    assg_real_t o1, o2, r1, r2;
    (void)state;
    init_gm(&g, 6u, ASSG_GM11_SHIFT_NONE, 0.0);
    o1 = 1;
    o2 = 2;
    assert_int_equal(assg_gm11_predict2(&g, to_real(1.0), to_real(2.0), &o1, &o2), ASSG_ERR_NOT_READY);
    assert_true(o1 == 1 && o2 == 2);
    assert_int_equal(assg_gm11_predict2(NULL, to_real(1.0), to_real(2.0), &o1, &o2), ASSG_ERR_NULL);
    assert_int_equal(assg_gm11_predict2(&g, to_real(1.0), to_real(2.0), NULL, &o2), ASSG_ERR_NULL);
    for (t = 0u; t < 4000u; t++) {
        const unsigned n = 4u + (t % 13u);
        const double growth = 1.0 + 0.6 * lcg_unit(&seed);
        const double noise = (t % 3u == 0u) ? 0.0 : 0.02 * (lcg_unit(&seed) + 1.0);
        const double d1 = 16.0 * (lcg_unit(&seed) + 1.0), d2 = (t % 2u) ? 1.0 : 16.0 * (lcg_unit(&seed) + 1.0);
        double v = 1.0 + 4.0 * (lcg_unit(&seed) + 1.0);
        unsigned k;
        int s1, s2;
        init_gm(&g, n, (t % 4u == 0u) ? ASSG_GM11_SHIFT_NONE : ASSG_GM11_SHIFT_TO_LEVEL, 0.5 + 50.0 * (t % 5u));
        for (k = 0u; k < n; k++) {
            assert_int_equal(assg_gm11_push(&g, to_real(v * (1.0 + noise * lcg_unit(&seed)))), ASSG_OK);
            v *= growth;
        }
        (void)assg_gm11_fit(&g);
        o1 = r1 = 11;
        o2 = r2 = 22;
        s1 = assg_gm11_predict(&g, to_real(d1), &r1);
        s2 = assg_gm11_predict(&g, to_real(d2), &r2);
        assert_int_equal(assg_gm11_predict2(&g, to_real(d1), to_real(d2), &o1, &o2),
                         (s1 != ASSG_OK) ? s1 : s2);
        assert_true(memcmp(&o1, &r1, sizeof o1) == 0 && memcmp(&o2, &r2, sizeof o2) == 0);
        ranged += (s1 == ASSG_ERR_RANGE || s2 == ASSG_ERR_RANGE) ? 1u : 0u;
        o1 = 11;
        o2 = 22;
        assert_int_equal(assg_gm11_predict2(&g, to_real(d1), to_real(-1.0), &o1, &o2), ASSG_ERR_ARG);
        assert_int_equal(assg_gm11_predict2(&g, to_real(33.0), to_real(d2), &o1, &o2), ASSG_ERR_ARG);
        assert_true(o1 == 11 && o2 == 22);
    }
    print_message("  predict2: 4000 fits, %u with a saturated prediction\n", ranged);
#if ASSG_FIXED
    assert_true(ranged > 100u && ranged < 3900u); /* both kinds of outcome were compared (float saturates only at FLT_MAX) */
#endif
    /* HOLD (non-positive data without a shift): both are x(n) */
    init_gm(&g, 4u, ASSG_GM11_SHIFT_NONE, 0.0);
    {
        static const double x[4] = { 1.0, -2.0, 3.0, 4.0 };
        push_all(&g, x, 4u);
    }
    assert_int_equal(assg_gm11_fit(&g), ASSG_ERR_RANGE);
    assert_int_equal(assg_gm11_predict2(&g, to_real(1.0), to_real(5.0), &o1, &o2), ASSG_OK);
    assert_true(to_dbl(o1) == 4.0 && to_dbl(o2) == 4.0);
}

static void test_gm11_predict_should_saturate_and_report_an_exploding_model(void **state)
{
    assg_gm11_t g;
    assg_real_t out = 0;
    float a, b;
    (void)state;
#if ASSG_FIXED
    {
        /* geometric growth x4 per sample: a = -2 (4 - 1) / (4 + 1) = -1.2 exactly */
        static const double x[6] = { 1.0, 4.0, 16.0, 64.0, 256.0, 1024.0 };
        long double ref;
        init_gm(&g, 6u, ASSG_GM11_SHIFT_NONE, 0.0);
        push_all(&g, x, 6u);
        assert_int_equal(assg_gm11_fit(&g), ASSG_OK);
        assert_int_equal(assg_gm11_get_ab(&g, &a, &b), ASSG_OK);
        assert_true(fabs((double)a + 1.2) < 1e-7);
        ref = ref_case(window_of(&g), 6u, ASSG_GM11_SHIFT_NONE, 0.0, 3.0L, NULL, NULL, NULL);
        assert_int_equal(assg_gm11_predict(&g, to_real(3.0), &out), ASSG_OK); /* 13757, in range */
        /* c carries a's Q4.27 rounding times ~Zdbar: ~5e-7 relative here */
        assert_true(fabs(to_dbl(out) - (double)ref) < 1e-6 * (double)ref);
        assert_int_equal(assg_gm11_predict(&g, to_real(4.0), &out), ASSG_ERR_RANGE); /* 45672 > 32768 */
        assert_true(out == INT32_MAX);
        assert_int_equal(assg_gm11_predict(&g, to_real(32.0), &out), ASSG_ERR_RANGE); /* e^(a m) > e^16 */
        assert_true(out == INT32_MAX);
    }
#else
    {
        /* geometric growth x9 per sample: a = -2 (9 - 1) / (9 + 1) = -1.6 exactly */
        static const double x[4] = { 1e16, 9e16, 8.1e17, 7.29e18 };
        long double ref;
        init_gm(&g, 4u, ASSG_GM11_SHIFT_NONE, 0.0);
        push_all(&g, x, 4u);
        assert_int_equal(assg_gm11_fit(&g), ASSG_OK);
        assert_int_equal(assg_gm11_get_ab(&g, &a, &b), ASSG_OK);
        assert_true(fabs((double)a + 1.6) < 1e-6);
        ref = ref_case(window_of(&g), 4u, ASSG_GM11_SHIFT_NONE, 0.0, 20.0L, NULL, NULL, NULL);
        assert_int_equal(assg_gm11_predict(&g, 20.0f, &out), ASSG_OK);
        /* relative error ~ |a m| 1e-7 at this growth (t = 36) */
        assert_true(fabs((double)out - (double)ref) < 1e-4 * (double)ref);
        assert_int_equal(assg_gm11_predict(&g, 32.0f, &out), ASSG_ERR_RANGE); /* ~ 1e16 e^57 > FLT_MAX */
        assert_true(out == FLT_MAX);
    }
    {
        /* sums of squares beyond FLT_MAX: the fit refuses, the model holds x(n) */
        static const double x[4] = { 1e20, 2e20, 3e20, 5e20 };
        init_gm(&g, 4u, ASSG_GM11_SHIFT_NONE, 0.0);
        push_all(&g, x, 4u);
        assert_int_equal(assg_gm11_fit(&g), ASSG_ERR_RANGE);
        assert_true(g.sat > 0u);
        assert_int_equal(assg_gm11_predict(&g, 1.0f, &out), ASSG_OK);
        assert_true(out == 5e20f);
    }
#endif
}

/* ---- random windows against the documented error model ------------------ */
/*
 * Error model (docs/gm11.md), with P' the prediction of the shifted series,
 * m = n + delta - 1, xmax = max |x'|:
 *   fixed: |err| <= 2 LSB + 2e-8 xmax (n/2 + delta) + 2e-7 |P'| (1 + |a| m)
 *   float: |err| <= 3 eps |out| + 3e-7 (xmax (n/2 + delta) + |P'| (1 + |a| m)
 *                                        + |a| |zbar' - x'(1)| |P'| / |c|),  eps = 2^-24
 * The last terms only matter when the model grows (|a| m of several units).
 */
static void test_gm11_predict_should_stay_within_the_error_model_on_random_windows(void **state)
{
    uint32_t seed = 2024u;
    unsigned it, used = 0u;
    double worst = 0.0;
    (void)state;
    for (it = 0u; it < 20000u; it++) {
        const unsigned n = 4u + (unsigned)((lcg_unit(&seed) + 1.0) * 6.4999);
        const int to_level = lcg_unit(&seed) > 0.0;
        const double level = pow(10.0, 1.0 + 2.0 * lcg_unit(&seed));
        double base = 10000.0 * lcg_unit(&seed);
        const double range = fmin(pow(10.0, 2.0 + 3.5 * lcg_unit(&seed)), 8000.0);
        const double slope = 0.5 * lcg_unit(&seed) * range / (double)n;
        const double noise = range * 0.25 * (1.0 + lcg_unit(&seed));
        const double delta = floor((lcg_unit(&seed) + 1.0) * 16.0 * 64.0) / 64.0;
        double x[ASSG_GM11_MAX_N];
        assg_gm11_t g;
        assg_real_t out;
        long double xs[ASSG_GM11_MAX_N] = { 0.0L }, ref, ra, xmax, off, m0, sz = 0.0L, x1;
        ref_fit_t r;
        unsigned i;
        if (!to_level) {
            base = fabs(base) + 1.0 + range;
        }
        init_gm(&g, n, to_level ? ASSG_GM11_SHIFT_TO_LEVEL : ASSG_GM11_SHIFT_NONE, level);
        for (i = 0u; i < n; i++) {
            x[i] = base + slope * (double)i + noise * 0.5 * lcg_unit(&seed);
            assert_int_equal(assg_gm11_push(&g, to_real(x[i])), ASSG_OK);
        }
        assert_int_equal(assg_gm11_fit(&g), ASSG_OK);
        ref = ref_case(window_of(&g), n, to_level ? ASSG_GM11_SHIFT_TO_LEVEL : ASSG_GM11_SHIFT_NONE, level,
                       (long double)delta, &ra, &xmax, NULL);
        if (fabsl(ref) > 30000.0L || assg_gm11_predict(&g, to_real(delta), &out) != ASSG_OK) {
            continue; /* outside Q16.16: covered by the saturation test */
        }
        /* the shifted series as the reference sees it */
        m0 = (long double)to_dbl(window_of(&g)[0]);
        for (i = 0u; i < n; i++) {
            xs[i] = (long double)to_dbl(window_of(&g)[i]);
            m0 = (xs[i] < m0) ? xs[i] : m0;
        }
        off = to_level ? (long double)to_dbl(to_real(level)) - m0 : 0.0L;
        for (i = 0u; i < n; i++) {
            xs[i] += off;
        }
        r = ref_fit(xs, n);
        x1 = xs[0];
        for (i = 1u; i < n; i++) {
            const long double p = x1;
            x1 += xs[i];
            sz += 0.5L * (x1 + p);
        }
        {
            const double P = fabs((double)(ref + off));
            const double am = fabs((double)r.a) * ((double)n + delta - 1.0);
            const double err = fabs(to_dbl(out) - (double)ref);
#if ASSG_FIXED
            (void)sz;
            const double bound = 2.0 * LSB + 2e-8 * (double)xmax * ((double)n / 2.0 + delta) + 2e-7 * P * (1.0 + am);
#else
            const double c = fabs((double)(r.b - r.a * xs[0]));
            const double zspan = fabs((double)(sz / (long double)(n - 1u) - xs[0]));
            const double bound = 3.0 * 6e-8 * fabs((double)out) +
                                 3e-7 * ((double)xmax * ((double)n / 2.0 + delta) + P * (1.0 + am) +
                                         fabs((double)r.a) * zspan * P / c);
#endif
            worst = fmax(worst, err / bound);
            if (err > bound) {
                print_error("it %u n %u shift %d level %g delta %g a %.6Lg xmax %.4Lg P' %.4g: %.9f vs %.9Lf (err %.3g > %.3g)\n",
                            it, n, to_level, level, delta, r.a, xmax, P, to_dbl(out), ref, err, bound);
            }
            assert_true(err <= bound);
            used++;
        }
    }
    print_message("  random windows: %u compared, worst err/bound %.2f\n", used, worst);
    assert_true(used > 15000u);
}

#if !ASSG_FIXED
/*
 * Demonstration (tests/reference/README.md, GM(1,1)): the textbook form in float32 (raw normal
 * equations and b/a) on the same 1 kHz windows loses orders of magnitude.
 */
static float naive_float_predict(const float *x, unsigned n, float delta)
{
    float x1 = x[0], sz = 0.0f, sy = 0.0f, szz = 0.0f, szy = 0.0f, det, a, b, ba, k;
    const float nn = (float)(n - 1u);
    unsigned i;
    for (i = 1u; i < n; i++) {
        const float p = x1;
        float z;
        x1 += x[i];
        z = 0.5f * (x1 + p);
        sz += z;
        sy += x[i];
        szz += z * z;
        szy += z * x[i];
    }
    det = nn * szz - sz * sz;
    a = (sz * sy - nn * szy) / det;
    b = (szz * sy - sz * szy) / det;
    ba = b / a;
    k = (float)n + delta;
    return ((x[0] - ba) * expf(-a * (k - 1.0f)) + ba) - ((x[0] - ba) * expf(-a * (k - 2.0f)) + ba);
}

static void test_gm11_naive_float_form_should_lose_precision_at_1khz(void **state)
{
    float x[NS];
    double worst_naive = 0.0, worst_ours = 0.0;
    unsigned i;
    (void)state;
    for (i = 0u; i < NS; i++) {
        x[i] = (float)(250.0 + 100.0 * sin(2.0 * 3.14159265358979323846 * 1.0 * (double)i / 1000.0 + 0.3));
    }
    for (i = 0u; i + 8u <= NS; i += 7u) {
        assg_gm11_t g;
        assg_real_t w[8];
        unsigned j;
        long double ref;
        init_gm(&g, 8u, ASSG_GM11_SHIFT_NONE, 0.0);
        for (j = 0u; j < 8u; j++) {
            w[j] = x[i + j];
            assert_int_equal(assg_gm11_push(&g, w[j]), ASSG_OK);
        }
        assert_int_equal(assg_gm11_fit(&g), ASSG_OK);
        ref = ref_case(w, 8u, ASSG_GM11_SHIFT_NONE, 0.0, 1.0L, NULL, NULL, NULL);
        worst_naive = fmax(worst_naive, fabs((double)naive_float_predict(&x[i], 8u, 1.0f) - (double)ref) / (double)ref);
        worst_ours = fmax(worst_ours, fabs(predict_d(&g, 1.0) - (double)ref) / (double)ref);
    }
    print_message("  1 kHz, n = 8, delta = 1: naive float relative error %.3g, this module %.3g\n", worst_naive,
                  worst_ours);
    assert_true(worst_ours < 2e-7);
    assert_true(worst_naive > 1e-5);
}
#endif

/* ---- agreement between the builds ----------------------------------------- */
/*
 * Both builds see the same inputs (on a 2^-15 grid: exact in Q16.16 and in
 * float) and compare with the same long-double reference, each within half
 * of the agreement tolerance, so |fixed - float| <= AGREE (measured on the
 * 1 kHz sinusoids of docs/gm11.md: 4.6e-5, 3 LSB).
 */
#define AGREE 1e-4
static void test_gm11_predict_should_agree_between_float_and_fixed_builds(void **state)
{
    double x[16];
    assg_gm11_t g;
    unsigned i, j, k;
    (void)state;
    for (i = 0u; i < 16u; i++) {
        const double v = 250.0 + 100.0 * sin(2.0 * 3.14159265358979323846 * 1.0 * (double)(i + 100u) / 1000.0);
        x[i] = floor(v * 32768.0 + 0.5) / 32768.0; /* 24 significant bits: exact in both builds */
    }
    for (k = 0u; k < 3u; k++) {
        const unsigned n = k_ns[k];
        init_gm(&g, n, ASSG_GM11_SHIFT_NONE, 0.0);
        push_all(&g, x, n);
        assert_int_equal(assg_gm11_fit(&g), ASSG_OK);
        for (j = 0u; j < 4u; j++) {
            const long double ref = ref_case(window_of(&g), n, ASSG_GM11_SHIFT_NONE, 0.0,
                                             (long double)k_deltas[j], NULL, NULL, NULL);
            assert_true(fabs(predict_d(&g, k_deltas[j]) - (double)ref) <= 0.5 * AGREE);
        }
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_gm11_init_should_reject_invalid_configs),
        cmocka_unit_test(test_gm11_functions_should_refuse_null_and_uninitialised_instances),
        cmocka_unit_test(test_gm11_fit_should_return_not_ready_until_the_window_is_full),
        cmocka_unit_test(test_gm11_predict_should_fail_before_the_first_fit),
        cmocka_unit_test(test_gm11_predict_should_reject_delta_out_of_range),
#if !ASSG_FIXED
        cmocka_unit_test(test_gm11_push_should_reject_non_finite_input_and_keep_the_window),
#endif
        cmocka_unit_test(test_gm11_push_should_keep_only_the_last_n_samples),
        cmocka_unit_test(test_gm11_fit_should_depend_only_on_the_window_after_long_streams),
#if ASSG_FIXED && defined(__SIZEOF_INT128__)
        cmocka_unit_test(test_gm11_fixed_fit_should_equal_the_exact_integer_reference),
#endif
        cmocka_unit_test(test_gm11_fit_should_reproduce_published_vector_v1),
        cmocka_unit_test(test_gm11_fit_should_reproduce_published_vector_v2),
        cmocka_unit_test(test_gm11_predict_should_match_the_reference_on_a_1khz_sinusoid),
        cmocka_unit_test(test_gm11_predict_should_match_the_reference_on_ramps),
        cmocka_unit_test(test_gm11_predict_should_match_the_reference_on_noisy_data),
        cmocka_unit_test(test_gm11_predict_should_match_the_reference_with_to_level_shift),
        cmocka_unit_test(test_gm11_predict_should_translate_with_the_data_under_to_level),
        cmocka_unit_test(test_gm11_fit_should_predict_constant_data_exactly),
        cmocka_unit_test(test_gm11_fit_should_reject_non_positive_data_without_shift_and_hold),
        cmocka_unit_test(test_gm11_fit_should_report_singular_only_below_the_precision_of_the_build),
        cmocka_unit_test(test_gm11_predict2_should_equal_two_single_predictions),
        cmocka_unit_test(test_gm11_predict_should_saturate_and_report_an_exploding_model),
        cmocka_unit_test(test_gm11_predict_should_stay_within_the_error_model_on_random_windows),
#if !ASSG_FIXED
        cmocka_unit_test(test_gm11_naive_float_form_should_lose_precision_at_1khz),
#endif
        cmocka_unit_test(test_gm11_predict_should_agree_between_float_and_fixed_builds),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
