/*
 * Startup code and vector table of the STM32F405 port.
 *
 * Reset_Handler first makes the outputs safe (stm32_board_early: the DAC at
 * 0 rpm and the drive disabled, before anything else), copies .data from
 * flash, clears .bss, paints the unused stack (high-water mark), arms the
 * stack guard (MPU, stm32_fault.h), enables the FPU (CPACR, ARMv7-M
 * B3.2.20) and calls main().  The vector table holds the 16 system vectors and the 82 interrupts
 * of the STM32F405 (RM0090 12.2, Table 61); the ones the port uses are
 * TIM2 (the control task) and the four of CAN1.  The fault vectors and every
 * other vector go to Fault_Handler, which moves the SP back to the top of the
 * stack (an overflow may have left it in the guard) and hands it with the
 * exception number to stm32_fault_entry() (the record for the next start,
 * then stm32_fatal()); the NMI goes to stm32_nmi() (the clock security
 * system).
 *
 * stm32_fatal() and stm32_exit() are weak: the product image resets the MCU
 * (SYSRESETREQ); the test images replace them with a semihosting exit so
 * that QEMU ends with a status.
 */
#include <stdint.h>

#include "ecu_crt.h"
#include "stm32_fault.h"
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
void Default_Handler(void) __attribute__((naked));
void NMI_Handler(void) __attribute__((naked));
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
    D, D, D,                      /* MemManage, BusFault, UsageFault (enabled by stm32_fault_arm) */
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

/* Every fault and unexpected exception: the SP back to the top of the stack first (the fault may
 * be an overflow into the guard, where nothing can be pushed), then the C half with the old SP
 * and the exception number.  Register moves only until the SP is safe. */
void Default_Handler(void)
{
    __asm__ volatile("mrs r0, msp\n\t"
                     "movw r1, #:lower16:__stack_top__\n\t"
                     "movt r1, #:upper16:__stack_top__\n\t"
                     "msr msp, r1\n\t"
                     "mrs r1, ipsr\n\t"
                     "b stm32_fault_entry\n\t");
}

void NMI_Handler(void)
{
    __asm__ volatile("mrs r0, msp\n\t"
                     "movw r1, #:lower16:__stack_top__\n\t"
                     "movt r1, #:upper16:__stack_top__\n\t"
                     "msr msp, r1\n\t"
                     "b stm32_nmi\n\t");
}

/* the board's safe outputs (board_io_stm32.c); the QEMU images have none */
__attribute__((weak)) void stm32_board_early(void) {}

void _init(void);
void _fini(void);
void _init(void) {}
void _fini(void) {}

void Reset_Handler(void)
{
    stm32_board_early(); /* registers only: no .data or .bss yet */
    ecu_crt_init(&__data_load__, &__data_start__, &__data_end__, &__bss_start__, &__bss_end__, &__stack_limit__,
                 STACK_FILL);
    /* the guard: the 2^STM32_STACK_GUARD_LOG2 bytes below the stack (sections.ld) */
    stm32_fault_arm((uint32_t)(uintptr_t)&__stack_limit__ - (1u << STM32_STACK_GUARD_LOG2));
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

void stm32_stack_range(uint32_t *limit, uint32_t *top)
{
    *limit = (uint32_t)(uintptr_t)&__stack_limit__;
    *top = (uint32_t)(uintptr_t)&__stack_top__;
}

uint32_t stm32_stack_size_bytes(void)
{
    return (uint32_t)((uintptr_t)&__stack_top__ - (uintptr_t)&__stack_limit__);
}
