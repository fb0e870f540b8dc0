/*
 * QEMU image of make test-stm32: the product's fault path on the emulated Cortex-M4
 * (-M netduinoplus2 emulates its MPU).  startup.c's stack guard and fault vectors,
 * stm32_fault.c's record and the product's reset (SYSRESETREQ: QEMU restarts the
 * machine, the .noinit RAM stays), and what the next start learns:
 *
 *   -append "fault=stack"  the stack grown 64 bytes at a time (each written) into the MPU guard
 *   -append "fault=crash"  an undefined instruction (a UsageFault)
 *
 * First start: no record, make the fault.  Second start: the record must name the
 * fault (stack: ECU_RESET_STACK; crash: ECU_RESET_FAULT), and RCC_CSR decodes with
 * it into that reset cause (stm32_reset_decode); the image prints one line and exits
 * through semihosting with 0 when it does.  A lock-up or a hang instead ends in
 * QEMU's timeout (mk/firmware.mk FW_QEMU_RUN).
 */
#include <stdint.h>
#include <string.h>

#include "board.h"
#include "semihost.h"
#include "stm32_clock.h"
#include "stm32_console.h"
#include "stm32_fault.h"
#include "stm32_reg.h"
#include "stm32_startup.h"
#include "stm32f405.h"

void stm32_exit(int status)
{
    con_flush();
    sh_exit(status);
}

/* what a runaway recursion does, without one: 64 bytes more stack at a time, each written, until
 * the write into the guard faults (the loop never ends otherwise) */
static void overflow(void)
{
    __asm__ volatile("movs r0, #0\n\t"
                     "1: sub sp, sp, #64\n\t"
                     "str r0, [sp]\n\t"
                     "b 1b\n\t" ::: "r0", "memory");
}

int main(void)
{
    char cmdline[64];
    stm32_clock_t clk;
    stm32_fault_rec_t rec;
    uint32_t want;
    int stack;
    (void)stm32_clock_init(&clk, BOARD_HSE_HZ, STM32_CLOCK_POLLS);
    (void)con_init(clk.pclk1_hz, BOARD_CON_BAUD);
    memset(cmdline, 0, sizeof cmdline);
    (void)sh_cmdline(cmdline, (uint32_t)sizeof cmdline);
    stack = (strstr(cmdline, "fault=stack") != 0) ? 1 : 0;
    want = stack ? (uint32_t)ECU_RESET_STACK : (uint32_t)ECU_RESET_FAULT;
    if (stm32_fault_take(&stm32_fault_rec, &rec)) {
        const ecu_reset_cause_t c = stm32_reset_decode(STM32_RD(RCC_CSR), &rec, 1);
        con_puts("fault-test: restarted, cause ");
        con_put_u32((uint32_t)c);
        con_puts(" exception ");
        con_put_u32(rec.exc);
        con_puts(" cfsr ");
        con_put_hex32(rec.cfsr);
        con_puts(" sp ");
        con_put_hex32(rec.sp);
        con_puts(" pc ");
        con_put_hex32(rec.pc);
        con_puts(c == (ecu_reset_cause_t)want ? " ok\n" : " WRONG\n");
        con_flush();
        return c == (ecu_reset_cause_t)want ? 0 : 1;
    }
    con_puts(stack ? "fault-test: first start, overflowing the stack\n" : "fault-test: first start, an undefined instruction\n");
    con_flush();
    if (stack) {
        overflow();
    } else {
        __asm__ volatile("udf #0" ::: "memory");
    }
    con_puts("fault-test: no fault\n");
    con_flush();
    return 2;
}
