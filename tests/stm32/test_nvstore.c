/*
 * The flash parameter store (stm32_nvstore.c over stm32_flash.c) against the
 * model of the flash interface in reg_model.c: unlock with KEY1/KEY2,
 * erase before program (the model counts every program of a word that is not
 * erased), 32-bit parallelism, and a power cut at every operation of a save.
 *
 * A "save" here is what ecu_params_save does through the HAL: one nv_write
 * per page, pages 0..7 in order.  After a cut the test restarts the store
 * from what the flash holds (a new mount, as after a power-on) and checks the
 * promise of stm32_nvstore.h: every page reads back either its value before
 * the save or its new value, every page written completely before the cut
 * has its new value, and nothing else changed.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include <cmocka.h>

#include "reg_model.h"
#include "stm32_flash.h"
#include "stm32_nvstore.h"
#include "stm32_reg.h"
#include "stm32f405.h"

#define SEC_A MODEL_FLASH_BASE
#define SEC_B (MODEL_FLASH_BASE + MODEL_FLASH_SECTOR)
#define PAGE_LEN 220u /* ECU_NV_IMAGE_MAX of the fixed build: the largest page the application writes */

static nvstore_t st;

static int setup(void **state)
{
    (void)state;
    model_reset();
    return 0;
}

static void mount(void)
{
    assert_int_equal(nvstore_mount(&st, SEC_A, 1u, SEC_B, 2u, MODEL_FLASH_SECTOR), NVS_OK);
}

/* the content of page p in "version" v */
static void fill(uint8_t *buf, uint32_t p, uint32_t v, uint32_t len)
{
    uint32_t i;
    for (i = 0; i < len; i++) {
        buf[i] = (uint8_t)(p * 31u + v * 7u + i);
    }
}

static int page_is(uint32_t p, uint32_t v, uint32_t len)
{
    uint8_t want[NVS_PAGE_SIZE], got[NVS_PAGE_SIZE];
    fill(want, p, v, len);
    if (nvstore_read(&st, p, got, len) != NVS_OK) {
        return 0;
    }
    return memcmp(want, got, len) == 0;
}

/* one save of every page at version v; returns how many pages were written without error */
static uint32_t save_all(uint32_t v, uint32_t len)
{
    uint32_t p, ok = 0u;
    for (p = 0; p < NVS_PAGES; p++) {
        uint8_t buf[NVS_PAGE_SIZE];
        fill(buf, p, v, len);
        if (nvstore_write(&st, p, buf, len) == NVS_OK) {
            ok++;
        }
    }
    return ok;
}

static void test_unlock_sequence(void **state)
{
    (void)state;
    assert_int_equal(stm32_flash_unlock(), STM32_FLASH_OK);
    assert_int_equal(mflash.locked, 0);
    assert_int_equal(mflash.bus_error, 0);
    stm32_flash_lock();
    assert_int_equal(mflash.locked, 1);
    /* locked: a program does not happen (and the model flags it) */
    assert_int_not_equal(stm32_flash_program(SEC_A, 0x12345678u), STM32_FLASH_OK);
    assert_int_equal(mflash.mem[0], 0xFFFFFFFFu);
    /* a wrong key locks the interface until reset: unlock reports it */
    model_reset();
    stm32_model_wr(FLASH_KEYR, 0x11111111u);
    assert_int_equal(stm32_flash_unlock(), STM32_FLASH_ERR_LOCKED);
}

static void test_program_erase(void **state)
{
    (void)state;
    assert_int_equal(stm32_flash_unlock(), STM32_FLASH_OK);
    assert_int_equal(stm32_flash_program(SEC_A + 8u, 0xCAFEF00Du), STM32_FLASH_OK);
    assert_int_equal(mflash.mem[2], 0xCAFEF00Du);
    /* programming over a programmed word: the verify catches it, the model counts it */
    assert_int_equal(stm32_flash_program(SEC_A + 8u, 0x0000FFFFu), STM32_FLASH_ERR_VERIFY);
    assert_int_equal(mflash.program_not_erased, 1);
    assert_int_equal(stm32_flash_erase(1u), STM32_FLASH_OK);
    assert_int_equal(mflash.mem[2], 0xFFFFFFFFu);
    assert_int_equal(stm32_flash_program(SEC_A + 2u, 0u), STM32_FLASH_ERR_ARG); /* unaligned */
    assert_int_equal(stm32_flash_erase(12u), STM32_FLASH_ERR_ARG);
}

static void test_blank_then_roundtrip(void **state)
{
    uint8_t buf[NVS_PAGE_SIZE];
    uint32_t p;
    (void)state;
    mount();
    for (p = 0; p < NVS_PAGES; p++) {
        assert_int_equal(nvstore_read(&st, p, buf, PAGE_LEN), NVS_ERR_BLANK);
    }
    assert_int_equal(save_all(1u, PAGE_LEN), NVS_PAGES);
    for (p = 0; p < NVS_PAGES; p++) {
        assert_true(page_is(p, 1u, PAGE_LEN));
    }
    mount(); /* a restart finds the same */
    for (p = 0; p < NVS_PAGES; p++) {
        assert_true(page_is(p, 1u, PAGE_LEN));
    }
    /* a read of more than was written pads with 0xFF, as an erased page would */
    fill(buf, 3u, 2u, 8u);
    assert_int_equal(nvstore_write(&st, 3u, buf, 8u), NVS_OK);
    memset(buf, 0, sizeof buf);
    assert_int_equal(nvstore_read(&st, 3u, buf, 12u), NVS_OK);
    assert_int_equal(buf[8], 0xFF);
    assert_int_equal(buf[11], 0xFF);
    assert_int_equal(nvstore_write(&st, NVS_PAGES, buf, 8u), NVS_ERR_ARG);
    assert_int_equal(nvstore_write(&st, 0u, buf, NVS_PAGE_SIZE + 1u), NVS_ERR_ARG);
    assert_int_equal(mflash.program_not_erased, 0);
}

static void test_many_saves_compact(void **state)
{
    uint32_t v, p;
    (void)state;
    mount();
    for (v = 1; v <= 40u; v++) {
        assert_int_equal(save_all(v, PAGE_LEN), NVS_PAGES);
        for (p = 0; p < NVS_PAGES; p++) {
            assert_true(page_is(p, v, PAGE_LEN));
        }
    }
    /* 320 page writes of 200 B records: about 80 per 16 KiB sector, so a few compactions, each one erase */
    assert_true(st.compactions >= 3u);
    assert_int_equal(mflash.erases, st.compactions);
    assert_int_equal(mflash.program_not_erased, 0);
    assert_int_equal(mflash.program_without_pg, 0);
    assert_int_equal(mflash.program_bad_psize, 0);
    assert_int_equal(mflash.write_while_locked, 0);
    mount();
    for (p = 0; p < NVS_PAGES; p++) {
        assert_true(page_is(p, 40u, PAGE_LEN));
    }
}

/* The start-up's longest store step is the scan of a full sector at the mount (no erase at
 * start): every word is read at most twice (the record headers, then the CRC over the record)
 * plus once for the free space: the bound docs/stm32f405.md turns into time for the IWDG. */
static void test_mount_of_a_full_sector_should_read_each_word_at_most_twice(void **state)
{
    const uint32_t need = 12u + 4u * ((PAGE_LEN + 3u) / 4u), words = MODEL_FLASH_SECTOR / 4u;
    uint32_t n = 0u;
    uint8_t buf[NVS_PAGE_SIZE];
    (void)state;
    mount();
    assert_int_equal(save_all(1u, PAGE_LEN), NVS_PAGES); /* the first write compacted: one sector in use */
    while (st.free_off + need <= st.size) {
        fill(buf, n % NVS_PAGES, 2u + n, PAGE_LEN);
        assert_int_equal(nvstore_write(&st, n % NVS_PAGES, buf, PAGE_LEN), NVS_OK);
        n++;
    }
    assert_true(st.free_off + need > MODEL_FLASH_SECTOR); /* full: the next write compacts */
    mflash.reads = 0u;
    mount();
    print_message("mount of a full sector (%u records): %u word reads of %u words\n", (unsigned)(n + NVS_PAGES),
                  (unsigned)mflash.reads, (unsigned)words);
    assert_true(mflash.reads <= 2u * words + 16u);
    assert_true(page_is((n - 1u) % NVS_PAGES, 2u + n - 1u, PAGE_LEN));
}

/*
 * The power cut.  From a store at version `base_v` (after `pre` saves, so
 * that the cut save sometimes appends and sometimes compacts), cut the power
 * at operation 1, 2, ... of the next save until a save completes uncut.
 */
static uint32_t cut_every_step(uint32_t pre)
{
    static uint32_t snapshot[sizeof mflash.mem / 4u];
    uint32_t v, cut, ops_before, runs = 0u, compacting_cuts = 0u;
    model_reset();
    mount();
    for (v = 1; v <= pre; v++) {
        assert_int_equal(save_all(v, PAGE_LEN), NVS_PAGES);
    }
    memcpy(snapshot, mflash.mem, sizeof snapshot);
    ops_before = mflash.ops;
    for (cut = 1;; cut++) {
        uint32_t p, done;
        memcpy(mflash.mem, snapshot, sizeof snapshot);
        model_flash_power_on();
        mount();
        mflash.ops = ops_before;
        mflash.cut_at = ops_before + cut;
        done = save_all(pre + 1u, PAGE_LEN);
        if (!mflash.dead) {
            /* this save went through: no more steps to cut */
            assert_int_equal(done, NVS_PAGES);
            break;
        }
        runs++;
        if (st.compactions != 0u) {
            compacting_cuts++;
        }
        /* power on again: mount from what the flash holds */
        model_flash_power_on();
        mount();
        for (p = 0; p < NVS_PAGES; p++) {
            uint8_t b[4];
            const int old_v = (pre > 0u) ? page_is(p, pre, PAGE_LEN) : (nvstore_read(&st, p, b, 4u) == NVS_ERR_BLANK);
            const int new_v = page_is(p, pre + 1u, PAGE_LEN);
            if (!old_v && !new_v) {
                fail_msg("cut at op %u (pre %u): page %u lost", (unsigned)cut, (unsigned)pre, (unsigned)p);
            }
            if (p < done && !new_v) {
                fail_msg("cut at op %u: page %u was saved before the cut but reads old", (unsigned)cut, (unsigned)p);
            }
        }
        /* and the store keeps working after the cut */
        assert_int_equal(save_all(pre + 2u, PAGE_LEN), NVS_PAGES);
        for (p = 0; p < NVS_PAGES; p++) {
            assert_true(page_is(p, pre + 2u, PAGE_LEN));
        }
    }
    assert_int_equal(mflash.program_not_erased, 0);
    /* every save has 8 records of 50 words: at least 400 operations to cut */
    assert_true(runs >= 8u * (3u + PAGE_LEN / 4u));
    return compacting_cuts;
}

static void test_power_cut_every_step(void **state)
{
    uint32_t pre, with_compaction = 0u;
    (void)state;
    /* from an empty store, and from stores whose next save appends or has to compact */
    for (pre = 0; pre <= 12u; pre++) {
        with_compaction += cut_every_step(pre);
    }
    assert_true(with_compaction > 0u); /* the compaction path was cut too */
}

static void test_corrupt_sectors(void **state)
{
    uint32_t i;
    (void)state;
    /* a sector of zeros (a raw image write that did not fill with 0xFF) or of garbage: blank, usable */
    for (i = 0; i < MODEL_FLASH_SECTOR / 4u; i++) {
        mflash.mem[i] = 0u;
        mflash.mem[MODEL_FLASH_SECTOR / 4u + i] = i * 2654435761u;
    }
    mount();
    assert_int_equal(st.active, -1);
    assert_int_equal(save_all(5u, PAGE_LEN), NVS_PAGES);
    mount();
    assert_true(page_is(0u, 5u, PAGE_LEN));
    assert_true(page_is(7u, 5u, PAGE_LEN));
    assert_int_equal(mflash.program_not_erased, 0);
}

/* Issue 27 item 5: a worn word in the spare sector makes its compaction fail; the store must not
 * erase 16 KiB again at every later page write (8 erases per Save, beyond the IWDG): one erase,
 * then every write that needs a compaction fails at once until the next mount, and every page
 * keeps its last stored value. */
static void test_worn_spare_should_erase_once(void **state)
{
    uint32_t v, p, e0;
    (void)state;
    mount();
    /* fill the active sector until the next save needs a compaction into sector B */
    for (v = 1; st.active != 1 || st.free_off + 200u <= st.size; v++) {
        uint8_t buf[NVS_PAGE_SIZE];
        fill(buf, v % NVS_PAGES, v, PAGE_LEN);
        assert_int_equal(nvstore_write(&st, v % NVS_PAGES, buf, PAGE_LEN), NVS_OK);
        assert_true(v < 1000u);
    }
    /* sector B is active and nearly full: the spare is A; a worn word inside A's records */
    mflash.worn_addr = SEC_A + 16u + 4u * 60u;
    e0 = mflash.erases;
    assert_int_equal(save_all(v + 1u, PAGE_LEN) < NVS_PAGES, 1);
    assert_int_equal(mflash.erases - e0, 1u); /* one erase, not one per page */
    assert_int_equal(save_all(v + 2u, PAGE_LEN) < NVS_PAGES, 1);
    assert_int_equal(mflash.erases - e0, 1u); /* and none for the next Save */
    assert_int_equal(st.spare_failed, 1u);
    /* every page reads back as a complete, stored version (none lost) */
    mount();
    for (p = 0; p < NVS_PAGES; p++) {
        uint8_t got[NVS_PAGE_SIZE];
        assert_int_equal(nvstore_read(&st, p, got, PAGE_LEN), NVS_OK);
    }
}

/* Issue 27 item 6: a record that decays after it was written (one flipped bit, records after it)
 * is reported, not replaced silently by the page's older record; writing the page again heals it. */
static void test_decayed_record_should_be_reported(void **state)
{
    uint32_t p, commit;
    uint8_t got[NVS_PAGE_SIZE];
    (void)state;
    for (commit = 0; commit < 2u; commit++) {
        model_reset();
        mount();
        assert_int_equal(save_all(10u, PAGE_LEN), NVS_PAGES);
        if (commit) {
            assert_int_equal(nvstore_commit(&st), NVS_OK);
        }
        assert_int_equal(save_all(11u, PAGE_LEN), NVS_PAGES);
        if (commit) {
            assert_int_equal(nvstore_commit(&st), NVS_OK);
        }
        /* one bit of page 3's version 11 (data word 5 of the record) */
        mflash.mem[(st.rec_off[3] + 8u + 20u) / 4u + (uint32_t)st.active * (MODEL_FLASH_SECTOR / 4u)] ^= 0x10u;
        mount();
        assert_int_equal(st.bad_pages, 1u << 3);
        assert_int_equal(nvstore_read(&st, 3u, got, PAGE_LEN), NVS_ERR_CORRUPT); /* not version 10 */
        for (p = 0; p < NVS_PAGES; p++) {
            if (p != 3u) {
                assert_true(page_is(p, 11u, PAGE_LEN));
            }
        }
        assert_int_equal(save_all(12u, PAGE_LEN), NVS_PAGES);
        if (commit) {
            assert_int_equal(nvstore_read(&st, 3u, got, PAGE_LEN), NVS_ERR_CORRUPT); /* until the commit */
            assert_int_equal(nvstore_commit(&st), NVS_OK);
        }
        assert_true(page_is(3u, 12u, PAGE_LEN));
        mount();
        assert_int_equal(st.bad_pages, 0u);
        assert_true(page_is(3u, 12u, PAGE_LEN));
    }
}

/* a cut before the commit: the whole previous set */
static void test_uncommitted_pages_should_not_count(void **state)
{
    uint32_t p;
    (void)state;
    mount();
    assert_int_equal(save_all(1u, PAGE_LEN), NVS_PAGES);
    assert_int_equal(nvstore_commit(&st), NVS_OK);
    for (p = 0; p < 3u; p++) { /* a save cut after three pages */
        uint8_t buf[NVS_PAGE_SIZE];
        fill(buf, p, 2u, PAGE_LEN);
        assert_int_equal(nvstore_write(&st, p, buf, PAGE_LEN), NVS_OK);
    }
    mount();
    for (p = 0; p < NVS_PAGES; p++) {
        assert_true(page_is(p, 1u, PAGE_LEN));
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test_setup(test_unlock_sequence, setup),
        cmocka_unit_test_setup(test_program_erase, setup),
        cmocka_unit_test_setup(test_blank_then_roundtrip, setup),
        cmocka_unit_test_setup(test_many_saves_compact, setup),
        cmocka_unit_test_setup(test_mount_of_a_full_sector_should_read_each_word_at_most_twice, setup),
        cmocka_unit_test_setup(test_power_cut_every_step, setup),
        cmocka_unit_test_setup(test_corrupt_sectors, setup),
        cmocka_unit_test_setup(test_worn_spare_should_erase_once, setup),
        cmocka_unit_test_setup(test_decayed_record_should_be_reported, setup),
        cmocka_unit_test_setup(test_uncommitted_pages_should_not_count, setup),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
