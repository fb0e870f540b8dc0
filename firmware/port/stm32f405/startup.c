/*
 * Startup code and vector table of the STM32F405 port.
 *
 * Reset_Handler copies .data from flash, clears .bss, paints the unused
 * stack (high-water mark), enables the FPU (CPACR, ARMv7-M B3.2.20) and calls
 * main().  The vector table holds the 16 system vectors and the 82 interrupts
 * of the STM32F405 (RM0090 12.2, Table 61); the ones the port uses are
 * TIM2 (the control task) and the four of CAN1.  Every other vector goes to
 * Default_Handler, which hands the exception number to stm32_fatal().
 *
 * stm32_fatal() and stm32_exit() are weak: the product image resets the MCU
 * (SYSRESETREQ); the test images replace them with a semihosting exit so
 * that QEMU ends with a status.
 */
#include <stdint.h>

#include "ecu_crt.h"
#include "stm32_reg.h"
#include "stm32_startup.h"
#include "stm32f405.h"

extern uint32_t __data_load__;
extern uint32_t __data_start__;
extern uint32_t __data_end__;
extern uint32_t __bss_start__;
extern uint32_t __bss_end__;
extern uint32_t __stack_top__;
extern uint32_t __stack_limit__;

int main(void);
void Reset_Handler(void);
void Default_Handler(void);
void NMI_Handler(void) __attribute__((weak, alias("Default_Handler")));
void HardFault_Handler(void) __attribute__((weak, alias("Default_Handler")));
void SysTick_Handler(void) __attribute__((weak, alias("Default_Handler")));
void TIM2_IRQHandler(void) __attribute__((weak, alias("Default_Handler")));
void CAN1_TX_IRQHandler(void) __attribute__((weak, alias("Default_Handler")));
void CAN1_RX0_IRQHandler(void) __attribute__((weak, alias("Default_Handler")));
void CAN1_RX1_IRQHandler(void) __attribute__((weak, alias("Default_Handler")));
void CAN1_SCE_IRQHandler(void) __attribute__((weak, alias("Default_Handler")));

#define STACK_FILL 0xA5A5A5A5u

typedef void (*vector_t)(void);

#define D Default_Handler
__attribute__((section(".isr_vector"), used)) const vector_t stm32_vectors[16 + STM32_N_IRQ] = {
    (vector_t)(uintptr_t)&__stack_top__,
    Reset_Handler,
    NMI_Handler,
    HardFault_Handler,
    D, D, D,                      /* MemManage, BusFault, UsageFault */
    0, 0, 0, 0,                   /* reserved */
    D, D, 0, D,                   /* SVCall, DebugMonitor, reserved, PendSV */
    SysTick_Handler,
    /* IRQ 0..18: WWDG, PVD, TAMP_STAMP, RTC_WKUP, FLASH, RCC, EXTI0..4, DMA1 streams 0..6, ADC */
    D, D, D, D, D, D, D, D, D, D, D, D, D, D, D, D, D, D, D,
    CAN1_TX_IRQHandler,           /* 19 */
    CAN1_RX0_IRQHandler,          /* 20 */
    CAN1_RX1_IRQHandler,          /* 21 */
    CAN1_SCE_IRQHandler,          /* 22 */
    D, D, D, D, D,                /* 23..27: EXTI9_5, TIM1_BRK_TIM9, TIM1_UP_TIM10, TIM1_TRG_COM_TIM11, TIM1_CC */
    TIM2_IRQHandler,              /* 28 */
    /* 29..81 */
    D, D, D, D, D, D, D, D, D, D, D, D, D, D, D, D, D, D, D, D, D, D, D, D, D, D, D,
    D, D, D, D, D, D, D, D, D, D, D, D, D, D, D, D, D, D, D, D, D, D, D, D, D, D,
};
#undef D

__attribute__((weak, noreturn)) void stm32_fatal(uint32_t exception)
{
    (void)exception;
    STM32_WR(SCB_AIRCR, SCB_AIRCR_SYSRESETREQ);
    for (;;) {
    }
}

__attribute__((weak, noreturn)) void stm32_exit(int status)
{
    stm32_fatal((uint32_t)status);
}

void Default_Handler(void)
{
    uint32_t ipsr;
    __asm__ volatile("mrs %0, ipsr" : "=r"(ipsr));
    stm32_fatal(ipsr & 0x1FFu);
}

void _init(void);
void _fini(void);
void _init(void) {}
void _fini(void) {}

void Reset_Handler(void)
{
    ecu_crt_init(&__data_load__, &__data_start__, &__data_end__, &__bss_start__, &__bss_end__, &__stack_limit__,
                 STACK_FILL);
#if defined(__ARM_FP)
    STM32_WR(SCB_CPACR, STM32_RD(SCB_CPACR) | (0xFu << 20));
    __asm__ volatile("dsb\n\tisb" ::: "memory");
#endif
    stm32_exit(main());
}

uint32_t stm32_stack_unused_bytes(void)
{
    return ecu_crt_stack_unused(&__stack_limit__, &__stack_top__, STACK_FILL);
}

uint32_t stm32_stack_size_bytes(void)
{
    return (uint32_t)((uintptr_t)&__stack_top__ - (uintptr_t)&__stack_limit__);
}
