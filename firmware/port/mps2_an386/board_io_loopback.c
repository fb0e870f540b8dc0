/*
 * Sensor and motor of the QEMU build of the MPS2 AN386 port: a loopback.
 * QEMU has no EHA, so the motor command is integrated into a position with
 * the pump's nominal gain (100 cm^3/rev over the 4.909 cm^2 piston:
 * 3.395 mm/s per rpm) and that position is the sensor reading, starting at
 * mid-stroke.  Integer arithmetic only (no FPU needed, also on the M0+).
 * A real board replaces this file (docs/porting.md).
 */
#include "board_io.h"

#include "hal.h"

/* position in Q16.16 mm with 32 more fraction bits (int64), per-tick gain */
typedef struct {
    int64_t pos;          /* mm * 2^48 */
    uint32_t calls;
    int64_t last_rpm_q16; /* the last command */
} loopback_t;

static loopback_t lb = { (int64_t)250 << 48, 0u, 0 };

int board_io_begin(void *ctx)
{
    (void)ctx;
    return ECU_HAL_OK;
}

int board_motor_hold(void *ctx)
{
    (void)ctx;
    return lb.last_rpm_q16 == 0 ? ECU_HAL_OK : ECU_HAL_ERR;
}

int board_pos_read(void *ctx, assg_real_t *pos_mm)
{
    assg_sat_t sat = 0;
    (void)ctx;
    if (pos_mm == 0) {
        return ECU_HAL_ERR_ARG;
    }
    /* mm * 2^48 -> mm * 2^16 (a floor shift, defined for negative positions), then the build's number */
    *pos_mm = assg_from_q((int32_t)assg_i64_floor_shift(lb.pos, 32u), 16u, &sat);
    return ECU_HAL_OK;
}

int board_motor_set(void *ctx, assg_real_t speed_rpm)
{
    /* dx per 1 ms tick = rpm * 3.395 mm/s / 1000 = rpm * 0.003395 mm */
    const int64_t gain_q32 = 14581677; /* 0.003395 * 2^32 */
    assg_sat_t sat = 0;
    const int64_t rpm_q16 = assg_to_q(speed_rpm, 16u, &sat); /* rpm * 2^16, round to nearest */
    (void)ctx;
    lb.pos += rpm_q16 * gain_q32;
    lb.calls++;
    lb.last_rpm_q16 = rpm_q16;
    return ECU_HAL_OK;
}
