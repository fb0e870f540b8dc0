/*
 * Virtual hardware for the application: the EHA plant and the position
 * sensor of host_sim, in-process, behind the HAL.  Plain C99, no OS calls:
 * the Linux virtual ECU and the closed-loop target image both run it.
 *
 *   pos_read   the sensor model on the plant's true position (m -> mm)
 *   motor_set  the speed command, applied to the plant for the next period
 *              (rpm -> rad/s), as the SIL does
 *   time_us    a virtual clock: tick * period (the Linux port can replace it
 *              with a real-time or accelerated clock)
 *   nv_*       pages in RAM, erased (0xFF) at start
 *   wdg, reset_cause, status_out: recorded for inspection
 *
 * ecu_sim_run_tick() is one period of the world: scenario driver, the
 * application's tick, the metrics (reference vs true position, eqs. 42-43),
 * then the plant step with the load and disturbance of the scenario.
 */
#ifndef ECU_SIM_H
#define ECU_SIM_H

#include <stdint.h>

#include "ecu_app.h"
#include "ecu_scn.h"
#include "sim/eha_plant.h"
#include "sim/eha_sensor.h"

#define ECU_SIM_NV_PAGES 12u /* ECU_PAGE_COUNT */
#define ECU_SIM_NV_PAGE_SIZE 256u
/* the longest sensor delay [control periods] (ecu_sim_set_sensor_delay) */
#define ECU_SIM_DELAY_MAX 64u

/* One tick as the recorder sees it. */
typedef struct {
    uint32_t tick;
    uint32_t mode;
    assg_real_t y_in;       /* what pos_read returned to the app */
    assg_real_t r;          /* the app's reference */
    assg_real_t u;          /* the command the app wrote */
} ecu_sim_sample_t;

typedef void (*ecu_sim_record_fn)(void *user, const ecu_sim_sample_t *s);

typedef struct {
    eha_plant_t plant;
    eha_sensor_t sensor;
    ecu_scn_driver_t drv;
    const ecu_scn_t *scn;
    uint32_t period_us;
    uint64_t now_us;        /* virtual clock */
    assg_real_t u_cmd;      /* last motor command */
    assg_real_t y_in;       /* last value handed to the app */
    int sensor_status;      /* last HAL status of pos_read */
    uint8_t nv[ECU_SIM_NV_PAGES][ECU_SIM_NV_PAGE_SIZE];
    uint8_t nv_written[ECU_SIM_NV_PAGES];
    uint32_t nv_writes;
    uint32_t wdg_feeds;
    uint8_t status_mode;
    uint16_t status_fault;
    int plant_status;       /* first plant error (EHA_OK if none) */
    /* metrics over the RUN part of the scenario (double precision, as the SIL) */
    double sq, rel, maxe;
    long n, n_rel;
    ecu_sim_record_fn record;
    void *record_user;
    int freeze_idle;        /* passive runs: the plant does not move outside RUN (set after init) */
    /* the sensor's transport delay (ecu_sim_set_sensor_delay): a ring of the last measurements */
    double dly[ECU_SIM_DELAY_MAX + 1u];
    uint32_t dly_ticks, dly_head, dly_count;
} ecu_sim_t;

/* Plant (pp, or the default plant when NULL) at the scenario's initial reference, at rest;
 * sensor from the scenario's noise. */
int ecu_sim_init(ecu_sim_t *sim, const ecu_scn_t *scn, uint32_t controller, const eha_params_t *pp);
/* Delay the measured position by \p ticks control periods (0: none, the default; at most
 * ECU_SIM_DELAY_MAX): pos_read returns the measurement of ticks reads before, the first
 * measurement until there is one that old (the SIL's [sensor] delay_s, scenario.h).
 * Returns ECU_OK, ECU_ERR_NULL or ECU_ERR_ARG (too long). */
int ecu_sim_set_sensor_delay(ecu_sim_t *sim, uint32_t ticks);
/* The HAL table of the virtual hardware. */
int ecu_sim_hal(ecu_sim_t *sim, ecu_hal_t *hal);
/* One period: driver, app tick, metrics, plant step. Returns the app's tick status or a plant error (< 0). */
int ecu_sim_run_tick(ecu_sim_t *sim, ecu_app_t *app);

typedef struct {
    double rmse_m, are_pct, max_abs_err_m, energy_j;
    long steps;
} ecu_sim_metrics_t;
int ecu_sim_metrics(const ecu_sim_t *sim, ecu_sim_metrics_t *m);

#endif /* ECU_SIM_H */
