/*
 * The CAN protocol layer (ecu_proto.h, docs/can.md).  The frame layouts are
 * those of firmware/can/assg.dbc, through the codec cantools generates from
 * it; this file holds the checks, the actions and the scaling.
 */
#include "ecu_proto.h"

#include <stddef.h>
#include <string.h>

#include "assg_can.h"
#include "ecu_num.h"

/* Message bases: the DBC's identifiers are those of node 1. */
#define BASE(dbc_id) ((uint32_t)(dbc_id) - 1u)
#define ID_COMMAND BASE(ASSG_CAN_COMMAND_FRAME_ID)
#define ID_REFERENCE BASE(ASSG_CAN_REFERENCE_FRAME_ID)
#define ID_SETPOINT BASE(ASSG_CAN_SETPOINT_FRAME_ID)
#define ID_PARAM_REQ BASE(ASSG_CAN_PARAM_REQUEST_FRAME_ID)

#define NODE_MIN 1u
#define NODE_MAX 31u

/* CANopen NMT states in the heartbeat (CiA 301) */
#define HB_BOOTUP 0x00u
#define HB_STOPPED 0x04u
#define HB_OPERATIONAL 0x05u
#define HB_PREOPERATIONAL 0x7Fu

/* Limits of the raw Level and Setpoint signals (0.0001 mm, DBC range +-1000 mm) */
#define POS_RAW_LIMIT 10000000

/* ---- binary32 <-> number formats (the scalar layer's conversions) --------------- */
uint32_t ecu_proto_real_to_f32(assg_real_t x)
{
    return assg_to_f32_bits(x);
}

int ecu_proto_f32_to_real(uint32_t bits, assg_real_t *x)
{
    assg_sat_t sat = 0;
    assg_real_t v;
    if (x == NULL) {
        return ECU_ERR_NULL;
    }
    v = assg_from_f32_bits(bits, &sat);
    if (sat != 0u) {
        return ECU_ERR_RANGE; /* NaN, inf, not representable: refused */
    }
    *x = v;
    return ECU_OK;
}

uint32_t ecu_proto_coef_to_f32(assg_coef_t x)
{
    return assg_c_to_f32_bits(x);
}

int ecu_proto_f32_to_coef(uint32_t bits, assg_coef_t *x)
{
    assg_sat_t sat = 0;
    assg_coef_t v;
    if (x == NULL) {
        return ECU_ERR_NULL;
    }
    v = assg_c_from_f32_bits(bits, &sat);
    if (sat != 0u) {
        return ECU_ERR_RANGE;
    }
    *x = v;
    return ECU_OK;
}

/* round(x * mul) (ties away from zero in both builds; NaN: 0), saturated to [lo, hi] (the signal's raw range) */
static int32_t to_raw(assg_real_t x, int32_t mul, int32_t lo, int32_t hi)
{
    assg_sat_t limit = 0; /* the raw range is a limit: not counted */
    const int64_t v = assg_to_int_scaled(x, (uint32_t)mul, 1u, &limit);
    if (v > hi) {
        return hi;
    }
    if (v < lo) {
        return lo;
    }
    return (int32_t)v;
}

/* raw * 0.0001 mm (|raw| <= POS_RAW_LIMIT), round to nearest */
static assg_real_t pos_from_raw(int32_t raw)
{
    assg_sat_t limit = 0;
    return assg_from_ratio(raw, 10000, &limit);
}

/* ---- set-up --------------------------------------------------------------------- */
/* the master's messages: base identifier and length */
static const uint16_t rx_base[ECU_PROTO_RX_IDS] = { ID_COMMAND, ID_REFERENCE, ID_SETPOINT, ID_PARAM_REQ };
static const uint8_t rx_len[ECU_PROTO_RX_IDS] = { ASSG_CAN_COMMAND_LENGTH, ASSG_CAN_REFERENCE_LENGTH,
                                                  ASSG_CAN_SETPOINT_LENGTH, ASSG_CAN_PARAM_REQUEST_LENGTH };

int ecu_proto_filters(uint32_t node, uint32_t ids[ECU_PROTO_RX_IDS])
{
    uint32_t i;
    if (ids == NULL) {
        return ECU_ERR_NULL;
    }
    if (node < NODE_MIN || node > NODE_MAX) {
        return ECU_ERR_ARG;
    }
    for (i = 0; i < ECU_PROTO_RX_IDS; i++) {
        ids[i] = rx_base[i] + node;
    }
    return ECU_OK;
}

/* ticks per ms period (0: off; at least 1) */
static uint32_t ticks_of(uint32_t ms, uint32_t period_us)
{
    uint64_t n;
    if (ms == 0u || period_us == 0u) {
        return 0u;
    }
    n = ((uint64_t)ms * 1000u + period_us / 2u) / period_us;
    return (n == 0u) ? 1u : (n > 0xFFFFFFFFu ? 0xFFFFFFFFu : (uint32_t)n);
}

static uint32_t us_of(uint32_t ms)
{
    return (ms > 4000000u) ? 4000000000u : ms * 1000u;
}

int ecu_proto_config(ecu_proto_t *p, const ecu_page_can_t *cfg, uint32_t period_us)
{
    if (p == NULL || cfg == NULL) {
        return ECU_ERR_NULL;
    }
    if (period_us == 0u) {
        return ECU_ERR_ARG;
    }
    p->period_us = period_us;
    p->n_fast = ticks_of(cfg->telem_fast_ms, period_us);
    p->n_ctl = ticks_of(cfg->telem_ctl_ms, period_us);
    p->n_status = ticks_of(cfg->status_ms, period_us);
    p->n_hb = ticks_of(cfg->heartbeat_ms, period_us);
    p->n_diag = ticks_of(cfg->diag_ms, period_us);
    p->timeout_us = us_of(cfg->master_timeout_ms);
    p->resync_us = us_of(cfg->master_timeout_ms != 0u ? cfg->master_timeout_ms : ECU_PROTO_RESYNC_MS);
    return ECU_OK;
}

int ecu_proto_init(ecu_proto_t *p, const ecu_page_can_t *cfg, uint32_t period_us)
{
    if (p == NULL || cfg == NULL) {
        return ECU_ERR_NULL;
    }
    if (cfg->node_id < NODE_MIN || cfg->node_id > NODE_MAX || period_us == 0u) {
        return ECU_ERR_ARG;
    }
    memset(p, 0, sizeof *p);
    p->diag.clock.source = (uint8_t)ECU_CLOCK_NOT_MEASURED;
    p->node = cfg->node_id;
    (void)ecu_e2e_rx_reset(&p->e2e);
    return ecu_proto_config(p, cfg, period_us);
}

/* ---- transmit ----------------------------------------------------------------- */
static void send_frame(const ecu_proto_app_t *a, uint32_t dbc_id, const uint8_t *data, uint32_t len)
{
    ecu_can_frame_t f;
    const ecu_hal_t *h = a->hal;
    memset(&f, 0, sizeof f);
    f.id = BASE(dbc_id) + a->proto->node;
    f.len = (uint8_t)len;
    memcpy(f.data, data, len);
    if (h->can_send != NULL && h->can_send(h->ctx, &f) == ECU_HAL_OK) {
        a->proto->diag.tx_frames++;
    } else {
        a->proto->diag.tx_failed++;
    }
}

static uint16_t sat16(uint32_t v)
{
    return (v > 0xFFFFu) ? (uint16_t)0xFFFFu : (uint16_t)v;
}

static uint8_t sat8(uint32_t v)
{
    return (v > 0xFFu) ? (uint8_t)0xFFu : (uint8_t)v;
}

static void send_param_response(const ecu_proto_app_t *a, const struct assg_can_param_request_t *rq, uint32_t result)
{
    struct assg_can_param_response_t rs;
    uint8_t buf[8];
    const ecu_param_desc_t *d = NULL;
    ecu_pval_t v;
    memset(&rs, 0, sizeof rs);
    rs.result = (uint8_t)result;
    rs.counter = rq->counter;
    rs.op = rq->op;
    rs.kind = rq->kind;
    rs.param_id = rq->param_id;
    if (ecu_param_desc(rq->param_id, &d) == ECU_OK && a->act->param_read(a->app, rq->param_id, &v) == ECU_OK) {
        if (d->type == ECU_PT_U32) {
            rs.kind = ASSG_CAN_PARAM_RESPONSE_KIND_U32_CHOICE;
            rs.value_u32 = v.u;
        } else {
            const uint32_t bits = (d->type == ECU_PT_COEF) ? ecu_proto_coef_to_f32(v.c) : ecu_proto_real_to_f32(v.r);
            rs.kind = ASSG_CAN_PARAM_RESPONSE_KIND_REAL_CHOICE;
            memcpy(&rs.value_real, &bits, sizeof bits);
        }
    }
    if (assg_can_param_response_pack(buf, &rs, sizeof buf) == (int)ASSG_CAN_PARAM_RESPONSE_LENGTH) {
        send_frame(a, ASSG_CAN_PARAM_RESPONSE_FRAME_ID, buf, ASSG_CAN_PARAM_RESPONSE_LENGTH);
    }
}

static void send_fast(const ecu_proto_app_t *a)
{
    struct assg_can_telemetry_fast_t m;
    uint8_t buf[8];
    m.reference = (uint16_t)to_raw(a->r, 100, 0, 65535);
    m.position = (uint16_t)to_raw(a->y, 100, 0, 65535);
    m.error = (int16_t)to_raw(ecu_real_sub(a->r, a->y), 1000, -32768, 32767);
    m.motor_cmd = (int16_t)to_raw(a->u_out, 10, -32768, 32767);
    (void)assg_can_telemetry_fast_pack(buf, &m, sizeof buf);
    send_frame(a, ASSG_CAN_TELEMETRY_FAST_FRAME_ID, buf, ASSG_CAN_TELEMETRY_FAST_LENGTH);
}

static float f32_of(assg_real_t x)
{
    const uint32_t b = ecu_proto_real_to_f32(x);
    float f;
    memcpy(&f, &b, sizeof f);
    return f;
}

static void send_ctl(const ecu_proto_app_t *a)
{
    uint8_t buf[8];
    const ecu_ctl_info_t *ci = a->ctl_info;
    {
        struct assg_can_control_gains_t m;
        m.kp = f32_of(ci->kp);
        m.ki = f32_of(ci->ki);
        (void)assg_can_control_gains_pack(buf, &m, sizeof buf);
        send_frame(a, ASSG_CAN_CONTROL_GAINS_FRAME_ID, buf, ASSG_CAN_CONTROL_GAINS_LENGTH);
    }
    {
        struct assg_can_control_sliding_t m;
        m.kd = f32_of(ci->kd);
        m.sliding = f32_of(ci->s);
        (void)assg_can_control_sliding_pack(buf, &m, sizeof buf);
        send_frame(a, ASSG_CAN_CONTROL_SLIDING_FRAME_ID, buf, ASSG_CAN_CONTROL_SLIDING_LENGTH);
    }
    {
        struct assg_can_control_predictor_t m;
        m.delta = f32_of(ci->delta);
        m.prediction = f32_of(ci->y_hat);
        (void)assg_can_control_predictor_pack(buf, &m, sizeof buf);
        send_frame(a, ASSG_CAN_CONTROL_PREDICTOR_FRAME_ID, buf, ASSG_CAN_CONTROL_PREDICTOR_LENGTH);
    }
    if (a->hal->aux_read != NULL) {
        ecu_aux_t aux;
        if (a->hal->aux_read(a->hal->ctx, &aux) == ECU_HAL_OK) {
            struct assg_can_pressures_t m;
            m.head_side = (uint16_t)to_raw(aux.p_head_bar, 100, 0, 65535);
            m.rod_side = (uint16_t)to_raw(aux.p_rod_bar, 100, 0, 65535);
            m.load_force = (int16_t)to_raw(aux.load_n, 10, -32768, 32767);
            (void)assg_can_pressures_pack(buf, &m, sizeof buf);
            send_frame(a, ASSG_CAN_PRESSURES_FRAME_ID, buf, ASSG_CAN_PRESSURES_LENGTH);
        }
    }
}

static uint32_t master_alive(const ecu_proto_t *p)
{
    return (p->master_seen && p->silent_us < p->resync_us) ? 1u : 0u;
}

static void send_status(const ecu_proto_app_t *a)
{
    struct assg_can_status_t m;
    uint8_t buf[8];
    m.mode = (uint8_t)a->mode;
    m.controller = (uint8_t)a->params->task.controller;
    m.ref_shape = (uint8_t)a->ref_mode;
    m.sensor_valid = (uint8_t)a->y_valid;
    m.master_alive = (uint8_t)master_alive(a->proto);
    m.ref_limited = (uint8_t)(a->ref_limited != 0u);
    m.fault = (uint16_t)a->fault;
    m.tick = a->ticks;
    (void)assg_can_status_pack(buf, &m, sizeof buf);
    send_frame(a, ASSG_CAN_STATUS_FRAME_ID, buf, ASSG_CAN_STATUS_LENGTH);
}

/* Diagnostics page 4 LinkState: 0 error-active, 1 error-passive, 2 bus-off, 3 not measured */
static uint8_t link_state(const ecu_can_stats_t *l)
{
    if ((l->have & ECU_CAN_STATS_ERR_STATE) == 0u) {
        return 3u;
    }
    if (l->bus_off != 0u) {
        return 2u;
    }
    return (l->error_passive != 0u) ? 1u : 0u;
}

/* the HAL's link statistics and clock state, once per Diagnostics period (not per frame: a
 * syscall on Linux); a failed call keeps the last values */
static void read_link(const ecu_proto_app_t *a)
{
    ecu_can_stats_t st;
    ecu_clock_state_t ck;
    ecu_nv_stats_t nv;
    const ecu_hal_t *h = a->hal;
    if (h->can_stats != NULL && h->can_stats(h->ctx, &st) == ECU_HAL_OK) {
        a->proto->diag.link = st;
        if (a->proto->diag.link_reads < 0xFFFFFFFFu) {
            a->proto->diag.link_reads++;
        }
    }
    if (h->clock_state != NULL && h->clock_state(h->ctx, &ck) == ECU_HAL_OK) {
        a->proto->diag.clock = ck;
    }
    if (h->nv_stats != NULL && h->nv_stats(h->ctx, &nv) == ECU_HAL_OK) {
        a->proto->diag.nv = nv;
        a->proto->diag.nv_measured = 1u;
    }
}

/* Diagnostics page 5: the controller's error counters, bus-off entries, transmit drops and the clock */
static void diag_page5(const ecu_proto_diag_t *d, struct assg_can_diagnostics_t *m)
{
    const ecu_can_stats_t *l = &d->link;
    const uint32_t src = d->clock.source;
    if ((l->have & ECU_CAN_STATS_ERR_COUNT) != 0u) {
        m->tec = l->tec;
        m->rec = l->rec;
        m->err_counts_valid = 1u;
    }
    if ((l->have & ECU_CAN_STATS_ERR_STATE) != 0u) {
        m->bus_offs = sat16(l->bus_off_count);
    }
    m->tx_dropped = sat16(l->tx_dropped);
    m->clock_source = (uint8_t)((src <= (uint32_t)ECU_CLOCK_NOT_MEASURED) ? src : (uint32_t)ECU_CLOCK_NOT_MEASURED);
    m->clock_fail = (uint8_t)(d->clock.fail & (ECU_CLOCK_FAIL_OSC | ECU_CLOCK_FAIL_PLL | ECU_CLOCK_FAIL_SWITCH));
}

/* Diagnostics page 6: the controller's error events, transmit errors */
static void diag_page6(const ecu_proto_diag_t *d, struct assg_can_diagnostics_t *m)
{
    const ecu_can_stats_t *l = &d->link;
    m->tx_errors = sat16(l->tx_errors);
    if ((l->have & ECU_CAN_STATS_ERR_DETAIL) != 0u) {
        m->bus_errors = sat16(l->bus_errors);
        m->warning_entries = sat8(l->warning_entries);
        m->passive_entries = sat8(l->passive_entries);
        m->last_error_code = (uint8_t)(l->last_error_code & 7u);
        m->err_detail_valid = 1u;
    }
}

/* Diagnostics page 7: the reference limiter; page 8: the last refusal with its reason and
 * the reference window in effect */
static void diag_page7(const ecu_proto_app_t *a, struct assg_can_diagnostics_t *m)
{
    const uint32_t per10 = (a->proto->period_us > 0u) ? (10000u / a->proto->period_us) : 1u;
    const uint32_t t10 = a->ref_shape_limited / ((per10 > 0u) ? per10 : 1u);
    m->ref_limited_ticks = a->ref_limited_ticks;
    m->ref_worst = (uint16_t)to_raw(a->ref_worst, 100, 0, 65535);
    m->ref_shape_limited = sat8(t10);
}

static void diag_page8(const ecu_proto_app_t *a, struct assg_can_diagnostics_t *m)
{
    const ecu_proto_diag_t *d = &a->proto->diag;
    assg_real_t lo = ASSG_R(0.0), hi = ASSG_R(0.0);
    (void)ecu_params_ref_window(a->params, &lo, &hi);
    m->reject_source = (uint8_t)d->rej_source;
    m->reject_reason = (uint8_t)d->rej_reason;
    m->reject_param = (uint16_t)((d->rej_param <= 0xFFFFu) ? d->rej_param : 0xFFFFu);
    m->window_lo = (int16_t)to_raw(lo, 10, -32768, 32767);
    m->window_hi = (int16_t)to_raw(hi, 10, -32768, 32767);
}

/* Diagnostics page 9: the parameter store at start-up (which pages fell back to their defaults and
 * why), the store's own counters where the port has them, the last Save, the reset cause */
static uint8_t sat4(uint32_t v)
{
    return (uint8_t)((v > 15u) ? 15u : v);
}

static void diag_page9(const ecu_proto_app_t *a, struct assg_can_diagnostics_t *m)
{
    const ecu_proto_diag_t *d = &a->proto->diag;
    if (a->nv_load != NULL) {
        m->store_failed_pages = a->nv_load->failed_pages;
        m->store_io_errors = sat4(a->nv_load->io_errors);
        m->store_crc_errors = sat4(a->nv_load->crc_errors);
        m->store_foreign = sat4(a->nv_load->foreign);
        m->store_invalid = sat4(a->nv_load->invalid);
    }
    if (a->nv_save != NULL) {
        m->save_io_errors = sat4(a->nv_save->io_errors);
    }
    if (d->nv_measured != 0u) {
        m->store_bad_records = (uint16_t)((d->nv.bad_records > 4095u) ? 4095u : d->nv.bad_records);
        m->store_flash_errors = sat4(d->nv.flash_errors);
        m->store_stats_valid = 1u;
    }
    m->reset_cause = sat4(a->reset_cause);
}

#define DIAG_PAGES 10u

static void send_diag(const ecu_proto_app_t *a)
{
    struct assg_can_diagnostics_t m;
    uint8_t buf[8];
    const ecu_proto_diag_t *d = &a->proto->diag;
    uint8_t page;
    read_link(a);
    for (page = 0u; page < DIAG_PAGES; page++) {
        memset(&m, 0, sizeof m);
        m.page = page;
        switch (page) {
        case 0u:
            m.rejected_length = sat16(d->rx[ECU_PROTO_REJ_LENGTH]);
            m.rejected_crc = sat16(d->rx[ECU_PROTO_REJ_CRC]);
            m.rejected_counter = sat16(d->rx[ECU_PROTO_REJ_COUNTER]);
            break;
        case 1u:
            m.rejected_range = sat16(d->rx[ECU_PROTO_REJ_RANGE]);
            m.rejected_state = sat16(d->rx[ECU_PROTO_REJ_STATE]);
            m.rejected_format = sat16(d->rx[ECU_PROTO_REJ_FORMAT]);
            break;
        case 2u:
            m.overruns = a->overruns;
            m.master_timeouts = sat16(d->master_timeouts);
            break;
        case 3u:
            m.tx_frames = d->tx_frames;
            m.tx_failed = sat16(d->tx_failed);
            break;
        case 4u:
            m.rx_dropped = d->link.rx_dropped;
            m.rx_errors = sat16(d->link.rx_errors);
            m.link_state = link_state(&d->link);
            break;
        case 5u:
            diag_page5(d, &m);
            break;
        case 6u:
            diag_page6(d, &m);
            break;
        case 7u:
            diag_page7(a, &m);
            break;
        case 8u:
            diag_page8(a, &m);
            break;
        default:
            diag_page9(a, &m);
            break;
        }
        (void)assg_can_diagnostics_pack(buf, &m, sizeof buf);
        send_frame(a, ASSG_CAN_DIAGNOSTICS_FRAME_ID, buf, ASSG_CAN_DIAGNOSTICS_LENGTH);
    }
}

static void send_heartbeat(const ecu_proto_app_t *a, uint8_t state)
{
    struct assg_can_heartbeat_t m;
    uint8_t buf[8];
    m.state = state;
    (void)assg_can_heartbeat_pack(buf, &m, sizeof buf);
    send_frame(a, ASSG_CAN_HEARTBEAT_FRAME_ID, buf, ASSG_CAN_HEARTBEAT_LENGTH);
}

static uint8_t nmt_state(uint32_t mode)
{
    static const uint8_t state[4] = { HB_PREOPERATIONAL, HB_PREOPERATIONAL, HB_OPERATIONAL, HB_STOPPED };
    return (mode <= ECU_MODE_FAULT) ? state[mode] : HB_STOPPED;
}

/* one periodic message: n = 0 is off; *c counts ticks since the last send */
static int due(uint32_t n, uint32_t *c)
{
    if (n == 0u) {
        return 0;
    }
    if (++*c >= n) {
        *c = 0u;
        return 1;
    }
    return 0;
}

/* the application's view is complete (ecu_proto_app_t: every pointer set; the actions are the
 * application's constant table) */
static int view_ok(const ecu_proto_app_t *a)
{
    return (a != NULL && a->proto != NULL && a->params != NULL && a->ctl_info != NULL && a->act != NULL) ? 1 : 0;
}

uint32_t ecu_proto_internals_due(const ecu_proto_t *p, const ecu_hal_t *hal)
{
    if (p == NULL || hal == NULL || hal->can_send == NULL) {
        return 0u;
    }
    return (p->n_ctl != 0u && p->c_ctl + 1u >= p->n_ctl) ? 1u : 0u; /* what due() decides next */
}

int ecu_proto_send(const ecu_proto_app_t *app)
{
    ecu_proto_t *p;
    if (!view_ok(app)) {
        return ECU_ERR_NULL;
    }
    if (app->hal == NULL || app->hal->can_send == NULL) {
        return ECU_OK;
    }
    p = app->proto;
    if (!p->boot_sent) {
        send_heartbeat(app, HB_BOOTUP); /* CiA 301: once, when the node starts */
        p->boot_sent = 1u;
    }
    if (due(p->n_fast, &p->c_fast)) {
        send_fast(app);
    }
    if (due(p->n_ctl, &p->c_ctl)) {
        send_ctl(app);
    }
    if (due(p->n_status, &p->c_status)) {
        send_status(app);
    }
    if (due(p->n_diag, &p->c_diag)) {
        send_diag(app);
    }
    if (due(p->n_hb, &p->c_hb)) {
        send_heartbeat(app, nmt_state(app->mode));
    }
    return ECU_OK;
}

/* ---- receive ------------------------------------------------------------------ */
/* the message a frame identifier names for this node (0: none) */
static uint32_t msg_of(const ecu_proto_t *p, uint32_t id, uint32_t *len)
{
    uint32_t i;
    for (i = 0; i < ECU_PROTO_RX_IDS; i++) {
        if (id == rx_base[i] + p->node) {
            *len = rx_len[i];
            return rx_base[i];
        }
    }
    return 0u;
}

/* The modes (bit 1 << mode) in which each request is allowed (docs/protocol.md, "Command"):
 * None always, Enable and Disable in IDLE and RUN, Reset in FAULT, Save outside RUN. */
#define MB(m) (1u << (m))
static const uint8_t request_modes[ASSG_CAN_COMMAND_REQUEST_SAVE_CHOICE + 1u] = {
    MB(ECU_MODE_INIT) | MB(ECU_MODE_IDLE) | MB(ECU_MODE_RUN) | MB(ECU_MODE_FAULT),
    MB(ECU_MODE_IDLE) | MB(ECU_MODE_RUN),
    MB(ECU_MODE_IDLE) | MB(ECU_MODE_RUN),
    MB(ECU_MODE_FAULT),
    MB(ECU_MODE_INIT) | MB(ECU_MODE_IDLE) | MB(ECU_MODE_FAULT),
};

static int request_allowed(uint32_t mode, uint32_t request)
{
    return (mode <= ECU_MODE_FAULT && (request_modes[request] & MB(mode)) != 0u) ? 1 : 0;
}

/* record the reason of a refusal (Diagnostics page 8) and return the verdict */
static uint32_t refused(const ecu_proto_app_t *a, uint32_t source, uint32_t reason, uint32_t param, uint32_t verdict)
{
    ecu_proto_diag_t *d = &a->proto->diag;
    d->rej_source = source;
    d->rej_reason = reason;
    d->rej_param = param;
    return verdict;
}

static uint32_t do_command(const ecu_proto_app_t *a, const ecu_can_frame_t *f)
{
    struct assg_can_command_t m;
    uint32_t req = 0u;
    (void)assg_can_command_unpack(&m, f->data, f->len);
    if (m.request > ASSG_CAN_COMMAND_REQUEST_SAVE_CHOICE ||
        (m.controller >= ECU_CTL_COUNT && m.controller != ASSG_CAN_COMMAND_CONTROLLER_KEEP_CHOICE)) {
        return ECU_PROTO_REJ_RANGE;
    }
    if (!request_allowed(a->mode, m.request)) {
        return refused(a, ASSG_CAN_DIAGNOSTICS_REJECT_SOURCE_COMMAND_CHOICE, ECU_REJ_STATE, 0xFFFFu,
                       ECU_PROTO_REJ_STATE);
    }
    if (m.controller != ASSG_CAN_COMMAND_CONTROLLER_KEEP_CHOICE && m.controller != a->params->task.controller) {
        if (a->act->select_controller(a->app, m.controller) != ECU_OK) {
            return refused(a, ASSG_CAN_DIAGNOSTICS_REJECT_SOURCE_COMMAND_CHOICE, a->act->reject_reason(a->app),
                           0xFFFFu, ECU_PROTO_REJ_STATE);
        }
    }
    switch (m.request) {
    case ASSG_CAN_COMMAND_REQUEST_ENABLE_CHOICE:
        req = (a->mode == ECU_MODE_IDLE) ? ECU_REQ_ENABLE : 0u;
        break;
    case ASSG_CAN_COMMAND_REQUEST_DISABLE_CHOICE:
        req = (a->mode == ECU_MODE_RUN) ? ECU_REQ_DISABLE : 0u;
        break;
    case ASSG_CAN_COMMAND_REQUEST_RESET_CHOICE:
        req = ECU_REQ_RESET;
        break;
    case ASSG_CAN_COMMAND_REQUEST_SAVE_CHOICE:
        req = ECU_REQ_SAVE;
        break;
    default:
        break;
    }
    if (req != 0u) {
        (void)a->act->request(a->app, req);
    }
    return ECU_PROTO_ACCEPTED;
}

static int pos_ok(const ecu_proto_app_t *a, int32_t raw, assg_real_t *mm)
{
    if (raw > POS_RAW_LIMIT || raw < -POS_RAW_LIMIT) {
        return 0;
    }
    *mm = pos_from_raw(raw);
    return (*mm >= a->params->mon.pos_min_mm && *mm <= a->params->mon.pos_max_mm) ? 1 : 0;
}

static uint32_t do_reference(const ecu_proto_app_t *a, const ecu_can_frame_t *f)
{
    struct assg_can_reference_t m;
    assg_real_t level = ASSG_R(0.0);
    (void)assg_can_reference_unpack(&m, f->data, f->len);
    if (m.shape >= ECU_REF_MODE_COUNT) {
        return refused(a, ASSG_CAN_DIAGNOSTICS_REJECT_SOURCE_REFERENCE_CHOICE, ECU_REJ_RANGE, 0xFFFFu,
                       ECU_PROTO_REJ_RANGE);
    }
    if (m.has_level && !pos_ok(a, m.level, &level)) {
        return refused(a, ASSG_CAN_DIAGNOSTICS_REJECT_SOURCE_REFERENCE_CHOICE, ECU_REJ_WINDOW, 0xFFFFu,
                       ECU_PROTO_REJ_RANGE);
    }
    if (a->act->set_reference(a->app, m.shape, m.has_level ? &level : NULL) != ECU_OK) {
        return refused(a, ASSG_CAN_DIAGNOSTICS_REJECT_SOURCE_REFERENCE_CHOICE, a->act->reject_reason(a->app),
                       0xFFFFu, ECU_PROTO_REJ_RANGE);
    }
    return ECU_PROTO_ACCEPTED;
}

static uint32_t do_setpoint(const ecu_proto_app_t *a, const ecu_can_frame_t *f)
{
    struct assg_can_setpoint_t m;
    assg_real_t mm = ASSG_R(0.0);
    int st;
    (void)assg_can_setpoint_unpack(&m, f->data, f->len);
    if (!pos_ok(a, m.position, &mm)) {
        return refused(a, ASSG_CAN_DIAGNOSTICS_REJECT_SOURCE_SETPOINT_CHOICE, ECU_REJ_WINDOW, 0xFFFFu,
                       ECU_PROTO_REJ_RANGE);
    }
    st = a->act->stream_setpoint(a->app, mm);
    if (st != ECU_OK) {
        return refused(a, ASSG_CAN_DIAGNOSTICS_REJECT_SOURCE_SETPOINT_CHOICE, a->act->reject_reason(a->app), 0xFFFFu,
                       (st == ECU_ERR_STATE) ? ECU_PROTO_REJ_STATE : ECU_PROTO_REJ_RANGE);
    }
    return ECU_PROTO_ACCEPTED;
}

/* ParamRequest: the verdict, and the Result of the response */
static uint32_t do_param(const ecu_proto_app_t *a, const ecu_can_frame_t *f)
{
    struct assg_can_param_request_t m;
    const ecu_param_desc_t *d = NULL;
    uint32_t verdict = ECU_PROTO_ACCEPTED, result = ASSG_CAN_PARAM_RESPONSE_RESULT_OK_CHOICE;
    (void)assg_can_param_request_unpack(&m, f->data, f->len);
    if (m.op > ASSG_CAN_PARAM_REQUEST_OP_WRITE_CHOICE) {
        verdict = ECU_PROTO_REJ_RANGE;
        result = ASSG_CAN_PARAM_RESPONSE_RESULT_RANGE_CHOICE;
    } else if (ecu_param_desc(m.param_id, &d) != ECU_OK) {
        verdict = ECU_PROTO_REJ_RANGE;
        result = ASSG_CAN_PARAM_RESPONSE_RESULT_UNKNOWN_ID_CHOICE;
    } else if (m.op == ASSG_CAN_PARAM_REQUEST_OP_WRITE_CHOICE) {
        const uint32_t want_kind =
            (d->type == ECU_PT_U32) ? ASSG_CAN_PARAM_REQUEST_KIND_U32_CHOICE : ASSG_CAN_PARAM_REQUEST_KIND_REAL_CHOICE;
        ecu_pval_t v;
        int st = ECU_OK;
        uint32_t bits;
        memcpy(&bits, &m.value_real, sizeof bits);
        if (m.kind != want_kind) {
            verdict = ECU_PROTO_REJ_RANGE;
            result = ASSG_CAN_PARAM_RESPONSE_RESULT_KIND_CHOICE;
        } else {
            memset(&v, 0, sizeof v);
            if (d->type == ECU_PT_U32) {
                v.u = m.value_u32;
            } else if (d->type == ECU_PT_COEF) {
                st = ecu_proto_f32_to_coef(bits, &v.c);
            } else {
                st = ecu_proto_f32_to_real(bits, &v.r);
            }
            if (st == ECU_OK) {
                st = a->act->param_write(a->app, m.param_id, v);
            }
            switch (st) {
            case ECU_OK:
                break;
            case ECU_ERR_STATE:
                verdict = ECU_PROTO_REJ_STATE;
                result = ASSG_CAN_PARAM_RESPONSE_RESULT_STATE_CHOICE;
                break;
            case ECU_ERR_REJECTED: {
                const uint32_t why = a->act->reject_reason(a->app);
                verdict = ECU_PROTO_REJ_RANGE;
                result = (why == ECU_REJ_WINDOW || why == ECU_REJ_POSITION) ? ASSG_CAN_PARAM_RESPONSE_RESULT_ENVELOPE_CHOICE
                         : (why == ECU_REJ_INFEASIBLE) ? ASSG_CAN_PARAM_RESPONSE_RESULT_INFEASIBLE_CHOICE
                                                       : ASSG_CAN_PARAM_RESPONSE_RESULT_REJECTED_CHOICE;
                break;
            }
            default:
                verdict = ECU_PROTO_REJ_RANGE;
                result = ASSG_CAN_PARAM_RESPONSE_RESULT_RANGE_CHOICE;
                break;
            }
            /* a write of the CAN page re-configures this layer: ecu_app_param_write calls ecu_proto_config */
        }
    }
    if (m.op == ASSG_CAN_PARAM_REQUEST_OP_WRITE_CHOICE && result != ASSG_CAN_PARAM_RESPONSE_RESULT_OK_CHOICE) {
        const uint32_t why = (result == ASSG_CAN_PARAM_RESPONSE_RESULT_STATE_CHOICE) ? ECU_REJ_STATE
                             : (result == ASSG_CAN_PARAM_RESPONSE_RESULT_ENVELOPE_CHOICE ||
                                result == ASSG_CAN_PARAM_RESPONSE_RESULT_INFEASIBLE_CHOICE ||
                                result == ASSG_CAN_PARAM_RESPONSE_RESULT_REJECTED_CHOICE)
                                 ? a->act->reject_reason(a->app)
                                 : ECU_REJ_RANGE;
        (void)refused(a, ASSG_CAN_DIAGNOSTICS_REJECT_SOURCE_PARAM_REQUEST_CHOICE, why, m.param_id, verdict);
    }
    send_param_response(a, &m, result);
    return verdict;
}

static uint32_t judge(const ecu_proto_app_t *a, const ecu_can_frame_t *f)
{
    ecu_proto_t *p = a->proto;
    uint32_t len = 0u, msg, e2e = ECU_E2E_OK, verdict;
    uint8_t counter;
    msg = msg_of(p, f->id & 0x7FFu, &len);
    if (msg == 0u || (f->ext && f->id > 0x7FFu)) {
        return ECU_PROTO_FOREIGN; /* another node's or message's identifier */
    }
    if (f->ext || f->rtr) {
        return ECU_PROTO_REJ_FORMAT;
    }
    if (f->len != len) {
        return ECU_PROTO_REJ_LENGTH;
    }
    if (ecu_e2e_crc(f->id, f->data, len) != f->data[0]) {
        return ECU_PROTO_REJ_CRC;
    }
    counter = (uint8_t)(f->data[1] & 0x0Fu);
    (void)ecu_e2e_rx_check(&p->e2e, counter, &e2e);
    if (e2e != ECU_E2E_OK) {
        if (e2e != ECU_E2E_INVALID) {
            (void)ecu_e2e_rx_reject(&p->e2e, counter);
        }
        return ECU_PROTO_REJ_COUNTER;
    }
    if (msg == ID_COMMAND) {
        verdict = do_command(a, f);
    } else if (msg == ID_REFERENCE) {
        verdict = do_reference(a, f);
    } else if (msg == ID_SETPOINT) {
        verdict = do_setpoint(a, f);
    } else {
        verdict = do_param(a, f);
    }
    if (verdict == ECU_PROTO_ACCEPTED) {
        (void)ecu_e2e_rx_accept(&p->e2e, counter);
        p->silent_us = 0u;
        p->master_seen = 1u;
    }
    return verdict;
}

int ecu_proto_rx(const ecu_proto_app_t *app, const ecu_can_frame_t *f, uint32_t *verdict)
{
    uint32_t v;
    if (!view_ok(app) || f == NULL) {
        return ECU_ERR_NULL;
    }
    if (f->len > 8u) {
        v = ECU_PROTO_REJ_LENGTH;
    } else {
        v = judge(app, f);
        if (v == ECU_PROTO_FOREIGN && app->other_rx != NULL && app->other_rx(app, f) != 0) {
            if (verdict != NULL) {
                *verdict = v; /* another layer's frame (XCP): counted there */
            }
            return ECU_OK;
        }
    }
    app->proto->diag.rx[v]++;
    if (verdict != NULL) {
        *verdict = v;
    }
    return ECU_OK;
}

int ecu_proto_poll(const ecu_proto_app_t *app)
{
    uint32_t i;
    const ecu_hal_t *h;
    if (!view_ok(app)) {
        return ECU_ERR_NULL;
    }
    h = app->hal;
    if (h == NULL || h->can_recv == NULL) {
        return ECU_OK;
    }
    for (i = 0; i < ECU_PROTO_RX_PER_TICK; i++) {
        ecu_can_frame_t f;
        memset(&f, 0, sizeof f);
        if (h->can_recv(h->ctx, &f) != ECU_HAL_OK) {
            return ECU_OK; /* empty, or a receive error: the next tick tries again */
        }
        (void)ecu_proto_rx(app, &f, NULL);
    }
    app->proto->diag.rx_overflow++;
    return ECU_OK;
}

int ecu_proto_supervise(const ecu_proto_app_t *app, uint32_t *expired)
{
    ecu_proto_t *p;
    if (!view_ok(app) || expired == NULL) {
        return ECU_ERR_NULL;
    }
    p = app->proto;
    *expired = 0u;
    if (app->hal == NULL || app->hal->can_recv == NULL) {
        return ECU_OK;
    }
    if (p->silent_us <= 0xFFFFFFFFu - p->period_us) {
        p->silent_us += p->period_us;
    }
    if (p->e2e.synced && p->silent_us >= p->resync_us) {
        (void)ecu_e2e_rx_reset(&p->e2e); /* a new master session starts from its first frame */
        p->diag.resyncs++;
    }
    if (app->mode == ECU_MODE_RUN && p->timeout_us != 0u && p->silent_us >= p->timeout_us) {
        p->diag.master_timeouts++;
        *expired = 1u;
    }
    return ECU_OK;
}
