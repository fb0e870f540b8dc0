/*
 * The ECU application (ecu_app.h): control task, mode state machine, inbox,
 * parameters and diagnostics.
 */
#include "ecu_app.h"

#include <stddef.h>
#include <string.h>

#include "ecu_num.h"

#define ECU_APP_MAGIC_HEAD 0xEC0A5501u
#define ECU_APP_MAGIC_TAIL 0x1055A0CEu

/* ---- names ------------------------------------------------------------------ */
const char *ecu_mode_str(uint32_t mode)
{
    switch (mode) {
    case ECU_MODE_INIT:
        return "INIT";
    case ECU_MODE_IDLE:
        return "IDLE";
    case ECU_MODE_RUN:
        return "RUN";
    case ECU_MODE_FAULT:
        return "FAULT";
    default:
        return "?";
    }
}

const char *ecu_status_str(int status)
{
    switch (status) {
    case ECU_OK:
        return "ok";
    case ECU_ERR_NULL:
        return "null pointer";
    case ECU_ERR_ARG:
        return "bad argument";
    case ECU_ERR_RANGE:
        return "out of range";
    case ECU_ERR_REJECTED:
        return "rejected";
    case ECU_ERR_STATE:
        return "wrong state";
    case ECU_ERR_HAL:
        return "hal error";
    case ECU_ERR_NV:
        return "nv store error";
    default:
        return "?";
    }
}

const char *ecu_fault_str(unsigned fault)
{
    switch (fault) {
    case ECU_FAULT_NONE:
        return "none";
    case ECU_FAULT_SENSOR_READ:
        return "sensor read";
    case ECU_FAULT_SENSOR_NONFINITE:
        return "sensor non-finite";
    case ECU_FAULT_SENSOR_RANGE:
        return "sensor range";
    case ECU_FAULT_SENSOR_RATE:
        return "sensor rate";
    case ECU_FAULT_SENSOR_STUCK:
        return "sensor stuck";
    case ECU_FAULT_FOLLOWING:
        return "following error";
    case ECU_FAULT_CONTROLLER:
        return "controller";
    case ECU_FAULT_WATCHDOG_RESET:
        return "watchdog reset";
    case ECU_FAULT_MASTER_TIMEOUT:
        return "master timeout";
    case ECU_FAULT_COMMAND_INVALID:
        return "command invalid";
    case ECU_FAULT_CRASH_RESET:
        return "crash reset";
    case ECU_FAULT_STACK_OVERFLOW:
        return "stack overflow";
    case ECU_FAULT_CLOCK:
        return "clock";
    case ECU_FAULT_SOFTWARE_RESET:
        return "software reset";
    case ECU_FAULT_OTHER_RESET:
        return "other reset";
    case ECU_FAULT_OVERRUN:
        return "task overrun";
    case ECU_FAULT_ACTUATOR:
        return "actuator";
    case ECU_FAULT_TIME:
        return "time base";
    case ECU_FAULT_INTERNAL:
        return "internal";
    default:
        return "?";
    }
}

/* ---- helpers -------------------------------------------------------------- */
static int app_ok(const ecu_app_t *a)
{
    return (a->magic_head == ECU_APP_MAGIC_HEAD && a->magic_tail == ECU_APP_MAGIC_TAIL) ? 1 : 0;
}

static const ecu_p_loop_t *active_loop(const ecu_app_t *a)
{
    return ecu_params_ctl_loop(&a->params);
}

/* the output check: x finite and within +-lim */
static int command_within(assg_real_t x, assg_real_t lim)
{
    return (assg_is_finite(x) && x >= ecu_neg(lim) && x <= lim) ? 1 : 0;
}

/* per-tick steps of the ramps (rpm/ms * period/1000) */
static void update_ramps(ecu_app_t *a)
{
    a->idle_step = ecu_real_scale(a->params.task.idle_ramp_rpm_per_ms, a->period_us, 1000u);
    a->fault_step = ecu_real_scale(a->params.task.fault_ramp_rpm_per_ms, a->period_us, 1000u);
    a->bump_step = ecu_real_scale(a->params.task.bumpless_rpm_per_ms, a->period_us, 1000u);
}

static void set_mode(ecu_app_t *a, uint32_t mode)
{
    if (a->mode != mode) {
        a->mode = mode;
        a->diag.transitions++;
    }
}

static void enter_fault(ecu_app_t *a, uint32_t fault)
{
    if (a->mode == ECU_MODE_FAULT) {
        a->diag.faults_ignored++;
        return;
    }
    a->fault = fault;
    a->diag.faults++;
    a->diag.last_fault = (uint16_t)fault;
    a->diag.fault_tick = a->diag.ticks;
    set_mode(a, ECU_MODE_FAULT);
}

/* the page of the selected controller */
static uint32_t controller_page(uint32_t kind)
{
    switch (kind) {
    case ECU_CTL_PID:
        return ECU_PAGE_PID;
    case ECU_CTL_FPID:
        return ECU_PAGE_FPID;
    case ECU_CTL_SMCPID:
        return ECU_PAGE_SMCPID;
    default:
        return ECU_PAGE_ASSG;
    }
}

/* ---- init ------------------------------------------------------------------- */
/* the fault a start after reset cause c latches (every cause but a power-on) */
static uint32_t reset_fault(ecu_reset_cause_t c)
{
    switch (c) {
    case ECU_RESET_WATCHDOG:
        return ECU_FAULT_WATCHDOG_RESET;
    case ECU_RESET_SOFTWARE:
        return ECU_FAULT_SOFTWARE_RESET;
    case ECU_RESET_FAULT:
        return ECU_FAULT_CRASH_RESET;
    case ECU_RESET_STACK:
        return ECU_FAULT_STACK_OVERFLOW;
    case ECU_RESET_CLOCK:
        return ECU_FAULT_CLOCK;
    default:
        return ECU_FAULT_OTHER_RESET;
    }
}

/* A HAL with CAN on an internal-oscillator clock: outside CAN's tolerance, the port keeps
 * the node off the bus (docs/porting.md) and the application latches FAULT ECU_FAULT_CLOCK. */
static void clock_check(ecu_app_t *app)
{
    const ecu_hal_t *h = app->hal;
    ecu_clock_state_t ck;
    if (h->can_send == NULL || h->clock_state == NULL || h->clock_state(h->ctx, &ck) != ECU_HAL_OK) {
        return;
    }
    if (ck.source == (uint8_t)ECU_CLOCK_FALLBACK_FULL || ck.source == (uint8_t)ECU_CLOCK_FALLBACK_SLOW) {
        enter_fault(app, ECU_FAULT_CLOCK);
    }
}

static int hal_complete(const ecu_hal_t *h)
{
    return (h->time_us != NULL && h->pos_read != NULL && h->motor_set != NULL && h->wdg_feed != NULL &&
            h->reset_cause != NULL && h->nv_read != NULL && h->nv_write != NULL && h->status_out != NULL)
               ? 1
               : 0;
}

/* the controller pages' check of the parameter module: the library's init on the scratch instance */
static ecu_params_check_t ctl_check(ecu_app_t *app)
{
    ecu_params_check_t c;
    c.check = ecu_ctl_check;
    c.work = &app->scratch;
    return c;
}

int ecu_app_init(ecu_app_t *app, const ecu_hal_t *hal)
{
    ecu_reset_cause_t cause = ECU_RESET_POWER_ON;
    ecu_params_check_t chk;
    if (app == NULL || hal == NULL) {
        return ECU_ERR_NULL;
    }
    memset(app, 0, sizeof *app);
    if (!hal_complete(hal)) {
        return ECU_ERR_NULL;
    }
    app->hal = hal;
    chk = ctl_check(app);
    /* a store that is too small gives the defaults everywhere: still a valid set */
    (void)ecu_params_load(&app->params, hal, &chk, app->nv_buf, (uint32_t)sizeof app->nv_buf, &app->diag.nv_load);
    if (ecu_params_validate(&app->params, &chk, NULL) != ECU_OK) {
        return ECU_ERR_REJECTED; /* not reachable with valid compiled-in defaults */
    }
    app->period_us = app->params.task.period_us;
    update_ramps(app);
    if (ecu_ctl_init(&app->ctl, app->params.task.controller, &app->params) != ECU_OK ||
        ecu_ref_init(&app->ref, app->period_us, ASSG_R(0.0)) != ECU_OK ||
        ecu_monitor_config(&app->mon, &app->params.mon, app->period_us) != ECU_OK ||
        ecu_proto_init(&app->proto, &app->params.can, app->period_us) != ECU_OK ||
        ecu_xcp_init(&app->xcp, app->params.can.node_id) != ECU_OK) {
        return ECU_ERR_REJECTED;
    }
    /* the stream's differentiator only for a controller that reads r', r'' (it costs its update every tick) */
    (void)ecu_ref_use_derivatives(&app->ref, ecu_ctl_uses_derivatives(app->ctl.kind));
    (void)ecu_bumpless_clear(&app->bump);
    app->mode = ECU_MODE_INIT;
    app->fault = ECU_FAULT_NONE;
    app->u_out = ASSG_R(0.0);
    app->magic_head = ECU_APP_MAGIC_HEAD;
    app->magic_tail = ECU_APP_MAGIC_TAIL;
    /* the motor is at 0 from reset (the HAL's contract, docs/porting.md): a Save may run at once */
    app->zero_us = ECU_SAVE_HOLD_US;
    /* every start but a power-on is latched as a fault until the master resets it */
    if (hal->reset_cause(hal->ctx, &cause) != ECU_HAL_OK) {
        app->diag.reset_cause = ECU_DIAG_RESET_UNKNOWN;
        enter_fault(app, ECU_FAULT_OTHER_RESET); /* the HAL cannot tell: not known to be a power-on */
    } else {
        app->diag.reset_cause = (uint32_t)cause;
        if (cause != ECU_RESET_POWER_ON) {
            enter_fault(app, reset_fault(cause));
        }
    }
    clock_check(app);
    return ECU_OK;
}

/* Record why a frame or call was refused (Diagnostics page 8) and return st. */
static int refuse(ecu_app_t *a, int st, uint32_t reason)
{
    a->diag.rej_reason = reason;
    if (a->diag.rejections < UINT32_MAX) {
        a->diag.rejections++;
    }
    return st;
}

/* A commanded level (HOLD, STEP, RAMP level, set-point): finite, inside the stroke and
 * inside the reference window (the sensor window and the running controller's range). */
static int level_ok(const ecu_app_t *a, assg_real_t level)
{
    assg_real_t lo = ASSG_R(0.0), hi = ASSG_R(0.0);
    (void)ecu_params_ref_window(&a->params, &lo, &hi);
    return (ecu_ref_level_ok(level) && level >= lo && level <= hi) ? 1 : 0;
}

/* In RUN: the piston, the reference and the running shape's envelope stay inside the
 * reference window of the parameter set in effect (a write that moves the running
 * controller's range over them would fault the loop at once). */
static int run_fits(const ecu_app_t *a)
{
    assg_real_t lo = ASSG_R(0.0), hi = ASSG_R(0.0);
    (void)ecu_params_ref_window(&a->params, &lo, &hi);
    return (a->y >= lo && a->y <= hi && a->r >= lo && a->r <= hi && a->ref.env_lo >= lo && a->ref.env_hi <= hi) ? 1
                                                                                                                   : 0;
}

/* ---- inbox ------------------------------------------------------------------- */
int ecu_app_request(ecu_app_t *app, uint32_t req)
{
    if (app == NULL) {
        return ECU_ERR_NULL;
    }
    if (!app_ok(app)) {
        return ECU_ERR_STATE;
    }
    if ((req & ~ECU_REQ_ALL) != 0u || req == 0u) {
        return ECU_ERR_ARG;
    }
    app->inbox.req |= req;
    return ECU_OK;
}

int ecu_app_set_reference(ecu_app_t *app, uint32_t mode, const assg_real_t *level)
{
    if (app == NULL) {
        return ECU_ERR_NULL;
    }
    if (!app_ok(app)) {
        return ECU_ERR_STATE;
    }
    if (mode >= (uint32_t)ECU_REF_MODE_COUNT) {
        return ECU_ERR_ARG;
    }
    if (level != NULL && !level_ok(app, *level)) {
        return refuse(app, ECU_ERR_RANGE, ECU_REJ_WINDOW);
    }
    app->inbox.ref_pending = 1u;
    app->inbox.ref_mode = mode;
    app->inbox.ref_has_level = (level != NULL) ? 1u : 0u;
    app->inbox.ref_level = (level != NULL) ? *level : ASSG_R(0.0);
    return ECU_OK;
}

int ecu_app_stream_setpoint(ecu_app_t *app, assg_real_t setpoint_mm)
{
    if (app == NULL) {
        return ECU_ERR_NULL;
    }
    if (!app_ok(app)) {
        return ECU_ERR_STATE;
    }
    if (!level_ok(app, setpoint_mm)) {
        return refuse(app, ECU_ERR_RANGE, ECU_REJ_WINDOW);
    }
    /* only a running stream takes set-points (one kept for later would move the actuator
     * when nobody expects it): in RUN with STREAM running or about to start */
    if (!(app->mode == ECU_MODE_RUN &&
          (app->inbox.ref_pending ? app->inbox.ref_mode : app->ref.mode) == (uint32_t)ECU_REF_STREAM)) {
        return refuse(app, ECU_ERR_STATE, ECU_REJ_STATE);
    }
    app->inbox.stream.setpoint_mm = setpoint_mm;
    app->inbox.stream.seq++;
    app->diag.setpoints++;
    return ECU_OK;
}

/* ---- parameters --------------------------------------------------------------- */
int ecu_app_param_write(ecu_app_t *app, uint32_t id, ecu_pval_t v)
{
    const ecu_param_desc_t *d;
    uint32_t old_kind;
    if (app == NULL) {
        return ECU_ERR_NULL;
    }
    if (!app_ok(app)) {
        return ECU_ERR_STATE;
    }
    if (ecu_param_desc(id, &d) != ECU_OK) {
        return ECU_ERR_ARG;
    }
    if (d->page == ECU_PAGE_TASK && d->offset == (uint16_t)offsetof(ecu_page_task_t, period_us) &&
        app->mode == ECU_MODE_RUN) {
        app->diag.param_rejects++;
        return refuse(app, ECU_ERR_STATE, ECU_REJ_STATE);
    }
    old_kind = app->params.task.controller;
    {
        const ecu_params_check_t chk = ctl_check(app);
        ecu_pval_t was;
        int st;
        (void)ecu_params_get(&app->params, id, &was);
        st = ecu_params_write(&app->params, &app->shadow, &chk, id, v);
        if (st != ECU_OK) {
            app->diag.param_rejects++;
            return refuse(app, st, (st == ECU_ERR_REJECTED) ? ecu_params_reason(&app->shadow, &chk) : ECU_REJ_RANGE);
        }
        if (app->mode == ECU_MODE_RUN && !run_fits(app)) {
            (void)ecu_params_write(&app->params, &app->shadow, &chk, id, was); /* the old set: valid */
            app->diag.param_rejects++;
            return refuse(app, ECU_ERR_REJECTED, ECU_REJ_POSITION);
        }
    }
    app->diag.param_writes++;
    if (app->params.task.period_us != app->period_us) {
        /* not in RUN (checked above): everything follows the new period */
        app->period_us = app->params.task.period_us;
        (void)ecu_monitor_config(&app->mon, &app->params.mon, app->period_us);
        (void)ecu_ref_init(&app->ref, app->period_us, app->y);
        app->have_t_last = 0u;
        app->ctl_dirty = 1u;
        (void)ecu_proto_config(&app->proto, &app->params.can, app->period_us);
    }
    if (d->page == ECU_PAGE_CAN) {
        (void)ecu_proto_config(&app->proto, &app->params.can, app->period_us);
    }
    if (d->page == ECU_PAGE_MON) {
        ecu_monitor_t keep = app->mon;
        (void)ecu_monitor_config(&app->mon, &app->params.mon, app->period_us);
        app->mon.y_prev = keep.y_prev;
        app->mon.have_prev = keep.have_prev;
        app->mon.stuck_ticks = keep.stuck_ticks;
        app->mon.follow_ticks = keep.follow_ticks;
    }
    update_ramps(app);
    if (app->params.task.controller != old_kind || d->page == controller_page(app->params.task.controller)) {
        app->ctl_dirty = 1u;
    }
    return ECU_OK;
}

int ecu_app_param_write_name(ecu_app_t *app, const char *name, ecu_pval_t v)
{
    uint32_t id;
    if (app == NULL || name == NULL) {
        return ECU_ERR_NULL;
    }
    if (ecu_param_find(name, &id) != ECU_OK) {
        return ECU_ERR_ARG;
    }
    return ecu_app_param_write(app, id, v);
}

int ecu_app_param_read(const ecu_app_t *app, uint32_t id, ecu_pval_t *v)
{
    if (app == NULL || v == NULL) {
        return ECU_ERR_NULL;
    }
    if (!app_ok(app)) {
        return ECU_ERR_STATE;
    }
    return ecu_params_get(&app->params, id, v);
}

int ecu_app_select_controller(ecu_app_t *app, uint32_t kind)
{
    ecu_pval_t v;
    if (app == NULL) {
        return ECU_ERR_NULL;
    }
    if (kind >= (uint32_t)ECU_CTL_COUNT) {
        return ECU_ERR_ARG;
    }
    v.u = kind;
    return ecu_app_param_write(app, ECU_PID_TASK_CONTROLLER, v);
}

/* ---- queries ---------------------------------------------------------------------- */
int ecu_app_get_status(const ecu_app_t *app, ecu_app_status_t *st)
{
    if (app == NULL || st == NULL) {
        return ECU_ERR_NULL;
    }
    if (!app_ok(app)) {
        return ECU_ERR_STATE;
    }
    st->mode = app->mode;
    st->fault = app->fault;
    st->controller = app->params.task.controller;
    st->ref_mode = app->ref.mode;
    st->y_valid = app->y_valid;
    st->y_mm = app->y;
    st->r_mm = app->r;
    st->u_ctl_rpm = app->u_ctl;
    st->u_rpm = app->u_out;
    st->tick = app->diag.ticks;
    return ECU_OK;
}

int ecu_app_get_diag(const ecu_app_t *app, ecu_diag_t *d)
{
    if (app == NULL || d == NULL) {
        return ECU_ERR_NULL;
    }
    if (!app_ok(app)) {
        return ECU_ERR_STATE;
    }
    *d = app->diag;
    return ECU_OK;
}

int ecu_app_can_node(ecu_app_t *app, uint32_t node)
{
    ecu_pval_t v;
    int st;
    if (app == NULL) {
        return ECU_ERR_NULL;
    }
    if (!app_ok(app)) {
        return ECU_ERR_STATE;
    }
    if (app->diag.ticks != 0u) {
        return ECU_ERR_STATE; /* the node id is latched when the protocol layer starts */
    }
    v.u = node;
    st = ecu_app_param_write(app, ECU_PID_CAN_NODE_ID, v);
    if (st != ECU_OK) {
        return st;
    }
    {
        const uint32_t cal_on = app->xcp.cal_on;
        if (ecu_xcp_init(&app->xcp, node) != ECU_OK) {
            return ECU_ERR_RANGE; /* unreachable: the write above checked the node id */
        }
        (void)ecu_xcp_calibration(&app->xcp, cal_on);
    }
    return ecu_proto_init(&app->proto, &app->params.can, app->period_us);
}

int ecu_app_xcp_calibration(ecu_app_t *app, uint32_t on)
{
    if (app == NULL) {
        return ECU_ERR_NULL;
    }
    if (!app_ok(app)) {
        return ECU_ERR_STATE;
    }
    return ecu_xcp_calibration(&app->xcp, on);
}

int ecu_app_get_xcp_diag(const ecu_app_t *app, ecu_xcp_diag_t *d)
{
    if (app == NULL || d == NULL) {
        return ECU_ERR_NULL;
    }
    if (!app_ok(app)) {
        return ECU_ERR_STATE;
    }
    *d = app->xcp.diag;
    return ECU_OK;
}

int ecu_app_get_proto_diag(const ecu_app_t *app, ecu_proto_diag_t *d)
{
    if (app == NULL || d == NULL) {
        return ECU_ERR_NULL;
    }
    *d = app->proto.diag;
    return ECU_OK;
}

int ecu_app_period_us(const ecu_app_t *app, uint32_t *period_us)
{
    if (app == NULL || period_us == NULL) {
        return ECU_ERR_NULL;
    }
    if (!app_ok(app)) {
        return ECU_ERR_STATE;
    }
    *period_us = app->period_us;
    return ECU_OK;
}

/* ---- the protocol layer's view of the application (ecu_proto.h) ------------------- */
/* The state of this tick and the functions the master's frames may call: the protocol
 * does not include this module's header, so the two do not depend on each other. */
static uint32_t reject_reason(const ecu_app_t *app)
{
    return app->diag.rej_reason;
}

static const ecu_proto_actions_t proto_actions = {
    ecu_app_request,         ecu_app_select_controller, ecu_app_set_reference, ecu_app_stream_setpoint,
    ecu_app_param_write,     ecu_app_param_read,        reject_reason,
};

/* The frames on the XCP slave's identifier (ecu_xcp.h): the protocol layer offers it every frame
 * that is not its own; with the same view of this tick */
static int xcp_rx(const ecu_proto_app_t *v, const ecu_can_frame_t *f)
{
    uint32_t taken = 0u;
    (void)ecu_xcp_rx(&v->app->xcp, v, f, &taken);
    return (taken != 0u) ? 1 : 0;
}

static void proto_view(ecu_app_t *app, ecu_proto_app_t *v)
{
    v->app = app;
    v->hal = app->hal;
    v->proto = &app->proto;
    v->params = &app->params;
    v->ctl_info = &app->ctl_info;
    v->mode = app->mode;
    v->fault = app->fault;
    v->ref_mode = app->ref.mode;
    v->y_valid = app->y_valid;
    v->ticks = app->diag.ticks;
    v->overruns = app->diag.overruns;
    v->r = app->r;
    v->y = app->y;
    v->u_out = app->u_out;
    v->ref_limited = (app->mode == ECU_MODE_RUN) ? app->ref.limited : 0u;
    v->ref_limited_ticks = app->ref.limited_ticks;
    v->ref_shape_limited = app->ref.shape_limited_ticks;
    v->ref_worst = app->ref.shape_worst;
    v->nv_load = &app->diag.nv_load;
    v->nv_save = &app->diag.nv_save;
    v->reset_cause = app->diag.reset_cause;
    v->act = &proto_actions;
    v->other_rx = xcp_rx;
}

int ecu_app_can_rx(ecu_app_t *app, const ecu_can_frame_t *f, uint32_t *verdict)
{
    ecu_proto_app_t v;
    if (app == NULL || f == NULL) {
        return ECU_ERR_NULL;
    }
    proto_view(app, &v);
    return ecu_proto_rx(&v, f, verdict);
}

/* ---- the control task ------------------------------------------------------------ */

/* Requests that do not need this tick's sample: RESET, DISABLE, SAVE. */
static void early_requests(ecu_app_t *a, uint32_t req)
{
    if ((req & ECU_REQ_RESET) != 0u) {
        if (a->mode == ECU_MODE_FAULT) {
            a->fault = ECU_FAULT_NONE;
            a->init_valid = 0u;
            a->diag.resets++;
            (void)ecu_monitor_reset(&a->mon);
            set_mode(a, ECU_MODE_INIT);
        } else {
            a->diag.req_rejected++;
        }
    }
    if ((req & ECU_REQ_DISABLE) != 0u) {
        if (a->mode == ECU_MODE_RUN) {
            set_mode(a, ECU_MODE_IDLE);
        } else {
            a->diag.req_rejected++;
        }
    }
    if ((req & ECU_REQ_SAVE) != 0u) {
        if (a->mode == ECU_MODE_RUN) {
            a->diag.req_rejected++; /* a flash write would stall the loop */
        } else if (a->zero_us < ECU_SAVE_HOLD_US) {
            /* the motor may still turn (IDLE and FAULT ramp the command down): the Save waits
             * until the command written to the motor has been 0 for ECU_SAVE_HOLD_US */
            a->inbox.req |= ECU_REQ_SAVE;
        } else {
            (void)ecu_params_save(&a->params, a->hal, a->nv_buf, (uint32_t)sizeof a->nv_buf, &a->diag.nv_save);
            a->diag.nv_saves++;
        }
    }
}

/* (Re)configure the selected controller; in RUN the command is transferred bumplessly. */
static int reconfigure_controller(ecu_app_t *a)
{
    a->ctl_dirty = 0u;
    if (ecu_ctl_init(&a->ctl, a->params.task.controller, &a->params) != ECU_OK) {
        return -1; /* unreachable: the parameter set was validated with this very config */
    }
    (void)ecu_ref_use_derivatives(&a->ref, ecu_ctl_uses_derivatives(a->ctl.kind)); /* as at init */
    a->diag.ctl_switches++;
    a->run_first = 1u; /* the next RUN step transfers from the present command */
    return 0;
}

static void start_run(ecu_app_t *a)
{
    (void)ecu_ctl_reset(&a->ctl);
    (void)ecu_ref_track(&a->ref, a->y);
    if (a->inbox.ref_pending) {
        (void)ecu_ref_start(&a->ref, &a->params.ref, a->inbox.ref_mode,
                            a->inbox.ref_has_level ? &a->inbox.ref_level : NULL, &a->inbox.stream);
        a->inbox.ref_pending = 0u;
    } else {
        (void)ecu_ref_start(&a->ref, &a->params.ref, a->params.ref.mode, NULL, &a->inbox.stream);
    }
    a->mon.follow_ticks = 0u;
    a->run_first = 1u;
    set_mode(a, ECU_MODE_RUN);
}

/* One RUN step: reference, controller, following error, bumpless output. */
static void run_step(ecu_app_t *a)
{
    uint16_t f = ECU_FAULT_NONE;
    assg_real_t u;
    assg_real_t rd = ASSG_R(0.0), rdd = ASSG_R(0.0);
    assg_sat_t nsat = 0;
    const ecu_p_loop_t *loop = active_loop(a);
    if (a->inbox.ref_pending) {
        (void)ecu_ref_start(&a->ref, &a->params.ref, a->inbox.ref_mode,
                            a->inbox.ref_has_level ? &a->inbox.ref_level : NULL, &a->inbox.stream);
        a->inbox.ref_pending = 0u;
    }
    (void)ecu_ref_step(&a->ref, &a->inbox.stream, &a->r);
    if (ecu_ctl_uses_derivatives(a->ctl.kind)) {
        (void)ecu_ref_derivatives(&a->ref, &rd, &rdd); /* initialised by ecu_ref_start: cannot fail */
    }
    /* the internals only when this tick sends them (every can.telem_ctl_ms), not every step */
    if (ecu_ctl_step_info(&a->ctl, a->r, rd, rdd, a->y, &u,
                          ecu_proto_internals_due(&a->proto, a->hal) ? &a->ctl_info : NULL) != ECU_OK) {
        a->diag.ctl_errors++;
        enter_fault(a, ECU_FAULT_CONTROLLER);
        return;
    }
    if (!command_within(u, loop->u_max_rpm)) {
        /* the library's invariant broken (docs/controller.md): the command goes no further, the
         * last valid one ramps down in FAULT */
        a->diag.ctl_errors++;
        enter_fault(a, ECU_FAULT_COMMAND_INVALID);
        return;
    }
    a->u_ctl = u;
    if (ecu_ctl_saturations(&a->ctl, &nsat) == ECU_OK) {
        a->diag.ctl_saturations = nsat;
    }
    if (a->run_first) {
        (void)ecu_bumpless_transfer(&a->bump, a->u_out, u);
        a->run_first = 0u;
    }
    (void)ecu_bumpless_apply(&a->bump, u, a->bump_step, &u);
    a->u_out = assg_clamp(u, ecu_neg(loop->u_max_rpm), loop->u_max_rpm);
    (void)ecu_monitor_following(&a->mon, a->r, a->y, &f);
    if (f != ECU_FAULT_NONE) {
        enter_fault(a, f);
    }
}

/* Step 5 of the tick: the mode logic (INIT, IDLE, RUN, FAULT) with this tick's requests. */
static void mode_step(ecu_app_t *app, uint32_t req)
{
    const uint32_t mode_logic = app->mode;
    switch (mode_logic) {
    case ECU_MODE_INIT:
        app->init_valid = app->y_valid ? app->init_valid + 1u : 0u;
        app->u_out = ecu_real_approach(app->u_out, ASSG_R(0.0), app->idle_step);
        app->r = app->y;
        if ((req & ECU_REQ_ENABLE) != 0u) {
            app->diag.req_rejected++;
        }
        if (app->init_valid >= app->params.task.init_samples) {
            (void)ecu_ref_track(&app->ref, app->y);
            set_mode(app, ECU_MODE_IDLE);
        }
        break;
    case ECU_MODE_IDLE:
        if ((req & ECU_REQ_ENABLE) != 0u && app->y_valid && app->ctl.ready == 1u) {
            start_run(app); /* the first RUN command equals the present one (bumpless) */
            run_step(app);
            break;
        }
        if ((req & ECU_REQ_ENABLE) != 0u) {
            app->diag.req_rejected++;
        }
        app->u_out = ecu_real_approach(app->u_out, ASSG_R(0.0), app->idle_step);
        (void)ecu_ref_track(&app->ref, app->y);
        app->r = app->y;
        break;
    case ECU_MODE_RUN:
        if ((req & ECU_REQ_ENABLE) != 0u) {
            app->diag.req_rejected++;
        }
        run_step(app);
        break;
    case ECU_MODE_FAULT:
    default:
        if ((req & ECU_REQ_ENABLE) != 0u) {
            app->diag.req_rejected++;
        }
        app->u_out = ecu_real_approach(app->u_out, ASSG_R(0.0), app->fault_step);
        app->r = app->y;
        break;
    }
    if (app->mode == ECU_MODE_FAULT && mode_logic != ECU_MODE_FAULT) {
        /* a fault raised by the mode logic of this tick stops the command at once */
        app->u_out = ecu_real_approach(app->u_out, ASSG_R(0.0), app->fault_step);
    }
}

/* Step 7 of the tick: its execution time from t0, the overruns and their fault. */
static void exec_time_step(ecu_app_t *app, const ecu_hal_t *h, uint32_t t0)
{
    uint32_t t1 = 0u;
    if (h->time_us(h->ctx, &t1) == ECU_HAL_OK) {
        const uint32_t exec = t1 - t0;
        app->diag.exec_us_last = exec;
        if (exec > app->diag.exec_us_max) {
            app->diag.exec_us_max = exec;
        }
        if (exec > app->period_us) {
            app->diag.overruns++;
            app->diag.overrun_run++;
            if (app->params.mon.overrun_limit > 0u && app->diag.overrun_run >= app->params.mon.overrun_limit) {
                enter_fault(app, ECU_FAULT_OVERRUN);
            }
        } else {
            app->diag.overrun_run = 0u;
        }
    }
}

int ecu_app_tick(ecu_app_t *app)
{
    const ecu_hal_t *h;
    uint32_t t0 = 0u, req;
    uint16_t sensor_fault = ECU_FAULT_NONE;
    int hs, healthy, t0_ok;
    assg_real_t y = ASSG_R(0.0);
    if (app == NULL) {
        return ECU_ERR_NULL;
    }
    if (!app_ok(app) || app->hal == NULL) {
        /* the state cannot be trusted: stop the motor, let the watchdog bite */
        if (app->hal != NULL && app->hal->motor_set != NULL) {
            (void)app->hal->motor_set(app->hal->ctx, ASSG_R(0.0));
        }
        return ECU_ERR_STATE;
    }
    h = app->hal;
    app->diag.ticks++;

    /* 1. time base: start of the tick, late starts */
    t0_ok = (h->time_us(h->ctx, &t0) == ECU_HAL_OK) ? 1 : 0;
    if (!t0_ok) {
        enter_fault(app, ECU_FAULT_TIME);
    } else {
        if (app->have_t_last && (uint32_t)(t0 - app->t_last) > app->period_us + app->period_us / 2u) {
            app->diag.late_starts++;
        }
        app->t_last = t0;
        app->have_t_last = 1u;
    }

    /* 2. the master's frames (they leave requests for this tick), its supervision (a HAL
     *    without CAN: the layer is idle, and its view is not built) */
    if (h->can_recv != NULL) {
        uint32_t expired = 0u;
        ecu_proto_app_t v;
        proto_view(app, &v);
        (void)ecu_proto_poll(&v);
        (void)ecu_proto_supervise(&v, &expired);
        if (expired) {
            enter_fault(app, ECU_FAULT_MASTER_TIMEOUT);
        }
    }

    /* 3. requests that do not need the sample */
    req = app->inbox.req;
    app->inbox.req = 0u;
    early_requests(app, req);
    if (app->ctl_dirty) {
        (void)reconfigure_controller(app);
    }

    /* 4. sensor and its monitors (every mode) */
    hs = h->pos_read(h->ctx, &y);
    (void)ecu_monitor_sensor(&app->mon, hs, y, app->u_out, &sensor_fault);
    app->y_valid = (sensor_fault == ECU_FAULT_NONE) ? 1u : 0u;
    if (app->y_valid) {
        app->y = y;
    }
    if (sensor_fault != ECU_FAULT_NONE) {
        enter_fault(app, sensor_fault);
    }

    /* 5. the mode logic */
    mode_step(app, req);

    /* 6. actuator (behind the output check: nothing non-finite or beyond the largest limit a
     *    controller page accepts reaches the HAL), status, telemetry */
    if (!command_within(app->u_out, ASSG_R(ECU_U_MAX_RPM_LIMIT))) {
        app->u_out = ASSG_R(0.0);
        enter_fault(app, ECU_FAULT_COMMAND_INVALID);
    }
    if (h->motor_set(h->ctx, app->u_out) != ECU_HAL_OK) {
        enter_fault(app, ECU_FAULT_ACTUATOR);
        app->zero_us = 0u;
    } else if (app->u_out == ASSG_R(0.0)) {
        /* saturating at the hold time (zero_us never exceeds it) */
        app->zero_us = (app->period_us >= ECU_SAVE_HOLD_US - app->zero_us) ? ECU_SAVE_HOLD_US
                                                                           : app->zero_us + app->period_us;
    } else {
        app->zero_us = 0u;
    }
    if (h->status_out(h->ctx, (uint8_t)app->mode, (uint16_t)app->fault) != ECU_HAL_OK) {
        app->diag.hal_errors++;
    }
    app->diag.ref_limited = app->ref.limited_ticks;
    app->diag.stream_stale = app->ref.stale_events;
    if (h->can_send != NULL) {
        ecu_proto_app_t v;
        proto_view(app, &v);
        (void)ecu_proto_send(&v);
    }

    /* 7. execution time and overruns */
    if (t0_ok) {
        exec_time_step(app, h, t0);
    }

    /* 8. watchdog: fed only while the loop itself is healthy */
    healthy = (app_ok(app) && !(app->mode == ECU_MODE_FAULT && app->fault >= ECU_FAULT_LOOP_FIRST)) ? 1 : 0;
    if (healthy && h->wdg_feed(h->ctx) == ECU_HAL_OK) {
        app->diag.wdg_feeds++;
    } else {
        app->diag.wdg_withheld++;
    }
    return ECU_OK;
}
