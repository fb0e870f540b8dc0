/*
 * The ASSG controller: configuration checks, equality with the ASPID while
 * the predictor's window fills, telemetry of every internal signal, bad input,
 * closed loop with a disturbance.
 */
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <stdint.h>
#include <cmocka.h>
#include <string.h>
#include "assg/assg_ctrl.h"
#include "assg_test_cfg.h"
#include "test_util.h"

static void test_assg_ctrl_init_should_reject_invalid_configs(void **state)
{
    assg_ctrl_t s;
    assg_ctrl_cfg_t c;
    (void)state;
    c = assg_test_ctrl_cfg();
    assert_int_equal(assg_ctrl_init(NULL, &c), ASSG_ERR_NULL);
    assert_int_equal(assg_ctrl_init(&s, NULL), ASSG_ERR_NULL);
    c = assg_test_ctrl_cfg(); c.sgp.dt_us = 500u;          /* predictor and controller periods differ */
    assert_int_equal(assg_ctrl_init(&s, &c), ASSG_ERR_CONFIG);
    c = assg_test_ctrl_cfg(); c.aspid.smc.c1 = R(-1.0);    /* Hurwitz */
    assert_int_equal(assg_ctrl_init(&s, &c), ASSG_ERR_CONFIG);
    c = assg_test_ctrl_cfg(); c.sgp.gm2.n = 17u;
    assert_int_equal(assg_ctrl_init(&s, &c), ASSG_ERR_CONFIG);
    c = assg_test_ctrl_cfg(); c.aspid.kp_max = R(10.0);   /* nominal above the bound */
    assert_int_equal(assg_ctrl_init(&s, &c), ASSG_ERR_CONFIG);
    c = assg_test_ctrl_cfg();
    assert_int_equal(assg_ctrl_init(&s, &c), ASSG_OK);
}

static void test_assg_ctrl_step_should_equal_the_aspid_while_the_window_fills(void **state)
{
    assg_ctrl_t s;
    assg_aspid_t a;
    assg_ctrl_cfg_t c = assg_test_ctrl_cfg();
    int k;
    (void)state;
    assert_int_equal(assg_ctrl_init(&s, &c), ASSG_OK);
    assert_int_equal(assg_aspid_init(&a, &c.aspid), ASSG_OK);
    for (k = 0; k < 7; k++) { /* the GM1 window holds 8 samples; r is constant, so rhat = r */
        assg_real_t us, ua;
        const assg_real_t y = R(100.0 + 0.5 * k);
        assert_int_equal(assg_ctrl_step(&s, R(110.0), y, &us, NULL), ASSG_OK);
        assert_int_equal(assg_aspid_step(&a, R(110.0), y, &ua, NULL), ASSG_OK);
        assert_true(us == ua);
    }
}

static void test_assg_ctrl_step_should_report_every_internal_signal(void **state)
{
    assg_ctrl_t s;
    assg_ctrl_cfg_t c = assg_test_ctrl_cfg();
    assg_ctrl_info_t in;
    assg_real_t u;
    int k;
    (void)state;
    assert_int_equal(assg_ctrl_init(&s, &c), ASSG_OK);
    for (k = 0; k < 30; k++) {
        assert_int_equal(assg_ctrl_step(&s, R(110.0 + 0.2 * k), R(100.0 + 0.2 * k), &u, &in), ASSG_OK);
    }
    /* gains, S, delta, gamma, predictions, compensation */
    assert_true(tr(in.aspid.smc.kp) >= 6.0 && tr(in.aspid.smc.kp) <= 16.0);
    assert_true(tr(in.aspid.kp_next) > 12.0);          /* positive S and e raised kp */
    assert_true(in.aspid.smc.s > ASSG_R(0.0));
    assert_true(tr(in.sgp.delta) >= 1.0 && tr(in.sgp.delta) <= 4.0);
    assert_true(tr(in.sgp.gamma) >= 0.05 && tr(in.sgp.gamma) <= 0.9);
    assert_int_equal(in.sgp.gm1_status, ASSG_OK);
    assert_int_equal(in.sgp.gm2_status, ASSG_OK);
    assert_near(tr(in.sgp.y_hat), 100.0 + 0.2 * 29 + 0.2 * tr(in.sgp.delta), 0.05);
    assert_near(tr(in.aspid.smc.u_add), tr(in.sgp.du), 0.0);
    /* eq. 41 + limits: u = clamp(u_pid + u_sw + du) */
    assert_near(tr(u), tr(in.aspid.smc.u_pid) + tr(in.aspid.smc.u_sw) + tr(in.sgp.du), 4 * REAL_LSB + 1e-4);
    {
        assg_sat_t n = 99u;
        assert_int_equal(assg_ctrl_saturations(&s, &n), ASSG_OK);
        assert_int_equal(n, 0u);
        assert_int_equal(assg_ctrl_saturations(NULL, &n), ASSG_ERR_NULL);
    }
}

static void test_assg_ctrl_step_should_reject_bad_input_and_keep_its_state(void **state)
{
    assg_ctrl_t a, b;
    assg_ctrl_cfg_t c = assg_test_ctrl_cfg();
    assg_real_t ua, ub;
    int k;
    (void)state;
    assert_int_equal(assg_ctrl_init(&a, &c), ASSG_OK);
    assert_int_equal(assg_ctrl_init(&b, &c), ASSG_OK);
    for (k = 0; k < 40; k++) {
        const assg_real_t r = R(150.0 + 0.1 * k), y = R(149.0 + 0.12 * k);
        assert_int_equal(assg_ctrl_step(&a, r, y, &ua, NULL), ASSG_OK);
        assert_int_equal(assg_ctrl_step(&b, r, y, &ub, NULL), ASSG_OK);
        assert_true(ua == ub);
        if (k == 20) {
            assert_int_equal(assg_ctrl_step(&b, r, R(600.0), &ub, NULL), ASSG_ERR_RANGE);
            assert_near(tr(ub), 0.0, 0.0);
#if !ASSG_FIXED
            assert_int_equal(assg_ctrl_step(&b, NAN, y, &ub, NULL), ASSG_ERR_NONFINITE);
            assert_int_equal(assg_ctrl_step(&b, r, INFINITY, &ub, NULL), ASSG_ERR_NONFINITE);
#endif
        }
    }
    memset(&a, 0, sizeof a);
    assert_int_equal(assg_ctrl_step(&a, R(1.0), R(1.0), &ua, NULL), ASSG_ERR_STATE);
    assert_int_equal(assg_ctrl_step(NULL, R(1.0), R(1.0), &ua, NULL), ASSG_ERR_NULL);
}

/* y' = v, v' = (K u - v) / T + d(t): tracks a sinusoid through disturbance steps */
static void test_assg_ctrl_closed_loop_should_track_through_disturbances(void **state)
{
    assg_ctrl_t s;
    assg_ctrl_cfg_t c = assg_test_ctrl_cfg();
    double y = 250.0, v = 0.0, sq = 0.0;
    const double K = 3.4, T = 0.02, dt = 1e-3;
    int k, n = 0;
    (void)state;
    assert_int_equal(assg_ctrl_init(&s, &c), ASSG_OK);
    for (k = 0; k < 10000; k++) {
        const double r = 250.0 + 20.0 * sin(2 * TEST_PI * 0.5 * k * dt);
        const double d = (k > 3000 && k < 3500) ? 200.0 : ((k > 6000 && k < 6300) ? -300.0 : 0.0);
        assg_real_t u;
        assert_int_equal(assg_ctrl_step(&s, R(r), R(y), &u, NULL), ASSG_OK);
        plant2_step(&y, &v, K, T, tr(u), d, dt);
        assert_true(fabs(y - 250.0) < 60.0);
        if (k >= 1000) {
            const double rn = 250.0 + 20.0 * sin(2 * TEST_PI * 0.5 * (k + 1) * dt);
            sq += (rn - y) * (rn - y);
            n++;
        }
    }
    print_message("ASSG closed-loop RMSE %.4f mm (" BUILD_NAME ")\n", sqrt(sq / n));
    assert_true(sqrt(sq / n) < 1.0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_assg_ctrl_init_should_reject_invalid_configs),
        cmocka_unit_test(test_assg_ctrl_step_should_equal_the_aspid_while_the_window_fills),
        cmocka_unit_test(test_assg_ctrl_step_should_report_every_internal_signal),
        cmocka_unit_test(test_assg_ctrl_step_should_reject_bad_input_and_keep_its_state),
        cmocka_unit_test(test_assg_ctrl_closed_loop_should_track_through_disturbances),
    };
    return cmocka_run_group_tests_name("assg_ctrl (" BUILD_NAME ")", tests, NULL, NULL);
}
