/*
 * PID: exact step sequences, limits, anti-windup, bumpless start, bad input,
 * agreement with an independent double-precision model, closed loop.
 */
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <stdint.h>
#include <cmocka.h>
#include <string.h>
#include "assg/pid.h"
#include "test_util.h"

static assg_pid_cfg_t base_cfg(void)
{
    assg_pid_cfg_t c;
    memset(&c, 0, sizeof c);
    c.loop.dt_us = 10000u;
    c.loop.u_min = R(-100.0);
    c.loop.u_max = R(100.0);
    c.loop.y_min = R(-1000.0);
    c.loop.y_max = R(1000.0);
    c.loop.d_tau = R(0.0);
    c.loop.d_ref_weight = R(0.0);
    c.kp = R(2.0);
    c.ki = R(0.0);
    c.kd = R(0.0);
    c.i_min = R(-50.0);
    c.i_max = R(50.0);
    return c;
}

static void test_pid_init_should_reject_invalid_configs(void **state)
{
    assg_pid_t s;
    assg_pid_cfg_t c;
    (void)state;
    c = base_cfg();
    assert_int_equal(assg_pid_init(NULL, &c), ASSG_ERR_NULL);
    assert_int_equal(assg_pid_init(&s, NULL), ASSG_ERR_NULL);
    c = base_cfg(); c.loop.dt_us = 0u;
    assert_int_equal(assg_pid_init(&s, &c), ASSG_ERR_CONFIG);
    c = base_cfg(); c.loop.dt_us = 30u;
    assert_int_equal(assg_pid_init(&s, &c), ASSG_ERR_CONFIG);
    c = base_cfg(); c.loop.u_min = R(100.0);
    assert_int_equal(assg_pid_init(&s, &c), ASSG_ERR_CONFIG);
    c = base_cfg(); c.loop.y_max = R(-1000.0);
    assert_int_equal(assg_pid_init(&s, &c), ASSG_ERR_CONFIG);
    c = base_cfg(); c.kp = R(-1.0);
    assert_int_equal(assg_pid_init(&s, &c), ASSG_ERR_CONFIG);
    c = base_cfg(); c.kd = R(-0.5);
    assert_int_equal(assg_pid_init(&s, &c), ASSG_ERR_CONFIG);
    c = base_cfg(); c.i_min = R(1.0);
    assert_int_equal(assg_pid_init(&s, &c), ASSG_ERR_CONFIG);
    c = base_cfg(); c.loop.d_ref_weight = R(1.5);
    assert_int_equal(assg_pid_init(&s, &c), ASSG_ERR_CONFIG);
    c = base_cfg(); c.loop.d_tau = R(-0.1);
    assert_int_equal(assg_pid_init(&s, &c), ASSG_ERR_CONFIG);
#if !ASSG_FIXED
    c = base_cfg(); c.ki = NAN;
    assert_int_equal(assg_pid_init(&s, &c), ASSG_ERR_CONFIG);
    c = base_cfg(); c.loop.u_max = INFINITY;
    assert_int_equal(assg_pid_init(&s, &c), ASSG_ERR_CONFIG);
#endif
    c = base_cfg();
    assert_int_equal(assg_pid_init(&s, &c), ASSG_OK);
}

static void test_pid_step_should_refuse_an_uninitialised_instance(void **state)
{
    assg_pid_t s;
    assg_real_t u = R(7.0);
    (void)state;
    memset(&s, 0, sizeof s);
    assert_int_equal(assg_pid_step(&s, R(1.0), R(0.0), &u, NULL), ASSG_ERR_STATE);
    assert_near(tr(u), 0.0, 0.0);
    u = R(7.0);
    assert_int_equal(assg_pid_step(NULL, R(1.0), R(0.0), &u, NULL), ASSG_ERR_NULL);
    assert_near(tr(u), 0.0, 0.0); /* the output is set even so */
    u = R(7.0);
    assert_int_equal(assg__pid_step_gains(NULL, R(1.0), R(0.0), R(1.0), R(1.0), R(1.0), &u, NULL), ASSG_ERR_NULL);
    assert_near(tr(u), 0.0, 0.0);
    assert_int_equal(assg_pid_step(&s, R(1.0), R(0.0), NULL, NULL), ASSG_ERR_NULL);
    assert_int_equal(assg_pid_reset(NULL), ASSG_ERR_NULL);
    assert_int_equal(assg_pid_reset(&s), ASSG_ERR_STATE);
}

static void test_pid_step_should_be_proportional_without_i_and_d(void **state)
{
    assg_pid_t s;
    assg_pid_cfg_t c = base_cfg();
    assg_real_t u;
    (void)state;
    assert_int_equal(assg_pid_init(&s, &c), ASSG_OK);
    assert_int_equal(assg_pid_step(&s, R(3.0), R(1.0), &u, NULL), ASSG_OK);
    assert_near(tr(u), 4.0, 2 * REAL_LSB);
    assert_int_equal(assg_pid_step(&s, R(-3.0), R(1.5), &u, NULL), ASSG_OK);
    assert_near(tr(u), -9.0, 2 * REAL_LSB);
}

static void test_pid_step_should_integrate_ki_e_dt(void **state)
{
    assg_pid_t s;
    assg_pid_cfg_t c = base_cfg();
    assg_real_t u;
    int k;
    (void)state;
    c.kp = R(0.0);
    c.ki = R(2.0);
    assert_int_equal(assg_pid_init(&s, &c), ASSG_OK);
    for (k = 1; k <= 50; k++) {
        assert_int_equal(assg_pid_step(&s, R(1.0), R(0.0), &u, NULL), ASSG_OK);
        assert_near(tr(u), 0.02 * k, 1e-5 * k + 2 * REAL_LSB);
    }
}

static void test_pid_step_should_not_kick_on_the_first_sample(void **state)
{
    assg_pid_t s;
    assg_pid_cfg_t c = base_cfg();
    assg_pid_info_t info;
    assg_real_t u;
    (void)state;
    c.kp = R(0.0);
    c.kd = R(1.0);
    assert_int_equal(assg_pid_init(&s, &c), ASSG_OK);
    /* measurement far from zero on the first sample: no derivative spike */
    assert_int_equal(assg_pid_step(&s, R(0.0), R(500.0), &u, &info), ASSG_OK);
    assert_near(tr(info.d), 0.0, 0.0);
    assert_near(tr(u), 0.0, 0.0);
    /* then y rises by 0.1 per 10 ms: d(-y)/dt = -10, D = kd * -10 */
    assert_int_equal(assg_pid_step(&s, R(0.0), R(500.1), &u, &info), ASSG_OK);
    assert_near(tr(u), -10.0, 1e-3 + 700 * REAL_LSB);
    /* after a reset the filter is seeded again */
    assert_int_equal(assg_pid_reset(&s), ASSG_OK);
    assert_int_equal(assg_pid_step(&s, R(0.0), R(-300.0), &u, &info), ASSG_OK);
    assert_near(tr(u), 0.0, 0.0);
}

static void test_pid_step_should_take_the_derivative_on_the_measurement(void **state)
{
    assg_pid_t s;
    assg_pid_cfg_t c = base_cfg();
    assg_real_t u;
    (void)state;
    c.kp = R(0.0);
    c.kd = R(1.0);
    assert_int_equal(assg_pid_init(&s, &c), ASSG_OK);
    assert_int_equal(assg_pid_step(&s, R(0.0), R(0.0), &u, NULL), ASSG_OK);
    /* a reference step does not reach the derivative (w = 0) */
    assert_int_equal(assg_pid_step(&s, R(10.0), R(0.0), &u, NULL), ASSG_OK);
    assert_near(tr(u), 0.0, 0.0);
    /* with w = 1 it does */
    c.loop.d_ref_weight = R(1.0);
    assert_int_equal(assg_pid_init(&s, &c), ASSG_OK);
    assert_int_equal(assg_pid_step(&s, R(0.0), R(0.0), &u, NULL), ASSG_OK);
    assert_int_equal(assg_pid_step(&s, R(0.1), R(0.0), &u, NULL), ASSG_OK);
    assert_near(tr(u), 10.0, 1e-4 + 700 * REAL_LSB);
}

static void test_pid_step_should_limit_the_output(void **state)
{
    assg_pid_t s;
    assg_pid_cfg_t c = base_cfg();
    assg_pid_info_t info;
    assg_real_t u;
    (void)state;
    c.kp = R(100.0);
    assert_int_equal(assg_pid_init(&s, &c), ASSG_OK);
    assert_int_equal(assg_pid_step(&s, R(5.0), R(0.0), &u, &info), ASSG_OK);
    assert_near(tr(u), 100.0, 0.0);
    assert_near(tr(info.u_raw), 500.0, 1e-3);
    assert_int_equal(info.sat_dir, 1);
    assert_int_equal(assg_pid_step(&s, R(-5.0), R(0.0), &u, &info), ASSG_OK);
    assert_near(tr(u), -100.0, 0.0);
    assert_int_equal(info.sat_dir, -1);
}

static void test_pid_step_should_stop_integrating_into_saturation(void **state)
{
    assg_pid_t s;
    assg_pid_cfg_t c = base_cfg();
    assg_pid_info_t info;
    assg_real_t u;
    int k;
    (void)state;
    c.kp = R(200.0); /* saturates immediately for e = 1 */
    c.ki = R(10.0);
    assert_int_equal(assg_pid_init(&s, &c), ASSG_OK);
    for (k = 0; k < 500; k++) {
        assert_int_equal(assg_pid_step(&s, R(1.0), R(0.0), &u, &info), ASSG_OK);
    }
    /* only the first sample (before any saturation was seen) integrated */
    assert_near(tr(info.i), 10.0 * 1.0 * 0.01, 1e-5 + 2 * REAL_LSB);
    /* when the error reverses the output leaves saturation at once */
    assert_int_equal(assg_pid_step(&s, R(-0.1), R(0.0), &u, &info), ASSG_OK);
    assert_true(tr(u) < 0.0);
    assert_int_equal(info.sat_dir, 0);
}

static void test_pid_step_should_clamp_the_integrator(void **state)
{
    assg_pid_t s;
    assg_pid_cfg_t c = base_cfg();
    assg_pid_info_t info;
    assg_real_t u;
    int k;
    (void)state;
    c.kp = R(0.0);
    c.ki = R(100.0);
    c.i_max = R(5.0);
    assert_int_equal(assg_pid_init(&s, &c), ASSG_OK);
    for (k = 0; k < 100; k++) {
        assert_int_equal(assg_pid_step(&s, R(1.0), R(0.0), &u, &info), ASSG_OK);
        assert_true(tr(info.i) <= 5.0);
    }
    assert_near(tr(u), 5.0, 0.0);
}

/* Both ends of the integrator's clamp, asymmetric (-3, +5) so that swapped or shared limits show:
 * with kp = 0 the output is the integrator, which rises by ki e dt = 0.7 a step to exactly i_max,
 * stays there, then falls by 0.7 a step to exactly i_min (the output limits, +-100, are far). */
static void test_pid_step_should_clamp_the_integrator_at_both_limits(void **state)
{
    assg_pid_t s;
    assg_pid_cfg_t c = base_cfg();
    assg_pid_info_t info;
    assg_real_t u;
    int k;
    (void)state;
    c.kp = R(0.0);
    c.ki = R(70.0);
    c.i_min = R(-3.0);
    c.i_max = R(5.0);
    assert_int_equal(assg_pid_init(&s, &c), ASSG_OK);
    for (k = 1; k <= 20; k++) {
        const double want = (0.7 * k < 5.0) ? 0.7 * k : 5.0;
        assert_int_equal(assg_pid_step(&s, R(1.0), R(0.0), &u, &info), ASSG_OK);
        assert_near(tr(info.i), want, 1e-4 * k + 2 * REAL_LSB);
        assert_near(tr(u), tr(info.i), 2 * REAL_LSB);
    }
    assert_near(tr(u), 5.0, 2 * REAL_LSB);
    for (k = 1; k <= 30; k++) {
        const double want = (5.0 - 0.7 * k > -3.0) ? 5.0 - 0.7 * k : -3.0;
        assert_int_equal(assg_pid_step(&s, R(-1.0), R(0.0), &u, &info), ASSG_OK);
        assert_near(tr(info.i), want, 1e-4 * (k + 20) + 2 * REAL_LSB);
    }
    assert_near(tr(u), -3.0, 2 * REAL_LSB);
    assert_int_equal(info.sat_dir, 0);
    /* and back: one step of +1 leaves the lower limit at once */
    assert_int_equal(assg_pid_step(&s, R(1.0), R(0.0), &u, &info), ASSG_OK);
    assert_near(tr(info.i), -2.3, 1e-3);
}

static void test_pid_step_should_reject_bad_measurements_and_keep_its_state(void **state)
{
    assg_pid_t a, b;
    assg_pid_cfg_t c = base_cfg();
    assg_real_t ua, ub;
    int k;
    (void)state;
    c.ki = R(3.0);
    c.kd = R(0.2);
    c.loop.d_tau = R(0.05);
    c.loop.u_min = R(10.0); /* safe output 0 clamps to 10 */
    assert_int_equal(assg_pid_init(&a, &c), ASSG_OK);
    assert_int_equal(assg_pid_init(&b, &c), ASSG_OK);
    for (k = 0; k < 20; k++) {
        const assg_real_t y = R(0.1 * k);
        assert_int_equal(assg_pid_step(&a, R(5.0), y, &ua, NULL), ASSG_OK);
        assert_int_equal(assg_pid_step(&b, R(5.0), y, &ub, NULL), ASSG_OK);
        if (k == 10) {
            /* ub is set to something else first, so that the safe output is seen being written */
#if !ASSG_FIXED
            ub = R(77.0);
            assert_int_equal(assg_pid_step(&b, R(5.0), NAN, &ub, NULL), ASSG_ERR_NONFINITE);
            assert_near(tr(ub), 10.0, 0.0);
            ub = R(77.0);
            assert_int_equal(assg_pid_step(&b, INFINITY, y, &ub, NULL), ASSG_ERR_NONFINITE);
            assert_near(tr(ub), 10.0, 0.0);
#endif
            ub = R(77.0);
            assert_int_equal(assg_pid_step(&b, R(5.0), R(2000.0), &ub, NULL), ASSG_ERR_RANGE);
            assert_near(tr(ub), 10.0, 0.0);
            assert_int_equal(assg_pid_step(&b, R(5.0), R(-1000.5), &ub, NULL), ASSG_ERR_RANGE);
        }
    }
    /* the rejected samples left no trace */
    assert_int_equal(assg_pid_step(&a, R(5.0), R(2.0), &ua, NULL), ASSG_OK);
    assert_int_equal(assg_pid_step(&b, R(5.0), R(2.0), &ub, NULL), ASSG_OK);
    assert_true(ua == ub);
}

static void test_pid_set_gains_should_not_make_the_output_jump(void **state)
{
    assg_pid_t s;
    assg_pid_cfg_t c = base_cfg();
    assg_real_t u0, u1;
    int k;
    (void)state;
    c.kp = R(0.0);
    c.ki = R(5.0);
    assert_int_equal(assg_pid_init(&s, &c), ASSG_OK);
    for (k = 0; k < 10; k++) {
        assert_int_equal(assg_pid_step(&s, R(1.0), R(1.0), &u0, NULL), ASSG_OK);
    }
    for (k = 0; k < 10; k++) {
        assert_int_equal(assg_pid_step(&s, R(2.0), R(1.0), &u0, NULL), ASSG_OK);
    }
    assert_int_equal(assg_pid_set_gains(&s, R(0.0), R(50.0), R(0.0)), ASSG_OK);
    assert_int_equal(assg_pid_step(&s, R(1.0), R(1.0), &u1, NULL), ASSG_OK); /* e = 0 */
    assert_near(tr(u1), tr(u0), 2 * REAL_LSB);
    assert_int_equal(assg_pid_set_gains(&s, R(-1.0), R(0.0), R(0.0)), ASSG_ERR_ARG);
}

/* A failed init leaves the instance unusable, even one that was valid before. */
static void test_pid_init_should_leave_an_instance_unusable_when_it_fails(void **state)
{
    assg_pid_t s;
    assg_pid_cfg_t c = base_cfg();
    assg_real_t u;
    (void)state;
    assert_int_equal(assg_pid_init(&s, &c), ASSG_OK);
    c.kp = R(-1.0);
    assert_int_equal(assg_pid_init(&s, &c), ASSG_ERR_CONFIG);
    assert_int_equal(assg_pid_step(&s, R(1.0), R(0.0), &u, NULL), ASSG_ERR_STATE);
    assert_int_equal(assg_pid_reset(&s), ASSG_ERR_STATE);
}

/* reset empties the integrator and the derivative's memory: the next steps are a fresh instance's. */
static void test_pid_reset_should_restart_like_a_fresh_instance(void **state)
{
    assg_pid_t a, b;
    assg_pid_cfg_t c = base_cfg();
    assg_real_t ua, ub;
    int k;
    (void)state;
    c.ki = R(20.0);
    c.kd = R(0.05);
    assert_int_equal(assg_pid_init(&a, &c), ASSG_OK);
    assert_int_equal(assg_pid_init(&b, &c), ASSG_OK);
    for (k = 0; k < 30; k++) {
        assert_int_equal(assg_pid_step(&a, R(2.0), R(0.02 * k), &ua, NULL), ASSG_OK);
    }
    assert_int_equal(assg_pid_reset(&a), ASSG_OK);
    for (k = 0; k < 5; k++) {
        assert_int_equal(assg_pid_step(&a, R(1.0), R(0.1 * k), &ua, NULL), ASSG_OK);
        assert_int_equal(assg_pid_step(&b, R(1.0), R(0.1 * k), &ub, NULL), ASSG_OK);
        assert_true(ua == ub);
    }
}

/* The telemetry of a step: e, de, the terms and the output, against values worked out by hand
 * (kp = 2, kd = 0.1, d_tau = 0, d_ref_weight = 0: de is -dy/dt). */
static void test_pid_step_should_report_its_terms(void **state)
{
    assg_pid_t s;
    assg_pid_cfg_t c = base_cfg();
    assg_pid_info_t in;
    assg_real_t u;
    (void)state;
    c.kd = R(0.1);
    assert_int_equal(assg_pid_init(&s, &c), ASSG_OK);
    assert_int_equal(assg_pid_step(&s, R(3.0), R(1.0), &u, &in), ASSG_OK);
    assert_near(tr(in.e), 2.0, 2 * REAL_LSB);
    assert_near(tr(in.de), 0.0, 0.0); /* no kick on the first sample */
    assert_near(tr(in.p), 4.0, 2 * REAL_LSB);
    assert_near(tr(in.u), 4.0, 2 * REAL_LSB);
    assert_true(in.u == u);
    assert_int_equal(assg_pid_step(&s, R(3.0), R(1.5), &u, &in), ASSG_OK);
    assert_near(tr(in.e), 1.5, 2 * REAL_LSB);
    assert_near(tr(in.de), -50.0, 1e-3);       /* -(1.5 - 1.0) / 0.01 */
    assert_near(tr(in.p), 3.0, 2 * REAL_LSB);
    assert_near(tr(in.d), -5.0, 1e-3);
    assert_near(tr(in.u_raw), -2.0, 1e-3);
    assert_near(tr(in.u), -2.0, 1e-3);
    assert_true(in.u == u);
}

/* The output of one step with e = 1 (r = 1, y = 0) and de = 0 after set_gains, compared with a
 * twin instance given the same gains at init: the new gains are the ones that act. */
static double step_e1(assg_pid_t *s)
{
    assg_real_t u;
    assert_int_equal(assg_pid_step(s, R(1.0), R(0.0), &u, NULL), ASSG_OK);
    return tr(u);
}

static void test_pid_set_gains_should_take_each_new_gain(void **state)
{
    assg_pid_t s;
    assg_pid_cfg_t c = base_cfg();
    (void)state;
    assert_int_equal(assg_pid_init(&s, &c), ASSG_OK);
    assert_near(step_e1(&s), 2.0, 2 * REAL_LSB);           /* kp = 2 */
    assert_int_equal(assg_pid_set_gains(&s, R(3.0), R(0.0), R(0.0)), ASSG_OK);
    assert_near(step_e1(&s), 3.0, 2 * REAL_LSB);           /* kp = 3 */
    assert_int_equal(assg_pid_set_gains(&s, R(0.0), R(10.0), R(0.0)), ASSG_OK);
    assert_near(step_e1(&s), 0.1, 1e-4 + 2 * REAL_LSB);    /* ki e dt = 10 * 1 * 0.01 */
    assert_near(tr(s.ki), 10.0, 2 * REAL_LSB);
    assert_int_equal(assg_pid_set_gains(&s, R(0.0), R(0.0), R(0.5)), ASSG_OK);
    assert_near(tr(s.kd), 0.5, 2 * REAL_LSB);
    assert_near(tr(s.kp), 0.0, 0.0);
}

/* The run-time checks of new gains: every bad gain (negative; NaN or infinite in the float build;
 * one whose products leave the numeric envelope that init checks) is refused with its status, and
 * a refused call changes nothing: the instance goes on exactly like a twin that never saw it. */
static void test_pid_set_gains_should_refuse_bad_gains_and_keep_the_old_ones(void **state)
{
    assg_pid_t a, b, z;
    assg_pid_cfg_t c = base_cfg();
    assg_real_t ua, ub;
    int g, k;
    (void)state;
    c.ki = R(3.0);
    c.kd = R(0.1);
    assert_int_equal(assg_pid_init(&a, &c), ASSG_OK);
    assert_int_equal(assg_pid_init(&b, &c), ASSG_OK);
    assert_int_equal(assg_pid_set_gains(NULL, R(1.0), R(1.0), R(1.0)), ASSG_ERR_NULL);
    memset(&z, 0, sizeof z);
    assert_int_equal(assg_pid_set_gains(&z, R(1.0), R(1.0), R(1.0)), ASSG_ERR_STATE);
    for (g = 0; g < 3; g++) { /* kp, ki, kd in turn */
        assg_real_t v[3] = { R(1.0), R(1.0), R(1.0) };
        v[g] = R(-0.001);
        assert_int_equal(assg_pid_set_gains(&b, v[0], v[1], v[2]), ASSG_ERR_ARG);
#if !ASSG_FIXED
        v[g] = NAN;
        assert_int_equal(assg_pid_set_gains(&b, v[0], v[1], v[2]), ASSG_ERR_ARG);
        v[g] = INFINITY;
        assert_int_equal(assg_pid_set_gains(&b, v[0], v[1], v[2]), ASSG_ERR_ARG);
        v[g] = -INFINITY;
        assert_int_equal(assg_pid_set_gains(&b, v[0], v[1], v[2]), ASSG_ERR_ARG);
        /* finite, but kp e, ki e or kd de would leave the envelope (|e| <= 4000 here): refused like
         * init refuses it */
        v[g] = 1e33f;
        assert_int_equal(assg_pid_set_gains(&b, v[0], v[1], v[2]), ASSG_ERR_OVERFLOW);
        {
            assg_pid_t t;
            assg_pid_cfg_t ct = c;
            ct.kp = v[0]; ct.ki = v[1]; ct.kd = v[2];
            assert_int_equal(assg_pid_init(&t, &ct), ASSG_ERR_OVERFLOW);
        }
#endif
        for (k = 0; k < 5; k++) {
            assert_int_equal(assg_pid_step(&a, R(1.0 + 0.3 * k), R(0.1 * k), &ua, NULL), ASSG_OK);
            assert_int_equal(assg_pid_step(&b, R(1.0 + 0.3 * k), R(0.1 * k), &ub, NULL), ASSG_OK);
            assert_true(ua == ub);
        }
    }
    /* zero is a valid gain, each one alone */
    assert_int_equal(assg_pid_set_gains(&b, R(0.0), R(1.0), R(1.0)), ASSG_OK);
    assert_int_equal(assg_pid_set_gains(&b, R(1.0), R(0.0), R(1.0)), ASSG_OK);
    assert_int_equal(assg_pid_set_gains(&b, R(1.0), R(1.0), R(0.0)), ASSG_OK);
}

#if !ASSG_FIXED
/* init's numeric envelope (float build): every term of the sum (e, de, kp e, ki e, the integrator's
 * span, kd de) must stay within 1e30; each is put 1 % inside and 1 % outside that bound, the gains
 * 0 so that only the term under test is large. e and de bounds from the loop's (assg__loop_bounds):
 * |e| <= 4 Y for y in [-Y, Y], |de| <= 2 Y / dt with d_ref_weight = 0. */
static void test_pid_init_should_refuse_exactly_what_leaves_the_envelope(void **state)
{
    assg_pid_t s;
    assg_pid_cfg_t c;
    (void)state;
    c = base_cfg(); c.kp = 0.0f;
    c.i_min = -0.495e30f; c.i_max = 0.495e30f;          /* span 0.99e30 */
    assert_int_equal(assg_pid_init(&s, &c), ASSG_OK);
    c.i_min = -0.505e30f; c.i_max = 0.505e30f;          /* span 1.01e30: each end alone is inside */
    assert_int_equal(assg_pid_init(&s, &c), ASSG_ERR_OVERFLOW);
    c = base_cfg(); c.kp = 0.0f; c.loop.dt_us = 1000000u; /* dt = 1 s: |de| <= 2 Y, |e| <= 4 Y binds */
    c.loop.y_min = -0.99e30f / 4.0f; c.loop.y_max = 0.99e30f / 4.0f;
    assert_int_equal(assg_pid_init(&s, &c), ASSG_OK);
    c.loop.y_min = -1.01e30f / 4.0f; c.loop.y_max = 1.01e30f / 4.0f;
    assert_int_equal(assg_pid_init(&s, &c), ASSG_ERR_OVERFLOW);
    c = base_cfg(); c.kp = 0.0f; c.loop.dt_us = 100u;     /* 1/dt = 1e4: |de| <= 2e4 Y binds */
    c.loop.y_min = -0.99e30f / 2e4f; c.loop.y_max = 0.99e30f / 2e4f;
    assert_int_equal(assg_pid_init(&s, &c), ASSG_OK);
    c.loop.y_min = -1.01e30f / 2e4f; c.loop.y_max = 1.01e30f / 2e4f;
    assert_int_equal(assg_pid_init(&s, &c), ASSG_ERR_OVERFLOW);
    c = base_cfg(); c.kp = 0.0f; c.kd = 1e30f / 2e5f * 0.99f; /* |de| <= 2e5 with y in +-1000, dt 10 ms */
    assert_int_equal(assg_pid_init(&s, &c), ASSG_OK);
    c.kd = 1e30f / 2e5f * 1.01f;
    assert_int_equal(assg_pid_init(&s, &c), ASSG_ERR_OVERFLOW);
}
#endif

/* Each limit and gain of the config is checked: a non-finite one (float build) is a config error,
 * an integrator range on one side of zero only is valid (i_min = 0 or i_max = 0). */
static void test_pid_init_should_check_every_field(void **state)
{
    assg_pid_t s;
    assg_pid_cfg_t c;
    (void)state;
#if !ASSG_FIXED
    c = base_cfg(); c.kp = NAN;
    assert_int_equal(assg_pid_init(&s, &c), ASSG_ERR_CONFIG);
    c = base_cfg(); c.kd = NAN;
    assert_int_equal(assg_pid_init(&s, &c), ASSG_ERR_CONFIG);
    c = base_cfg(); c.kd = INFINITY;
    assert_int_equal(assg_pid_init(&s, &c), ASSG_ERR_CONFIG);
    c = base_cfg(); c.i_min = NAN;
    assert_int_equal(assg_pid_init(&s, &c), ASSG_ERR_CONFIG);
    c = base_cfg(); c.i_max = NAN;
    assert_int_equal(assg_pid_init(&s, &c), ASSG_ERR_CONFIG);
    c = base_cfg(); c.i_min = -INFINITY;
    assert_int_equal(assg_pid_init(&s, &c), ASSG_ERR_CONFIG);
#endif
    c = base_cfg(); c.ki = R(-0.01);
    assert_int_equal(assg_pid_init(&s, &c), ASSG_ERR_CONFIG);
    c = base_cfg(); c.i_max = R(-0.01);
    assert_int_equal(assg_pid_init(&s, &c), ASSG_ERR_CONFIG);
    c = base_cfg(); c.i_min = R(0.0);
    assert_int_equal(assg_pid_init(&s, &c), ASSG_OK);
    c = base_cfg(); c.i_max = R(0.0);
    assert_int_equal(assg_pid_init(&s, &c), ASSG_OK);
    c = base_cfg(); c.kp = R(0.0);
    assert_int_equal(assg_pid_init(&s, &c), ASSG_OK);
}


/* independent double-precision model of the documented algorithm */
typedef struct { double kp, ki, kd, dt, tau, w, umin, umax, imin, imax, integ, prev, de; int primed, satdir; } ref_pid_t;
static double ref_pid_step(ref_pid_t *p, double r, double y)
{
    double e = r - y, sig = p->w * r - y, u;
    if (!p->primed) { p->prev = sig; p->de = 0; p->primed = 1; }
    else { double raw = (sig - p->prev) / p->dt; p->de += p->dt / (p->tau + p->dt) * (raw - p->de); p->prev = sig; }
    if (!((p->satdir > 0 && e > 0) || (p->satdir < 0 && e < 0))) {
        p->integ += p->ki * e * p->dt;
        if (p->integ > p->imax) p->integ = p->imax;
        if (p->integ < p->imin) p->integ = p->imin;
    }
    u = p->kp * e + p->integ + p->kd * p->de;
    p->satdir = 0;
    if (u > p->umax) { u = p->umax; p->satdir = 1; }
    if (u < p->umin) { u = p->umin; p->satdir = -1; }
    return u;
}

static void test_pid_step_should_match_a_double_precision_model(void **state)
{
    assg_pid_t s;
    assg_pid_cfg_t c = base_cfg();
    ref_pid_t m;
    uint32_t rng = 12345u;
    double worst = 0.0;
    int k;
    (void)state;
    c.loop.dt_us = 1000u;
    c.loop.d_tau = R(0.004);
    c.loop.d_ref_weight = R(0.5);
    c.kp = R(8.0);
    c.ki = R(40.0);
    c.kd = R(0.05);
    c.loop.u_min = R(-60.0);
    c.loop.u_max = R(60.0);
    c.i_min = R(-20.0);
    c.i_max = R(20.0);
    assert_int_equal(assg_pid_init(&s, &c), ASSG_OK);
    memset(&m, 0, sizeof m);
    m.kp = tr(c.kp); m.ki = tr(c.ki); m.kd = tr(c.kd); m.dt = 0.001; m.tau = tr(c.loop.d_tau);
    m.w = tr(c.loop.d_ref_weight); m.umin = -60; m.umax = 60; m.imin = -20; m.imax = 20;
    for (k = 0; k < 5000; k++) {
        double r = 5.0 * sin(2.0 * TEST_PI * 0.5 * k * 0.001), y, uref;
        assg_real_t ur, rr, yr;
        rng = rng * 1664525u + 1013904223u;
        y = 4.0 * sin(2.0 * TEST_PI * 0.5 * (k - 40) * 0.001) + ((double)(rng >> 8) / 16777216.0 - 0.5) * 0.01;
        rr = R(r); yr = R(y);
        uref = ref_pid_step(&m, tr(rr), tr(yr));
        assert_int_equal(assg_pid_step(&s, rr, yr, &ur, NULL), ASSG_OK);
        if (fabs(tr(ur) - uref) > worst) worst = fabs(tr(ur) - uref);
    }
    /* float: rounding of binary32 in the filter; fixed: Q16.16 rounding of the derivative path */
#if ASSG_FIXED
    assert_near(worst, 0.0, 0.02);
#else
    assert_near(worst, 0.0, 2e-3);
#endif
    assert_int_equal(s.loop.sat, 0u);
}

/* closed loop on a motor-driven position plant: y' = v, v' = (K u - v) / T */
static void test_pid_closed_loop_should_converge_on_a_second_order_plant(void **state)
{
    assg_pid_t s;
    assg_pid_cfg_t c = base_cfg();
    double y = 0.0, v = 0.0;
    const double K = 2.0, T = 0.05, dt = 0.001;
    int k, settled_at = -1;
    (void)state;
    c.loop.dt_us = 1000u;
    c.loop.d_tau = R(0.002);
    c.kp = R(12.0);
    c.ki = R(12.0); /* slow closed-loop pole near -ki/kp = -1/s */
    c.kd = R(0.1);
    assert_int_equal(assg_pid_init(&s, &c), ASSG_OK);
    for (k = 0; k < 10000; k++) {
        assg_real_t u;
        assert_int_equal(assg_pid_step(&s, R(1.0), R(y), &u, NULL), ASSG_OK);
        plant2_step(&y, &v, K, T, tr(u), 0.0, dt);
        if (settled_at < 0 && fabs(y - 1.0) < 0.01 && k > 10) settled_at = k;
        if (settled_at >= 0 && fabs(y - 1.0) > 0.02) settled_at = -1;
    }
    assert_true(settled_at > 0 && settled_at < 3000);
    assert_near(y, 1.0, 1e-3);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_pid_init_should_reject_invalid_configs),
        cmocka_unit_test(test_pid_step_should_refuse_an_uninitialised_instance),
        cmocka_unit_test(test_pid_step_should_be_proportional_without_i_and_d),
        cmocka_unit_test(test_pid_step_should_integrate_ki_e_dt),
        cmocka_unit_test(test_pid_step_should_not_kick_on_the_first_sample),
        cmocka_unit_test(test_pid_step_should_take_the_derivative_on_the_measurement),
        cmocka_unit_test(test_pid_step_should_limit_the_output),
        cmocka_unit_test(test_pid_step_should_stop_integrating_into_saturation),
        cmocka_unit_test(test_pid_step_should_clamp_the_integrator),
        cmocka_unit_test(test_pid_step_should_clamp_the_integrator_at_both_limits),
        cmocka_unit_test(test_pid_step_should_reject_bad_measurements_and_keep_its_state),
        cmocka_unit_test(test_pid_set_gains_should_not_make_the_output_jump),
        cmocka_unit_test(test_pid_set_gains_should_take_each_new_gain),
        cmocka_unit_test(test_pid_init_should_leave_an_instance_unusable_when_it_fails),
        cmocka_unit_test(test_pid_reset_should_restart_like_a_fresh_instance),
        cmocka_unit_test(test_pid_step_should_report_its_terms),
        cmocka_unit_test(test_pid_set_gains_should_refuse_bad_gains_and_keep_the_old_ones),
#if !ASSG_FIXED
        cmocka_unit_test(test_pid_init_should_refuse_exactly_what_leaves_the_envelope),
#endif
        cmocka_unit_test(test_pid_init_should_check_every_field),
        cmocka_unit_test(test_pid_step_should_match_a_double_precision_model),
        cmocka_unit_test(test_pid_closed_loop_should_converge_on_a_second_order_plant),
    };
    return cmocka_run_group_tests_name("pid (" BUILD_NAME ")", tests, NULL, NULL);
}
