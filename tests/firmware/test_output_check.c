/*
 * The output check of the ECU application (issue 24): a command that is not
 * finite, or beyond the controller's limit, never reaches the HAL; the ECU
 * goes to FAULT CommandInvalid (10), which the Status frame reports.
 *
 * The library cannot produce such a command any more (tests/unit/test_bounds.c),
 * so this program wraps the application's call of the controller
 * (-Wl,--wrap=ecu_ctl_step_info, mk/firmware.mk) and replaces the command the
 * real step computed with the one a test injects, status OK.
 */
#include "fw_mock.h"

#include <math.h>
#include <string.h>

#include "assg_can.h"
#include "ecu_ctl.h"

static ecu_app_t app;
static ecu_hal_t hal;

static int inject;            /* 1: the next steps return inject_u with status OK */
static assg_real_t inject_u;

/* the signature of ecu_ctl.h (a wrapper with another one reads the wrong arguments: the fixed build,
 * whose numbers go in integer registers, crashed when the step gained r' and r'') */
int __real_ecu_ctl_step_info(ecu_ctl_t *c, assg_real_t r, assg_real_t rd, assg_real_t rdd, assg_real_t y,
                             assg_real_t *u, ecu_ctl_info_t *info);
int __wrap_ecu_ctl_step_info(ecu_ctl_t *c, assg_real_t r, assg_real_t rd, assg_real_t rdd, assg_real_t y,
                             assg_real_t *u, ecu_ctl_info_t *info);

int __wrap_ecu_ctl_step_info(ecu_ctl_t *c, assg_real_t r, assg_real_t rd, assg_real_t rdd, assg_real_t y,
                             assg_real_t *u, ecu_ctl_info_t *info)
{
    const int st = __real_ecu_ctl_step_info(c, r, rd, rdd, y, u, info);
    if (inject && st == ECU_OK) {
        *u = inject_u;
    }
    return st;
}

/* RUN with the CAN pair attached, a few normal ticks */
static void start(void)
{
    inject = 0;
    fw_start(&app, &hal);
    fw_can_attach(&hal);
    fw_run_until(&app, ECU_MODE_IDLE, 10);
    assert_int_equal(ecu_app_request(&app, ECU_REQ_ENABLE), ECU_OK);
    fw_run(&app, 20);
    assert_int_equal(fw_mode(&app), ECU_MODE_RUN);
}

/* the last Status frame the ECU sent, decoded by the generated codec */
static struct assg_can_status_t last_status(void)
{
    ecu_can_frame_t f;
    struct assg_can_status_t s;
    assert_true(fw_can_sent(ASSG_CAN_STATUS_FRAME_ID, &f) > 0u);
    assert_int_equal(assg_can_status_unpack(&s, f.data, f.len), 0);
    return s;
}

/* inject u for 150 ticks: FAULT CommandInvalid at once, reported on CAN (Status every 100 ms), and every
 * command the HAL got valid */
static void check_injected(assg_real_t u)
{
    const double lim = fw_get_real(&app, "assg.loop.u_max_rpm");
    const assg_real_t last_valid = fw_m.u;
    const unsigned first = fw_m.n_hist;
    struct assg_can_status_t st;
    unsigned k;
    inject_u = u;
    inject = 1;
    fw_run(&app, 1);
    assert_int_equal(fw_mode(&app), ECU_MODE_FAULT);
    assert_int_equal(fw_fault(&app), ECU_FAULT_COMMAND_INVALID);
    /* the tick of the fault commanded the last valid value (then FAULT ramps it to 0) */
    assert_true(fw_m.u == last_valid);
    fw_run(&app, 149);
    for (k = first; k < fw_m.n_hist; k++) {
        const assg_real_t v = fw_m.u_hist[k % FW_HIST];
        assert_true(assg_is_finite(v));
        assert_true(fabs(fw_d(v)) <= lim);
    }
    st = last_status();
    assert_int_equal(st.mode, ASSG_CAN_STATUS_MODE_FAULT_CHOICE);
    assert_int_equal(st.fault, ASSG_CAN_STATUS_FAULT_COMMAND_INVALID_CHOICE);
    assert_int_equal(st.fault, 10);
    assert_int_equal(fw_diag(&app).last_fault, ECU_FAULT_COMMAND_INVALID);
    inject = 0;
}

#if !ASSG_FIXED
static void test_a_nan_command_with_status_ok_should_never_reach_the_hal(void **state)
{
    (void)state;
    start();
    check_injected(NAN);
    start();
    check_injected(INFINITY);
}
#endif

static void test_a_command_beyond_the_limit_should_never_reach_the_hal(void **state)
{
    double lim;
    (void)state;
    start();
    lim = fw_get_real(&app, "assg.loop.u_max_rpm");
    check_injected(fw_r(lim + 1.0));
    start();
    check_injected(fw_r(-lim - 1.0));
}

static void test_a_command_at_the_limit_should_pass(void **state)
{
    double lim;
    (void)state;
    start();
    lim = fw_get_real(&app, "assg.loop.u_max_rpm");
    inject_u = fw_r(lim);
    inject = 1;
    fw_run(&app, 5);
    inject = 0;
    assert_int_equal(fw_mode(&app), ECU_MODE_RUN);
    assert_true(fw_m.u == fw_r(lim));
    assert_int_equal(fw_diag(&app).faults, 0u);
}

static void test_the_fault_name_should_be_command_invalid(void **state)
{
    (void)state;
    assert_string_equal(ecu_fault_str(ECU_FAULT_COMMAND_INVALID), "command invalid");
}

int main(void)
{
    const struct CMUnitTest tests[] = {
#if !ASSG_FIXED
        cmocka_unit_test(test_a_nan_command_with_status_ok_should_never_reach_the_hal),
#endif
        cmocka_unit_test(test_a_command_beyond_the_limit_should_never_reach_the_hal),
        cmocka_unit_test(test_a_command_at_the_limit_should_pass),
        cmocka_unit_test(test_the_fault_name_should_be_command_invalid),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
