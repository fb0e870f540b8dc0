/*
 * Console on USART2 (board.h pins, RM0090 30.6).  con_puts() only copies the
 * text into a 512-byte ring (never waits: a full ring drops the rest and
 * counts it), so the control task can print a mode change; con_poll() moves
 * characters to the USART while its data register is empty and returns at
 * once (the main loop calls it before sleeping), con_flush() waits until the
 * ring is empty, a bounded wait per character (start-up, before an exit).
 * QEMU -M netduinoplus2 shows USART2 on its second serial port:
 * `-serial null -serial stdio`.
 */
#ifndef STM32_CONSOLE_H
#define STM32_CONSOLE_H

#include <stdint.h>

/** Pins, clock and BRR for `baud` from the APB1 clock. \return 0, -1 for a bad argument */
int con_init(uint32_t pclk1_hz, uint32_t baud);
void con_puts(const char *s);
/** Send what the USART takes now, without waiting. */
void con_poll(void);
/** Send everything, waiting for the USART (bounded per character). */
void con_flush(void);
/** Characters dropped because the ring was full. */
uint32_t con_dropped(void);
void con_put_u32(uint32_t v);
void con_put_u64(uint64_t v);
void con_put_hex32(uint32_t v);

#endif /* STM32_CONSOLE_H */
