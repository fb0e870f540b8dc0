/*
 * Scalar layer: edge-value tables (+-1 LSB, min, max, carries) for the Q
 * arithmetic against exact integer/long-double references and against
 * libfixmath's saturating Q16.16 operations; saturation counting; the float
 * build's saturating conversions and division.
 */
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <stdint.h>
#include <cmocka.h>
#include <float.h>
#include <stdlib.h>
#include <string.h>
#include "assg/scalar.h"
#include "test_util.h"
#if ASSG_FIXED
#include <libfixmath/fix16.h>
#endif

static void test_sign_and_sat_unit_should_follow_eqs_14_and_22(void **state)
{
    (void)state;
    assert_near(tr(assg_sign(R(-3.0))), -1.0, 0.0);
    assert_near(tr(assg_sign(R(0.0))), 0.0, 0.0);
    assert_near(tr(assg_sign(R(1e-4))), 1.0, 0.0);
    assert_near(tr(assg_sat_unit(R(2.5))), 1.0, 0.0);
    assert_near(tr(assg_sat_unit(R(-7.0))), -1.0, 0.0);
    assert_near(tr(assg_sat_unit(R(0.25))), 0.25, 0.0);
    assert_near(tr(assg_clamp(R(5.0), R(-1.0), R(2.0))), 2.0, 0.0);
    assert_near(tr(assg_clamp(R(-5.0), R(-1.0), R(2.0))), -1.0, 0.0);
}

/* assg_clamp is total: NaN (float build) goes to clamp(0, lo, hi), the safe output's value, and
 * never passes through; infinities go to the nearer limit.  The old clamp returned a NaN x as is. */
static void test_clamp_should_map_nan_to_zero_clamped_into_the_limits(void **state)
{
    (void)state;
    assert_near(tr(assg_clamp(R(1.5), R(-1.0), R(2.0))), 1.5, 0.0);
    assert_near(tr(assg_clamp(R(-1.0), R(-1.0), R(2.0))), -1.0, 0.0);
    assert_near(tr(assg_clamp(R(2.0), R(-1.0), R(2.0))), 2.0, 0.0);
#if !ASSG_FIXED
    {
        const float nan = (float)NAN;
        assert_true(assg_clamp(nan, -1.0f, 2.0f) == 0.0f);  /* 0 inside the limits: 0 */
        assert_true(assg_clamp(nan, 5.0f, 495.0f) == 5.0f); /* 0 below: the lower limit */
        assert_true(assg_clamp(nan, -9.0f, -3.0f) == -3.0f); /* 0 above: the upper limit */
        assert_true(assg_clamp(nan, 0.0f, 0.0f) == 0.0f);
        assert_true(assg_sat_unit(nan) == 0.0f);
        assert_true(assg_clamp((float)INFINITY, -1.0f, 2.0f) == 2.0f);
        assert_true(assg_clamp(-(float)INFINITY, -1.0f, 2.0f) == -1.0f);
    }
#endif
}

static void test_expm1_should_match_libm_over_its_range(void **state)
{
    assg_sat_t sat = 0;
    double x, worst = 0.0;
    (void)state;
    for (x = -15.9; x < 2.8; x += 0.0137) {
        const assg_coef_t c = C(x);
        const double got = tc(assg_c_expm1(c, &sat));
        const double want = expm1(tc(c));
        const double err = fabs(got - want) / (fabs(want) > 1.0 ? fabs(want) : 1.0);
        if (err > worst) worst = err;
    }
    /* tiny arguments keep full relative precision (the reason for expm1) */
    for (x = -1e-4; x < 1e-4; x += 3.1e-6) {
        const assg_coef_t c = C(x);
        const double got = tc(assg_c_expm1(c, &sat));
        assert_near(got, expm1(tc(c)), ASSG_FIXED ? 2.0 / 134217728.0 : 1e-7 * fabs(x) + 1e-12);
    }
    assert_int_equal(sat, 0u);
    assert_near(worst, 0.0, ASSG_FIXED ? 3e-8 : 2e-7);
    assert_near(tc(assg_c_exp(C(0.5), &sat)), exp(tc(C(0.5))), ASSG_FIXED ? 3e-8 : 2e-7);
    /* saturates (and counts) beyond the format */
    (void)assg_c_expm1(C(ASSG_FIXED ? 2.9 : 90.0), &sat);
    assert_int_equal(sat, 1u);
}

#if ASSG_FIXED
static const int32_t edge[] = {
    0, 1, -1, 2, -2, 0x7FFF, 0x8000, 0xFFFF, 0x10000, -0x10000, 0x10001, -0x10001, 0x18000, -0x18000,
    0x7FFFFFFF, -0x7FFFFFFF, INT32_MIN, 0x7FFFFFFE, INT32_MIN + 1, 0x40000000, -0x40000000, 0x00B504F3,
    -0x00B504F3, 0x00B504F4, 123456789, -987654321, 0x55555555, 46341 << 8
};
#define N_EDGE (sizeof edge / sizeof edge[0])

static int64_t clamp64(int64_t x, assg_sat_t *sat)
{
    if (x > INT32_MAX) { (*sat)++; return INT32_MAX; }
    if (x < INT32_MIN) { (*sat)++; return INT32_MIN; }
    return x;
}

/* round(p / 2^n), ties away from zero, computed in long double (exact for |p| < 2^64) */
static int64_t ref_round_shift(long double p, int n)
{
    const long double q = p / (long double)((int64_t)1 << n);
    return (int64_t)(q >= 0 ? floorl(q + 0.5L) : -floorl(-q + 0.5L));
}

static void test_q16_add_sub_should_saturate_exactly_at_the_edges(void **state)
{
    size_t i, j;
    (void)state;
    for (i = 0; i < N_EDGE; i++) {
        for (j = 0; j < N_EDGE; j++) {
            assg_sat_t got_sat = 0, want_sat = 0;
            const int64_t want_add = clamp64((int64_t)edge[i] + edge[j], &want_sat);
            const int64_t want_sub = clamp64((int64_t)edge[i] - edge[j], &want_sat);
            assert_true(assg_add(edge[i], edge[j], &got_sat) == want_add);
            assert_true(assg_sub(edge[i], edge[j], &got_sat) == want_sub);
            assert_int_equal(got_sat, want_sat);
            /* libfixmath's saturating add agrees */
            assert_true(assg_add(edge[i], edge[j], &got_sat) == fix16_sadd(edge[i], edge[j]) ||
                        want_add == INT32_MIN);
        }
    }
}

static void test_q16_mul_should_round_to_nearest_and_saturate(void **state)
{
    size_t i, j;
    (void)state;
    for (i = 0; i < N_EDGE; i++) {
        for (j = 0; j < N_EDGE; j++) {
            assg_sat_t got_sat = 0, want_sat = 0;
            const int64_t want = clamp64(ref_round_shift((long double)edge[i] * edge[j], 16), &want_sat);
            const int32_t got = assg_mul(edge[i], edge[j], &got_sat);
            assert_true(got == want);
            assert_int_equal(got_sat, want_sat);
            if (want_sat == 0u) { /* libfixmath rounds to nearest too: within 1 LSB (ties differ) */
                const int32_t lf = fix16_smul(edge[i], edge[j]);
                assert_true(llabs((long long)lf - got) <= 1);
            }
        }
    }
}

static void test_q16_div_should_round_and_saturate_division_by_zero(void **state)
{
    size_t i, j;
    (void)state;
    for (i = 0; i < N_EDGE; i++) {
        for (j = 0; j < N_EDGE; j++) {
            assg_sat_t got_sat = 0, want_sat = 0;
            int64_t want;
            const int32_t got = assg_div(edge[i], edge[j], &got_sat);
            if (edge[j] == 0) {
                want = edge[i] > 0 ? INT32_MAX : (edge[i] < 0 ? INT32_MIN : 0);
                want_sat = 1;
            } else {
                const long double q = (long double)edge[i] * 65536.0L / edge[j];
                want = clamp64((int64_t)(q >= 0 ? floorl(q + 0.5L) : -floorl(-q + 0.5L)), &want_sat);
            }
            assert_true(got == want);
            assert_int_equal(got_sat, want_sat);
            if (want_sat == 0u && edge[j] != 0) {
                assert_true(llabs((long long)fix16_sdiv(edge[i], edge[j]) - got) <= 1);
            }
        }
    }
}

static void test_q16_neg_abs_should_saturate_the_minimum(void **state)
{
    assg_sat_t sat = 0;
    (void)state;
    assert_true(assg_neg(INT32_MIN, &sat) == INT32_MAX);
    assert_true(assg_abs(INT32_MIN, &sat) == INT32_MAX);
    assert_int_equal(sat, 2u);
    assert_true(assg_neg(-5, &sat) == 5);
    assert_true(assg_abs(INT32_MAX, &sat) == INT32_MAX);
    assert_int_equal(sat, 2u);
}

static void test_q16_from_float_should_round_and_count_saturation(void **state)
{
    assg_sat_t sat = 0;
    (void)state;
    assert_true(assg_from_float(1.0f, &sat) == 65536);
    assert_true(assg_from_float(-1.5f, &sat) == -98304);
    assert_true(assg_from_float(1.0f / 65536.0f, &sat) == 1);
    assert_true(assg_from_float(0.6f / 65536.0f, &sat) == 1);   /* rounds up */
    assert_true(assg_from_float(-0.6f / 65536.0f, &sat) == -1);
    assert_true(assg_from_float(-32768.0f, &sat) == INT32_MIN); /* exact minimum: no saturation */
    /* no double rounding: an exact odd Q value above 2^23 LSB stays itself (s + 0.5f in binary32 rounded
     * it to the even neighbour), and the float just below one half LSB rounds down, not up */
    assert_true(assg_from_float(128.0f + 3.0f / 65536.0f, &sat) == 8388611);
    assert_true(assg_from_float(-(128.0f + 3.0f / 65536.0f), &sat) == -8388611);
    assert_true(assg_from_float(nextafterf(0.5f, 0.0f) / 65536.0f, &sat) == 0);
    assert_true(assg_c_from_float(nextafterf(0.5f, 0.0f) / 134217728.0f, &sat) == 0);
    assert_int_equal(sat, 0u);
    assert_true(assg_from_float(40000.0f, &sat) == INT32_MAX);
    assert_true(assg_from_float(-40000.0f, &sat) == INT32_MIN);
    assert_true(assg_from_float(NAN, &sat) == 0);
    assert_true(assg_from_float(INFINITY, &sat) == INT32_MAX);
    assert_int_equal(sat, 4u);
}

static void test_q_accumulator_ops_should_be_exact_or_within_one_lsb(void **state)
{
    assg_sat_t sat = 0;
    size_t i, j;
    (void)state;
    for (i = 0; i < N_EDGE; i++) {
        for (j = 0; j < N_EDGE; j++) {
            /* a product of two Q16.16 is exact in Q32.32 */
            const assg_acc_t p = assg_acc_mac(0, edge[i], edge[j], &sat);
            assert_true(p == (int64_t)edge[i] * edge[j]);
            /* acc * real -> real with rounding: within 1 LSB of the exact value */
            {
                assg_sat_t s1 = 0, s2 = 0;
                const assg_acc_t a = (assg_acc_t)edge[i] * 4099 + edge[j];
                const int32_t got = assg_acc_mul_real(a, edge[j], &s1);
                const int64_t want = clamp64(ref_round_shift((long double)a * edge[j], 32), &s2);
                assert_true(s1 == s2);
                assert_true(llabs((long long)got - want) <= 1);
            }
            /* acc * coef -> acc */
            {
                assg_sat_t s1 = 0;
                const assg_acc_t a = (assg_acc_t)edge[i] * 1021;
                const assg_acc_t got = assg_acc_mul_coef(a, edge[j], &s1);
                const long double want = (long double)a * edge[j] / 134217728.0L;
                if (fabsl(want) < 9.0e18L) {
                    assert_int_equal(s1, 0u);
                    assert_true(fabsl((long double)got - want) <= 1.0L + fabsl(want) * 1e-18L);
                } else {
                    assert_int_equal(s1, 1u);
                }
            }
        }
    }
    assert_int_equal(sat, 0u);
    /* saturating accumulation */
    assert_true(assg_acc_add(INT64_MAX - 1, 5, &sat) == INT64_MAX);
    assert_true(assg_acc_sub(INT64_MIN + 1, 5, &sat) == INT64_MIN);
    assert_int_equal(sat, 2u);
}

static void test_q_sqrt_should_be_the_exact_floor(void **state)
{
    assg_sat_t sat = 0;
    size_t i;
    (void)state;
    for (i = 0; i < N_EDGE; i++) {
        const int32_t x = edge[i] < 0 ? -(edge[i] + 1) : edge[i];
        const uint64_t r = (uint64_t)assg_sqrt(x);
        assert_true(r * r <= ((uint64_t)x << 16) && (r + 1) * (r + 1) > ((uint64_t)x << 16));
        {
            const assg_acc_t a = (assg_acc_t)x * 77777;
            const uint64_t q = (uint64_t)assg_acc_sqrt(a, &sat);
            assert_true(q * q <= (uint64_t)a && (q + 1) * (q + 1) > (uint64_t)a);
        }
    }
    assert_int_equal(sat, 0u);
}

static void test_q_ratio_divisions_should_keep_full_precision(void **state)
{
    assg_sat_t sat = 0;
    (void)state;
    /* coef = acc / acc with both near the int64 limits */
    assert_near(tc(assg_c_div_acc(INT64_MAX / 3, INT64_MAX / 2, &sat)), 2.0 / 3.0, 1.0 / 134217728.0);
    assert_near(tc(assg_c_div_acc(-((int64_t)1 << 40), (int64_t)3 << 50, &sat)), -1.0 / 3072.0, 1.0 / 134217728.0);
    assert_near(ta(assg_acc_ratio(R(0.001), R(250.0), &sat)), tr(R(0.001)) / 250.0, 1e-9);
    assert_int_equal(sat, 0u);
    (void)assg_c_div_acc(1, 0, &sat);
    (void)assg_c_div_acc((int64_t)1 << 60, 1, &sat);
    assert_int_equal(sat, 2u);
}
/* double <-> Q16.16 / Q4.27: exact values at the edges, +-1/2 LSB, saturation and NaN */
static void test_q_from_double_should_round_to_nearest_and_saturate(void **state)
{
    const double l16 = ldexp(1.0, -16), l27 = ldexp(1.0, -27);
    assg_sat_t sat = 0;
    (void)state;
    assert_true(assg_from_double(1.0, &sat) == 65536);
    assert_true(assg_from_double(-1.5, &sat) == -98304);
    assert_true(assg_from_double(0.0, &sat) == 0);
    assert_true(assg_from_double(-0.0, &sat) == 0);
    assert_true(assg_from_double(l16, &sat) == 1);
    assert_true(assg_from_double(0.5 * l16, &sat) == 1);          /* tie: away from zero */
    assert_true(assg_from_double(-0.5 * l16, &sat) == -1);
    assert_true(assg_from_double(1.5 * l16, &sat) == 2);
    assert_true(assg_from_double(2.5 * l16, &sat) == 3);
    assert_true(assg_from_double(-2.5 * l16, &sat) == -3);
    assert_true(assg_from_double(nextafter(0.5, 0.0) * l16, &sat) == 0); /* just below 1/2 LSB: no double rounding */
    assert_true(assg_from_double(-nextafter(0.5, 0.0) * l16, &sat) == 0);
    assert_true(assg_from_double(nextafter(0.5, 1.0) * l16, &sat) == 1);
    assert_true(assg_from_double(0.1, &sat) == 6554);              /* 6553.6 */
    assert_true(assg_from_double(-0.1, &sat) == -6554);
    assert_true(assg_from_double(2147483647.0 * l16, &sat) == INT32_MAX); /* the largest value: exact */
    assert_true(assg_from_double(2147483647.49 * l16, &sat) == INT32_MAX);
    assert_true(assg_from_double(-32768.0, &sat) == INT32_MIN);          /* the minimum: exact */
    assert_true(assg_from_double(-2147483648.49 * l16, &sat) == INT32_MIN);
    assert_int_equal(sat, 0u);
    assert_true(assg_from_double(2147483647.5 * l16, &sat) == INT32_MAX); /* rounds to 2^31: saturates */
    assert_true(assg_from_double(-2147483648.5 * l16, &sat) == INT32_MIN);
    assert_true(assg_from_double(1e300, &sat) == INT32_MAX);
    assert_true(assg_from_double(-(double)INFINITY, &sat) == INT32_MIN);
    assert_true(assg_from_double((double)NAN, &sat) == 0);                     /* refused: 0, counted */
    assert_int_equal(sat, 5u);
    /* back to double: exact */
    assert_true(assg_to_double(1) == l16);
    assert_true(assg_to_double(INT32_MIN) == -32768.0);
    assert_true(assg_to_double(INT32_MAX) == 32768.0 - l16);
    assert_true(assg_to_double(-98304) == -1.5);
    assert_true(ASSG_REAL_LSB == l16 && ASSG_COEF_LSB == l27);

    sat = 0;
    assert_true(assg_c_from_double(1.0, &sat) == 134217728);
    assert_true(assg_c_from_double(0.5 * l27, &sat) == 1);
    assert_true(assg_c_from_double(-0.5 * l27, &sat) == -1);
    assert_true(assg_c_from_double(nextafter(0.5, 0.0) * l27, &sat) == 0);
    assert_true(assg_c_from_double(-16.0, &sat) == INT32_MIN);
    assert_true(assg_c_from_double(2147483647.0 * l27, &sat) == INT32_MAX);
    assert_int_equal(sat, 0u);
    assert_true(assg_c_from_double(16.0, &sat) == INT32_MAX);
    assert_true(assg_c_from_double(-16.0 - l27, &sat) == INT32_MIN);
    assert_true(assg_c_from_double((double)NAN, &sat) == 0);
    assert_int_equal(sat, 3u);
    assert_true(assg_c_to_double(INT32_MIN) == -16.0);
    assert_true(assg_c_to_double(-1) == -l27);
    assert_true(assg_acc_to_double(-((int64_t)3 << 31)) == -1.5);
}

/* the integer scalings of the application (ticks, CAN raw values, Q30 factors) */
static void test_q_integer_scalings_should_round_to_nearest_and_saturate(void **state)
{
    assg_sat_t sat = 0;
    (void)state;
    /* round(x * 10000): x = -1/32 mm is -312.5 raw, a tie: away from zero as the float build */
    assert_true(assg_to_int_scaled(-2048, 10000u, 1u, &sat) == -313);
    assert_true(assg_to_int_scaled(2048, 10000u, 1u, &sat) == 313);
    assert_true(assg_to_int_scaled(-2047, 10000u, 1u, &sat) == -312); /* -312.35 */
    assert_true(assg_to_int_scaled(-1, 1u, 1u, &sat) == 0);           /* -1/65536 */
    assert_true(assg_to_int_scaled(-32768, 1u, 1u, &sat) == -1);      /* -0.5 */
    assert_true(assg_to_int_scaled(INT32_MIN, 10000u, 1u, &sat) == -327680000);
    /* round(t * 1e6 / period): 1.5 s at 1000 us is 1500 ticks; 1 LSB of a second at 3 us rounds to 5 */
    assert_true(assg_to_int_scaled(98304, 1000000u, 1000u, &sat) == 1500);
    assert_true(assg_to_int_scaled(1, 1000000u, 3u, &sat) == 5);      /* 5.086 */
    assert_true(assg_to_int_scaled(INT32_MAX, 1000000u, 1u, &sat) == 32767999985LL); /* 32767999984.74 */
    assert_int_equal(sat, 0u);
    assert_true(assg_to_int_scaled(5, 1u, 0u, &sat) == 0);
    assert_int_equal(sat, 1u);

    sat = 0;
    assert_true(assg_scale(65536, 1000000u, 1000u, &sat) == 1000 * 65536); /* den | num: the exact product */
    assert_true(assg_scale(3, 1u, 2u, &sat) == 2);                   /* 1.5 LSB */
    assert_true(assg_scale(-3, 1u, 2u, &sat) == -2);
    assert_true(assg_scale(-5, 2u, 3u, &sat) == -3);                 /* -3.33 */
    assert_int_equal(sat, 0u);
    assert_true(assg_scale(INT32_MAX, 3u, 2u, &sat) == INT32_MAX);
    assert_true(assg_scale(INT32_MIN, 2u, 1u, &sat) == INT32_MIN);
    assert_true(assg_scale(7, 1u, 0u, &sat) == 0);
    assert_int_equal(sat, 3u);

    sat = 0;
    assert_true(assg_from_ratio(-1, 10000, &sat) == -7);             /* -6.5536 LSB */
    assert_true(assg_from_ratio(10000000, 10000, &sat) == 1000 * 65536);
    assert_true(assg_from_ratio(1, 131072, &sat) == 1);              /* 1/2 LSB: away from zero */
    assert_true(assg_from_ratio(-1, 131072, &sat) == -1);
    assert_int_equal(sat, 0u);
    assert_true(assg_from_ratio(40000, 1, &sat) == INT32_MAX);
    assert_int_equal(sat, 1u);

    sat = 0;
    assert_true(assg_mul_q(65536, 1 << 29, 30u, &sat) == 32768);     /* 1 * 0.5 */
    assert_true(assg_mul_q(-3, 1 << 29, 30u, &sat) == -2);           /* -1.5 LSB */
    assert_true(assg_mul_q(INT32_MIN, -(1 << 30), 30u, &sat) == INT32_MAX); /* -(-32768): saturates */
    assert_int_equal(sat, 1u);

    sat = 0;
    assert_true(assg_to_q(98304, 16u, &sat) == 98304);
    assert_true(assg_to_q(3, 15u, &sat) == 2);                       /* 1.5: away from zero */
    assert_true(assg_to_q(-3, 15u, &sat) == -2);
    assert_true(assg_to_q(-3, 17u, &sat) == -6);
    assert_true(assg_from_q(-6, 17u, &sat) == -3);
    assert_true(assg_from_q(-3, 17u, &sat) == -2);                   /* -1.5 LSB */
    assert_true(assg_from_q(5, 15u, &sat) == 10);
    assert_int_equal(sat, 0u);
    assert_true(assg_to_q(INT32_MAX, 17u, &sat) == INT32_MAX);
    assert_true(assg_from_q(INT32_MIN, 15u, &sat) == INT32_MIN);
    assert_int_equal(sat, 2u);
}
#else
static void test_float_division_by_zero_should_saturate_and_count(void **state)
{
    assg_sat_t sat = 0;
    (void)state;
    assert_true(assg_div(1.0f, 0.0f, &sat) == FLT_MAX);
    assert_true(assg_div(-1.0f, 0.0f, &sat) == -FLT_MAX);
    assert_true(assg_div(0.0f, 0.0f, &sat) == 0.0f);
    assert_int_equal(sat, 3u);
    assert_true(assg_div(1.0f, 4.0f, &sat) == 0.25f);
    assert_true(assg_div(FLT_MAX, 0.5f, &sat) == FLT_MAX);
    assert_int_equal(sat, 4u);
}

static void test_float_from_float_should_clip_non_finite_values(void **state)
{
    assg_sat_t sat = 0;
    (void)state;
    assert_true(assg_from_float(NAN, &sat) == 0.0f);
    assert_true(assg_from_float(INFINITY, &sat) == FLT_MAX);
    assert_true(assg_from_float(-INFINITY, &sat) == -FLT_MAX);
    assert_int_equal(sat, 3u);
    assert_true(assg_from_float(1.5f, &sat) == 1.5f);
    assert_int_equal(assg_is_finite(NAN), 0);
    assert_int_equal(assg_is_finite(1.0f), 1);
}
/* double -> binary32: IEEE rounding (ties to even); NaN refused (0, counted); beyond FLT_MAX saturates */
static void test_float_from_double_should_round_and_refuse_nan(void **state)
{
    assg_sat_t sat = 0;
    (void)state;
    assert_true(assg_from_double(0.1, &sat) == 0.1f);
    assert_true(assg_from_double(-1.5, &sat) == -1.5f);
    assert_true(assg_from_double(1.0 + ldexp(1.0, -24), &sat) == 1.0f);                  /* tie: to even */
    assert_true(assg_from_double(1.0 + 3.0 * ldexp(1.0, -24), &sat) == 1.0f + ldexpf(1.0f, -22)); /* tie: to even */
    assert_true(assg_from_double(1.0 + ldexp(1.0, -24) + ldexp(1.0, -40), &sat) == 1.0f + ldexpf(1.0f, -23));
    assert_true(assg_from_double((double)FLT_MAX, &sat) == FLT_MAX);
    assert_true(assg_from_double(-(double)FLT_MAX, &sat) == -FLT_MAX);
    assert_int_equal(sat, 0u);
    assert_true(assg_from_double(1e39, &sat) == FLT_MAX);
    assert_true(assg_from_double(-(double)INFINITY, &sat) == -FLT_MAX);
    assert_true(assg_from_double((double)NAN, &sat) == 0.0f);
    assert_int_equal(sat, 3u);
    assert_true(assg_c_from_double((double)NAN, &sat) == 0.0f);
    assert_int_equal(sat, 4u);
    assert_true(assg_to_double(0.1f) == (double)0.1f);
    assert_true(assg_c_to_double(-0.25f) == -0.25);
    assert_true(ASSG_REAL_LSB == (double)FLT_EPSILON);
}

/* the integer scalings, float build: the same integers as the fixed build where both are exact */
static void test_float_integer_scalings_should_round_to_nearest_and_saturate(void **state)
{
    assg_sat_t sat = 0;
    (void)state;
    assert_true(assg_to_int_scaled(-0.03125f, 10000u, 1u, &sat) == -313); /* -312.5: away from zero */
    assert_true(assg_to_int_scaled(0.03125f, 10000u, 1u, &sat) == 313);
    assert_true(assg_to_int_scaled(8388609.0f, 1u, 1u, &sat) == 8388609);  /* odd, above 2^23: no +0.5 rounding */
    assert_true(assg_to_int_scaled(nextafterf(0.5f, 0.0f), 1u, 1u, &sat) == 0);
    assert_true(assg_to_int_scaled(1.5f, 1000000u, 1000u, &sat) == 1500);
    assert_true(assg_to_int_scaled(3e9f, 1u, 1u, &sat) == 3000000000LL);
    assert_int_equal(sat, 0u);
    assert_true(assg_to_int_scaled(NAN, 1u, 1u, &sat) == 0);
    assert_true(assg_to_int_scaled(1e30f, 1u, 1u, &sat) == INT64_MAX);
    assert_true(assg_to_int_scaled(1.0f, 1u, 0u, &sat) == 0);
    assert_int_equal(sat, 3u);

    sat = 0;
    assert_true(assg_scale(2.0f, 3u, 4u, &sat) == 1.5f);
    assert_true(assg_from_ratio(-1, 4, &sat) == -0.25f);
    assert_true(assg_mul_q(3.0f, 1 << 29, 30u, &sat) == 1.5f);
    assert_true(assg_to_q(1.5f, 16u, &sat) == 98304);
    assert_true(assg_to_q(-1.5f / 32768.0f, 15u, &sat) == -2);           /* -1.5: away from zero */
    assert_true(assg_from_q(-98304, 16u, &sat) == -1.5f);
    assert_int_equal(sat, 0u);
    assert_true(assg_to_q(1e6f, 16u, &sat) == INT32_MAX);
    assert_true(assg_to_q(NAN, 16u, &sat) == 0);
    assert_true(assg_scale(1.0f, 1u, 0u, &sat) == 0.0f);
    assert_int_equal(sat, 3u);
}
#endif

/* binary32 bits <-> the number types: exact rounding (fixed: q / 2^16 rounded to binary32 must
 * equal the compiler's (float)q / 65536, an exact power-of-two scaling of a correctly rounded
 * int -> float conversion; float build: the identity); NaN, infinities and out of range counted */
static void test_f32_bits_should_round_exactly_and_count_what_the_build_cannot_hold(void **state)
{
    uint32_t i, x = 12345u;
    assg_sat_t sat = 0;
    (void)state;
    for (i = 0; i < 200000u; i++) {
        int32_t q;
        assg_real_t r, back;
        uint32_t bits, ref_bits;
        float ref;
        x = x * 1664525u + 1013904223u;
        q = (int32_t)(((int64_t)x - 2147483648LL) / ((int64_t)1 << (i % 24u))); /* every magnitude, both signs */
        if (i == 0u) {
            q = INT32_MIN + 1;
        }
        ref = (float)q / 65536.0f;
#if ASSG_FIXED
        r = q;
#else
        r = ref;
#endif
        memcpy(&ref_bits, &ref, sizeof ref_bits);
        bits = assg_to_f32_bits(r);
        assert_int_equal(bits, ref_bits);
        back = assg_from_f32_bits(bits, &sat);
#if ASSG_FIXED
        /* back to Q16.16: the nearest, within the binary32 rounding of the way out */
        assert_true(fabs((double)back - (double)ref * 65536.0) <= 0.5);
#else
        assert_true(back == r);
#endif
    }
    assert_int_equal(sat, 0u);
    {
        const float m075 = -0.75f, tiny = 1e-30f, big = 40000.0f, sixteen = 16.0f;
        uint32_t b;
        memcpy(&b, &m075, sizeof b);
        assert_true(assg_from_f32_bits(b, &sat) == (ASSG_FIXED ? -49152 : m075));
        memcpy(&b, &tiny, sizeof b);
        assert_true(assg_from_f32_bits(b, &sat) == (ASSG_FIXED ? 0 : tiny));
        assert_int_equal(sat, 0u);
        assert_true(assg_from_f32_bits(0x7FC00000u, &sat) == 0);               /* NaN: refused, 0 */
        assert_true(assg_from_f32_bits(0x7F800000u, &sat) == ASSG_REAL_MAX);   /* inf */
        assert_true(assg_from_f32_bits(0xFF800000u, &sat) == ASSG_REAL_MIN);   /* -inf */
        assert_true(assg_c_from_f32_bits(0x7FC00000u, &sat) == 0);
        assert_int_equal(sat, 4u);
#if ASSG_FIXED
        memcpy(&b, &big, sizeof b);
        assert_true(assg_from_f32_bits(b, &sat) == INT32_MAX);
        memcpy(&b, &sixteen, sizeof b);
        assert_true(assg_c_from_f32_bits(b, &sat) == INT32_MAX);
        assert_true(assg_c_from_f32_bits(b ^ 0x80000000u, &sat) == INT32_MIN); /* -16 is the minimum: exact */
        assert_int_equal(sat, 6u);
        assert_int_equal(assg_c_to_f32_bits(INT32_MIN), b ^ 0x80000000u);
#else
        (void)big;
        (void)sixteen;
#endif
    }
}

/* integer helpers of both builds */
static void test_i64_div_and_mul_round_should_round_ties_away_from_zero(void **state)
{
    assg_sat_t sat = 0;
    (void)state;
    assert_true(assg_i64_div_round(7, 2, &sat) == 4);
    assert_true(assg_i64_div_round(-7, 2, &sat) == -4);
    assert_true(assg_i64_div_round(5, 3, &sat) == 2);
    assert_true(assg_i64_div_round(-5, 3, &sat) == -2);
    assert_true(assg_i64_div_round(((int64_t)1 << 31) - 1, 2, &sat) == ((int64_t)1 << 30)); /* 32-bit path */
    assert_true(assg_i64_div_round((int64_t)1 << 40, 3, &sat) == 366503875925LL);           /* 64-bit path */
    assert_true(assg_i64_div_round(INT64_MAX / 2, (int64_t)1 << 40, &sat) == 4194304);
    assert_int_equal(sat, 0u);
    assert_true(assg_i64_div_round(1, 0, &sat) == 0);
    assert_true(assg_i64_div_round(1, -3, &sat) == 0);
    assert_int_equal(sat, 2u);
    assert_true(assg_i64_mul_round(3, 1, 1u) == 2);
    assert_true(assg_i64_mul_round(-3, 1, 1u) == -2);
    assert_true(assg_i64_mul_round((int64_t)1 << 30, 1686629713, 30u) == 1686629713);
    assert_true(assg_i64_mul_round(-((int64_t)1 << 29) - 1, 1, 30u) == -1); /* -0.50000000093 */
    assert_true(assg_i64_mul_round(-((int64_t)1 << 29), 1, 30u) == -1);     /* -1/2: away from zero */
    assert_true(assg_i64_mul_round(-((int64_t)1 << 29) + 1, 1, 30u) == 0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_sign_and_sat_unit_should_follow_eqs_14_and_22),
        cmocka_unit_test(test_clamp_should_map_nan_to_zero_clamped_into_the_limits),
        cmocka_unit_test(test_expm1_should_match_libm_over_its_range),
#if ASSG_FIXED
        cmocka_unit_test(test_q16_add_sub_should_saturate_exactly_at_the_edges),
        cmocka_unit_test(test_q16_mul_should_round_to_nearest_and_saturate),
        cmocka_unit_test(test_q16_div_should_round_and_saturate_division_by_zero),
        cmocka_unit_test(test_q16_neg_abs_should_saturate_the_minimum),
        cmocka_unit_test(test_q16_from_float_should_round_and_count_saturation),
        cmocka_unit_test(test_q_accumulator_ops_should_be_exact_or_within_one_lsb),
        cmocka_unit_test(test_q_sqrt_should_be_the_exact_floor),
        cmocka_unit_test(test_q_ratio_divisions_should_keep_full_precision),
        cmocka_unit_test(test_q_from_double_should_round_to_nearest_and_saturate),
        cmocka_unit_test(test_q_integer_scalings_should_round_to_nearest_and_saturate),
#else
        cmocka_unit_test(test_float_division_by_zero_should_saturate_and_count),
        cmocka_unit_test(test_float_from_float_should_clip_non_finite_values),
        cmocka_unit_test(test_float_from_double_should_round_and_refuse_nan),
        cmocka_unit_test(test_float_integer_scalings_should_round_to_nearest_and_saturate),
#endif
        cmocka_unit_test(test_i64_div_and_mul_round_should_round_ties_away_from_zero),
        cmocka_unit_test(test_f32_bits_should_round_exactly_and_count_what_the_build_cannot_hold),
    };
    return cmocka_run_group_tests_name("scalar (" BUILD_NAME ")", tests, NULL, NULL);
}
