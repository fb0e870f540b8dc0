/*
 * Product image of the STM32F405 port: the ECU application on the board's
 * HAL, one control task per TIM2 period.
 *
 * TIM2 interrupts at task.period_us (1 kHz); the main loop sleeps (WFI) until
 * a period has elapsed and runs one ecu_app_tick() in thread mode between
 * stm32_task_begin() and stm32_task_end(): an overrunning task delays the
 * next one instead of nesting, the port counts it as an overrun, and the
 * watchdog is reloaded only at the end of a completed, healthy, timely task.
 *
 * The start-up (stm32_main_start) starts the IWDG first, before the board's
 * init: every later step is bounded, and one that hangs anyway ends in a
 * watchdog reset that the next start reports and latches.
 *
 * Built with -DSTM32_BOOT_TICKS=N (the QEMU boot image of make test-stm32)
 * the loop stops after N tasks, prints the diagnostics and exits through
 * semihosting; it also enables RUN holding the present position, so that
 * the whole loop runs on the loopback sensor.  The product has no such
 * limit and runs forever.  The register-model tests (-DSTM32_REG_MODEL) build
 * the start-up without main() (tests/stm32/test_boot.c).
 */
#include <stdint.h>

#include "board.h"
#include "ecu_app.h"
#include "hal_stm32.h"
#include "stm32_console.h"
#include "stm32_main.h"
#include "stm32_reg.h"
#include "stm32_startup.h"
#include "stm32f405.h"

static ecu_app_t app;
static ecu_hal_t hal;
static stm32_board_t board;

void TIM2_IRQHandler(void);
void TIM2_IRQHandler(void)
{
    STM32_WR(TIM_SR(STM32_TIM2_BASE), 0u); /* UIF is rc_w0 */
    stm32_task_isr(&board.task);
}

#ifdef STM32_BOOT_TICKS
static void print_diag(void)
{
    ecu_diag_t d;
    (void)ecu_app_get_diag(&app, &d);
    con_puts("ecu: ticks ");
    con_put_u32(d.ticks);
    con_puts(" overruns ");
    con_put_u32(d.overruns);
    con_puts(" exec_us_max ");
    con_put_u32(d.exec_us_max);
    con_puts(" task_overruns ");
    con_put_u32(board.task.overruns);
    con_puts(" skipped ");
    con_put_u32(board.task.skipped);
    con_puts(" faults ");
    con_put_u32(d.faults);
    con_puts(" wdg_feeds ");
    con_put_u32(d.wdg_feeds);
    con_puts(" iwdg_reloads ");
    con_put_u32(board.task.feeds);
    con_puts(" clock_failed ");
    con_put_u32(board.clock.failed);
    con_puts(" stack_used ");
    con_put_u32(stm32_stack_size_bytes() - stm32_stack_unused_bytes());
    con_puts(" of ");
    con_put_u32(stm32_stack_size_bytes());
    con_puts("\n");
}
#endif

#ifdef STM32_BOOT_TICKS
/* QEMU's timers do not follow the RCC: this measures what one TIM5 count is in
 * executed instructions (-icount shift=0: one instruction per ns), with a loop
 * of 2 instructions per turn (subs, bne) run 10 000 times. */
static void calibrate(void)
{
    uint32_t t0, t1, n = 10000u;
    t0 = STM32_RD(TIM_CNT(STM32_TIM5_BASE));
    __asm__ volatile("1: subs %0, %0, #1\n\tbne 1b" : "+r"(n) : : "cc");
    t1 = STM32_RD(TIM_CNT(STM32_TIM5_BASE));
    con_puts("stm32f405: calibration 20000 instructions = ");
    con_put_u32(t1 - t0);
    con_puts(" TIM5 counts\n");
}
#endif

ecu_app_t *stm32_main_app(void)
{
    return &app;
}

stm32_board_t *stm32_main_board(void)
{
    return &board;
}

int stm32_main_start(uint32_t *period_us)
{
#ifndef STM32_BOOT_TICKS
    /* first: a hang in anything below ends in a watchdog reset */
    const int wdg = stm32_iwdg_start(BOARD_IWDG_TIMEOUT_MS);
#else
    const int wdg = -1; /* QEMU emulates no IWDG */
#endif
    if (period_us == 0) {
        return 2;
    }
    (void)stm32_board_init(&board, &hal, 1);
    board.task.iwdg_on = (wdg == 0) ? 1u : 0u; /* from now on only stm32_task_end reloads it */
#ifdef STM32_BOOT_TICKS
    /* QEMU has no bxCAN (the start-up below reports it): the boot image runs
     * without the protocol layer, as the MPS2 image does, so that no master
     * timeout stops the loop */
    hal.can_send = NULL;
    hal.can_recv = NULL;
    calibrate();
#endif
    if (ecu_app_init(&app, &hal) != ECU_OK) {
        con_puts("ecu: init failed\n");
        con_flush();
        return 2;
    }
    (void)ecu_app_period_us(&app, period_us);
    {
        ecu_pval_t node;
        if (ecu_app_param_read(&app, ECU_PID_CAN_NODE_ID, &node) == ECU_OK) {
            (void)stm32_board_can_start(&board, node.u);
        }
    }
    con_flush(); /* the start-up messages, before the task runs */
    if (stm32_task_timer_start(board.clock.tim1_hz, *period_us) != 0) {
        con_puts("ecu: timer set-up failed\n");
        con_flush();
        return 3;
    }
    return 0;
}

#if !defined(STM32_REG_MODEL)
int main(void)
{
    uint32_t period_us = 1000u, done = 0u;
    const int started = stm32_main_start(&period_us);
    if (started != 0) {
        return started;
    }
#ifdef STM32_BOOT_TICKS
    (void)ecu_app_set_reference(&app, ECU_REF_HOLD, NULL);
#endif
    for (;;) {
        int rc;
        if (stm32_task_begin(&board.task) == 0u) {
            stm32_task_wait(&board.task, con_poll); /* the console between tasks, never waiting */
            continue;
        }
#ifdef STM32_BOOT_TICKS
        {
            ecu_app_status_t st;
            (void)ecu_app_get_status(&app, &st);
            if (st.mode == ECU_MODE_IDLE && done < 16u) {
                (void)ecu_app_request(&app, ECU_REQ_ENABLE);
            }
        }
#endif
        rc = ecu_app_tick(&app);
        (void)stm32_task_end(&board.task, rc);
        done++;
#ifdef STM32_BOOT_TICKS
        if (done >= (uint32_t)STM32_BOOT_TICKS) {
            ecu_app_status_t st;
            ecu_diag_t d;
            print_diag();
            con_flush();
            (void)ecu_app_get_status(&app, &st);
            (void)ecu_app_get_diag(&app, &d);
            return (d.faults == 0u && st.mode == ECU_MODE_RUN) ? 0 : 1;
        }
#endif
    }
}
#endif /* !STM32_REG_MODEL */
