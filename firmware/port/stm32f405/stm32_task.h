/*
 * The 1 kHz control task of the STM32F405 port: a timer interrupt (TIM2
 * update, stm32_task_timer_start) counts periods; the main loop runs one
 * ecu_app_tick() per period in thread mode, between stm32_task_begin() and
 * stm32_task_end().  A period that elapses while a task still runs is an
 * overrun (counted here, on top of the application's own execution-time
 * check).
 *
 * The watchdog rule: the independent watchdog (IWDG, RM0090 21) is reloaded
 * only by stm32_task_end(), only when
 *   - the application asked for a feed during this task (its HAL wdg_feed,
 *     which it calls only while the loop is healthy: ecu_app.h),
 *   - the task completed (ecu_app_tick returned ECU_OK), and
 *   - no period elapsed while it ran (no overrun).
 * wdg_feed itself never touches the IWDG.  A hung task, an unhealthy loop or
 * a task that keeps overrunning therefore stops the reloads and the IWDG
 * resets the MCU.  tests/stm32/test_stm32_task.c checks the rule on a model
 * of the IWDG (QEMU does not emulate it).
 */
#ifndef STM32_TASK_H
#define STM32_TASK_H

#include <stdint.h>

typedef struct {
    volatile uint32_t pending;   /*!< periods signalled by the timer, not yet taken */
    volatile uint32_t running;   /*!< 1 between begin and end */
    volatile uint32_t overran;   /*!< a period elapsed during the present task */
    volatile uint32_t periods;   /*!< timer interrupts */
    uint32_t tasks;              /*!< tasks begun */
    uint32_t overruns;           /*!< tasks during which a period elapsed */
    uint32_t skipped;            /*!< periods that got no task of their own (taken late, together) */
    uint32_t feed_req;           /*!< the application asked for a feed in this task */
    uint32_t feeds;              /*!< IWDG reloads */
    uint32_t withheld;           /*!< tasks that ended without a reload */
    uint32_t iwdg_on;            /*!< the IWDG was started */
} stm32_task_t;

/** Reset the counters. */
int stm32_task_init(stm32_task_t *t);
/** Start the IWDG with about timeout_ms (LSI 32 kHz, prescaler /32; 1..4095 ms); bounded waits; registers
 *  only (main's first call, before the board's init). \return 0, -1 */
int stm32_iwdg_start(uint32_t timeout_ms);
/** stm32_iwdg_start, and from now on the task's end reloads it (the watchdog rule). \return 0, -1 */
int stm32_task_iwdg_start(stm32_task_t *t, uint32_t timeout_ms);
/** Program TIM2 for an update interrupt every period_us from its clock tim_hz. \return 0, -1 */
int stm32_task_timer_start(uint32_t tim_hz, uint32_t period_us);
/** The timer interrupt's work (TIM2_IRQHandler calls it after clearing UIF). */
void stm32_task_isr(stm32_task_t *t);
/**
 * Between tasks: with interrupts masked, if no period is pending, idle() (may be NULL: the console)
 * and WFI; then interrupts on again.  A timer interrupt that comes after the check is held pending
 * by the mask and wakes the WFI at once (no lost wake-up: the task never starts a period late).
 */
void stm32_task_wait(stm32_task_t *t, void (*idle)(void));
/** Take the pending periods; 0: none, do not run a task; otherwise the task runs now. */
uint32_t stm32_task_begin(stm32_task_t *t);
/** The HAL's wdg_feed: records the request, the reload comes at the task's end. */
void stm32_task_request_feed(stm32_task_t *t);
/** End of the task; app_status is ecu_app_tick's return value (0 = ECU_OK). \return 1 if the IWDG was reloaded */
int stm32_task_end(stm32_task_t *t, int app_status);

#endif /* STM32_TASK_H */
