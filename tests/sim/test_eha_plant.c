/*
 * Behavioural tests of the EHA plant (host_sim/src/eha_plant.c).
 *
 * Every expected number is derived from the physics in docs/plant.md (force
 * and flow balances, valve laws, the servo's closed form), never copied from a
 * previous run.  The accuracy against an independent stiff reference is in
 * tests/python/test_plant_crosscheck.py.
 */
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <stdint.h>
#include <cmocka.h>

#include <math.h>
#include <string.h>

#include "sim/eha_plant.h"

#define PI EHA_PI

typedef struct {
    double a_h, a_r, pt, d, kl;
} geo_t;

static geo_t geometry(const eha_params_t *p)
{
    geo_t g;
    g.a_h = 0.25 * PI * p->piston_diameter_m * p->piston_diameter_m;
    g.a_r = g.a_h - 0.25 * PI * p->rod_diameter_m * p->rod_diameter_m;
    g.pt = p->charge_pressure_pa;
    g.d = p->pump_displacement_m3_per_rad;
    g.kl = p->pump_leakage_m3_per_s_pa + p->cyl_leakage_m3_per_s_pa;
    return g;
}

static void run(eha_plant_t *pl, double t, double w, double f, double dt)
{
    long k, n = (long)(t / dt + 0.5);
    for (k = 0; k < n; ++k) {
        assert_int_equal(eha_plant_step(pl, w, f, 0.0, dt), EHA_OK);
    }
}

/* ------------------------------------------------------------------------- */

static void test_params_default_should_pass_check(void **state)
{
    eha_params_t p;
    eha_param_id_t which = EHA_P_COUNT;
    const char *why = NULL;
    (void)state;
    assert_int_equal(eha_params_default(&p), EHA_OK);
    assert_int_equal(eha_params_check(&p, &which, &why), EHA_OK);
    assert_int_equal(which, EHA_P_NONE);
    assert_int_equal(p.valve_set, EHA_VALVES_POCV);
    /* Table 3 conversions */
    assert_true(fabs(p.check_gradient_m3_per_s_pa / (50.0 * 1.6667e-10) - 1.0) < 1e-4);
    assert_true(fabs(p.pump_displacement_m3_per_rad * 2.0 * PI - 100e-6) < 1e-18);
    assert_true(fabs(p.endstop_stiffness_n_per_m - 2.0e5) < 1e-9);
}

static void test_params_check_should_name_the_culprit(void **state)
{
    eha_params_t p;
    eha_param_id_t which;
    const char *why;
    (void)state;
    eha_params_default(&p);
    p.mass_kg = -1.0;
    assert_int_equal(eha_params_check(&p, &which, &why), EHA_ERR_CONFIG);
    assert_int_equal(which, EHA_P_MASS);

    eha_params_default(&p);
    p.relief_crack_pa = p.check_crack_pa * 0.5;
    assert_int_equal(eha_params_check(&p, &which, &why), EHA_ERR_CONFIG);
    assert_int_equal(which, EHA_P_RELIEF_CRACK);

    eha_params_default(&p);
    p.rod_diameter_m = p.piston_diameter_m;
    assert_int_equal(eha_params_check(&p, &which, &why), EHA_ERR_CONFIG);
    assert_int_equal(which, EHA_P_ROD_DIAMETER);

    eha_params_default(&p);
    p.bulk_modulus_pa = (double)NAN;
    assert_int_equal(eha_params_check(&p, &which, &why), EHA_ERR_CONFIG);
    assert_int_equal(which, EHA_P_BULK_MODULUS);

    /* 1e-5 m3 cannot hold the end-stop overtravel at relief pressure:
     * (p_t + 150 bar) A_R / k * A_H = 1.40e-5 m3 > 1e-5 */
    eha_params_default(&p);
    p.dead_volume_head_m3 = 1e-5;
    assert_int_equal(eha_params_check(&p, &which, &why), EHA_ERR_CONFIG);
    assert_int_equal(which, EHA_P_DEAD_VOLUME_HEAD);

    eha_params_default(&p);
    p.charge_pressure_pa = p.check_crack_pa; /* check could only open below vacuum */
    assert_int_equal(eha_params_check(&p, &which, &why), EHA_ERR_CONFIG);
    assert_int_equal(which, EHA_P_CHARGE_PRESSURE);
    assert_int_equal(eha_params_check(NULL, NULL, NULL), EHA_ERR_NULL);
}

static void test_api_should_reject_bad_arguments(void **state)
{
    eha_params_t p;
    eha_plant_t pl;
    eha_state_t st;
    double a, b;
    (void)state;
    eha_params_default(&p);
    memset(&pl, 0, sizeof(pl));
    assert_int_equal(eha_plant_step(&pl, 0.0, 0.0, 0.0, 1e-3), EHA_ERR_STATE);
    assert_null(eha_plant_state(&pl));
    assert_int_equal(eha_plant_init(NULL, &p, 0.1), EHA_ERR_NULL);
    assert_int_equal(eha_plant_init(&pl, NULL, 0.1), EHA_ERR_NULL);
    assert_int_equal(eha_plant_init(&pl, &p, -0.1), EHA_ERR_RANGE);
    assert_int_equal(eha_plant_init(&pl, &p, (double)NAN), EHA_ERR_NONFINITE);
    p.mass_kg = 0.0;
    assert_int_equal(eha_plant_init(&pl, &p, 0.1), EHA_ERR_CONFIG);
    eha_params_default(&p);
    assert_int_equal(eha_plant_init(&pl, &p, 0.1), EHA_OK);
    assert_int_equal(eha_plant_step(NULL, 0.0, 0.0, 0.0, 1e-3), EHA_ERR_NULL);
    assert_int_equal(eha_plant_step(&pl, (double)NAN, 0.0, 0.0, 1e-3), EHA_ERR_NONFINITE);
    assert_int_equal(eha_plant_step(&pl, 0.0, (double)INFINITY, 0.0, 1e-3), EHA_ERR_NONFINITE);
    assert_int_equal(eha_plant_step(&pl, 0.0, 0.0, 0.0, 0.0), EHA_ERR_RANGE);
    assert_int_equal(eha_plant_step(&pl, 0.0, 0.0, 0.0, -1e-3), EHA_ERR_RANGE);
    assert_int_equal(eha_plant_step(&pl, 0.0, 0.0, 0.0, 2.0), EHA_ERR_RANGE);
    assert_int_equal(eha_plant_set_state(&pl, 0.1, 0.0, p.vapour_pressure_pa, 5e5, 0.0),
                     EHA_ERR_RANGE);
    assert_int_equal(eha_plant_set_state(&pl, 0.1, (double)NAN, 5e5, 5e5, 0.0), EHA_ERR_NONFINITE);
    assert_int_equal(eha_plant_get_state(&pl, NULL), EHA_ERR_NULL);
    assert_int_equal(eha_plant_get_state(&pl, &st), EHA_OK);
    assert_int_equal(eha_plant_equilibrium(&p, (double)NAN, &a, &b), EHA_ERR_NONFINITE);
    assert_int_equal(eha_plant_equilibrium(&p, 1e6, &a, &b), EHA_ERR_RANGE);
    assert_string_equal(eha_status_str(EHA_ERR_NUMERIC),
                        "integrator produced a non-finite or non-physical state");
}

/* The zero-load start: balanced by eq (1), both valves closed, at rest. */
static void test_init_should_start_in_static_balance(void **state)
{
    eha_params_t p;
    eha_plant_t pl;
    const eha_state_t *s;
    geo_t g;
    double f;
    (void)state;
    eha_params_default(&p);
    g = geometry(&p);
    assert_int_equal(eha_plant_init(&pl, &p, 0.25), EHA_OK);
    s = eha_plant_state(&pl);
    assert_non_null(s);
    f = s->p_head_pa * g.a_h - s->p_rod_pa * g.a_r - p.ambient_pressure_pa * (g.a_h - g.a_r);
    assert_true(fabs(f) < 1e-9);
    assert_true(fabs(s->p_head_pa - g.pt) < 1e-6); /* lower side at charge pressure */
    assert_true(s->q_valve_m3_s[0] == 0.0 && s->q_valve_m3_s[2] == 0.0 && s->q_valve_m3_s[3] == 0.0);
}

/*
 * Held load, motor stopped: the piston creeps only as fast as the internal
 * leakages (pump k_leak + cylinder C_i, flow q_L = k (pH - pR)) allow.
 *  - literal set, no valve open: quasi-static on the force balance,
 *      v = -q_L (C_R A_H + C_H A_R) / (C_R A_H^2 + C_H A_R^2),  C = V / beta;
 *  - POCV set: the POCV of the unloaded side is piloted open by the loaded
 *    side and holds it at p_t, so v = -q_L / A_loaded.
 * (The literal set is checked with the load pushing in: pulling, the head side
 * falls to its check-valve crack within the run.)
 *  - no leakage: no creep at all.
 */
static void creep_case(eha_valve_set_t vs, double f_load, int no_leak)
{
    eha_params_t p;
    eha_plant_t pl;
    const eha_state_t *s;
    double ph, pr, ql, v_pred, beta;
    geo_t g;
    eha_params_default(&p);
    p.valve_set = vs;
    if (no_leak) {
        p.pump_leakage_m3_per_s_pa = 0.0;
        p.cyl_leakage_m3_per_s_pa = 0.0;
    }
    g = geometry(&p);
    assert_int_equal(eha_plant_init(&pl, &p, 0.25), EHA_OK);
    assert_int_equal(eha_plant_equilibrium(&p, f_load, &ph, &pr), EHA_OK);
    assert_int_equal(eha_plant_set_state(&pl, 0.25, 0.0, ph, pr, 0.0), EHA_OK);
    run(&pl, 0.3, 0.0, f_load, 1e-3);
    s = eha_plant_state(&pl);
    assert_int_equal(eha_plant_bulk_modulus(&pl, s->p_head_pa, &beta), EHA_OK);
    ql = g.kl * (s->p_head_pa - s->p_rod_pa);
    if (no_leak) {
        assert_true(fabs(s->v_m_s) < 1e-9);
        assert_true(fabs(s->y_m - 0.25) < 1e-9);
        return;
    }
    if (vs == EHA_VALVES_POCV) {
        /* the unloaded side is held at p_t by its piloted-open POCV */
        const int head_loaded = s->p_head_pa > s->p_rod_pa;
        v_pred = -ql / (head_loaded ? g.a_h : g.a_r);
        assert_true(fabs((head_loaded ? s->p_rod_pa : s->p_head_pa) - g.pt) < 0.01 * 1e5);
    } else {
        const double ch = s->vol_head_m3 / beta, cr = s->vol_rod_m3 / beta;
        v_pred = -ql * (cr * g.a_h + ch * g.a_r) / (cr * g.a_h * g.a_h + ch * g.a_r * g.a_r);
        assert_true(s->q_valve_m3_s[0] == 0.0 && s->q_valve_m3_s[1] == 0.0);
    }
    assert_true(fabs(v_pred) > 1e-4); /* the case is not trivially zero */
    assert_true(fabs(s->v_m_s - v_pred) < 0.02 * fabs(v_pred));
    /* still balanced: acceleration term negligible against the pressure forces */
    {
        const double f = s->p_head_pa * g.a_h - s->p_rod_pa * g.a_r -
                         p.ambient_pressure_pa * (g.a_h - g.a_r) - f_load - s->f_friction_n;
        assert_true(fabs(f) < 0.5);
    }
}

static void test_held_load_should_creep_only_by_leakage(void **state)
{
    (void)state;
    creep_case(EHA_VALVES_LITERAL, 200.0, 0);
    creep_case(EHA_VALVES_POCV, 200.0, 0);
    creep_case(EHA_VALVES_POCV, -200.0, 0);
    creep_case(EHA_VALVES_LITERAL, 200.0, 1);
    creep_case(EHA_VALVES_POCV, 200.0, 1);
}

/*
 * Pump into the upper end stop: the head-side relief caps the pressure at
 *   p_t + dp_relief + Q / g_relief,  Q = D w - k_L (pH - pR)  (piston at rest),
 * the peak never exceeds p_t + dp_relief + max(D w + A_H v) / g_relief, and the
 * piston passes the stroke end by the end-stop deflection of the force balance.
 */
static void relief_case(eha_valve_set_t vs)
{
    eha_params_t p;
    eha_plant_t pl;
    const eha_state_t *s;
    const double w = 20.0, dt = 1e-3;
    double ph_max = 0.0, v_max = 0.0, ph_pred, bound, over_pred;
    long k;
    geo_t g;
    eha_params_default(&p);
    p.valve_set = vs;
    g = geometry(&p);
    assert_int_equal(eha_plant_init(&pl, &p, 0.45), EHA_OK);
    for (k = 0; k < 600; ++k) {
        assert_int_equal(eha_plant_step(&pl, w, 0.0, 0.0, dt), EHA_OK);
        s = eha_plant_state(&pl);
        ph_max = fmax(ph_max, s->p_head_pa);
        v_max = fmax(v_max, s->v_m_s);
    }
    s = eha_plant_state(&pl);
    assert_true(s->q_valve_m3_s[2] > 0.0);
    assert_int_equal(s->endstop, 1);
    ph_pred = (g.pt + p.relief_crack_pa +
               (g.d * w + g.kl * s->p_rod_pa) / p.relief_gradient_m3_per_s_pa) /
              (1.0 + g.kl / p.relief_gradient_m3_per_s_pa);
    assert_true(fabs(s->p_head_pa - ph_pred) < 100.0); /* 1 mbar; the creep is nil */
    assert_true(ph_pred - g.pt - p.relief_crack_pa < 0.1e5);   /* overshoot 0.05 bar */
    bound = g.pt + p.relief_crack_pa + (g.d * w + g.a_h * v_max) / p.relief_gradient_m3_per_s_pa;
    assert_true(ph_max <= bound);
    over_pred = (s->p_head_pa * g.a_h - s->p_rod_pa * g.a_r -
                 p.ambient_pressure_pa * (g.a_h - g.a_r)) / p.endstop_stiffness_n_per_m;
    assert_true(fabs((s->y_m - p.stroke_m) - over_pred) < 1e-5);
    assert_true(s->y_m - p.stroke_m < (g.pt + p.relief_crack_pa + 0.1e5) * g.a_h /
                                          p.endstop_stiffness_n_per_m);
}

static void test_relief_should_cap_pressure_at_the_end_stop(void **state)
{
    (void)state;
    relief_case(EHA_VALVES_LITERAL);
    relief_case(EHA_VALVES_POCV);
}

/*
 * Retraction into the lower end stop: the rod side goes to relief and the
 * piston passes y = 0 by the stiffness-explained amount.
 */
static void test_lower_end_stop_should_deflect_by_the_stiffness(void **state)
{
    eha_params_t p;
    eha_plant_t pl;
    const eha_state_t *s;
    geo_t g;
    double under_pred, ymin = 1.0, v_contact = 0.0, v_prev = 0.0;
    long k;
    (void)state;
    eha_params_default(&p);
    g = geometry(&p);
    assert_int_equal(eha_plant_init(&pl, &p, 0.05), EHA_OK);
    for (k = 0; k < 600; ++k) {
        const double y_before = eha_plant_state(&pl)->y_m;
        assert_int_equal(eha_plant_step(&pl, -20.0, 100.0, 0.0, 1e-3), EHA_OK);
        ymin = fmin(ymin, eha_plant_state(&pl)->y_m);
        if (y_before >= 0.0 && eha_plant_state(&pl)->y_m < 0.0) {
            v_contact = fmax(fabs(eha_plant_state(&pl)->v_m_s), fabs(v_prev));
        }
        v_prev = eha_plant_state(&pl)->v_m_s;
    }
    s = eha_plant_state(&pl);
    assert_int_equal(s->endstop, -1);
    assert_true(s->q_valve_m3_s[3] > 0.0);
    /* end stop force = pR A_R + F + p_amb (A_H - A_R) - pH A_H */
    under_pred = (s->p_rod_pa * g.a_r + 100.0 + p.ambient_pressure_pa * (g.a_h - g.a_r) -
                  s->p_head_pa * g.a_h) / p.endstop_stiffness_n_per_m;
    assert_true(fabs(-s->y_m - under_pred) < 1e-5);
    assert_true(fabs(s->f_endstop_n - under_pred * p.endstop_stiffness_n_per_m) < 1.0);
    /* impact: the stop spring absorbs at most the kinetic energy at contact
     * plus the work of the largest pushing force F_cap (rod side at the relief
     * cap, +0.1 bar, plus the load):  k d^2 / 2 <= F_cap d + m v0^2 / 2 */
    {
        const double f_cap = (g.pt + p.relief_crack_pa + 0.1e5) * g.a_r + 100.0;
        const double a = f_cap / p.endstop_stiffness_n_per_m;
        const double bound = a + sqrt(a * a + p.mass_kg * v_contact * v_contact /
                                                  p.endstop_stiffness_n_per_m);
        print_message("lower stop: static %.4f m, deepest %.4f m, energy bound %.4f m\n",
                      under_pred, -ymin, bound);
        assert_true(-ymin < bound);
    }
}

/*
 * Suction: extending with the literal set, the rod chamber is fed by its check
 * valve, so pR = p_t - dp_check - q_v2 / g_check, far above the vapour
 * pressure; the make-up flow is the area difference (A_H - A_R) v (+ leakage).
 */
static void test_check_valve_should_feed_the_suction_side(void **state)
{
    eha_params_t p;
    eha_plant_t pl;
    const eha_state_t *s;
    geo_t g;
    double pr_min = 1e9;
    long k;
    (void)state;
    eha_params_default(&p);
    p.valve_set = EHA_VALVES_LITERAL;
    g = geometry(&p);
    assert_int_equal(eha_plant_init(&pl, &p, 0.1), EHA_OK);
    for (k = 0; k < 100; ++k) {
        assert_int_equal(eha_plant_step(&pl, 60.0, 0.0, 0.0, 1e-3), EHA_OK);
        pr_min = fmin(pr_min, eha_plant_state(&pl)->p_rod_pa);
    }
    s = eha_plant_state(&pl);
    assert_true(s->q_valve_m3_s[1] > 0.0);
    assert_true(fabs(s->p_rod_pa - (g.pt - p.check_crack_pa -
                                    s->q_valve_m3_s[1] / p.check_gradient_m3_per_s_pa)) < 1e-3);
    /* steady flow balance: head A_H v = Q_pump - q_cyl, rod: make-up = Q_pump
     * - q_cyl - A_R v, so the leakages cancel and q_v2 = (A_H - A_R) v */
    assert_true(fabs(s->q_valve_m3_s[1] - (g.a_h - g.a_r) * s->v_m_s) < 0.01 * s->q_valve_m3_s[1]);
    /* the worst suction is bounded by the largest make-up flow */
    assert_true(pr_min >= g.pt - p.check_crack_pa -
                              (g.d * 60.0) / p.check_gradient_m3_per_s_pa);
    assert_true(pr_min > p.vapour_pressure_pa);
}

/*
 * Suction beyond what the check valve can make up: retracting into the lower
 * end stop the pump keeps drawing D w = 3.2e-4 m3/s from the head chamber,
 * while a weak check valve (0.5 L/min/bar) supplies at most
 * g (p_t - dp_c - p_vap) = 2.9e-5 m3/s.  The head pressure reaches the vapour
 * floor and stays exactly on it, never below; with the motor stopped the
 * vapour volume refills through the check and the pressure recovers.
 */
static void test_pressures_should_never_fall_below_vapour_pressure(void **state)
{
    eha_params_t p;
    eha_plant_t pl;
    const eha_state_t *s;
    int vs, air;
    (void)state;
    for (vs = 0; vs < 2; ++vs) {
        for (air = 0; air < 2; ++air) {
            long i;
            double pmin = 1e9;
            eha_params_default(&p);
            p.valve_set = (eha_valve_set_t)vs;
            p.check_gradient_m3_per_s_pa = 0.5 * EHA_M3S_PER_LPM_BAR;
            if (air) {
                p.free_air_fraction = 1e-3; /* the smooth air-content branch */
            }
            assert_int_equal(eha_plant_init(&pl, &p, 0.03), EHA_OK);
            for (i = 0; i < 150; ++i) {
                assert_int_equal(eha_plant_step(&pl, -20.0, 0.0, 0.0, 1e-3), EHA_OK);
                s = eha_plant_state(&pl);
                pmin = fmin(pmin, fmin(s->p_head_pa, s->p_rod_pa));
                assert_true(s->p_head_pa >= p.vapour_pressure_pa);
                assert_true(s->p_rod_pa >= p.vapour_pressure_pa);
            }
            s = eha_plant_state(&pl);
            assert_int_equal(s->endstop, -1);
            assert_true(s->flags & EHA_FLAG_CAVITATION);
            assert_false(s->flags & EHA_FLAG_VOLUME_FLOOR);
            assert_true(pmin < p.vapour_pressure_pa + 1000.0);
            for (i = 0; i < 4000; ++i) {
                assert_int_equal(eha_plant_step(&pl, 0.0, 0.0, 0.0, 1e-3), EHA_OK);
                s = eha_plant_state(&pl);
                assert_true(s->p_head_pa >= p.vapour_pressure_pa);
            }
            s = eha_plant_state(&pl);
            assert_true(s->p_head_pa > p.charge_pressure_pa - p.check_crack_pa - 0.2e5);
            assert_true(isfinite(s->y_m) && isfinite(s->v_m_s));
        }
    }
}

/*
 * Volume bookkeeping over a run where check and relief valves open (literal
 * set, extension then retraction into relief).  Per chamber
 *     dV + integral(V / beta dp) = integral of the net inflow,
 * with the left side from a trapezoidal quadrature of the logged states and
 * the right side from the plant's counters.
 */
static void test_volumes_should_be_conserved(void **state)
{
    eha_params_t p;
    eha_plant_t pl;
    const eha_state_t *s;
    double h, v0h, v0r, comp_h = 0.0, comp_r = 0.0, pvh, pvr, pph, ppr, beta;
    double gross = 0.0, err_h, err_r, net_h, net_r;
    long k, n;
    (void)state;
    eha_params_default(&p);
    p.valve_set = EHA_VALVES_LITERAL;
    h = p.substep_max_s;
    assert_int_equal(eha_plant_init(&pl, &p, 0.3), EHA_OK);
    s = eha_plant_state(&pl);
    assert_int_equal(eha_plant_bulk_modulus(&pl, 1e6, &beta), EHA_OK);
    assert_true(beta == p.bulk_modulus_pa);
    v0h = s->vol_head_m3;
    v0r = s->vol_rod_m3;
    pvh = v0h;
    pvr = v0r;
    pph = s->p_head_pa;
    ppr = s->p_rod_pa;
    n = (long)(0.6 / h + 0.5);
    for (k = 0; k < n; ++k) {
        const double w = (k * h < 0.2) ? 25.0 : -25.0;
        assert_int_equal(eha_plant_step(&pl, w, 100.0, 0.0, h), EHA_OK);
        s = eha_plant_state(&pl);
        comp_h += 0.5 * (pvh + s->vol_head_m3) * (s->p_head_pa - pph) / beta;
        comp_r += 0.5 * (pvr + s->vol_rod_m3) * (s->p_rod_pa - ppr) / beta;
        pvh = s->vol_head_m3;
        pvr = s->vol_rod_m3;
        pph = s->p_head_pa;
        ppr = s->p_rod_pa;
    }
    assert_true(s->acc.vol_valve_m3[1] > 1e-6); /* the rod check opened */
    assert_true(s->acc.vol_valve_m3[3] > 1e-6); /* the rod relief opened */
    assert_true(s->acc.time_valve_open_s[3] > 0.1);
    net_h = s->acc.vol_pump_m3 + s->acc.vol_valve_m3[0] - s->acc.vol_valve_m3[2] -
            s->acc.vol_cyl_leak_m3;
    net_r = -s->acc.vol_pump_m3 + s->acc.vol_valve_m3[1] - s->acc.vol_valve_m3[3] +
            s->acc.vol_cyl_leak_m3;
    gross = fabs(s->acc.vol_pump_m3) + s->acc.vol_valve_m3[1] + s->acc.vol_valve_m3[3];
    err_h = (s->vol_head_m3 - v0h) + comp_h - net_h;
    err_r = (s->vol_rod_m3 - v0r) + comp_r - net_r;
    print_message("volume balance: head %.3e, rod %.3e m3 of %.3e m3 moved\n", err_h, err_r,
                  gross);
    assert_true(fabs(err_h) < 1e-4 * gross);
    assert_true(fabs(err_r) < 1e-4 * gross);
    /* the pump counters are consistent with eq (4) */
    assert_true(fabs(s->acc.vol_pump_m3 - (s->acc.vol_displacement_m3 - s->acc.vol_pump_leak_m3)) <
                1e-15);
}

/* E_hyd = integral |(pH - pR) Q_pump| dt, re-integrated from the logged states.
 * A call whose sub-step the plant split (its active set did not converge, see
 * advance() in eha_plant.c) integrates over states the caller never sees; its
 * increment is taken from the plant, and such calls must stay rare. */
static void test_energy_should_match_its_definition(void **state)
{
    eha_params_t p;
    eha_plant_t pl;
    const eha_state_t *s;
    double h, e = 0.0, prev, e_prev;
    long k, n, split = 0;
    uint32_t sub_prev;
    (void)state;
    eha_params_default(&p);
    h = 1.25e-4; /* calls short enough that the plant rarely splits one */
    assert_int_equal(eha_plant_init(&pl, &p, 0.3), EHA_OK);
    prev = fabs(eha_plant_state(&pl)->power_hyd_w);
    e_prev = 0.0;
    sub_prev = eha_plant_state(&pl)->substeps;
    n = (long)(0.4 / h + 0.5);
    for (k = 0; k < n; ++k) {
        assert_int_equal(eha_plant_step(&pl, (k * h < 0.2) ? 15.0 : -15.0, 150.0, 0.0, h),
                         EHA_OK);
        s = eha_plant_state(&pl);
        if (s->substeps - sub_prev == 1u) {
            e += 0.5 * h * (prev + fabs(s->power_hyd_w));
        } else {
            e += s->acc.energy_hyd_j - e_prev;
            split++;
        }
        prev = fabs(s->power_hyd_w);
        e_prev = s->acc.energy_hyd_j;
        sub_prev = s->substeps;
    }
    s = eha_plant_state(&pl);
    print_message("E_hyd %.9e J, re-integrated %.9e J, %ld of %ld calls split\n",
                  s->acc.energy_hyd_j, e, split, n);
    assert_true(split * 20 < n); /* measured: 47 of 3200 */
    assert_true(s->acc.energy_hyd_j > 1.0);
    assert_true(fabs(s->acc.energy_hyd_j - e) < 1e-9 * e);
    assert_true(s->acc.energy_shaft_j >= 0.0);
}

/*
 * Motor servo: below the acceleration limit omega = w_c (1 - exp(-t/tau));
 * above it the speed ramps at the limit until |w_c - omega| = a tau, then
 * decays exponentially.  The plant uses the closed form, so it is exact.
 */
static void test_motor_should_follow_first_order_with_limits(void **state)
{
    eha_params_t p;
    eha_plant_t pl;
    double w_c, t, expect, t1, knee;
    long k;
    (void)state;
    eha_params_default(&p);
    assert_int_equal(eha_plant_init(&pl, &p, 0.25), EHA_OK);
    w_c = 20.0; /* 20 / 0.01 = 2000 rad/s^2 < 1e4: no rate limit */
    for (k = 1; k <= 30; ++k) {
        assert_int_equal(eha_plant_step(&pl, w_c, 0.0, 0.0, 1e-3), EHA_OK);
        t = 1e-3 * (double)k;
        expect = w_c * (1.0 - exp(-t / p.motor_time_constant_s));
        assert_true(fabs(eha_plant_state(&pl)->omega_rad_s - expect) < 1e-9 * w_c);
    }
    /* rate-limited: 0 -> -300 rad/s (clipped to the 1000 rpm limit = 104.7 rad/s) */
    assert_int_equal(eha_plant_init(&pl, &p, 0.25), EHA_OK);
    w_c = -p.motor_speed_limit_rad_s;
    knee = p.motor_accel_limit_rad_s2 * p.motor_time_constant_s;
    t1 = (p.motor_speed_limit_rad_s - knee) / p.motor_accel_limit_rad_s2;
    for (k = 1; k <= 20; ++k) {
        assert_int_equal(eha_plant_step(&pl, -300.0, 0.0, 0.0, 5e-4), EHA_OK);
        t = 5e-4 * (double)k;
        expect = (t <= t1) ? -p.motor_accel_limit_rad_s2 * t
                           : w_c + knee * exp(-(t - t1) / p.motor_time_constant_s);
        assert_true(fabs(eha_plant_state(&pl)->omega_rad_s - expect) < 1e-9 * fabs(w_c));
    }
    assert_true(eha_plant_state(&pl)->flags & EHA_FLAG_SPEED_LIMIT);
    assert_true(fabs(eha_plant_state(&pl)->omega_cmd_rad_s - w_c) < 1e-12);
}

/*
 * Step-size convergence on a run with check, POCV and relief events: halving
 * the sub-step changes the trajectory by a small amount, and the change
 * shrinks as the step shrinks.
 */
static void run_profile(eha_valve_set_t vs, double h, double out[3])
{
    eha_params_t p;
    eha_plant_t pl;
    long k;
    double dy = 0.0, dp = 0.0;
    eha_params_default(&p);
    p.valve_set = vs;
    p.substep_max_s = h;
    assert_int_equal(eha_plant_init(&pl, &p, 0.42), EHA_OK);
    for (k = 0; k < 500; ++k) {
        const double w = (k < 200) ? 25.0 : ((k < 350) ? -25.0 : 0.0);
        assert_int_equal(eha_plant_step(&pl, w, 150.0, 0.0, 1e-3), EHA_OK);
        /* checksum-like accumulation of the trajectory */
        dy += eha_plant_state(&pl)->y_m;
        dp += eha_plant_state(&pl)->p_head_pa + eha_plant_state(&pl)->p_rod_pa;
    }
    out[0] = dy / 500.0;
    out[1] = dp / 500.0;
    out[2] = eha_plant_state(&pl)->y_m;
}

static void test_halving_the_substep_should_barely_change_the_result(void **state)
{
    int vs;
    (void)state;
    for (vs = 0; vs < 2; ++vs) {
        double a[3], b[3], c[3], d[3];
        run_profile((eha_valve_set_t)vs, 1e-3, a); /* the default */
        run_profile((eha_valve_set_t)vs, 5e-4, b);
        run_profile((eha_valve_set_t)vs, 2.5e-4, c);
        run_profile((eha_valve_set_t)vs, 1.25e-4, d);
        print_message("valve set %d: mean y change %.2e, %.2e, %.2e m; final y %.2e, %.2e, %.2e m; "
                      "mean p sum %.2e, %.2e, %.2e Pa\n",
                      vs, fabs(a[0] - b[0]), fabs(b[0] - c[0]), fabs(c[0] - d[0]),
                      fabs(a[2] - b[2]), fabs(b[2] - c[2]), fabs(c[2] - d[2]),
                      fabs(a[1] - b[1]), fabs(b[1] - c[1]), fabs(c[1] - d[1]));
        /* The sub-steps are error-controlled (advance() in eha_plant.c), so
         * every halving, from the default on, moves the result by about the
         * local tolerance, far inside these bounds (measured: <= 7e-8 m). */
        assert_true(fabs(a[0] - b[0]) < 2e-5);          /* mean position, m */
        assert_true(fabs(a[1] - b[1]) < 0.05e5);        /* mean pressure sum, Pa */
        assert_true(fabs(a[2] - b[2]) < 5e-5);          /* final position, m */
        assert_true(fabs(b[0] - c[0]) < 2e-5 && fabs(c[0] - d[0]) < 2e-5);
        assert_true(fabs(b[1] - c[1]) < 0.05e5 && fabs(c[1] - d[1]) < 0.05e5);
        assert_true(fabs(b[2] - c[2]) < 5e-5 && fabs(c[2] - d[2]) < 5e-5);
    }
}

static void test_runs_should_be_bitwise_reproducible(void **state)
{
    double a[3], b[3];
    (void)state;
    run_profile(EHA_VALVES_POCV, 2.5e-4, a);
    run_profile(EHA_VALVES_POCV, 2.5e-4, b);
    assert_memory_equal(a, b, sizeof(a));
}

/*
 * Asymmetric cylinder, retraction: with the literal valve set the excess head
 * oil cannot leave, the rod side is pumped up to the relief valve and the pump
 * works against it; the POCV lets the head side return to the tank.
 */
static void test_pocv_should_avoid_pumping_up_on_retraction(void **state)
{
    eha_params_t p;
    eha_plant_t lit, pocv;
    const eha_state_t *sl, *sp;
    (void)state;
    eha_params_default(&p);
    p.valve_set = EHA_VALVES_LITERAL;
    assert_int_equal(eha_plant_init(&lit, &p, 0.4), EHA_OK);
    p.valve_set = EHA_VALVES_POCV;
    assert_int_equal(eha_plant_init(&pocv, &p, 0.4), EHA_OK);
    run(&lit, 0.3, -10.0, 100.0, 1e-3);
    run(&pocv, 0.3, -10.0, 100.0, 1e-3);
    sl = eha_plant_state(&lit);
    sp = eha_plant_state(&pocv);
    /* literal: rod relief open, both chambers high */
    assert_true(sl->q_valve_m3_s[3] > 0.0);
    assert_true(sl->p_rod_pa > p.charge_pressure_pa + p.relief_crack_pa);
    /* POCV: head at about charge pressure, rod side only as high as the load needs */
    assert_true(sp->q_valve_m3_s[0] < 0.0);
    assert_true(sp->p_rod_pa < p.charge_pressure_pa + 20e5);
    assert_true(fabs(sp->p_head_pa - p.charge_pressure_pa) < 0.5e5);
    /* literal: most of the pump energy is burnt in the rod relief valve;
     * POCV: the valves dissipate almost nothing and the pump only does the
     * mechanical work (viscous friction b v^2 dominates here) */
    assert_true(sl->acc.energy_valve_j[3] > 0.5 * sl->acc.energy_hyd_j);
    assert_true(sp->acc.energy_valve_j[0] + sp->acc.energy_valve_j[1] +
                    sp->acc.energy_valve_j[2] + sp->acc.energy_valve_j[3] <
                0.05 * sp->acc.energy_hyd_j);
    assert_true(sp->acc.energy_hyd_j < 0.5 * sl->acc.energy_hyd_j);
}

/* Coulomb-Stribeck friction (off by default) opposes motion and stays finite. */
static void test_stribeck_friction_should_oppose_motion(void **state)
{
    eha_params_t p;
    eha_plant_t pl;
    const eha_state_t *s;
    long k;
    (void)state;
    eha_params_default(&p);
    p.coulomb_n = 50.0;
    p.stribeck_n = 80.0;
    assert_int_equal(eha_plant_init(&pl, &p, 0.25), EHA_OK);
    for (k = 0; k < 300; ++k) {
        const double w = (k < 100) ? 5.0 : ((k < 200) ? -5.0 : 0.0);
        assert_int_equal(eha_plant_step(&pl, w, 0.0, 0.0, 1e-3), EHA_OK);
        s = eha_plant_state(&pl);
        if (fabs(s->v_m_s) > 0.05) {
            /* viscous + a level between Coulomb and break-away */
            const double extra = s->f_friction_n - p.viscous_n_s_per_m * s->v_m_s;
            assert_true(extra * s->v_m_s > 0.0);
            assert_true(fabs(extra) <= p.stribeck_n + 1e-9);
            assert_true(fabs(extra) >= p.coulomb_n * 0.99);
        }
    }
}

/* A state far outside the physical domain is refused, not published. */
static void test_step_should_refuse_a_non_physical_state(void **state)
{
    eha_params_t p;
    eha_plant_t pl;
    eha_state_t before, after;
    (void)state;
    assert_int_equal(eha_params_default(&p), EHA_OK);
    assert_int_equal(eha_plant_init(&pl, &p, 0.25), EHA_OK);
    /* 9 % past the stroke at 120 m/s: one 1 ms step would end 0.12 m past the
     * end, which no end-stop contact at 200 N/mm and 150 bar allows */
    assert_int_equal(eha_plant_set_state(&pl, 1.09 * p.stroke_m, 120.0, 5e5, 5e5, 0.0), EHA_OK);
    assert_int_equal(eha_plant_get_state(&pl, &before), EHA_OK);
    assert_int_equal(eha_plant_step(&pl, 0.0, 0.0, 0.0, 1e-3), EHA_ERR_NUMERIC);
    assert_int_equal(eha_plant_get_state(&pl, &after), EHA_OK);
    assert_true(after.y_m == before.y_m && after.v_m_s == before.v_m_s && after.t_s == before.t_s);
}

/* Drift: parameters change mid-run with the pressures continuous; geometry cannot change. */
static void test_set_params_should_keep_pressures_and_refuse_geometry(void **state)
{
    eha_params_t p, q;
    eha_plant_t pl;
    eha_state_t before, after;
    (void)state;
    assert_int_equal(eha_params_default(&p), EHA_OK);
    assert_int_equal(eha_plant_init(&pl, &p, 0.25), EHA_OK);
    for (int k = 0; k < 200; ++k) {
        assert_int_equal(eha_plant_step(&pl, 100.0, 2000.0, 0.0, 1e-3), EHA_OK);
    }
    assert_int_equal(eha_plant_get_state(&pl, &before), EHA_OK);
    q = p;
    q.bulk_modulus_pa = 0.7 * p.bulk_modulus_pa;
    q.mass_kg = 2.0 * p.mass_kg;
    assert_int_equal(eha_plant_set_params(&pl, &q), EHA_OK);
    assert_int_equal(eha_plant_get_state(&pl, &after), EHA_OK);
    assert_true(fabs(after.p_head_pa - before.p_head_pa) <= 1e-6 * before.p_head_pa);
    assert_true(fabs(after.p_rod_pa - before.p_rod_pa) <= 1e-6 * before.p_rod_pa);
    assert_true(after.y_m == before.y_m && after.v_m_s == before.v_m_s && after.t_s == before.t_s);
    assert_int_equal(eha_plant_step(&pl, 100.0, 2000.0, 0.0, 1e-3), EHA_OK);
    /* a geometry change, a valve-set change and an invalid set are refused, plant unchanged */
    assert_int_equal(eha_plant_get_state(&pl, &before), EHA_OK);
    q.stroke_m = 0.4;
    assert_int_equal(eha_plant_set_params(&pl, &q), EHA_ERR_ARG);
    q.stroke_m = p.stroke_m;
    q.valve_set = (p.valve_set == EHA_VALVES_POCV) ? EHA_VALVES_LITERAL : EHA_VALVES_POCV;
    assert_int_equal(eha_plant_set_params(&pl, &q), EHA_ERR_ARG);
    q.valve_set = p.valve_set;
    q.mass_kg = -1.0;
    assert_int_equal(eha_plant_set_params(&pl, &q), EHA_ERR_CONFIG);
    assert_int_equal(eha_plant_set_params(NULL, &q), EHA_ERR_NULL);
    assert_int_equal(eha_plant_get_state(&pl, &after), EHA_OK);
    assert_true(after.p_head_pa == before.p_head_pa && after.y_m == before.y_m);
    assert_true(pl.p.mass_kg == 2.0 * p.mass_kg);
}

/* The per-run constants the plant caches (error tolerances from the bulk
 * modulus, the motor decay table, the last evaluation) follow a parameter
 * change: a plant changed at rest runs exactly like one started with the new
 * parameters at the same state (literal valves: no pilot states, which
 * eha_plant_set_state() would settle). */
static void test_set_params_should_refresh_the_cached_constants(void **state)
{
    eha_params_t p, q;
    eha_plant_t a, b;
    const eha_state_t *sa, *sb;
    int k;
    (void)state;
    assert_int_equal(eha_params_default(&p), EHA_OK);
    p.valve_set = EHA_VALVES_LITERAL;
    q = p;
    q.motor_time_constant_s = 3.0 * p.motor_time_constant_s;
    q.bulk_modulus_pa = 0.5 * p.bulk_modulus_pa;
    q.mass_kg = 3.0 * p.mass_kg;
    assert_int_equal(eha_plant_init(&a, &p, 0.25), EHA_OK);
    for (k = 0; k < 20; ++k) { /* at rest: fills the caches with p's values */
        assert_int_equal(eha_plant_step(&a, 0.0, 0.0, 0.0, 1e-3), EHA_OK);
    }
    assert_int_equal(eha_plant_set_params(&a, &q), EHA_OK);
    sa = eha_plant_state(&a);
    assert_int_equal(eha_plant_init(&b, &q, 0.25), EHA_OK);
    assert_int_equal(eha_plant_set_state(&b, sa->y_m, sa->v_m_s, sa->p_head_pa, sa->p_rod_pa,
                                         sa->omega_rad_s), EHA_OK);
    sb = eha_plant_state(&b);
    for (k = 0; k < 300; ++k) {
        const double w = (k < 150) ? 40.0 : -40.0;
        assert_int_equal(eha_plant_step(&a, w, 150.0, 0.0, 1e-3), EHA_OK);
        assert_int_equal(eha_plant_step(&b, w, 150.0, 0.0, 1e-3), EHA_OK);
        assert_true(sa->y_m == sb->y_m && sa->p_head_pa == sb->p_head_pa &&
                    sa->p_rod_pa == sb->p_rod_pa && sa->omega_rad_s == sb->omega_rad_s);
    }
    assert_true(sa->substeps - 20u == sb->substeps);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_params_default_should_pass_check),
        cmocka_unit_test(test_params_check_should_name_the_culprit),
        cmocka_unit_test(test_api_should_reject_bad_arguments),
        cmocka_unit_test(test_step_should_refuse_a_non_physical_state),
        cmocka_unit_test(test_init_should_start_in_static_balance),
        cmocka_unit_test(test_held_load_should_creep_only_by_leakage),
        cmocka_unit_test(test_relief_should_cap_pressure_at_the_end_stop),
        cmocka_unit_test(test_lower_end_stop_should_deflect_by_the_stiffness),
        cmocka_unit_test(test_check_valve_should_feed_the_suction_side),
        cmocka_unit_test(test_pressures_should_never_fall_below_vapour_pressure),
        cmocka_unit_test(test_volumes_should_be_conserved),
        cmocka_unit_test(test_energy_should_match_its_definition),
        cmocka_unit_test(test_motor_should_follow_first_order_with_limits),
        cmocka_unit_test(test_halving_the_substep_should_barely_change_the_result),
        cmocka_unit_test(test_runs_should_be_bitwise_reproducible),
        cmocka_unit_test(test_pocv_should_avoid_pumping_up_on_retraction),
        cmocka_unit_test(test_stribeck_friction_should_oppose_motion),
        cmocka_unit_test(test_set_params_should_keep_pressures_and_refuse_geometry),
        cmocka_unit_test(test_set_params_should_refresh_the_cached_constants),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
