/*
 * Startup code and vector table of the MPS2 AN386 (Cortex-M4F) port.
 *
 * Reset_Handler copies .data from flash, clears .bss, enables the FPU when the
 * image is built for one (CPACR), and calls main().  main()'s return value is
 * handed to the semihosting exit, so QEMU ends with main's exit code.  The
 * vector table holds the 16 system vectors and the 32 external interrupts of
 * the AN386 (CMSDK UARTs, timers, ...): every unused vector traps in
 * Default_Handler, which reports the exception through semihosting and exits
 * with code 100 + exception number.
 *
 * The same file builds for Cortex-M0+ (ARMv6-M, no FPU): only the FPU enable
 * is left out.
 */
#include <stdint.h>
#include "ecu_crt.h"
#include "mps2_an386.h"
#include "semihost.h"

extern uint32_t __data_load__;   /* linker script: load address of .data in flash */
extern uint32_t __data_start__;  /* .data in RAM */
extern uint32_t __data_end__;
extern uint32_t __bss_start__;
extern uint32_t __bss_end__;
extern uint32_t __stack_top__;   /* initial main stack pointer */
extern uint32_t __stack_limit__; /* lowest address of the stack */

int main(void);
void Reset_Handler(void);
void Default_Handler(void);
void SysTick_Handler(void) __attribute__((weak, alias("Default_Handler")));
void NMI_Handler(void) __attribute__((weak, alias("Default_Handler")));
void HardFault_Handler(void) __attribute__((weak, alias("Default_Handler")));

/* Fill pattern of the stack: the port's stack high-water mark looks for it. */
#define STACK_FILL 0xA5A5A5A5u

typedef void (*vector_t)(void);

__attribute__((section(".isr_vector"), used)) const vector_t mps2_vectors[16 + MPS2_N_IRQ] = {
    (vector_t)(uintptr_t)&__stack_top__, /* initial SP */
    Reset_Handler,
    NMI_Handler,       /* NMI (the CMSDK watchdog's interrupt on the AN386) */
    HardFault_Handler, /* HardFault */
    Default_Handler,   /* MemManage */
    Default_Handler,   /* BusFault */
    Default_Handler,   /* UsageFault */
    0, 0, 0, 0,        /* reserved */
    Default_Handler,   /* SVCall */
    Default_Handler,   /* DebugMonitor */
    0,                 /* reserved */
    Default_Handler,   /* PendSV */
    SysTick_Handler,   /* SysTick */
    /* external interrupts 0..31: unused by the firmware */
    Default_Handler, Default_Handler, Default_Handler, Default_Handler, Default_Handler, Default_Handler,
    Default_Handler, Default_Handler, Default_Handler, Default_Handler, Default_Handler, Default_Handler,
    Default_Handler, Default_Handler, Default_Handler, Default_Handler, Default_Handler, Default_Handler,
    Default_Handler, Default_Handler, Default_Handler, Default_Handler, Default_Handler, Default_Handler,
    Default_Handler, Default_Handler, Default_Handler, Default_Handler, Default_Handler, Default_Handler,
    Default_Handler, Default_Handler,
};

void Default_Handler(void)
{
    uint32_t ipsr;
    __asm__ volatile("mrs %0, ipsr" : "=r"(ipsr));
    sh_puts("\n*** unexpected exception ");
    sh_put_u32(ipsr & 0x1FFu);
    sh_puts("\n");
    sh_exit(100 + (int)(ipsr & 0x1FFu));
}

/* Empty C runtime hooks: -nostartfiles leaves no crti/crtn. */
void _init(void);
void _fini(void);
void _init(void) {}
void _fini(void) {}

void Reset_Handler(void)
{
    int rc;
    ecu_crt_init(&__data_load__, &__data_start__, &__data_end__, &__bss_start__, &__bss_end__, &__stack_limit__,
                 STACK_FILL);
#if defined(__ARM_FP)
    /* CP10 and CP11 full access, then make the FPU visible to the pipeline. */
    MPS2_REG(MPS2_SCB_CPACR) |= (0xFu << 20);
    __asm__ volatile("dsb\n\tisb" ::: "memory");
#endif
    rc = main();
    sh_exit(rc);
}

uint32_t mps2_stack_unused_bytes(void)
{
    return ecu_crt_stack_unused(&__stack_limit__, &__stack_top__, STACK_FILL);
}

uint32_t mps2_stack_size_bytes(void)
{
    return (uint32_t)((uintptr_t)&__stack_top__ - (uintptr_t)&__stack_limit__);
}
