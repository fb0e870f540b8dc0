/*
 * Control task scheduling and the watchdog rule (stm32_task.h).
 * TIM2: RM0090 18.3.1 (time-base unit), 18.4; IWDG: RM0090 21.3, 21.4.
 */
#include "stm32_task.h"

#include <string.h>

#include "stm32_reg.h"
#include "stm32f405.h"

#define IWDG_POLLS 100000u /* PVU/RVU clear within 5 LSI periods (21.4.4): ~160 us */

int stm32_task_init(stm32_task_t *t)
{
    if (t == 0) {
        return -1;
    }
    memset(t, 0, sizeof *t);
    return 0;
}

int stm32_iwdg_start(uint32_t timeout_ms)
{
    uint32_t i;
    if (timeout_ms == 0u || timeout_ms > 4095u) {
        return -1;
    }
    STM32_SET(RCC_CSR, RCC_CSR_LSION); /* the IWDG starts the LSI itself; harmless */
    STM32_WR(IWDG_KR, IWDG_KEY_START);  /* 21.3.2: start first, then unlock PR/RLR */
    STM32_WR(IWDG_KR, IWDG_KEY_ACCESS);
    STM32_WR(IWDG_PR, 0x3u);            /* /32: one count per ms at 32 kHz */
    STM32_WR(IWDG_RLR, timeout_ms * (STM32_LSI_HZ / 32u) / 1000u);
    for (i = 0; i < IWDG_POLLS && (STM32_RD(IWDG_SR) & (IWDG_SR_PVU | IWDG_SR_RVU)) != 0u; i++) {
    }
    STM32_WR(IWDG_KR, IWDG_KEY_RELOAD);
    return 0;
}

int stm32_task_iwdg_start(stm32_task_t *t, uint32_t timeout_ms)
{
    if (t == 0 || stm32_iwdg_start(timeout_ms) != 0) {
        return -1;
    }
    t->iwdg_on = 1u;
    return 0;
}

int stm32_task_timer_start(uint32_t tim_hz, uint32_t period_us)
{
    const uint32_t b = STM32_TIM2_BASE;
    uint32_t psc;
    if (tim_hz < 1000000u || tim_hz % 1000000u != 0u || period_us == 0u) {
        return -1;
    }
    psc = tim_hz / 1000000u - 1u; /* 1 MHz counter: one count per us */
    STM32_SET(RCC_APB1ENR, RCC_APB1ENR_TIM2);
    STM32_WR(TIM_CR1(b), TIM_CR1_URS);
    STM32_WR(TIM_PSC(b), psc);
    STM32_WR(TIM_ARR(b), period_us - 1u);
    STM32_WR(TIM_EGR(b), TIM_EGR_UG); /* load PSC and ARR now (URS: no interrupt from this) */
    STM32_WR(TIM_SR(b), 0u);
    STM32_WR(TIM_DIER(b), TIM_DIER_UIE);
    /* the task interrupt below the CAN interrupts (lower number = higher priority) */
    STM32_WR(NVIC_IPR(STM32_IRQ_TIM2 & ~3u),
             (STM32_RD(NVIC_IPR(STM32_IRQ_TIM2 & ~3u)) & ~(0xFFu << (8u * (STM32_IRQ_TIM2 & 3u)))) |
                 (0xC0u << (8u * (STM32_IRQ_TIM2 & 3u))));
    STM32_WR(NVIC_ISER(STM32_IRQ_TIM2 / 32u), 1u << (STM32_IRQ_TIM2 % 32u));
    STM32_WR(TIM_CR1(b), TIM_CR1_URS | TIM_CR1_CEN);
    return 0;
}

void stm32_task_isr(stm32_task_t *t)
{
    t->periods++;
    t->pending++;
    if (t->running != 0u) {
        t->overran = 1u;
    }
}

void stm32_task_wait(stm32_task_t *t, void (*idle)(void))
{
    STM32_IRQ_OFF();
    if (t->pending == 0u) {
        if (idle != 0) {
            idle();
        }
        STM32_WFI();
    }
    STM32_IRQ_ON(); /* a pending TIM2 interrupt runs here */
}

uint32_t stm32_task_begin(stm32_task_t *t)
{
    uint32_t n;
    STM32_IRQ_OFF();
    n = t->pending;
    t->pending = 0u;
    if (n != 0u) {
        t->running = 1u;
        t->overran = 0u;
    }
    STM32_IRQ_ON();
    if (n != 0u) {
        t->tasks++;
        t->skipped += n - 1u;
        t->feed_req = 0u;
    }
    return n;
}

void stm32_task_request_feed(stm32_task_t *t)
{
    if (t != 0 && t->running != 0u) {
        t->feed_req = 1u;
    }
}

int stm32_task_end(stm32_task_t *t, int app_status)
{
    uint32_t overran;
    int fed = 0;
    STM32_IRQ_OFF();
    overran = t->overran;
    t->running = 0u;
    STM32_IRQ_ON();
    if (overran != 0u) {
        t->overruns++;
    }
    if (t->feed_req != 0u && app_status == 0 && overran == 0u) {
        if (t->iwdg_on != 0u) {
            STM32_WR(IWDG_KR, IWDG_KEY_RELOAD);
        }
        t->feeds++;
        fed = 1;
    } else {
        t->withheld++;
    }
    t->feed_req = 0u;
    return fed;
}
