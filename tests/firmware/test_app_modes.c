/*
 * The mode state machine of the ECU application: every transition and its
 * entry condition (ecu_app.h), with the HAL mocked.
 */
#include "fw_mock.h"

#include <string.h>

static ecu_app_t app;
static ecu_hal_t hal;

static void test_ecu_app_init_should_reject_null_arguments_and_an_incomplete_hal(void **state)
{
    ecu_hal_t h;
    (void)state;
    fw_mock_reset(&h);
    assert_int_equal(ecu_app_init(NULL, &h), ECU_ERR_NULL);
    assert_int_equal(ecu_app_init(&app, NULL), ECU_ERR_NULL);
    h.pos_read = NULL;
    assert_int_equal(ecu_app_init(&app, &h), ECU_ERR_NULL);
    assert_int_equal(ecu_app_tick(&app), ECU_ERR_STATE); /* not initialised */
    assert_int_equal(ecu_app_tick(NULL), ECU_ERR_NULL);
}

static void test_ecu_app_init_should_start_in_init_with_a_zero_command(void **state)
{
    ecu_app_status_t st;
    (void)state;
    fw_start(&app, &hal);
    assert_int_equal(ecu_app_get_status(&app, &st), ECU_OK);
    assert_int_equal(st.mode, ECU_MODE_INIT);
    assert_int_equal(st.fault, ECU_FAULT_NONE);
    assert_true(st.u_rpm == ASSG_R(0.0));
    assert_int_equal(st.controller, ECU_CTL_ASSG);
}

static void test_init_should_go_to_idle_after_init_samples_valid_samples(void **state)
{
    (void)state;
    fw_start(&app, &hal);
    assert_int_equal(fw_set_u32(&app, "task.init_samples", 5u), ECU_OK);
    fw_run(&app, 4);
    assert_int_equal(fw_mode(&app), ECU_MODE_INIT);
    fw_run(&app, 1);
    assert_int_equal(fw_mode(&app), ECU_MODE_IDLE);
    assert_true(fw_m.u == ASSG_R(0.0));
}

static void test_init_should_go_to_fault_on_a_sensor_fault(void **state)
{
    (void)state;
    fw_start(&app, &hal);
    fw_m.pos = fw_r(900.0); /* outside mon.pos_max_mm */
    fw_run(&app, 1);
    assert_int_equal(fw_mode(&app), ECU_MODE_FAULT);
    assert_int_equal(fw_fault(&app), ECU_FAULT_SENSOR_RANGE);
}

static void test_init_should_latch_a_watchdog_reset_as_a_fault(void **state)
{
    (void)state;
    fw_mock_reset(&hal);
    fw_m.cause = ECU_RESET_WATCHDOG;
    assert_int_equal(ecu_app_init(&app, &hal), ECU_OK);
    assert_int_equal(fw_mode(&app), ECU_MODE_FAULT);
    assert_int_equal(fw_fault(&app), ECU_FAULT_WATCHDOG_RESET);
    fw_run(&app, 20);
    assert_int_equal(fw_mode(&app), ECU_MODE_FAULT); /* latched */
    assert_int_equal(ecu_app_request(&app, ECU_REQ_RESET), ECU_OK);
    fw_run(&app, 1);
    assert_int_equal(fw_mode(&app), ECU_MODE_INIT);
}

static void test_enable_should_be_rejected_in_init(void **state)
{
    (void)state;
    fw_start(&app, &hal);
    assert_int_equal(ecu_app_request(&app, ECU_REQ_ENABLE), ECU_OK);
    fw_run(&app, 1);
    assert_int_equal(fw_mode(&app), ECU_MODE_INIT);
    assert_int_equal(fw_diag(&app).req_rejected, 1u);
    fw_run(&app, 10);
    assert_int_equal(fw_mode(&app), ECU_MODE_IDLE); /* the request was not kept */
}

static void test_idle_should_go_to_run_on_enable_with_a_valid_sample(void **state)
{
    (void)state;
    fw_start(&app, &hal);
    fw_run_until(&app, ECU_MODE_IDLE, 10);
    assert_int_equal(ecu_app_request(&app, ECU_REQ_ENABLE), ECU_OK);
    fw_run(&app, 1);
    assert_int_equal(fw_mode(&app), ECU_MODE_RUN);
    assert_int_equal(fw_diag(&app).transitions, 2u); /* INIT -> IDLE -> RUN */
}

static void test_idle_should_refuse_enable_when_the_sample_is_invalid(void **state)
{
    (void)state;
    fw_start(&app, &hal);
    fw_run_until(&app, ECU_MODE_IDLE, 10);
    fw_m.pos_status = ECU_HAL_ERR;
    assert_int_equal(ecu_app_request(&app, ECU_REQ_ENABLE), ECU_OK);
    fw_run(&app, 1);
    assert_int_equal(fw_mode(&app), ECU_MODE_FAULT); /* the read failure wins */
    assert_int_equal(fw_fault(&app), ECU_FAULT_SENSOR_READ);
}

static void test_run_should_go_to_idle_on_disable_and_ramp_the_command_to_zero(void **state)
{
    const double ramp = 2.0; /* task.idle_ramp_rpm_per_ms at 1 kHz: rpm per tick */
    double prev;
    unsigned i;
    (void)state;
    fw_start_run(&app, &hal);
    /* a far raw step target (ref.a_max_mm_s2 = 0) makes the command large */
    assert_int_equal(fw_set_real(&app, "ref.a_max_mm_s2", 0.0), ECU_OK);
    assert_int_equal(ecu_app_set_reference(&app, ECU_REF_STEP, &(assg_real_t){ fw_r(300.0) }), ECU_OK);
    fw_run(&app, 30); /* the reference still ramps (1 mm per tick until tick 50): a command of ~300 rpm */
    prev = fw_d(fw_m.u);
    assert_true(prev > 20.0);
    assert_int_equal(ecu_app_request(&app, ECU_REQ_DISABLE), ECU_OK);
    for (i = 0; i < 400; i++) {
        fw_run(&app, 1);
        assert_int_equal(fw_mode(&app), ECU_MODE_IDLE);
        assert_true(fabs(fw_d(fw_m.u) - prev) <= ramp + 1e-4);
        prev = fw_d(fw_m.u);
    }
    assert_true(fw_m.u == ASSG_R(0.0));
}

static void test_run_should_go_to_fault_and_command_zero(void **state)
{
    unsigned i;
    (void)state;
    fw_start_run(&app, &hal);
    assert_int_equal(fw_set_real(&app, "ref.a_max_mm_s2", 0.0), ECU_OK); /* a raw step */
    assert_int_equal(ecu_app_set_reference(&app, ECU_REF_STEP, &(assg_real_t){ fw_r(300.0) }), ECU_OK);
    fw_run(&app, 30); /* the reference still ramps (1 mm per tick until tick 50): a command of ~300 rpm */
    assert_true(fw_d(fw_m.u) > 20.0);
    fw_m.pos_frozen = 1;
    fw_m.pos = fw_r(-50.0); /* out of range */
    fw_run(&app, 1);
    assert_int_equal(fw_mode(&app), ECU_MODE_FAULT);
    assert_int_equal(fw_fault(&app), ECU_FAULT_SENSOR_RANGE);
    for (i = 0; i < 20; i++) {
        fw_run(&app, 1);
    }
    assert_true(fw_m.u == ASSG_R(0.0));
    assert_int_equal(fw_m.st_mode, ECU_MODE_FAULT);
    assert_int_equal(fw_m.st_fault, ECU_FAULT_SENSOR_RANGE);
}

static void test_idle_should_go_to_fault_on_a_sensor_fault(void **state)
{
    (void)state;
    fw_start(&app, &hal);
    fw_run_until(&app, ECU_MODE_IDLE, 10);
    fw_m.pos_status = ECU_HAL_ERR;
    fw_run(&app, 1);
    assert_int_equal(fw_mode(&app), ECU_MODE_FAULT);
    assert_int_equal(fw_fault(&app), ECU_FAULT_SENSOR_READ);
}

static void test_fault_should_stay_latched_until_an_explicit_reset(void **state)
{
    (void)state;
    fw_start(&app, &hal);
    fw_run_until(&app, ECU_MODE_IDLE, 10);
    fw_m.pos_status = ECU_HAL_ERR;
    fw_run(&app, 1);
    fw_m.pos_status = ECU_HAL_OK; /* the sensor is fine again */
    fw_run(&app, 50);
    assert_int_equal(fw_mode(&app), ECU_MODE_FAULT);
    assert_int_equal(ecu_app_request(&app, ECU_REQ_ENABLE | ECU_REQ_DISABLE), ECU_OK);
    fw_run(&app, 1);
    assert_int_equal(fw_mode(&app), ECU_MODE_FAULT);
    assert_int_equal(fw_fault(&app), ECU_FAULT_SENSOR_READ);
    assert_int_equal(fw_diag(&app).req_rejected, 2u);
}

static void test_reset_should_go_from_fault_to_init_and_then_to_idle(void **state)
{
    (void)state;
    fw_start(&app, &hal);
    fw_run_until(&app, ECU_MODE_IDLE, 10);
    fw_m.pos_status = ECU_HAL_ERR;
    fw_run(&app, 1);
    fw_m.pos_status = ECU_HAL_OK;
    assert_int_equal(ecu_app_request(&app, ECU_REQ_RESET), ECU_OK);
    fw_run(&app, 1);
    assert_int_equal(fw_mode(&app), ECU_MODE_INIT);
    assert_int_equal(fw_fault(&app), ECU_FAULT_NONE);
    fw_run_until(&app, ECU_MODE_IDLE, 10);
    assert_int_equal(fw_diag(&app).resets, 1u);
    assert_int_equal(fw_diag(&app).faults, 1u);
}

static void test_reset_should_be_rejected_outside_fault(void **state)
{
    (void)state;
    fw_start_run(&app, &hal);
    assert_int_equal(ecu_app_request(&app, ECU_REQ_RESET), ECU_OK);
    fw_run(&app, 1);
    assert_int_equal(fw_mode(&app), ECU_MODE_RUN);
    assert_int_equal(fw_diag(&app).req_rejected, 1u);
}

static void test_ecu_app_request_should_check_its_arguments(void **state)
{
    (void)state;
    fw_start(&app, &hal);
    assert_int_equal(ecu_app_request(NULL, ECU_REQ_ENABLE), ECU_ERR_NULL);
    assert_int_equal(ecu_app_request(&app, 0x80u), ECU_ERR_ARG);
    assert_int_equal(ecu_app_request(&app, 0u), ECU_ERR_ARG);
    assert_int_equal(ecu_app_set_reference(&app, 99u, NULL), ECU_ERR_ARG);
    assert_int_equal(ecu_app_set_reference(&app, ECU_REF_STEP, &(assg_real_t){ fw_r(2000.0) }), ECU_ERR_RANGE);
    assert_int_equal(ecu_app_stream_setpoint(&app, fw_r(-900.0)), ECU_ERR_RANGE);
    assert_int_equal(ecu_app_select_controller(&app, (uint32_t)ECU_CTL_COUNT), ECU_ERR_ARG);
    assert_int_equal(ecu_app_get_status(&app, NULL), ECU_ERR_NULL);
    assert_int_equal(ecu_app_get_diag(NULL, NULL), ECU_ERR_NULL);
    assert_int_equal(ecu_app_period_us(&app, NULL), ECU_ERR_NULL);
}

static void test_run_should_track_a_step_with_every_controller(void **state)
{
    uint32_t k;
    (void)state;
    for (k = 0; k < ECU_CTL_COUNT; k++) {
        fw_start(&app, &hal);
        assert_int_equal(ecu_app_select_controller(&app, k), ECU_OK);
        fw_run_until(&app, ECU_MODE_IDLE, 10);
        assert_int_equal(ecu_app_set_reference(&app, ECU_REF_STEP, &(assg_real_t){ fw_r(260.0) }), ECU_OK);
        assert_int_equal(ecu_app_request(&app, ECU_REQ_ENABLE), ECU_OK);
        fw_run(&app, 3000);
        assert_int_equal(fw_mode(&app), ECU_MODE_RUN);
        assert_true(fabs(fw_d(fw_m.pos) - 260.0) < 0.05);
    }
}

static void test_tick_should_report_the_mode_on_the_status_output_every_tick(void **state)
{
    (void)state;
    fw_start(&app, &hal);
    fw_run(&app, 7);
    assert_int_equal(fw_m.status_calls, 7u);
    assert_int_equal(fw_m.st_mode, ECU_MODE_IDLE);
    assert_int_equal(fw_m.motor_calls, 7u);
    assert_int_equal(fw_diag(&app).ticks, 7u);
}

static void test_tick_should_stop_the_motor_when_the_state_is_corrupt(void **state)
{
    (void)state;
    fw_start_run(&app, &hal);
    app.magic_tail ^= 1u; /* a stray write */
    fw_m.u = fw_r(12.0);
    assert_int_equal(ecu_app_tick(&app), ECU_ERR_STATE);
    assert_true(fw_m.u == ASSG_R(0.0));
    fw_m.strict_wdg = 1; /* no feed expected */
    assert_int_equal(ecu_app_tick(&app), ECU_ERR_STATE);
}

/* Issue 27 item 1: a Save right after a Disable must not write the store while the motor still turns
 * (IDLE ramps the command down at 2 rpm/ms): it waits until the command written to the motor has been
 * 0 for ECU_SAVE_HOLD_US (100 ms = 100 ticks at 1 kHz), then writes all pages. */
static void test_save_after_disable_should_wait_until_the_command_is_zero_and_held(void **state)
{
    (void)state;
    fw_start_run(&app, &hal);
    assert_int_equal(fw_set_real(&app, "ref.a_max_mm_s2", 0.0), ECU_OK);
    assert_int_equal(ecu_app_set_reference(&app, ECU_REF_STEP, &(assg_real_t){ fw_r(300.0) }), ECU_OK);
    fw_run(&app, 30);
    assert_true(fabs(fw_d(fw_m.u)) > 20.0);
    assert_int_equal(ecu_app_request(&app, ECU_REQ_DISABLE), ECU_OK);
    fw_run(&app, 1);
    assert_int_equal(fw_mode(&app), ECU_MODE_IDLE);
    assert_int_equal(ecu_app_request(&app, ECU_REQ_SAVE), ECU_OK);
    fw_run(&app, 1);
    assert_int_equal(fw_m.nv_writes, 0u); /* the command is still ramping */
    fw_run(&app, 600);
    assert_int_equal(fw_m.nv_writes, ECU_PAGE_COUNT);
    assert_int_equal(fw_m.nv_writes_moving, 0u);
    assert_true(fw_m.zero_ticks_at_first_write >= ECU_SAVE_HOLD_US / 1000u);
    assert_int_equal(fw_diag(&app).nv_saves, 1u);
    assert_int_equal(fw_diag(&app).req_rejected, 0u);
    /* a Save pending when RUN starts is refused, not run later */
    assert_int_equal(ecu_app_request(&app, ECU_REQ_ENABLE), ECU_OK);
    fw_run(&app, 1);
    assert_int_equal(fw_mode(&app), ECU_MODE_RUN);
    assert_int_equal(ecu_app_request(&app, ECU_REQ_SAVE), ECU_OK);
    fw_run(&app, 1);
    assert_int_equal(fw_diag(&app).req_rejected, 1u);
    assert_int_equal(ecu_app_request(&app, ECU_REQ_DISABLE), ECU_OK);
    fw_run(&app, 600);
    assert_int_equal(fw_m.nv_writes, ECU_PAGE_COUNT); /* no second save */
}

/* Issue 27 item 3: every start but a power-on is latched as a fault until the master resets it. */
static void test_every_reset_but_power_on_should_be_latched_as_its_fault(void **state)
{
    static const struct {
        ecu_reset_cause_t cause;
        uint32_t fault;
    } cases[] = {
        { ECU_RESET_WATCHDOG, ECU_FAULT_WATCHDOG_RESET }, { ECU_RESET_SOFTWARE, ECU_FAULT_SOFTWARE_RESET },
        { ECU_RESET_OTHER, ECU_FAULT_OTHER_RESET },       { ECU_RESET_FAULT, ECU_FAULT_CRASH_RESET },
        { ECU_RESET_STACK, ECU_FAULT_STACK_OVERFLOW },    { ECU_RESET_CLOCK, ECU_FAULT_CLOCK },
        { (ecu_reset_cause_t)99, ECU_FAULT_OTHER_RESET },
    };
    unsigned i;
    (void)state;
    for (i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        fw_mock_reset(&hal);
        fw_m.cause = cases[i].cause;
        assert_int_equal(ecu_app_init(&app, &hal), ECU_OK);
        assert_int_equal(fw_mode(&app), ECU_MODE_FAULT);
        assert_int_equal(fw_fault(&app), cases[i].fault);
        assert_string_not_equal(ecu_fault_str(cases[i].fault), "?");
        fw_run(&app, 20);
        assert_int_equal(fw_mode(&app), ECU_MODE_FAULT); /* latched */
        assert_int_equal(ecu_app_request(&app, ECU_REQ_ENABLE), ECU_OK);
        fw_run(&app, 1);
        assert_int_equal(fw_mode(&app), ECU_MODE_FAULT); /* cannot be re-enabled */
        assert_int_equal(ecu_app_request(&app, ECU_REQ_RESET), ECU_OK);
        fw_run(&app, 1);
        assert_int_equal(fw_mode(&app), ECU_MODE_INIT);
    }
    fw_mock_reset(&hal);
    assert_int_equal(ecu_app_init(&app, &hal), ECU_OK); /* a power-on */
    assert_int_equal(fw_mode(&app), ECU_MODE_INIT);
}

/* A HAL that cannot tell the reset cause: the start is not known to be a power-on, so it is latched
 * as FAULT OTHER_RESET (and the cause reported as unknown) like any other reset, until the master
 * resets it. */
static void test_a_reset_cause_the_hal_cannot_tell_should_be_latched_as_other_reset(void **state)
{
    (void)state;
    fw_mock_reset(&hal);
    fw_m.cause = ECU_RESET_POWER_ON; /* what it would say: not read, since the call fails */
    fw_m.cause_status = ECU_HAL_ERR;
    assert_int_equal(ecu_app_init(&app, &hal), ECU_OK);
    assert_int_equal(fw_mode(&app), ECU_MODE_FAULT);
    assert_int_equal(fw_fault(&app), ECU_FAULT_OTHER_RESET);
    assert_int_equal(fw_diag(&app).reset_cause, ECU_DIAG_RESET_UNKNOWN);
    fw_run(&app, 20);
    assert_int_equal(fw_mode(&app), ECU_MODE_FAULT); /* latched */
    assert_int_equal(ecu_app_request(&app, ECU_REQ_RESET), ECU_OK);
    fw_run(&app, 1);
    assert_int_equal(fw_mode(&app), ECU_MODE_INIT);
}

/* Issue 27 item 4: a HAL with CAN on a fallback (internal-oscillator) clock starts in FAULT CLOCK. */
static void test_a_fallback_clock_with_can_should_latch_a_clock_fault(void **state)
{
    static const uint8_t sources[] = { ECU_CLOCK_FALLBACK_FULL, ECU_CLOCK_FALLBACK_SLOW, ECU_CLOCK_NOMINAL,
                                       ECU_CLOCK_NOT_MEASURED };
    unsigned i;
    (void)state;
    for (i = 0; i < sizeof sources; i++) {
        fw_mock_reset(&hal);
        fw_can_attach(&hal);
        fw_clock_attach(&hal);
        fw_m.clock.source = sources[i];
        assert_int_equal(ecu_app_init(&app, &hal), ECU_OK);
        assert_int_equal(fw_mode(&app), i < 2u ? ECU_MODE_FAULT : ECU_MODE_INIT);
        assert_int_equal(fw_fault(&app), i < 2u ? ECU_FAULT_CLOCK : ECU_FAULT_NONE);
    }
    /* without CAN the clock's accuracy does not matter to the application */
    fw_mock_reset(&hal);
    fw_clock_attach(&hal);
    fw_m.clock.source = ECU_CLOCK_FALLBACK_SLOW;
    assert_int_equal(ecu_app_init(&app, &hal), ECU_OK);
    assert_int_equal(fw_mode(&app), ECU_MODE_INIT);
}

static void test_mode_and_fault_names_should_be_defined(void **state)
{
    (void)state;
    assert_string_equal(ecu_mode_str(ECU_MODE_RUN), "RUN");
    assert_string_equal(ecu_mode_str(17u), "?");
    assert_string_equal(ecu_fault_str(ECU_FAULT_FOLLOWING), "following error");
    assert_string_equal(ecu_status_str(ECU_ERR_REJECTED), "rejected");
}

/* The internals a PID or an FPID reports (the ControlSliding and ControlPredictor frames): S 0, delta 0 and
 * y_hat the measurement, whatever the record held before (the app keeps one record across controller
 * switches, so a stale S of an SMC-PID would otherwise go out as the PID's). */
static void test_a_pid_and_an_fpid_should_report_no_sliding_variable_nor_prediction(void **state)
{
    static ecu_params_t p;
    static ecu_ctl_t c;
    static const uint32_t kinds[] = { ECU_CTL_PID, ECU_CTL_FPID };
    unsigned i;
    (void)state;
    assert_int_equal(ecu_params_defaults(&p), ECU_OK);
    for (i = 0; i < sizeof kinds / sizeof kinds[0]; i++) {
        ecu_ctl_info_t info;
        assg_real_t u = fw_r(0.0);
        assert_int_equal(ecu_ctl_init(&c, kinds[i], &p), ECU_OK);
        info.s = fw_r(12.5);
        info.delta = fw_r(3.0);
        info.y_hat = fw_r(99.0);
        assert_int_equal(ecu_ctl_step_info(&c, fw_r(260.0), ASSG_R(0.0), ASSG_R(0.0), fw_r(250.0), &u, &info), ECU_OK);
        assert_true(fw_d(info.s) == 0.0);
        assert_true(fw_d(info.delta) == 0.0);
        assert_true(fw_d(info.y_hat) == 250.0);
        assert_true(fw_d(u) > 0.0); /* it did step: 10 mm below the reference */
    }
}

/* ecu_ctl_saturations: a controller not initialised is refused; an initialised one reports its count, 0
 * after init (the app's Diagnostics take it from here) */
static void test_the_saturation_count_should_be_read_from_an_initialised_controller_only(void **state)
{
    static ecu_params_t p;
    static ecu_ctl_t c;
    assg_sat_t n = 99;
    (void)state;
    memset(&c, 0, sizeof c);
    assert_int_equal(ecu_ctl_saturations(&c, &n), ECU_ERR_STATE);
    assert_int_equal(ecu_params_defaults(&p), ECU_OK);
    assert_int_equal(ecu_ctl_init(&c, ECU_CTL_PID, &p), ECU_OK);
    assert_int_equal(ecu_ctl_saturations(&c, &n), ECU_OK);
    assert_int_equal(n, 0);
    n = 99;
    assert_int_equal(ecu_ctl_init(&c, ECU_CTL_ASSG, &p), ECU_OK); /* the library's count (assg_ctrl_saturations) */
    assert_int_equal(ecu_ctl_saturations(&c, &n), ECU_OK);
    assert_int_equal(n, 0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_ecu_app_init_should_reject_null_arguments_and_an_incomplete_hal),
        cmocka_unit_test(test_ecu_app_init_should_start_in_init_with_a_zero_command),
        cmocka_unit_test(test_init_should_go_to_idle_after_init_samples_valid_samples),
        cmocka_unit_test(test_init_should_go_to_fault_on_a_sensor_fault),
        cmocka_unit_test(test_init_should_latch_a_watchdog_reset_as_a_fault),
        cmocka_unit_test(test_enable_should_be_rejected_in_init),
        cmocka_unit_test(test_idle_should_go_to_run_on_enable_with_a_valid_sample),
        cmocka_unit_test(test_idle_should_refuse_enable_when_the_sample_is_invalid),
        cmocka_unit_test(test_run_should_go_to_idle_on_disable_and_ramp_the_command_to_zero),
        cmocka_unit_test(test_run_should_go_to_fault_and_command_zero),
        cmocka_unit_test(test_idle_should_go_to_fault_on_a_sensor_fault),
        cmocka_unit_test(test_fault_should_stay_latched_until_an_explicit_reset),
        cmocka_unit_test(test_reset_should_go_from_fault_to_init_and_then_to_idle),
        cmocka_unit_test(test_reset_should_be_rejected_outside_fault),
        cmocka_unit_test(test_ecu_app_request_should_check_its_arguments),
        cmocka_unit_test(test_run_should_track_a_step_with_every_controller),
        cmocka_unit_test(test_tick_should_report_the_mode_on_the_status_output_every_tick),
        cmocka_unit_test(test_tick_should_stop_the_motor_when_the_state_is_corrupt),
        cmocka_unit_test(test_save_after_disable_should_wait_until_the_command_is_zero_and_held),
        cmocka_unit_test(test_every_reset_but_power_on_should_be_latched_as_its_fault),
        cmocka_unit_test(test_a_reset_cause_the_hal_cannot_tell_should_be_latched_as_other_reset),
        cmocka_unit_test(test_a_pid_and_an_fpid_should_report_no_sliding_variable_nor_prediction),
        cmocka_unit_test(test_the_saturation_count_should_be_read_from_an_initialised_controller_only),
        cmocka_unit_test(test_a_fallback_clock_with_can_should_latch_a_clock_fault),
        cmocka_unit_test(test_mode_and_fault_names_should_be_defined),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
