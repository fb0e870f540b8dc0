/*
 * The scenario driver's passive mode (the Linux port with --can: the bus is
 * the master): no request of its own, scenario time restarting at each RUN
 * entry, the duration counted from the first tick.
 */
#include "fw_mock.h"

#include <string.h>

#include "ecu_sim.h"

static ecu_sim_t sim;
static ecu_app_t app;
static ecu_hal_t hal;
static ecu_scn_t scn;

static void start(double duration_s)
{
    scn = ecu_scn_builtin;
    scn.duration_s = duration_s;
    assert_int_equal(ecu_sim_init(&sim, &scn, ECU_CTL_PID, NULL), ECU_OK);
    assert_int_equal(ecu_scn_driver_set_passive(&sim.drv, 1), ECU_OK);
    assert_int_equal(ecu_sim_hal(&sim, &hal), ECU_OK);
    assert_int_equal(ecu_app_init(&app, &hal), ECU_OK);
}

static uint32_t mode(void)
{
    ecu_app_status_t s;
    assert_int_equal(ecu_app_get_status(&app, &s), ECU_OK);
    return s.mode;
}

static void ticks(uint32_t n)
{
    uint32_t k;
    for (k = 0; k < n; k++) {
        assert_true(ecu_sim_run_tick(&sim, &app) >= ECU_OK);
        assert_int_equal(sim.drv.status, ECU_OK);
    }
}

static void test_a_passive_driver_should_make_no_request(void **state)
{
    ecu_app_status_t s, s0;
    (void)state;
    start(0.0);
    assert_int_equal(ecu_app_get_status(&app, &s0), ECU_OK);
    ticks(500);
    assert_int_equal(ecu_app_get_status(&app, &s), ECU_OK);
    assert_int_equal(s.mode, ECU_MODE_IDLE);       /* INIT -> IDLE by itself, never RUN */
    assert_int_equal(s.controller, s0.controller); /* the scenario's PID was not selected */
    assert_int_not_equal(s.controller, ECU_CTL_PID);
    assert_true(ecu_scn_time(&sim.drv) == 0.0);     /* no run yet: scenario time 0 */
    assert_int_equal(sim.n, 0);                    /* no metrics outside RUN */
    assert_false(ecu_scn_done(&sim.drv));
}

static void test_scenario_time_should_restart_at_every_run_entry(void **state)
{
    uint32_t entry;
    (void)state;
    start(0.0);
    ticks(300);
    assert_int_equal(ecu_app_request(&app, ECU_REQ_ENABLE), ECU_OK); /* the bus asks for RUN */
    entry = sim.drv.tick;
    ticks(1);
    assert_int_equal(mode(), ECU_MODE_RUN);
    assert_int_equal(sim.drv.run_tick, entry);     /* the RUN entry tick is scenario time 0 */
    ticks(99);
    assert_true(ecu_scn_time(&sim.drv) > 0.0999 && ecu_scn_time(&sim.drv) < 0.1001);
    assert_int_equal(sim.n, 100);
    assert_int_equal(ecu_app_request(&app, ECU_REQ_DISABLE), ECU_OK);
    ticks(200);
    assert_int_equal(mode(), ECU_MODE_IDLE);
    assert_int_equal(sim.n, 100);                  /* metrics only in RUN */
    assert_true(ecu_scn_time(&sim.drv) > 0.2999);  /* keeps counting after the run */
    assert_int_equal(ecu_app_request(&app, ECU_REQ_ENABLE), ECU_OK);
    entry = sim.drv.tick;
    ticks(1);
    assert_int_equal(mode(), ECU_MODE_RUN);
    assert_int_equal(sim.drv.run_tick, entry);
    assert_true(ecu_scn_time(&sim.drv) > 0.0009 && ecu_scn_time(&sim.drv) < 0.0011);
}

static void test_the_duration_should_count_from_the_first_tick(void **state)
{
    uint32_t n = 0;
    (void)state;
    start(0.25);
    while (!ecu_scn_done(&sim.drv) && n < 1000u) {
        ticks(1);
        n++;
    }
    assert_int_equal(n, 250);                      /* without any RUN */
    start(0.0);
    ticks(2000);
    assert_false(ecu_scn_done(&sim.drv));          /* 0: until the port stops */
}

static void test_observe_should_not_touch_an_active_driver(void **state)
{
    ecu_scn_driver_t d;
    (void)state;
    assert_int_equal(ecu_scn_driver_init(&d, &ecu_scn_builtin, ECU_CTL_ASSG), ECU_OK);
    d.tick = 42u;
    ecu_scn_observe(&d, ECU_MODE_RUN);
    assert_int_equal(d.run_tick, 0);
    assert_int_equal(d.enabled, 0);
    assert_int_equal(ecu_scn_driver_set_passive(NULL, 1), ECU_ERR_NULL);
    ecu_scn_observe(NULL, ECU_MODE_RUN);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_a_passive_driver_should_make_no_request),
        cmocka_unit_test(test_scenario_time_should_restart_at_every_run_entry),
        cmocka_unit_test(test_the_duration_should_count_from_the_first_tick),
        cmocka_unit_test(test_observe_should_not_touch_an_active_driver),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
