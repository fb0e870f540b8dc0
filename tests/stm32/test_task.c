/*
 * The control task's watchdog rule and overrun detection (stm32_task.c), and
 * the clock start-up with its fallbacks (stm32_clock.c), on the register
 * models of the IWDG and the RCC (reg_model.c).  QEMU emulates neither the
 * IWDG nor the RCC; the QEMU boot image only sees the "nothing ready" path.
 *
 * The rule (stm32_task.h): the IWDG is reloaded (KR = 0xAAAA, RM0090 21.4.1)
 * only at the end of a task that completed (ecu_app_tick returned ECU_OK),
 * during which the application asked for a feed and no period elapsed.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>

#include <cmocka.h>

#include "reg_model.h"
#include "stm32_clock.h"
#include "stm32_task.h"
#include "stm32f405.h"

static stm32_task_t t;

static int setup(void **state)
{
    (void)state;
    model_reset();
    assert_int_equal(stm32_task_init(&t), 0);
    assert_int_equal(stm32_task_iwdg_start(&t, 1500u), 0);
    return 0;
}

static void test_iwdg_start(void **state)
{
    (void)state;
    assert_int_equal(miwdg.starts, 1);
    assert_int_equal(miwdg.unlocks, 1);
    assert_int_equal(miwdg.pr, 3);       /* /32: 1 kHz from the 32 kHz LSI */
    assert_int_equal(miwdg.rlr, 1500);   /* 1.5 s */
    assert_int_equal(miwdg.reloads, 1);  /* the start reloads once */
    assert_int_equal(stm32_task_iwdg_start(&t, 0u), -1);
    assert_int_equal(stm32_task_iwdg_start(&t, 4096u), -1);
}

/* one period and one task: feed requested or not, status, an interrupt during the task */
static int one_task(int request_feed, int status, int period_during_task)
{
    stm32_task_isr(&t);
    assert_int_equal(stm32_task_begin(&t), 1);
    if (request_feed) {
        stm32_task_request_feed(&t);
    }
    if (period_during_task) {
        stm32_task_isr(&t);
    }
    return stm32_task_end(&t, status);
}

static void test_feed_only_by_a_completed_task(void **state)
{
    uint32_t r0;
    (void)state;
    r0 = miwdg.reloads;
    /* a healthy task that asked: reload */
    assert_int_equal(one_task(1, 0, 0), 1);
    assert_int_equal(miwdg.reloads, r0 + 1u);
    /* the application did not ask (loop unhealthy): no reload */
    assert_int_equal(one_task(0, 0, 0), 0);
    assert_int_equal(miwdg.reloads, r0 + 1u);
    /* the application asked but the tick failed (ECU_ERR_STATE = -5 or any error): no reload */
    assert_int_equal(one_task(1, -5, 0), 0);
    assert_int_equal(miwdg.reloads, r0 + 1u);
    /* a period elapsed during the task: an overrun, no reload */
    assert_int_equal(one_task(1, 0, 1), 0);
    assert_int_equal(miwdg.reloads, r0 + 1u);
    assert_int_equal(t.overruns, 1);
    /* the period that elapsed during the last task is taken next: the task after it is on time */
    assert_int_equal(stm32_task_begin(&t), 1);
    stm32_task_request_feed(&t);
    assert_int_equal(stm32_task_end(&t, 0), 1);
    assert_int_equal(miwdg.reloads, r0 + 2u);
    assert_int_equal(t.feeds, 2);
    assert_int_equal(t.withheld, 3);
    /* a feed request outside a task (no task running) is ignored */
    stm32_task_request_feed(&t);
    assert_int_equal(t.feed_req, 0);
}

static void test_hung_task_never_feeds(void **state)
{
    uint32_t r0, i;
    (void)state;
    r0 = miwdg.reloads;
    /* the task begins and never ends: periods keep coming, nothing reloads the IWDG */
    stm32_task_isr(&t);
    assert_int_equal(stm32_task_begin(&t), 1);
    stm32_task_request_feed(&t);
    for (i = 0; i < 2000u; i++) {
        stm32_task_isr(&t);
    }
    assert_int_equal(miwdg.reloads, r0);
    assert_int_equal(t.pending, 2000);
    /* when it finally ends it is an overrun and does not feed; the next begin takes every missed period */
    assert_int_equal(stm32_task_end(&t, 0), 0);
    assert_int_equal(stm32_task_begin(&t), 2000);
    assert_int_equal(t.skipped, 1999);
}

static void test_no_period_no_task(void **state)
{
    (void)state;
    assert_int_equal(stm32_task_begin(&t), 0);
    assert_int_equal(t.running, 0);
    assert_int_equal(t.tasks, 0);
}

/* ---- clock ---- */
static void test_clock_nominal(void **state)
{
    stm32_clock_t c;
    (void)state;
    model_reset();
    mrcc.hse_works = 1;
    mrcc.pll_works = 1;
    mrcc.switch_works = 1;
    assert_int_equal(stm32_clock_init(&c, 8000000u, 1000u), 0);
    assert_int_equal(c.failed, 0);
    assert_int_equal(c.source, STM32_CLK_SRC_HSE_PLL);
    assert_int_equal(c.sysclk_hz, 168000000u);
    assert_int_equal(c.pclk1_hz, 42000000u);
    assert_int_equal(c.tim1_hz, 84000000u);
    /* RM0090 6.3.2: 8 MHz / M 4 = 2 MHz, x N 168 = 336 MHz, / P 2 = 168 MHz, / Q 7 = 48 MHz, source HSE */
    assert_int_equal(mrcc.pllcfgr & 0x3Fu, 4u);
    assert_int_equal((mrcc.pllcfgr >> 6) & 0x1FFu, 168u);
    assert_int_equal((mrcc.pllcfgr >> 16) & 0x3u, 0u);
    assert_int_equal((mrcc.pllcfgr >> 24) & 0xFu, 7u);
    assert_true((mrcc.pllcfgr & RCC_PLLCFGR_SRC_HSE) != 0u);
    /* 5 wait states before the switch; APB1 /4, APB2 /2 */
    assert_int_equal(model_mem_get(FLASH_ACR) & 0x7u, 5u);
    assert_int_equal((mrcc.cfgr >> 10) & 0x7u, 5u);
    assert_int_equal((mrcc.cfgr >> 13) & 0x7u, 4u);
    assert_string_equal(stm32_clock_str(&c), "hse-pll 168 MHz");
}

static void test_clock_fallbacks(void **state)
{
    stm32_clock_t c;
    (void)state;
    /* no crystal: the PLL from HSI, still 168 MHz, the reason kept */
    model_reset();
    mrcc.pll_works = 1;
    mrcc.switch_works = 1;
    assert_int_equal(stm32_clock_init(&c, 8000000u, 1000u), 1);
    assert_int_equal(c.failed, STM32_CLK_FAIL_HSE);
    assert_int_equal(c.source, STM32_CLK_SRC_HSI_PLL);
    assert_int_equal(c.sysclk_hz, 168000000u);
    assert_int_equal(mrcc.pllcfgr & 0x3Fu, 8u); /* 16 MHz / 8 = 2 MHz */
    assert_true((mrcc.pllcfgr & RCC_PLLCFGR_SRC_HSE) == 0u);
    assert_int_equal(mrcc.cr & RCC_CR_HSEON, 0u);
    assert_true(mrcc.hse_reads <= 1001u); /* the wait was bounded */
    /* nothing ready (QEMU): HSI at 16 MHz, every bus at 16 MHz, zero wait states */
    model_reset();
    assert_int_equal(stm32_clock_init(&c, 8000000u, 1000u), 1);
    assert_int_equal(c.failed, STM32_CLK_FAIL_HSE | STM32_CLK_FAIL_PLL);
    assert_int_equal(c.source, STM32_CLK_SRC_HSI);
    assert_int_equal(c.sysclk_hz, 16000000u);
    assert_int_equal(c.pclk1_hz, 16000000u);
    assert_int_equal(c.tim1_hz, 16000000u);
    assert_int_equal(mrcc.cfgr & RCC_CFGR_SW_MASK, RCC_CFGR_SW_HSI);
    assert_int_equal(model_mem_get(FLASH_ACR) & 0x7u, 0u);
    assert_string_equal(stm32_clock_str(&c), "hsi 16 MHz (fallback: hse timeout, pll timeout)");
    /* the PLL locks but the switch never shows: back to HSI */
    model_reset();
    mrcc.hse_works = 1;
    mrcc.pll_works = 1;
    assert_int_equal(stm32_clock_init(&c, 8000000u, 1000u), 1);
    assert_int_equal(c.failed, STM32_CLK_FAIL_SWITCH);
    assert_int_equal(c.sysclk_hz, 16000000u);
    assert_int_equal(mrcc.cfgr & RCC_CFGR_SW_MASK, RCC_CFGR_SW_HSI);
    assert_int_equal(stm32_clock_init(NULL, 8000000u, 1000u), -1);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test_setup(test_iwdg_start, setup),
        cmocka_unit_test_setup(test_feed_only_by_a_completed_task, setup),
        cmocka_unit_test_setup(test_hung_task_never_feeds, setup),
        cmocka_unit_test_setup(test_no_period_no_task, setup),
        cmocka_unit_test_setup(test_clock_nominal, setup),
        cmocka_unit_test_setup(test_clock_fallbacks, setup),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
