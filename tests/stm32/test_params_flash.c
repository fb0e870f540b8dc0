/*
 * The application's parameter API (ecu_params_save / ecu_params_load, the
 * unchanged firmware/app/ecu_params.c) on the STM32 port's flash store, with
 * the power cut at every flash operation of a save.  The HAL's nv functions
 * here are the port's (stm32_nv_read / stm32_nv_write in hal_stm32.c do the
 * same two calls); the flash is the model of reg_model.c.
 *
 * After every cut and a restart, ecu_params_load must find all 8 pages
 * (none blank, corrupt or invalid), and the whole set equal to its value
 * before the save or after it (the HAL's nv_commit: the port's set commit).
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include <cmocka.h>

#include "ecu_ctl.h"
#include "ecu_params.h"
#include "reg_model.h"
#include "stm32_nvstore.h"

static nvstore_t st;
static ecu_ctl_t scratch_ctl;
/* the controller pages' check: the library's init on a scratch instance (ecu_ctl_check) */
static const ecu_params_check_t scratch = { ecu_ctl_check, &scratch_ctl };

static int nv_read(void *ctx, uint32_t page, void *buf, uint32_t len)
{
    const int rc = nvstore_read((const nvstore_t *)ctx, page, buf, len);
    return rc == NVS_OK ? ECU_HAL_OK : (rc == NVS_ERR_BLANK ? ECU_HAL_ERR_BLANK : ECU_HAL_ERR_ARG);
}

static int nv_write(void *ctx, uint32_t page, const void *buf, uint32_t len)
{
    return nvstore_write((nvstore_t *)ctx, page, buf, len) == NVS_OK ? ECU_HAL_OK : ECU_HAL_ERR;
}

static int nv_commit(void *ctx)
{
    return nvstore_commit((nvstore_t *)ctx) == NVS_OK ? ECU_HAL_OK : ECU_HAL_ERR;
}

static ecu_hal_t hal_on_flash(void)
{
    ecu_hal_t h;
    memset(&h, 0, sizeof h);
    h.ctx = &st;
    h.nv_read = nv_read;
    h.nv_write = nv_write;
    h.nv_commit = nv_commit; /* as the port's HAL (hal_stm32.c stm32_nv_commit) */
    h.nv_page_size = NVS_PAGE_SIZE;
    h.nv_pages = NVS_PAGES;
    return h;
}

static void mount(void)
{
    assert_int_equal(nvstore_mount(&st, MODEL_FLASH_BASE, 1u, MODEL_FLASH_BASE + MODEL_FLASH_SECTOR, 2u,
                                   MODEL_FLASH_SECTOR),
                     NVS_OK);
}

static int page_equal(const ecu_params_t *a, const ecu_params_t *b, uint32_t page)
{
    const void *da, *db;
    uint32_t la, lb;
    assert_int_equal(ecu_params_page_ref(a, page, &da, &la), ECU_OK);
    assert_int_equal(ecu_params_page_ref(b, page, &db, &lb), ECU_OK);
    return la == lb && memcmp(da, db, la) == 0;
}

/* two valid parameter sets that differ in every page */
static void two_sets(ecu_params_t *a, ecu_params_t *b)
{
    ecu_pval_t v;
    uint32_t id, n = ecu_param_count(), changed[ECU_PAGE_COUNT];
    memset(changed, 0, sizeof changed);
    assert_int_equal(ecu_params_defaults(a), ECU_OK);
    *b = *a;
    /* per page, the first parameter whose move to its range's lower end is accepted */
    for (id = 0; id < n; id++) {
        const ecu_param_desc_t *d;
        ecu_params_t shadow;
        assert_int_equal(ecu_param_desc(id, &d), ECU_OK);
        if (changed[d->page] || memcmp(&d->lo, &d->def, sizeof d->lo) == 0) {
            continue;
        }
        v = d->lo;
        if (ecu_params_write(b, &shadow, &scratch, id, v) == ECU_OK) {
            changed[d->page] = 1u;
        }
    }
    for (id = 0; id < ECU_PAGE_COUNT; id++) {
        assert_true(changed[id]);
        assert_false(page_equal(a, b, id));
    }
}

/* pre saves of set a, then set b cut at every flash operation: after each cut and a restart the
 * load must find all 8 pages, and the set must be a or b as a whole (issue 27 item 6: before the
 * set commit, a cut between page 0 and a controller's gains page loaded a mixed set). */
static uint32_t save_load_power_cut(uint32_t pre, uint32_t *compacted)
{
    static uint32_t snapshot[sizeof mflash.mem / 4u];
    static uint8_t buf[ECU_NV_IMAGE_MAX];
    ecu_params_t a, b, got;
    ecu_nv_report_t rep;
    ecu_hal_t hal;
    uint32_t cut, ops0, runs = 0u, i;
    model_reset();
    two_sets(&a, &b);
    mount();
    hal = hal_on_flash();
    for (i = 0; i < pre; i++) {
        assert_int_equal(ecu_params_save(&a, &hal, buf, sizeof buf, &rep), ECU_OK);
        assert_int_equal(rep.saved, ECU_PAGE_COUNT);
    }
    memcpy(snapshot, mflash.mem, sizeof snapshot);
    ops0 = mflash.ops;
    *compacted = 0u;
    for (cut = 1;; cut++) {
        uint32_t p, new_pages = 0u, c0;
        memcpy(mflash.mem, snapshot, sizeof snapshot);
        model_flash_power_on();
        mount();
        c0 = st.compactions;
        mflash.ops = ops0;
        mflash.cut_at = ops0 + cut;
        (void)ecu_params_save(&b, &hal, buf, sizeof buf, &rep);
        if (!mflash.dead) {
            *compacted = st.compactions - c0; /* the save without a cut: did it compact? */
            break;
        }
        runs++;
        model_flash_power_on();
        mount();
        memset(&rep, 0, sizeof rep);
        assert_int_equal(ecu_params_load(&got, &hal, &scratch, buf, sizeof buf, &rep), ECU_OK);
        assert_int_equal(rep.loaded, ECU_PAGE_COUNT);
        assert_int_equal(rep.blank + rep.crc_errors + rep.foreign + rep.invalid + rep.io_errors, 0);
        for (p = 0; p < ECU_PAGE_COUNT; p++) {
            const int is_a = page_equal(&got, &a, p), is_b = page_equal(&got, &b, p);
            if (!is_a && !is_b) {
                fail_msg("cut at op %u: page %u is neither the old nor the new value", (unsigned)cut, (unsigned)p);
            }
            new_pages += (uint32_t)is_b;
        }
        if (new_pages > 0u && new_pages < ECU_PAGE_COUNT) {
            fail_msg("pre %u, cut at op %u: a mixed set (%u of %u pages new)", (unsigned)pre, (unsigned)cut,
                     (unsigned)new_pages, (unsigned)ECU_PAGE_COUNT);
        }
    }
    assert_int_equal(mflash.program_not_erased, 0);
    /* the uncut save: everything new */
    model_flash_power_on();
    mount();
    assert_int_equal(ecu_params_load(&got, &hal, &scratch, buf, sizeof buf, &rep), ECU_OK);
    assert_int_equal(rep.loaded, ECU_PAGE_COUNT);
    for (i = 0; i < ECU_PAGE_COUNT; i++) {
        assert_true(page_equal(&got, &b, i));
    }
    return runs;
}

static void test_save_load_power_cut(void **state)
{
    uint32_t pre, runs, compacted, with_compaction = 0u;
    (void)state;
    /* pre 1: the save appends; then more saves before, until one fills the sector so that the
     * save compacts on the way (about 20 saves of the 8 pages per 16 KiB sector) */
    for (pre = 1; pre <= 40u && with_compaction == 0u; pre += (pre == 1u) ? 14u : 1u) {
        runs = save_load_power_cut(pre, &compacted);
        print_message("%u saves before: a power cut at each of %u flash operations of the save (%u compactions)\n",
                      (unsigned)pre, (unsigned)runs, (unsigned)compacted);
        assert_true(runs > 8u * 4u); /* at least the header words and the CRC of every page */
        with_compaction += (compacted > 0u) ? 1u : 0u;
    }
    assert_true(with_compaction > 0u);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_save_load_power_cut),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
