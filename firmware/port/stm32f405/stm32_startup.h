/*
 * What startup.c offers the rest of the port.
 */
#ifndef STM32_STARTUP_H
#define STM32_STARTUP_H

#include <stdint.h>

/** An unexpected exception or a fatal error: resets the MCU (the test images exit QEMU instead). */
void stm32_fatal(uint32_t exception) __attribute__((noreturn));
/** main() returned: the product resets, the test images exit with the status. */
void stm32_exit(int status) __attribute__((noreturn));
/** Stack high-water mark: bytes never used since reset, and the stack's size. */
uint32_t stm32_stack_unused_bytes(void);
uint32_t stm32_stack_size_bytes(void);
/** The stack's bounds: its lowest usable address (above the guard) and its top. */
void stm32_stack_range(uint32_t *limit, uint32_t *top);

#endif /* STM32_STARTUP_H */
