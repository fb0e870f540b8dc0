/*
 * The two HAL functions that touch the actuator hardware of a board: the
 * position sensor and the motor drive.  A real board implements these with
 * its sensor interface (SSI/BiSS encoder, ADC, ...) and its motor inverter
 * (speed set-point over PWM, CAN or a DAC); see docs/porting.md.
 */
#ifndef BOARD_IO_H
#define BOARD_IO_H

#include "assg/scalar.h"

/** The STM32 port's extras (board_io_loopback.c implements them for its QEMU images). */
int board_io_begin(void *ctx);
int board_motor_hold(void *ctx);
int board_pos_read(void *ctx, assg_real_t *pos_mm);
int board_motor_set(void *ctx, assg_real_t speed_rpm);

#endif /* BOARD_IO_H */
