/*
 * Faults that reset the MCU, and what the next start learns of them.
 *
 *   stack guard   the stack sits at the bottom of SRAM1 (sections.ld) with a 512-byte
 *                 guard below it that the MPU makes inaccessible (region 0, no access,
 *                 the default map elsewhere); MemManage, BusFault and UsageFault are
 *                 enabled.  An overflow faults on its first write into the guard, long
 *                 before it leaves the RAM (which would lock the core up).
 *   fault entry   every fault vector (HardFault, MemManage, BusFault, UsageFault, an
 *                 unexpected interrupt) moves the SP back to the top of the stack first
 *                 (startup.c), then stm32_fault_entry(): the safe outputs (DAC at 0 rpm,
 *                 the drive disabled), the cause (a stack overflow when the SP was in or
 *                 below the guard, or the stacking itself faulted; otherwise a crash), the
 *                 stacked PC when the old SP was readable, and stm32_fatal() (the product
 *                 resets the MCU).
 *   clock failure CSS (clock security system) on the crystal: its NMI takes CAN off the bus,
 *                 makes the outputs safe and resets with the cause ECU_RESET_CLOCK.
 *   the record    a few words in .noinit RAM (not cleared by Reset_Handler), with a magic
 *                 and a check word; the HAL's reset_cause takes it at the next start
 *                 (stm32_fault_take clears it), unless RCC_CSR reports a power-on (the
 *                 RAM was lost).
 */
#ifndef STM32_FAULT_H
#define STM32_FAULT_H

#include <stdint.h>

#include "hal.h"

#define STM32_STACK_GUARD_LOG2 9u /* 512 bytes: more than the largest frame (264 B, stack_report.txt) plus an FPU exception frame (104 B) */

typedef struct {
    uint32_t magic;   /*!< STM32_FAULT_MAGIC when valid */
    uint32_t cause;   /*!< ecu_reset_cause_t: ECU_RESET_FAULT, _STACK, _CLOCK */
    uint32_t exc;     /*!< exception number (IPSR): 2 NMI, 3 HardFault, 4 MemManage, 5 BusFault, 6 UsageFault */
    uint32_t pc;      /*!< the stacked PC (0: the old stack was not readable) */
    uint32_t cfsr;    /*!< SCB_CFSR at the fault */
    uint32_t sp;      /*!< the SP at the fault */
    uint32_t check;   /*!< ~magic ^ cause ^ exc ^ pc ^ cfsr ^ sp */
} stm32_fault_rec_t;

#define STM32_FAULT_MAGIC 0xFA017EC5u

/** Where the record lives (the .noinit RAM of the image). */
extern stm32_fault_rec_t stm32_fault_rec;

/** The outputs safe at once (board_io_stm32.c: DAC at 0 rpm, drive disabled; weak empty default). */
void stm32_board_early(void);

/** Region 0 of the MPU over the guard (2^STM32_STACK_GUARD_LOG2 bytes at guard, aligned), the
 *  default map elsewhere, and MemManage, BusFault and UsageFault enabled. */
void stm32_fault_arm(uint32_t guard);
/** ECU_RESET_STACK when sp was below stack_limit (in or under the guard) or the stacking faulted
 *  (CFSR MSTKERR/STKERR), ECU_RESET_FAULT otherwise. */
uint32_t stm32_fault_classify(uint32_t sp, uint32_t cfsr, uint32_t stack_limit);
/** Write the record. */
void stm32_fault_note(stm32_fault_rec_t *r, uint32_t cause, uint32_t exc, uint32_t pc, uint32_t cfsr, uint32_t sp);
/** Take the record (valid: copied to out, cleared, return 1; otherwise 0). */
int stm32_fault_take(stm32_fault_rec_t *r, stm32_fault_rec_t *out);
/** The reset cause from RCC_CSR and the port's fault record (have_rec: rec is valid): a power-on
 *  (PORRSTF) first, then the record, the watchdog, a software reset, the pin/brown-out/low-power
 *  resets (ECU_RESET_OTHER); no flag at all (QEMU) is a power-on. */
ecu_reset_cause_t stm32_reset_decode(uint32_t csr, const stm32_fault_rec_t *rec, int have_rec);
/** The C half of every fault vector (startup.c has moved the SP to the top of the stack):
 *  safe outputs, classification, the record, stm32_fatal. */
void stm32_fault_entry(uint32_t sp, uint32_t ipsr) __attribute__((noreturn));
/** The NMI: a clock failure (CSSF) -> CAN off the bus, safe outputs, record ECU_RESET_CLOCK,
 *  stm32_fatal; any other NMI is a fault (stm32_fault_entry). */
void stm32_nmi(uint32_t sp);

#endif /* STM32_FAULT_H */
