/*
 * System clock of the STM32F405 port (RM0090 6.2, 6.3).
 *
 * stm32_clock_init() tries HSE -> PLL -> 168 MHz (AHB 168, APB1 42, APB2 84
 * MHz, 5 flash wait states).  Every wait is bounded by a poll count; a
 * failure falls back: HSE does not start -> the PLL from HSI (still 168 MHz);
 * the PLL does not lock or the switch does not happen -> HSI at 16 MHz with
 * every bus at 16 MHz.  What failed is kept in `failed` (STM32_CLK_FAIL_*) for
 * the console and Diagnostics.  In QEMU (-M netduinoplus2) the RCC is not
 * emulated and reads as zero: the image runs on the HSI path.
 */
#ifndef STM32_CLOCK_H
#define STM32_CLOCK_H

#include <stdint.h>

#define STM32_HSI_HZ 16000000u
#define STM32_SYSCLK_MAX_HZ 168000000u

typedef enum {
    STM32_CLK_SRC_HSE_PLL = 0,   /*!< crystal, PLL at 168 MHz: the nominal clock */
    STM32_CLK_SRC_HSI_PLL = 1,   /*!< internal RC, PLL at 168 MHz (HSE failed) */
    STM32_CLK_SRC_HSI = 2        /*!< internal RC at 16 MHz (PLL failed) */
} stm32_clk_src_t;

#define STM32_CLK_FAIL_HSE    0x1u  /*!< HSERDY did not come within the bound */
#define STM32_CLK_FAIL_PLL    0x2u  /*!< PLLRDY did not come within the bound */
#define STM32_CLK_FAIL_SWITCH 0x4u  /*!< SWS did not report the PLL within the bound */

typedef struct {
    uint32_t sysclk_hz;     /*!< core and AHB */
    uint32_t pclk1_hz;      /*!< APB1: bxCAN, USART2, IWDG interface */
    uint32_t pclk2_hz;      /*!< APB2 */
    uint32_t tim1_hz;       /*!< clock of the APB1 timers (TIM2..5): pclk1, x2 when APB1 is divided */
    uint32_t source;        /*!< stm32_clk_src_t */
    uint32_t failed;        /*!< STM32_CLK_FAIL_* bits */
} stm32_clock_t;

/** Polls of a ready flag before giving up: HSE start-up is <= 2 ms (datasheet), PLL lock < 0.3 ms;
 *  one poll takes >= 4 cycles at 16 MHz, so 50 000 polls are >= 12 ms. */
#define STM32_CLOCK_POLLS 50000u

/** \return 0 on the nominal clock, 1 on a fallback (clk says which), -1 for a NULL argument. */
int stm32_clock_init(stm32_clock_t *clk, uint32_t hse_hz, uint32_t max_polls);
/** Constant text of the clock state: "hse-pll", "hsi-pll (hse timeout)", "hsi (hse timeout, pll timeout)" ... */
const char *stm32_clock_str(const stm32_clock_t *clk);

#endif /* STM32_CLOCK_H */
