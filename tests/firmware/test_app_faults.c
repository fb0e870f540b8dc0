/*
 * Every fault path of the ECU application: NaN, stuck, out-of-range and
 * too-fast sensor, following error, task overrun, the watchdog, actuator
 * and controller failures; and what FAULT does with the command.
 */
#include "fw_mock.h"

#include <math.h>

#include "ecu_param_defaults.h"

static ecu_app_t app;
static ecu_hal_t hal;

static void test_a_non_finite_sample_should_fault(void **state)
{
    (void)state;
    fw_start_run(&app, &hal);
#if ASSG_FIXED
    /* Q16.16 has no NaN: the port's conversion reports a non-finite reading as invalid */
    fw_m.pos_status = ECU_HAL_ERR_INVALID;
    fw_run(&app, 1);
    assert_int_equal(fw_fault(&app), ECU_FAULT_SENSOR_READ);
#else
    fw_m.pos = NAN;
    fw_m.pos_frozen = 1;
    fw_run(&app, 1);
    assert_int_equal(fw_fault(&app), ECU_FAULT_SENSOR_NONFINITE);
    fw_start_run(&app, &hal);
    fw_m.pos = INFINITY;
    fw_m.pos_frozen = 1;
    fw_run(&app, 1);
    assert_int_equal(fw_fault(&app), ECU_FAULT_SENSOR_NONFINITE);
#endif
    assert_int_equal(fw_mode(&app), ECU_MODE_FAULT);
}

static void test_a_failed_read_should_fault(void **state)
{
    (void)state;
    fw_start_run(&app, &hal);
    fw_m.pos_status = ECU_HAL_ERR;
    fw_run(&app, 1);
    assert_int_equal(fw_fault(&app), ECU_FAULT_SENSOR_READ);
}

static void test_a_sample_out_of_range_should_fault_at_either_end(void **state)
{
    (void)state;
    fw_start_run(&app, &hal);
    fw_m.pos_frozen = 1;
    fw_m.pos = fw_r(fw_get_real(&app, "mon.pos_min_mm") - 0.01);
    fw_run(&app, 1);
    assert_int_equal(fw_fault(&app), ECU_FAULT_SENSOR_RANGE);
    fw_start_run(&app, &hal);
    fw_m.pos_frozen = 1;
    fw_m.pos = fw_r(fw_get_real(&app, "mon.pos_max_mm") + 0.01);
    fw_run(&app, 1);
    assert_int_equal(fw_fault(&app), ECU_FAULT_SENSOR_RANGE);
}

static void test_a_sample_faster_than_the_actuator_can_move_should_fault(void **state)
{
    (void)state;
    /* mon.rate_max_mm_s = 5000: 5 mm per 1 ms tick is possible, 5.5 mm is not */
    fw_start_run(&app, &hal);
    fw_m.pos_frozen = 1;
    fw_m.pos = fw_r(fw_d(fw_m.pos) + 4.9);
    fw_run(&app, 1);
    assert_int_equal(fw_mode(&app), ECU_MODE_RUN);
    fw_m.pos = fw_r(fw_d(fw_m.pos) - 5.5);
    fw_run(&app, 1);
    assert_int_equal(fw_mode(&app), ECU_MODE_FAULT);
    assert_int_equal(fw_fault(&app), ECU_FAULT_SENSOR_RATE);
}

static void test_a_frozen_sample_under_command_should_fault_as_stuck(void **state)
{
    unsigned i;
    (void)state;
    fw_start_run(&app, &hal);
    assert_int_equal(fw_set_real(&app, "mon.follow_max_mm", 1000.0), ECU_OK); /* isolate the stuck check */
    assert_int_equal(ecu_app_set_reference(&app, ECU_REF_STEP, &(assg_real_t){ fw_r(400.0) }), ECU_OK);
    fw_m.pos_frozen = 1; /* the scale reads the same value whatever the motor does */
    for (i = 0; i < 400 && fw_mode(&app) == ECU_MODE_RUN; i++) {
        fw_run(&app, 1);
    }
    assert_int_equal(fw_mode(&app), ECU_MODE_FAULT);
    assert_int_equal(fw_fault(&app), ECU_FAULT_SENSOR_STUCK);
    /* it took the command above stuck_u_min (30 rpm) for stuck_ms (100 ms), not less */
    assert_true(i >= 100u);
}

static void test_a_frozen_sample_at_standstill_should_not_fault(void **state)
{
    (void)state;
    fw_start(&app, &hal);
    fw_m.pos_frozen = 1; /* a quantised scale at rest reads the same value */
    fw_run(&app, 2000);  /* IDLE: command 0 */
    assert_int_equal(fw_mode(&app), ECU_MODE_IDLE);
}

static void test_a_following_error_above_the_limit_should_fault_after_follow_ms(void **state)
{
    unsigned i, over = 0;
    (void)state;
    fw_start_run(&app, &hal);
    assert_int_equal(fw_set_real(&app, "mon.stuck_u_min_rpm", 0.0), ECU_OK); /* isolate the following check */
    fw_m.plant_gain = 0.0; /* the actuator does not move (a blocked rod), the sensor is fine */
    assert_int_equal(ecu_app_set_reference(&app, ECU_REF_RAMP, &(assg_real_t){ fw_r(400.0) }), ECU_OK);
    for (i = 0; i < 5000 && fw_mode(&app) == ECU_MODE_RUN; i++) {
        ecu_app_status_t st;
        fw_run(&app, 1);
        assert_int_equal(ecu_app_get_status(&app, &st), ECU_OK);
        if (fabs(fw_d(st.r_mm) - fw_d(st.y_mm)) > 40.0) {
            over++;
        }
        /* noise on the sample keeps the stuck check quiet */
        fw_m.pos = fw_r(250.0 + ((i & 1u) ? 0.001 : 0.0));
    }
    assert_int_equal(fw_fault(&app), ECU_FAULT_FOLLOWING);
    assert_int_equal(over, 50u); /* mon.follow_ms = 50 ticks above mon.follow_max_mm */
}

static void test_a_single_overrun_should_be_counted_not_a_fault(void **state)
{
    (void)state;
    fw_start_run(&app, &hal);
    fw_m.exec_us = 1500u; /* longer than the 1000 us period */
    fw_run(&app, 1);
    fw_m.exec_us = 50u;
    fw_run(&app, 5);
    assert_int_equal(fw_mode(&app), ECU_MODE_RUN);
    assert_int_equal(fw_diag(&app).overruns, 1u);
    assert_int_equal(fw_diag(&app).overrun_run, 0u);
    assert_int_equal(fw_diag(&app).exec_us_max, 1500u);
}

static void test_consecutive_overruns_should_fault_and_stop_the_watchdog(void **state)
{
    unsigned feeds;
    (void)state;
    fw_start_run(&app, &hal);
    fw_m.exec_us = 1200u;
    fw_run(&app, 9);
    assert_int_equal(fw_mode(&app), ECU_MODE_RUN);
    fw_run(&app, 1); /* the 10th consecutive overrun: mon.overrun_limit */
    assert_int_equal(fw_mode(&app), ECU_MODE_FAULT);
    assert_int_equal(fw_fault(&app), ECU_FAULT_OVERRUN);
    feeds = fw_m.feeds;
    fw_m.exec_us = 50u;
    fw_run(&app, 10);
    assert_int_equal(fw_m.feeds, feeds); /* an unhealthy loop lets the watchdog reset the MCU */
    assert_true(fw_diag(&app).wdg_withheld >= 10u);
}

static void test_late_tick_starts_should_be_counted(void **state)
{
    (void)state;
    fw_start_run(&app, &hal);
    fw_m.late_us = 700u; /* the next tick starts 1.7 periods after this one */
    fw_run(&app, 2);
    assert_int_equal(fw_diag(&app).late_starts, 1u);
}

static void test_the_watchdog_should_be_fed_once_per_healthy_tick(void **state)
{
    (void)state;
    fw_start_run(&app, &hal);
    fw_m.strict_wdg = 1;
    expect_function_calls(mock_wdg_feed, 3);
    fw_run(&app, 3);
}

static void test_the_watchdog_should_still_be_fed_in_a_sensor_fault(void **state)
{
    (void)state;
    fw_start_run(&app, &hal);
    fw_m.pos_status = ECU_HAL_ERR;
    fw_m.strict_wdg = 1;
    expect_function_calls(mock_wdg_feed, 2); /* the loop runs and commands zero: healthy */
    fw_run(&app, 2);
    assert_int_equal(fw_mode(&app), ECU_MODE_FAULT);
}

static void test_a_failed_motor_command_should_fault_and_stop_the_watchdog(void **state)
{
    (void)state;
    fw_start_run(&app, &hal);
    fw_m.motor_status = ECU_HAL_ERR;
    fw_m.strict_wdg = 1; /* no feed may happen: no expectation listed */
    fw_run(&app, 5);
    assert_int_equal(fw_fault(&app), ECU_FAULT_ACTUATOR);
}

static void test_a_failed_time_base_should_fault_and_stop_the_watchdog(void **state)
{
    (void)state;
    fw_start_run(&app, &hal);
    fw_m.time_status = ECU_HAL_ERR;
    fw_m.strict_wdg = 1;
    fw_run(&app, 3);
    assert_int_equal(fw_fault(&app), ECU_FAULT_TIME);
}

static void test_a_controller_error_should_fault(void **state)
{
    (void)state;
    /* the monitor accepts up to 600 mm, the controller's loop only to its y_max (510 mm) */
    fw_start(&app, &hal);
    assert_int_equal(fw_set_real(&app, "mon.pos_max_mm", 600.0), ECU_OK);
    assert_int_equal(fw_set_real(&app, "mon.follow_max_mm", 1000.0), ECU_OK);
    fw_run_until(&app, ECU_MODE_IDLE, 10);
    assert_int_equal(ecu_app_request(&app, ECU_REQ_ENABLE), ECU_OK);
    fw_run(&app, 1);
    fw_m.pos_frozen = 1;
    fw_m.pos = fw_r(253.0);
    fw_run(&app, 1);
    assert_int_equal(fw_mode(&app), ECU_MODE_RUN);
    /* beyond the loop's y_max in steps the rate check allows */
    while (fw_d(fw_m.pos) < ECU_DEF_ASSG_LOOP_Y_MAX_MM + 10.0 && fw_mode(&app) == ECU_MODE_RUN) {
        fw_m.pos = fw_r(fw_d(fw_m.pos) + 4.0);
        fw_run(&app, 1);
    }
    assert_int_equal(fw_fault(&app), ECU_FAULT_CONTROLLER);
    assert_true(fw_d(fw_m.pos) > ECU_DEF_ASSG_LOOP_Y_MAX_MM);
    assert_int_equal(fw_diag(&app).ctl_errors, 1u);
}

static void test_fault_should_ramp_the_command_to_zero_at_the_quick_stop_rate(void **state)
{
    const double step = 100.0; /* task.fault_ramp_rpm_per_ms at 1 kHz */
    double prev;
    unsigned i;
    (void)state;
    fw_start_run(&app, &hal);
    assert_int_equal(fw_set_real(&app, "mon.follow_max_mm", 1000.0), ECU_OK);
    assert_int_equal(fw_set_real(&app, "ref.a_max_mm_s2", 0.0), ECU_OK); /* a raw step: a large command */
    assert_int_equal(ecu_app_set_reference(&app, ECU_REF_STEP, &(assg_real_t){ fw_r(500.0) }), ECU_OK);
    fw_run(&app, 150); /* the reference moves at ref.v_max_mm_s */
    prev = fw_d(fw_m.u);
    assert_true(prev > 200.0);
    fw_m.pos_status = ECU_HAL_ERR;
    for (i = 0; i < 10; i++) {
        fw_run(&app, 1);
        assert_true(fabs(fw_d(fw_m.u) - prev) <= step + 1e-3);
        assert_true(fabs(fw_d(fw_m.u)) <= fabs(prev));
        prev = fw_d(fw_m.u);
    }
    assert_true(fw_m.u == ASSG_R(0.0));
    fw_run(&app, 100);
    assert_true(fw_m.u == ASSG_R(0.0));
}

static void test_only_the_first_fault_should_be_latched(void **state)
{
    (void)state;
    fw_start_run(&app, &hal);
    fw_m.pos_status = ECU_HAL_ERR;
    fw_run(&app, 1);
    fw_m.motor_status = ECU_HAL_ERR;
    fw_run(&app, 1);
    assert_int_equal(fw_fault(&app), ECU_FAULT_SENSOR_READ);
    assert_true(fw_diag(&app).faults_ignored >= 1u);
    assert_int_equal(fw_diag(&app).last_fault, ECU_FAULT_SENSOR_READ);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_a_non_finite_sample_should_fault),
        cmocka_unit_test(test_a_failed_read_should_fault),
        cmocka_unit_test(test_a_sample_out_of_range_should_fault_at_either_end),
        cmocka_unit_test(test_a_sample_faster_than_the_actuator_can_move_should_fault),
        cmocka_unit_test(test_a_frozen_sample_under_command_should_fault_as_stuck),
        cmocka_unit_test(test_a_frozen_sample_at_standstill_should_not_fault),
        cmocka_unit_test(test_a_following_error_above_the_limit_should_fault_after_follow_ms),
        cmocka_unit_test(test_a_single_overrun_should_be_counted_not_a_fault),
        cmocka_unit_test(test_consecutive_overruns_should_fault_and_stop_the_watchdog),
        cmocka_unit_test(test_late_tick_starts_should_be_counted),
        cmocka_unit_test(test_the_watchdog_should_be_fed_once_per_healthy_tick),
        cmocka_unit_test(test_the_watchdog_should_still_be_fed_in_a_sensor_fault),
        cmocka_unit_test(test_a_failed_motor_command_should_fault_and_stop_the_watchdog),
        cmocka_unit_test(test_a_failed_time_base_should_fault_and_stop_the_watchdog),
        cmocka_unit_test(test_a_controller_error_should_fault),
        cmocka_unit_test(test_fault_should_ramp_the_command_to_zero_at_the_quick_stop_rate),
        cmocka_unit_test(test_only_the_first_fault_should_be_latched),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
