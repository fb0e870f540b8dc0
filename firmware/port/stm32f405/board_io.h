/*
 * The two HAL functions that touch the actuator: position in, speed out.
 * board_io_stm32.c: TIM3 quadrature encoder and DAC1 (the product image);
 * the QEMU images link firmware/port/mps2_an386/board_io_loopback.c instead
 * (QEMU emulates neither the encoder mode nor the DAC).
 */
#ifndef BOARD_IO_H
#define BOARD_IO_H

#include "assg/scalar.h"

/** Start the actuator I/O now, the safe outputs first (the board's init, before the clock). */
int board_io_begin(void *ctx);
int board_pos_read(void *ctx, assg_real_t *pos_mm);
int board_motor_set(void *ctx, assg_real_t speed_rpm);
/** Before a flash operation (the core stalls): ECU_HAL_OK only if the last command was 0 rpm,
 *  and then the motor is held there (the drive disabled until the next board_motor_set). */
int board_motor_hold(void *ctx);

#endif /* BOARD_IO_H */
