/*
 * The minimal HAL of the CAN fuzz targets (fuzz_proto.c, fuzz_xcp.c): a clock the
 * harness advances, a constant sensor, a motor and watchdog sink, a blank store, a
 * CAN sink that counts the frames and keeps the last one (and aborts on a frame
 * longer than 8 bytes), no received frames (the harness hands them in).
 */
#ifndef FUZZ_HAL_H
#define FUZZ_HAL_H

#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "ecu_params.h" /* ECU_PAGE_COUNT: a store page per parameter page */
#include "hal.h"

typedef struct {
    uint32_t now;
    uint32_t sent;
    ecu_can_frame_t last;
} fz_hw_t;

static int fz_time(void *ctx, uint32_t *now)
{
    *now = ((fz_hw_t *)ctx)->now;
    return ECU_HAL_OK;
}
static int fz_pos(void *ctx, assg_real_t *y)
{
    (void)ctx;
    *y = ASSG_R(250.0);
    return ECU_HAL_OK;
}
static int fz_motor(void *ctx, assg_real_t u)
{
    (void)ctx;
    (void)u;
    return ECU_HAL_OK;
}
static int fz_wdg(void *ctx)
{
    (void)ctx;
    return ECU_HAL_OK;
}
static int fz_cause(void *ctx, ecu_reset_cause_t *c)
{
    (void)ctx;
    *c = ECU_RESET_POWER_ON;
    return ECU_HAL_OK;
}
static int fz_nv_read(void *ctx, uint32_t page, void *buf, uint32_t len)
{
    (void)ctx;
    (void)page;
    (void)buf;
    (void)len;
    return ECU_HAL_ERR_BLANK;
}
static int fz_nv_write(void *ctx, uint32_t page, const void *buf, uint32_t len)
{
    (void)ctx;
    (void)page;
    (void)buf;
    (void)len;
    return ECU_HAL_OK;
}
static int fz_status(void *ctx, uint8_t mode, uint16_t fault)
{
    (void)ctx;
    (void)mode;
    (void)fault;
    return ECU_HAL_OK;
}
static int fz_send(void *ctx, const ecu_can_frame_t *f)
{
    fz_hw_t *hw = (fz_hw_t *)ctx;
    if (f->len > 8u) {
        abort(); /* the handler must never build an invalid frame */
    }
    hw->sent++;
    hw->last = *f;
    return ECU_HAL_OK;
}
static int fz_recv(void *ctx, ecu_can_frame_t *f)
{
    (void)ctx;
    (void)f;
    return ECU_HAL_ERR_EMPTY;
}

/* The HAL on hw (zeroed). */
static void fz_hal_fill(ecu_hal_t *hal, fz_hw_t *hw)
{
    memset(hw, 0, sizeof *hw);
    memset(hal, 0, sizeof *hal);
    hal->ctx = hw;
    hal->time_us = fz_time;
    hal->pos_read = fz_pos;
    hal->motor_set = fz_motor;
    hal->wdg_feed = fz_wdg;
    hal->reset_cause = fz_cause;
    hal->nv_read = fz_nv_read;
    hal->nv_write = fz_nv_write;
    hal->nv_page_size = 256u;
    hal->nv_pages = (uint32_t)ECU_PAGE_COUNT;
    hal->status_out = fz_status;
    hal->can_send = fz_send;
    hal->can_recv = fz_recv;
}

#endif /* FUZZ_HAL_H */
