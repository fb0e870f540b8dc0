/*
 * Encoder in, DAC out (board_io_stm32.c) on the register model: TIM3 set up
 * in encoder mode 3 (RM0090 18.3.16: SMS = 011, CC1S = CC2S = 01), the
 * 16-bit counter extended across wraps in both directions, counts converted
 * with the project's scaling (1 um per count; in the fixed build 65.536 LSB of Q16.16), and
 * the speed command on the 12-bit DAC (0 rpm = 2048, +/-600 rpm = the ends,
 * saturated beyond).  The references are the numbers worked out by hand.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>

#include <cmocka.h>

#include "board_io.h"
#include "board_io_stm32.h"
#include "reg_model.h"
#include "stm32f405.h"

/* the scalar layer's checked conversions: round to nearest, in either build */
static assg_real_t MM(double x)
{
    assg_sat_t sat = 0;
    const assg_real_t r = assg_from_double(x, &sat);
    assert_int_equal(sat, 0);
    return r;
}
#define TO_D(x) assg_to_double(x)
#define RPM(x) MM(x) /* the same conversion to the build's number */

static board_io_t io;

static int setup(void **state)
{
    (void)state;
    model_reset();
    assert_int_equal(board_io_start(&io), 0);
    return 0;
}

static void set_cnt(uint32_t c)
{
    model_mem_set(TIM_CNT(STM32_TIM3_BASE), c & 0xFFFFu);
}

static void test_timer_setup(void **state)
{
    (void)state;
    assert_int_equal(model_mem_get(TIM_SMCR(STM32_TIM3_BASE)) & 0x7u, 3u);
    assert_int_equal(model_mem_get(TIM_CCMR1(STM32_TIM3_BASE)) & 0x303u, 0x101u);
    assert_int_equal(model_mem_get(TIM_ARR(STM32_TIM3_BASE)), 0xFFFFu);
    assert_true((model_mem_get(TIM_CR1(STM32_TIM3_BASE)) & TIM_CR1_CEN) != 0u);
    assert_int_equal(model_mem_get(DAC_DHR12R1), 2048u);
    assert_true((model_mem_get(DAC_CR) & DAC_CR_EN1) != 0u);
    /* PB4/PB5 alternate function 2, PA4 analog */
    assert_int_equal((model_mem_get(GPIO_MODER(GPIO_BASE(1u))) >> 8) & 0xFu, 0xAu);
    assert_int_equal((model_mem_get(GPIO_AFRL(GPIO_BASE(1u))) >> 16) & 0xFFu, 0x22u);
    assert_int_equal((model_mem_get(GPIO_MODER(GPIO_BASE(0u))) >> 8) & 0x3u, 0x3u);
}

static void test_counts_and_wraps(void **state)
{
    assg_real_t mm;
    int32_t i;
    (void)state;
    set_cnt(1000u);
    assert_int_equal(board_io_pos(&io, &mm), 0);
    assert_true(mm == MM(1.0)); /* 1000 counts = 1 mm */
    /* forward across the 16-bit wrap: 250 mm in steps of 30 000 counts */
    for (i = 1; i <= 8; i++) {
        set_cnt(1000u + 30000u * (uint32_t)i);
        assert_int_equal(board_io_pos(&io, &mm), 0);
    }
    assert_int_equal(io.counts, 241000);
    assert_true(mm == MM(241.0));
    /* backwards across zero: below the start */
    for (i = 1; i <= 9; i++) {
        set_cnt(241000u - 30000u * (uint32_t)i);
        assert_int_equal(board_io_pos(&io, &mm), 0);
    }
    assert_int_equal(io.counts, -29000);
    assert_true(mm == MM(-29.0));
    /* one count: 1 um */
    set_cnt((uint32_t)(-29000 + 1));
    assert_int_equal(board_io_pos(&io, &mm), 0);
    assert_true(TO_D(mm) > -28.9995 && TO_D(mm) < -28.9985);
    assert_int_equal(board_io_pos(NULL, &mm), ECU_HAL_ERR_ARG);
}

static void test_dac_scaling(void **state)
{
    (void)state;
    assert_int_equal(board_io_rpm_to_code(MM(0.0)), 2048u);
    assert_int_equal(board_io_rpm_to_code(MM(600.0)), 4095u);
    assert_int_equal(board_io_rpm_to_code(MM(-600.0)), 1u);
    assert_int_equal(board_io_rpm_to_code(MM(300.0)), 3072u);  /* 2048 + 1023.5 -> 3072 (half away) */
    assert_int_equal(board_io_rpm_to_code(MM(-300.0)), 1024u); /* 2048 - 1023.5 -> 1024 */
    assert_int_equal(board_io_rpm_to_code(MM(1.0)), 2051u);    /* 2047/600 = 3.41 codes per rpm */
    assert_int_equal(board_io_rpm_to_code(MM(5000.0)), 4095u); /* saturated */
    assert_int_equal(board_io_rpm_to_code(MM(-5000.0)), 0u);
    assert_int_equal(board_io_speed(&io, MM(300.0)), 0);
    assert_int_equal(model_mem_get(DAC_DHR12R1), 3072u);
}

/* Issue 27 item 1: a long gap between two reads while the motor is commanded to move (a stall of
 * the core) can hide a jump of 65 536 counts (65.536 mm) in the 16-bit extension: the position is
 * then lost, every later read invalid; with the motor held at 0 (a Save's erase) the gap is safe. */
static void test_a_long_gap_while_moving_should_lose_the_position(void **state)
{
    assg_real_t mm;
    uint32_t t = 1000u;
    (void)state;
    model_mem_set(TIM_CNT(STM32_TIM5_BASE), t);
    set_cnt(0u);
    assert_int_equal(board_io_pos(&io, &mm), ECU_HAL_OK);
    /* held at 0: half a second (a 16 KiB erase) is fine */
    t += 500000u;
    model_mem_set(TIM_CNT(STM32_TIM5_BASE), t);
    set_cnt(3u);
    assert_int_equal(board_io_pos(&io, &mm), ECU_HAL_OK);
    assert_true(TO_D(mm) > 0.0029 && TO_D(mm) < 0.0031);
    /* moving at -319.4 rpm (about 1.08 m/s): 0.5 s move 542 mm, 8.27 turns of the counter; the counter
     * shows 542 000 mod 65 536 = 17 712 counts less, which the extension alone would take for -17.7 mm */
    assert_int_equal(board_io_speed(&io, RPM(-319.4)), ECU_HAL_OK);
    t += 1000u;
    model_mem_set(TIM_CNT(STM32_TIM5_BASE), t);
    set_cnt(3u - 1084u);
    assert_int_equal(board_io_pos(&io, &mm), ECU_HAL_OK); /* 1 ms: 1.08 mm, fine */
    t += 500000u;
    model_mem_set(TIM_CNT(STM32_TIM5_BASE), t);
    set_cnt(3u - 1084u - 17712u);
    assert_int_equal(board_io_pos(&io, &mm), ECU_HAL_ERR_INVALID);
    t += 1000u;
    model_mem_set(TIM_CNT(STM32_TIM5_BASE), t);
    assert_int_equal(board_io_speed(&io, RPM(0.0)), ECU_HAL_OK);
    assert_int_equal(board_io_pos(&io, &mm), ECU_HAL_ERR_INVALID); /* lost for good: homing needed */
    /* the bound: 15.6 ms between reads at full speed */
    assert_int_equal(BOARD_ENC_GAP_MAX_US, 15603u);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test_setup(test_timer_setup, setup),
        cmocka_unit_test_setup(test_counts_and_wraps, setup),
        cmocka_unit_test_setup(test_dac_scaling, setup),
        cmocka_unit_test_setup(test_a_long_gap_while_moving_should_lose_the_position, setup),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
