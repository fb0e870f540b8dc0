/*
 * System clock: HSE -> PLL -> 168 MHz with bounded waits and an HSI fallback
 * (stm32_clock.h).  RM0090 6.3.1 (RCC_CR), 6.3.2 (RCC_PLLCFGR), 6.3.3
 * (RCC_CFGR), 3.5.1 (flash wait states).
 */
#include "stm32_clock.h"

#include "stm32_reg.h"
#include "stm32f405.h"

/* Wait until (reg & mask) == want, at most max_polls reads. \return 1 when it came. */
static int wait_bits(uint32_t reg, uint32_t mask, uint32_t want, uint32_t max_polls)
{
    uint32_t i;
    for (i = 0; i < max_polls; i++) {
        if ((STM32_RD(reg) & mask) == want) {
            return 1;
        }
    }
    return 0;
}

static void set_hsi_only(stm32_clock_t *c)
{
    /* back to HSI with every prescaler at 1 (the reset state), zero wait states */
    STM32_WR(RCC_CFGR, RCC_CFGR_SW_HSI);
    STM32_CLR(RCC_CR, RCC_CR_PLLON);
    STM32_WR(FLASH_ACR, FLASH_ACR_LATENCY(0) | FLASH_ACR_PRFTEN | FLASH_ACR_ICEN | FLASH_ACR_DCEN);
    c->sysclk_hz = STM32_HSI_HZ;
    c->pclk1_hz = STM32_HSI_HZ;
    c->pclk2_hz = STM32_HSI_HZ;
    c->tim1_hz = STM32_HSI_HZ;
    c->source = STM32_CLK_SRC_HSI;
}

int stm32_clock_init(stm32_clock_t *clk, uint32_t hse_hz, uint32_t max_polls)
{
    uint32_t src_hz, pllcfgr;
    if (clk == 0) {
        return -1;
    }
    clk->failed = 0u;
    /* HSI is on after reset (RCC_CR reset value 0x0000XX83); make sure of it */
    STM32_SET(RCC_CR, RCC_CR_HSION);
    /* 1. the crystal */
    STM32_SET(RCC_CR, RCC_CR_HSEON);
    if (hse_hz != 0u && hse_hz % 2000000u == 0u &&
        wait_bits(RCC_CR, RCC_CR_HSERDY, RCC_CR_HSERDY, max_polls)) {
        src_hz = hse_hz;
        pllcfgr = RCC_PLLCFGR_SRC_HSE;
    } else {
        clk->failed |= STM32_CLK_FAIL_HSE;
        STM32_CLR(RCC_CR, RCC_CR_HSEON);
        src_hz = STM32_HSI_HZ;
        pllcfgr = 0u;
    }
    /* 2. PLL: VCO input 2 MHz (M), VCO 336 MHz (N = 168), SYSCLK = VCO / 2, 48 MHz = VCO / 7 */
    STM32_CLR(RCC_CR, RCC_CR_PLLON);
    STM32_WR(RCC_PLLCFGR, pllcfgr | RCC_PLLCFGR_M(src_hz / 2000000u) | RCC_PLLCFGR_N(168u) | RCC_PLLCFGR_P(2u) |
                              RCC_PLLCFGR_Q(7u));
    STM32_SET(RCC_CR, RCC_CR_PLLON);
    if (!wait_bits(RCC_CR, RCC_CR_PLLRDY, RCC_CR_PLLRDY, max_polls)) {
        clk->failed |= STM32_CLK_FAIL_PLL;
        set_hsi_only(clk);
        return 1;
    }
    /* 3. wait states before the faster clock (5 WS at 168 MHz, 2.7-3.6 V), bus prescalers, switch */
    STM32_WR(FLASH_ACR, FLASH_ACR_LATENCY(5) | FLASH_ACR_PRFTEN | FLASH_ACR_ICEN | FLASH_ACR_DCEN);
    STM32_WR(RCC_CFGR, RCC_CFGR_HPRE_DIV1 | RCC_CFGR_PPRE1_DIV4 | RCC_CFGR_PPRE2_DIV2 | RCC_CFGR_SW_PLL);
    if (!wait_bits(RCC_CFGR, RCC_CFGR_SWS_MASK, RCC_CFGR_SWS_PLL, max_polls)) {
        clk->failed |= STM32_CLK_FAIL_SWITCH;
        set_hsi_only(clk);
        return 1;
    }
    clk->sysclk_hz = STM32_SYSCLK_MAX_HZ;
    clk->pclk1_hz = STM32_SYSCLK_MAX_HZ / 4u;
    clk->pclk2_hz = STM32_SYSCLK_MAX_HZ / 2u;
    clk->tim1_hz = 2u * clk->pclk1_hz; /* RM0090 6.2: APB prescaler != 1 doubles the timer clock */
    clk->source = (clk->failed & STM32_CLK_FAIL_HSE) != 0u ? STM32_CLK_SRC_HSI_PLL : STM32_CLK_SRC_HSE_PLL;
    if (clk->source == STM32_CLK_SRC_HSE_PLL) {
        /* the clock security system watches the crystal from now on: a failure raises the NMI
         * (stm32_nmi: CAN off the bus, outputs safe, reset with ECU_RESET_CLOCK) */
        STM32_SET(RCC_CR, RCC_CR_CSSON);
    }
    return clk->failed == 0u ? 0 : 1;
}

const char *stm32_clock_str(const stm32_clock_t *clk)
{
    if (clk == 0) {
        return "?";
    }
    switch (clk->failed) {
    case 0u:
        return "hse-pll 168 MHz";
    case STM32_CLK_FAIL_HSE:
        return "hsi-pll 168 MHz (fallback: hse timeout)";
    case STM32_CLK_FAIL_PLL:
        return "hsi 16 MHz (fallback: pll timeout)";
    case STM32_CLK_FAIL_HSE | STM32_CLK_FAIL_PLL:
        return "hsi 16 MHz (fallback: hse timeout, pll timeout)";
    case STM32_CLK_FAIL_SWITCH:
    case STM32_CLK_FAIL_HSE | STM32_CLK_FAIL_SWITCH:
        return "hsi 16 MHz (fallback: switch timeout)";
    default:
        return "hsi 16 MHz (fallback)";
    }
}
