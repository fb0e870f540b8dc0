/*
 * The processor-in-the-loop machinery on the host: the virtual hardware
 * closes the loop on the plant, and the replay of a recorded run reproduces
 * every command bit for bit (and notices a single changed bit).  On the same
 * plant: steps and holds to the end of the stroke with the default reference
 * limits (ecu_ref.h: the stroke window, the default acceleration limit).
 */
#include "fw_mock.h"

#include <math.h>
#include <string.h>

#include "ecu_replay.h"
#include "ecu_sim.h"

#define N_TICKS 3000u

static ecu_sim_t sim;
static ecu_app_t app;
static ecu_hal_t hal;
static ecu_replay_t rp;
static uint8_t rec[32u + 12u * N_TICKS];
static uint32_t n_rec;
static ecu_scn_t scn;

static void put_u32le(uint8_t *b, uint32_t v)
{
    b[0] = (uint8_t)v;
    b[1] = (uint8_t)(v >> 8);
    b[2] = (uint8_t)(v >> 16);
    b[3] = (uint8_t)(v >> 24);
}

static void record(void *user, const ecu_sim_sample_t *s)
{
    uint8_t *p = rec + 32u + 12u * n_rec;
    uint32_t b;
    (void)user;
    if (n_rec >= N_TICKS) {
        return;
    }
    memcpy(&b, &s->y_in, 4u);
    put_u32le(p, b);
    memcpy(&b, &s->r, 4u);
    put_u32le(p + 4, b);
    memcpy(&b, &s->u, 4u);
    put_u32le(p + 8, b);
    n_rec++;
}

static void run_and_record(uint32_t controller)
{
    scn = ecu_scn_builtin;
    scn.duration_s = 2.9;
    n_rec = 0;
    assert_int_equal(ecu_sim_init(&sim, &scn, controller, NULL), ECU_OK);
    assert_int_equal(ecu_sim_hal(&sim, &hal), ECU_OK);
    sim.record = record;
    assert_int_equal(ecu_app_init(&app, &hal), ECU_OK);
    while (!ecu_scn_done(&sim.drv)) {
        assert_true(ecu_sim_run_tick(&sim, &app) >= ECU_OK);
    }
    memcpy(rec, "ECUREC1", 8);
    put_u32le(rec + 8, controller);
    put_u32le(rec + 12, scn.dt_us);
    put_u32le(rec + 16, n_rec);
    put_u32le(rec + 20, sim.drv.run_tick);
    put_u32le(rec + 24, (uint32_t)ASSG_FIXED);
    put_u32le(rec + 28, 12u);
}

#define VECU_SINE_RMSE_M    1.0e-3 /* 1.4 x 0.706 mm: see the test */
#define VECU_SINE_MAX_ERR_M 7.0e-3 /* 1.4 x 5.09 mm */

static void test_the_virtual_ecu_should_track_the_sinusoid_on_the_plant(void **state)
{
    ecu_sim_metrics_t m;
    (void)state;
    run_and_record(ECU_CTL_ASSG);
    assert_int_equal(ecu_sim_metrics(&sim, &m), ECU_OK);
    assert_int_equal(fw_mode(&app), ECU_MODE_RUN);
    assert_true(m.steps == 2900);
    /* The same 2.9 s of scenarios/sine.ini (100 mm, 0.5 Hz) in the SIL runner with the same
     * parameters (build/host/assg_sil --controller assg, duration_s = 2.9): RMSE 0.706 mm, largest
     * error 5.09 mm, in both builds; the virtual ECU measured 0.706 mm and 5.09 mm in both builds
     * too. The bounds are those figures with 40 % of room (a re-tuned controller may move them a
     * little); a controller that outputs nothing gives ~70 mm, and ASSG with its command cut to a
     * fifth gives 3.5 mm and 13 mm (measured): it fails them (the former 10 mm and 20 mm let it pass). */
    assert_true(m.rmse_m < VECU_SINE_RMSE_M);
    assert_true(m.max_abs_err_m < VECU_SINE_MAX_ERR_M);
}

static void test_a_replay_should_reproduce_every_command_bit_for_bit(void **state)
{
    uint32_t c;
    (void)state;
    for (c = 0; c < ECU_CTL_COUNT; c++) {
        run_and_record(c);
        assert_int_equal(ecu_replay_open(&rp, rec, (uint32_t)(32u + 12u * n_rec)), ECU_OK);
        assert_int_equal(ecu_replay_run(&rp, &app, &hal, &scn), ECU_OK);
        assert_int_equal(rp.mism_u, 0u);
        assert_int_equal(rp.mism_r, 0u);
    }
}

static void test_a_replay_should_notice_one_changed_bit(void **state)
{
    (void)state;
    run_and_record(ECU_CTL_ASSG);
    rec[32u + 12u * 1500u + 8u] ^= 1u; /* the command of tick 1500, lowest bit */
    assert_int_equal(ecu_replay_open(&rp, rec, (uint32_t)(32u + 12u * n_rec)), ECU_OK);
    assert_int_equal(ecu_replay_run(&rp, &app, &hal, &scn), ECU_ERR_REJECTED);
    assert_int_equal(rp.mism_u, 1u);
    assert_int_equal(rp.first_mism, 1500u);
}

static void test_a_record_of_the_other_build_should_be_refused_for_replay(void **state)
{
    (void)state;
    run_and_record(ECU_CTL_PID);
    put_u32le(rec + 24, (uint32_t)!ASSG_FIXED);
    assert_int_equal(ecu_replay_open(&rp, rec, (uint32_t)(32u + 12u * n_rec)), ECU_ERR_ARG);
    assert_int_equal(ecu_replay_open_inputs(&rp, rec, (uint32_t)(32u + 12u * n_rec)), ECU_OK);
    assert_int_equal(ecu_replay_open(&rp, rec, 10u), ECU_ERR_ARG);
}

/* ---- moves to the end of the stroke, in closed loop with the plant --------------- */

typedef struct {
    double y_max_mm, y_min_mm;  /* true piston position over the move */
    double y_end_mm, r_end_mm;
    uint32_t mode, fault;
} move_t;

/* The virtual ECU holds mid-stroke (the HOLD scenario at 250 mm, the sinusoid's load and
 * disturbance pulses), then gets `mode` to `level` through the inbox, as a Reference frame
 * does, and runs 4 s. */
static move_t move_to(uint32_t controller, uint32_t mode, double level, double a_max)
{
    move_t mv;
    uint32_t k;
    ecu_app_status_t st;
    scn = ecu_scn_builtin;
    scn.shape = ECU_SCN_HOLD;
    scn.offset_m = 0.25;
    scn.duration_s = 10.0;
    assert_int_equal(ecu_sim_init(&sim, &scn, controller, NULL), ECU_OK);
    assert_int_equal(ecu_sim_hal(&sim, &hal), ECU_OK);
    assert_int_equal(ecu_app_init(&app, &hal), ECU_OK);
    for (k = 0; k < 1000u; k++) {
        assert_true(ecu_sim_run_tick(&sim, &app) >= ECU_OK);
    }
    assert_int_equal(fw_mode(&app), ECU_MODE_RUN);
    if (a_max >= 0.0) {
        assert_int_equal(fw_set_real(&app, "ref.a_max_mm_s2", a_max), ECU_OK);
    }
    assert_int_equal(ecu_app_set_reference(&app, mode, &(assg_real_t){ fw_r(level) }), ECU_OK);
    mv.y_max_mm = -1e9;
    mv.y_min_mm = 1e9;
    for (k = 0; k < 4000u; k++) {
        double y;
        assert_true(ecu_sim_run_tick(&sim, &app) >= ECU_OK);
        y = sim.plant.s.y_m * 1e3;
        mv.y_max_mm = fmax(mv.y_max_mm, y);
        mv.y_min_mm = fmin(mv.y_min_mm, y);
    }
    assert_int_equal(sim.plant_status, 0);
    assert_int_equal(ecu_app_get_status(&app, &st), ECU_OK);
    mv.mode = st.mode;
    mv.fault = st.fault;
    mv.y_end_mm = sim.plant.s.y_m * 1e3;
    mv.r_end_mm = fw_d(app.r);
    return mv;
}

static void test_a_step_and_a_hold_to_499_mm_should_stay_in_run_off_the_end_stop(void **state)
{
    static const uint32_t modes[2] = { ECU_REF_STEP, ECU_REF_HOLD };
    uint32_t c, i;
    (void)state;
    for (c = 0; c < ECU_CTL_COUNT; c++) {
        for (i = 0; i < 2u; i++) {
            const move_t mv = move_to(c, modes[i], 499.0, -1.0); /* the default limits */
            print_message("controller %u, %s to 499 mm: max %.3f mm, end %.3f mm\n", (unsigned)c,
                          i ? "hold" : "step", mv.y_max_mm, mv.y_end_mm);
            assert_int_equal(mv.fault, ECU_FAULT_NONE);
            assert_int_equal(mv.mode, ECU_MODE_RUN);
            assert_true(mv.r_end_mm == ECU_STROKE_MM - ECU_REF_MARGIN_MM); /* held at the window's edge */
            assert_true(fabs(mv.y_end_mm - mv.r_end_mm) < 0.1);
            assert_true(mv.y_max_mm < ECU_STROKE_MM);                     /* never on the end stop */
        }
    }
}

static void test_a_step_to_the_other_end_should_stay_off_the_end_stop(void **state)
{
    const move_t mv = move_to(ECU_CTL_ASSG, ECU_REF_STEP, 1.0, -1.0);
    (void)state;
    assert_int_equal(mv.fault, ECU_FAULT_NONE);
    assert_true(mv.r_end_mm == ECU_REF_MARGIN_MM);
    assert_true(mv.y_min_mm > 0.0);
}

static void test_a_raw_step_to_the_window_edge_should_still_overshoot(void **state)
{
    /* a_max = 0 is the user's raw step: rate-limited only, it overshoots the 495 mm edge onto
     * the end stop (beyond the 500 mm stroke) with every controller, which the default shaping
     * prevents (the test above); how far depends on the tuned gains */
    uint32_t c;
    (void)state;
    for (c = 0u; c < ECU_CTL_COUNT; c++) {
        const move_t mv = move_to(c, ECU_REF_STEP, 499.0, 0.0);
        print_message("controller %u, raw step to 499 mm: max %.3f mm, mode %u, fault %u\n", (unsigned)c,
                      mv.y_max_mm, (unsigned)mv.mode, (unsigned)mv.fault);
        assert_true(mv.y_max_mm > ECU_STROKE_MM);
    }
}

static void test_a_level_beyond_the_stroke_should_be_refused(void **state)
{
    uint32_t k;
    (void)state;
    (void)move_to(ECU_CTL_ASSG, ECU_REF_HOLD, 250.0, -1.0);
    /* inside the sensor window (-10 ... 510 mm) but beyond the 0 ... 500 mm stroke */
    assert_int_equal(ecu_app_set_reference(&app, ECU_REF_STEP, &(assg_real_t){ fw_r(505.0) }), ECU_ERR_RANGE);
    assert_int_equal(ecu_app_set_reference(&app, ECU_REF_HOLD, &(assg_real_t){ fw_r(-5.0) }), ECU_ERR_RANGE);
    assert_int_equal(ecu_app_stream_setpoint(&app, fw_r(500.5)), ECU_ERR_RANGE);
    assert_int_equal(ecu_app_set_reference(&app, ECU_REF_STEP, &(assg_real_t){ fw_r(500.0) }), ECU_OK);
    assert_int_equal(ecu_app_set_reference(&app, ECU_REF_HOLD, &(assg_real_t){ fw_r(250.0) }), ECU_OK);
    for (k = 0; k < 100u; k++) {
        assert_true(ecu_sim_run_tick(&sim, &app) >= ECU_OK);
    }
    assert_true(fabs(fw_d(app.r) - 250.0) < 1e-3); /* the refused commands changed nothing */
    assert_int_equal(fw_mode(&app), ECU_MODE_RUN);
    /* the shape pages: a step target beyond the stroke fails the cross-check */
    assert_int_equal(fw_set_real(&app, "ref.step_mm", 505.0), ECU_ERR_REJECTED);
    assert_int_equal(fw_set_real(&app, "ref.step_mm", 499.0), ECU_OK);
}

/* The vECU's sensor delay (ecu_sim_set_sensor_delay, the scenario's [sensor] delay_s; issue 21's
 * hidden plant): pos_read returns the position of 3 reads before, the first one until then.  The
 * position is set directly (the plant re-initialised at y_k = 100 + k mm, exact on the 1 um grid,
 * no noise), the expectation written from the definition; on the old code there was no delay. */
static void test_a_sensor_delay_should_return_the_position_of_n_reads_before(void **state)
{
    eha_params_t pp;
    unsigned k;
    (void)state;
    scn = ecu_scn_builtin;
    scn.noise_quant_m = 1e-6;
    scn.noise_white_m = 0.0;
    scn.noise_sine_m = 0.0;
    assert_int_equal(ecu_sim_init(&sim, &scn, ECU_CTL_PID, NULL), ECU_OK);
    assert_int_equal(ecu_sim_hal(&sim, &hal), ECU_OK);
    assert_int_equal(ecu_sim_set_sensor_delay(&sim, 3u), ECU_OK);
    assert_int_equal(ecu_sim_set_sensor_delay(&sim, ECU_SIM_DELAY_MAX + 1u), ECU_ERR_ARG);
    assert_int_equal(ecu_sim_set_sensor_delay(NULL, 1u), ECU_ERR_NULL);
    assert_int_equal(eha_params_default(&pp), EHA_OK);
    for (k = 0; k < 20u; k++) {
        assg_real_t y;
        const unsigned src = (k < 3u) ? 0u : k - 3u;
        assert_int_equal(eha_plant_init(&sim.plant, &pp, 0.1 + 1e-3 * (double)k), EHA_OK);
        assert_int_equal(hal.pos_read(hal.ctx, &y), ECU_HAL_OK);
        assert_true(fabs(fw_d(y) - (100.0 + (double)src)) < 2e-3);
    }
    /* 0: no delay */
    assert_int_equal(ecu_sim_set_sensor_delay(&sim, 0u), ECU_OK);
    {
        assg_real_t y;
        assert_int_equal(eha_plant_init(&sim.plant, &pp, 0.3), EHA_OK);
        assert_int_equal(hal.pos_read(hal.ctx, &y), ECU_HAL_OK);
        assert_true(fabs(fw_d(y) - 300.0) < 2e-3);
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_the_virtual_ecu_should_track_the_sinusoid_on_the_plant),
        cmocka_unit_test(test_a_replay_should_reproduce_every_command_bit_for_bit),
        cmocka_unit_test(test_a_replay_should_notice_one_changed_bit),
        cmocka_unit_test(test_a_record_of_the_other_build_should_be_refused_for_replay),
        cmocka_unit_test(test_a_step_and_a_hold_to_499_mm_should_stay_in_run_off_the_end_stop),
        cmocka_unit_test(test_a_step_to_the_other_end_should_stay_off_the_end_stop),
        cmocka_unit_test(test_a_sensor_delay_should_return_the_position_of_n_reads_before),
        cmocka_unit_test(test_a_raw_step_to_the_window_edge_should_still_overshoot),
        cmocka_unit_test(test_a_level_beyond_the_stroke_should_be_refused),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
