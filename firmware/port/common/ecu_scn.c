/*
 * Scenario evaluation and the scenario driver (ecu_scn.h).  The formulas are
 * those of host_sim/sil/scenario.c, so the Linux port and the target images
 * drive the plant exactly as the SIL does.
 */
#include "ecu_scn.h"

#include <math.h>
#include <stddef.h>

#include "assg_can.h"

#define ECU_SCN_PI 3.14159265358979323846

double ecu_scn_traj(const ecu_scn_t *s, double t)
{
    switch (s->shape) {
    case ECU_SCN_SINE:
        return s->offset_m + s->amplitude_m * sin(2.0 * ECU_SCN_PI * s->frequency_hz * t + s->phase_rad);
    case ECU_SCN_MULTISINE: {
        double y = s->offset_m;
        int i;
        for (i = 0; i < s->n_sines; i++) {
            y += s->sine_amp_m[i] * sin(2.0 * ECU_SCN_PI * s->sine_freq_hz[i] * t);
        }
        return y;
    }
    case ECU_SCN_TRAPEZOID: {
        const double period = s->rise_s + s->hold_high_s + s->fall_s + s->hold_low_s;
        double tau;
        if (t < s->start_s) {
            return s->low_m;
        }
        tau = fmod(t - s->start_s, period);
        if (tau < s->rise_s) {
            return s->low_m + (s->high_m - s->low_m) * tau / s->rise_s;
        }
        tau -= s->rise_s;
        if (tau < s->hold_high_s) {
            return s->high_m;
        }
        tau -= s->hold_high_s;
        if (tau < s->fall_s) {
            return s->high_m - (s->high_m - s->low_m) * tau / s->fall_s;
        }
        return s->low_m;
    }
    case ECU_SCN_STEP:
        return (t < s->start_s) ? s->offset_m : s->step_to_m;
    case ECU_SCN_HOLD:
    default:
        return s->offset_m;
    }
}

double ecu_scn_load(const ecu_scn_t *s, double t)
{
    int i;
    if (s->n_load == 0) {
        return 0.0;
    }
    if (t <= s->load_t_s[0]) {
        return s->load_n[0];
    }
    for (i = 1; i < s->n_load; i++) {
        if (t < s->load_t_s[i]) {
            const double span = s->load_t_s[i] - s->load_t_s[i - 1];
            const double w = (span > 0.0) ? (t - s->load_t_s[i - 1]) / span : 1.0;
            return s->load_n[i - 1] + w * (s->load_n[i] - s->load_n[i - 1]);
        }
    }
    return s->load_n[s->n_load - 1];
}

double ecu_scn_dist(const ecu_scn_t *s, double t)
{
    double f = 0.0;
    int i;
    for (i = 0; i < s->n_pulses; i++) {
        if (t >= s->pulse_t_s[i] && t < s->pulse_t_s[i] + s->pulse_len_s[i]) {
            f += s->pulse_n[i];
        }
    }
    return f;
}

int ecu_scn_streamed(const ecu_scn_t *s)
{
    return (s->shape == ECU_SCN_STEP || s->shape == ECU_SCN_MULTISINE) ? 1 : 0;
}

assg_real_t ecu_scn_mm(double mm)
{
    assg_sat_t sat = 0;
    return assg_from_double(mm, &sat); /* saturating, round to nearest */
}

double ecu_scn_to_double(assg_real_t x)
{
    return assg_to_double(x);
}

int ecu_scn_driver_init(ecu_scn_driver_t *d, const ecu_scn_t *scn, uint32_t controller)
{
    if (d == NULL || scn == NULL) {
        return ECU_ERR_NULL;
    }
    d->scn = scn;
    d->controller = controller;
    d->configured = 0;
    d->enabled = 0;
    d->tick = 0u;
    d->run_tick = 0u;
    d->status = ECU_OK;
    d->passive = 0;
    d->was_running = 0;
    return ECU_OK;
}

int ecu_scn_driver_set_passive(ecu_scn_driver_t *d, int passive)
{
    if (d == NULL) {
        return ECU_ERR_NULL;
    }
    d->passive = passive ? 1 : 0;
    return ECU_OK;
}

static void note(ecu_scn_driver_t *d, int st)
{
    if (st != ECU_OK && d->status == ECU_OK) {
        d->status = st;
    }
}

/* Parameters by id: the images leave the names out (ECU_PARAM_NAMES=0); the
 * ids are the CAN protocol's (the ParamId table of firmware/can/assg.dbc). */
#define PID(NAME) ASSG_CAN_PARAM_REQUEST_PARAM_ID_##NAME##_CHOICE

static void write_r(ecu_scn_driver_t *d, ecu_app_t *app, uint32_t id, double mm)
{
    ecu_pval_t v;
    v.r = ecu_scn_mm(mm);
    note(d, ecu_app_param_write(app, id, v));
}

/* The reference page for the scenario's shape; returns the ECU mode to run. */
static uint32_t configure(ecu_scn_driver_t *d, ecu_app_t *app)
{
    const ecu_scn_t *s = d->scn;
    ecu_pval_t v;
    v.u = s->dt_us;
    note(d, ecu_app_param_write(app, PID(TASK_PERIOD_US), v));
    note(d, ecu_app_select_controller(app, d->controller));
    switch (s->shape) {
    case ECU_SCN_SINE:
        write_r(d, app, PID(REF_SINE_OFFSET_MM), s->offset_m * 1e3);
        write_r(d, app, PID(REF_SINE_AMPLITUDE_MM), s->amplitude_m * 1e3);
        write_r(d, app, PID(REF_SINE_FREQ_HZ), s->frequency_hz);
        write_r(d, app, PID(REF_SINE_PHASE_RAD), s->phase_rad);
        return ECU_REF_SINE;
    case ECU_SCN_TRAPEZOID:
        write_r(d, app, PID(REF_TRAP_LOW_MM), s->low_m * 1e3);
        write_r(d, app, PID(REF_TRAP_HIGH_MM), s->high_m * 1e3);
        write_r(d, app, PID(REF_TRAP_START_S), s->start_s);
        write_r(d, app, PID(REF_TRAP_RISE_S), s->rise_s);
        write_r(d, app, PID(REF_TRAP_HOLD_HIGH_S), s->hold_high_s);
        write_r(d, app, PID(REF_TRAP_FALL_S), s->fall_s);
        write_r(d, app, PID(REF_TRAP_HOLD_LOW_S), s->hold_low_s);
        return ECU_REF_TRAPEZOID;
    case ECU_SCN_HOLD:
        return ECU_REF_HOLD;
    default:
        return ECU_REF_STREAM;
    }
}

int ecu_scn_drive(ecu_scn_driver_t *d, ecu_app_t *app)
{
    ecu_app_status_t st;
    if (d == NULL || app == NULL) {
        return ECU_ERR_NULL;
    }
    if (ecu_app_get_status(app, &st) != ECU_OK) {
        return ECU_ERR_STATE;
    }
    if (d->passive) {
        if (!d->configured) {
            ecu_pval_t v;
            v.u = d->scn->dt_us; /* the virtual hardware's period: not a request of the master */
            note(d, ecu_app_param_write(app, PID(TASK_PERIOD_US), v));
            d->configured = 1;
        }
        return ECU_OK;
    }
    if (!d->configured) {
        const uint32_t mode = configure(d, app);
        if (d->scn->shape == ECU_SCN_HOLD) {
            const assg_real_t level = ecu_scn_mm(d->scn->offset_m * 1e3);
            note(d, ecu_app_set_reference(app, mode, &level));
        } else {
            note(d, ecu_app_set_reference(app, mode, NULL));
        }
        d->configured = 1;
    }
    if (!d->enabled && st.mode == ECU_MODE_IDLE) {
        note(d, ecu_app_request(app, ECU_REQ_ENABLE));
        d->enabled = 1;
        d->run_tick = d->tick;
    }
    if (d->enabled && ecu_scn_streamed(d->scn)) {
        note(d, ecu_app_stream_setpoint(app, ecu_scn_mm(ecu_scn_traj(d->scn, ecu_scn_time(d)) * 1e3)));
    }
    return ECU_OK;
}

void ecu_scn_observe(ecu_scn_driver_t *d, uint32_t mode)
{
    int running;
    if (d == NULL || !d->passive) {
        return;
    }
    running = (mode == (uint32_t)ECU_MODE_RUN);
    if (running && !d->was_running) {
        d->enabled = 1;          /* a run is (or was) in progress: scenario time counts */
        d->run_tick = d->tick;   /* this tick is scenario time 0 */
    }
    d->was_running = running;
}

double ecu_scn_time(const ecu_scn_driver_t *d)
{
    if (d == NULL || !d->enabled) {
        return 0.0;
    }
    return (double)(d->tick - d->run_tick) * (double)d->scn->dt_us * 1e-6;
}

int ecu_scn_done(const ecu_scn_driver_t *d)
{
    double n;
    if (d == NULL || (!d->enabled && !d->passive)) {
        return 0;
    }
    if (d->passive) {
        if (!(d->scn->duration_s > 0.0)) {
            return 0; /* runs until the port stops it */
        }
        n = floor(d->scn->duration_s / ((double)d->scn->dt_us * 1e-6) + 0.5);
        return ((double)d->tick >= n) ? 1 : 0; /* from the first tick */
    }
    n = floor(d->scn->duration_s / ((double)d->scn->dt_us * 1e-6) + 0.5);
    return ((double)(d->tick - d->run_tick) >= n) ? 1 : 0;
}

void ecu_scn_ticked(ecu_scn_driver_t *d)
{
    if (d != NULL) {
        d->tick++;
    }
}
