/*
 * The four controllers beyond the paper (issue 20) on the ECU: ecu_ctl's step of each new kind
 * is its library module's step (tested against double models in tests/unit) on the same inputs,
 * bit for bit, with r' and r'' in their places, and its telemetry is the module's internals; the
 * application hands the step the reference generator's derivatives (ecu_ref_derivatives, tested
 * against the shapes' closed forms in test_ref_derivatives.c) for the kinds that read them, zeros
 * for the others, saturated to the controller's bounds on a raw step.
 *
 * This program wraps the application's call of the controller (-Wl,--wrap=ecu_ctl_step_info,
 * mk/firmware.mk) to see the arguments it passes.
 */
#include "fw_mock.h"

#include <math.h>
#include <string.h>

#include "ecu_ctl.h"
#include "ecu_param_defaults.h"
#include "ecu_num.h"

static ecu_app_t app;
static ecu_hal_t hal;

static struct {
    int calls;
    uint32_t kind;
    assg_real_t r, rd, rdd;
} seen;

int __real_ecu_ctl_step_info(ecu_ctl_t *c, assg_real_t r, assg_real_t rd, assg_real_t rdd, assg_real_t y,
                             assg_real_t *u, ecu_ctl_info_t *info);
int __wrap_ecu_ctl_step_info(ecu_ctl_t *c, assg_real_t r, assg_real_t rd, assg_real_t rdd, assg_real_t y,
                             assg_real_t *u, ecu_ctl_info_t *info);

int __wrap_ecu_ctl_step_info(ecu_ctl_t *c, assg_real_t r, assg_real_t rd, assg_real_t rdd, assg_real_t y,
                             assg_real_t *u, ecu_ctl_info_t *info)
{
    seen.calls++;
    seen.kind = (c != NULL) ? c->kind : 99u;
    seen.r = r;
    seen.rd = rd;
    seen.rdd = rdd;
    return __real_ecu_ctl_step_info(c, r, rd, rdd, y, u, info);
}

/* inputs of step k: a moving reference, its derivatives of different sizes (so that a swap of r'
 * and r'' shows), and a measurement that lags it */
static void inputs(unsigned k, assg_real_t *r, assg_real_t *rd, assg_real_t *rdd, assg_real_t *y)
{
    const double t = 1e-3 * (double)k;
    const double w = 2.0 * 3.14159265358979323846 * 0.5;
    *r = fw_r(250.0 + 100.0 * sin(w * t));
    *rd = fw_r(100.0 * w * cos(w * t));
    *rdd = fw_r(-100.0 * w * w * sin(w * t));
    *y = fw_r(250.0 + 100.0 * sin(w * (t - 0.01)) + 0.02 * sin(37.0 * t));
}

static void test_each_new_kind_should_step_as_its_library_module(void **state)
{
    static ecu_params_t p;
    static ecu_ctl_t c;
    static assg_pid_ff_t pf;
    static assg_ff_t af;
    static assg_adrc_t ad;
    static assg_smithpid_t sp;
    unsigned k;
    uint32_t kind;
    (void)state;
    assert_int_equal(ecu_params_defaults(&p), ECU_OK);
    p.smithpid.delay_periods = 5u; /* the predictor at work (the default delay 0 is the PID) */
    {
        assg_pid_ff_cfg_t a;
        assg_ff_cfg_t b;
        assg_adrc_cfg_t d;
        assg_smithpid_cfg_t e;
        assert_int_equal(ecu_ctl_pid_ff_cfg(&p.pid_ff, p.task.period_us, &a), ECU_OK);
        assert_int_equal(assg_pid_ff_init(&pf, &a), ASSG_OK);
        assert_int_equal(ecu_ctl_assg_ff_cfg(&p.assg_ff, p.task.period_us, &b), ECU_OK);
        assert_int_equal(assg_ff_init(&af, &b), ASSG_OK);
        assert_int_equal(ecu_ctl_adrc_cfg(&p.adrc, p.task.period_us, &d), ECU_OK);
        assert_int_equal(assg_adrc_init(&ad, &d), ASSG_OK);
        assert_int_equal(ecu_ctl_smithpid_cfg(&p.smithpid, p.task.period_us, &e), ECU_OK);
        assert_int_equal(assg_smithpid_init(&sp, &e), ASSG_OK);
    }
    for (kind = ECU_CTL_PID_FF; kind <= ECU_CTL_SMITHPID; kind++) {
        assert_int_equal(ecu_ctl_init(&c, kind, &p), ECU_OK);
        for (k = 0; k < 3000u; k++) {
            assg_real_t r, rd, rdd, y, u_ecu, u_lib;
            ecu_ctl_info_t ci;
            inputs(k, &r, &rd, &rdd, &y);
            /* the telemetry on every other step, the plain step on the rest: the same state either way */
            assert_int_equal(ecu_ctl_step_info(&c, r, rd, rdd, y, &u_ecu, (k % 2u) ? &ci : NULL), ECU_OK);
            switch (kind) {
            case ECU_CTL_PID_FF: {
                assg_pid_ff_info_t in;
                assert_int_equal(assg_pid_ff_step(&pf, r, rd, rdd, y, &u_lib, &in), ASSG_OK);
                if (k % 2u) {
                    assert_true(ci.kp == pf.pid.kp && ci.ki == pf.pid.ki && ci.kd == pf.pid.kd);
                    assert_true(ci.delta == in.u_ff && ci.s == ASSG_R(0.0) && ci.y_hat == y);
                }
                break;
            }
            case ECU_CTL_ASSG_FF: {
                assg_ff_info_t in;
                assert_int_equal(assg_ff_step(&af, r, rd, rdd, y, &u_lib, &in), ASSG_OK);
                if (k % 2u) {
                    assert_true(ci.kp == in.assg.aspid.smc.kp && ci.kd == in.assg.aspid.smc.kd);
                    assert_true(ci.s == in.assg.aspid.smc.s && ci.delta == in.assg.sgp.delta);
                    assert_true(ci.y_hat == in.assg.sgp.y_hat);
                }
                break;
            }
            case ECU_CTL_ADRC: {
                assg_adrc_info_t in;
                assert_int_equal(assg_adrc_step(&ad, r, rd, rdd, y, &u_lib, &in), ASSG_OK);
                if (k % 2u) {
                    assert_true(ci.kp == ad.kp_b && ci.ki == ASSG_R(0.0) && ci.kd == ad.kd_b);
                    assert_true(ci.delta == in.w && ci.y_hat == in.z1);
                }
                break;
            }
            default: {
                assg_smithpid_info_t in;
                assert_int_equal(assg_smithpid_step(&sp, r, y, &u_lib, &in), ASSG_OK);
                if (k % 2u) {
                    assert_true(ci.y_hat == in.y_p && fw_d(ci.delta) == 5.0);
                    assert_true(ci.kp == sp.pid.kp);
                }
                break;
            }
            }
            if (u_ecu != u_lib) {
                fail_msg("kind %u, step %u: ecu_ctl %.9g, the library %.9g", (unsigned)kind, k, fw_d(u_ecu),
                         fw_d(u_lib));
            }
        }
    }
}

/* the derivatives matter: the same steps with r' and r'' swapped, or zero, give other commands
 * (so the comparison above can fail) for the kinds that read them, and the same for Smith */
static void test_the_derivatives_should_change_the_command_of_the_kinds_that_read_them(void **state)
{
    static ecu_params_t p;
    static ecu_ctl_t a, b;
    uint32_t kind;
    (void)state;
    assert_int_equal(ecu_params_defaults(&p), ECU_OK);
    for (kind = ECU_CTL_PID_FF; kind <= ECU_CTL_SMITHPID; kind++) {
        unsigned k, differ = 0u;
        assert_int_equal(ecu_ctl_init(&a, kind, &p), ECU_OK);
        assert_int_equal(ecu_ctl_init(&b, kind, &p), ECU_OK);
        for (k = 0; k < 500u; k++) {
            assg_real_t r, rd, rdd, y, ua, ub;
            inputs(k, &r, &rd, &rdd, &y);
            assert_int_equal(ecu_ctl_step(&a, r, rd, rdd, y, &ua), ECU_OK);
            assert_int_equal(ecu_ctl_step(&b, r, rdd, rd, y, &ub), ECU_OK);
            differ += (ua != ub) ? 1u : 0u;
        }
        assert_int_equal(differ > 0u, ecu_ctl_uses_derivatives(kind));
    }
}

/* ecu_ctl saturates r', r'' to the cfg's bounds; the library refuses beyond them */
static void test_derivatives_beyond_the_bounds_should_be_saturated_not_refused(void **state)
{
    static ecu_params_t p;
    static ecu_ctl_t c;
    static assg_pid_ff_t lib;
    assg_pid_ff_cfg_t cfg;
    assg_real_t u, ul;
    const assg_real_t rdd_max = fw_r(ECU_DEF_PID_FF_FF_RDD_MAX_MM_S2);
    (void)state;
    assert_int_equal(ecu_params_defaults(&p), ECU_OK);
    assert_int_equal(ecu_ctl_init(&c, ECU_CTL_PID_FF, &p), ECU_OK);
    assert_int_equal(ecu_ctl_pid_ff_cfg(&p.pid_ff, p.task.period_us, &cfg), ECU_OK);
    assert_int_equal(assg_pid_ff_init(&lib, &cfg), ASSG_OK);
    assert_int_equal(assg_pid_ff_step(&lib, fw_r(250.0), ASSG_R(0.0), fw_r(1e6), fw_r(250.0), &ul, NULL),
                     ASSG_ERR_RANGE);
    assert_int_equal(ecu_ctl_step(&c, fw_r(250.0), ASSG_R(0.0), fw_r(1e6), fw_r(250.0), &u), ECU_OK);
    assert_int_equal(assg_pid_ff_step(&lib, fw_r(250.0), ASSG_R(0.0), rdd_max, fw_r(250.0), &ul, NULL), ASSG_OK);
    assert_true(u == ul);
#if !ASSG_FIXED
    /* not a number: still refused (the ECU faults on it) */
    assert_int_equal(ecu_ctl_step(&c, fw_r(250.0), NAN, ASSG_R(0.0), fw_r(250.0), &u),
                     ECU_CTL_LIB_ERR(ASSG_ERR_NONFINITE));
#endif
}

/* RUN on the sinusoid: the step gets r of this tick and the generator's r', r'' for pid_ff, assg_ff,
 * adrc; 0, 0 for the others */
static void test_the_app_should_pass_the_generators_derivatives_to_the_kinds_that_read_them(void **state)
{
    uint32_t kind;
    (void)state;
    for (kind = 0; kind < ECU_CTL_COUNT; kind++) {
        unsigned k;
        double worst = 0.0;
        fw_start(&app, &hal);
        assert_int_equal(ecu_app_select_controller(&app, kind), ECU_OK);
        fw_run_until(&app, ECU_MODE_IDLE, 10);
        assert_int_equal(ecu_app_set_reference(&app, ECU_REF_SINE, NULL), ECU_OK);
        assert_int_equal(ecu_app_request(&app, ECU_REQ_ENABLE), ECU_OK);
        for (k = 0; k < 1500u; k++) {
            assg_real_t d1, d2;
            seen.calls = 0;
            fw_run(&app, 1);
            assert_int_equal(seen.calls, 1);
            assert_int_equal(seen.kind, kind);
            assert_true(seen.r == app.r);
            assert_int_equal(ecu_ref_derivatives(&app.ref, &d1, &d2), ECU_OK);
            if (ecu_ctl_uses_derivatives(kind)) {
                assert_true(seen.rd == d1 && seen.rdd == d2);
                worst = fmax(worst, fabs(fw_d(d1)));
            } else {
                assert_true(seen.rd == ASSG_R(0.0) && seen.rdd == ASSG_R(0.0));
            }
        }
        assert_int_equal(fw_mode(&app), ECU_MODE_RUN);
        if (ecu_ctl_uses_derivatives(kind)) {
            /* the sinusoid's peak speed A w = 314 mm/s reached (after the join) */
            assert_true(worst > 300.0 && worst < 320.0);
        }
    }
}

/* a raw step (a_max = 0): the limiter's r'' is v_max / dt = 1e6 mm/s^2, far beyond ff.rdd_max; the
 * step saturates it (the test above) and the ECU stays in RUN (on the core commit it went to FAULT
 * Controller at the first tick) */
static void test_a_raw_step_should_keep_the_feedforward_controller_running(void **state)
{
    unsigned k;
    assg_real_t peak = ASSG_R(0.0);
    (void)state;
    fw_start(&app, &hal);
    assert_int_equal(ecu_app_select_controller(&app, ECU_CTL_PID_FF), ECU_OK);
    fw_run_until(&app, ECU_MODE_IDLE, 10);
    assert_int_equal(fw_set_real(&app, "ref.a_max_mm_s2", 0.0), ECU_OK);
    assert_int_equal(ecu_app_set_reference(&app, ECU_REF_STEP, &(assg_real_t){ fw_r(300.0) }), ECU_OK);
    assert_int_equal(ecu_app_request(&app, ECU_REQ_ENABLE), ECU_OK);
    for (k = 0; k < 100u; k++) {
        fw_run(&app, 1);
        peak = (ecu_real_abs(seen.rdd) > peak) ? ecu_real_abs(seen.rdd) : peak;
        assert_int_equal(fw_mode(&app), ECU_MODE_RUN);
    }
    assert_true(peak > fw_r(ECU_DEF_PID_FF_FF_RDD_MAX_MM_S2)); /* the generator's r'' was beyond the bound */
    assert_int_equal(fw_diag(&app).ctl_errors, 0u);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_each_new_kind_should_step_as_its_library_module),
        cmocka_unit_test(test_the_derivatives_should_change_the_command_of_the_kinds_that_read_them),
        cmocka_unit_test(test_derivatives_beyond_the_bounds_should_be_saturated_not_refused),
        cmocka_unit_test(test_the_app_should_pass_the_generators_derivatives_to_the_kinds_that_read_them),
        cmocka_unit_test(test_a_raw_step_should_keep_the_feedforward_controller_running),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
