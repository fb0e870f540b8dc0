/*
 * Position in from a quadrature encoder, speed command out on the DAC: the
 * actuator I/O of the STM32F405 port behind board_io.h.
 *
 * Scaling (the same as the rest of the project's): the position sensor is a
 * linear scale with 1 um per count (eha_sensor's default resolution and
 * scenarios/sine.ini's quantisation_m = 1e-6), read by TIM3 in encoder mode
 * 3 (x4: RM0090 18.3.16) and extended to 32 bits in software at every read
 * (a 16-bit counter read at 1 kHz follows up to 32.767 m/s); position 0 mm
 * is the count at start-up plus BOARD_ENC_ZERO_MM (an incremental scale
 * needs homing at a known end: the integrator's job).  The speed command is
 * DAC channel 1 (PA4), 12 bits, mid-scale 2048 = 0 rpm, full scale
 * +/- BOARD_DAC_RPM_FS = the controllers' u_max_rpm (params/ctl_*.ini, 600
 * rpm); beyond it the code saturates.
 *
 * The conversions are plain functions so that tests/stm32/test_board_io.c
 * checks them against the register model.
 */
#ifndef BOARD_IO_STM32_H
#define BOARD_IO_STM32_H

#include <stdint.h>

#include "assg/scalar.h"

#define BOARD_ENC_NM_PER_COUNT 1000  /* 1 um per count */
#define BOARD_ENC_ZERO_MM 0
#define BOARD_DAC_RPM_FS 600
#define BOARD_DAC_MID 2048u
#define BOARD_DAC_MAX 4095u
/* The actuator's speed at full command: 600 rpm x 3.395 mm/s per rpm (100 cm^3/rev over the
 * 4.909 cm^2 piston, params/eha_default.ini) = 2037 mm/s, rounded up.  The 16-bit counter's
 * extension is unambiguous while the scale moves less than 32 767 counts between two reads:
 * at this speed 16 ms.  A longer gap while the motor was commanded to move loses the position. */
#define BOARD_ENC_V_MAX_MM_S 2100u
#define BOARD_ENC_GAP_MAX_US (32767u * 1000u / BOARD_ENC_V_MAX_MM_S) /* 15 603 us */

typedef struct {
    uint32_t last_cnt;   /*!< last 16-bit counter value */
    uint32_t last_us;    /*!< TIM5 (the HAL's time base) at that read */
    uint32_t lost;       /*!< 1: the position is lost (a gap too long while moving): every read invalid */
    int32_t counts;      /*!< extended count since start */
    uint32_t dac_code;   /*!< last code written */
    uint32_t started;    /*!< 1 after board_io_start */
} board_io_t;

/**
 * The safe state of the outputs: DAC channel 1 enabled at mid-scale (0 rpm) and the drive
 * enable (BOARD_DRV_EN) driven low.  Register writes only (no RAM): Reset_Handler calls it
 * before .data and .bss exist, and the fault, NMI and flash paths call it again.
 */
void board_io_safe(void);
/** Clocks, pins, TIM3 in encoder mode, the safe outputs (DAC at mid-scale, drive disabled). */
int board_io_start(board_io_t *io);
/** Extend the counter (read now) and convert: counts -> mm.  ECU_HAL_ERR_INVALID from the first
 *  read after a gap longer than BOARD_ENC_GAP_MAX_US with the motor commanded to move (the
 *  extension may have skipped 65 536 counts: the scale needs homing again, a restart). */
int board_io_pos(board_io_t *io, assg_real_t *pos_mm);
/** rpm -> DAC code (saturating), written to DHR12R1; then the drive enabled. */
int board_io_speed(board_io_t *io, assg_real_t rpm);
/**
 * Before a flash operation: only if the last command was 0 rpm (mid-scale), the safe outputs
 * again (DAC at mid-scale, the drive disabled until the next board_io_speed).
 * \return ECU_HAL_OK; ECU_HAL_ERR when the motor was commanded to move (no flash operation then)
 */
int board_io_hold(board_io_t *io);
/** The conversions alone. */
assg_real_t board_io_counts_to_mm(int32_t counts);
uint32_t board_io_rpm_to_code(assg_real_t rpm);

#endif /* BOARD_IO_STM32_H */
