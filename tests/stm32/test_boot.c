/*
 * The product's start-up (main_stm32.c, stm32_main_start) on the register models: the IWDG starts
 * first, before the clock, the store, the application and CAN, so that a start-up step that hangs
 * ends in a watchdog reset (which the next start reports and latches as FAULT WatchdogReset)
 * instead of a board that never comes up with the DAC frozen.
 *
 * A hang is a wait of the start-up that lasts: the model's time advances only at the accesses of
 * the range a test slows down (reg_model.h, mtime), so that the IWDG's countdown runs out in that
 * wait and nowhere else.  The LSI is put at the low end of its range (17 kHz, the datasheet's
 * 17-47 kHz, docs/stm32f405.md): the longest timeout, 2.82 s, still ends the hang.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include <cmocka.h>

#include "board.h"
#include "ecu_app.h"
#include "hal_stm32.h"
#include "reg_model.h"
#include "stm32_main.h"
#include "stm32f405.h"

/* the linker script's store symbols: here not two sectors, so the store stays unmounted */
uint32_t __nv_start__;
uint32_t __nv_end__;

static void healthy(void)
{
    model_reset();
    mrcc.hse_works = 1;
    mrcc.pll_works = 1;
    mrcc.switch_works = 1;
}

static void test_the_iwdg_should_start_before_the_clock(void **state)
{
    uint32_t period_us = 0u;
    (void)state;
    healthy();
    assert_int_equal(stm32_main_start(&period_us), 0);
    assert_int_equal(period_us, 1000u);
    assert_int_equal(miwdg.starts, 1u);
    assert_int_equal(miwdg.rcc_cr_at_start, 0u); /* no RCC_CR access before it: the clock came after */
    assert_true(mrcc.cr_accesses > 0u);
    assert_int_equal(miwdg.pr, 3u);
    assert_int_equal(miwdg.rlr, BOARD_IWDG_TIMEOUT_MS); /* 1.5 s at 32 kHz: 1.02 s at 47 kHz, 2.82 s at 17 kHz */
    assert_int_equal(miwdg.reloads, 1u);                /* the start's own: no step of the start-up reloads it */
    assert_int_equal(stm32_main_board()->task.iwdg_on, 1u);
    assert_int_equal(mcan.mcr & CAN_MCR_INRQ, 0u);      /* and the rest came up: CAN on the bus */
}

/* the start-up hangs in the wait of [lo, hi): it must end in an IWDG reset there, after the
 * timeout of the slowest LSI; the next start (healthy) reports it and latches the fault */
static void hang_case(uintptr_t lo, uintptr_t hi, uint32_t *sysclk_at_reset, int *can_at_reset)
{
    jmp_buf reset;
    uint32_t period_us = 0u;
    ecu_app_status_t st;
    uint64_t timeout;
    miwdg.lsi_hz = 17000u;
    mtime.slow_lo = lo;
    mtime.slow_hi = hi;
    mtime.slow_ns = 100000u; /* 100 us per access: a bounded wait of 50 000 polls lasts 5 s */
    if (setjmp(reset) == 0) {
        mreset.to = &reset;
        (void)stm32_main_start(&period_us);
        mreset.to = NULL;
        fail_msg("the start-up came through the hang without a watchdog reset");
    }
    mreset.to = NULL;
    timeout = model_iwdg_timeout_ns();
    assert_int_equal(mreset.iwdg, 1u);
    assert_true(mreset.iwdg_ns >= timeout && mreset.iwdg_ns < timeout + mtime.slow_ns);
    assert_true(timeout > 2800000000u && timeout < 2830000000u); /* 1500 x 32 / 17 kHz = 2.82 s */
    assert_int_equal(miwdg.rcc_cr_at_start, 0u);
    *sysclk_at_reset = stm32_main_board()->clock.sysclk_hz;
    *can_at_reset = stm32_main_board()->can_status;
    /* the next start: the hang gone, the reset reported and latched */
    {
        const uint32_t csr = mrcc.csr;
        healthy();
        mrcc.csr = csr;
    }
    assert_int_equal(stm32_main_start(&period_us), 0);
    assert_int_equal(stm32_main_board()->reset_cause, ECU_RESET_WATCHDOG);
    assert_int_equal(stm32_main_board()->reset_csr & RCC_CSR_IWDGRSTF, RCC_CSR_IWDGRSTF);
    assert_int_equal(ecu_app_get_status(stm32_main_app(), &st), ECU_OK);
    assert_int_equal(st.mode, ECU_MODE_FAULT);
    assert_int_equal(st.fault, ECU_FAULT_WATCHDOG_RESET);
}

static void test_a_crystal_that_never_gets_ready_should_end_in_an_iwdg_reset(void **state)
{
    uint32_t sysclk = 1u;
    int can = 0;
    (void)state;
    healthy();
    mrcc.hse_works = 0; /* HSERDY never: the clock's bounded wait lasts (the first step after the IWDG) */
    hang_case(RCC_CR, RCC_CR + 4u, &sysclk, &can);
    assert_int_equal(sysclk, 0u); /* the reset came in the clock's start-up */
}

static void test_a_can_controller_that_never_answers_should_end_in_an_iwdg_reset(void **state)
{
    uint32_t sysclk = 0u;
    int can = 0;
    (void)state;
    healthy();
    mcan.inak_set_delay = UINT32_MAX; /* INAK never: CAN's start, the last step of the start-up */
    hang_case(CAN_MSR(STM32_CAN1_BASE), CAN_MSR(STM32_CAN1_BASE) + 4u, &sysclk, &can);
    assert_int_equal(sysclk, 168000000u);          /* the clock was up, */
    assert_int_equal(can, STM32_CAN_NOT_STARTED);  /* the reset came in bxcan_init's wait */
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_the_iwdg_should_start_before_the_clock),
        cmocka_unit_test(test_a_crystal_that_never_gets_ready_should_end_in_an_iwdg_reset),
        cmocka_unit_test(test_a_can_controller_that_never_answers_should_end_in_an_iwdg_reset),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
