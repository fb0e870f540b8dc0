/*
 * The STM32F405 port's guarantees on a real board (issue 27; docs/stm32f405.md, "What the port
 * guarantees"), on the register models:
 *
 *   - the outputs are safe from the start: the DAC at mid-scale (0 rpm) and the drive enable low
 *     right after the board's init (and from stm32_board_early, Reset_Handler's first call),
 *     before any sensor read;
 *   - no flash operation while the motor is commanded to move: the application on this HAL and
 *     store, RUN on a step, Disable, Save at the next tick: every erase and program sees the DAC
 *     at mid-scale and the drive disabled; the HAL's nv_write itself refuses while the DAC is off
 *     mid-scale;
 *   - CAN never joins the bus on the internal oscillator, and the clock security system is on
 *     on the crystal;
 *   - no lost wake-up between the tasks: a timer interrupt after the check for pending periods
 *     wakes the WFI at once;
 *   - a crystal failure in operation (the clock security system's NMI, stm32_nmi; QEMU emulates
 *     no RCC): CAN off the bus (the mailboxes aborted, initialisation mode), the outputs safe,
 *     the cause ClockFail in the .noinit record, the reset requested (SYSRESETREQ); the next
 *     start reports it and latches FAULT ClockFail.  Any other NMI is a crash;
 *   - a decayed record reaches the bus: a Save on the flash store, one bit flipped in page 3's
 *     record, a watchdog reset; the next start's Diagnostics page 9 (decoded from the frames the
 *     bxCAN model sent) names page 3, one io error, one bad record and the reset cause.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include <cmocka.h>

#include "board.h"
#include "board_io.h"
#include "assg_can.h"
#include "ecu_app.h"
#include "hal_stm32.h"
#include "reg_model.h"
#include "stm32_fault.h"
#include "stm32f405.h"

/* the linker script's store symbols: not two sectors, the test mounts the model's flash itself */
uint32_t __nv_start__;
uint32_t __nv_end__;

static stm32_board_t board;
static ecu_hal_t hal;
static ecu_app_t app;

static void init_board(int hse)
{
    model_reset();
    mrcc.hse_works = hse;
    mrcc.pll_works = 1;
    mrcc.switch_works = 1;
    assert_int_equal(stm32_board_init(&board, &hal, 1), 0);
}

static int drive_enabled(void)
{
    return (model_mem_get(GPIO_ODR(GPIO_BASE(BOARD_DRV_EN_PORT))) & (1u << BOARD_DRV_EN_PIN)) != 0u;
}

static void assert_outputs_safe(void)
{
    const uint32_t moder = model_mem_get(GPIO_MODER(GPIO_BASE(BOARD_DRV_EN_PORT)));
    assert_int_equal(model_mem_get(DAC_DHR12R1), 2048u);
    assert_true((model_mem_get(DAC_CR) & DAC_CR_EN1) != 0u);
    assert_int_equal((model_mem_get(GPIO_MODER(GPIO_BASE(BOARD_DAC_PORT))) >> (2u * BOARD_DAC_PIN)) & 3u,
                     GPIO_MODE_ANALOG);
    assert_int_equal((moder >> (2u * BOARD_DRV_EN_PIN)) & 3u, GPIO_MODE_OUT);
    assert_false(drive_enabled());
}

static void test_outputs_should_be_safe_from_the_start(void **state)
{
    (void)state;
    model_reset();
    stm32_board_early(); /* Reset_Handler's first call */
    assert_outputs_safe();
    init_board(1);
    assert_outputs_safe(); /* before any pos_read */
    assert_int_equal(board_motor_set(0, ASSG_R(100.0)), ECU_HAL_OK);
    assert_true(drive_enabled());
    assert_true(model_mem_get(DAC_DHR12R1) > 2048u);
    stm32_board_early(); /* the fault path */
    assert_outputs_safe();
}

/* the plant of the test: 1 um counts on TIM3, moved by the DAC's command (3.395 mm/s per rpm) */
static double counts;
static void plant_tick(void)
{
    const double code = (double)model_mem_get(DAC_DHR12R1);
    const double rpm = drive_enabled() ? (code - 2048.0) * 600.0 / 2047.0 : 0.0;
    int64_t c;
    counts += rpm * 3.395; /* um per 1 ms tick */
    c = (int64_t)counts;
    model_mem_set(TIM_CNT(STM32_TIM3_BASE), (uint32_t)c & 0xFFFFu);
    model_mem_set(TIM_CNT(STM32_TIM5_BASE), model_mem_get(TIM_CNT(STM32_TIM5_BASE)) + 1000u);
}

static void run(unsigned n)
{
    unsigned i;
    for (i = 0; i < n; i++) {
        stm32_task_isr(&board.task);
        assert_int_equal(stm32_task_begin(&board.task), 1u);
        assert_int_equal(ecu_app_tick(&app), ECU_OK);
        (void)stm32_task_end(&board.task, 0);
        plant_tick();
    }
}

static void test_save_after_disable_should_not_touch_the_flash_while_the_motor_turns(void **state)
{
    ecu_app_status_t st;
    ecu_diag_t d;
    const assg_real_t level = ASSG_R(60.0);
    (void)state;
    init_board(1);
    hal.can_send = NULL; /* no bus in this test: no master supervision */
    hal.can_recv = NULL;
    board.nv_mounted = (nvstore_mount(&board.nv, MODEL_FLASH_BASE, 1u, MODEL_FLASH_BASE + MODEL_FLASH_SECTOR, 2u,
                                      MODEL_FLASH_SECTOR) == NVS_OK);
    assert_true(board.nv_mounted);
    counts = 20000.0; /* 20 mm */
    plant_tick();
    assert_int_equal(ecu_app_init(&app, &hal), ECU_OK);
    run(10);
    assert_int_equal(ecu_app_get_status(&app, &st), ECU_OK);
    assert_int_equal(st.mode, ECU_MODE_IDLE);
    assert_int_equal(ecu_app_set_reference(&app, ECU_REF_STEP, &level), ECU_OK);
    assert_int_equal(ecu_app_request(&app, ECU_REQ_ENABLE), ECU_OK);
    run(40);
    assert_int_equal(ecu_app_get_status(&app, &st), ECU_OK);
    assert_int_equal(st.mode, ECU_MODE_RUN);
    assert_true(model_mem_get(DAC_DHR12R1) > 2048u + 20u); /* moving */
    assert_int_equal(ecu_app_request(&app, ECU_REQ_DISABLE), ECU_OK);
    run(1);
    assert_int_equal(ecu_app_request(&app, ECU_REQ_SAVE), ECU_OK);
    run(800);
    assert_int_equal(ecu_app_get_diag(&app, &d), ECU_OK);
    assert_int_equal(d.nv_saves, 1u);
    assert_int_equal(d.nv_save.saved, ECU_PAGE_COUNT);
    assert_true(mioflash.ops > 0u);
    assert_int_equal(mioflash.moving, 0u); /* every erase and program: DAC at 0 rpm, drive disabled */
    assert_int_equal(mioflash.dac_max_off, 0u);
    assert_int_equal(ecu_app_get_status(&app, &st), ECU_OK);
    assert_int_equal(st.mode, ECU_MODE_IDLE);
}

static void test_nv_write_should_refuse_while_the_motor_is_commanded(void **state)
{
    uint8_t page[16];
    (void)state;
    init_board(1);
    board.nv_mounted = (nvstore_mount(&board.nv, MODEL_FLASH_BASE, 1u, MODEL_FLASH_BASE + MODEL_FLASH_SECTOR, 2u,
                                      MODEL_FLASH_SECTOR) == NVS_OK);
    memset(page, 0x5A, sizeof page);
    assert_int_equal(board_motor_set(0, ASSG_R(-319.4)), ECU_HAL_OK);
    assert_int_equal(hal.nv_write(hal.ctx, 3u, page, sizeof page), ECU_HAL_ERR);
    assert_int_equal(mflash.ops, 0u);
    assert_int_equal(board.nv_refused, 1u);
    assert_int_equal(board_motor_set(0, ASSG_R(0.0)), ECU_HAL_OK);
    assert_int_equal(hal.nv_write(hal.ctx, 3u, page, sizeof page), ECU_HAL_OK);
    assert_true(mflash.ops > 0u);
    assert_int_equal(mioflash.moving, 0u);
    assert_false(drive_enabled()); /* held until the next motor_set */
}

static void test_can_should_stay_off_the_bus_on_the_internal_oscillator(void **state)
{
    const uint32_t mcr_reset = 0x00010002u;
    ecu_can_frame_t f;
    (void)state;
    init_board(0); /* no crystal: HSI through the PLL */
    assert_int_equal(board.clock.source, STM32_CLK_SRC_HSI_PLL);
    assert_int_equal(stm32_board_can_start(&board, 5u), STM32_CAN_CLOCK_REFUSED);
    assert_int_equal(mcan.mcr, mcr_reset); /* the controller untouched: asleep, off the bus */
    memset(&f, 0, sizeof f);
    f.id = 0x185u;
    assert_int_equal(hal.can_send(hal.ctx, &f), ECU_HAL_ERR);
    assert_int_equal(mcan.tx_n, 0u);
    assert_true((mrcc.cr & RCC_CR_CSSON) == 0u);
    /* on the crystal: on the bus, the clock security system watching it */
    init_board(1);
    assert_int_equal(board.clock.source, STM32_CLK_SRC_HSE_PLL);
    assert_true((mrcc.cr & RCC_CR_CSSON) != 0u);
    assert_int_equal(stm32_board_can_start(&board, 5u), BXCAN_OK);
}

static stm32_task_t wait_task;
static void timer_isr(void)
{
    stm32_task_isr(&wait_task);
}
static void idle_with_a_timer_interrupt(void)
{
    model_irq_raise(timer_isr); /* the period ends after the check, before the WFI */
}

static void test_a_period_ending_before_the_wfi_should_wake_it(void **state)
{
    (void)state;
    model_reset();
    assert_int_equal(stm32_task_init(&wait_task), 0);
    stm32_task_wait(&wait_task, idle_with_a_timer_interrupt);
    assert_int_equal(mcpu.wfi_calls, 1u);
    assert_int_equal(mcpu.wfi_woken, 1u);
    assert_int_equal(mcpu.wfi_slept, 0u); /* not asleep with a period pending */
    assert_int_equal(stm32_task_begin(&wait_task), 1u);
    (void)stm32_task_end(&wait_task, 0);
    /* a period already pending: no WFI at all */
    stm32_task_isr(&wait_task);
    stm32_task_wait(&wait_task, NULL);
    assert_int_equal(mcpu.wfi_calls, 1u);
    /* nothing pending, nothing comes: the WFI sleeps */
    assert_int_equal(stm32_task_begin(&wait_task), 1u);
    (void)stm32_task_end(&wait_task, 0);
    stm32_task_wait(&wait_task, NULL);
    assert_int_equal(mcpu.wfi_slept, 1u);
}

/* every frame in the mailboxes goes out (TXOK); the last Diagnostics page 9 is kept */
static struct assg_can_diagnostics_t page9;
static uint32_t page9_frames;
static void drain_tx(void)
{
    uint32_t m, guard;
    for (guard = 0; guard < 64u; guard++) {
        uint32_t busy = 0u;
        for (m = 0; m < 3u; m++) {
            if (mcan.busy[m]) {
                uint8_t data[8];
                uint32_t i;
                busy++;
                for (i = 0; i < 4u; i++) {
                    data[i] = (uint8_t)(mcan.tdlr[m] >> (8u * i));
                    data[4u + i] = (uint8_t)(mcan.tdhr[m] >> (8u * i));
                }
                if (model_can_tx_id(m) == ASSG_CAN_DIAGNOSTICS_FRAME_ID && data[0] == 9u) {
                    assert_int_equal(mcan.tdtr[m] & 0xFu, ASSG_CAN_DIAGNOSTICS_LENGTH);
                    assert_int_equal(assg_can_diagnostics_unpack(&page9, data, 8u), 0);
                    page9_frames++;
                }
                model_can_complete(m, 1, 0, 0);
            }
        }
        if (busy == 0u) {
            return;
        }
        bxcan_tx_isr(&board.can); /* the next frames of the queue into the mailboxes */
    }
    fail_msg("the transmit queue does not drain");
}

static void mount_model_store(void)
{
    board.nv_mounted = (nvstore_mount(&board.nv, MODEL_FLASH_BASE, 1u, MODEL_FLASH_BASE + MODEL_FLASH_SECTOR, 2u,
                                      MODEL_FLASH_SECTOR) == NVS_OK);
    assert_true(board.nv_mounted);
}

static void test_a_decayed_page_should_reach_the_bus_on_diagnostics_page_9(void **state)
{
    static uint32_t flash[sizeof mflash.mem / sizeof mflash.mem[0]];
    ecu_params_t p;
    ecu_nv_report_t rep;
    ecu_app_status_t st;
    uint8_t buf[ECU_NV_IMAGE_MAX];
    uint32_t i, rec3 = 0u;
    (void)state;
    init_board(1);
    mount_model_store();
    assert_int_equal(board_motor_set(0, ASSG_R(0.0)), ECU_HAL_OK); /* a Save only with the motor at 0 */
    assert_int_equal(ecu_params_defaults(&p), ECU_OK);
    assert_int_equal(ecu_params_save(&p, &hal, buf, (uint32_t)sizeof buf, &rep), ECU_OK);
    assert_int_equal(rep.saved, ECU_PAGE_COUNT);
    /* one bit of page 3's record decays (records of pages 4..7 and the commit follow it) */
    for (i = 4u; i < sizeof flash / sizeof flash[0]; i++) {
        if (mflash.mem[i] == 0x43455203u) { /* "\0REC" | page 3 (stm32_nvstore.c) */
            rec3 = i;
            break;
        }
    }
    assert_true(rec3 != 0u);
    mflash.mem[rec3 + 5u] ^= 1u << 9;
    /* a watchdog reset; the flash keeps its contents */
    memcpy(flash, mflash.mem, sizeof flash);
    model_reset();
    memcpy(mflash.mem, flash, sizeof flash);
    mrcc.hse_works = 1;
    mrcc.pll_works = 1;
    mrcc.switch_works = 1;
    mrcc.csr = RCC_CSR_IWDGRSTF | RCC_CSR_PINRSTF;
    assert_int_equal(stm32_board_init(&board, &hal, 1), 0);
    mount_model_store();
    assert_int_equal(board.nv.bad_pages, 1u << 3);
    counts = 20000.0;
    plant_tick();
    assert_int_equal(ecu_app_init(&app, &hal), ECU_OK);
    assert_int_equal(stm32_board_can_start(&board, 1u), BXCAN_OK);
    page9_frames = 0u;
    for (i = 0; i < 1001u; i++) {
        run(1);
        drain_tx();
    }
    assert_int_equal(page9_frames, 1u); /* once per can.diag_ms (1000 ms) */
    assert_int_equal(page9.store_failed_pages, 1u << 3);
    assert_int_equal(page9.store_io_errors, 1u); /* the store refused the page: not an older value */
    assert_int_equal(page9.store_crc_errors, 0u);
    assert_int_equal(page9.store_foreign, 0u);
    assert_int_equal(page9.store_invalid, 0u);
    assert_int_equal(page9.store_stats_valid, 1u);
    assert_int_equal(page9.store_bad_records, 1u);
    assert_int_equal(page9.store_flash_errors, 0u);
    assert_int_equal(page9.save_io_errors, 0u);
    assert_int_equal(page9.reset_cause, ECU_RESET_WATCHDOG);
    assert_int_equal(ecu_app_get_status(&app, &st), ECU_OK);
    assert_int_equal(st.mode, ECU_MODE_FAULT);
    assert_int_equal(st.fault, ECU_FAULT_WATCHDOG_RESET);
}

/* the crystal fails while the motor turns and three frames wait in the mailboxes */
static void test_css_nmi_should_leave_the_bus_make_the_outputs_safe_and_reset_with_clockfail(void **state)
{
    jmp_buf reset;
    ecu_can_frame_t f;
    ecu_reset_cause_t cause;
    ecu_app_status_t st;
    const uint32_t sp = MODEL_STACK_TOP - 64u;
    uint32_t m;
    (void)state;
    init_board(1);
    assert_true((mrcc.cr & RCC_CR_CSSON) != 0u);
    assert_int_equal(stm32_board_can_start(&board, 5u), BXCAN_OK);
    memset(&f, 0, sizeof f);
    f.len = 2u;
    for (m = 0; m < 3u; m++) {
        f.id = 0x185u + m;
        assert_int_equal(hal.can_send(hal.ctx, &f), ECU_HAL_OK);
    }
    assert_true(mcan.busy[0] && mcan.busy[1] && mcan.busy[2]);
    assert_int_equal(board_motor_set(0, ASSG_R(300.0)), ECU_HAL_OK);
    assert_true(drive_enabled());
    memset(&stm32_fault_rec, 0, sizeof stm32_fault_rec);
    mrcc.cir = RCC_CIR_CSSF; /* the clock security system saw the crystal stop: NMI */
    if (setjmp(reset) == 0) {
        mreset.to = &reset;
        stm32_nmi(sp);
        fail_msg("stm32_nmi returned: no reset after a crystal failure");
    }
    mreset.to = NULL;
    assert_int_equal(mreset.sysresetreq, 1u); /* the reset requested */
    assert_int_equal(mreset.fatal_exc, 2u);
    /* CAN off the bus: every pending mailbox aborted, initialisation mode requested */
    assert_int_equal(mcan.aborts, 3u);
    assert_false(mcan.busy[0] || mcan.busy[1] || mcan.busy[2]);
    assert_true((mcan.mcr & CAN_MCR_INRQ) != 0u);
    /* the motor command at 0 rpm, the drive disabled */
    assert_outputs_safe();
    assert_int_equal(mrcc.cir & RCC_CIR_CSSF, 0u); /* CSSC: the NMI does not come back at once */
    /* the record for the next start */
    assert_int_equal(stm32_fault_rec.magic, STM32_FAULT_MAGIC);
    assert_int_equal(stm32_fault_rec.cause, ECU_RESET_CLOCK);
    assert_int_equal(stm32_fault_rec.exc, 2u);
    assert_int_equal(stm32_fault_rec.sp, sp);
    /* the next start (the crystal still dead): the cause reported, FAULT ClockFail, off the bus */
    {
        const uint32_t csr = mrcc.csr;
        model_reset();
        mrcc.csr = csr;
        mrcc.pll_works = 1;
        mrcc.switch_works = 1;
        assert_int_equal(stm32_board_init(&board, &hal, 1), 0);
    }
    assert_int_equal(hal.reset_cause(hal.ctx, &cause), ECU_HAL_OK);
    assert_int_equal(cause, ECU_RESET_CLOCK);
    assert_int_equal(board.fault_exc, 2u);
    assert_int_equal(ecu_app_init(&app, &hal), ECU_OK);
    assert_int_equal(ecu_app_get_status(&app, &st), ECU_OK);
    assert_int_equal(st.mode, ECU_MODE_FAULT);
    assert_int_equal(st.fault, ECU_FAULT_CLOCK);
    assert_int_equal(stm32_board_can_start(&board, 5u), STM32_CAN_CLOCK_REFUSED);
}

/* an NMI that is not the clock security system's: a crash (the stacked PC kept) */
static void test_other_nmi_should_reset_as_a_crash(void **state)
{
    jmp_buf reset;
    const uint32_t sp = MODEL_STACK_TOP - 128u;
    (void)state;
    init_board(1);
    assert_int_equal(board_motor_set(0, ASSG_R(-200.0)), ECU_HAL_OK);
    model_mem_set(sp + 24u, 0x08004321u); /* the stacked PC */
    memset(&stm32_fault_rec, 0, sizeof stm32_fault_rec);
    if (setjmp(reset) == 0) {
        mreset.to = &reset;
        stm32_nmi(sp);
        fail_msg("stm32_nmi returned");
    }
    mreset.to = NULL;
    assert_int_equal(mreset.sysresetreq, 1u);
    assert_outputs_safe();
    assert_int_equal(stm32_fault_rec.magic, STM32_FAULT_MAGIC);
    assert_int_equal(stm32_fault_rec.cause, ECU_RESET_FAULT);
    assert_int_equal(stm32_fault_rec.exc, 2u);
    assert_int_equal(stm32_fault_rec.pc, 0x08004321u);
    assert_int_equal(mcan.aborts, 0u);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_outputs_should_be_safe_from_the_start),
        cmocka_unit_test(test_save_after_disable_should_not_touch_the_flash_while_the_motor_turns),
        cmocka_unit_test(test_nv_write_should_refuse_while_the_motor_is_commanded),
        cmocka_unit_test(test_can_should_stay_off_the_bus_on_the_internal_oscillator),
        cmocka_unit_test(test_a_period_ending_before_the_wfi_should_wake_it),
        cmocka_unit_test(test_css_nmi_should_leave_the_bus_make_the_outputs_safe_and_reset_with_clockfail),
        cmocka_unit_test(test_other_nmi_should_reset_as_a_crash),
        cmocka_unit_test(test_a_decayed_page_should_reach_the_bus_on_diagnostics_page_9),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
