/*
 * Encoder in, DAC out (board_io_stm32.h).  TIM3: RM0090 18.3.16 (encoder
 * interface mode), 18.4; DAC: RM0090 14.3, 14.5.
 */
#include "board_io_stm32.h"

#include "board.h"
#include "board_io.h"
#include "hal.h"
#include "stm32_gpio.h"
#include "stm32_reg.h"
#include "stm32f405.h"

static board_io_t board_io; /* the board's one encoder and DAC */

#if (1000000 % BOARD_ENC_NM_PER_COUNT) != 0
#error "BOARD_ENC_NM_PER_COUNT must divide 1000000: a whole number of counts per mm"
#endif

assg_real_t board_io_counts_to_mm(int32_t counts)
{
    /* mm = counts / (counts per mm) + zero, rounded to nearest (ties away from zero) and saturated
     * by the scalar layer: one division in either build, a whole number of mm comes out exact */
    assg_sat_t sat = 0;
    return assg_add(assg_from_ratio(counts, (int32_t)(1000000 / BOARD_ENC_NM_PER_COUNT), &sat),
                    ASSG_R(BOARD_ENC_ZERO_MM), &sat);
}

uint32_t board_io_rpm_to_code(assg_real_t rpm)
{
    /* code = 2048 + rpm * 2047 / FS, rounded to nearest (ties away from zero), saturated to 0..4095;
     * NaN (float build) gives the mid code: stop */
    assg_sat_t sat = 0;
    int64_t c = assg_to_int_scaled(rpm, 2047u, (uint32_t)BOARD_DAC_RPM_FS, &sat) + (int64_t)BOARD_DAC_MID;
    if (c < 0) {
        c = 0;
    } else if (c > (int64_t)BOARD_DAC_MAX) {
        c = (int64_t)BOARD_DAC_MAX;
    }
    return (uint32_t)c;
}

void board_io_safe(void)
{
    const uint32_t en = GPIO_BASE(BOARD_DRV_EN_PORT);
    STM32_SET(RCC_AHB1ENR, RCC_AHB1ENR_GPIOA | RCC_AHB1ENR_GPIOB);
    STM32_SET(RCC_APB1ENR, RCC_APB1ENR_DAC);
    /* the enable low first (BSRR reset half: no read-modify-write of ODR), then an output */
    STM32_WR(GPIO_BSRR(en), 1u << (16u + BOARD_DRV_EN_PIN));
    stm32_gpio_mode(BOARD_DRV_EN_PORT, BOARD_DRV_EN_PIN, GPIO_MODE_OUT);
    /* DAC channel 1, output buffer on, mid-scale = 0 rpm (DHR before EN: the first output is 0 rpm) */
    stm32_gpio_mode(BOARD_DAC_PORT, BOARD_DAC_PIN, GPIO_MODE_ANALOG);
    STM32_WR(DAC_DHR12R1, BOARD_DAC_MID);
    STM32_WR(DAC_CR, DAC_CR_EN1);
}

int board_io_start(board_io_t *io)
{
    const uint32_t t = STM32_TIM3_BASE;
    if (io == 0) {
        return ECU_HAL_ERR_ARG;
    }
    board_io_safe();
    STM32_SET(RCC_APB1ENR, RCC_APB1ENR_TIM3);
    stm32_gpio_af(BOARD_ENC_A_PORT, BOARD_ENC_A_PIN, BOARD_ENC_AF);
    stm32_gpio_af(BOARD_ENC_B_PORT, BOARD_ENC_B_PIN, BOARD_ENC_AF);
    /* TI1 -> IC1, TI2 -> IC2 with a digital filter (N = 4 at f_DTS), both edges of both: x4 */
    STM32_WR(TIM_CR1(t), 0u);
    STM32_WR(TIM_CCMR1(t), TIM_CCMR1_CC1S_TI1 | TIM_CCMR1_IC1F(2u) | TIM_CCMR1_CC2S_TI2 | TIM_CCMR1_IC2F(2u));
    STM32_WR(TIM_CCER(t), 0u); /* CC1P = CC2P = 0: non-inverted */
    STM32_WR(TIM_SMCR(t), TIM_SMCR_SMS_ENC3);
    STM32_WR(TIM_ARR(t), 0xFFFFu);
    STM32_WR(TIM_CNT(t), 0u);
    STM32_WR(TIM_CR1(t), TIM_CR1_CEN);
    io->last_cnt = 0u;
    io->last_us = STM32_RD(TIM_CNT(STM32_TIM5_BASE));
    io->lost = 0u;
    io->counts = 0;
    io->dac_code = BOARD_DAC_MID;
    io->started = 1u;
    return ECU_HAL_OK;
}

int board_io_pos(board_io_t *io, assg_real_t *pos_mm)
{
    uint32_t cnt, d, now;
    int32_t delta;
    if (io == 0 || pos_mm == 0) {
        return ECU_HAL_ERR_ARG;
    }
    if (!io->started) {
        return ECU_HAL_ERR;
    }
    now = STM32_RD(TIM_CNT(STM32_TIM5_BASE));
    cnt = STM32_RD(TIM_CNT(STM32_TIM3_BASE)) & 0xFFFFu;
    if ((uint32_t)(now - io->last_us) > BOARD_ENC_GAP_MAX_US && io->dac_code != BOARD_DAC_MID) {
        io->lost = 1u; /* moving, and too long since the last read: the extension may have skipped */
    }
    io->last_us = now;
    if (io->lost) {
        return ECU_HAL_ERR_INVALID;
    }
    d = (cnt - io->last_cnt) & 0xFFFFu;
    delta = (d >= 0x8000u) ? (int32_t)d - 0x10000 : (int32_t)d; /* no implementation-defined conversion */
    io->last_cnt = cnt;
    if ((delta > 0 && io->counts > INT32_MAX - delta) || (delta < 0 && io->counts < INT32_MIN - delta)) {
        return ECU_HAL_ERR_INVALID; /* beyond 2^31 um: not a position of this actuator */
    }
    io->counts += delta;
    *pos_mm = board_io_counts_to_mm(io->counts);
    return ECU_HAL_OK;
}

int board_io_speed(board_io_t *io, assg_real_t rpm)
{
    if (io == 0) {
        return ECU_HAL_ERR_ARG;
    }
    if (!io->started) {
        return ECU_HAL_ERR;
    }
    io->dac_code = board_io_rpm_to_code(rpm);
    STM32_WR(DAC_DHR12R1, io->dac_code);
    STM32_WR(GPIO_BSRR(GPIO_BASE(BOARD_DRV_EN_PORT)), 1u << BOARD_DRV_EN_PIN); /* the drive follows */
    return ECU_HAL_OK;
}

int board_io_hold(board_io_t *io)
{
    if (io == 0) {
        return ECU_HAL_ERR_ARG;
    }
    if (io->started && io->dac_code != BOARD_DAC_MID) {
        return ECU_HAL_ERR; /* commanded to move: no flash operation may stall the core now */
    }
    board_io_safe();
    return ECU_HAL_OK;
}

/* ---- board_io.h: the HAL's sensor and motor ------------------------------------- */
/* Reset_Handler's first call (startup.c, weak default empty): the outputs safe before .data/.bss */
void stm32_board_early(void)
{
    board_io_safe();
}

int board_io_begin(void *ctx)
{
    (void)ctx;
    return board_io.started ? ECU_HAL_OK : board_io_start(&board_io);
}

int board_pos_read(void *ctx, assg_real_t *pos_mm)
{
    (void)ctx;
    if (!board_io.started) {
        (void)board_io_start(&board_io);
    }
    return board_io_pos(&board_io, pos_mm);
}

int board_motor_hold(void *ctx)
{
    (void)ctx;
    return board_io_hold(&board_io);
}

int board_motor_set(void *ctx, assg_real_t speed_rpm)
{
    (void)ctx;
    if (!board_io.started) {
        (void)board_io_start(&board_io);
    }
    return board_io_speed(&board_io, speed_rpm);
}
