/*
 * The bounded arithmetic of every controller (docs/controller.md, "Input bounds and
 * the envelope"): the four cases an independent check of the public API found,
 * in both builds.  Each failed on the code before the fix:
 *  1. ASSG, float: an in-range measurement step made the GM(1,1) forecast -3.7e35,
 *     the derivative overflowed and the command latched NaN with status OK;
 *  2. PID, SMCPID, FPID, ASPID, float: a huge finite reference latched NaN with
 *     status OK (the reference was only checked for NaN/inf); ASPID gains went NaN;
 *  3. assg_ctrl_step changed its state on an error (the SGP had moved);
 *  4. huge finite gains were accepted (float: NaN on the second step), and the
 *     fixed build saturated P and D apart and reversed the sign of the command.
 */
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <stdint.h>
#include <cmocka.h>
#include <string.h>
#include "assg/assg.h"
#include "assg_test_cfg.h"
#include "test_util.h"

/* the README's loop: 1 ms, u in +-300 rpm, y in -10..510 mm */
static assg_loop_cfg_t readme_loop(void)
{
    assg_loop_cfg_t l;
    memset(&l, 0, sizeof l);
    l.dt_us = 1000u;
    l.u_min = R(-300.0);
    l.u_max = R(300.0);
    l.y_min = R(-10.0);
    l.y_max = R(510.0);
    l.d_tau = R(0.002);
    l.d_ref_weight = R(1.0);
    return l;
}

static assg_pid_cfg_t pid_cfg(void)
{
    assg_pid_cfg_t c;
    memset(&c, 0, sizeof c);
    c.loop = readme_loop();
    c.kp = R(10.0);
    c.ki = R(5.0);
    c.kd = R(0.05);
    c.i_min = R(-100.0);
    c.i_max = R(100.0);
    return c;
}

static assg_smcpid_cfg_t smc_cfg(void)
{
    assg_smcpid_cfg_t c;
    memset(&c, 0, sizeof c);
    c.loop = readme_loop();
    c.kp = R(10.0);
    c.ki = R(5.0);
    c.kd = R(0.05);
    c.c1 = R(20.0);
    c.c0 = R(100.0);
    c.k_max = R(20.0);
    c.beta = R(5.0);
    c.integ_limit = R(10.0);
    return c;
}

static assg_aspid_cfg_t aspid_cfg(void)
{
    assg_aspid_cfg_t c;
    memset(&c, 0, sizeof c);
    c.smc = smc_cfg();
    c.smc.kp = R(0.0); /* the case: nominal gains 0, bounds [0, 20], leak > 0 */
    c.smc.ki = R(0.0);
    c.smc.kd = R(0.0);
    c.eta_p = C(1e-4);
    c.eta_i = C(1e-4);
    c.eta_d = C(1e-6);
    c.kp_max = R(20.0);
    c.ki_max = R(20.0);
    c.kd_max = R(20.0);
    c.leak = C(0.01);
    return c;
}

static assg_fpid_cfg_t fpid_cfg(void)
{
    assg_fpid_cfg_t c;
    memset(&c, 0, sizeof c);
    c.pid = pid_cfg();
    c.e_scale = R(10.0);
    c.de_scale = R(100.0);
    c.dkp_max = R(5.0);
    c.dki_max = R(2.0);
    c.dkd_max = R(0.02);
    return c;
}

/* the largest reference the build can pass: 1e36 in the float build (the issue's), the format's maximum in the fixed */
static assg_real_t huge_ref(void)
{
#if ASSG_FIXED
    return ASSG_REAL_MAX;
#else
    return 1e36f;
#endif
}

#define ASSERT_IN_LIMITS(u, lo, hi)                                                       \
    do {                                                                                  \
        assert_true(assg_is_finite(u));                                                   \
        assert_true((u) >= (lo) && (u) <= (hi));                                          \
    } while (0)

/* case 1 ------------------------------------------------------------------------ */
static void test_assg_ctrl_step_should_keep_a_finite_command_when_the_forecast_explodes(void **state)
{
    assg_ctrl_t s;
    assg_ctrl_cfg_t c = assg_test_ctrl_cfg();
    assg_ctrl_info_t in;
    assg_real_t u, lo, hi;
    int k;
    (void)state;
    c.aspid.smc.loop = readme_loop();
    c.aspid.smc.loop.d_ref_weight = R(0.0);
    c.sgp.gm1.n = 13u;
    c.sgp.gm1.level = R(0.1);
    c.sgp.delta_max = R(32.0);
    c.sgp.delta_init = R(32.0);
    assert_int_equal(assg_ctrl_init(&s, &c), ASSG_OK);
    lo = R(-10.0 - 520.0);  /* the extended range: the measurement range widened by its span */
    hi = R(510.0 + 520.0);
    for (k = 0; k < 100; k++) {
        assert_int_equal(assg_ctrl_step(&s, R(100.0), R(-10.0), &u, &in), ASSG_OK);
        ASSERT_IN_LIMITS(u, R(-300.0), R(300.0));
    }
    /* the step: the old float build's forecast was -3.7e35 here, and every command after it NaN */
    for (k = 0; k < 2000; k++) {
        assert_int_equal(assg_ctrl_step(&s, R(100.0), (k == 0) ? R(160.0) : R(100.0), &u, &in), ASSG_OK);
        ASSERT_IN_LIMITS(u, R(-300.0), R(300.0));
        assert_true(in.sgp.y_hat >= lo && in.sgp.y_hat <= hi);
        assert_true(in.sgp.du >= -c.sgp.comp_limit && in.sgp.du <= c.sgp.comp_limit);
        assert_true(assg_is_finite(in.aspid.smc.s) && assg_is_finite(in.aspid.smc.de));
    }
}

/* case 2 ------------------------------------------------------------------------ */
/* one normal step (r = y = 0), then a huge reference: refused, safe output, instance unchanged; then a normal step */
#define HUGE_REF_CASE(type, ctype, init, step, cfg)                                            \
    do {                                                                                  \
        type s_, before_;                                                                 \
        assg_real_t u_;                                                                   \
        const ctype c_ = (cfg);                                                           \
        memset(&s_, 0, sizeof s_);                                                        \
        assert_int_equal(init(&s_, &c_), ASSG_OK);                                        \
        assert_int_equal(step(&s_, R(0.0), R(0.0), &u_, NULL), ASSG_OK);                  \
        memcpy(&before_, &s_, sizeof s_);                                                 \
        assert_int_equal(step(&s_, huge_ref(), R(0.0), &u_, NULL), ASSG_ERR_RANGE);       \
        assert_true(u_ == R(0.0));                                                        \
        assert_memory_equal(&before_, &s_, sizeof s_);                                    \
        assert_int_equal(step(&s_, -huge_ref(), R(0.0), &u_, NULL), ASSG_ERR_RANGE);      \
        assert_memory_equal(&before_, &s_, sizeof s_);                                    \
        assert_int_equal(step(&s_, R(0.0), R(0.0), &u_, NULL), ASSG_OK);                  \
        ASSERT_IN_LIMITS(u_, R(-300.0), R(300.0));                                        \
    } while (0)

static void test_every_step_should_refuse_a_reference_outside_the_extended_range(void **state)
{
    (void)state;
    HUGE_REF_CASE(assg_pid_t, assg_pid_cfg_t, assg_pid_init, assg_pid_step, pid_cfg());
    HUGE_REF_CASE(assg_smcpid_t, assg_smcpid_cfg_t, assg_smcpid_init, assg_smcpid_step, smc_cfg());
    HUGE_REF_CASE(assg_fpid_t, assg_fpid_cfg_t, assg_fpid_init, assg_fpid_step, fpid_cfg());
    HUGE_REF_CASE(assg_aspid_t, assg_aspid_cfg_t, assg_aspid_init, assg_aspid_step, aspid_cfg());
}

static void test_pid_step_should_accept_the_ends_of_the_extended_range(void **state)
{
    assg_pid_t s;
    const assg_pid_cfg_t c = pid_cfg();
    assg_real_t u;
    (void)state;
    assert_int_equal(assg_pid_init(&s, &c), ASSG_OK);
    assert_int_equal(assg_pid_step(&s, R(-530.0), R(510.0), &u, NULL), ASSG_OK);
    assert_true(u == R(-300.0));
    assert_int_equal(assg_pid_step(&s, R(1030.0), R(-10.0), &u, NULL), ASSG_OK);
    assert_true(u == R(300.0));
    assert_int_equal(assg_pid_step(&s, R(1030.5), R(-10.0), &u, NULL), ASSG_ERR_RANGE);
    assert_int_equal(assg_pid_step(&s, R(-530.5), R(-10.0), &u, NULL), ASSG_ERR_RANGE);
}

static void test_aspid_gains_should_stay_in_their_bounds_at_the_extremes(void **state)
{
    assg_aspid_t s;
    const assg_aspid_cfg_t c = aspid_cfg();
    assg_aspid_info_t in;
    assg_real_t u;
    int k;
    (void)state;
    assert_int_equal(assg_aspid_init(&s, &c), ASSG_OK);
    for (k = 0; k < 3000; k++) {
        /* jumps between the ends of the extended range and of the measurement range */
        const assg_real_t r = (k % 7 < 3) ? R(1030.0) : R(-530.0);
        const assg_real_t y = (k % 5 < 2) ? R(510.0) : R(-10.0);
        assert_int_equal(assg_aspid_step(&s, r, y, &u, &in), ASSG_OK);
        ASSERT_IN_LIMITS(u, R(-300.0), R(300.0));
        assert_true(in.kp_next >= c.kp_min && in.kp_next <= c.kp_max);
        assert_true(in.ki_next >= c.ki_min && in.ki_next <= c.ki_max);
        assert_true(in.kd_next >= c.kd_min && in.kd_next <= c.kd_max);
    }
}

/* case 3 ------------------------------------------------------------------------ */
static void test_assg_ctrl_step_should_leave_the_instance_unchanged_on_an_error(void **state)
{
    assg_ctrl_t s, before;
    assg_ctrl_cfg_t c = assg_test_ctrl_cfg();
    assg_real_t u;
    int k;
    (void)state;
    memset(&s, 0, sizeof s);
    assert_int_equal(assg_ctrl_init(&s, &c), ASSG_OK);
    for (k = 0; k < 20; k++) {
        assert_int_equal(assg_ctrl_step(&s, R(110.0 + 0.2 * k), R(100.0 + 0.1 * k), &u, NULL), ASSG_OK);
    }
    memcpy(&before, &s, sizeof s);
    assert_int_equal(assg_ctrl_step(&s, huge_ref(), R(100.0), &u, NULL), ASSG_ERR_RANGE);
    assert_true(u == R(0.0));
    assert_memory_equal(&before, &s, sizeof s);
    assert_int_equal(assg_ctrl_step(&s, R(110.0), R(600.0), &u, NULL), ASSG_ERR_RANGE);
    assert_memory_equal(&before, &s, sizeof s);
#if !ASSG_FIXED
    assert_int_equal(assg_ctrl_step(&s, NAN, R(100.0), &u, NULL), ASSG_ERR_NONFINITE);
    assert_memory_equal(&before, &s, sizeof s);
    assert_int_equal(assg_ctrl_step(&s, 3e38f, R(100.0), &u, NULL), ASSG_ERR_RANGE); /* the value */
    assert_memory_equal(&before, &s, sizeof s);
#endif
}

/* case 4 ------------------------------------------------------------------------ */
#if !ASSG_FIXED
static void test_init_should_refuse_gains_whose_arithmetic_can_overflow(void **state)
{
    assg_pid_t p;
    assg_pid_cfg_t pc = pid_cfg();
    assg_smcpid_t sm;
    assg_smcpid_cfg_t sc = smc_cfg();
    assg_aspid_t a;
    assg_aspid_cfg_t ac = aspid_cfg();
    assg_fpid_t f;
    assg_fpid_cfg_t fc = fpid_cfg();
    (void)state;
    pc.kp = 1e38f;
    pc.kd = 1e38f;
    assert_int_equal(assg_pid_init(&p, &pc), ASSG_ERR_OVERFLOW);
    pc = pid_cfg();
    assert_int_equal(assg_pid_init(&p, &pc), ASSG_OK);
    assert_int_equal(assg_pid_set_gains(&p, 1e38f, 0.0f, 1e38f), ASSG_ERR_OVERFLOW);
    assert_true(p.kp == pc.kp && p.kd == pc.kd);
    sc.kd = 1e38f;
    assert_int_equal(assg_smcpid_init(&sm, &sc), ASSG_ERR_OVERFLOW);
    sc = smc_cfg();
    sc.k_max = 1e31f;
    assert_int_equal(assg_smcpid_init(&sm, &sc), ASSG_ERR_OVERFLOW);
    ac.kd_max = 1e36f; /* the nominal gain is small, the bound is not */
    assert_int_equal(assg_aspid_init(&a, &ac), ASSG_ERR_OVERFLOW);
    fc.dkp_max = 1e37f;
    assert_int_equal(assg_fpid_init(&f, &fc), ASSG_ERR_OVERFLOW);
    pc.loop.y_max = 1e37f; /* a measurement range whose error overflows with the gains */
    assert_int_equal(assg_pid_init(&p, &pc), ASSG_ERR_OVERFLOW);
    assert_string_equal(assg_status_str(ASSG_ERR_OVERFLOW), "configuration can overflow the number format");
}
#endif

/* large gains (the fixed build's largest): P and D of opposite signs, both beyond the
 * format; the command must clip at the sign of their sum (u_min), not cancel to ~0 */
static void test_pid_step_should_not_reverse_the_sign_when_its_terms_saturate(void **state)
{
    assg_pid_t s;
    assg_pid_cfg_t c = pid_cfg();
    assg_pid_info_t in;
    assg_real_t u;
    (void)state;
    c.loop.d_ref_weight = R(0.0);
    c.loop.d_tau = R(0.0);
    c.kp = R(32767.0);
    c.ki = R(0.0);
    c.kd = R(32767.0);
    assert_int_equal(assg_pid_init(&s, &c), ASSG_OK);
    assert_int_equal(assg_pid_step(&s, R(0.0), R(-10.0), &u, NULL), ASSG_OK);
    /* e = 9: P = 294 903 > 0; de = -(y(k) - y(k-1)) / dt = -1000 /s: D = -3.3e7; the sum is < 0 */
    assert_int_equal(assg_pid_step(&s, R(0.0), R(-9.0), &u, &in), ASSG_OK);
    assert_true(u == R(-300.0));
    assert_true(in.u_raw < R(0.0));
    assert_int_equal(in.sat_dir, -1);
}

static void test_smcpid_step_should_not_reverse_the_sign_when_its_terms_saturate(void **state)
{
    assg_smcpid_t s;
    assg_smcpid_cfg_t c = smc_cfg();
    assg_smcpid_info_t in;
    assg_real_t u;
    (void)state;
    c.loop.d_ref_weight = R(0.0);
    c.loop.d_tau = R(0.0);
    c.kp = R(32767.0);
    c.ki = R(0.0);
    c.kd = R(32767.0);
    c.k_max = R(0.0);
    c.c1 = R(1.0);
    assert_int_equal(assg_smcpid_init(&s, &c), ASSG_OK);
    assert_int_equal(assg_smcpid_step(&s, R(0.0), R(-10.0), &u, NULL), ASSG_OK);
    assert_int_equal(assg_smcpid_step(&s, R(0.0), R(-9.0), &u, &in), ASSG_OK);
    assert_true(u == R(-300.0));
    assert_true(in.u_raw < R(0.0));
    assert_true(in.s < R(0.0)); /* S = de + c1 e + c0 int(e) = -1000 + 9 + ...: the sign of de */
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_assg_ctrl_step_should_keep_a_finite_command_when_the_forecast_explodes),
        cmocka_unit_test(test_every_step_should_refuse_a_reference_outside_the_extended_range),
        cmocka_unit_test(test_pid_step_should_accept_the_ends_of_the_extended_range),
        cmocka_unit_test(test_aspid_gains_should_stay_in_their_bounds_at_the_extremes),
        cmocka_unit_test(test_assg_ctrl_step_should_leave_the_instance_unchanged_on_an_error),
#if !ASSG_FIXED
        cmocka_unit_test(test_init_should_refuse_gains_whose_arithmetic_can_overflow),
#endif
        cmocka_unit_test(test_pid_step_should_not_reverse_the_sign_when_its_terms_saturate),
        cmocka_unit_test(test_smcpid_step_should_not_reverse_the_sign_when_its_terms_saturate),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
