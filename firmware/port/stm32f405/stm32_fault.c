/*
 * Faults that reset the MCU (stm32_fault.h).  ARMv7-M B3.5 (MPU), B3.2.13 (SHCSR),
 * B3.2.15 (CFSR), B1.5.6 (exception entry); RM0090 6.2.7 (clock security system),
 * 32.7.1 (bxCAN: initialisation mode leaves the bus).
 */
#include "stm32_fault.h"

#include "hal.h"
#include "stm32_reg.h"
#include "stm32_startup.h"
#include "stm32f405.h"

/* .noinit: Reset_Handler neither copies nor clears it, so a software reset keeps it */
__attribute__((section(".noinit"))) stm32_fault_rec_t stm32_fault_rec;

static uint32_t rec_check(const stm32_fault_rec_t *r)
{
    return ~r->magic ^ r->cause ^ r->exc ^ r->pc ^ r->cfsr ^ r->sp;
}

void stm32_fault_arm(uint32_t guard)
{
    STM32_WR(MPU_RNR, 0u);
    STM32_WR(MPU_RBAR, guard & ~0x1Fu);
    STM32_WR(MPU_RASR, MPU_RASR_XN | MPU_RASR_AP_NONE | MPU_RASR_SIZE(STM32_STACK_GUARD_LOG2) | MPU_RASR_ENABLE);
    STM32_WR(MPU_CTRL, MPU_CTRL_PRIVDEFENA | MPU_CTRL_ENABLE); /* HFNMIENA = 0: off in HardFault and NMI */
    STM32_WR(SCB_SHCSR, STM32_RD(SCB_SHCSR) | SCB_SHCSR_MEMFAULTENA | SCB_SHCSR_BUSFAULTENA | SCB_SHCSR_USGFAULTENA);
#if !defined(STM32_REG_MODEL)
    __asm__ volatile("dsb\n\tisb" ::: "memory");
#endif
}

uint32_t stm32_fault_classify(uint32_t sp, uint32_t cfsr, uint32_t stack_limit)
{
    if (sp < stack_limit || (cfsr & (SCB_CFSR_MSTKERR | SCB_CFSR_STKERR)) != 0u) {
        return (uint32_t)ECU_RESET_STACK;
    }
    return (uint32_t)ECU_RESET_FAULT;
}

void stm32_fault_note(stm32_fault_rec_t *r, uint32_t cause, uint32_t exc, uint32_t pc, uint32_t cfsr, uint32_t sp)
{
    r->magic = STM32_FAULT_MAGIC;
    r->cause = cause;
    r->exc = exc;
    r->pc = pc;
    r->cfsr = cfsr;
    r->sp = sp;
    r->check = rec_check(r);
}

int stm32_fault_take(stm32_fault_rec_t *r, stm32_fault_rec_t *out)
{
    const int ok = (r->magic == STM32_FAULT_MAGIC && r->check == rec_check(r)) ? 1 : 0;
    if (ok && out != 0) {
        *out = *r;
    }
    r->magic = 0u;
    r->check = 0u;
    return ok;
}

/* Why the MCU started: a power-on (PORRSTF: the RAM was lost) before anything else, then the
 * port's own record of a reset it made (a fault, a stack overflow, a clock failure: stm32_fault.h),
 * then the flags of RCC_CSR.  Only a power-on (or no flag at all: QEMU) is ECU_RESET_POWER_ON:
 * the reset pin, a brown-out and a low-power reset are ECU_RESET_OTHER, and the application
 * latches every cause but a power-on as a fault. */
ecu_reset_cause_t stm32_reset_decode(uint32_t csr, const stm32_fault_rec_t *rec, int have_rec)
{
    if ((csr & RCC_CSR_PORRSTF) != 0u) {
        return ECU_RESET_POWER_ON;
    }
    if (have_rec && (rec->cause == (uint32_t)ECU_RESET_FAULT || rec->cause == (uint32_t)ECU_RESET_STACK ||
                     rec->cause == (uint32_t)ECU_RESET_CLOCK)) {
        return (ecu_reset_cause_t)rec->cause;
    }
    if ((csr & (RCC_CSR_IWDGRSTF | RCC_CSR_WWDGRSTF)) != 0u) {
        return ECU_RESET_WATCHDOG;
    }
    if ((csr & RCC_CSR_SFTRSTF) != 0u) {
        return ECU_RESET_SOFTWARE;
    }
    if ((csr & (RCC_CSR_LPWRRSTF | RCC_CSR_BORRSTF | RCC_CSR_PINRSTF)) != 0u) {
        return ECU_RESET_OTHER;
    }
    return ECU_RESET_POWER_ON; /* no flag: QEMU, whose RCC reads 0 */
}

/* Built for the target and, with -DSTM32_REG_MODEL, for the register-model tests: there
 * stm32_fatal is the product's (SYSRESETREQ, tests/stm32/reg_model.c), whose write the model
 * turns into a reset of the test (a longjmp). */
void stm32_fault_entry(uint32_t sp, uint32_t ipsr)
{
    const uint32_t cfsr = STM32_RD(SCB_CFSR);
    uint32_t pc = 0u, limit = 0u, top = 0u;
    stm32_stack_range(&limit, &top);
    stm32_board_early();
    /* the stacked frame (r0-r3, r12, lr, pc, xpsr) only where it lies inside the stack */
    if (sp >= limit && sp <= top - 32u && (sp & 3u) == 0u) {
        pc = STM32_RD(sp + 24u);
    }
    stm32_fault_note(&stm32_fault_rec, stm32_fault_classify(sp, cfsr, limit), ipsr & 0x1FFu, pc, cfsr, sp);
    stm32_fatal(ipsr & 0x1FFu);
}

void stm32_nmi(uint32_t sp)
{
    if ((STM32_RD(RCC_CIR) & RCC_CIR_CSSF) != 0u) {
        /* the crystal failed: SYSCLK is HSI now, every bit rate and period is wrong. Off the bus
         * first (abort the mailboxes, initialisation mode), then the outputs, then reset */
        STM32_WR(CAN_TSR(STM32_CAN1_BASE), CAN_TSR_ABRQ(0) | CAN_TSR_ABRQ(1) | CAN_TSR_ABRQ(2));
        STM32_WR(CAN_MCR(STM32_CAN1_BASE), CAN_MCR_INRQ);
        STM32_WR(RCC_CIR, RCC_CIR_CSSC);
        stm32_board_early();
        stm32_fault_note(&stm32_fault_rec, (uint32_t)ECU_RESET_CLOCK, 2u, 0u, 0u, sp);
        stm32_fatal(2u);
    }
    stm32_fault_entry(sp, 2u);
}
