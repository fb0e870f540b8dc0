/*
 * Virtual hardware: plant and sensor behind the HAL (ecu_sim.h).
 */
#include "ecu_sim.h"

#include <math.h>
#include <stddef.h>
#include <string.h>

#define ECU_SIM_RAD_S_PER_RPM (2.0 * 3.14159265358979323846 / 60.0)

static int sim_time_us(void *ctx, uint32_t *now_us)
{
    const ecu_sim_t *s = (const ecu_sim_t *)ctx;
    *now_us = (uint32_t)s->now_us;
    return ECU_HAL_OK;
}

static int sim_pos_read(void *ctx, assg_real_t *pos_mm)
{
    ecu_sim_t *s = (ecu_sim_t *)ctx;
    const eha_state_t *st = eha_plant_state(&s->plant);
    double y_m = 0.0;
    if (st == NULL || eha_sensor_measure(&s->sensor, st->y_m, ecu_scn_time(&s->drv), &y_m) != EHA_OK) {
        s->sensor_status = ECU_HAL_ERR;
        return ECU_HAL_ERR;
    }
    if (s->dly_ticks > 0u) {
        /* push this measurement, read the one dly_ticks reads old (the oldest until then) */
        const uint32_t len = s->dly_ticks + 1u;
        s->dly[s->dly_head] = y_m;
        s->dly_head = (s->dly_head + 1u) % len;
        if (s->dly_count < len) {
            s->dly_count++;
        }
        y_m = (s->dly_count < len) ? s->dly[0] : s->dly[s->dly_head];
    }
#if ASSG_FIXED
    if (!isfinite(y_m)) {
        s->sensor_status = ECU_HAL_ERR_INVALID; /* Q16.16 has no NaN */
        return ECU_HAL_ERR_INVALID;
    }
#endif
    s->y_in = ecu_scn_mm(y_m * 1e3);
    *pos_mm = s->y_in;
    s->sensor_status = ECU_HAL_OK;
    return ECU_HAL_OK;
}

static int sim_motor_set(void *ctx, assg_real_t speed_rpm)
{
    ecu_sim_t *s = (ecu_sim_t *)ctx;
    s->u_cmd = speed_rpm;
    return ECU_HAL_OK;
}

static int sim_wdg_feed(void *ctx)
{
    ecu_sim_t *s = (ecu_sim_t *)ctx;
    s->wdg_feeds++;
    return ECU_HAL_OK;
}

static int sim_reset_cause(void *ctx, ecu_reset_cause_t *cause)
{
    (void)ctx;
    *cause = ECU_RESET_POWER_ON;
    return ECU_HAL_OK;
}

static int sim_nv_read(void *ctx, uint32_t page, void *buf, uint32_t len)
{
    const ecu_sim_t *s = (const ecu_sim_t *)ctx;
    if (page >= ECU_SIM_NV_PAGES || len > ECU_SIM_NV_PAGE_SIZE) {
        return ECU_HAL_ERR_ARG;
    }
    if (!s->nv_written[page]) {
        return ECU_HAL_ERR_BLANK;
    }
    memcpy(buf, s->nv[page], len);
    return ECU_HAL_OK;
}

static int sim_nv_write(void *ctx, uint32_t page, const void *buf, uint32_t len)
{
    ecu_sim_t *s = (ecu_sim_t *)ctx;
    if (page >= ECU_SIM_NV_PAGES || len > ECU_SIM_NV_PAGE_SIZE) {
        return ECU_HAL_ERR_ARG;
    }
    memset(s->nv[page], 0xFF, ECU_SIM_NV_PAGE_SIZE);
    memcpy(s->nv[page], buf, len);
    s->nv_written[page] = 1u;
    s->nv_writes++;
    return ECU_HAL_OK;
}

static int sim_status_out(void *ctx, uint8_t mode, uint16_t fault)
{
    ecu_sim_t *s = (ecu_sim_t *)ctx;
    s->status_mode = mode;
    s->status_fault = fault;
    return ECU_HAL_OK;
}

/* What an EHA's pressure transducers and a load cell would read: the plant's
 * absolute chamber pressures and the scenario's load force at this tick. */
static int sim_aux_read(void *ctx, ecu_aux_t *aux)
{
    const ecu_sim_t *s = (const ecu_sim_t *)ctx;
    const eha_state_t *x = eha_plant_state(&s->plant);
    if (x == NULL) {
        return ECU_HAL_ERR;
    }
    aux->p_head_bar = ecu_scn_mm(x->p_head_pa * 1e-5);
    aux->p_rod_bar = ecu_scn_mm(x->p_rod_pa * 1e-5);
    aux->load_n = ecu_scn_mm(ecu_scn_load(s->scn, ecu_scn_time(&s->drv)));
    return ECU_HAL_OK;
}

int ecu_sim_hal(ecu_sim_t *sim, ecu_hal_t *hal)
{
    if (sim == NULL || hal == NULL) {
        return ECU_ERR_NULL;
    }
    memset(hal, 0, sizeof *hal);
    hal->ctx = sim;
    hal->time_us = sim_time_us;
    hal->pos_read = sim_pos_read;
    hal->motor_set = sim_motor_set;
    hal->wdg_feed = sim_wdg_feed;
    hal->reset_cause = sim_reset_cause;
    hal->nv_read = sim_nv_read;
    hal->nv_write = sim_nv_write;
    hal->nv_page_size = ECU_SIM_NV_PAGE_SIZE;
    hal->nv_pages = ECU_SIM_NV_PAGES;
    hal->status_out = sim_status_out;
    hal->aux_read = sim_aux_read;
    hal->can_send = NULL; /* no bus: the port fills the pair (the Linux port with --can) */
    hal->can_recv = NULL;
    return ECU_OK;
}

int ecu_sim_init(ecu_sim_t *sim, const ecu_scn_t *scn, uint32_t controller, const eha_params_t *plant)
{
    eha_params_t pp;
    eha_sensor_params_t sp;
    if (sim == NULL || scn == NULL) {
        return ECU_ERR_NULL;
    }
    memset(sim, 0, sizeof *sim);
    memset(sim->nv, 0xFF, sizeof sim->nv);
    sim->scn = scn;
    sim->period_us = scn->dt_us;
    sim->plant_status = EHA_OK;
    if (plant != NULL) {
        pp = *plant;
    } else {
        (void)eha_params_default(&pp);
    }
    (void)eha_sensor_params_default(&sp);
    sp.resolution_m = scn->noise_quant_m;
    sp.offset_m = 0.0;
    sp.noise_std_m = scn->noise_white_m;
    sp.sine_amplitude_m = scn->noise_sine_m;
    sp.sine_frequency_hz = scn->noise_sine_hz;
    sp.seed = scn->seed;
    if (eha_sensor_init(&sim->sensor, &sp) != EHA_OK ||
        eha_plant_init(&sim->plant, &pp, ecu_scn_traj(scn, 0.0)) != EHA_OK) {
        return ECU_ERR_ARG;
    }
    return ecu_scn_driver_init(&sim->drv, scn, controller);
}

int ecu_sim_set_sensor_delay(ecu_sim_t *sim, uint32_t ticks)
{
    if (sim == NULL) {
        return ECU_ERR_NULL;
    }
    if (ticks > ECU_SIM_DELAY_MAX) {
        return ECU_ERR_ARG;
    }
    sim->dly_ticks = ticks;
    sim->dly_head = 0u;
    sim->dly_count = 0u;
    return ECU_OK;
}

int ecu_sim_run_tick(ecu_sim_t *sim, ecu_app_t *app)
{
    ecu_app_status_t st;
    const eha_state_t *ps;
    double t, dt;
    int rc, running;
    if (sim == NULL || app == NULL) {
        return ECU_ERR_NULL;
    }
    (void)ecu_scn_drive(&sim->drv, app);
    t = ecu_scn_time(&sim->drv);
    running = sim->drv.enabled;
    rc = ecu_app_tick(app);
    (void)ecu_app_get_status(app, &st);
    if (sim->drv.passive) {
        /* the bus decides when a run starts and ends; a RUN entry is scenario time 0 */
        ecu_scn_observe(&sim->drv, st.mode);
        t = ecu_scn_time(&sim->drv);
        running = (st.mode == ECU_MODE_RUN);
    }
    if (sim->record != NULL) {
        ecu_sim_sample_t smp;
        smp.tick = sim->drv.tick;
        smp.mode = st.mode;
        smp.y_in = sim->y_in;
        smp.r = st.r_mm;
        smp.u = sim->u_cmd;
        sim->record(sim->record_user, &smp);
    }
    ps = eha_plant_state(&sim->plant);
    if (running && ps != NULL) {
        /* eq. 42 (RMSE) and eq. 43 (ARE) against the true position, as the SIL */
        const double r_m = ecu_scn_to_double(st.r_mm) * 1e-3;
        const double e = r_m - ps->y_m;
        sim->sq += e * e;
        if (fabs(r_m) >= 1e-3) {
            sim->rel += fabs(e) / fabs(r_m);
            sim->n_rel++;
        }
        if (fabs(e) > sim->maxe) {
            sim->maxe = fabs(e);
        }
        sim->n++;
    }
    dt = (double)sim->period_us * 1e-6;
    if (sim->drv.passive && sim->freeze_idle && !running) {
        /* held outside RUN, as by a lock valve: a run starts from the same state however long
         * the ECU idled before it (an idle EHA creeps by its pump leakage) */
        sim->now_us += sim->period_us;
        ecu_scn_ticked(&sim->drv);
        return rc;
    }
    {
        const double u_rad_s = ecu_scn_to_double(sim->u_cmd) * ECU_SIM_RAD_S_PER_RPM;
        const int ps_rc = eha_plant_step(&sim->plant, u_rad_s, ecu_scn_load(sim->scn, t),
                                         ecu_scn_dist(sim->scn, t), dt);
        if (ps_rc != EHA_OK && sim->plant_status == EHA_OK) {
            sim->plant_status = ps_rc;
        }
    }
    sim->now_us += sim->period_us;
    ecu_scn_ticked(&sim->drv);
    if (sim->plant_status != EHA_OK) {
        return -200 + sim->plant_status;
    }
    return rc;
}

int ecu_sim_metrics(const ecu_sim_t *sim, ecu_sim_metrics_t *m)
{
    const eha_state_t *ps;
    if (sim == NULL || m == NULL) {
        return ECU_ERR_NULL;
    }
    ps = eha_plant_state(&sim->plant);
    m->steps = sim->n;
    m->rmse_m = (sim->n > 0) ? sqrt(sim->sq / (double)sim->n) : 0.0;
    m->are_pct = (sim->n_rel > 0) ? 100.0 * sim->rel / (double)sim->n_rel : 0.0;
    m->max_abs_err_m = sim->maxe;
    m->energy_j = (ps != NULL) ? ps->acc.energy_hyd_j : 0.0;
    return ECU_OK;
}
