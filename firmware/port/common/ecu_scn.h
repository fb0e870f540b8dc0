/*
 * A SIL scenario (a scenarios/<name>.ini file) as plain data, for the ports that run the
 * application against the plant: the Linux virtual ECU and the closed-loop
 * and replay test images.  Plain C99, no OS calls: the target images embed a
 * scenario generated at build time by firmware/tools/gen_scenario.py; the
 * Linux port loads one with the SIL's own loader (host_sim/sil/scenario.c)
 * and converts it.
 *
 * The scenario driver (ecu_scn_drive) is the "master" that the CAN layer will
 * be later: it waits for IDLE, writes the reference parameters, selects the
 * shape and enables RUN.  Shapes the ECU generates itself (hold, sinusoid,
 * trapezoid) are set up once; the others (a delayed step, a multisine) are
 * streamed, one set-point per tick, through ecu_app_stream_setpoint.  The
 * same driver runs in the host recording and in the target replay, so both
 * issue the same requests at the same ticks.
 *
 * Passive mode (ecu_scn_driver_set_passive): the bus is the master (the
 * Linux port with --can).  The driver then only writes task.period_us (the
 * period the virtual hardware steps the plant with) and issues no request:
 * no controller selection, no reference, no ENABLE.  The port reports the
 * mode after every tick (ecu_scn_observe): scenario time (the load profile,
 * the disturbance pulses, the sensor noise) restarts at 0 in the tick the ECU
 * enters RUN, as it does when the driver itself enables RUN, so a run started
 * from the bus meets the same load at the same point of the run as the SIL;
 * before the first RUN it is 0, and after a run it keeps counting until the
 * next one.  The duration counts from the first tick (a duration <= 0 never
 * ends: the port stops the run).
 */
#ifndef ECU_SCN_H
#define ECU_SCN_H

#include <stdint.h>

#include "ecu_app.h"

#define ECU_SCN_MAX_POINTS 64
#define ECU_SCN_MAX_PULSES 32
#define ECU_SCN_MAX_SINES 4

typedef enum {
    ECU_SCN_SINE = 0,
    ECU_SCN_TRAPEZOID = 1,
    ECU_SCN_STEP = 2,
    ECU_SCN_HOLD = 3,
    ECU_SCN_MULTISINE = 4
} ecu_scn_shape_t;

typedef struct {
    const char *name;
    double duration_s;
    uint32_t dt_us;
    uint32_t seed;
    int shape;                              /* ecu_scn_shape_t */
    double offset_m, amplitude_m, frequency_hz, phase_rad;
    double low_m, high_m, start_s, rise_s, hold_high_s, fall_s, hold_low_s;
    double step_to_m;
    int n_sines;
    double sine_amp_m[ECU_SCN_MAX_SINES], sine_freq_hz[ECU_SCN_MAX_SINES];
    int n_load;                             /* piecewise-linear load force, held at the ends */
    double load_t_s[ECU_SCN_MAX_POINTS], load_n[ECU_SCN_MAX_POINTS];
    int n_pulses;                           /* rectangular disturbance pulses */
    double pulse_t_s[ECU_SCN_MAX_PULSES], pulse_len_s[ECU_SCN_MAX_PULSES], pulse_n[ECU_SCN_MAX_PULSES];
    double noise_quant_m, noise_white_m, noise_sine_m, noise_sine_hz;
} ecu_scn_t;

/* The scenario compiled into the image (generated from scenarios/sine.ini). */
extern const ecu_scn_t ecu_scn_builtin;

/* Reference position [m] of the scenario at time t (the SIL's formulas). */
double ecu_scn_traj(const ecu_scn_t *s, double t_s);
/* Load and disturbance forces [N] at time t (the SIL's formulas). */
double ecu_scn_load(const ecu_scn_t *s, double t_s);
double ecu_scn_dist(const ecu_scn_t *s, double t_s);
/* 1 if the ECU streams this scenario's reference (no native shape). */
int ecu_scn_streamed(const ecu_scn_t *s);

/* A position in mm as the build's assg_real_t (round to nearest, saturated). */
assg_real_t ecu_scn_mm(double mm);
double ecu_scn_to_double(assg_real_t x);

/* State of the scenario driver. */
typedef struct {
    const ecu_scn_t *scn;
    uint32_t controller;        /* ecu_ctl_kind_t to run */
    int configured;             /* reference parameters written */
    int enabled;                /* ENABLE requested */
    uint32_t tick;              /* ticks driven so far */
    uint32_t run_tick;          /* tick at which ENABLE was requested (scenario time 0) */
    int status;                 /* first error of a driver action (ECU_OK if none) */
    int passive;                /* 1: no requests, the bus is the master (see above) */
    int was_running;            /* passive: the mode of the last tick was RUN */
} ecu_scn_driver_t;

int ecu_scn_driver_init(ecu_scn_driver_t *d, const ecu_scn_t *scn, uint32_t controller);
/* 1: passive mode (before the first ecu_scn_drive). */
int ecu_scn_driver_set_passive(ecu_scn_driver_t *d, int passive);
/* Passive mode: the mode (ecu_mode_t) after this tick's ecu_app_tick, before ecu_scn_ticked;
 * a change into RUN restarts scenario time.  No effect on an active driver. */
void ecu_scn_observe(ecu_scn_driver_t *d, uint32_t mode);
/* Call before every ecu_app_tick: acts on the app as the master would. */
int ecu_scn_drive(ecu_scn_driver_t *d, ecu_app_t *app);
/* Scenario time [s] of the tick about to run (0 before RUN was requested; passive: since the last RUN entry). */
double ecu_scn_time(const ecu_scn_driver_t *d);
/* 1 once the scenario's duration has been run (after ENABLE; passive: since the first tick). */
int ecu_scn_done(const ecu_scn_driver_t *d);
/* Call after every ecu_app_tick. */
void ecu_scn_ticked(ecu_scn_driver_t *d);

#endif /* ECU_SCN_H */
