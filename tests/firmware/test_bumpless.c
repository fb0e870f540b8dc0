/*
 * Bumpless transfers: the helper, IDLE -> RUN while the command is not yet
 * zero, a controller switched in RUN, new gains for the running controller,
 * and the ramps of RUN -> IDLE and FAULT.
 */
#include "fw_mock.h"

#include <math.h>

#include "ecu_param_defaults.h"

static ecu_app_t app;
static ecu_hal_t hal;

static void test_the_helper_should_start_at_the_present_command_and_decay(void **state)
{
    ecu_bumpless_t b;
    assg_real_t u;
    (void)state;
    assert_int_equal(ecu_bumpless_transfer(&b, fw_r(40.0), fw_r(10.0)), ECU_OK);
    assert_int_equal(ecu_bumpless_apply(&b, fw_r(10.0), fw_r(4.0), &u), ECU_OK);
    assert_true(u == fw_r(40.0)); /* the first command is the present one */
    assert_int_equal(ecu_bumpless_apply(&b, fw_r(11.0), fw_r(4.0), &u), ECU_OK);
    assert_true(u == fw_r(37.0)); /* 11 + (30 - 4) */
    assert_int_equal(ecu_bumpless_clear(&b), ECU_OK);
    assert_int_equal(ecu_bumpless_apply(&b, fw_r(11.0), fw_r(4.0), &u), ECU_OK);
    assert_true(u == fw_r(11.0));
    assert_int_equal(ecu_bumpless_apply(&b, fw_r(11.0), fw_r(-1.0), &u), ECU_ERR_ARG);
    assert_int_equal(ecu_bumpless_apply(NULL, fw_r(11.0), fw_r(1.0), &u), ECU_ERR_NULL);
    assert_int_equal(ecu_bumpless_transfer(NULL, fw_r(1.0), fw_r(1.0)), ECU_ERR_NULL);
}

/* the largest change of the command over the last n ticks */
static double max_step(unsigned n)
{
    double worst = 0.0;
    unsigned i;
    for (i = fw_m.n_hist - n; i < fw_m.n_hist; i++) {
        const double d = fabs(fw_d(fw_m.u_hist[i % FW_HIST]) - fw_d(fw_m.u_hist[(i - 1u) % FW_HIST]));
        worst = fmax(worst, d);
    }
    return worst;
}

/* After a transfer the application adds only the decaying offset to the controller's own
 * command: offset = u - u_ctl falls by task.bumpless_rpm_per_ms (1 rpm per tick) to 0,
 * so |du| <= |du_ctl| + 1 rpm per tick. */
static void check_offset_decays(unsigned n)
{
    double off_prev = 1e9;
    unsigned i;
    for (i = 0; i < n && !(fabs(off_prev) < 1e-4); i++) {
        ecu_app_status_t st;
        double u_prev = fw_d(fw_m.u), uc_prev, off;
        assert_int_equal(ecu_app_get_status(&app, &st), ECU_OK);
        uc_prev = fw_d(st.u_ctl_rpm);
        fw_run(&app, 1);
        assert_int_equal(ecu_app_get_status(&app, &st), ECU_OK);
        off = fw_d(st.u_rpm) - fw_d(st.u_ctl_rpm);
        if (off_prev < 1e8) {
            assert_true(fabs(off) <= fabs(off_prev) + 1e-4);
            assert_true(fabs(off_prev) - fabs(off) <= 1.0 + 1e-4);
        }
        assert_true(fabs(fw_d(st.u_rpm) - u_prev) <= fabs(fw_d(st.u_ctl_rpm) - uc_prev) + 1.0 + 1e-4);
        off_prev = off;
    }
    assert_true(fabs(off_prev) < 1e-4); /* the transfer is over */
}

static void test_enable_while_the_command_ramps_down_should_continue_from_it(void **state)
{
    (void)state;
    fw_start_run(&app, &hal);
    assert_int_equal(fw_set_real(&app, "ref.a_max_mm_s2", 0.0), ECU_OK); /* a raw step */
    assert_int_equal(ecu_app_set_reference(&app, ECU_REF_STEP, &(assg_real_t){ fw_r(300.0) }), ECU_OK);
    fw_run(&app, 30); /* the reference still ramps (1 mm per tick until tick 50): a command of ~300 rpm */
    assert_int_equal(ecu_app_request(&app, ECU_REQ_DISABLE), ECU_OK);
    fw_run(&app, 5); /* IDLE: the command is ramping down, not zero yet */
    assert_true(fw_d(fw_m.u) > 10.0);
    /* the very next command equals the present one */
    fw_m.strict_motor = 1;
    expect_value(mock_motor_set, speed, fw_m.u);
    assert_int_equal(ecu_app_request(&app, ECU_REQ_ENABLE), ECU_OK);
    fw_run(&app, 1);
    fw_m.strict_motor = 0;
    assert_int_equal(fw_mode(&app), ECU_MODE_RUN);
    check_offset_decays(2000);
}

static void test_a_controller_switch_in_run_should_not_jump(void **state)
{
    uint32_t k;
    (void)state;
    for (k = 0; k < ECU_CTL_COUNT; k++) {
        const uint32_t other = (k + 1u) % ECU_CTL_COUNT;
        assg_real_t u_before;
        uint32_t switches;
        fw_start(&app, &hal);
        assert_int_equal(ecu_app_select_controller(&app, k), ECU_OK);
        fw_run_until(&app, ECU_MODE_IDLE, 10);
        assert_int_equal(ecu_app_set_reference(&app, ECU_REF_SINE, NULL), ECU_OK);
        assert_int_equal(ecu_app_request(&app, ECU_REQ_ENABLE), ECU_OK);
        fw_run(&app, 700); /* moving fast: the controllers' commands differ */
        u_before = fw_m.u;
        switches = fw_diag(&app).ctl_switches;
        assert_int_equal(ecu_app_select_controller(&app, other), ECU_OK);
        fw_m.strict_motor = 1;
        expect_value(mock_motor_set, speed, u_before);
        fw_m.pos_frozen = 1; /* the same sample in both ticks: the same command */
        fw_run(&app, 1);
        fw_m.pos_frozen = 0;
        fw_m.strict_motor = 0;
        check_offset_decays(2000);
        assert_int_equal(fw_diag(&app).ctl_switches, switches + 1u);
        assert_int_equal(fw_mode(&app), ECU_MODE_RUN);
    }
}

static void test_new_gains_for_the_running_controller_should_not_jump(void **state)
{
    (void)state;
    fw_start_run(&app, &hal);
    assert_int_equal(ecu_app_set_reference(&app, ECU_REF_SINE, NULL), ECU_OK);
    fw_run(&app, 500);
    assert_int_equal(fw_set_real(&app, "assg.pid.kp", ECU_DEF_ASSG_ADAPT_KP_MAX), ECU_OK);
    check_offset_decays(2000);
    assert_int_equal(fw_diag(&app).ctl_switches, 1u);
    assert_true(app.params.assg.smc.kp == fw_r(ECU_DEF_ASSG_ADAPT_KP_MAX));
}

static void test_the_stop_ramps_should_bound_every_change_of_the_command(void **state)
{
    (void)state;
    fw_start_run(&app, &hal);
    assert_int_equal(fw_set_real(&app, "ref.a_max_mm_s2", 0.0), ECU_OK); /* a raw step */
    assert_int_equal(ecu_app_set_reference(&app, ECU_REF_STEP, &(assg_real_t){ fw_r(300.0) }), ECU_OK);
    fw_run(&app, 30); /* the reference still ramps (1 mm per tick until tick 50): a command of ~300 rpm */
    assert_int_equal(ecu_app_request(&app, ECU_REQ_DISABLE), ECU_OK);
    fw_run(&app, 300);
    assert_true(max_step(300) <= 2.0 + 1e-4); /* task.idle_ramp_rpm_per_ms */
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_the_helper_should_start_at_the_present_command_and_decay),
        cmocka_unit_test(test_enable_while_the_command_ramps_down_should_continue_from_it),
        cmocka_unit_test(test_a_controller_switch_in_run_should_not_jump),
        cmocka_unit_test(test_new_gains_for_the_running_controller_should_not_jump),
        cmocka_unit_test(test_the_stop_ramps_should_bound_every_change_of_the_command),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
