/*
 * SIL scenario files (host only, read by the project's INI reader, sim/ini_lines.h).  A scenario gives the
 * trajectory, the load profile, sensor noise, disturbance forces, plant
 * parameter overrides, the duration, the control period and the seed.
 * Errors name file:line and the field; physically impossible values are
 * rejected.  The file format is documented in docs/sil.md.
 */
#ifndef SIL_SCENARIO_H
#define SIL_SCENARIO_H

#include <stddef.h>
#include <stdint.h>

#include "sim/eha_plant.h"

#define SIL_MAX_POINTS 64
#define SIL_MAX_PULSES 32
#define SIL_MAX_OVERRIDES 32
#define SIL_MAX_SINES 4
/* Transport delays ([sensor] delay_s, [actuator] delay_s) are held in ring
 * buffers of the runner: at most SIL_MAX_DELAY_TICKS control periods and at
 * most SIL_MAX_DELAY_S (1 s at 1 kHz). */
#define SIL_MAX_DELAY_TICKS 1000
#define SIL_MAX_DELAY_S 1.0
#define SIL_MAX_DRIFT_POINTS 16
#define SIL_DRIFT_FACTOR_MAX 100.0

/* [drift] keys: each scales plant parameters by a piecewise-linear factor of time. */
typedef enum {
    SIL_DRIFT_BULK_MODULUS = 0, /* fluid.bulk_modulus_pa */
    SIL_DRIFT_MASS,             /* mechanics.mass_kg */
    SIL_DRIFT_CYL_LEAKAGE,      /* cylinder internal leakage */
    SIL_DRIFT_PUMP_LEAKAGE,     /* pump leakage */
    SIL_DRIFT_FRICTION,         /* Coulomb and Stribeck levels together */
    SIL_DRIFT_VISCOUS,          /* viscous friction */
    SIL_DRIFT_MOTOR_TAU,        /* motor time constant */
    SIL_DRIFT_COUNT
} sil_drift_kind_t;

typedef struct {
    int n;                                  /* 0: this parameter does not drift */
    double t_s[SIL_MAX_DRIFT_POINTS];       /* non-decreasing; two equal times make a step */
    double factor[SIL_MAX_DRIFT_POINTS];    /* times the plant file's value (after [plant]) */
    int line;
} sil_drift_t;

typedef enum {
    SIL_TRAJ_SINE = 0, SIL_TRAJ_TRAPEZOID, SIL_TRAJ_STEP, SIL_TRAJ_HOLD, SIL_TRAJ_MULTISINE, SIL_TRAJ_CHIRP
} sil_traj_shape_t;

typedef struct {
    sil_traj_shape_t shape;
    double offset_m;        /* sine, multisine, chirp, hold, step: the level (before the step) */
    double amplitude_m;     /* sine, chirp */
    double frequency_hz;    /* sine */
    double phase_rad;       /* sine */
    double low_m, high_m;   /* trapezoid levels */
    double start_s;         /* trapezoid: time spent at low_m before the first rise; step: step time */
    double rise_s, hold_high_s, fall_s, hold_low_s; /* trapezoid */
    double step_to_m;       /* step */
    int n_sines;            /* multisine */
    double sine_amp_m[SIL_MAX_SINES], sine_freq_hz[SIL_MAX_SINES];
    /* chirp (an identification sweep): the frequency goes linearly from f0_hz to f1_hz in sweep_s and back to
     * f0_hz in the next sweep_s, and so on (a triangle in frequency), so the phase, the reference and its
     * derivative stay continuous; offset_m + amplitude_m sin(phase), phase 0 at t = 0 */
    double f0_hz, f1_hz, sweep_s;
    int limiter;            /* 1: limiter = ecu, the reference goes through the ECU's limiter (sil_limiter.h) */
    int has_start;          /* start_m was given */
    double start_m;         /* limiter = ecu: where the piston and the reference start (default: the shape at 0) */
    double v_max_mm_s, a_max_mm_s2; /* limiter = ecu: the ECU's ref.v_max_mm_s, ref.a_max_mm_s2 (defaults 1000, 2000) */
} sil_traj_t;

typedef struct {
    char name[64];
    double duration_s;
    uint32_t dt_us;
    uint32_t seed;
    sil_traj_t traj;
    int traj_line;                                /* the line of [trajectory] shape */
    int n_load;                                   /* piecewise-linear load force, held at the ends */
    double load_t_s[SIL_MAX_POINTS], load_n[SIL_MAX_POINTS];
    int n_pulses;                                 /* rectangular disturbance force pulses */
    double pulse_t_s[SIL_MAX_PULSES], pulse_len_s[SIL_MAX_PULSES], pulse_n[SIL_MAX_PULSES];
    double noise_quant_m, noise_white_m, noise_sine_m, noise_sine_hz;
    int n_overrides;                              /* plant parameter overrides "section.key = value" */
    char ov_sec[SIL_MAX_OVERRIDES][32], ov_key[SIL_MAX_OVERRIDES][64], ov_val[SIL_MAX_OVERRIDES][64];
    int ov_line[SIL_MAX_OVERRIDES];
    double sensor_delay_s, actuator_delay_s;      /* as written */
    long sensor_delay_ticks, actuator_delay_ticks; /* rounded to control periods */
    sil_drift_t drift[SIL_DRIFT_COUNT];
    int n_drift;                                  /* number of drifting parameters */
    char path[256];
} sil_scenario_t;

/* 0, or -1 with "file:line: [section] key: reason" in err. */
int sil_scenario_load(const char *path, sil_scenario_t *s, char *err, size_t errlen);
/* Reference position at time t [s]. */
double sil_traj_eval(const sil_traj_t *t, double time_s);
/*
 * The reference and its first two derivatives at time t, analytically (for a feedforward: lib/assg
 * feedforward.h): *r is exactly sil_traj_eval(t, time_s); *rd [m/s] and *rdd [m/s^2] are the
 * derivatives of the shape's formula.  Sine and multisine: A w cos, -A w^2 sin per component.
 * Trapezoid: the slope of the ramp that t falls on ((high - low) / rise_s, -(high - low) / fall_s;
 * at a corner the segment sil_traj_eval takes, i.e. the right-hand derivative), 0 on the holds;
 * r'' = 0 (the velocity steps at the corners are impulses of r'', which no sample carries).
 * Step and hold: 0 and 0 (the step is a jump).  The trajectory's own derivatives, without the
 * ECU limiter: with limiter = ecu the limiter's reference has its own (ecu_ref_derivatives).
 */
void sil_traj_eval3(const sil_traj_t *t, double time_s, double *r, double *rd, double *rdd);
/* Lowest and highest reference over [0, duration] (sampled at 1 ms). */
void sil_traj_range(const sil_traj_t *t, double duration_s, double *lo, double *hi);
/* An envelope of every sample of a sine or multisine reference (offset -+ the sum of
 * |amplitudes|) without evaluating one: 0, or -1 for the other shapes. */
int sil_traj_envelope(const sil_traj_t *t, double *lo, double *hi);
/* Load force [N] at time t (piecewise linear, held beyond the points). */
double sil_load_eval(const sil_scenario_t *s, double time_s);
/* Sum of the disturbance pulses active at time t [N]. */
double sil_dist_eval(const sil_scenario_t *s, double time_s);

/* [drift] key name of a kind ("bulk_modulus_factor", ...). */
const char *sil_drift_key(sil_drift_kind_t kind);
/* The factor of one drift at time t: piecewise linear, held beyond the points (1 if it does not drift). */
double sil_drift_factor(const sil_drift_t *d, double time_s);
/* out = base with every drift factor of s applied at time t. */
void sil_drift_apply(const sil_scenario_t *s, const eha_params_t *base, double time_s, eha_params_t *out);
/* Check that the drifted parameters pass eha_params_check() at every drift point time:
 * 0, or -1 with "file:line: [drift] key: reason" in err. */
int sil_drift_check(const sil_scenario_t *s, const eha_params_t *base, char *err, size_t errlen);

#endif /* SIL_SCENARIO_H */
