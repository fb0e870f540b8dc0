/*
 * Diagnostics page 9 on the mock HAL (any port): the pages the load at start-up could not take
 * from the store and why, the store's own counters only where the HAL has nv_stats (saturated to
 * their fields), the last Save's failures, and the reset cause (15 when the HAL cannot tell).
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include <cmocka.h>

#include "assg_can.h"
#include "ecu_app.h"
#include "ecu_params.h"
#include "fw_mock.h"

static struct assg_can_diagnostics_t last_page9(void)
{
    struct assg_can_diagnostics_t d;
    unsigned i;
    memset(&d, 0, sizeof d);
    d.page = 0xFFu;
    for (i = (fw_m.n_tx > FW_CAN_TX) ? fw_m.n_tx - FW_CAN_TX : 0u; i < fw_m.n_tx; i++) {
        const ecu_can_frame_t *f = &fw_m.tx[i % FW_CAN_TX];
        struct assg_can_diagnostics_t x;
        if (f->id == ASSG_CAN_DIAGNOSTICS_FRAME_ID && assg_can_diagnostics_unpack(&x, f->data, f->len) == 0 &&
            x.page == 9u) {
            d = x;
        }
    }
    return d;
}

static uint32_t get_u32(const uint8_t *b)
{
    return (uint32_t)b[0] | ((uint32_t)b[1] << 8) | ((uint32_t)b[2] << 16) | ((uint32_t)b[3] << 24);
}

static void put_u32(uint8_t *b, uint32_t v)
{
    b[0] = (uint8_t)v;
    b[1] = (uint8_t)(v >> 8);
    b[2] = (uint8_t)(v >> 16);
    b[3] = (uint8_t)(v >> 24);
}

/* page p's image with another schema CRC and a CRC that holds: a page of another build */
static void make_foreign(uint32_t p)
{
    uint8_t *b = fw_m.nv[p];
    const uint32_t n = ECU_NV_HDR_BYTES + (get_u32(b + 8) >> 16);
    put_u32(b + 4, get_u32(b + 4) ^ 0x5A5A5A5Au);
    put_u32(b + n, ecu_crc32(0u, b, n));
}

static void test_page_9_should_name_the_pages_the_load_could_not_take(void **state)
{
    ecu_app_t app;
    ecu_hal_t hal;
    ecu_params_t p;
    ecu_nv_report_t rep;
    uint8_t buf[ECU_NV_IMAGE_MAX];
    struct assg_can_diagnostics_t d;
    (void)state;
    fw_mock_reset(&hal);
    fw_can_attach(&hal);
    assert_int_equal(ecu_params_defaults(&p), ECU_OK);
    assert_int_equal(ecu_params_save(&p, &hal, buf, (uint32_t)sizeof buf, &rep), ECU_OK);
    fw_m.nv[2][ECU_NV_HDR_BYTES + 3u] ^= 0x10u; /* page 2: its CRC fails */
    make_foreign(5u);                           /* page 5: another build's layout */
    fw_m.written[6] = 0u;                       /* page 6: never written (not an error) */
    fw_m.nv[11][ECU_NV_HDR_BYTES + 3u] ^= 0x10u; /* page 11 (smithpid), the last: bit 11 of the 12 */
    fw_m.cause = ECU_RESET_STACK;
    assert_int_equal(ecu_app_init(&app, &hal), ECU_OK);
    fw_run(&app, 1000);
    d = last_page9();
    assert_int_equal(d.page, 9u);
    assert_int_equal(d.store_failed_pages, (1u << 2) | (1u << 5) | (1u << 11));
    assert_int_equal(d.store_crc_errors, 2u);
    assert_int_equal(d.store_foreign, 1u);
    assert_int_equal(d.store_io_errors, 0u);
    assert_int_equal(d.store_invalid, 0u);
    assert_int_equal(d.store_stats_valid, 0u); /* no nv_stats: not measured, zeros */
    assert_int_equal(d.store_bad_records, 0u);
    assert_int_equal(d.reset_cause, ECU_RESET_STACK);
    assert_int_equal(d.save_io_errors, 0u);
}

static int stats_calls;
static int mock_nv_stats(void *ctx, ecu_nv_stats_t *st)
{
    (void)ctx;
    stats_calls++;
    st->bad_records = 5000u;  /* 12 bits on the bus: 4095 */
    st->flash_errors = 300u;  /* 4 bits: 15 */
    return ECU_HAL_OK;
}

static int failing_reset_cause(void *ctx, ecu_reset_cause_t *c)
{
    (void)ctx;
    (void)c;
    return ECU_HAL_ERR;
}

static void test_page_9_should_saturate_the_store_counters_and_say_an_unknown_reset(void **state)
{
    ecu_app_t app;
    ecu_hal_t hal;
    struct assg_can_diagnostics_t d;
    (void)state;
    fw_mock_reset(&hal);
    fw_can_attach(&hal);
    hal.nv_stats = mock_nv_stats;
    hal.reset_cause = failing_reset_cause;
    stats_calls = 0;
    assert_int_equal(ecu_app_init(&app, &hal), ECU_OK);
    fw_run(&app, 1000);
    d = last_page9();
    assert_int_equal(d.page, 9u);
    assert_int_equal(d.store_stats_valid, 1u);
    assert_int_equal(d.store_bad_records, 4095u);
    assert_int_equal(d.store_flash_errors, 15u);
    assert_int_equal(d.store_failed_pages, 0u); /* a blank store: nothing failed */
    assert_int_equal(d.reset_cause, 15u);       /* the HAL could not tell */
    assert_int_equal(stats_calls, 1);           /* once per Diagnostics period */
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_page_9_should_name_the_pages_the_load_could_not_take),
        cmocka_unit_test(test_page_9_should_saturate_the_store_counters_and_say_an_unknown_reset),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
