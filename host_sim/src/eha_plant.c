/*
 * EHA plant (eha_plant.h): paper eqs (1)-(4), Table 3, integrated with a
 * linearly implicit two-stage Rosenbrock/W-method (ROS2, Verwer et al. 1999)
 * and an active-set treatment of the piecewise-linear elements (valves, end
 * stops, vapour floor, pilot clamp).  A nominal sub-step (substep_max_s) is
 * halved, recursively, where its local error estimate exceeds the tolerance or
 * its active set does not settle (advance()).  See docs/plant.md.
 *
 * Integrated state x = [y, v, phi_H, phi_R, x_H, x_R]:
 *   phi = ln(rho / rho_ambient) = integral of dp / beta(p) is used instead of
 *   the pressure itself.  Eq (2) then reads  dphi/dt = (Q - dV/dt) / V,  the
 *   pressure is the closed-form inverse p(phi), and p >= p_vapour holds for
 *   every finite phi (the vapour floor is a property of p(phi), not a clamp).
 *   x_H, x_R are the pilot openings of the pilot-operated checks (0 for the
 *   literal valve set).
 * The motor speed omega follows its first-order, rate-limited servo in closed
 * form, so it is exact and never stiff.
 *
 * No OS calls, no heap, no static mutable data.
 */
#include "sim/eha_plant.h"

#include <math.h>
#include <stddef.h>
#include <string.h>

#define EHA_MAGIC 0x45484131u /* "EHA1" */

/* ROS2 (Verwer, Spee, Blom, Hundsdorfer, SIAM J. Sci. Comput. 20, 1999):
 * L-stable for gamma = 1 +- 1/sqrt(2); second order for ANY matrix in W
 * (W-method), so an approximate Jacobian costs accuracy only through its
 * effect on stability.  1 - 1/sqrt(2) has the smaller error constant. */
#define ROS2_GAMMA (1.0 - 0.70710678118654752440)

#define MAX_ATTEMPTS 4      /* one sub-step: first try + up to 3 region redos */
#define SPLIT_LEVELS ((unsigned)EHA_SPLIT_LEVELS) /* a sub-step is halved up to 2^6 parts */
#define SUBSTEP_SPLIT 1     /* substep(): not converged, nothing changed, split it */
/* Local error tolerances per sub-step (max norm of the ROS2 - embedded Euler
 * difference): 1 um, 1 mm/s, 0.02 bar (as phi: / bulk modulus), 1 % pilot.
 * Measured (docs/plant.md "Integration"): 10x looser saves 12 % of the
 * instructions and doubles the SIL's sub-step sensitivity. */
#ifndef TOL_Y_M
#define TOL_Y_M 1e-6
#endif
#ifndef TOL_V_M_S
#define TOL_V_M_S 1e-3
#endif
#ifndef TOL_P_PA
#define TOL_P_PA 2e3
#endif
#ifndef TOL_PILOT
#define TOL_PILOT 1e-2
#endif
#define VOLUME_FLOOR_FRACTION 0.01
#define CAVITATION_FLAG_FRACTION 1.0e-3
#define NX 6                /* y, v, phi_H, phi_R, x_H, x_R */

enum { H = 0, R = 1 };

/* ------------------------------------------------------------------------- */
/* status names                                                              */

const char *eha_status_str(int status)
{
    switch (status) {
    case EHA_OK:            return "ok";
    case EHA_ERR_NULL:      return "null pointer";
    case EHA_ERR_CONFIG:    return "invalid parameters";
    case EHA_ERR_NONFINITE: return "non-finite input";
    case EHA_ERR_RANGE:     return "input out of range";
    case EHA_ERR_STATE:     return "not initialised";
    case EHA_ERR_NUMERIC:   return "integrator produced a non-finite or non-physical state";
    case EHA_ERR_ARG:       return "argument out of domain";
    default:                return "unknown status";
    }
}

/* ------------------------------------------------------------------------- */
/* parameters                                                                */

int eha_params_default(eha_params_t *p)
{
    if (p == NULL) {
        return EHA_ERR_NULL;
    }
    memset(p, 0, sizeof(*p));
    /* Table 3, as printed */
    p->piston_diameter_m = 0.025;
    p->rod_diameter_m = 0.0125;
    p->stroke_m = 0.5;
    p->mass_kg = 10.0;
    p->viscous_n_s_per_m = 1000.0;
    p->endstop_stiffness_n_per_m = 200.0 * EHA_NM_PER_N_MM;
    p->check_crack_pa = 1.5 * EHA_PA_PER_BAR;
    p->check_gradient_m3_per_s_pa = 50.0 * EHA_M3S_PER_LPM_BAR;
    p->relief_crack_pa = 150.0 * EHA_PA_PER_BAR;
    p->relief_gradient_m3_per_s_pa = 500.0 * EHA_M3S_PER_LPM_BAR;
    p->pump_displacement_m3_per_rad = 100.0 * EHA_M3RAD_PER_CC_REV;
    p->motor_speed_limit_rad_s = 1000.0 * EHA_RADS_PER_RPM;
    /* FACTS.md candidates and engineering choices (docs/plant.md, params/eha_default.ini) */
    p->dead_volume_head_m3 = 2.0e-5;
    p->dead_volume_rod_m3 = 2.0e-5;
    p->cyl_leakage_m3_per_s_pa = 5.0e-13;
    p->coulomb_n = 0.0;
    p->stribeck_n = 0.0;
    p->stribeck_velocity_m_s = 0.01;
    p->friction_smooth_velocity_m_s = 0.001;
    p->endstop_damping_n_s_per_m = 0.0;
    p->ambient_pressure_pa = 1.01325 * EHA_PA_PER_BAR;
    p->bulk_modulus_pa = 1.0e9;
    p->free_air_fraction = 0.0;
    p->vapour_pressure_pa = 0.02 * EHA_PA_PER_BAR;
    p->charge_pressure_pa = 5.0 * EHA_PA_PER_BAR;
    p->valve_set = EHA_VALVES_POCV;
    p->pocv_pilot_ratio = 3.0;
    p->pocv_opening_range_pa = 5.0 * EHA_PA_PER_BAR;
    p->pocv_pilot_time_constant_s = 1.0e-3;
    p->pump_leakage_m3_per_s_pa = 5.0e-12;
    p->motor_time_constant_s = 0.01;
    p->motor_accel_limit_rad_s2 = 1.0e4;
    p->substep_max_s = 1.0e-3;
    return EHA_OK;
}

#define CHECK(cond, id, msg)              \
    do {                                  \
        if (!(cond)) {                    \
            *w = (id);                    \
            *y = (msg);                   \
            return EHA_ERR_CONFIG;        \
        }                                 \
    } while (0)

static int check_impl(const eha_params_t *p, eha_param_id_t *w, const char **y)
{
    const double *fields[] = {
        &p->piston_diameter_m, &p->rod_diameter_m, &p->stroke_m, &p->dead_volume_head_m3,
        &p->dead_volume_rod_m3, &p->cyl_leakage_m3_per_s_pa, &p->mass_kg, &p->viscous_n_s_per_m,
        &p->coulomb_n, &p->stribeck_n, &p->stribeck_velocity_m_s,
        &p->friction_smooth_velocity_m_s, &p->endstop_stiffness_n_per_m,
        &p->endstop_damping_n_s_per_m, &p->ambient_pressure_pa, &p->bulk_modulus_pa,
        &p->free_air_fraction, &p->vapour_pressure_pa, &p->charge_pressure_pa, NULL,
        &p->check_crack_pa, &p->check_gradient_m3_per_s_pa, &p->relief_crack_pa,
        &p->relief_gradient_m3_per_s_pa, &p->pocv_pilot_ratio, &p->pocv_opening_range_pa,
        &p->pocv_pilot_time_constant_s,
        &p->pump_displacement_m3_per_rad, &p->pump_leakage_m3_per_s_pa,
        &p->motor_time_constant_s, &p->motor_speed_limit_rad_s, &p->motor_accel_limit_rad_s2,
        &p->substep_max_s
    };
    size_t i;
    double a_h, a_r, over;

    for (i = 0; i < sizeof(fields) / sizeof(fields[0]); ++i) {
        if (fields[i] != NULL && !isfinite(*fields[i])) {
            *w = (eha_param_id_t)(i + 1u);
            *y = "not a finite number";
            return EHA_ERR_CONFIG;
        }
    }
    CHECK(p->piston_diameter_m > 0.0, EHA_P_PISTON_DIAMETER, "must be > 0");
    CHECK(p->rod_diameter_m > 0.0, EHA_P_ROD_DIAMETER, "must be > 0");
    CHECK(p->rod_diameter_m < p->piston_diameter_m, EHA_P_ROD_DIAMETER,
          "must be smaller than the piston diameter");
    CHECK(p->stroke_m > 0.0, EHA_P_STROKE, "must be > 0");
    CHECK(p->dead_volume_head_m3 > 0.0, EHA_P_DEAD_VOLUME_HEAD, "must be > 0");
    CHECK(p->dead_volume_rod_m3 > 0.0, EHA_P_DEAD_VOLUME_ROD, "must be > 0");
    CHECK(p->cyl_leakage_m3_per_s_pa >= 0.0, EHA_P_CYL_LEAKAGE, "must be >= 0");
    CHECK(p->mass_kg > 0.0, EHA_P_MASS, "must be > 0");
    CHECK(p->viscous_n_s_per_m >= 0.0, EHA_P_VISCOUS, "must be >= 0");
    CHECK(p->coulomb_n >= 0.0, EHA_P_COULOMB, "must be >= 0");
    CHECK(p->stribeck_n >= p->coulomb_n, EHA_P_STRIBECK,
          "break-away force must be >= the Coulomb force");
    CHECK(p->stribeck_velocity_m_s > 0.0, EHA_P_STRIBECK_VELOCITY, "must be > 0");
    CHECK(p->friction_smooth_velocity_m_s > 0.0, EHA_P_FRICTION_SMOOTH, "must be > 0");
    CHECK(p->endstop_stiffness_n_per_m > 0.0, EHA_P_ENDSTOP_STIFFNESS, "must be > 0");
    CHECK(p->endstop_damping_n_s_per_m >= 0.0, EHA_P_ENDSTOP_DAMPING, "must be >= 0");
    CHECK(p->ambient_pressure_pa > 0.0, EHA_P_AMBIENT_PRESSURE, "must be > 0 (absolute)");
    CHECK(p->bulk_modulus_pa > 0.0, EHA_P_BULK_MODULUS, "must be > 0");
    CHECK(p->free_air_fraction >= 0.0 && p->free_air_fraction < 0.5, EHA_P_FREE_AIR,
          "must be in [0, 0.5)");
    CHECK(p->vapour_pressure_pa >= 0.0, EHA_P_VAPOUR_PRESSURE, "must be >= 0 (absolute)");
    CHECK(p->vapour_pressure_pa < p->ambient_pressure_pa, EHA_P_VAPOUR_PRESSURE,
          "must be below the ambient pressure");
    CHECK(p->check_crack_pa >= 0.0, EHA_P_CHECK_CRACK, "must be >= 0");
    CHECK(p->charge_pressure_pa > p->vapour_pressure_pa + p->check_crack_pa,
          EHA_P_CHARGE_PRESSURE,
          "must exceed vapour pressure + check crack pressure, or the check valves "
          "could only open below the vapour pressure");
    CHECK(p->valve_set == EHA_VALVES_LITERAL || p->valve_set == EHA_VALVES_POCV,
          EHA_P_VALVE_SET, "must be literal or pocv");
    CHECK(p->check_gradient_m3_per_s_pa > 0.0, EHA_P_CHECK_GRADIENT, "must be > 0");
    CHECK(p->relief_crack_pa > p->check_crack_pa, EHA_P_RELIEF_CRACK,
          "must be greater than the check crack pressure");
    CHECK(p->relief_gradient_m3_per_s_pa > 0.0, EHA_P_RELIEF_GRADIENT, "must be > 0");
    CHECK(p->pocv_pilot_ratio > 0.0, EHA_P_POCV_PILOT_RATIO, "must be > 0");
    CHECK(p->pocv_opening_range_pa > 0.0, EHA_P_POCV_OPENING_RANGE, "must be > 0");
    CHECK(p->pocv_pilot_time_constant_s > 0.0, EHA_P_POCV_PILOT_TIME, "must be > 0");
    CHECK(p->pump_displacement_m3_per_rad > 0.0, EHA_P_PUMP_DISPLACEMENT, "must be > 0");
    CHECK(p->pump_leakage_m3_per_s_pa >= 0.0, EHA_P_PUMP_LEAKAGE, "must be >= 0");
    CHECK(p->motor_time_constant_s > 0.0, EHA_P_MOTOR_TIME_CONSTANT, "must be > 0");
    CHECK(p->motor_speed_limit_rad_s > 0.0, EHA_P_MOTOR_SPEED_LIMIT, "must be > 0");
    CHECK(p->motor_accel_limit_rad_s2 > 0.0, EHA_P_MOTOR_ACCEL_LIMIT, "must be > 0");
    CHECK(p->substep_max_s > 0.0 && p->substep_max_s <= 0.01, EHA_P_SUBSTEP_MAX,
          "must be in (0, 0.01] s");
    /* The penalty end stop lets the piston pass the stroke end; the chamber
     * being squeezed must keep a positive volume up to the relief pressure. */
    a_h = 0.25 * EHA_PI * p->piston_diameter_m * p->piston_diameter_m;
    a_r = a_h - 0.25 * EHA_PI * p->rod_diameter_m * p->rod_diameter_m;
    over = (p->charge_pressure_pa + p->relief_crack_pa) * a_r / p->endstop_stiffness_n_per_m;
    CHECK(p->dead_volume_head_m3 > a_h * over, EHA_P_DEAD_VOLUME_HEAD,
          "too small: the end-stop overtravel at relief pressure would empty the head chamber");
    over = (p->charge_pressure_pa + p->relief_crack_pa) * a_h / p->endstop_stiffness_n_per_m;
    CHECK(p->dead_volume_rod_m3 > a_r * over, EHA_P_DEAD_VOLUME_ROD,
          "too small: the end-stop overtravel at relief pressure would empty the rod chamber");
    return EHA_OK;
}
#undef CHECK

int eha_params_check(const eha_params_t *p, eha_param_id_t *which, const char **why)
{
    eha_param_id_t w = EHA_P_NONE;
    const char *y = "ok";
    int st;
    if (p == NULL) {
        st = EHA_ERR_NULL;
        y = "null parameter set";
    } else {
        st = check_impl(p, &w, &y);
    }
    if (which != NULL) {
        *which = w;
    }
    if (why != NULL) {
        *why = y;
    }
    return st;
}

/* ------------------------------------------------------------------------- */
/* regions of the piecewise-linear elements                                  */
/*
 * Valves, end stops, the vapour floor (constant-beta fluid) and the pilot
 * target clamp are piecewise linear.  Each sub-step is integrated with every
 * element FORCED into one region (its affine law and exact partials), and is
 * accepted when the end state lies in the same regions (an active-set
 * iteration).  Within the forced regions f and J agree, so the W-method never
 * sees a stiff term that its matrix lacks.
 */
enum { REG_CLOSED = 0, REG_CHECK = 1, REG_PILOT = 2 };   /* valves (relief: 0/1) */
enum { PIL_ZERO = 0, PIL_RAMP = 1, PIL_ONE = 2 };         /* pilot target clamp */

/* regions_t and eval_t (everything one evaluation of the right-hand side
 * produces) are declared in eha_plant.h as eha_regions_t and eha_eval_t: the
 * instance keeps the last evaluation of a call for the next one. */
typedef eha_regions_t regions_t;
typedef eha_eval_t eval_t;



static int regions_equal(const regions_t *a, const regions_t *b)
{
    /* nine signed chars, no padding */
    return memcmp(a, b, sizeof(*a)) == 0;
}

/* For an element that flips back and forth at its kink: the stiffer side. */
static void regions_merge_stiff(regions_t *f, const regions_t *n)
{
    int i;
    for (i = 0; i < 4; ++i) {
        if (f->valve[i] != n->valve[i]) {
            f->valve[i] = (f->valve[i] == REG_CHECK || n->valve[i] == REG_CHECK) ? REG_CHECK
                                                                                : REG_PILOT;
        }
    }
    if (f->stop != n->stop) {
        f->stop = (f->stop != 0) ? f->stop : n->stop;
    }
    for (i = 0; i < 2; ++i) {
        if (f->liq[i] != n->liq[i]) {
            f->liq[i] = 1;
        }
        if (f->pilot[i] != n->pilot[i]) {
            f->pilot[i] = PIL_RAMP;
        }
    }
}



/* ------------------------------------------------------------------------- */
/* fluid: phi <-> p                                                          */
/*
 * Compressibility of liquid + free air (isothermal gas whose partial pressure
 * is p - p_vap, volume fraction x_a at ambient):
 *     1/beta(p) = 1/beta_0 + c / s^2,   s = p - p_vap,  c = x_a (p_amb - p_vap).
 * phi(p) = integral from p_amb of dp/beta = (p - p_amb)/beta_0 + c/s_a - c/s.
 * With c = 0 the inverse is p = max(p_vap, p_amb + beta_0 phi): constant
 * beta_e as in eq (2), and phi below the floor measures the vapour volume.
 */
static double phi_of_p(const eha_plant_t *pl, double p)
{
    const double b0 = pl->p.bulk_modulus_pa;
    const double s_a = pl->p.ambient_pressure_pa - pl->p.vapour_pressure_pa;
    const double c = pl->air_c_pa;
    double phi = (p - pl->p.ambient_pressure_pa) / b0;
    if (c > 0.0) {
        phi += c / s_a - c / (p - pl->p.vapour_pressure_pa);
    }
    return phi;
}

/* p(phi); *liq = natural region; force_liq < 0: natural, else forced branch */
static inline void p_of_phi(const eha_plant_t *pl, double phi, int force_liq, double *p,
                            double *beta, int *liq)
{
    const double b0 = pl->p.bulk_modulus_pa;
    const double pv = pl->p.vapour_pressure_pa;
    const double c = pl->air_c_pa;
    double s;
    if (c > 0.0) {
        const double s_a = pl->p.ambient_pressure_pa - pv;
        const double bb = b0 * (c / s_a - s_a / b0 - phi); /* s^2 + bb s - c b0 = 0 */
        const double root = sqrt(bb * bb + 4.0 * c * b0);
        s = (bb >= 0.0) ? (2.0 * c * b0) / (bb + root) : 0.5 * (root - bb);
        *beta = b0 * s * s / (s * s + c * b0);
        *liq = 1;
        *p = pv + s;
        return;
    }
    s = pl->s_amb_pa + b0 * phi;
    *liq = (s > 0.0);
    if (force_liq < 0) {
        force_liq = *liq;
    }
    if (force_liq) {
        *beta = b0;
        *p = pv + s;
    } else {
        *beta = 0.0;
        *p = pv;
    }
}

/* ------------------------------------------------------------------------- */
/* motor servo: domega/dt = clamp((w_c - omega)/tau, -a, a), exact solution  */

static double motor_advance(double w0, double wc, double tau, double amax, double h,
                            double decay)
{
    const double e = wc - w0;
    const double ae = fabs(e);
    const double knee = amax * tau;
    double t1, w1;
    if (ae <= knee) {
        const double r = e * decay;
        /* flush a negligible residual (no subnormal tail) */
        return (fabs(r) < 1e-12 * (1.0 + fabs(wc))) ? wc : wc - r;
    }
    t1 = (ae - knee) / amax;            /* duration of the rate-limited ramp */
    if (h <= t1) {
        return w0 + ((e > 0.0) ? amax : -amax) * h;
    }
    w1 = wc - ((e > 0.0) ? knee : -knee);
    return wc - (wc - w1) * exp(-(h - t1) / tau);
}

/* ------------------------------------------------------------------------- */
/* valves, eq (3)                                                            */
/*
 * check (v1, v2), tank -> chamber:     q = g_c max(0, dp - dp_c),     dp = p_t - p_ch
 * relief (v3, v4), chamber -> tank:    q = g_r max(0, dp - dp_r),     dp = p_ch - p_t
 * pilot-operated check (POCV):         q = g_c max(dp - dp_c, x dp)   (any sign of dp)
 *     x = pilot opening in [0, 1], a state with first-order lag towards
 *     x_s = clamp((k_p (p_pilot - p_t) - (p_ch - p_t) - dp_c) / range, 0, 1),
 *     p_pilot = the other chamber.  With x = 0 it is the plain check law.
 */
/* The region of a check valve (v1, v2) with pilot opening x; dp = p_t - p_ch, chk = dp - dp_c. */
static int check_region(double dp, double chk, double x)
{
    if (chk > 0.0 && chk >= x * dp) {
        return REG_CHECK;           /* seat lifted by the flow itself */
    }
    return (x > 0.0) ? REG_PILOT : REG_CLOSED; /* pilot-lifted: orifice, both ways */
}

/* The flow of a check valve in region reg: q, dq/dp_ch (*dq) and dq/dx (*dqx). */
static void check_flow(double g, int reg, double dp, double chk, double x, double *q,
                       double *dq, double *dqx)
{
    if (reg == REG_CHECK) {
        *q = g * chk;               /* g (dp - dp_c) */
        *dq = -g;
        *dqx = 0.0;
    } else if (reg == REG_PILOT) {
        *q = g * x * dp;
        *dq = -g * x;
        *dqx = g * dp;
    } else {
        *q = 0.0;
        *dq = 0.0;
        *dqx = 0.0;
    }
}

/* control variable u of the POCV on chamber pch, piloted by ppilot */
static double pilot_u(const eha_plant_t *pl, double pch, double ppilot)
{
    const eha_params_t *p = &pl->p;
    const double pt = p->charge_pressure_pa;
    return (p->pocv_pilot_ratio * (ppilot - pt) - (pch - pt) - p->check_crack_pa) * pl->inv_range;
}

static int pilot_region(double u)
{
    return (u >= 1.0) ? PIL_ONE : ((u > 0.0) ? PIL_RAMP : PIL_ZERO);
}

/* ------------------------------------------------------------------------- */
/* right-hand side                                                           */

/* chamber volumes, eq (2), with their floors */
static void eval_volumes(const eha_plant_t *pl, double y, eval_t *e)
{
    const eha_params_t *p = &pl->p;
    const double a_h = pl->a_head_m2, a_r = pl->a_rod_m2;
    double vh, vr;

    /* chamber volumes, eq (2): V01 + A_H y and (paper V02 - A_R y) with y = 0
     * at full retraction -> rod dead volume + A_R (stroke - y) */
    vh = p->dead_volume_head_m3 + a_h * y;
    e->dvol_dy[H] = a_h;
    if (vh < pl->v_floor_head_m3) {
        vh = pl->v_floor_head_m3;
        e->dvol_dy[H] = 0.0;
        e->vfloor = 1u;
    }
    vr = p->dead_volume_rod_m3 + a_r * (p->stroke_m - y);
    e->dvol_dy[R] = -a_r;
    if (vr < pl->v_floor_rod_m3) {
        vr = pl->v_floor_rod_m3;
        e->dvol_dy[R] = 0.0;
        e->vfloor = 1u;
    }
    e->vol[H] = vh;
    e->vol[R] = vr;
    e->ivol[H] = 1.0 / vh;
    e->ivol[R] = 1.0 / vr;
}

/* POCV pilot openings: first-order lag towards the clamped target */
static void eval_pilots(const eha_plant_t *pl, const double x[NX], const regions_t *force, eval_t *e)
{
    const eha_params_t *p = &pl->p;

    e->dxs[0][0] = e->dxs[0][1] = e->dxs[1][0] = e->dxs[1][1] = 0.0;
    if (p->valve_set == EHA_VALVES_POCV) {
        int i;
#pragma GCC unroll 8
        for (i = 0; i < 2; ++i) {
            const int ch = i, pil = 1 - i;
            const double u = pilot_u(pl, e->p[ch], e->p[pil]);
            const int nat = pilot_region(u);
            const int r = force ? force->pilot[i] : nat;
            double xs = 0.0;
            e->nat.pilot[i] = (signed char)nat;
            e->used.pilot[i] = (signed char)r;
            if (r == PIL_ONE) {
                xs = 1.0;
            } else if (r == PIL_RAMP) {
                xs = u;
                e->dxs[i][ch] = -pl->inv_range;
                e->dxs[i][pil] = p->pocv_pilot_ratio * pl->inv_range;
            }
            e->x[i] = x[4 + i];
            e->d[4 + i] = (xs - x[4 + i]) * pl->inv_tau_pilot;
        }
    } else {
        e->x[H] = e->x[R] = 0.0;
        e->d[4] = e->d[5] = 0.0;
        e->nat.pilot[0] = e->nat.pilot[1] = PIL_ZERO;
        e->used.pilot[0] = e->used.pilot[1] = PIL_ZERO;
    }
}

/* The flow of a relief valve (v3, v4) in region reg, and dq/dp_ch; ex = p_ch - p_t - dp_r. */
static void relief_flow(double g, int reg, double ex, double *q, double *dq)
{
    if (reg != REG_CLOSED) {
        *q = g * ex;
        *dq = g;
    } else {
        *q = 0.0;
        *dq = 0.0;
    }
}

/* the valve network, eq (3): regions, flows and their partials (each valve's
 * flow depends on its own chamber's pressure and, for v1/v2, its pilot) */
static void eval_valves(const eha_params_t *p, const regions_t *force, eval_t *e)
{
    const double pt = p->charge_pressure_pa;
    const double g_c = p->check_gradient_m3_per_s_pa, g_r = p->relief_gradient_m3_per_s_pa;
    /* check valves v1, v2: dp = p_t - p_ch, chk = dp - dp_c */
    const double dph = pt - e->p[H], dpr = pt - e->p[R];
    const double chh = dph - p->check_crack_pa, chr = dpr - p->check_crack_pa;
    /* relief valves v3, v4: p_ch - p_t - dp_r */
    const double exh = e->p[H] - pt - p->relief_crack_pa;
    const double exr = e->p[R] - pt - p->relief_crack_pa;
    regions_t *u = &e->used;

    e->nat.valve[0] = (signed char)check_region(dph, chh, e->x[H]);
    e->nat.valve[1] = (signed char)check_region(dpr, chr, e->x[R]);
    e->nat.valve[2] = (signed char)(exh > 0.0);
    e->nat.valve[3] = (signed char)(exr > 0.0);
    if (force) {
        memcpy(u->valve, force->valve, sizeof(u->valve));
        u->liq[H] = force->liq[H];
        u->liq[R] = force->liq[R];
    } else {
        memcpy(u->valve, e->nat.valve, sizeof(u->valve));
        u->liq[H] = e->nat.liq[H];
        u->liq[R] = e->nat.liq[R];
    }
    check_flow(g_c, u->valve[0], dph, chh, e->x[H], &e->q[0], &e->dq[0], &e->dqx[0]);
    check_flow(g_c, u->valve[1], dpr, chr, e->x[R], &e->q[1], &e->dq[1], &e->dqx[1]);
    relief_flow(g_r, u->valve[2], exh, &e->q[2], &e->dq[2]);
    relief_flow(g_r, u->valve[3], exr, &e->q[3], &e->dq[3]);
}

/* friction: viscous (Table 3) + optional Coulomb/Stribeck, tanh-regularised */
static void eval_friction(const eha_params_t *p, double v, eval_t *e)
{
    e->ffr = p->viscous_n_s_per_m * v;
    e->dffr_dv = p->viscous_n_s_per_m;
    if (p->stribeck_n > 0.0) {
        const double r = v / p->stribeck_velocity_m_s;
        const double ex = exp(-r * r);
        const double lvl = p->coulomb_n + (p->stribeck_n - p->coulomb_n) * ex;
        const double th = tanh(v / p->friction_smooth_velocity_m_s);
        e->ffr += lvl * th;
        e->dffr_dv += lvl * (1.0 - th * th) / p->friction_smooth_velocity_m_s +
                      th * (p->stribeck_n - p->coulomb_n) * ex * (-2.0 * r / p->stribeck_velocity_m_s);
    }
}

/* penalty end stops at 0 and stroke; the natural force only pushes */
static void eval_endstops(const eha_params_t *p, double y, double v, const regions_t *force, eval_t *e)
{
    double f_lo, f_hi;

    f_lo = -p->endstop_stiffness_n_per_m * y - p->endstop_damping_n_s_per_m * v;
    f_hi = -p->endstop_stiffness_n_per_m * (y - p->stroke_m) - p->endstop_damping_n_s_per_m * v;
    e->beyond = (y < 0.0) ? -1 : ((y > p->stroke_m) ? 1 : 0);
    e->nat.stop = (signed char)((y < 0.0 && f_lo > 0.0) ? -1 : ((y > p->stroke_m && f_hi < 0.0) ? 1 : 0));
    e->used.stop = force ? force->stop : e->nat.stop;
    if (e->used.stop != 0) {
        e->fes = (e->used.stop < 0) ? f_lo : f_hi;
        e->dfes_dy = -p->endstop_stiffness_n_per_m;
        e->dfes_dv = -p->endstop_damping_n_s_per_m;
    } else {
        e->fes = 0.0;
        e->dfes_dy = 0.0;
        e->dfes_dv = 0.0;
    }
}

static void evaluate(const eha_plant_t *pl, const double x[NX], double omega, double f_ext,
                     const regions_t *force, eval_t *e)
{
    const eha_params_t *p = &pl->p;
    const double a_h = pl->a_head_m2, a_r = pl->a_rod_m2;
    const double y = x[0], v = x[1];
    double dph, qh, qr, fp;

    e->vfloor = 0u;
    {
        int lh, lr;
        p_of_phi(pl, x[2], force ? force->liq[H] : -1, &e->p[H], &e->beta[H], &lh);
        p_of_phi(pl, x[3], force ? force->liq[R] : -1, &e->p[R], &e->beta[R], &lr);
        e->nat.liq[H] = (signed char)lh;
        e->nat.liq[R] = (signed char)lr;
    }

    eval_volumes(pl, y, e);        /* chamber volumes, eq (2) */
    eval_pilots(pl, x, force, e);  /* POCV pilot openings */
    eval_valves(p, force, e);      /* valve network, eq (3) */

    /* pump, eq (4), and cylinder leakage */
    dph = e->p[H] - e->p[R];
    e->disp = p->pump_displacement_m3_per_rad * omega;
    e->qpl = p->pump_leakage_m3_per_s_pa * dph;
    e->qp = e->disp - e->qpl;
    e->qcl = p->cyl_leakage_m3_per_s_pa * dph;

    /* eq (3) with Q_PH = -Q_PR = Q_pump, and eq (2) in phi form */
    qh = e->qp + e->q[0] - e->q[2] - e->qcl;
    qr = -e->qp + e->q[1] - e->q[3] + e->qcl;
    e->d[2] = (qh - a_h * v) * e->ivol[H];
    e->d[3] = (qr + a_r * v) * e->ivol[R];

    eval_friction(p, v, e);          /* viscous + Coulomb/Stribeck */
    eval_endstops(p, y, v, force, e); /* penalty end stops */

    /* eq (1): m y'' = pH A_H - pR A_R - F - friction + end stop (absolute
     * pressures: ambient acts on the rod cross-section A_H - A_R) */
    fp = e->p[H] * a_h - e->p[R] * a_r - p->ambient_pressure_pa * (a_h - a_r);
    e->fp = fp;
    e->d[0] = v;
    e->d[1] = (fp - f_ext - e->ffr + e->fes) * pl->inv_mass;
}

/* J = df/dx of the affine-in-regions model at e (all partials from e): its
 * non-zero entries, j[r][c] named jrc (j01 = 1). */
typedef struct {
    double j10, j11, j12, j13;
    double j20, j21, j22, j23, j24;
    double j30, j31, j32, j33, j35;
    double j42, j43, j44, j52, j53, j55;
} jac_t;

static void jacobian(const eha_plant_t *pl, const eval_t *e, jac_t *j)
{
    const eha_params_t *p = &pl->p;
    const double a_h = pl->a_head_m2, a_r = pl->a_rod_m2;
    const double kl = p->pump_leakage_m3_per_s_pa + p->cyl_leakage_m3_per_s_pa;
    const double im = pl->inv_mass;
    /* a valve's flow depends on its own chamber only: the cross terms are the leakages */
    const double dqh_dh = -kl + e->dq[0] - e->dq[2];
    const double dqh_dr = kl;
    const double dqr_dh = kl;
    const double dqr_dr = -kl + e->dq[1] - e->dq[3];
    const double bh = e->beta[H], br = e->beta[R];
    const double ivh = e->ivol[H], ivr = e->ivol[R];
    j->j10 = e->dfes_dy * im;
    j->j11 = (e->dfes_dv - e->dffr_dv) * im;
    j->j12 = a_h * bh * im;
    j->j13 = -a_r * br * im;
    j->j20 = -e->d[2] * e->dvol_dy[H] * ivh;
    j->j21 = -a_h * ivh;
    j->j22 = dqh_dh * bh * ivh;
    j->j23 = dqh_dr * br * ivh;
    j->j24 = e->dqx[0] * ivh;
    j->j30 = -e->d[3] * e->dvol_dy[R] * ivr;
    j->j31 = a_r * ivr;
    j->j32 = dqr_dh * bh * ivr;
    j->j33 = dqr_dr * br * ivr;
    j->j35 = e->dqx[1] * ivr;
    if (p->valve_set == EHA_VALVES_POCV) {
        const double it = pl->inv_tau_pilot;
        j->j42 = e->dxs[H][H] * bh * it;
        j->j43 = e->dxs[H][R] * br * it;
        j->j44 = -it;
        j->j52 = e->dxs[R][H] * bh * it;
        j->j53 = e->dxs[R][R] * br * it;
        j->j55 = -it;
    } else {
        j->j42 = j->j43 = j->j44 = j->j52 = j->j53 = j->j55 = 0.0;
    }
}

/* LU with partial pivoting (in place). */
static int lu_factor(double a[NX][NX], int piv[NX])
{
    int i, k, r;
    for (k = 0; k < NX; ++k) {
        double big = fabs(a[k][k]);
        int pr = k;
        for (r = k + 1; r < NX; ++r) {
            if (fabs(a[r][k]) > big) {
                big = fabs(a[r][k]);
                pr = r;
            }
        }
        if (!(big > 0.0) || !isfinite(big)) {
            return EHA_ERR_NUMERIC;
        }
        piv[k] = pr;
        if (pr != k) {
            for (i = 0; i < NX; ++i) {
                const double t = a[k][i];
                a[k][i] = a[pr][i];
                a[pr][i] = t;
            }
        }
        for (r = k + 1; r < NX; ++r) {
            const double f = a[r][k] / a[k][k];
            a[r][k] = f;
            if (f != 0.0) {
                for (i = k + 1; i < NX; ++i) {
                    a[r][i] -= f * a[k][i];
                }
            }
        }
    }
    return EHA_OK;
}

static void lu_solve(double a[NX][NX], const int piv[NX], double b[NX])
{
    int i, k;
    /* P b first: the factorisation swapped whole rows, L included (LAPACK order) */
    for (k = 0; k < NX; ++k) {
        if (piv[k] != k) {
            const double t = b[k];
            b[k] = b[piv[k]];
            b[piv[k]] = t;
        }
    }
    for (k = 0; k < NX; ++k) {
        for (i = k + 1; i < NX; ++i) {
            b[i] -= a[i][k] * b[k];
        }
    }
    for (k = NX - 1; k >= 0; --k) {
        for (i = k + 1; i < NX; ++i) {
            b[k] -= a[k][i] * b[i];
        }
        b[k] /= a[k][k];
    }
}

/*
 * W = I - c J exploits J's sparsity: y (row 0: dy/dt = v) and the two pilot
 * openings (rows 4, 5: first-order lags driven by the pressures) are
 * eliminated analytically, leaving a 3x3 system in (v, phi_H, phi_R) that is
 * solved with its adjugate.  The pivoted 6x6 LU is the fallback if that 3x3
 * is (numerically) singular.
 */
typedef struct {
    int reduced;
    double c;
    jac_t j;                    /* J, filled by jacobian() */
    double d4i, d5i;            /* 1 / (1 - c j44), 1 / (1 - c j55) */
    double c10, c20, c30, c24, c35; /* c j10, c j20, c j30, c j24 d4i, c j35 d5i */
    double mi[3][3];
    double lu[NX][NX];
    int piv[NX];
} wsolve_t;

static int w_prepare(wsolve_t *w, double c)
{
    const jac_t *j = &w->j;
    double m[3][3], det, scale;
    int i, k;
    w->c = c;
    w->d4i = 1.0 / (1.0 - c * j->j44);
    w->d5i = 1.0 / (1.0 - c * j->j55);
    w->c10 = c * j->j10;
    w->c20 = c * j->j20;
    w->c30 = c * j->j30;
    w->c24 = c * j->j24 * w->d4i;
    w->c35 = c * j->j35 * w->d5i;
    m[0][0] = 1.0 - c * j->j11 - c * c * j->j10;
    m[0][1] = -c * j->j12;
    m[0][2] = -c * j->j13;
    m[1][0] = -c * c * j->j20 - c * j->j21;
    m[1][1] = 1.0 - c * j->j22 - c * c * j->j24 * j->j42 * w->d4i;
    m[1][2] = -c * j->j23 - c * c * j->j24 * j->j43 * w->d4i;
    m[2][0] = -c * c * j->j30 - c * j->j31;
    m[2][1] = -c * j->j32 - c * c * j->j35 * j->j52 * w->d5i;
    m[2][2] = 1.0 - c * j->j33 - c * c * j->j35 * j->j53 * w->d5i;
    w->mi[0][0] = m[1][1] * m[2][2] - m[1][2] * m[2][1];
    w->mi[0][1] = m[0][2] * m[2][1] - m[0][1] * m[2][2];
    w->mi[0][2] = m[0][1] * m[1][2] - m[0][2] * m[1][1];
    w->mi[1][0] = m[1][2] * m[2][0] - m[1][0] * m[2][2];
    w->mi[1][1] = m[0][0] * m[2][2] - m[0][2] * m[2][0];
    w->mi[1][2] = m[0][2] * m[1][0] - m[0][0] * m[1][2];
    w->mi[2][0] = m[1][0] * m[2][1] - m[1][1] * m[2][0];
    w->mi[2][1] = m[0][1] * m[2][0] - m[0][0] * m[2][1];
    w->mi[2][2] = m[0][0] * m[1][1] - m[0][1] * m[1][0];
    det = m[0][0] * w->mi[0][0] + m[0][1] * w->mi[1][0] + m[0][2] * w->mi[2][0];
    scale = 1.0;
#pragma GCC unroll 8
    for (i = 0; i < 3; ++i) {
        scale *= fabs(m[i][0]) + fabs(m[i][1]) + fabs(m[i][2]);
    }
    if (isfinite(det) && fabs(det) > 1e-9 * scale) {
        const double di = 1.0 / det;
#pragma GCC unroll 8
        for (i = 0; i < 3; ++i) {
            for (k = 0; k < 3; ++k) {
                w->mi[i][k] *= di;
            }
        }
        w->reduced = 1;
        return EHA_OK;
    }
    /* fallback: generic pivoted LU of W */
    w->reduced = 0;
    {
        double jf[NX][NX];
        memset(jf, 0, sizeof(jf));
        jf[0][1] = 1.0;
        jf[1][0] = j->j10;
        jf[1][1] = j->j11;
        jf[1][2] = j->j12;
        jf[1][3] = j->j13;
        jf[2][0] = j->j20;
        jf[2][1] = j->j21;
        jf[2][2] = j->j22;
        jf[2][3] = j->j23;
        jf[2][4] = j->j24;
        jf[3][0] = j->j30;
        jf[3][1] = j->j31;
        jf[3][2] = j->j32;
        jf[3][3] = j->j33;
        jf[3][5] = j->j35;
        jf[4][2] = j->j42;
        jf[4][3] = j->j43;
        jf[4][4] = j->j44;
        jf[5][2] = j->j52;
        jf[5][3] = j->j53;
        jf[5][5] = j->j55;
        for (i = 0; i < NX; ++i) {
            for (k = 0; k < NX; ++k) {
                w->lu[i][k] = ((i == k) ? 1.0 : 0.0) - c * jf[i][k];
            }
        }
    }
    return lu_factor(w->lu, w->piv);
}

static void w_solve(const wsolve_t *w, double r[NX])
{
    double s0, s1, s2, k1, k2, k3;
    const double c = w->c;
    if (!w->reduced) {
        lu_solve((double (*)[NX])w->lu, w->piv, r);
        return;
    }
    s0 = r[1] + w->c10 * r[0];
    s1 = r[2] + w->c20 * r[0] + w->c24 * r[4];
    s2 = r[3] + w->c30 * r[0] + w->c35 * r[5];
    k1 = w->mi[0][0] * s0 + w->mi[0][1] * s1 + w->mi[0][2] * s2;
    k2 = w->mi[1][0] * s0 + w->mi[1][1] * s1 + w->mi[1][2] * s2;
    k3 = w->mi[2][0] * s0 + w->mi[2][1] * s1 + w->mi[2][2] * s2;
    r[0] = r[0] + c * k1;
    r[4] = (r[4] + c * (w->j.j42 * k2 + w->j.j43 * k3)) * w->d4i;
    r[5] = (r[5] + c * (w->j.j52 * k2 + w->j.j53 * k3)) * w->d5i;
    r[1] = k1;
    r[2] = k2;
    r[3] = k3;
}

/* ------------------------------------------------------------------------- */
/* bookkeeping                                                               */

static void publish(eha_plant_t *pl, const eval_t *e)
{
    eha_state_t *s = &pl->s;
    int i;
    s->p_head_pa = e->p[H];
    s->p_rod_pa = e->p[R];
    s->vol_head_m3 = e->vol[H];
    s->vol_rod_m3 = e->vol[R];
#pragma GCC unroll 8
    for (i = 0; i < 4; ++i) {
        s->q_valve_m3_s[i] = e->q[i];
    }
    s->q_pump_m3_s = e->qp;
    s->q_pump_leak_m3_s = e->qpl;
    s->q_cyl_leak_m3_s = e->qcl;
    s->power_hyd_w = (e->p[H] - e->p[R]) * e->qp;
    s->f_endstop_n = e->fes;
    s->f_friction_n = e->ffr;
    s->pocv_opening[H] = e->x[H];
    s->pocv_opening[R] = e->x[R];
    s->endstop = e->beyond;
    if (e->vfloor) {
        s->flags |= EHA_FLAG_VOLUME_FLOOR;
    }
    {
        const double lim = CAVITATION_FLAG_FRACTION *
                           (pl->p.ambient_pressure_pa - pl->p.vapour_pressure_pa);
        if (e->p[H] - pl->p.vapour_pressure_pa <= lim || e->p[R] - pl->p.vapour_pressure_pa <= lim) {
            s->flags |= EHA_FLAG_CAVITATION;
        }
    }
}

/* Trapezoidal quadrature of the powers and open times over one sub-step. */
static void accumulate_energy(eha_plant_t *pl, const eval_t *a, const eval_t *b, double h)
{
    eha_counters_t *c = &pl->s.acc;
    const double pt = pl->p.charge_pressure_pa;
    const double hh = 0.5 * h;
    const double dpa = a->p[H] - a->p[R], dpb = b->p[H] - b->p[R];
    int i;
    c->energy_hyd_j += hh * (fabs(dpa * a->qp) + fabs(dpb * b->qp));
    c->energy_shaft_j += hh * (fabs(dpa * a->disp) + fabs(dpb * b->disp));
    c->energy_valve_j[0] += hh * (fabs((pt - a->p[H]) * a->q[0]) + fabs((pt - b->p[H]) * b->q[0]));
    c->energy_valve_j[1] += hh * (fabs((pt - a->p[R]) * a->q[1]) + fabs((pt - b->p[R]) * b->q[1]));
    c->energy_valve_j[2] += hh * (fabs((a->p[H] - pt) * a->q[2]) + fabs((b->p[H] - pt) * b->q[2]));
    c->energy_valve_j[3] += hh * (fabs((a->p[R] - pt) * a->q[3]) + fabs((b->p[R] - pt) * b->q[3]));
#pragma GCC unroll 8
    for (i = 0; i < 4; ++i) {
        if (b->q[i] != 0.0) {
            c->time_valve_open_s[i] += h;
        }
    }
    if (b->beyond != 0) {
        c->time_endstop_s += h;
    }
}

/*
 * Volume counters as extra ODE components C' = F(x) (valve flows, D omega,
 * leakages), integrated by the SAME ROS2 stages as the state (augmented
 * system; the counters do not feed back, so W gains a lower block row):
 *   k1_C = F(x_n) + gamma h dF/dx k1,   k2_C = F(x_s) - 2 k1_C + gamma h dF/dx k2,
 *   C_{n+1} = C_n + h (3/2 k1_C + 1/2 k2_C).
 * The bookkeeping then matches the state's own mass balance, also while a
 * stiff valve is open (a trapezoid of the end-point flows does not).
 */
#define NF 7 /* q_v1..q_v4, D omega, pump leakage, cylinder leakage */

static void flow_vector(const eval_t *e, double f[NF])
{
    int i;
#pragma GCC unroll 8
    for (i = 0; i < 4; ++i) {
        f[i] = e->q[i];
    }
    f[4] = e->disp;
    f[5] = e->qpl;
    f[6] = e->qcl;
}

static void flow_times(const eha_plant_t *pl, const eval_t *e, const double k[NX], double out[NF])
{
    const double dph = e->beta[H] * k[2], dpr = e->beta[R] * k[3];
    out[0] = e->dq[0] * dph + e->dqx[0] * k[4];
    out[1] = e->dq[1] * dpr + e->dqx[1] * k[5];
    out[2] = e->dq[2] * dph;
    out[3] = e->dq[3] * dpr;
    out[4] = 0.0;
    out[5] = pl->p.pump_leakage_m3_per_s_pa * (dph - dpr);
    out[6] = pl->p.cyl_leakage_m3_per_s_pa * (dph - dpr);
}

static void accumulate_volumes(eha_plant_t *pl, const eval_t *e0, const eval_t *es,
                               const double k1[NX], const double k2[NX], double h)
{
    /* h (3/2 k1c + 1/2 k2c) = h/2 (F(x_n) + F(x_s) + gamma h dF/dx (k1 + k2)) */
    eha_counters_t *c = &pl->s.acc;
    const double gh = ROS2_GAMMA * h, hh = 0.5 * h;
    double f0[NF], fs[NF], jk[NF], ks[NX], d[NF];
    int i;
#pragma GCC unroll 8
    for (i = 0; i < NX; ++i) {
        ks[i] = k1[i] + k2[i];
    }
    flow_vector(e0, f0);
    flow_vector(es, fs);
    flow_times(pl, e0, ks, jk);
#pragma GCC unroll 8
    for (i = 0; i < NF; ++i) {
        d[i] = hh * (f0[i] + fs[i] + gh * jk[i]);
    }
#pragma GCC unroll 8
    for (i = 0; i < 4; ++i) {
        c->vol_valve_m3[i] += d[i];
    }
    c->vol_displacement_m3 += d[4];
    c->vol_pump_leak_m3 += d[5];
    c->vol_cyl_leak_m3 += d[6];
    c->vol_pump_m3 += d[4] - d[5]; /* eq (4) */
}

/* local error estimate: ROS2 against its embedded first-order solution
 * x0 + h k1, i.e. h (k1 + k2) / 2, within the tolerance of every state (a
 * NaN estimate fails: the step is halved, and at the deepest level, where
 * the estimate is not tested, the finiteness check refuses it) */
static int error_ok(const eha_plant_t *pl, double h, const double k1[NX], const double k2[NX])
{
    int i, ok = 1;
#pragma GCC unroll 8
    for (i = 0; i < NX; ++i) {
        ok &= (fabs(h * 0.5 * (k1[i] + k2[i])) <= pl->tol[i]);
    }
    return ok;
}

/* ------------------------------------------------------------------------- */
/* one ROS2 sub-step                                                         */
/*
 *   W = I - gamma h J
 *   W k1 = f(t_n, x_n)
 *   W k2 = f(t_n + h, x_n + h k1) - 2 k1
 *   x_{n+1} = x_n + h (3/2 k1 + 1/2 k2)
 * omega enters through f at the stage times (exact servo solution).
 */
static int substep(eha_plant_t *pl, double h, double wcmd, double f_ext, double decay,
                   int may_split, const eval_t *e0, eval_t *e1)
{
    eha_state_t *s = &pl->s;
    const double x0[NX] = { s->y_m, s->v_m_s, pl->phi_head, pl->phi_rod, pl->pilot[H],
                            pl->pilot[R] };
    const double w0 = s->omega_rad_s;
    const double w1 = motor_advance(w0, wcmd, pl->p.motor_time_constant_s,
                                    pl->p.motor_accel_limit_rad_s2, h, decay);
    const double gh = ROS2_GAMMA * h;
    regions_t force = e0->nat;
    eval_t e0f, es;
    const eval_t *start = e0;   /* the step start evaluated in the forced regions */
    double x1[NX], k1[NX], k2[NX];
    int attempt, i, consistent = 0;

    for (attempt = 0; attempt < MAX_ATTEMPTS; ++attempt) {
        double xs[NX];
        wsolve_t w;
        jacobian(pl, start, &w.j);
        if (w_prepare(&w, gh) != EHA_OK) {
            return EHA_ERR_NUMERIC;
        }
#pragma GCC unroll 8
        for (i = 0; i < NX; ++i) {
            k1[i] = start->d[i];
        }
        w_solve(&w, k1);
#pragma GCC unroll 8
        for (i = 0; i < NX; ++i) {
            xs[i] = x0[i] + h * k1[i];
        }
        evaluate(pl, xs, w1, f_ext, &force, &es);
#pragma GCC unroll 8
        for (i = 0; i < NX; ++i) {
            k2[i] = es.d[i] - 2.0 * k1[i];
        }
        w_solve(&w, k2);
#pragma GCC unroll 8
        for (i = 0; i < NX; ++i) {
            x1[i] = x0[i] + h * (1.5 * k1[i] + 0.5 * k2[i]);
        }
        if (may_split && !error_ok(pl, h, k1, k2)) {
            return SUBSTEP_SPLIT;
        }
        evaluate(pl, x1, w1, f_ext, &force, e1);
        if (regions_equal(&e1->nat, &force)) {
            consistent = 1;
            break;
        }
        if (attempt + 1 == MAX_ATTEMPTS) {
            break;
        }
        /* redo in the regions the end state lies in; an element that flips
         * back to where it started sits on its kink: take its stiffer side */
        s->redos++;
        if (attempt >= 1) {
            regions_merge_stiff(&force, &e1->nat);
        } else {
            force = e1->nat;
        }
        evaluate(pl, x0, w0, f_ext, &force, &e0f);
        start = &e0f;
    }
    if (may_split) {
        /* Several elements switch within this sub-step and the active set
         * did not settle: nothing is committed, the caller halves the step
         * (as it does for an attempt whose error estimate is too large,
         * tested above before the end evaluation). */
        if (!consistent) {
            return SUBSTEP_SPLIT;
        }
    }
#pragma GCC unroll 8
    for (i = 0; i < NX; ++i) {
        if (!isfinite(x1[i])) {
            return EHA_ERR_NUMERIC;
        }
    }
    /* the flows the integrator used: forced-region start, stage and end */
    accumulate_volumes(pl, start, &es, k1, k2, h);
    accumulate_energy(pl, start, e1, h);
    /* The pilot openings are bounded by construction (targets in [0, 1]); keep
     * them there exactly, and flush decays below 1e-12 to 0 so that they never
     * reach subnormal numbers (slow arithmetic). */
#pragma GCC unroll 8
    for (i = 4; i < NX; ++i) {
        const double c = (x1[i] < 1e-12) ? 0.0 : ((x1[i] > 1.0) ? 1.0 : x1[i]);
        if (c != x1[i]) {
            x1[i] = c;
            consistent = 0; /* e1 must be re-evaluated at the clamped state */
        }
    }
    s->y_m = x1[0];
    s->v_m_s = x1[1];
    pl->phi_head = x1[2];
    pl->phi_rod = x1[3];
    pl->pilot[H] = x1[4];
    pl->pilot[R] = x1[5];
    s->omega_rad_s = w1;
    s->substeps++;
    if (!regions_equal(&e1->nat, &e1->used)) {
        s->flags |= EHA_FLAG_KINK_STEP;
    }
    /* the next step starts from the natural evaluation at x1 (e1 already is
     * one when its forced regions were the natural ones) */
    if (!consistent) {
        evaluate(pl, x1, w1, f_ext, NULL, e1);
    }
    return EHA_OK;
}

/*
 * One nominal sub-step of length hn: a single ROS2 step, or, where its active
 * set does not converge, halves of it (recursively, at most SPLIT_LEVELS deep,
 * walked in order with an integer position in units of hn / 2^SPLIT_LEVELS).
 * At the deepest level a non-converged step is accepted as before (flag
 * EHA_FLAG_KINK_STEP).  *cur holds the natural evaluation at the current
 * state; the two buffers are swapped per accepted step.
 */
static int advance(eha_plant_t *pl, double hn, double wcmd, double f_ext, eval_t **cur,
                   eval_t **nxt)
{
    const uint32_t whole = 1u << SPLIT_LEVELS;
    uint32_t pos = 0u;
    unsigned lvl = (pl->lvl_hint > 0 && pl->lvl_hint <= EHA_SPLIT_LEVELS) ? (unsigned)pl->lvl_hint : 0u;
    unsigned deepest = 0u;
    if (hn != pl->dec_h) {
        int l;
        for (l = 0; l <= EHA_SPLIT_LEVELS; ++l) {
            pl->hlev[l] = ldexp(hn, -l); /* exact: a power-of-two scaling */
            pl->dec[l] = exp(-pl->hlev[l] / pl->p.motor_time_constant_s);
        }
        pl->dec_h = hn;
    }
    while (pos < whole) {
        const uint32_t len = whole >> lvl;
        const double hl = pl->hlev[lvl];
        const int st = substep(pl, hl, wcmd, f_ext, pl->dec[lvl], lvl < SPLIT_LEVELS, *cur, *nxt);
        if (st == SUBSTEP_SPLIT && lvl < SPLIT_LEVELS) {
            ++lvl;
            continue;
        }
        if (st != EHA_OK) {
            return st;
        }
        {
            eval_t *t = *cur;
            *cur = *nxt;
            *nxt = t;
        }
        if (lvl > deepest) {
            deepest = lvl;
        }
        pos += len;
        /* back up while the position closes the parent's interval */
        while (lvl > 0u && (pos & ((whole >> (lvl - 1u)) - 1u)) == 0u) {
            --lvl;
        }
    }
    /* the next interval starts one level above the deepest one needed here */
    pl->lvl_hint = (deepest > 0u) ? (int)deepest - 1 : 0;
    return EHA_OK;
}

/* ------------------------------------------------------------------------- */
/* public API                                                                */

static void derive(eha_plant_t *pl)
{
    const eha_params_t *p = &pl->p;
    pl->a_head_m2 = 0.25 * EHA_PI * p->piston_diameter_m * p->piston_diameter_m;
    pl->a_rod_m2 = pl->a_head_m2 - 0.25 * EHA_PI * p->rod_diameter_m * p->rod_diameter_m;
    pl->v_floor_head_m3 = VOLUME_FLOOR_FRACTION * p->dead_volume_head_m3;
    pl->v_floor_rod_m3 = VOLUME_FLOOR_FRACTION * p->dead_volume_rod_m3;
    pl->air_c_pa = p->free_air_fraction * (p->ambient_pressure_pa - p->vapour_pressure_pa);
    pl->s_amb_pa = p->ambient_pressure_pa - p->vapour_pressure_pa;
    pl->inv_mass = 1.0 / p->mass_kg;
    pl->inv_tau_pilot = 1.0 / p->pocv_pilot_time_constant_s;
    pl->inv_range = 1.0 / p->pocv_opening_range_pa;
    /* local error tolerances of a sub-step, per state (advance()) */
    pl->tol[0] = TOL_Y_M;
    pl->tol[1] = TOL_V_M_S;
    pl->tol[2] = TOL_P_PA / p->bulk_modulus_pa;
    pl->tol[3] = TOL_P_PA / p->bulk_modulus_pa;
    pl->tol[4] = TOL_PILOT;
    pl->tol[5] = TOL_PILOT;
    pl->dec_h = 0.0; /* motor decay table: recomputed on the next step */
}

/* POCV pilot openings at rest: their static targets at the current pressures. */
static void settle_pilots(eha_plant_t *pl, double ph, double pr)
{
    if (pl->p.valve_set == EHA_VALVES_POCV) {
        const double uh = pilot_u(pl, ph, pr), ur = pilot_u(pl, pr, ph);
        pl->pilot[H] = (uh >= 1.0) ? 1.0 : ((uh > 0.0) ? uh : 0.0);
        pl->pilot[R] = (ur >= 1.0) ? 1.0 : ((ur > 0.0) ? ur : 0.0);
    } else {
        pl->pilot[H] = 0.0;
        pl->pilot[R] = 0.0;
    }
}

static void refresh_outputs(eha_plant_t *pl, double f_ext)
{
    const double x[NX] = { pl->s.y_m, pl->s.v_m_s, pl->phi_head, pl->phi_rod, pl->pilot[H],
                           pl->pilot[R] };
    eval_t *e = &pl->ev[pl->ev_cur];
    evaluate(pl, x, pl->s.omega_rad_s, f_ext, NULL, e);
    publish(pl, e);
    pl->ev_ok = 1; /* the next step starts from it */
}

int eha_plant_equilibrium(const eha_params_t *p, double f_load_n, double *p_head_pa,
                          double *p_rod_pa)
{
    double a_h, a_r, pt, ph, pr;
    if (p == NULL || p_head_pa == NULL || p_rod_pa == NULL) {
        return EHA_ERR_NULL;
    }
    if (!isfinite(f_load_n)) {
        return EHA_ERR_NONFINITE;
    }
    if (eha_params_check(p, NULL, NULL) != EHA_OK) {
        return EHA_ERR_CONFIG;
    }
    a_h = 0.25 * EHA_PI * p->piston_diameter_m * p->piston_diameter_m;
    a_r = a_h - 0.25 * EHA_PI * p->rod_diameter_m * p->rod_diameter_m;
    pt = p->charge_pressure_pa;
    /* eq (1) at rest: pH A_H - pR A_R - p_amb (A_H - A_R) = F */
    ph = (f_load_n + pt * a_r + p->ambient_pressure_pa * (a_h - a_r)) / a_h;
    pr = pt;
    if (ph < pt) {
        ph = pt;
        pr = (pt * a_h - p->ambient_pressure_pa * (a_h - a_r) - f_load_n) / a_r;
    }
    if (ph > pt + p->relief_crack_pa || pr > pt + p->relief_crack_pa) {
        return EHA_ERR_RANGE; /* the load cannot be held below the relief pressure */
    }
    *p_head_pa = ph;
    *p_rod_pa = pr;
    return EHA_OK;
}

int eha_plant_init(eha_plant_t *plant, const eha_params_t *p, double y0_m)
{
    double ph, pr;
    if (plant == NULL || p == NULL) {
        return EHA_ERR_NULL;
    }
    memset(plant, 0, sizeof(*plant));
    if (eha_params_check(p, NULL, NULL) != EHA_OK) {
        return EHA_ERR_CONFIG;
    }
    if (!isfinite(y0_m)) {
        return EHA_ERR_NONFINITE;
    }
    if (y0_m < 0.0 || y0_m > p->stroke_m) {
        return EHA_ERR_RANGE;
    }
    plant->p = *p;
    derive(plant);
    if (eha_plant_equilibrium(p, 0.0, &ph, &pr) != EHA_OK) {
        return EHA_ERR_CONFIG;
    }
    plant->s.y_m = y0_m;
    plant->phi_head = phi_of_p(plant, ph);
    plant->phi_rod = phi_of_p(plant, pr);
    settle_pilots(plant, ph, pr);
    plant->magic = EHA_MAGIC;
    refresh_outputs(plant, 0.0);
    plant->s.flags = 0u;
    return EHA_OK;
}

int eha_plant_set_state(eha_plant_t *plant, double y_m, double v_m_s, double p_head_pa,
                        double p_rod_pa, double omega_rad_s)
{
    double margin;
    if (plant == NULL) {
        return EHA_ERR_NULL;
    }
    if (plant->magic != EHA_MAGIC) {
        return EHA_ERR_STATE;
    }
    if (!isfinite(y_m) || !isfinite(v_m_s) || !isfinite(p_head_pa) || !isfinite(p_rod_pa) ||
        !isfinite(omega_rad_s)) {
        return EHA_ERR_NONFINITE;
    }
    margin = 0.1 * plant->p.stroke_m;
    if (y_m < -margin || y_m > plant->p.stroke_m + margin ||
        p_head_pa <= plant->p.vapour_pressure_pa || p_rod_pa <= plant->p.vapour_pressure_pa) {
        return EHA_ERR_RANGE;
    }
    plant->s.y_m = y_m;
    plant->s.v_m_s = v_m_s;
    plant->s.omega_rad_s = omega_rad_s;
    plant->phi_head = phi_of_p(plant, p_head_pa);
    plant->phi_rod = phi_of_p(plant, p_rod_pa);
    settle_pilots(plant, p_head_pa, p_rod_pa);
    plant->lvl_hint = 0;
    refresh_outputs(plant, 0.0);
    return EHA_OK;
}

int eha_plant_set_params(eha_plant_t *plant, const eha_params_t *p)
{
    double ph, pr;
    if (plant == NULL || p == NULL) {
        return EHA_ERR_NULL;
    }
    if (plant->magic != EHA_MAGIC) {
        return EHA_ERR_STATE;
    }
    if (eha_params_check(p, NULL, NULL) != EHA_OK) {
        return EHA_ERR_CONFIG;
    }
    if (p->piston_diameter_m != plant->p.piston_diameter_m ||
        p->rod_diameter_m != plant->p.rod_diameter_m || p->stroke_m != plant->p.stroke_m ||
        p->dead_volume_head_m3 != plant->p.dead_volume_head_m3 ||
        p->dead_volume_rod_m3 != plant->p.dead_volume_rod_m3 ||
        p->valve_set != plant->p.valve_set || p->substep_max_s != plant->p.substep_max_s) {
        return EHA_ERR_ARG;
    }
    /* the pressures are continuous across the change; the densities follow */
    ph = plant->s.p_head_pa;
    pr = plant->s.p_rod_pa;
    plant->p = *p;
    derive(plant);
    plant->phi_head = phi_of_p(plant, ph);
    plant->phi_rod = phi_of_p(plant, pr);
    refresh_outputs(plant, 0.0);
    return EHA_OK;
}

int eha_plant_reset_counters(eha_plant_t *plant)
{
    if (plant == NULL) {
        return EHA_ERR_NULL;
    }
    if (plant->magic != EHA_MAGIC) {
        return EHA_ERR_STATE;
    }
    memset(&plant->s.acc, 0, sizeof(plant->s.acc));
    plant->s.flags = 0u;
    return EHA_OK;
}

int eha_plant_step(eha_plant_t *plant, double omega_cmd_rad_s, double f_load_n,
                   double f_dist_n, double dt_s)
{
    eha_state_t saved;
    double saved_x[4];
    eval_t *cur, *nxt;
    double h, wcmd, lim, f_ext, nd;
    int saved_hint;
    uint32_t n, i;
    if (plant == NULL) {
        return EHA_ERR_NULL;
    }
    if (plant->magic != EHA_MAGIC) {
        return EHA_ERR_STATE;
    }
    if (!isfinite(omega_cmd_rad_s) || !isfinite(f_load_n) || !isfinite(f_dist_n) ||
        !isfinite(dt_s)) {
        return EHA_ERR_NONFINITE;
    }
    if (!(dt_s > 0.0) || dt_s > 1.0) {
        return EHA_ERR_RANGE;
    }
    nd = ceil(dt_s / plant->p.substep_max_s * (1.0 - 1e-12));
    n = (nd < 1.0) ? 1u : (uint32_t)nd;
    h = dt_s / (double)n;
    lim = plant->p.motor_speed_limit_rad_s;
    wcmd = omega_cmd_rad_s;
    saved = plant->s;
    saved_x[0] = plant->phi_head;
    saved_x[1] = plant->phi_rod;
    saved_x[2] = plant->pilot[H];
    saved_x[3] = plant->pilot[R];
    saved_hint = plant->lvl_hint;
    if (wcmd > lim || wcmd < -lim) {
        wcmd = (wcmd > 0.0) ? lim : -lim;
        plant->s.flags |= EHA_FLAG_SPEED_LIMIT;
    }
    f_ext = f_load_n + f_dist_n;
    cur = &plant->ev[plant->ev_cur];
    nxt = &plant->ev[1 - plant->ev_cur];
    if (plant->ev_ok) {
        /* the last call ended with the natural evaluation at this state; only
         * the external force of eq (1) is new */
        cur->d[1] = (cur->fp - f_ext - cur->ffr + cur->fes) * plant->inv_mass;
    } else {
        const double x[NX] = { plant->s.y_m, plant->s.v_m_s, plant->phi_head, plant->phi_rod,
                               plant->pilot[H], plant->pilot[R] };
        evaluate(plant, x, plant->s.omega_rad_s, f_ext, NULL, cur);
    }
    plant->ev_ok = 0; /* set again when the call succeeds */
    for (i = 0; i < n; ++i) {
        if (advance(plant, h, wcmd, f_ext, &cur, &nxt) != EHA_OK) {
            plant->s = saved;
            plant->phi_head = saved_x[0];
            plant->phi_rod = saved_x[1];
            plant->pilot[H] = saved_x[2];
            plant->pilot[R] = saved_x[3];
            plant->lvl_hint = saved_hint;
            return EHA_ERR_NUMERIC;
        }
    }
    plant->s.omega_cmd_rad_s = wcmd;
    plant->s.t_s = saved.t_s + dt_s;
    publish(plant, cur);
    plant->ev_cur = (cur == &plant->ev[0]) ? 0 : 1;
    /* Physical-domain guard: the end stops hold the piston within centimetres
     * of the stroke (the relief force over the contact stiffness is < 0.04 m)
     * and the relief valves cap the pressures near 150 bar; a state far
     * outside that means the integration broke down (seen with violently
     * chattering commands in the sweep).  Refuse it instead of publishing it. */
    if (!(plant->s.y_m > -0.2 * plant->p.stroke_m && plant->s.y_m < 1.2 * plant->p.stroke_m) ||
        !(plant->s.p_head_pa < 10.0 * plant->p.relief_crack_pa) ||
        !(plant->s.p_rod_pa < 10.0 * plant->p.relief_crack_pa)) {
        plant->s = saved;
        plant->phi_head = saved_x[0];
        plant->phi_rod = saved_x[1];
        plant->pilot[H] = saved_x[2];
        plant->pilot[R] = saved_x[3];
        plant->lvl_hint = saved_hint;
        return EHA_ERR_NUMERIC;
    }
    plant->ev_ok = 1;
    return EHA_OK;
}

const eha_state_t *eha_plant_state(const eha_plant_t *plant)
{
    if (plant == NULL || plant->magic != EHA_MAGIC) {
        return NULL;
    }
    return &plant->s;
}

int eha_plant_get_state(const eha_plant_t *plant, eha_state_t *out)
{
    if (plant == NULL || out == NULL) {
        return EHA_ERR_NULL;
    }
    if (plant->magic != EHA_MAGIC) {
        return EHA_ERR_STATE;
    }
    *out = plant->s;
    return EHA_OK;
}

int eha_plant_bulk_modulus(const eha_plant_t *plant, double p_pa, double *beta_pa)
{
    double pp;
    if (plant == NULL || beta_pa == NULL) {
        return EHA_ERR_NULL;
    }
    if (plant->magic != EHA_MAGIC) {
        return EHA_ERR_STATE;
    }
    if (!isfinite(p_pa)) {
        return EHA_ERR_NONFINITE;
    }
    if (p_pa <= plant->p.vapour_pressure_pa) {
        *beta_pa = 0.0;
        return EHA_OK;
    }
    {
        int liq;
        p_of_phi(plant, phi_of_p(plant, p_pa), -1, &pp, beta_pa, &liq);
    }
    return EHA_OK;
}
