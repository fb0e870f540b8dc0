/*
 * Register access of the STM32F405 port.  Every driver of the port reads and
 * writes peripheral registers (and the flash array it programs) through these
 * two macros, never through a pointer of its own.  On the target they are
 * volatile 32-bit accesses; the cmocka tests (tests/stm32/) build the drivers
 * with -DSTM32_REG_MODEL, which routes every access to a register model of
 * the peripheral written from the reference manual (tests/stm32/reg_model.h),
 * so that a test sees the order of the accesses and the model can answer as
 * the hardware does (INAK after INRQ, BSY during an erase, ...).
 */
#ifndef STM32_REG_H
#define STM32_REG_H

#include <stdint.h>

#ifdef STM32_REG_MODEL
uint32_t stm32_model_rd(uintptr_t addr);
void stm32_model_wr(uintptr_t addr, uint32_t value);
#define STM32_RD(addr) stm32_model_rd((uintptr_t)(addr))
#define STM32_WR(addr, value) stm32_model_wr((uintptr_t)(addr), (uint32_t)(value))
#else
#define STM32_RD(addr) (*(volatile const uint32_t *)(uintptr_t)(addr))
#define STM32_WR(addr, value) (*(volatile uint32_t *)(uintptr_t)(addr) = (uint32_t)(value))
#endif

/* interrupt mask around the few read-modify-write sequences shared with an ISR */
#ifdef STM32_REG_MODEL
void stm32_model_irq(int on);
void stm32_model_wfi(void);
#define STM32_IRQ_OFF() stm32_model_irq(0)
#define STM32_IRQ_ON() stm32_model_irq(1)
#define STM32_WFI() stm32_model_wfi()
#else
#define STM32_IRQ_OFF() __asm__ volatile("cpsid i" ::: "memory")
#define STM32_IRQ_ON() __asm__ volatile("cpsie i" ::: "memory")
/* wait for an interrupt; with PRIMASK set, a pending interrupt still wakes the core (ARMv7-M B1.5.19) */
#define STM32_WFI() __asm__ volatile("wfi" ::: "memory")
#endif

/* read-modify-write helpers */
#define STM32_SET(addr, bits) STM32_WR((addr), STM32_RD(addr) | (uint32_t)(bits))
#define STM32_CLR(addr, bits) STM32_WR((addr), STM32_RD(addr) & ~(uint32_t)(bits))

#endif /* STM32_REG_H */
