/*
 * assg_sil: software-in-the-loop run of one controller on the EHA plant.
 *
 *   assg_sil --scenario FILE --controller pid|fpid|smcpid|assg|pid_ff|assg_ff|adrc|smithpid [--params FILE]
 *            [--plant FILE] [--fixed] [--csv OUT] [--set section.key=value ...]
 *            [--abort-above RMSE_M]
 *   assg_sil --replay LOG.csv [--plant FILE] [--set plant.section.key=value ...] ...  (sil_replay.h)
 *
 * Prints one JSON line of metrics.  With --abort-above the run stops at the first step
 * where the RMSE over the whole duration is sure to exceed RMSE_M (the running sum of
 * squared errors over the run's step count): the line then says "aborted": true and
 * rmse_m is that lower bound (the tuner uses it for candidates that cannot win).  Scenario transport delays ([sensor] and
 * [actuator] delay_s) are ring buffers here, in the runner, not in the
 * controller; [drift] changes plant parameters during the run through
 * eha_plant_set_params() at every control step where they change.  The controllers with a
 * feedforward (pid_ff, assg_ff, adrc) get the reference's derivatives r', r'' from the
 * trajectory generator (sil_traj_eval3), or with [trajectory] limiter = ecu from the ECU's
 * limiter (sil_limiter_derivatives): never from differencing.  The controller works in mm and rpm; the
 * plant in SI units.  Metrics compare the reference with the true piston
 * position (not the noisy measurement), in double precision.
 * The binary is built once per number build; `--fixed` in the float binary
 * runs the fixed-point binary next to it (assg_sil-fixed) with the same
 * arguments.
 */
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "assg/assg.h"
#include "sim/eha_plant.h"
#include "sim/eha_params_ini.h"
#include "sim/eha_sensor.h"
#include "sil_limiter.h"
#include "ctl_params.h"
#include "scenario.h"
#include "sil_replay.h"

#define SIL_RPM_TO_RAD_S (2.0 * 3.14159265358979323846 / 60.0)

typedef struct {
    sil_ctl_kind_t kind;
    union {
        assg_pid_t pid;
        assg_fpid_t fpid;
        assg_smcpid_t smc;
        assg_ctrl_t assg;
        assg_pid_ff_t pid_ff;
        assg_ff_t assg_ff;
        assg_adrc_t adrc;
        assg_smithpid_t smith;
    } c;
} sil_ctl_t;

/* Second-order Butterworth high-pass (bilinear transform, pre-warped corner):
 * the chatter metric u_hf_rms_rpm filters the motor speed command with it. */
typedef struct {
    double b0, b1, b2, a1, a2;  /* y = b0 x + b1 x1 + b2 x2 - a1 y1 - a2 y2 */
    double x1, x2, y1, y2;
} sil_hp2_t;

static void hp2_init(sil_hp2_t *f, double fc_hz, double dt_s, double x0)
{
    const double k = tan(3.14159265358979323846 * fc_hz * dt_s);
    const double q = 1.0 / sqrt(2.0);
    const double n = 1.0 / (1.0 + k / q + k * k);
    f->b0 = n;
    f->b1 = -2.0 * n;
    f->b2 = n;
    f->a1 = 2.0 * (k * k - 1.0) * n;
    f->a2 = (1.0 - k / q + k * k) * n;
    f->x1 = f->x2 = x0; /* at rest on the first sample: a constant input gives 0 */
    f->y1 = f->y2 = 0.0;
}

static double hp2_step(sil_hp2_t *f, double x)
{
    const double y = f->b0 * x + f->b1 * f->x1 + f->b2 * f->x2 - f->a1 * f->y1 - f->a2 * f->y2;
    f->x2 = f->x1;
    f->x1 = x;
    f->y2 = f->y1;
    f->y1 = y;
    return y;
}

typedef struct {
    double pred_m;      /* predicted position (ASSG), NAN otherwise */
    double pred_err_m;  /* SGP residual (ASSG), NAN otherwise */
    double kp, ki, kd;  /* gains used this step */
    double delta;       /* prediction step (ASSG), NAN otherwise */
} sil_trace_t;

/* Transport delays: ring buffers of SIL_MAX_DELAY_TICKS + 1 samples. */
typedef struct {
    double y_m[SIL_MAX_DELAY_TICKS + 1];   /* measured positions the controller has not seen yet */
    double u_rpm[SIL_MAX_DELAY_TICKS + 1]; /* commands the motor has not received yet */
} sil_delay_t;

/* Time an adaptive gain spends at its bounds (eq. 21 in practice). */
typedef struct {
    double lo[3], hi[3];     /* kp, ki, kd bounds of the [adapt] section */
    double at_lo_s[3], at_hi_s[3];
    double tol[3];
} sil_bound_time_t;

static void bound_time_init(sil_bound_time_t *b, const sil_ctl_params_t *cp)
{
    const int id_lo[3] = {SIL_P_KP_MIN, SIL_P_KI_MIN, SIL_P_KD_MIN};
    const int id_hi[3] = {SIL_P_KP_MAX, SIL_P_KI_MAX, SIL_P_KD_MAX};
    int i;
    for (i = 0; i < 3; i++) {
        b->lo[i] = cp->v[id_lo[i]];
        b->hi[i] = cp->v[id_hi[i]];
        /* "at a bound": within 1e-4 of the bound interval, and (fixed build) within 2 LSB of Q16.16 */
        b->tol[i] = 1e-4 * (b->hi[i] - b->lo[i]) + (ASSG_FIXED ? 2.0 * ASSG_REAL_LSB : 0.0);
        b->at_lo_s[i] = b->at_hi_s[i] = 0.0;
    }
}

static void bound_time_step(sil_bound_time_t *b, const sil_trace_t *tr, double dt)
{
    const double g[3] = {tr->kp, tr->ki, tr->kd};
    int i;
    for (i = 0; i < 3; i++) {
        if (g[i] <= b->lo[i] + b->tol[i]) {
            b->at_lo_s[i] += dt;
        } else if (g[i] >= b->hi[i] - b->tol[i]) {
            b->at_hi_s[i] += dt;
        }
    }
}

/* Whether a [drift] parameter differs between two parameter sets (the fields sil_drift_apply() sets). */
static int drift_changed(const eha_params_t *a, const eha_params_t *b)
{
    return a->bulk_modulus_pa != b->bulk_modulus_pa || a->mass_kg != b->mass_kg ||
           a->cyl_leakage_m3_per_s_pa != b->cyl_leakage_m3_per_s_pa ||
           a->pump_leakage_m3_per_s_pa != b->pump_leakage_m3_per_s_pa || a->coulomb_n != b->coulomb_n ||
           a->stribeck_n != b->stribeck_n || a->viscous_n_s_per_m != b->viscous_n_s_per_m ||
           a->motor_time_constant_s != b->motor_time_constant_s;
}

static void usage(const char *argv0)
{
    fprintf(stderr,
            "usage: %s --scenario FILE --controller pid|fpid|smcpid|assg|pid_ff|assg_ff|adrc|smithpid\n"
            "          [--params FILE]\n"
            "          [--plant FILE] [--fixed] [--csv OUT] [--set section.key=value ...]\n"
            "          [--abort-above RMSE_M]\n"
            "  --params  controller parameter file (default params/ctl_<controller>.ini)\n"
            "  --plant   plant parameter file (default params/eha_default.ini)\n"
            "  --fixed   run the fixed-point build of the library\n"
            "  --csv     write one row per control step\n"
            "  --set     override one controller parameter (repeatable)\n"
            "  --abort-above  stop once the run's RMSE is sure to exceed this [m] (> 0)\n"
            "  --replay LOG.csv ...  the plant alone on a logged command (--replay --help)\n",
            argv0);
}

static double rtod(assg_real_t x)
{
    return assg_to_double(x);
}

/* saturating, round to nearest (NaN: 0) */
static assg_real_t dtor(double x)
{
    assg_sat_t sat = 0;
    return assg_from_double(x, &sat);
}

static int ctl_init(sil_ctl_t *ctl, const sil_ctl_params_t *p, uint32_t dt_us, char *err, size_t errlen)
{
    int st = ASSG_OK;
    ctl->kind = p->kind;
    switch (p->kind) {
    case SIL_CTL_PID: {
        assg_pid_cfg_t c;
        if (sil_ctl_params_to_pid(p, dt_us, &c, err, errlen) != 0) return -1;
        st = assg_pid_init(&ctl->c.pid, &c);
        break;
    }
    case SIL_CTL_FPID: {
        assg_fpid_cfg_t c;
        if (sil_ctl_params_to_fpid(p, dt_us, &c, err, errlen) != 0) return -1;
        st = assg_fpid_init(&ctl->c.fpid, &c);
        break;
    }
    case SIL_CTL_SMCPID: {
        assg_smcpid_cfg_t c;
        if (sil_ctl_params_to_smcpid(p, dt_us, &c, err, errlen) != 0) return -1;
        st = assg_smcpid_init(&ctl->c.smc, &c);
        break;
    }
    case SIL_CTL_PID_FF: {
        assg_pid_ff_cfg_t c;
        if (sil_ctl_params_to_pid_ff(p, dt_us, &c, err, errlen) != 0) return -1;
        st = assg_pid_ff_init(&ctl->c.pid_ff, &c);
        break;
    }
    case SIL_CTL_ASSG_FF: {
        assg_ff_cfg_t c;
        if (sil_ctl_params_to_assg_ff(p, dt_us, &c, err, errlen) != 0) return -1;
        st = assg_ff_init(&ctl->c.assg_ff, &c);
        break;
    }
    case SIL_CTL_ADRC: {
        assg_adrc_cfg_t c;
        if (sil_ctl_params_to_adrc(p, dt_us, &c, err, errlen) != 0) return -1;
        st = assg_adrc_init(&ctl->c.adrc, &c);
        break;
    }
    case SIL_CTL_SMITHPID: {
        assg_smithpid_cfg_t c;
        if (sil_ctl_params_to_smithpid(p, dt_us, &c, err, errlen) != 0) return -1;
        st = assg_smithpid_init(&ctl->c.smith, &c);
        break;
    }
    case SIL_CTL_ASSG:
    default: {
        assg_ctrl_cfg_t c;
        if (sil_ctl_params_to_assg(p, dt_us, &c, err, errlen) != 0) return -1;
        st = assg_ctrl_init(&ctl->c.assg, &c);
        break;
    }
    }
    if (st != ASSG_OK) {
        snprintf(err, errlen, "%s: the library rejected the %s configuration: %s", p->path,
                 sil_ctl_kind_name(p->kind), assg_status_str(st));
        return -1;
    }
    return 0;
}

/* the ASSG's internals into the trace */
static void assg_trace(const assg_ctrl_info_t *in, sil_trace_t *tr)
{
    tr->kp = rtod(in->aspid.smc.kp);
    tr->ki = rtod(in->aspid.smc.ki);
    tr->kd = rtod(in->aspid.smc.kd);
    tr->pred_m = rtod(in->sgp.y_hat) * 1e-3;
    tr->pred_err_m = rtod(in->sgp.resid) * 1e-3;
    tr->delta = rtod(in->sgp.delta);
}

/* the PID's gains into the trace */
static void pid_trace(const assg_pid_t *pid, sil_trace_t *tr)
{
    tr->kp = rtod(pid->kp);
    tr->ki = rtod(pid->ki);
    tr->kd = rtod(pid->kd);
}

/* one step: r, rd, rdd the reference and its derivatives [mm, mm/s, mm/s^2], y the measurement [mm] */
static int ctl_step(sil_ctl_t *ctl, assg_real_t r, assg_real_t rd, assg_real_t rdd, assg_real_t y, assg_real_t *u,
                    sil_trace_t *tr)
{
    int st;
    tr->pred_m = tr->pred_err_m = tr->delta = NAN;
    switch (ctl->kind) {
    case SIL_CTL_PID: {
        st = assg_pid_step(&ctl->c.pid, r, y, u, NULL);
        pid_trace(&ctl->c.pid, tr);
        return st;
    }
    case SIL_CTL_PID_FF: {
        st = assg_pid_ff_step(&ctl->c.pid_ff, r, rd, rdd, y, u, NULL);
        pid_trace(&ctl->c.pid_ff.pid, tr);
        return st;
    }
    case SIL_CTL_SMITHPID: {
        st = assg_smithpid_step(&ctl->c.smith, r, y, u, NULL);
        pid_trace(&ctl->c.smith.pid, tr);
        return st;
    }
    case SIL_CTL_ADRC: {
        st = assg_adrc_step(&ctl->c.adrc, r, rd, rdd, y, u, NULL);
        tr->kp = tr->ki = tr->kd = NAN; /* no PID gains */
        return st;
    }
    case SIL_CTL_ASSG_FF: {
        assg_ff_info_t in;
        st = assg_ff_step(&ctl->c.assg_ff, r, rd, rdd, y, u, &in);
        assg_trace(&in.assg, tr);
        return st;
    }
    case SIL_CTL_FPID: {
        assg_fpid_info_t in;
        st = assg_fpid_step(&ctl->c.fpid, r, y, u, &in);
        tr->kp = rtod(in.kp);
        tr->ki = rtod(in.ki);
        tr->kd = rtod(in.kd);
        return st;
    }
    case SIL_CTL_SMCPID: {
        assg_smcpid_info_t in;
        st = assg_smcpid_step(&ctl->c.smc, r, y, u, &in);
        tr->kp = rtod(in.kp);
        tr->ki = rtod(in.ki);
        tr->kd = rtod(in.kd);
        return st;
    }
    case SIL_CTL_ASSG:
    default: {
        assg_ctrl_info_t in;
        st = assg_ctrl_step(&ctl->c.assg, r, y, u, &in);
        assg_trace(&in, tr);
        return st;
    }
    }
}

static assg_sat_t ctl_saturations(const sil_ctl_t *ctl)
{
    assg_sat_t n = 0;
    switch (ctl->kind) {
    case SIL_CTL_PID: return ctl->c.pid.loop.sat;
    case SIL_CTL_FPID: return ctl->c.fpid.pid.loop.sat;
    case SIL_CTL_SMCPID: return ctl->c.smc.loop.sat;
    case SIL_CTL_PID_FF: return ctl->c.pid_ff.pid.loop.sat;
    case SIL_CTL_ADRC: return ctl->c.adrc.loop.sat;
    case SIL_CTL_SMITHPID: return ctl->c.smith.pid.loop.sat; /* the library counts its own there */
    case SIL_CTL_ASSG_FF:
        (void)assg_ff_saturations(&ctl->c.assg_ff, &n);
        return n;
    case SIL_CTL_ASSG:
    default:
        (void)assg_ctrl_saturations(&ctl->c.assg, &n);
        return n;
    }
}

/* Run the fixed-point binary next to this one with the same arguments. */
static int exec_fixed(char **argv)
{
    char path[4096];
    const char *slash = strrchr(argv[0], '/');
    size_t dir = (slash != NULL) ? (size_t)(slash - argv[0] + 1) : 0u;
    if (dir + sizeof "assg_sil-fixed" > sizeof path) {
        fprintf(stderr, "assg_sil: path too long\n");
        return 2;
    }
    memcpy(path, argv[0], dir);
    memcpy(path + dir, "assg_sil-fixed", sizeof "assg_sil-fixed");
    execv(path, argv);
    fprintf(stderr, "assg_sil: cannot run %s: %s\n", path, strerror(errno));
    return 2;
}

/* the command line */
typedef struct {
    const char *argv0;
    const char *scen_path, *ctl_name, *params_path, *csv_path, *plant_path;
    const char *sets[64];
    int n_sets, want_fixed;
    double abort_above_m; /* 0: run to the end */
    char default_params[256];
} sil_args_t;

/* one run: its inputs, its models and the running sums of its metrics */
typedef struct {
    sil_scenario_t sc;
    sil_delay_t dl;
    sil_bound_time_t bt;
    eha_params_t pp_base, pp_now, pp_next, pp;
    sil_ctl_params_t cp;
    eha_plant_t plant;
    eha_sensor_t sensor;
    sil_ctl_t ctl;
    sil_limiter_t lim;        /* [trajectory] limiter = ecu */
    FILE *csv;
    double dt, fc_hz;
    long n_steps;
    double sq, rel, maxe, hf_sq, tv, u_prev;
    sil_hp2_t hp;
    long n_rel, n_err;
} sil_run_t;

enum { SIL_GO = -1 };

/* the options into a: SIL_GO, or the exit status (0 after --help) */
static int parse_args(int argc, char **argv, sil_args_t *a)
{
    int i;
    a->argv0 = argv[0];
    a->plant_path = "params/eha_default.ini";
    for (i = 1; i < argc; i++) {
        const char *o = argv[i];
        const int has_val = (i + 1 < argc);
        if (strcmp(o, "--scenario") == 0 && has_val) a->scen_path = argv[++i];
        else if (strcmp(o, "--controller") == 0 && has_val) a->ctl_name = argv[++i];
        else if (strcmp(o, "--params") == 0 && has_val) a->params_path = argv[++i];
        else if (strcmp(o, "--plant") == 0 && has_val) a->plant_path = argv[++i];
        else if (strcmp(o, "--csv") == 0 && has_val) a->csv_path = argv[++i];
        else if (strcmp(o, "--set") == 0 && has_val) {
            if (a->n_sets >= 64) {
                fprintf(stderr, "assg_sil: at most 64 --set options\n");
                return 2;
            }
            a->sets[a->n_sets++] = argv[++i];
        } else if (strcmp(o, "--abort-above") == 0 && has_val) {
            char *end = NULL;
            const char *v = argv[++i];
            errno = 0;
            a->abort_above_m = strtod(v, &end);
            if (end == v || *end != '\0' || errno != 0 || !isfinite(a->abort_above_m) || !(a->abort_above_m > 0.0)) {
                fprintf(stderr, "assg_sil: --abort-above '%s': expected a finite RMSE in metres > 0\n", v);
                return 2;
            }
        } else if (strcmp(o, "--fixed") == 0) a->want_fixed = 1;
        else if (strcmp(o, "-h") == 0 || strcmp(o, "--help") == 0) {
            usage(argv[0]);
            return 0;
        } else {
            fprintf(stderr, "assg_sil: unknown or incomplete option '%s'\n", o);
            usage(argv[0]);
            return 2;
        }
    }
    return SIL_GO;
}

/* the scenario, the controller's parameters with the --set options, the plant's with the
 * scenario's overrides and drifts, the reference against the stroke: 0 or the exit status */
static int load_inputs(sil_args_t *a, sil_run_t *run)
{
    sil_scenario_t *sc = &run->sc;
    char err[512];
    double lo, hi;
    int i, kind;
    if (a->scen_path == NULL || a->ctl_name == NULL) {
        usage(a->argv0);
        return 2;
    }
    kind = sil_ctl_kind_from_name(a->ctl_name);
    if (kind < 0) {
        fprintf(stderr, "assg_sil: unknown controller '%s' (pid, fpid, smcpid, assg, pid_ff, assg_ff, adrc, smithpid)\n", a->ctl_name);
        return 2;
    }
    if (a->params_path == NULL) {
        snprintf(a->default_params, sizeof a->default_params, "params/ctl_%s.ini", a->ctl_name);
        a->params_path = a->default_params;
    }
    if (sil_scenario_load(a->scen_path, sc, err, sizeof err) != 0 ||
        sil_ctl_params_load(a->params_path, (sil_ctl_kind_t)kind, &run->cp, err, sizeof err) != 0 ||
        eha_params_load_ini(a->plant_path, &run->pp, err, sizeof err) != 0) {
        fprintf(stderr, "assg_sil: %s\n", err);
        return 1;
    }
    for (i = 0; i < a->n_sets; i++) {
        if (sil_ctl_params_set(&run->cp, a->sets[i], err, sizeof err) != 0) {
            fprintf(stderr, "assg_sil: %s\n", err);
            return 1;
        }
    }
    for (i = 0; i < sc->n_overrides; i++) {
        char msg[256];
        if (eha_params_set(&run->pp, sc->ov_sec[i], sc->ov_key[i], sc->ov_val[i], msg, sizeof msg) != 0) {
            fprintf(stderr, "assg_sil: %s:%d: [plant] %s.%s: %s\n", sc->path, sc->ov_line[i], sc->ov_sec[i],
                    sc->ov_key[i], msg);
            return 1;
        }
    }
    {
        /* the cross-parameter rules after the overrides: at the override of the key they name, else at the
         * first override (the plant file alone passed them) */
        eha_param_id_t which = EHA_P_NONE;
        const char *why = NULL, *psec = "?", *pkey = "?";
        if (eha_params_check(&run->pp, &which, &why) != EHA_OK) {
            int line = (sc->n_overrides > 0) ? sc->ov_line[0] : 0;
            (void)eha_params_key_of(which, &psec, &pkey);
            for (i = 0; i < sc->n_overrides; i++) {
                if (strcmp(sc->ov_sec[i], psec) == 0 && strcmp(sc->ov_key[i], pkey) == 0) {
                    line = sc->ov_line[i];
                }
            }
            fprintf(stderr, "assg_sil: %s:%d: [plant] %s.%s: %s (the plant of %s with this section's overrides)\n",
                    sc->path, line, psec, pkey, why != NULL ? why : "rejected", a->plant_path);
            return 1;
        }
    }
    run->pp_base = run->pp;
    if (sil_drift_check(sc, &run->pp_base, err, sizeof err) != 0) {
        fprintf(stderr, "assg_sil: %s\n", err);
        return 1;
    }
    sil_drift_apply(sc, &run->pp_base, 0.0, &run->pp);
    run->pp_now = run->pp;
    /* the sampled range (a sin() per millisecond, as much as the run's reference) only
     * where the envelope of a sine does not already lie within the stroke */
    if (sil_traj_envelope(&sc->traj, &lo, &hi) != 0 || lo < 0.0 || hi > run->pp.stroke_m) {
        sil_traj_range(&sc->traj, sc->duration_s, &lo, &hi);
    }
    if (lo < 0.0 || hi > run->pp.stroke_m) {
        fprintf(stderr, "assg_sil: %s:%d: [trajectory] shape: the reference spans [%g, %g] m, outside the %g m "
                "stroke ([cylinder] stroke_m of %s)\n", sc->path, sc->traj_line, lo, hi, run->pp.stroke_m,
                a->plant_path);
        return 1;
    }
    return 0;
}

/* the controller, the sensor, the plant, the CSV, the step count and the chatter filter's
 * corner: 0 or the exit status */
static int init_models(const sil_args_t *a, sil_run_t *run)
{
    const sil_scenario_t *sc = &run->sc;
    eha_sensor_params_t scfg;
    char err[512];
    if (ctl_init(&run->ctl, &run->cp, sc->dt_us, err, sizeof err) != 0) {
        fprintf(stderr, "assg_sil: %s\n", err); /* err names the file and line or the --set option */
        return 1;
    }
    (void)eha_sensor_params_default(&scfg);
    scfg.resolution_m = sc->noise_quant_m;
    scfg.offset_m = 0.0;
    scfg.noise_std_m = sc->noise_white_m;
    scfg.sine_amplitude_m = sc->noise_sine_m;
    scfg.sine_frequency_hz = sc->noise_sine_hz;
    scfg.seed = sc->seed;
    if (eha_sensor_init(&run->sensor, &scfg) != EHA_OK) {
        fprintf(stderr, "assg_sil: %s: [noise] rejected by the sensor model\n", sc->path);
        return 1;
    }
    {
        const double y0 = sc->traj.has_start ? sc->traj.start_m : sil_traj_eval(&sc->traj, 0.0);
        if (sc->traj.limiter && sil_limiter_init(&run->lim, &sc->traj, sc->dt_us, y0, err, sizeof err) != 0) {
            fprintf(stderr, "assg_sil: %s: %s\n", sc->path, err);
            return 1;
        }
        if (eha_plant_init(&run->plant, &run->pp, y0) != EHA_OK) {
            fprintf(stderr, "assg_sil: the plant rejected its initial state\n");
            return 1;
        }
    }
    if (a->csv_path != NULL) {
        run->csv = fopen(a->csv_path, "w");
        if (run->csv == NULL) {
            fprintf(stderr, "assg_sil: cannot write %s: %s\n", a->csv_path, strerror(errno));
            return 1;
        }
        fprintf(run->csv, "t_s,ref_m,pos_m,err_m,u_rpm,p_h_bar,p_r_bar,load_n,pred_m,pred_err_m,kp,ki,kd,delta,"
                          "y_ctl_m,u_applied_rpm,bulk_modulus_pa,mass_kg\n");
    }
    bound_time_init(&run->bt, &run->cp);
    run->dt = (double)sc->dt_us * 1e-6;
    run->n_steps = (long)floor(sc->duration_s / run->dt + 0.5);
    /* chatter: the command above the motor's bandwidth 1/(2 pi tau_m), cut below Nyquist */
    run->fc_hz = 1.0 / (2.0 * 3.14159265358979323846 * run->pp.motor_time_constant_s);
    if (run->fc_hz > 0.25 / run->dt) {
        run->fc_hz = 0.25 / run->dt;
    }
    return 0;
}

/* the command's chatter (high-pass energy and total variation) */
static void chatter_step(sil_run_t *run, long k, double ud)
{
    double h;
    if (k == 0) {
        hp2_init(&run->hp, run->fc_hz, run->dt, ud);
    } else {
        run->tv += fabs(ud - run->u_prev);
    }
    h = hp2_step(&run->hp, ud);
    run->hf_sq += h * h;
    run->u_prev = ud;
}

/* control step k: drift, measure, control, delay, sums, CSV row, plant: 0, or 1 on a failure */
static int run_step(sil_run_t *run, long k)
{
    const sil_scenario_t *sc = &run->sc;
    sil_delay_t *dl = &run->dl;
    const double dt = run->dt;
    const double t = (double)k * dt;
    double r, rd, rdd;
    const double f_load = sil_load_eval(sc, t);
    const eha_state_t *st;
    double y_meas, e;
    assg_real_t u;
    sil_trace_t tr;
    int cs, ps;
    double y_ctl, u_app;
    /* the reference and its derivatives from the generator (analytic), or from the ECU's limiter */
    if (sc->traj.limiter) {
        r = sil_limiter_step(&run->lim, &sc->traj, k, dt);
        sil_limiter_derivatives(&run->lim, &rd, &rdd);
    } else {
        sil_traj_eval3(&sc->traj, t, &r, &rd, &rdd);
    }
    if (sc->n_drift > 0 && k > 0) {
        sil_drift_apply(sc, &run->pp_base, t, &run->pp_next);
        if (drift_changed(&run->pp_next, &run->pp_now)) {
            ps = eha_plant_set_params(&run->plant, &run->pp_next);
            if (ps != EHA_OK) {
                int d = 0;
                while (d < SIL_DRIFT_COUNT - 1 && sc->drift[d].n == 0) {
                    d++; /* the first drifting parameter names the [drift] line */
                }
                fprintf(stderr, "assg_sil: %s:%d: [drift] %s: at t = %.4f s the plant refused the parameters: %s\n",
                        sc->path, sc->drift[d].line, sil_drift_key((sil_drift_kind_t)d), t, eha_status_str(ps));
                return 1;
            }
            run->pp_now = run->pp_next;
        }
    }
    st = eha_plant_state(&run->plant);
    (void)eha_sensor_measure(&run->sensor, st->y_m, t, &y_meas);
    /* [sensor] delay_s: the controller sees the measurement of sensor_delay_ticks steps ago
     * (the first measurement until then) */
    dl->y_m[k % (sc->sensor_delay_ticks + 1)] = y_meas;
    y_ctl = dl->y_m[(k >= sc->sensor_delay_ticks ? k - sc->sensor_delay_ticks : 0) % (sc->sensor_delay_ticks + 1)];
    cs = ctl_step(&run->ctl, dtor(r * 1e3), dtor(rd * 1e3), dtor(rdd * 1e3), dtor(y_ctl * 1e3), &u, &tr);
    if (cs != ASSG_OK) {
        run->n_err++;
    }
    if (run->ctl.kind == SIL_CTL_ASSG || run->ctl.kind == SIL_CTL_ASSG_FF) {
        bound_time_step(&run->bt, &tr, dt);
    }
    /* [actuator] delay_s: the motor receives the command of actuator_delay_ticks steps ago (0 rpm until then) */
    dl->u_rpm[k % (sc->actuator_delay_ticks + 1)] = rtod(u);
    u_app = (k >= sc->actuator_delay_ticks)
                ? dl->u_rpm[(k - sc->actuator_delay_ticks) % (sc->actuator_delay_ticks + 1)]
                : 0.0;
    chatter_step(run, k, rtod(u));
    e = r - st->y_m;
    run->sq += e * e;
    if (fabs(r) >= 1e-3) {
        run->rel += fabs(e) / fabs(r);
        run->n_rel++;
    }
    if (fabs(e) > run->maxe) {
        run->maxe = fabs(e);
    }
    if (run->csv != NULL) {
        fprintf(run->csv,
                "%.6f,%.9g,%.9g,%.9g,%.6g,%.6g,%.6g,%.6g,%.9g,%.9g,%.6g,%.6g,%.6g,%.4g,%.9g,%.9g,%.9g,%.9g\n",
                t, r, st->y_m, e, rtod(u), st->p_head_pa * 1e-5, st->p_rod_pa * 1e-5, f_load, tr.pred_m,
                tr.pred_err_m, tr.kp, tr.ki, tr.kd, tr.delta, y_ctl, u_app, run->pp_now.bulk_modulus_pa,
                run->pp_now.mass_kg);
    }
    ps = eha_plant_step(&run->plant, u_app * SIL_RPM_TO_RAD_S, f_load, sil_dist_eval(sc, t), dt);
    if (ps != EHA_OK) {
        fprintf(stderr, "assg_sil: plant step at t = %.4f s failed: %s\n", t, eha_status_str(ps));
        return 1;
    }
    return 0;
}

/* a JSON string: '"' and '\\' escaped (the scenario reader admits printable ASCII only) */
static void json_str(const char *key, const char *v)
{
    printf("\"%s\": \"", key);
    for (; *v != '\0'; v++) {
        const unsigned char c = (unsigned char)*v;
        if (c == '"' || c == '\\') {
            printf("\\%c", c);
        } else if (c < 0x20u || c >= 0x7fu) {
            printf("\\u%04x", (unsigned)c);
        } else {
            putchar(c);
        }
    }
    printf("\"");
}

/* a JSON number with %.<digits>g, or null where it is undefined (not finite) */
static void json_num(const char *key, double x, int digits)
{
    if (isfinite(x)) {
        printf(", \"%s\": %.*g", key, digits, x);
    } else {
        printf(", \"%s\": null", key);
    }
}

/* the metrics as one JSON object on stdout; a metric the run does not define is null */
static void print_result(const sil_run_t *run, const char *ctl_name, long steps_run)
{
    const sil_scenario_t *sc = &run->sc;
    const sil_bound_time_t *bt = &run->bt;
    const eha_state_t *st = eha_plant_state(&run->plant);
    const double n = (double)run->n_steps; /* >= 1: the scenario reader refuses shorter runs */
    printf("{");
    json_str("scenario", sc->name);
    printf(", \"controller\": \"%s\", \"build\": \"%s\"", ctl_name, ASSG_FIXED ? "fixed" : "float");
    json_num("rmse_m", sqrt(run->sq / n), 9);
    /* the ARE averages |e| / |r| over the samples with |r| >= 1 mm: undefined without one */
    json_num("are_pct", run->n_rel > 0 ? 100.0 * run->rel / (double)run->n_rel : (double)NAN, 9);
    json_num("max_abs_err_m", run->maxe, 9);
    json_num("energy_j", st->acc.energy_hyd_j, 9);
    printf(", \"saturations\": %u, \"steps\": %ld, \"step_errors\": %ld", (unsigned)ctl_saturations(&run->ctl),
           run->n_steps, run->n_err);
    json_num("duration_s", n * run->dt, 6); /* the duration run: a whole number of control periods */
    json_num("u_hf_rms_rpm", sqrt(run->hf_sq / n), 9);
    json_num("u_tv_rpm_per_s", run->tv / (n * run->dt), 9);
    json_num("hf_corner_hz", run->fc_hz, 6);
    printf(", \"aborted\": %s, \"steps_run\": %ld", steps_run < run->n_steps ? "true" : "false", steps_run);
    printf(", \"sensor_delay_steps\": %ld, \"actuator_delay_steps\": %ld, \"drifting_params\": %d",
           sc->sensor_delay_ticks, sc->actuator_delay_ticks, sc->n_drift);
    if (run->ctl.kind == SIL_CTL_ASSG || run->ctl.kind == SIL_CTL_ASSG_FF) {
        /* eq. 21 in practice: seconds each adaptive gain sat at its [adapt] bounds */
        json_num("kp_at_min_s", bt->at_lo_s[0], 6);
        json_num("kp_at_max_s", bt->at_hi_s[0], 6);
        json_num("ki_at_min_s", bt->at_lo_s[1], 6);
        json_num("ki_at_max_s", bt->at_hi_s[1], 6);
        json_num("kd_at_min_s", bt->at_lo_s[2], 6);
        json_num("kd_at_max_s", bt->at_hi_s[2], 6);
    } else {
        printf(", \"kp_at_min_s\": null, \"kp_at_max_s\": null, \"ki_at_min_s\": null, \"ki_at_max_s\": null, "
               "\"kd_at_min_s\": null, \"kd_at_max_s\": null");
    }
    printf("}\n");
}

int main(int argc, char **argv)
{
    static sil_args_t args;
    static sil_run_t run; /* the scenario and the delay lines are large */
    long k;
    int rc;
    if (sil_replay_wanted(argc, argv)) {
        return sil_replay_main(argc, argv); /* --replay: the plant alone on a logged command (sil_replay.h) */
    }
    rc = parse_args(argc, argv, &args);
    if (rc != SIL_GO) {
        return rc;
    }
    if (args.want_fixed && !ASSG_FIXED) {
        return exec_fixed(argv);
    }
    rc = load_inputs(&args, &run);
    if (rc == 0) {
        rc = init_models(&args, &run);
    }
    if (rc != 0) {
        return rc;
    }
    for (k = 0; k < run.n_steps; k++) {
        if (run_step(&run, k) != 0) {
            if (run.csv != NULL) {
                fclose(run.csv);
            }
            return 1;
        }
        /* --abort-above: sq only grows, so sqrt(sq / n_steps) bounds the final RMSE from below */
        if (args.abort_above_m > 0.0 && run.sq > args.abort_above_m * args.abort_above_m * (double)run.n_steps) {
            k++;
            break;
        }
    }
    if (run.csv != NULL && fclose(run.csv) != 0) {
        fprintf(stderr, "assg_sil: error writing %s\n", args.csv_path);
        return 1;
    }
    print_result(&run, args.ctl_name, k);
    return 0;
}
