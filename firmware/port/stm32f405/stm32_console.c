/*
 * USART2 console (stm32_console.h).
 */
#include "stm32_console.h"

#include "board.h"
#include "ecu_fmt.h"
#include "stm32_gpio.h"
#include "stm32_reg.h"
#include "stm32f405.h"

#define CON_BASE STM32_USART2_BASE
#define CON_TXE_POLLS 20000u /* >= 10 character times at 115200 Bd from a 168 MHz core */
#define CON_RING 512u

/* the console's one ring: written by the thread only (the task and the main loop) */
static char ring[CON_RING];
static uint32_t ring_head, ring_n, dropped;

int con_init(uint32_t pclk1_hz, uint32_t baud)
{
    if (baud == 0u || pclk1_hz / baud < 16u) {
        return -1;
    }
    STM32_SET(RCC_AHB1ENR, RCC_AHB1ENR_GPIOA);
    STM32_SET(RCC_APB1ENR, RCC_APB1ENR_USART2);
    stm32_gpio_af(BOARD_CON_TX_PORT, BOARD_CON_TX_PIN, BOARD_CON_AF);
    stm32_gpio_af(BOARD_CON_RX_PORT, BOARD_CON_RX_PIN, BOARD_CON_AF);
    /* 30.3.4: oversampling by 16, BRR = f_pclk / baud (mantissa and 4-bit fraction), rounded */
    STM32_WR(USART_BRR(CON_BASE), (pclk1_hz + baud / 2u) / baud);
    STM32_WR(USART_CR1(CON_BASE), USART_CR1_UE | USART_CR1_TE | USART_CR1_RE);
    return 0;
}

static void con_putc(char ch)
{
    if (ring_n >= CON_RING) {
        dropped++;
        return;
    }
    ring[(ring_head + ring_n) % CON_RING] = ch;
    ring_n++;
}

void con_poll(void)
{
    while (ring_n != 0u && (STM32_RD(USART_SR(CON_BASE)) & USART_SR_TXE) != 0u) {
        STM32_WR(USART_DR(CON_BASE), (uint32_t)(uint8_t)ring[ring_head]);
        ring_head = (ring_head + 1u) % CON_RING;
        ring_n--;
    }
}

void con_flush(void)
{
    while (ring_n != 0u) {
        uint32_t i;
        for (i = 0; i < CON_TXE_POLLS && (STM32_RD(USART_SR(CON_BASE)) & USART_SR_TXE) == 0u; i++) {
        }
        STM32_WR(USART_DR(CON_BASE), (uint32_t)(uint8_t)ring[ring_head]);
        ring_head = (ring_head + 1u) % CON_RING;
        ring_n--;
    }
}

uint32_t con_dropped(void)
{
    return dropped;
}

void con_puts(const char *s)
{
    if (s == 0) {
        return;
    }
    for (; *s != '\0'; s++) {
        if (*s == '\n') {
            con_putc('\r');
        }
        con_putc(*s);
    }
}

void con_put_u64(uint64_t v)
{
    char buf[ECU_FMT_BUF];
    con_puts(ecu_fmt_u64(buf, v));
}

void con_put_u32(uint32_t v)
{
    con_put_u64(v);
}

void con_put_hex32(uint32_t v)
{
    char buf[ECU_FMT_BUF];
    con_puts(ecu_fmt_hex32(buf, v));
}
