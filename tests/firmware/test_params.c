/*
 * The parameter set: validated writes with rollback, the CRC-checked pages
 * of the non-volatile store and the fall-back to the compiled-in defaults.
 */
#include "fw_mock.h"

#include <string.h>

#include "ecu_param_defaults.h" /* the compiled-in defaults: params/ctl_<kind>.ini */

/* an ASSG kp inside the adaptation bounds, away from the default */
#define KP_IN ((ECU_DEF_ASSG_ADAPT_KP_MIN + 3.0 * ECU_DEF_ASSG_ADAPT_KP_MAX) / 4.0)

static ecu_app_t app;
static ecu_hal_t hal;
static ecu_params_t pset, shadow;
static ecu_ctl_t scratch_ctl;
/* the controller pages' check: the library's init on a scratch instance (ecu_ctl_check) */
static const ecu_params_check_t scratch = { ecu_ctl_check, &scratch_ctl };

static uint32_t id_of(const char *name)
{
    uint32_t id = 0;
    assert_int_equal(ecu_param_find(name, &id), ECU_OK);
    return id;
}

static void test_the_defaults_should_form_a_valid_set(void **state)
{
    uint32_t bad = 99;
    (void)state;
    assert_int_equal(ecu_params_defaults(&pset), ECU_OK);
    assert_int_equal(ecu_params_validate(&pset, &scratch, &bad), ECU_OK);
    assert_true(ecu_param_count() > 100u);
    assert_int_equal(pset.task.period_us, 1000u);
    assert_int_equal(pset.task.controller, ECU_CTL_ASSG);
    /* from params/ctl_assg.ini and scenarios/sine.ini */
    assert_true(pset.assg.smc.kp == ASSG_R(ECU_DEF_ASSG_PID_KP));
    assert_true(pset.ref.sine_amplitude_mm == ASSG_R(100.0));
    assert_true(pset.ref.trap_high_mm == ASSG_R(350.0));
}

static void test_every_descriptor_should_name_a_unique_in_range_default(void **state)
{
    uint32_t i, j, id;
    (void)state;
    assert_int_equal(ecu_params_defaults(&pset), ECU_OK);
    for (i = 0; i < ecu_param_count(); i++) {
        const ecu_param_desc_t *d;
        assert_int_equal(ecu_param_desc(i, &d), ECU_OK);
        assert_int_equal(ecu_param_find(d->name, &id), ECU_OK);
        assert_int_equal(id, i);
        for (j = i + 1; j < ecu_param_count(); j++) {
            const ecu_param_desc_t *e;
            assert_int_equal(ecu_param_desc(j, &e), ECU_OK);
            assert_false(e->page == d->page && e->offset == d->offset); /* no field described twice */
        }
    }
    assert_int_equal(ecu_param_find("no.such.key", &id), ECU_ERR_ARG);
    assert_int_equal(ecu_param_desc(ecu_param_count(), &(const ecu_param_desc_t *){ NULL }), ECU_ERR_ARG);
}

static void test_a_valid_write_should_be_applied(void **state)
{
    ecu_pval_t v;
    (void)state;
    assert_int_equal(ecu_params_defaults(&pset), ECU_OK);
    v.r = ASSG_R(KP_IN);
    assert_int_equal(ecu_params_write(&pset, &shadow, &scratch, id_of("assg.pid.kp"), v), ECU_OK);
    assert_true(pset.assg.smc.kp == ASSG_R(KP_IN));
    assert_int_equal(ecu_params_get(&pset, id_of("assg.pid.kp"), &v), ECU_OK);
    assert_true(v.r == ASSG_R(KP_IN));
}

static void test_a_write_out_of_range_should_be_rejected_and_leave_the_old_value(void **state)
{
    ecu_params_t before;
    ecu_pval_t v;
    (void)state;
    assert_int_equal(ecu_params_defaults(&pset), ECU_OK);
    before = pset;
    v.r = ASSG_R(-1.0);
    assert_int_equal(ecu_params_write(&pset, &shadow, &scratch, id_of("pid.pid.kp"), v), ECU_ERR_RANGE);
    v.u = (uint32_t)ECU_CTL_COUNT; /* one past the last kind (smithpid, 7) */
    assert_int_equal(ecu_params_write(&pset, &shadow, &scratch, id_of("task.controller"), v), ECU_ERR_RANGE);
    v.u = 3u; /* gm1_n below the paper's n >= 4 */
    assert_int_equal(ecu_params_write(&pset, &shadow, &scratch, id_of("assg.sgp.gm1_n"), v), ECU_ERR_RANGE);
#if !ASSG_FIXED
    v.r = NAN;
    assert_int_equal(ecu_params_write(&pset, &shadow, &scratch, id_of("ref.v_max_mm_s"), v), ECU_ERR_RANGE);
#endif
    assert_memory_equal(&pset, &before, sizeof pset);
}

static void test_a_write_failing_a_cross_check_should_roll_back(void **state)
{
    ecu_params_t before;
    ecu_pval_t v;
    (void)state;
    assert_int_equal(ecu_params_defaults(&pset), ECU_OK);
    before = pset;
    /* in range for kp, but above the ASSG's adaptation bound kp_max: the library refuses */
    v.r = ASSG_R(ECU_DEF_ASSG_ADAPT_KP_MAX + 0.5);
    assert_int_equal(ecu_params_write(&pset, &shadow, &scratch, id_of("assg.pid.kp"), v), ECU_ERR_REJECTED);
    /* y_min above y_max */
    v.r = ASSG_R(ECU_DEF_PID_LOOP_Y_MAX_MM + 10.0);
    assert_int_equal(ecu_params_write(&pset, &shadow, &scratch, id_of("pid.loop.y_min_mm"), v), ECU_ERR_REJECTED);
    /* gamma_es above gamma_s */
    v.r = ASSG_R(ECU_DEF_ASSG_SGP_GAMMA_M);
    assert_int_equal(ecu_params_write(&pset, &shadow, &scratch, id_of("assg.sgp.gamma_es"), v), ECU_ERR_REJECTED);
    /* delta_init outside [delta_min, delta_max] */
    v.r = ASSG_R(ECU_DEF_ASSG_SGP_DELTA_MAX + 1.0);
    assert_int_equal(ecu_params_write(&pset, &shadow, &scratch, id_of("assg.sgp.delta_init"), v), ECU_ERR_REJECTED);
    /* the sensor range would no longer contain the sinusoid */
    v.r = ASSG_R(300.0);
    assert_int_equal(ecu_params_write(&pset, &shadow, &scratch, id_of("mon.pos_max_mm"), v), ECU_ERR_REJECTED);
    /* the sinusoid would leave the sensor range */
    v.r = ASSG_R(300.0);
    assert_int_equal(ecu_params_write(&pset, &shadow, &scratch, id_of("ref.sine_amplitude_mm"), v), ECU_ERR_REJECTED);
    assert_memory_equal(&pset, &before, sizeof pset);
}

static void test_ecu_params_functions_should_check_their_arguments(void **state)
{
    ecu_pval_t v;
    ecu_nv_report_t rep;
    uint8_t buf[ECU_NV_IMAGE_MAX];
    (void)state;
    v.u = 0u;
    assert_int_equal(ecu_params_write(NULL, &shadow, &scratch, 0u, v), ECU_ERR_NULL);
    assert_int_equal(ecu_params_write(&pset, &shadow, &scratch, 100000u, v), ECU_ERR_ARG);
    assert_int_equal(ecu_params_get(&pset, 100000u, &v), ECU_ERR_ARG);
    assert_int_equal(ecu_params_validate(NULL, &scratch, NULL), ECU_ERR_NULL);
    assert_int_equal(ecu_params_page_defaults(&pset, 99u), ECU_ERR_ARG);
    assert_int_equal(ecu_params_load(&pset, NULL, &scratch, buf, sizeof buf, &rep), ECU_ERR_NULL);
    assert_int_equal(ecu_params_save(&pset, NULL, buf, sizeof buf, &rep), ECU_ERR_NULL);
}

static void test_the_period_should_not_change_in_run(void **state)
{
    (void)state;
    fw_start_run(&app, &hal);
    assert_int_equal(fw_set_u32(&app, "task.period_us", 500u), ECU_ERR_STATE);
    assert_int_equal(ecu_app_request(&app, ECU_REQ_DISABLE), ECU_OK);
    fw_run(&app, 1);
    assert_int_equal(fw_set_u32(&app, "task.period_us", 500u), ECU_OK);
    {
        uint32_t us = 0;
        assert_int_equal(ecu_app_period_us(&app, &us), ECU_OK);
        assert_int_equal(us, 500u);
    }
    assert_int_equal(fw_diag(&app).param_rejects, 1u);
}

static void test_the_crc32_should_match_the_standard_check_value(void **state)
{
    (void)state;
    assert_int_equal(ecu_crc32(0u, "123456789", 9u), 0xCBF43926u);
    /* chaining: the CRC of the whole equals the CRC continued over the parts */
    assert_int_equal(ecu_crc32(ecu_crc32(0u, "1234", 4u), "56789", 5u), 0xCBF43926u);
}

static void test_a_blank_store_should_give_the_defaults(void **state)
{
    ecu_diag_t d;
    (void)state;
    fw_start(&app, &hal);
    d = fw_diag(&app);
    assert_int_equal(d.nv_load.blank, ECU_PAGE_COUNT);
    assert_int_equal(d.nv_load.loaded, 0u);
    assert_int_equal(ecu_params_defaults(&pset), ECU_OK);
    assert_memory_equal(&app.params, &pset, sizeof pset);
}

/* set a value, save, and start a new application on the same store */
static void save_with_kp(double kp)
{
    fw_start(&app, &hal);
    assert_int_equal(fw_set_real(&app, "assg.pid.kp", kp), ECU_OK);
    assert_int_equal(fw_set_real(&app, "ref.v_max_mm_s", 555.0), ECU_OK);
    assert_int_equal(ecu_app_request(&app, ECU_REQ_SAVE), ECU_OK);
    fw_run(&app, 1);
    assert_int_equal(fw_diag(&app).nv_save.saved, ECU_PAGE_COUNT);
    assert_int_equal(fw_m.nv_writes, ECU_PAGE_COUNT);
}

static void restart_on_the_same_store(void)
{
    fw_m.n_hist = 0;
    assert_int_equal(ecu_app_init(&app, &hal), ECU_OK);
}

static void test_saved_parameters_should_be_loaded_at_the_next_start(void **state)
{
    (void)state;
    save_with_kp(KP_IN);
    restart_on_the_same_store();
    assert_int_equal(fw_diag(&app).nv_load.loaded, ECU_PAGE_COUNT);
    assert_true(app.params.assg.smc.kp == fw_r(KP_IN));
    assert_true(app.params.ref.v_max_mm_s == fw_r(555.0));
}

static void test_a_page_failing_its_crc_should_fall_back_to_its_defaults(void **state)
{
    ecu_diag_t d;
    (void)state;
    save_with_kp(KP_IN);
    fw_m.nv[ECU_PAGE_ASSG][40] ^= 0x10u; /* one flipped bit in the ASSG page */
    restart_on_the_same_store();
    d = fw_diag(&app);
    assert_int_equal(d.nv_load.crc_errors, 1u);
    assert_int_equal(d.nv_load.loaded, ECU_PAGE_COUNT - 1u);
    assert_true(app.params.assg.smc.kp == ASSG_R(ECU_DEF_ASSG_PID_KP)); /* the default */
    assert_true(app.params.ref.v_max_mm_s == fw_r(555.0));      /* the other pages are kept */
}

static void test_a_page_of_another_layout_should_fall_back_to_its_defaults(void **state)
{
    uint32_t crc;
    const uint32_t len = (uint32_t)sizeof(ecu_page_ref_t);
    (void)state;
    save_with_kp(KP_IN);
    /* another schema CRC, with a valid page CRC over it */
    fw_m.nv[ECU_PAGE_REF][4] ^= 0xFFu;
    crc = ecu_crc32(0u, fw_m.nv[ECU_PAGE_REF], ECU_NV_HDR_BYTES + len);
    memcpy(&fw_m.nv[ECU_PAGE_REF][ECU_NV_HDR_BYTES + len], &crc, 4u); /* little-endian host */
    restart_on_the_same_store();
    assert_int_equal(fw_diag(&app).nv_load.foreign, 1u);
    assert_true(app.params.ref.v_max_mm_s != fw_r(555.0));
    assert_true(app.params.assg.smc.kp == fw_r(KP_IN));
}

static void test_a_page_with_a_good_crc_but_invalid_values_should_fall_back(void **state)
{
    uint32_t crc;
    const uint32_t len = (uint32_t)sizeof(ecu_page_task_t);
    const uint32_t bad_period = 7u; /* below the 100 us minimum */
    (void)state;
    save_with_kp(KP_IN);
    memcpy(&fw_m.nv[ECU_PAGE_TASK][ECU_NV_HDR_BYTES + offsetof(ecu_page_task_t, period_us)], &bad_period, 4u);
    crc = ecu_crc32(0u, fw_m.nv[ECU_PAGE_TASK], ECU_NV_HDR_BYTES + len);
    memcpy(&fw_m.nv[ECU_PAGE_TASK][ECU_NV_HDR_BYTES + len], &crc, 4u);
    restart_on_the_same_store();
    assert_int_equal(fw_diag(&app).nv_load.invalid, 1u);
    assert_int_equal(app.params.task.period_us, 1000u);
}

static void test_a_stored_set_failing_a_cross_check_should_reset_the_failing_page(void **state)
{
    ecu_params_t set;
    ecu_nv_report_t rep;
    uint8_t buf[ECU_NV_IMAGE_MAX];
    (void)state;
    fw_mock_reset(&hal);
    /* a set whose pages are each in range but that fails the library: kp above kp_max */
    assert_int_equal(ecu_params_defaults(&set), ECU_OK);
    set.assg.smc.kp = ASSG_R(ECU_DEF_ASSG_ADAPT_KP_MAX + 0.5);
    set.ref.v_max_mm_s = ASSG_R(444.0);
    assert_int_equal(ecu_params_save(&set, &hal, buf, sizeof buf, &rep), ECU_OK);
    assert_int_equal(ecu_app_init(&app, &hal), ECU_OK);
    assert_int_equal(fw_diag(&app).nv_load.invalid, 1u);
    assert_true(app.params.assg.smc.kp == ASSG_R(ECU_DEF_ASSG_PID_KP));
    assert_true(app.params.ref.v_max_mm_s == ASSG_R(444.0));
    assert_int_equal(ecu_params_validate(&app.params, &scratch, NULL), ECU_OK);
}

static void test_an_unreadable_store_should_give_the_defaults(void **state)
{
    (void)state;
    fw_mock_reset(&hal);
    fw_m.nv_read_status = ECU_HAL_ERR;
    assert_int_equal(ecu_app_init(&app, &hal), ECU_OK);
    assert_int_equal(fw_diag(&app).nv_load.io_errors, ECU_PAGE_COUNT);
    assert_int_equal(ecu_params_defaults(&pset), ECU_OK);
    assert_memory_equal(&app.params, &pset, sizeof pset);
}

static void test_a_store_with_too_small_pages_should_be_refused(void **state)
{
    ecu_nv_report_t rep;
    uint8_t buf[ECU_NV_IMAGE_MAX];
    (void)state;
    fw_mock_reset(&hal);
    hal.nv_page_size = 64u;
    assert_int_equal(ecu_params_load(&pset, &hal, &scratch, buf, sizeof buf, &rep), ECU_ERR_NV);
    assert_int_equal(ecu_params_save(&pset, &hal, buf, sizeof buf, &rep), ECU_ERR_NV);
    assert_int_equal(ecu_app_init(&app, &hal), ECU_OK); /* the defaults still run */
    assert_int_equal(fw_m.nv_writes, 0u);
}

static void test_a_save_should_be_refused_in_run(void **state)
{
    (void)state;
    fw_start_run(&app, &hal);
    assert_int_equal(ecu_app_request(&app, ECU_REQ_SAVE), ECU_OK);
    fw_run(&app, 1);
    assert_int_equal(fw_m.nv_writes, 0u);
    assert_int_equal(fw_diag(&app).req_rejected, 1u);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_the_defaults_should_form_a_valid_set),
        cmocka_unit_test(test_every_descriptor_should_name_a_unique_in_range_default),
        cmocka_unit_test(test_a_valid_write_should_be_applied),
        cmocka_unit_test(test_a_write_out_of_range_should_be_rejected_and_leave_the_old_value),
        cmocka_unit_test(test_a_write_failing_a_cross_check_should_roll_back),
        cmocka_unit_test(test_ecu_params_functions_should_check_their_arguments),
        cmocka_unit_test(test_the_period_should_not_change_in_run),
        cmocka_unit_test(test_the_crc32_should_match_the_standard_check_value),
        cmocka_unit_test(test_a_blank_store_should_give_the_defaults),
        cmocka_unit_test(test_saved_parameters_should_be_loaded_at_the_next_start),
        cmocka_unit_test(test_a_page_failing_its_crc_should_fall_back_to_its_defaults),
        cmocka_unit_test(test_a_page_of_another_layout_should_fall_back_to_its_defaults),
        cmocka_unit_test(test_a_page_with_a_good_crc_but_invalid_values_should_fall_back),
        cmocka_unit_test(test_a_stored_set_failing_a_cross_check_should_reset_the_failing_page),
        cmocka_unit_test(test_an_unreadable_store_should_give_the_defaults),
        cmocka_unit_test(test_a_store_with_too_small_pages_should_be_refused),
        cmocka_unit_test(test_a_save_should_be_refused_in_run),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
