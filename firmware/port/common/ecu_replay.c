/*
 * Replay of a recorded run (ecu_replay.h).
 */
#include "ecu_replay.h"

#include <stddef.h>
#include <string.h>

static uint32_t get_u32le(const uint8_t *b)
{
    return (uint32_t)b[0] | ((uint32_t)b[1] << 8) | ((uint32_t)b[2] << 16) | ((uint32_t)b[3] << 24);
}

/* a recorded value in this build's assg_real_t (converted if the record is of the other build) */
static assg_real_t get_real(const uint8_t *b, uint32_t rec_fixed)
{
    const uint32_t bits = get_u32le(b);
    assg_real_t x;
    if (rec_fixed == (uint32_t)ASSG_FIXED) {
        memcpy(&x, &bits, sizeof x);
        return x;
    }
#if ASSG_FIXED
    {
        float f;
        assg_sat_t sat = 0;
        memcpy(&f, &bits, sizeof f);
        return assg_from_float(f, &sat);
    }
#else
    {
        int32_t q;
        assg_sat_t sat = 0;
        memcpy(&q, &bits, sizeof q); /* the fixed build's Q16.16, without an out-of-range conversion */
        return assg_from_q(q, ASSG_FIXED_REAL_FRAC, &sat);
    }
#endif
}

static uint32_t real_bits(assg_real_t x)
{
    uint32_t b;
    memcpy(&b, &x, sizeof b);
    return b;
}

static int open_record(ecu_replay_t *rp, const uint8_t *data, uint32_t len, int any_build)
{
    if (rp == NULL || data == NULL) {
        return ECU_ERR_NULL;
    }
    memset(rp, 0, sizeof *rp);
    if (len < 32u || memcmp(data, "ECUREC1", 8) != 0 || get_u32le(data + 28) != 12u) {
        return ECU_ERR_ARG;
    }
    rp->controller = get_u32le(data + 8);
    rp->dt_us = get_u32le(data + 12);
    rp->n = get_u32le(data + 16);
    rp->run_tick = get_u32le(data + 20);
    rp->fixed = get_u32le(data + 24);
    if ((!any_build && rp->fixed != (uint32_t)ASSG_FIXED) || rp->fixed > 1u || rp->dt_us == 0u ||
        (uint64_t)rp->n * 12u + 32u > len) {
        return ECU_ERR_ARG;
    }
    rp->samples = data + 32;
    rp->first_mism = rp->n;
    return ECU_OK;
}

int ecu_replay_open(ecu_replay_t *rp, const uint8_t *data, uint32_t len)
{
    return open_record(rp, data, len, 0);
}

int ecu_replay_open_inputs(ecu_replay_t *rp, const uint8_t *data, uint32_t len)
{
    return open_record(rp, data, len, 1);
}

int ecu_replay_sample(const ecu_replay_t *rp, uint32_t k, assg_real_t *y, assg_real_t *r, assg_real_t *u)
{
    const uint8_t *s;
    if (rp == NULL || y == NULL || r == NULL || u == NULL) {
        return ECU_ERR_NULL;
    }
    if (k >= rp->n) {
        return ECU_ERR_ARG;
    }
    s = rp->samples + (size_t)k * 12u;
    *y = get_real(s, rp->fixed);
    *r = get_real(s + 4, rp->fixed);
    *u = get_real(s + 8, rp->fixed);
    return ECU_OK;
}

static int rp_time_us(void *ctx, uint32_t *now_us)
{
    const ecu_replay_t *rp = (const ecu_replay_t *)ctx;
    *now_us = (uint32_t)rp->now_us;
    return ECU_HAL_OK;
}

static int rp_pos_read(void *ctx, assg_real_t *pos_mm)
{
    const ecu_replay_t *rp = (const ecu_replay_t *)ctx;
    assg_real_t r, u;
    return (ecu_replay_sample(rp, rp->k, pos_mm, &r, &u) == ECU_OK) ? ECU_HAL_OK : ECU_HAL_ERR;
}

static int rp_motor_set(void *ctx, assg_real_t speed_rpm)
{
    ecu_replay_t *rp = (ecu_replay_t *)ctx;
    rp->u_cmd = speed_rpm;
    rp->u_writes++;
    return ECU_HAL_OK;
}

static int rp_ok(void *ctx)
{
    (void)ctx;
    return ECU_HAL_OK;
}

static int rp_reset_cause(void *ctx, ecu_reset_cause_t *cause)
{
    (void)ctx;
    *cause = ECU_RESET_POWER_ON;
    return ECU_HAL_OK;
}

static int rp_nv_read(void *ctx, uint32_t page, void *buf, uint32_t len)
{
    (void)ctx;
    (void)page;
    (void)buf;
    (void)len;
    return ECU_HAL_ERR_BLANK; /* as the recording: a fresh store */
}

static int rp_nv_write(void *ctx, uint32_t page, const void *buf, uint32_t len)
{
    (void)ctx;
    (void)page;
    (void)buf;
    (void)len;
    return ECU_HAL_OK;
}

static int rp_status_out(void *ctx, uint8_t mode, uint16_t fault)
{
    (void)ctx;
    (void)mode;
    (void)fault;
    return ECU_HAL_OK;
}

int ecu_replay_hal(ecu_replay_t *rp, ecu_hal_t *hal)
{
    if (rp == NULL || hal == NULL) {
        return ECU_ERR_NULL;
    }
    memset(hal, 0, sizeof *hal);
    hal->ctx = rp;
    hal->time_us = rp_time_us;
    hal->pos_read = rp_pos_read;
    hal->motor_set = rp_motor_set;
    hal->wdg_feed = rp_ok;
    hal->reset_cause = rp_reset_cause;
    hal->nv_read = rp_nv_read;
    hal->nv_write = rp_nv_write;
    hal->nv_page_size = 256u;
    hal->nv_pages = (uint32_t)ECU_PAGE_COUNT;
    hal->status_out = rp_status_out;
    return ECU_OK;
}

int ecu_replay_run(ecu_replay_t *rp, ecu_app_t *app, ecu_hal_t *hal, const ecu_scn_t *scn)
{
    ecu_scn_driver_t drv;
    if (rp == NULL || app == NULL || hal == NULL || scn == NULL) {
        return ECU_ERR_NULL;
    }
    (void)ecu_replay_hal(rp, hal);
    if (ecu_app_init(app, hal) != ECU_OK || ecu_scn_driver_init(&drv, scn, rp->controller) != ECU_OK) {
        return ECU_ERR_STATE;
    }
    for (rp->k = 0; rp->k < rp->n; rp->k++) {
        ecu_app_status_t st;
        assg_real_t y, r, u;
        uint32_t bits;
        (void)ecu_scn_drive(&drv, app);
        rp->u_writes = 0u;
        (void)ecu_app_tick(app);
        (void)ecu_app_get_status(app, &st);
        (void)ecu_replay_sample(rp, rp->k, &y, &r, &u);
        if (rp->u_writes != 1u || real_bits(rp->u_cmd) != real_bits(u)) {
            rp->mism_u++;
        }
        if (real_bits(st.r_mm) != real_bits(r)) {
            rp->mism_r++;
        }
        if ((rp->mism_u != 0u || rp->mism_r != 0u) && rp->first_mism == rp->n) {
            rp->first_mism = rp->k;
        }
        bits = real_bits(rp->u_cmd);
        rp->crc_u = ecu_crc32(rp->crc_u, &bits, 4u);
        rp->now_us += rp->dt_us;
        ecu_scn_ticked(&drv);
    }
    if (drv.run_tick != rp->run_tick) {
        rp->mism_r++;
    }
    return (rp->mism_u == 0u && rp->mism_r == 0u) ? ECU_OK : ECU_ERR_REJECTED;
}
