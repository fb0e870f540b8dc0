/*
 * The C run-time start the Cortex-M ports share (MPS2 and STM32F405
 * startup.c): .data copied from its load address, .bss zeroed, and the free
 * stack below the current frame painted with a fill word, so that the
 * high-water mark can be read later (ecu_crt_stack_unused).  The ports pass
 * their linker script's symbols; nothing here may use .data or .bss, which
 * are not set up yet when ecu_crt_init runs.
 */
#ifndef ECU_CRT_H
#define ECU_CRT_H

#include <stdint.h>

/** Run before anything else in Reset_Handler. Each pair bounds one region (start < end). */
static inline void ecu_crt_init(const uint32_t *load, uint32_t *data, const uint32_t *data_end, uint32_t *bss,
                                const uint32_t *bss_end, uint32_t *stack_limit, uint32_t fill)
{
    const uint32_t *sp_now;
    uint32_t *dst;
    /* the linker symbols bound one region each: comparing them is what they are for */
    /* cppcheck-suppress comparePointers */
    while (data < data_end) {
        *data++ = *load++;
    }
    /* cppcheck-suppress comparePointers */
    for (dst = bss; dst < bss_end; dst++) {
        *dst = 0u;
    }
    /* paint the unused stack below the current frame (high-water mark) */
    __asm__ volatile("mov %0, sp" : "=r"(sp_now));
    /* cppcheck-suppress comparePointers */
    for (dst = stack_limit; dst < sp_now - 16; dst++) {
        *dst = fill;
    }
}

/** Bytes of the stack [lo, hi) never written since ecu_crt_init painted it. */
static inline uint32_t ecu_crt_stack_unused(const uint32_t *lo, const uint32_t *hi, uint32_t fill)
{
    const uintptr_t a0 = (uintptr_t)lo, end = (uintptr_t)hi;
    uintptr_t a = a0;
    while (a < end && *(const volatile uint32_t *)a == fill) {
        a += 4u;
    }
    return (uint32_t)(a - a0);
}

#endif /* ECU_CRT_H */
