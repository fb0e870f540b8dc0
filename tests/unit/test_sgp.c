/*
 * Smart grey predictor: fall-backs until the windows fill, the step-size law
 * of eq. 32 converging to the rule-table values of Tables 1-2, predictions on
 * a ramp, the residual and compensation of eqs. 34 and 41, the ramp-in of
 * the prediction, bad input.
 */
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <stdint.h>
#include <cmocka.h>
#include <string.h>
#include "assg/sgp.h"
#include "assg_test_cfg.h"
#include "test_util.h"

static void test_sgp_init_should_reject_invalid_configs(void **state)
{
    assg_sgp_t s;
    assg_sgp_cfg_t c;
    (void)state;
    c = assg_test_sgp_cfg();
    assert_int_equal(assg_sgp_init(NULL, &c), ASSG_ERR_NULL);
    assert_int_equal(assg_sgp_init(&s, NULL), ASSG_ERR_NULL);
    c = assg_test_sgp_cfg(); c.delta_min = R(0.0);
    assert_int_equal(assg_sgp_init(&s, &c), ASSG_ERR_CONFIG);
    c = assg_test_sgp_cfg(); c.delta_max = R(40.0);
    assert_int_equal(assg_sgp_init(&s, &c), ASSG_ERR_CONFIG);
    c = assg_test_sgp_cfg(); c.delta_init = R(6.0);
    assert_int_equal(assg_sgp_init(&s, &c), ASSG_ERR_CONFIG);
    c = assg_test_sgp_cfg(); c.gamma_c[2] = R(0.2);      /* not ascending */
    assert_int_equal(assg_sgp_init(&s, &c), ASSG_ERR_CONFIG);
    c = assg_test_sgp_cfg(); c.gamma_c[3] = R(1.0);      /* gamma = 1 would freeze delta */
    assert_int_equal(assg_sgp_init(&s, &c), ASSG_ERR_CONFIG);
    c = assg_test_sgp_cfg(); c.e_scale = R(0.0);
    assert_int_equal(assg_sgp_init(&s, &c), ASSG_ERR_CONFIG);
    c = assg_test_sgp_cfg(); c.preview = R(1.5);
    assert_int_equal(assg_sgp_init(&s, &c), ASSG_ERR_CONFIG);
    c = assg_test_sgp_cfg(); c.pred_weight = R(-0.1);
    assert_int_equal(assg_sgp_init(&s, &c), ASSG_ERR_CONFIG);
    c = assg_test_sgp_cfg(); c.pred_weight = R(1.01);
    assert_int_equal(assg_sgp_init(&s, &c), ASSG_ERR_CONFIG);
    c = assg_test_sgp_cfg(); c.gm1.n = 3u;               /* GM(1,1) needs n >= 4 */
    assert_int_equal(assg_sgp_init(&s, &c), ASSG_ERR_CONFIG);
    c = assg_test_sgp_cfg(); c.dt_us = 0u;
    assert_int_equal(assg_sgp_init(&s, &c), ASSG_ERR_CONFIG);
    c = assg_test_sgp_cfg();
    assert_int_equal(assg_sgp_init(&s, &c), ASSG_OK);
}

static void test_sgp_step_should_fall_back_until_the_window_is_full(void **state)
{
    assg_sgp_t s;
    assg_sgp_cfg_t c = assg_test_sgp_cfg();
    assg_sgp_info_t in;
    assg_real_t yh, rh, du;
    int k;
    (void)state;
    assert_int_equal(assg_sgp_init(&s, &c), ASSG_OK);
    for (k = 0; k < 7; k++) {
        const assg_real_t y = R(200.0 + 0.3 * k);
        assert_int_equal(assg_sgp_step(&s, R(250.0), y, &yh, &rh, &du, &in), ASSG_OK);
        assert_true(yh == y);
        assert_near(tr(du), 0.0, 0.0);
        assert_int_equal(in.gm1_status, ASSG_ERR_NOT_READY);
    }
    assert_int_equal(assg_sgp_step(&s, R(250.0), R(202.1), &yh, &rh, &du, &in), ASSG_OK);
    assert_int_equal(in.gm1_status, ASSG_OK);
}

/* With e = 0 and de = 0 APS gives M (Table 1, row Z, column Z) and, with a
 * zero residual, AEF gives L (Table 2, Z/Z), so eq. 32 makes delta converge
 * geometrically: delta(k) - M = gamma_L^k (delta(0) - M). */
static void test_sgp_delta_should_follow_eq32_towards_the_table_value(void **state)
{
    assg_sgp_t s;
    assg_sgp_cfg_t c = assg_test_sgp_cfg();
    assg_sgp_info_t in;
    assg_real_t yh, rh, du;
    const double m = 3.0, gl = tr(c.gamma_c[3]);
    double d = 2.0;
    int k;
    (void)state;
    c.gm1.n = 16u; /* keep the residual path silent: no prediction for 15 samples */
    assert_int_equal(assg_sgp_init(&s, &c), ASSG_OK);
    for (k = 0; k < 15; k++) {
        assert_int_equal(assg_sgp_step(&s, R(250.0), R(250.0), &yh, &rh, &du, &in), ASSG_OK);
        d = gl * d + (1.0 - gl) * m;
        assert_near(tr(in.delta_as), m, 16 * REAL_LSB);
        assert_near(tr(in.gamma), gl, 4 * REAL_LSB);
        assert_near(tr(in.delta), d, 64 * REAL_LSB);
    }
}

/* A large positive error with zero derivative is row BP, column Z of Table 1: S. */
static void test_sgp_aps_should_pick_table1_row_bp_column_z(void **state)
{
    assg_sgp_t s;
    assg_sgp_cfg_t c = assg_test_sgp_cfg();
    assg_sgp_info_t in;
    assg_real_t yh, rh, du;
    (void)state;
    assert_int_equal(assg_sgp_init(&s, &c), ASSG_OK);
    assert_int_equal(assg_sgp_step(&s, R(260.0), R(250.0), &yh, &rh, &du, &in), ASSG_OK); /* e = 10 > e_scale */
    assert_near(tr(in.delta_as), 2.0, 16 * REAL_LSB);  /* S = second of five centres on [1, 5] */
    assert_int_equal(assg_sgp_reset(&s), ASSG_OK);
    assert_int_equal(assg_sgp_step(&s, R(240.0), R(250.0), &yh, &rh, &du, &in), ASSG_OK); /* row LN, column Z: M */
    assert_near(tr(in.delta_as), 3.0, 16 * REAL_LSB);
}

/* Textbook GM(1,1) in double (the recipe in tests/reference/README.md) on x[0..n-1] shifted so that
 * its minimum is `level`, evaluated at sample n + delta, shifted back. */
static double ref_gm11(const double *x, int n, double level, double delta)
{
    double mn = x[0], x0[16], x1 = 0.0, z, szz = 0, sz = 0, sy = 0, szy = 0, a, b, det;
    int k, m = n - 1;
    for (k = 1; k < n; k++) if (x[k] < mn) mn = x[k];
    for (k = 0; k < n; k++) x0[k] = x[k] - mn + level;
    x1 = x0[0];
    for (k = 1; k < n; k++) {
        z = x1 + 0.5 * x0[k]; /* (x1(k) + x1(k-1)) / 2 */
        x1 += x0[k];
        szz += z * z; sz += z; sy += x0[k]; szy += z * x0[k];
    }
    /* least squares of x0(k) = -a z(k) + b */
    det = m * szz - sz * sz;
    a = -(m * szy - sz * sy) / det;
    b = (sy * szz - sz * szy) / det;
    return (1.0 - exp(a)) * (x0[0] - b / a) * exp(-a * (n + delta - 1.0)) - level + mn;
}

static void test_sgp_step_should_extrapolate_a_ramp_and_the_reference(void **state)
{
    assg_sgp_t s;
    assg_sgp_cfg_t c = assg_test_sgp_cfg();
    assg_sgp_info_t in;
    assg_real_t yh, rh, du;
    int k;
    (void)state;
    double hist[40];
    assert_int_equal(assg_sgp_init(&s, &c), ASSG_OK);
    for (k = 0; k < 40; k++) {
        const double y = 150.0 + 0.3 * k, r = 151.0 + 0.3 * k;
        assert_int_equal(assg_sgp_step(&s, R(r), R(y), &yh, &rh, &du, &in), ASSG_OK);
        hist[k] = tr(R(y));
        if (k >= 8) {
            /* the weight of the prediction while it ramps in: the first fit is at k = 7 */
            const double w = (k - 6 < (int)ASSG_SGP_RAMP) ? (double)(k - 6) / ASSG_SGP_RAMP : 1.0;
            /* GM(1,1) of the last 8 samples, as an independent double model, blended in with w */
            assert_near(tr(yh), y + w * (ref_gm11(&hist[k - 7], 8, 100.0, tr(in.delta)) - y), 1e-4);
            /* which, on a shifted ramp, is close to linear extrapolation */
            assert_near(tr(yh), y + w * 0.3 * tr(in.delta), 0.02);
            /* the reference is carried to the same horizon */
            assert_near(tr(rh), r + 0.3 * tr(in.delta), 1e-3 + 64 * REAL_LSB);
            /* eq. 34: the residual of the one-step prediction made at k - 1 */
            if (k >= 9) {
                assert_near(tr(in.resid), hist[k] - ref_gm11(&hist[k - 8], 8, 100.0, 1.0), 1e-4);
            }
        }
    }
}

/* not in the paper: pred_weight scales the prediction in yhat; 0 switches it off exactly */
static void test_sgp_pred_weight_should_scale_the_prediction_and_zero_should_give_y(void **state)
{
    assg_sgp_t s0, sh, s1;
    assg_sgp_cfg_t c0 = assg_test_sgp_cfg(), ch = assg_test_sgp_cfg(), c1 = assg_test_sgp_cfg();
    assg_real_t yh0, yhh, yh1, rh, du;
    int k;
    (void)state;
    c0.pred_weight = R(0.0);
    ch.pred_weight = R(0.5);
    assert_int_equal(assg_sgp_init(&s0, &c0), ASSG_OK);
    assert_int_equal(assg_sgp_init(&sh, &ch), ASSG_OK);
    assert_int_equal(assg_sgp_init(&s1, &c1), ASSG_OK);
    for (k = 0; k < 40; k++) {
        const double y = 150.0 + 0.3 * k, r = 151.0 + 0.3 * k;
        assert_int_equal(assg_sgp_step(&s0, R(r), R(y), &yh0, &rh, &du, NULL), ASSG_OK);
        assert_int_equal(assg_sgp_step(&sh, R(r), R(y), &yhh, &rh, &du, NULL), ASSG_OK);
        assert_int_equal(assg_sgp_step(&s1, R(r), R(y), &yh1, &rh, &du, NULL), ASSG_OK);
        assert_true(yh0 == R(y)); /* off: the controller sees the measurement itself */
        /* half the weight: half the step from y to the full prediction */
        assert_near(tr(yhh), y + 0.5 * (tr(yh1) - y), 4 * REAL_LSB + 1e-9);
        if (k >= 24) {
            assert_true(tr(yh1) - y > 0.1); /* the full prediction is ahead of y on this ramp */
        }
    }
}

static void test_sgp_step_should_compensate_with_eq41_and_its_limit(void **state)
{
    assg_sgp_t s;
    assg_sgp_cfg_t c = assg_test_sgp_cfg();
    assg_sgp_info_t in;
    assg_real_t yh, rh, du;
    int k, seen = 0, good = 0;
    (void)state;
    c.comp_limit = R(0.5);
    assert_int_equal(assg_sgp_init(&s, &c), ASSG_OK);
    for (k = 0; k < 60; k++) {
        /* a ramp with an oscillating disturbance on top */
        const double y = 150.0 + 0.2 * k + ((k > 20) ? 0.4 * sin(0.7 * k) : 0.0);
        assert_int_equal(assg_sgp_step(&s, R(150.0), R(y), &yh, &rh, &du, &in), ASSG_OK);
        good = (in.gm2_status == ASSG_OK) ? good + 1 : 0;
        if (in.gm2_status == ASSG_OK) {
            /* eq. 41 with the ramp-in weight w2 = min(good, R) / R */
            const double w2 = (good < (int)ASSG_SGP_RAMP) ? (double)good / ASSG_SGP_RAMP : 1.0;
            const double want = -2.0 * w2 * tr(in.resid_hat);
            const double lim = want > 0.5 ? 0.5 : (want < -0.5 ? -0.5 : want);
            assert_near(tr(du), lim, 8 * REAL_LSB);
            seen |= (fabs(want) > 0.5) ? 2 : 1;
        }
    }
    assert_int_equal(seen, 3); /* both the linear and the limited branch ran */
}

/*
 * The prediction enters with the weight w1 = j / R after j good fits (no
 * step at the moment the window fills): on a steep ramp yhat - y grows by
 * equal steps from zero to the full GM(1,1) prediction, the AEF output stays
 * within w1 (gamma_L - gamma_ES) of gamma_L, and a failed fit starts the
 * ramp again.
 */
static void test_sgp_step_should_ramp_the_prediction_in(void **state)
{
    assg_sgp_t s;
    assg_sgp_cfg_t c = assg_test_sgp_cfg();
    assg_sgp_info_t in;
    assg_real_t yh, rh, du;
    double hist[7 + 2 * ASSG_SGP_RAMP];
    const double gl = tr(c.gamma_c[3]), ges = tr(c.gamma_c[0]);
    int k, moved = 0;
    (void)state;
    assert_int_equal(assg_sgp_init(&s, &c), ASSG_OK);
    for (k = 0; k < 7 + 2 * (int)ASSG_SGP_RAMP; k++) {
        const double y = 150.0 + 1.0 * k + ((k % 3 == 0) ? 0.05 : 0.0), r = 150.5 + 1.0 * k;
        assert_int_equal(assg_sgp_step(&s, R(r), R(y), &yh, &rh, &du, &in), ASSG_OK);
        hist[k] = tr(R(y));
        if (k < 7) {
            assert_true(yh == R(y));
            assert_near(tr(in.gamma), gl, 4 * REAL_LSB); /* no residual yet */
        } else {
            const int j = k - 6;                         /* good fits so far, this one included */
            const double w = (j < (int)ASSG_SGP_RAMP) ? (double)j / ASSG_SGP_RAMP : 1.0;
            const double wg = (j - 1 < (int)ASSG_SGP_RAMP) ? (double)(j - 1) / ASSG_SGP_RAMP : 1.0;
            /* the GM(1,1) prediction of the last 8 samples, scaled by w */
            assert_near(tr(yh) - y, w * (ref_gm11(&hist[k - 7], 8, 100.0, tr(in.delta)) - y), 1e-4);
            /* the AEF runs before this step's fit: its weight is (j - 1) / R */
            assert_true(fabs(tr(in.gamma) - gl) <= wg * (gl - ges) + 4 * REAL_LSB);
            moved |= (fabs(tr(in.gamma) - gl) > 0.1) ? 1 : 0;
        }
    }
    assert_int_equal(moved, 1); /* the noisy residual did reach the AEF */
    /* a window that cannot be fitted (SHIFT_NONE and data <= 0) drops the
     * prediction, and the next good fit starts from the weight 1/R again */
    c.gm1.shift = ASSG_GM11_SHIFT_NONE;
    assert_int_equal(assg_sgp_init(&s, &c), ASSG_OK);
    for (k = 0; k < 40; k++) {
        const double y = (k >= 20 && k < 22) ? -1.0 : 100.0 + 1.0 * k;
        assert_int_equal(assg_sgp_step(&s, R(y), R(y), &yh, &rh, &du, &in), ASSG_OK);
        if (k >= 20 && k < 22 + 7) {
            assert_int_equal(in.gm1_status, ASSG_ERR_RANGE); /* -1 is in the window */
            assert_true(yh == R(y));
        }
        if (k == 29) {
            double w[8];
            int i;
            for (i = 0; i < 8; i++) {
                w[i] = 100.0 + (double)(k - 7 + i);
            }
            assert_int_equal(in.gm1_status, ASSG_OK);
            /* SHIFT_NONE: the reference with the level at the window minimum is the unshifted model */
            assert_near(tr(yh) - y, (ref_gm11(w, 8, w[0], tr(in.delta)) - y) / ASSG_SGP_RAMP, 1e-4);
        }
    }
}

static void test_sgp_step_should_reject_bad_input(void **state)
{
    assg_sgp_t s;
    assg_sgp_cfg_t c = assg_test_sgp_cfg();
    assg_real_t yh = R(9.0), rh = R(9.0), du = R(9.0);
    (void)state;
    memset(&s, 0, sizeof s);
    assert_int_equal(assg_sgp_step(&s, R(1.0), R(2.0), &yh, &rh, &du, NULL), ASSG_ERR_STATE);
    assert_near(tr(yh), 2.0, 0.0);
    assert_near(tr(rh), 1.0, 0.0);
    assert_near(tr(du), 0.0, 0.0);
    assert_int_equal(assg_sgp_init(&s, &c), ASSG_OK);
    assert_int_equal(assg_sgp_step(&s, R(1.0), R(2.0), NULL, &rh, &du, NULL), ASSG_ERR_NULL);
#if !ASSG_FIXED
    assert_int_equal(assg_sgp_step(&s, R(1.0), NAN, &yh, &rh, &du, NULL), ASSG_ERR_NONFINITE);
    assert_near(tr(du), 0.0, 0.0);
#endif
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_sgp_init_should_reject_invalid_configs),
        cmocka_unit_test(test_sgp_step_should_fall_back_until_the_window_is_full),
        cmocka_unit_test(test_sgp_delta_should_follow_eq32_towards_the_table_value),
        cmocka_unit_test(test_sgp_aps_should_pick_table1_row_bp_column_z),
        cmocka_unit_test(test_sgp_step_should_extrapolate_a_ramp_and_the_reference),
        cmocka_unit_test(test_sgp_pred_weight_should_scale_the_prediction_and_zero_should_give_y),
        cmocka_unit_test(test_sgp_step_should_compensate_with_eq41_and_its_limit),
        cmocka_unit_test(test_sgp_step_should_ramp_the_prediction_in),
        cmocka_unit_test(test_sgp_step_should_reject_bad_input),
    };
    return cmocka_run_group_tests_name("sgp (" BUILD_NAME ")", tests, NULL, NULL);
}
