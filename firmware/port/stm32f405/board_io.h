/*
 * The two HAL functions that touch the actuator: position in, speed out.
 * board_io_stm32.c: TIM3 quadrature encoder and DAC1 (the product image);
 * the QEMU images link firmware/port/mps2_an386/board_io_loopback.c instead
 * (QEMU emulates neither the encoder mode nor the DAC).
 */
#ifndef BOARD_IO_H
#define BOARD_IO_H

#include "assg/scalar.h"

int board_pos_read(void *ctx, assg_real_t *pos_mm);
int board_motor_set(void *ctx, assg_real_t speed_rpm);

#endif /* BOARD_IO_H */
