/*
 * The XCP-on-CAN slave (ecu_xcp.h).  The packet layouts are those of ASAM
 * MCD-1 XCP 1.x for classic CAN (one packet per frame, no header, MAX_CTO =
 * MAX_DTO = 8, Intel byte order); the objects behind the addresses are the
 * parameter table and the measurement list of ecu_xcp.h.
 */
#include "ecu_xcp.h"

#include <stddef.h>
#include <string.h>

#include "ecu_num.h"
#include "ecu_params.h"

#define NODE_MIN 1u
#define NODE_MAX 31u
#define MAX_CTO 8u
#define UPLOAD_MAX (MAX_CTO - 1u) /* bytes an UPLOAD response carries */
#define DOWNLOAD_MAX (MAX_CTO - 2u) /* bytes a DOWNLOAD command carries */

/* CONNECT response: RESOURCE bit 0 CAL/PAG; COMM_MODE_BASIC bit 7 OPTIONAL (GET_COMM_MODE_INFO
 * answers), byte order Intel (bit 0 = 0), address granularity BYTE (bits 1-2 = 0), no block mode */
#define RESOURCE_CAL_PAG 0x01u
#define COMM_MODE_BASIC 0x80u
#define PROTOCOL_LAYER_VERSION 0x01u
#define TRANSPORT_LAYER_VERSION 0x01u
#define DRIVER_VERSION 0x10u

/* GET_ID request types answered with the identification */
#define ID_ASCII 0u
#define ID_ASAM_MC2_NAME 1u

/* The regions of the address space: base and size in bytes */
enum { REG_NONE = 0, REG_ID = 1, REG_CAL = 2, REG_MEAS = 3 };

#define X_MEAS_DESC(sym, name, unit, type) { name, unit, type },
static const struct {
    const char *name;
    const char *unit;
    uint32_t type;
} meas_desc[ECU_XCP_MEAS_COUNT] = { ECU_XCP_MEASUREMENTS(X_MEAS_DESC) };
#undef X_MEAS_DESC

static void inc(uint32_t *c)
{
    if (*c < 0xFFFFFFFFu) {
        (*c)++;
    }
}

static uint32_t ident_len(void)
{
    return (uint32_t)(sizeof ECU_XCP_IDENT - 1u);
}

static uint32_t region_size(uint32_t reg)
{
    switch (reg) {
    case REG_ID: return ident_len();
    case REG_CAL: return ecu_param_count() * ECU_XCP_OBJ_BYTES;
    case REG_MEAS: return (uint32_t)ECU_XCP_MEAS_COUNT * ECU_XCP_OBJ_BYTES;
    default: return 0u;
    }
}

static uint32_t region_base(uint32_t reg)
{
    return (reg == REG_ID) ? ECU_XCP_ADDR_ID : (reg == REG_CAL) ? ECU_XCP_ADDR_CAL : ECU_XCP_ADDR_MEAS;
}

/* The region [addr, addr + n) lies wholly in (REG_NONE: none) */
static uint32_t region_of(uint32_t addr, uint32_t n)
{
    uint32_t reg;
    for (reg = REG_ID; reg <= REG_MEAS; reg++) {
        const uint64_t base = region_base(reg);
        if ((uint64_t)addr >= base && (uint64_t)addr + n <= base + region_size(reg)) {
            return reg;
        }
    }
    return REG_NONE;
}

int ecu_xcp_init(ecu_xcp_t *x, uint32_t node)
{
    if (x == NULL) {
        return ECU_ERR_NULL;
    }
    if (node < NODE_MIN || node > NODE_MAX) {
        return ECU_ERR_ARG;
    }
    memset(x, 0, sizeof *x);
    x->node = node;
    x->cal_on = (ECU_XCP_CAL != 0) ? 1u : 0u;
    return ECU_OK;
}

int ecu_xcp_calibration(ecu_xcp_t *x, uint32_t on)
{
    if (x == NULL) {
        return ECU_ERR_NULL;
    }
    if (on > 1u) {
        return ECU_ERR_ARG;
    }
    x->cal_on = (ECU_XCP_CAL != 0) ? on : 0u;
    return ECU_OK;
}

int ecu_xcp_can_ids(uint32_t node, uint32_t *cmd_id, uint32_t *res_id)
{
    if (cmd_id == NULL || res_id == NULL) {
        return ECU_ERR_NULL;
    }
    if (node < NODE_MIN || node > NODE_MAX) {
        return ECU_ERR_ARG;
    }
    *cmd_id = ECU_XCP_ID_CMD_BASE + node;
    *res_id = ECU_XCP_ID_RES_BASE + node;
    return ECU_OK;
}

int ecu_xcp_meas_desc(uint32_t i, const char **name, const char **unit, uint32_t *type)
{
    if (name == NULL || unit == NULL || type == NULL) {
        return ECU_ERR_NULL;
    }
    if (i >= (uint32_t)ECU_XCP_MEAS_COUNT) {
        return ECU_ERR_ARG;
    }
    *name = meas_desc[i].name;
    *unit = meas_desc[i].unit;
    *type = meas_desc[i].type;
    return ECU_OK;
}

/* ---- the objects ------------------------------------------------------------------ */
static uint32_t f32(assg_real_t x)
{
    return assg_to_f32_bits(x);
}

static uint32_t meas_bits(const ecu_proto_app_t *v, uint32_t i)
{
    const ecu_ctl_info_t *ci = v->ctl_info;
    switch (i) {
    case ECU_XCP_M_REFERENCE: return f32(v->r);
    case ECU_XCP_M_POSITION: return f32(v->y);
    case ECU_XCP_M_ERROR: return f32(ecu_real_sub(v->r, v->y));
    case ECU_XCP_M_MOTOR_CMD: return f32(v->u_out);
    case ECU_XCP_M_KP: return f32(ci->kp);
    case ECU_XCP_M_KI: return f32(ci->ki);
    case ECU_XCP_M_KD: return f32(ci->kd);
    case ECU_XCP_M_SLIDING: return f32(ci->s);
    case ECU_XCP_M_DELTA: return f32(ci->delta);
    case ECU_XCP_M_PREDICTION: return f32(ci->y_hat);
    case ECU_XCP_M_MODE: return v->mode;
    case ECU_XCP_M_FAULT: return v->fault;
    case ECU_XCP_M_CONTROLLER: return v->params->task.controller;
    case ECU_XCP_M_REF_SHAPE: return v->ref_mode;
    case ECU_XCP_M_SENSOR_VALID: return v->y_valid;
    case ECU_XCP_M_TICK: return v->ticks;
    case ECU_XCP_M_OVERRUNS: return v->overruns;
    default: return 0u;
    }
}

/* Parameter id's value as it is in the XCP space (binary32 or uint32) */
static uint32_t cal_bits(const ecu_proto_app_t *v, uint32_t id)
{
    const ecu_param_desc_t *d = NULL;
    ecu_pval_t val;
    memset(&val, 0, sizeof val);
    if (ecu_param_desc(id, &d) != ECU_OK || v->act->param_read(v->app, id, &val) != ECU_OK) {
        return 0u; /* unreachable: the id is inside the table */
    }
    if (d->type == ECU_PT_U32) {
        return val.u;
    }
    return (d->type == ECU_PT_COEF) ? assg_c_to_f32_bits(val.c) : f32(val.r);
}

/* Byte \p addr of region \p reg (the caller checked that it is inside) */
static uint8_t read_byte(const ecu_proto_app_t *v, uint32_t reg, uint32_t addr)
{
    const uint32_t off = addr - region_base(reg);
    uint32_t bits;
    if (reg == REG_ID) {
        return (uint8_t)ECU_XCP_IDENT[off];
    }
    bits = (reg == REG_CAL) ? cal_bits(v, off / ECU_XCP_OBJ_BYTES) : meas_bits(v, off / ECU_XCP_OBJ_BYTES);
    return (uint8_t)(bits >> (8u * (off % ECU_XCP_OBJ_BYTES)));
}

/* ---- responses ------------------------------------------------------------------- */
static void send(ecu_xcp_t *x, const ecu_proto_app_t *v, const uint8_t *data, uint32_t len)
{
    ecu_can_frame_t f;
    const ecu_hal_t *h = v->hal;
    memset(&f, 0, sizeof f); /* padded with 0 to DLC 8 (MAX_DLC_REQUIRED): the DBC's length */
    f.id = ECU_XCP_ID_RES_BASE + x->node;
    f.len = (uint8_t)MAX_CTO;
    memcpy(f.data, data, len);
    if (h == NULL || h->can_send == NULL || h->can_send(h->ctx, &f) != ECU_HAL_OK) {
        inc(&x->diag.tx_failed);
    }
}

static void send_err(ecu_xcp_t *x, const ecu_proto_app_t *v, uint8_t code)
{
    const uint8_t r[2] = { (uint8_t)ECU_XCP_PID_ERR, code };
    inc(&x->diag.errors);
    send(x, v, r, sizeof r);
}

static uint32_t le32(const uint8_t *p)
{
    return (uint32_t)p[0] | ((uint32_t)p[1] << 8) | ((uint32_t)p[2] << 16) | ((uint32_t)p[3] << 24);
}

static void put_le32(uint8_t *p, uint32_t v)
{
    p[0] = (uint8_t)v;
    p[1] = (uint8_t)(v >> 8);
    p[2] = (uint8_t)(v >> 16);
    p[3] = (uint8_t)(v >> 24);
}

/* ---- commands -------------------------------------------------------------------- */
static void cmd_connect(ecu_xcp_t *x, const ecu_proto_app_t *v, const ecu_can_frame_t *f)
{
    uint8_t r[8];
    if (f->len < 2u) {
        send_err(x, v, ECU_XCP_ERR_CMD_SYNTAX);
        return;
    }
    if (f->data[1] > 1u) { /* 0 normal, 1 user defined */
        send_err(x, v, ECU_XCP_ERR_OUT_OF_RANGE);
        return;
    }
    x->connected = 1u;
    x->mta = 0u;
    r[0] = (uint8_t)ECU_XCP_PID_RES;
    r[1] = (uint8_t)(x->cal_on ? RESOURCE_CAL_PAG : 0u);
    r[2] = (uint8_t)COMM_MODE_BASIC;
    r[3] = (uint8_t)MAX_CTO;
    r[4] = (uint8_t)MAX_CTO; /* MAX_DTO, a WORD in Intel order */
    r[5] = 0u;
    r[6] = (uint8_t)PROTOCOL_LAYER_VERSION;
    r[7] = (uint8_t)TRANSPORT_LAYER_VERSION;
    send(x, v, r, sizeof r);
}

static void cmd_get_id(ecu_xcp_t *x, const ecu_proto_app_t *v, const ecu_can_frame_t *f)
{
    uint8_t r[8];
    uint32_t len = 0u;
    if (f->len < 2u) {
        send_err(x, v, ECU_XCP_ERR_CMD_SYNTAX);
        return;
    }
    if (f->data[1] == ID_ASCII || f->data[1] == ID_ASAM_MC2_NAME) {
        len = ident_len();
        x->mta = ECU_XCP_ADDR_ID; /* mode 0: the master UPLOADs it from the MTA */
    }
    r[0] = (uint8_t)ECU_XCP_PID_RES;
    r[1] = 0u;
    r[2] = 0u;
    r[3] = 0u;
    put_le32(&r[4], len); /* 0: this identification is not available */
    send(x, v, r, sizeof r);
}

/* UPLOAD and SHORT_UPLOAD: n bytes from addr; the MTA moves past them */
static void upload(ecu_xcp_t *x, const ecu_proto_app_t *v, uint32_t addr, uint32_t n)
{
    uint8_t r[MAX_CTO];
    uint32_t i;
    uint32_t reg;
    if (n == 0u || n > UPLOAD_MAX) {
        send_err(x, v, ECU_XCP_ERR_OUT_OF_RANGE); /* more needs block mode, which this slave has not */
        return;
    }
    reg = region_of(addr, n);
    if (reg == REG_NONE) {
        send_err(x, v, ECU_XCP_ERR_ACCESS_DENIED);
        return;
    }
    r[0] = (uint8_t)ECU_XCP_PID_RES;
    for (i = 0; i < n; i++) {
        r[1u + i] = read_byte(v, reg, addr + i);
    }
    x->mta = addr + n;
    send(x, v, r, n + 1u);
}

/* The XCP error code of a refused parameter write */
static uint8_t write_error(int st)
{
    return (st == ECU_ERR_STATE) ? (uint8_t)ECU_XCP_ERR_RES_TEMP_NOT_ACCESSIBLE : (uint8_t)ECU_XCP_ERR_OUT_OF_RANGE;
}

static void cmd_download(ecu_xcp_t *x, const ecu_proto_app_t *v, const ecu_can_frame_t *f)
{
    const uint8_t ok[1] = { (uint8_t)ECU_XCP_PID_RES };
    const ecu_param_desc_t *d = NULL;
    uint32_t n, reg, off, id, bits;
    ecu_pval_t val;
    int st = ECU_OK;
    n = (f->len >= 2u) ? f->data[1] : 0u;
    if (f->len >= 2u && (n == 0u || n > DOWNLOAD_MAX)) {
        send_err(x, v, ECU_XCP_ERR_OUT_OF_RANGE); /* more than a CAN frame carries */
        inc(&x->diag.cal_refused);
        return;
    }
    if (f->len < 2u + n || n == 0u) {
        send_err(x, v, ECU_XCP_ERR_CMD_SYNTAX);
        inc(&x->diag.cal_refused);
        return;
    }
    reg = region_of(x->mta, n);
    if (reg == REG_ID || reg == REG_MEAS || (reg == REG_CAL && !x->cal_on)) {
        send_err(x, v, ECU_XCP_ERR_WRITE_PROTECTED);
        inc(&x->diag.cal_refused);
        return;
    }
    off = x->mta - ECU_XCP_ADDR_CAL;
    if (reg != REG_CAL || n != ECU_XCP_OBJ_BYTES || (off % ECU_XCP_OBJ_BYTES) != 0u) {
        send_err(x, v, ECU_XCP_ERR_ACCESS_DENIED); /* outside every object, or a part of one */
        inc(&x->diag.cal_refused);
        return;
    }
    id = off / ECU_XCP_OBJ_BYTES;
    bits = le32(&f->data[2]);
    memset(&val, 0, sizeof val);
    if (ecu_param_desc(id, &d) != ECU_OK) {
        st = ECU_ERR_ARG; /* unreachable: the region holds the table's ids only */
    } else if (d->type == ECU_PT_U32) {
        val.u = bits;
    } else if (d->type == ECU_PT_COEF) {
        st = ecu_proto_f32_to_coef(bits, &val.c);
    } else {
        st = ecu_proto_f32_to_real(bits, &val.r);
    }
    if (st == ECU_OK) {
        st = v->act->param_write(v->app, id, val);
    }
    if (st != ECU_OK) {
        send_err(x, v, write_error(st));
        inc(&x->diag.cal_refused);
        return;
    }
    inc(&x->diag.cal_writes);
    x->mta += n;
    send(x, v, ok, sizeof ok);
}

static void command(ecu_xcp_t *x, const ecu_proto_app_t *v, const ecu_can_frame_t *f)
{
    const uint8_t cmd = f->data[0];
    uint8_t r[8];
    if (cmd == ECU_XCP_CMD_CONNECT) {
        cmd_connect(x, v, f);
        return;
    }
    if (!x->connected) {
        inc(&x->diag.ignored); /* a disconnected slave answers CONNECT only */
        return;
    }
    memset(r, 0, sizeof r);
    r[0] = (uint8_t)ECU_XCP_PID_RES;
    switch (cmd) {
    case ECU_XCP_CMD_DISCONNECT:
        x->connected = 0u;
        send(x, v, r, 1u);
        break;
    case ECU_XCP_CMD_GET_STATUS:
        /* session status 0 (nothing to store, no DAQ running), no resource protected,
         * reserved, session configuration id 0 */
        send(x, v, r, 6u);
        break;
    case ECU_XCP_CMD_SYNCH:
        send_err(x, v, ECU_XCP_ERR_CMD_SYNCH);
        break;
    case ECU_XCP_CMD_GET_COMM_MODE_INFO:
        /* reserved, COMM_MODE_OPTIONAL 0 (no master block mode, not interleaved), reserved,
         * MAX_BS 0, MIN_ST 0, QUEUE_SIZE 0, driver version */
        r[7] = (uint8_t)DRIVER_VERSION;
        send(x, v, r, 8u);
        break;
    case ECU_XCP_CMD_GET_ID:
        cmd_get_id(x, v, f);
        break;
    case ECU_XCP_CMD_SET_MTA:
        if (f->len < 8u) {
            send_err(x, v, ECU_XCP_ERR_CMD_SYNTAX);
        } else if (f->data[3] != 0u) {
            send_err(x, v, ECU_XCP_ERR_OUT_OF_RANGE); /* one address extension: 0 */
        } else {
            x->mta = le32(&f->data[4]);
            send(x, v, r, 1u);
        }
        break;
    case ECU_XCP_CMD_UPLOAD:
        if (f->len < 2u) {
            send_err(x, v, ECU_XCP_ERR_CMD_SYNTAX);
        } else {
            upload(x, v, x->mta, f->data[1]);
        }
        break;
    case ECU_XCP_CMD_SHORT_UPLOAD:
        if (f->len < 8u) {
            send_err(x, v, ECU_XCP_ERR_CMD_SYNTAX);
        } else if (f->data[3] != 0u) {
            send_err(x, v, ECU_XCP_ERR_OUT_OF_RANGE);
        } else {
            upload(x, v, le32(&f->data[4]), f->data[1]);
        }
        break;
    case ECU_XCP_CMD_DOWNLOAD:
        cmd_download(x, v, f);
        break;
    default:
        send_err(x, v, ECU_XCP_ERR_CMD_UNKNOWN);
        break;
    }
}

int ecu_xcp_rx(ecu_xcp_t *x, const ecu_proto_app_t *v, const ecu_can_frame_t *f, uint32_t *taken)
{
    if (x == NULL || v == NULL || f == NULL || taken == NULL || v->params == NULL || v->ctl_info == NULL ||
        v->act == NULL) {
        return ECU_ERR_NULL;
    }
    *taken = 0u;
    if (f->ext || f->id != ECU_XCP_ID_CMD_BASE + x->node) {
        return ECU_OK; /* not the slave's identifier */
    }
    *taken = 1u;
    inc(&x->diag.cmds);
    if (f->rtr || f->len == 0u || f->len > 8u) {
        inc(&x->diag.ignored); /* no command in it */
        return ECU_OK;
    }
    command(x, v, f);
    return ECU_OK;
}
