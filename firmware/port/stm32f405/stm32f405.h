/*
 * STM32F405: the registers this port uses, written from the reference manual
 * RM0090 (Rev 19, "STM32F405/415, STM32F407/417, STM32F427/437 and
 * STM32F429/439 advanced Arm-based 32-bit MCUs"), section numbers in the
 * comments, and from the ARMv7-M Architecture Reference Manual for the
 * core's System Control Space.  No vendor header is used.
 *
 * Addresses are plain numbers; the drivers access them with STM32_RD/STM32_WR
 * (stm32_reg.h) so that the tests can put a model behind them.
 */
#ifndef STM32F405_H
#define STM32F405_H

#include <stdint.h>

/* ---- memory map (RM0090 2.3, Table 1; 3.3 Table 5 for the flash sectors) ---- */
#define STM32_FLASH_BASE   0x08000000u
#define STM32_SRAM1_BASE   0x20000000u   /* 112 KiB, then SRAM2 16 KiB at 0x2001C000 */
#define STM32_CCM_BASE     0x10000000u   /* 64 KiB core-coupled data RAM (no DMA, no code) */
#define STM32_TIM2_BASE    0x40000000u
#define STM32_TIM3_BASE    0x40000400u
#define STM32_TIM4_BASE    0x40000800u
#define STM32_TIM5_BASE    0x40000C00u
#define STM32_IWDG_BASE    0x40003000u
#define STM32_USART2_BASE  0x40004400u
#define STM32_CAN1_BASE    0x40006400u
#define STM32_PWR_BASE     0x40007000u
#define STM32_DAC_BASE     0x40007400u
#define STM32_GPIOA_BASE   0x40020000u
#define STM32_GPIO_STRIDE  0x400u         /* GPIOB = GPIOA + 0x400, ... */
#define STM32_RCC_BASE     0x40023800u
#define STM32_FLASHIF_BASE 0x40023C00u

/* Flash sectors of the 1 MiB part (RM0090 3.3, Table 5): 0-3 16 KiB, 4 64 KiB, 5-11 128 KiB */
#define STM32_FLASH_SECTOR_ADDR(n) \
    ((n) < 4u ? STM32_FLASH_BASE + (n) * 0x4000u \
              : ((n) == 4u ? STM32_FLASH_BASE + 0x10000u : STM32_FLASH_BASE + 0x20000u + ((n) - 5u) * 0x20000u))

/* ---- RCC (RM0090 6.3: registers of the STM32F405xx/07xx) -------------------- */
#define RCC_CR        (STM32_RCC_BASE + 0x00u)  /* 6.3.1 */
#define RCC_PLLCFGR   (STM32_RCC_BASE + 0x04u)  /* 6.3.2 */
#define RCC_CFGR      (STM32_RCC_BASE + 0x08u)  /* 6.3.3 */
#define RCC_AHB1ENR   (STM32_RCC_BASE + 0x30u)  /* 6.3.10 */
#define RCC_APB1ENR   (STM32_RCC_BASE + 0x40u)  /* 6.3.13 */
#define RCC_APB2ENR   (STM32_RCC_BASE + 0x44u)  /* 6.3.14 */
#define RCC_CSR       (STM32_RCC_BASE + 0x74u)  /* 6.3.21 */
#define RCC_CIR       (STM32_RCC_BASE + 0x0Cu)  /* 6.3.4 */
#define RCC_CIR_CSSF    (1u << 7)   /* clock security system interrupt flag (HSE failed) */
#define RCC_CIR_CSSC    (1u << 23)  /* clears CSSF */
#define RCC_CR_CSSON    (1u << 19)  /* 6.3.1: clock security system on (HSE failure -> NMI, SYSCLK to HSI) */
#define RCC_CR_HSION    (1u << 0)
#define RCC_CR_HSIRDY   (1u << 1)
#define RCC_CR_HSEON    (1u << 16)
#define RCC_CR_HSERDY   (1u << 17)
#define RCC_CR_PLLON    (1u << 24)
#define RCC_CR_PLLRDY   (1u << 25)
#define RCC_PLLCFGR_M(m)   ((uint32_t)(m) << 0)    /* 2..63: VCO input = source / M */
#define RCC_PLLCFGR_N(n)   ((uint32_t)(n) << 6)    /* 50..432: VCO = input * N */
#define RCC_PLLCFGR_P(p)   ((uint32_t)((p) / 2u - 1u) << 16) /* 2, 4, 6, 8: SYSCLK = VCO / P */
#define RCC_PLLCFGR_SRC_HSE (1u << 22)
#define RCC_PLLCFGR_Q(q)   ((uint32_t)(q) << 24)   /* 2..15: USB/SDIO clock = VCO / Q */
#define RCC_CFGR_SW_MASK   0x3u
#define RCC_CFGR_SW_HSI    0x0u
#define RCC_CFGR_SW_PLL    0x2u
#define RCC_CFGR_SWS_MASK  (0x3u << 2)
#define RCC_CFGR_SWS_PLL   (0x2u << 2)
#define RCC_CFGR_HPRE_DIV1  (0x0u << 4)
#define RCC_CFGR_PPRE1_DIV4 (0x5u << 10)  /* APB1 <= 42 MHz */
#define RCC_CFGR_PPRE2_DIV2 (0x4u << 13)  /* APB2 <= 84 MHz */
#define RCC_AHB1ENR_GPIOA (1u << 0)
#define RCC_AHB1ENR_GPIOB (1u << 1)
#define RCC_APB1ENR_TIM2   (1u << 0)
#define RCC_APB1ENR_TIM3   (1u << 1)
#define RCC_APB1ENR_TIM5   (1u << 3)
#define RCC_APB1ENR_USART2 (1u << 17)
#define RCC_APB1ENR_CAN1   (1u << 25)
#define RCC_APB1ENR_PWR    (1u << 28)
#define RCC_APB1ENR_DAC    (1u << 29)
#define RCC_CSR_LSION    (1u << 0)
#define RCC_CSR_RMVF     (1u << 24)
#define RCC_CSR_BORRSTF  (1u << 25)
#define RCC_CSR_PINRSTF  (1u << 26)
#define RCC_CSR_PORRSTF  (1u << 27)
#define RCC_CSR_SFTRSTF  (1u << 28)
#define RCC_CSR_IWDGRSTF (1u << 29)
#define RCC_CSR_WWDGRSTF (1u << 30)
#define RCC_CSR_LPWRRSTF (1u << 31)

/* ---- PWR (RM0090 5.4.1): regulator scale 1 for 168 MHz (the reset value) ---- */
#define PWR_CR        (STM32_PWR_BASE + 0x00u)
#define PWR_CR_VOS    (1u << 14)

/* ---- embedded flash interface (RM0090 3.9) ---------------------------------- */
#define FLASH_ACR     (STM32_FLASHIF_BASE + 0x00u)  /* 3.9.1 */
#define FLASH_KEYR    (STM32_FLASHIF_BASE + 0x04u)  /* 3.9.2 */
#define FLASH_SR      (STM32_FLASHIF_BASE + 0x0Cu)  /* 3.9.4 */
#define FLASH_CR      (STM32_FLASHIF_BASE + 0x10u)  /* 3.9.5 */
#define FLASH_ACR_LATENCY(ws) ((uint32_t)(ws) & 0x7u) /* 5 wait states at 168 MHz, 2.7-3.6 V (3.5.1, Table 10) */
#define FLASH_ACR_PRFTEN (1u << 8)
#define FLASH_ACR_ICEN   (1u << 9)
#define FLASH_ACR_DCEN   (1u << 10)
#define FLASH_KEY1       0x45670123u               /* 3.5.1: unlocking the flash control register */
#define FLASH_KEY2       0xCDEF89ABu
#define FLASH_SR_EOP     (1u << 0)
#define FLASH_SR_OPERR   (1u << 1)
#define FLASH_SR_WRPERR  (1u << 4)
#define FLASH_SR_PGAERR  (1u << 5)
#define FLASH_SR_PGPERR  (1u << 6)
#define FLASH_SR_PGSERR  (1u << 7)
#define FLASH_SR_BSY     (1u << 16)
#define FLASH_SR_ERRORS  (FLASH_SR_OPERR | FLASH_SR_WRPERR | FLASH_SR_PGAERR | FLASH_SR_PGPERR | FLASH_SR_PGSERR)
#define FLASH_CR_PG      (1u << 0)
#define FLASH_CR_SER     (1u << 1)
#define FLASH_CR_SNB(n)  (((uint32_t)(n) & 0xFu) << 3)
#define FLASH_CR_SNB_MASK (0xFu << 3)
#define FLASH_CR_PSIZE_X32 (0x2u << 8)             /* 32-bit parallelism: 2.7-3.6 V */
#define FLASH_CR_PSIZE_MASK (0x3u << 8)
#define FLASH_CR_STRT    (1u << 16)
#define FLASH_CR_LOCK    (1u << 31)

/* ---- GPIO (RM0090 8.4) ------------------------------------------------------ */
#define GPIO_BASE(port)  (STM32_GPIOA_BASE + (uint32_t)(port) * STM32_GPIO_STRIDE) /* port 0 = A */
#define GPIO_MODER(b)    ((b) + 0x00u)
#define GPIO_OSPEEDR(b)  ((b) + 0x08u)
#define GPIO_PUPDR(b)    ((b) + 0x0Cu)
#define GPIO_AFRL(b)     ((b) + 0x20u)
#define GPIO_AFRH(b)     ((b) + 0x24u)
#define GPIO_ODR(b)      ((b) + 0x14u)
#define GPIO_BSRR(b)     ((b) + 0x18u)
#define GPIO_MODE_OUT    0x1u
#define GPIO_MODE_AF     0x2u
#define GPIO_MODE_ANALOG 0x3u

/* ---- USART (RM0090 30.6) ---------------------------------------------------- */
#define USART_SR(b)   ((b) + 0x00u)
#define USART_DR(b)   ((b) + 0x04u)
#define USART_BRR(b)  ((b) + 0x08u)
#define USART_CR1(b)  ((b) + 0x0Cu)
#define USART_SR_TXE  (1u << 7)
#define USART_CR1_UE  (1u << 13)
#define USART_CR1_TE  (1u << 3)
#define USART_CR1_RE  (1u << 2)

/* ---- general-purpose timers TIM2..TIM5 (RM0090 18.4) ------------------------ */
#define TIM_CR1(b)    ((b) + 0x00u)
#define TIM_SMCR(b)   ((b) + 0x08u)
#define TIM_DIER(b)   ((b) + 0x0Cu)
#define TIM_SR(b)     ((b) + 0x10u)
#define TIM_EGR(b)    ((b) + 0x14u)
#define TIM_CCMR1(b)  ((b) + 0x18u)
#define TIM_CCER(b)   ((b) + 0x20u)
#define TIM_CNT(b)    ((b) + 0x24u)
#define TIM_PSC(b)    ((b) + 0x28u)
#define TIM_ARR(b)    ((b) + 0x2Cu)
#define TIM_CCR1(b)   ((b) + 0x34u)
#define TIM_CR1_CEN   (1u << 0)
#define TIM_CR1_URS   (1u << 2)   /* only an overflow sets UIF (not the UG of the set-up) */
#define TIM_DIER_UIE  (1u << 0)
#define TIM_SR_UIF    (1u << 0)
#define TIM_EGR_UG    (1u << 0)
#define TIM_SMCR_SMS_ENC3 0x3u    /* 18.3.16: encoder mode 3, counts on both TI1 and TI2 edges */
#define TIM_CCMR1_CC1S_TI1 (0x1u << 0)
#define TIM_CCMR1_IC1F(f)  (((uint32_t)(f) & 0xFu) << 4)
#define TIM_CCMR1_CC2S_TI2 (0x1u << 8)
#define TIM_CCMR1_IC2F(f)  (((uint32_t)(f) & 0xFu) << 12)
#define TIM_CCER_CC1E (1u << 0)
#define TIM_CCER_CC2E (1u << 4)

/* ---- independent watchdog (RM0090 21.4) ------------------------------------- */
#define IWDG_KR       (STM32_IWDG_BASE + 0x00u)
#define IWDG_PR       (STM32_IWDG_BASE + 0x04u)
#define IWDG_RLR      (STM32_IWDG_BASE + 0x08u)
#define IWDG_SR       (STM32_IWDG_BASE + 0x0Cu)
#define IWDG_KEY_RELOAD 0xAAAAu
#define IWDG_KEY_ACCESS 0x5555u
#define IWDG_KEY_START  0xCCCCu
#define IWDG_SR_PVU   (1u << 0)
#define IWDG_SR_RVU   (1u << 1)
#define STM32_LSI_HZ  32000u       /* 21.3.2: the LSI, 17..47 kHz over temperature and parts */

/* ---- DAC (RM0090 14.5) ------------------------------------------------------ */
#define DAC_CR        (STM32_DAC_BASE + 0x00u)
#define DAC_DHR12R1   (STM32_DAC_BASE + 0x08u)
#define DAC_DOR1      (STM32_DAC_BASE + 0x2Cu)
#define DAC_CR_EN1    (1u << 0)

/* ---- bxCAN (RM0090 32.9) ---------------------------------------------------- */
#define CAN_MCR(b)    ((b) + 0x000u)  /* 32.9.2 */
#define CAN_MSR(b)    ((b) + 0x004u)
#define CAN_TSR(b)    ((b) + 0x008u)
#define CAN_RF0R(b)   ((b) + 0x00Cu)
#define CAN_RF1R(b)   ((b) + 0x010u)
#define CAN_IER(b)    ((b) + 0x014u)
#define CAN_ESR(b)    ((b) + 0x018u)
#define CAN_BTR(b)    ((b) + 0x01Cu)
#define CAN_TIR(b, m)  ((b) + 0x180u + 0x10u * (uint32_t)(m))  /* 32.9.3 TX mailboxes 0..2 */
#define CAN_TDTR(b, m) ((b) + 0x184u + 0x10u * (uint32_t)(m))
#define CAN_TDLR(b, m) ((b) + 0x188u + 0x10u * (uint32_t)(m))
#define CAN_TDHR(b, m) ((b) + 0x18Cu + 0x10u * (uint32_t)(m))
#define CAN_RIR(b, f)  ((b) + 0x1B0u + 0x10u * (uint32_t)(f))  /* RX FIFO 0, 1 output mailboxes */
#define CAN_RDTR(b, f) ((b) + 0x1B4u + 0x10u * (uint32_t)(f))
#define CAN_RDLR(b, f) ((b) + 0x1B8u + 0x10u * (uint32_t)(f))
#define CAN_RDHR(b, f) ((b) + 0x1BCu + 0x10u * (uint32_t)(f))
#define CAN_FMR(b)    ((b) + 0x200u)  /* 32.9.4 filter registers */
#define CAN_FM1R(b)   ((b) + 0x204u)
#define CAN_FS1R(b)   ((b) + 0x20Cu)
#define CAN_FFA1R(b)  ((b) + 0x214u)
#define CAN_FA1R(b)   ((b) + 0x21Cu)
#define CAN_FR1(b, i) ((b) + 0x240u + 8u * (uint32_t)(i))
#define CAN_FR2(b, i) ((b) + 0x244u + 8u * (uint32_t)(i))
#define CAN_MCR_INRQ  (1u << 0)
#define CAN_MCR_SLEEP (1u << 1)
#define CAN_MCR_TXFP  (1u << 2)   /* 1: transmit in request order; 0: by identifier */
#define CAN_MCR_NART  (1u << 4)
#define CAN_MCR_AWUM  (1u << 5)
#define CAN_MCR_ABOM  (1u << 6)   /* automatic bus-off management (32.7.6) */
#define CAN_MCR_RESET (1u << 15)
#define CAN_MCR_DBF   (1u << 16)
#define CAN_MSR_INAK  (1u << 0)
#define CAN_MSR_SLAK  (1u << 1)
#define CAN_MSR_ERRI  (1u << 2)
#define CAN_TSR_RQCP(m) (1u << (8u * (uint32_t)(m)))
#define CAN_TSR_TXOK(m) (1u << (8u * (uint32_t)(m) + 1u))
#define CAN_TSR_ALST(m) (1u << (8u * (uint32_t)(m) + 2u))
#define CAN_TSR_TERR(m) (1u << (8u * (uint32_t)(m) + 3u))
#define CAN_TSR_TME(m)  (1u << (26u + (uint32_t)(m)))
#define CAN_TSR_ABRQ(m) (1u << (8u * (uint32_t)(m) + 7u)) /* abort the request of mailbox m */
#define CAN_RFR_FMP_MASK 0x3u
#define CAN_RFR_FULL  (1u << 3)
#define CAN_RFR_FOVR  (1u << 4)
#define CAN_RFR_RFOM  (1u << 5)
#define CAN_IER_TMEIE  (1u << 0)
#define CAN_IER_FMPIE0 (1u << 1)
#define CAN_IER_FOVIE0 (1u << 3)
#define CAN_IER_FMPIE1 (1u << 4)
#define CAN_IER_FOVIE1 (1u << 6)
#define CAN_IER_EWGIE  (1u << 8)
#define CAN_IER_EPVIE  (1u << 9)
#define CAN_IER_BOFIE  (1u << 10)
#define CAN_IER_ERRIE  (1u << 15)
#define CAN_ESR_EWGF  (1u << 0)
#define CAN_ESR_EPVF  (1u << 1)
#define CAN_ESR_BOFF  (1u << 2)
#define CAN_ESR_LEC_SHIFT 4u
#define CAN_ESR_TEC_SHIFT 16u
#define CAN_ESR_REC_SHIFT 24u
#define CAN_BTR_BRP_MASK 0x3FFu
#define CAN_BTR_TS1_SHIFT 16u
#define CAN_BTR_TS2_SHIFT 20u
#define CAN_BTR_SJW_SHIFT 24u
#define CAN_TIR_TXRQ  (1u << 0)
#define CAN_TIR_RTR   (1u << 1)
#define CAN_TIR_IDE   (1u << 2)
#define CAN_FMR_FINIT (1u << 0)

/* ---- Cortex-M4 system control space (ARMv7-M B3.2, B3.3, B3.4) ------------------ */
#define SCB_CPACR     0xE000ED88u
#define SCB_AIRCR     0xE000ED0Cu
#define SCB_AIRCR_SYSRESETREQ (0x05FA0000u | (1u << 2))
#define SCB_SHCSR     0xE000ED24u   /* B3.2.13 */
#define SCB_SHCSR_MEMFAULTENA (1u << 16)
#define SCB_SHCSR_BUSFAULTENA (1u << 17)
#define SCB_SHCSR_USGFAULTENA (1u << 18)
#define SCB_CFSR      0xE000ED28u   /* B3.2.15: MMFSR | BFSR << 8 | UFSR << 16 */
#define SCB_CFSR_MSTKERR (1u << 4)  /* MemManage on exception entry stacking */
#define SCB_CFSR_STKERR  (1u << 12) /* BusFault on exception entry stacking */
#define SCB_CFSR_STKOF   (1u << 20) /* (ARMv8-M only: reads 0 here) */
#define SCB_MMFAR     0xE000ED34u
#define MPU_CTRL      0xE000ED94u   /* B3.5.5 */
#define MPU_RNR       0xE000ED98u
#define MPU_RBAR      0xE000ED9Cu
#define MPU_RASR      0xE000EDA0u
#define MPU_CTRL_ENABLE     (1u << 0)
#define MPU_CTRL_PRIVDEFENA (1u << 2) /* the default memory map outside the regions */
#define MPU_RASR_ENABLE     (1u << 0)
#define MPU_RASR_SIZE(log2) (((uint32_t)(log2) - 1u) << 1) /* region of 2^log2 bytes */
#define MPU_RASR_XN         (1u << 28)
#define MPU_RASR_AP_NONE    (0u << 24) /* no access, privileged or not */
#define NVIC_ISER(n)  (0xE000E100u + 4u * (uint32_t)(n))
#define NVIC_IPR(n)   (0xE000E400u + (uint32_t)(n))   /* byte access: one priority per IRQ */

/* interrupt numbers (RM0090 12.2, Table 61) */
#define STM32_IRQ_CAN1_TX   19u
#define STM32_IRQ_CAN1_RX0  20u
#define STM32_IRQ_CAN1_RX1  21u
#define STM32_IRQ_CAN1_SCE  22u
#define STM32_IRQ_TIM2      28u
#define STM32_IRQ_USART2    38u
#define STM32_N_IRQ         82u

#endif /* STM32F405_H */
