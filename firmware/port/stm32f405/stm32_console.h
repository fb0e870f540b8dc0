/*
 * Console on USART2 (board.h pins), polled transmit with a bounded wait per
 * character (RM0090 30.6).  QEMU -M netduinoplus2 shows USART2 on its second
 * serial port: `-serial null -serial stdio`.  Used at start-up, for mode
 * changes and for the test images' reports; never inside a hot path.
 */
#ifndef STM32_CONSOLE_H
#define STM32_CONSOLE_H

#include <stdint.h>

/** Pins, clock and BRR for `baud` from the APB1 clock. \return 0, -1 for a bad argument */
int con_init(uint32_t pclk1_hz, uint32_t baud);
void con_puts(const char *s);
void con_put_u32(uint32_t v);
void con_put_u64(uint64_t v);
void con_put_hex32(uint32_t v);

#endif /* STM32_CONSOLE_H */
