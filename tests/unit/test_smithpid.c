/*
 * Smith-predictor PID (smithpid.h): configuration refusals, bad input, d = 0 is
 * exactly the PID, the predicted output against an independent double model
 * (the plant model's ZOH from its state space, F_r as the lead-lag of
 * Normey-Rico's conditions, the drifting textbook realisation) within a
 * tolerance derived from the roundings, planted errors the comparison catches,
 * and a closed loop with a 20-period delay and a step load: zero steady error,
 * where the classic Smith predictor (built here from the library's PID and a
 * double model) leaves Kv theta q.
 *
 * Plant figures (params/eha_default.ini, /work/shared/reference/FACTS.md):
 * D = 100 cc/rev (Table 3, pump PU001), piston 25 mm so A_H = 4.909e-4 m^2,
 * Kv = D / A_H = (1e-4 / 60) / 4.909e-4 m/s per rpm = 3.3953 mm/s per rpm;
 * tau_m = 0.01 s ("a 10 ms motor lag").
 */
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <stdint.h>
#include <cmocka.h>
#include <string.h>
#include "assg/smithpid.h"
#include "test_util.h"

#define KV    3.3953   /* mm/s per rpm */
#define TAU_M 0.01     /* s */
#define DT    0.001

static assg_smithpid_cfg_t base_cfg(void)
{
    assg_smithpid_cfg_t c;
    memset(&c, 0, sizeof c);
    c.pid.loop.dt_us = 1000u;
    c.pid.loop.u_min = R(-600.0);
    c.pid.loop.u_max = R(600.0);
    c.pid.loop.y_min = R(-10.0);
    c.pid.loop.y_max = R(510.0);
    c.pid.loop.d_tau = R(0.002);
    c.pid.loop.d_ref_weight = R(0.0);
    c.pid.kp = R(10.0);
    c.pid.ki = R(40.0);
    c.pid.kd = R(0.0);
    c.pid.i_min = R(-200.0);
    c.pid.i_max = R(200.0);
    c.kv = R(KV);
    c.tau_m = R(TAU_M);
    c.t_f = R(0.005);
    c.delay = 7u;
    return c;
}

static void test_smithpid_init_should_refuse_bad_configs(void **state)
{
    assg_smithpid_t s;
    assg_smithpid_cfg_t c;
    (void)state;
    c = base_cfg();
    assert_int_equal(assg_smithpid_init(NULL, &c), ASSG_ERR_NULL);
    assert_int_equal(assg_smithpid_init(&s, NULL), ASSG_ERR_NULL);
    c = base_cfg(); c.pid.loop.dt_us = 0u;
    assert_int_equal(assg_smithpid_init(&s, &c), ASSG_ERR_CONFIG);
    c = base_cfg(); c.pid.kp = R(-1.0);
    assert_int_equal(assg_smithpid_init(&s, &c), ASSG_ERR_CONFIG);
    c = base_cfg(); c.kv = R(0.0);
    assert_int_equal(assg_smithpid_init(&s, &c), ASSG_ERR_CONFIG);
    c = base_cfg(); c.tau_m = R(-0.01);
    assert_int_equal(assg_smithpid_init(&s, &c), ASSG_ERR_CONFIG);
    c = base_cfg(); c.t_f = R(-0.01);
    assert_int_equal(assg_smithpid_init(&s, &c), ASSG_ERR_CONFIG);
    /* the delay beyond the static buffer */
    c = base_cfg(); c.delay = ASSG_SMITHPID_DELAY_MAX + 1u;
    assert_int_equal(assg_smithpid_init(&s, &c), ASSG_ERR_CONFIG);
    c = base_cfg(); c.delay = ASSG_SMITHPID_DELAY_MAX;
    assert_int_equal(assg_smithpid_init(&s, &c), ASSG_OK);
    c = base_cfg(); c.tau_m = R(0.0); c.t_f = R(0.0); /* a pure integrator, no filter lag: accepted */
    assert_int_equal(assg_smithpid_init(&s, &c), ASSG_OK);
#if ASSG_FIXED
    /* Kv T >= 16 does not fit Q4.27: refused, not wrapped */
    c = base_cfg(); c.kv = R(20000.0);
    assert_int_equal(assg_smithpid_init(&s, &c), ASSG_ERR_OVERFLOW);
#else
    c = base_cfg(); c.kv = NAN;
    assert_int_equal(assg_smithpid_init(&s, &c), ASSG_ERR_CONFIG);
    c = base_cfg(); c.t_f = INFINITY;
    assert_int_equal(assg_smithpid_init(&s, &c), ASSG_ERR_CONFIG);
    /* a model gain for which Kv T sum(u) leaves the envelope */
    c = base_cfg(); c.kv = R(1e30);
    assert_int_equal(assg_smithpid_init(&s, &c), ASSG_ERR_OVERFLOW);
#endif
    c = base_cfg();
    assert_int_equal(assg_smithpid_init(&s, &c), ASSG_OK);
}

static void test_smithpid_step_should_refuse_bad_input_and_keep_its_state(void **state)
{
    assg_smithpid_t s, before;
    assg_smithpid_cfg_t c = base_cfg();
    assg_real_t u = R(7.0);
    int k;
    (void)state;
    memset(&s, 0, sizeof s);
    assert_int_equal(assg_smithpid_step(&s, R(1.0), R(0.0), &u, NULL), ASSG_ERR_STATE);
    assert_near(tr(u), 0.0, 0.0);
    assert_int_equal(assg_smithpid_reset(&s), ASSG_ERR_STATE);
    assert_int_equal(assg_smithpid_reset(NULL), ASSG_ERR_NULL);
    assert_int_equal(assg_smithpid_init(&s, &c), ASSG_OK);
    assert_int_equal(assg_smithpid_step(NULL, R(1.0), R(0.0), &u, NULL), ASSG_ERR_NULL);
    assert_int_equal(assg_smithpid_step(&s, R(1.0), R(0.0), NULL, NULL), ASSG_ERR_NULL);
    for (k = 0; k < 20; k++) {
        assert_int_equal(assg_smithpid_step(&s, R(100.0), R(99.0 + 0.01 * k), &u, NULL), ASSG_OK);
    }
    memcpy(&before, &s, sizeof s);
    u = R(7.0);
    assert_int_equal(assg_smithpid_step(&s, R(100.0), R(511.0), &u, NULL), ASSG_ERR_RANGE);
    assert_near(tr(u), 0.0, 0.0);
    assert_int_equal(assg_smithpid_step(&s, R(1100.0), R(100.0), &u, NULL), ASSG_ERR_RANGE);
#if !ASSG_FIXED
    assert_int_equal(assg_smithpid_step(&s, NAN, R(100.0), &u, NULL), ASSG_ERR_NONFINITE);
    assert_int_equal(assg_smithpid_step(&s, R(100.0), -INFINITY, &u, NULL), ASSG_ERR_NONFINITE);
#endif
    assert_memory_equal(&before, &s, sizeof s);
}

static void test_smithpid_with_no_delay_should_be_the_pid(void **state)
{
    assg_smithpid_t s;
    assg_pid_t p;
    assg_smithpid_cfg_t c = base_cfg();
    int k;
    (void)state;
    c.delay = 0u;
    c.pid.kd = R(0.05);
    assert_int_equal(assg_smithpid_init(&s, &c), ASSG_OK);
    assert_int_equal(assg_pid_init(&p, &c.pid), ASSG_OK);
    for (k = 0; k < 3000; k++) {
        const double t = k * DT;
        const assg_real_t r = R(250.0 + 200.0 * sin(3.0 * t)), y = R(250.0 + 150.0 * sin(3.0 * t - 0.3));
        assg_real_t us, up;
        assert_int_equal(assg_smithpid_step(&s, r, y, &us, NULL), ASSG_OK);
        assert_int_equal(assg_pid_step(&p, r, y, &up, NULL), ASSG_OK);
        assert_memory_equal(&us, &up, sizeof us); /* bit for bit, saturations included */
    }
}

/* ---- the independent double model ------------------------------------------------------------ */

typedef struct {
    double phi[2][2], gam[2]; /* ZOH of x1' = x2, x2' = (Kv u - x2) / tau_m */
    double x[2];
    double yhat[64];           /* yhat(k), yhat(k-1), ... */
    double kappa, b, c;        /* F_r(z) = kappa (z - b) / (z - c) */
    double f, eps_prev, de;
    int d, primed, classic;
} ref_sp_t;

/*
 * The predictor written from its definition: yhat from the delay-free model (the exact ZOH of the
 * state space, not the library's partial fractions), the prediction error eps = y - yhat(k-d), and
 * y_p = yhat(k) + F_r eps with F_r = kappa (z - b) / (z - c), c = exp(-T / t_f), whose two conditions
 * F_r(1) = 1 and d/dz (F_r z^-d)(1) = 0 give 1 / (1 - b) - 1 / (1 - c) = d and kappa = (1 - c) / (1 - b).
 * The classic Smith predictor is F_r = 1.
 */
static void ref_init(ref_sp_t *m, double kv, double tau, double t_f, int d, double T)
{
    const double a = exp(-T / tau);
    memset(m, 0, sizeof *m);
    m->phi[0][0] = 1.0;
    m->phi[0][1] = tau * (1.0 - a);
    m->phi[1][0] = 0.0;
    m->phi[1][1] = a;
    m->gam[0] = kv * (T - tau * (1.0 - a));
    m->gam[1] = kv * (1.0 - a);
    m->c = (t_f > 0.0) ? exp(-T / t_f) : 0.0;
    m->b = 1.0 - 1.0 / (d + 1.0 / (1.0 - m->c));
    m->kappa = (1.0 - m->c) / (1.0 - m->b);
    m->d = d;
}

/* y_p(k) from y(k); then the model advances with the command u(k) (call ref_advance) */
static double ref_predict(ref_sp_t *m, double y)
{
    const double eps = y - m->yhat[m->d];
    if (!m->primed) {
        m->f = eps; /* F_r at rest on eps(0): the library's start (no past increments) */
        m->eps_prev = eps;
        m->primed = 1;
    }
    m->f = m->c * m->f + m->kappa * eps - m->kappa * m->b * m->eps_prev;
    m->de = eps - m->eps_prev;
    m->eps_prev = eps;
    return m->classic ? y + m->yhat[0] - m->yhat[m->d] : m->yhat[0] + m->f;
}

static void ref_advance(ref_sp_t *m, double u)
{
    const double x0 = m->phi[0][0] * m->x[0] + m->phi[0][1] * m->x[1] + m->gam[0] * u;
    const double x1 = m->phi[1][1] * m->x[1] + m->gam[1] * u;
    int i;
    m->x[0] = x0;
    m->x[1] = x1;
    for (i = 63; i > 0; i--) {
        m->yhat[i] = m->yhat[i - 1];
    }
    m->yhat[0] = x0;
}

static void test_smithpid_model_should_meet_its_conditions(void **state)
{
    /* a check of the reference model itself: F_r(1) = 1 and F_r'(1) = d, and F_r's increment gain */
    ref_sp_t m;
    const double h = 1e-6;
    double f1, fp, fm;
    (void)state;
    ref_init(&m, KV, TAU_M, 0.005, 7, DT);
    f1 = m.kappa * (1.0 - m.b) / (1.0 - m.c);
    fp = m.kappa * (1.0 + h - m.b) / (1.0 + h - m.c);
    fm = m.kappa * (1.0 - h - m.b) / (1.0 - h - m.c);
    assert_near(f1, 1.0, 1e-12);
    assert_near((fp - fm) / (2.0 * h), 7.0, 1e-6);
    assert_near(m.kappa - 1.0, 7.0 * (1.0 - m.c), 1e-12); /* the library's d (1 - c) */
}

/* the premise of the comparison's tolerance: the coefficients of init within rho |c| + 2 LSB; the poles
 * a = exp(-T / tau) within a (T / tau) rho_T + 4 LSB, rho_T the relative error of T (fixed: 134218 / 2^27 s
 * for 1 ms, 2.03e-6), which is at most rho_a = 5e-7 for the comparison's tau_m = 10 ms, t_f = 5 ms */
static void test_smithpid_init_should_compute_its_coefficients_within_rho(void **state)
{
    const double rho = ASSG_FIXED ? 2e-5 : 2e-6, rho_t = ASSG_FIXED ? 2.1e-6 : 2e-7;
    const double l4 = ASSG_FIXED ? 4.0 * ASSG_COEF_LSB : 4.0 * 0x1p-24;
    const double lc = ASSG_FIXED ? 2.0 * ASSG_COEF_LSB : 0.0, lr = ASSG_FIXED ? 2.0 * ASSG_REAL_LSB : 0.0;
    assg_smithpid_t s;
    assg_smithpid_cfg_t c = base_cfg();
    int k;
    (void)state;
    for (k = 0; k < 3; k++) {
        static const double tau[3] = { 0.01, 0.1, 0.002 }, tf[3] = { 0.005, 0.05, 0.0005 };
        static const uint32_t d[3] = { 7u, 32u, 1u };
        double kv, tm, t_f, a, cc, da, dc;
        c.tau_m = R(tau[k]);
        c.t_f = R(tf[k]);
        c.delay = d[k];
        assert_int_equal(assg_smithpid_init(&s, &c), ASSG_OK);
        kv = tr(c.kv);
        tm = tr(c.tau_m);
        t_f = tr(c.t_f);
        a = exp(-DT / tm);
        cc = exp(-DT / t_f);
        da = a * (DT / tm) * rho_t + l4;
        dc = cc * (DT / t_f) * rho_t + l4;
        assert_near(tc(s.kvt), kv * DT, rho * kv * DT + lc);
        assert_near(tc(s.a), a, da);
        assert_near(tc(s.gl), kv * tm * (1.0 - a), rho * kv * tm * (1.0 - a) + lc);
        assert_near(tc(s.c), cc, dc);
        assert_near(tr(s.kq), d[k] * (1.0 - cc), d[k] * dc + lr);
        if (k == 0) {
            assert_true(da <= 5e-7 && dc <= 5e-7); /* the rho_a of sp_compare */
        }
    }
}

enum { MUT_NONE, MUT_CLASSIC, MUT_DELAY, MUT_KV, MUT_N };

/*
 * The library and the model on the same inputs (a measurement that does not follow the model, so
 * that the prediction error moves; the model advances with the library's saturated command).
 * Returns the largest |y_p - y_p,ref| over the tolerance derived below.
 */
static double sp_compare(int mut)
{
    /*
     * Tolerance, from the roundings and the coefficients' errors (rho relative: T is 134218 / 2^27 s
     * in the fixed build, 2e-6 relative; the coefficients Kv T, a, Kv tau_m (1 - a), c carry that and a
     * few LSB of Q4.27; float: ~32 ulp; rho_a the absolute error of a and c):
     *  - classic sum: rho Kv T |sum u| + 0.5 LSB;
     *  - the lag l(k) = sum_j a^j g u(k-1-j): |dl| <= Kv tau_m ub (rho_a / (1 - a) + rho) + 1 LSB;
     *  - the increment de: the rounding of y - y(k-1) and of Kv T u, rho Kv T |u|, and the error of the
     *    lag's increment l(k-d) - l(k-d-1) = (a - 1) l - g u: rho_a Lmax + (1 - a) |dl| + rho g ub + 2 LSB;
     *  - p = c p + kq de: Ep(k) = c Ep(k-1) + rho_a |p| + |dkq| |de| + kq Ede + 1 LSB, |dkq| <= d rho_a + LSB.
     */
    const double rho = ASSG_FIXED ? 2e-5 : 2e-6;
    const double rho_a = ASSG_FIXED ? 5e-7 : 2e-7;
    const double lsb = ASSG_FIXED ? ASSG_REAL_LSB : 1100.0 * 0x1p-24; /* |y_p| < 1100 mm */
    const double ub = 600.0, kvt = KV * DT, a = exp(-DT / TAU_M);
    const int d = 7;
    assg_smithpid_t s;
    assg_smithpid_cfg_t c = base_cfg();
    ref_sp_t m;
    double worst = 0.0, ep = 0.0, p_prev = 0.0, tol_min = 1e9;
    double uh[64] = { 0.0 };
    int k, j, n_sat = 0;
    const double el = KV * TAU_M * ub * (rho_a / (1.0 - a) + rho) + lsb;
    const double dinc = rho_a * KV * TAU_M * ub + (1.0 - a) * el + rho * KV * TAU_M * (1.0 - a) * ub + 2.0 * lsb;
    assert_int_equal(assg_smithpid_init(&s, &c), ASSG_OK);
    /* the model takes the configuration as the library received it (Q16.16 in the fixed build: 5 ms is
     * 328 LSB, 0.1 % off) */
    ref_init(&m, tr(c.kv) * ((mut == MUT_KV) ? 1.01 : 1.0), tr(c.tau_m), tr(c.t_f), (mut == MUT_DELAY) ? d - 1 : d, DT);
    m.classic = (mut == MUT_CLASSIC);
    for (k = 0; k < 4000; k++) {
        const double t = k * DT;
        const double r = 250.0 + 150.0 * sin(2.0 * TEST_PI * 0.5 * t);
        /* a measurement that lags and carries a 30 mm disturbance from 2 s on, and a little ripple */
        const double y = 250.0 + 140.0 * sin(2.0 * TEST_PI * 0.5 * t - 0.2) + ((k >= 2000) ? 30.0 : 0.0) +
                         0.05 * sin(700.0 * t);
        const assg_real_t rq = R(r), yq = R(y);
        assg_real_t u;
        assg_smithpid_info_t info;
        double yp_ref, sum = 0.0, de, tol, uold;
        assert_int_equal(assg_smithpid_step(&s, rq, yq, &u, &info), ASSG_OK);
        yp_ref = ref_predict(&m, tr(yq));
        ref_advance(&m, tr(u));
        n_sat += (info.pid.sat_dir != 0);
        for (j = 0; j < d; j++) {
            sum += fabs(uh[j]);
        }
        uold = fabs(uh[d]);
        for (j = 63; j > 0; j--) {
            uh[j] = uh[j - 1];
        }
        uh[0] = tr(u);
        de = fabs(m.de);
        ep = m.c * ep + rho_a * fabs(p_prev) + (d * rho_a + lsb) * de +
             (double)d * (1.0 - m.c) * (2.0 * lsb + rho * kvt * uold + dinc) + lsb;
        tol = rho * kvt * sum + 0.5 * lsb + 2.0 * el + ep + 2.0 * lsb;
        p_prev = tr(info.p);
        tol_min = fmin(tol_min, tol);
        worst = fmax(worst, fabs(tr(info.y_p) - yp_ref) / tol);
    }
    if (mut == MUT_NONE) {
        print_message("smithpid (" BUILD_NAME "): tolerance from %.3g mm, worst |dy_p| / tol = %.3g\n", tol_min, worst);
        assert_true(n_sat > 0);
        assert_true(tol_min < 0.01);
    }
    return worst;
}

static void test_smithpid_prediction_should_match_a_double_precision_model(void **state)
{
    (void)state;
    assert_true(sp_compare(MUT_NONE) <= 1.0);
}

static void test_smithpid_comparison_should_catch_planted_errors(void **state)
{
    int mut;
    (void)state;
    for (mut = MUT_CLASSIC; mut < MUT_N; mut++) {
        const double w = sp_compare(mut);
        if (!(w > 1.0)) {
            print_error("planted error %d not caught (worst/tol %.3g)\n", mut, w);
            fail();
        }
    }
}

/* ---- closed loop with a delay and a step load ------------------------------------------------- */

/*
 * Plant (test_util.h plant2_step): y' = v, v' = (Kv (u + q) - v) / tau_m with an input load q [rpm]
 * from 2 s on; the controller sees y delayed by D periods.  classic = 1: the library's PID on the
 * classic Smith prediction y + yhat(k) - yhat(k-D) of the double model (F_r = 1).
 * Returns r - y at the end (8 s), *peak the largest |r - y| after the load.
 */
#define D_LOOP 20
static double sp_closed_loop(int classic, double q, double *peak)
{
    assg_smithpid_t s;
    assg_pid_t pid;
    assg_smithpid_cfg_t c = base_cfg();
    ref_sp_t m;
    double y = 250.0, v = 0.0, ybuf[D_LOOP + 1];
    const double r = 250.0;
    int k, j;
    c.delay = D_LOOP;
    c.t_f = R(0.01);
    assert_int_equal(assg_smithpid_init(&s, &c), ASSG_OK);
    assert_int_equal(assg_pid_init(&pid, &c.pid), ASSG_OK);
    ref_init(&m, KV, TAU_M, 0.01, D_LOOP, DT);
    m.classic = 1;
    for (j = 0; j <= D_LOOP; j++) {
        ybuf[j] = y;
    }
    *peak = 0.0;
    for (k = 0; k < 8000; k++) {
        const double t = k * DT;
        const double ym = ybuf[D_LOOP]; /* y(k - D) */
        assg_real_t u;
        if (classic) {
            const double yp = ref_predict(&m, tr(R(ym)));
            assert_int_equal(assg_pid_step(&pid, R(r), R(yp), &u, NULL), ASSG_OK);
            ref_advance(&m, tr(u));
        } else {
            assert_int_equal(assg_smithpid_step(&s, R(r), R(ym), &u, NULL), ASSG_OK);
        }
        plant2_step(&y, &v, KV, TAU_M, tr(u), (t >= 2.0) ? KV * q / TAU_M : 0.0, DT);
        for (j = D_LOOP; j > 0; j--) {
            ybuf[j] = ybuf[j - 1];
        }
        ybuf[0] = y;
        if (t >= 2.0) {
            *peak = fmax(*peak, fabs(r - y));
        }
    }
    return r - y;
}

static void test_smithpid_closed_loop_should_reject_a_step_load_where_the_classic_one_does_not(void **state)
{
    const double q = 20.0;                               /* rpm */
    const double classic_err = KV * (D_LOOP * DT) * q;   /* Kv theta q = 1.358 mm */
    double pk_f, pk_c;
    const double e_f = sp_closed_loop(0, q, &pk_f);
    const double e_c = sp_closed_loop(1, q, &pk_c);
    (void)state;
    print_message("smithpid, 20 ms delay, 20 rpm load: steady error %.3g mm filtered (peak %.3g), %.4g mm classic "
                  "(Kv theta q = %.4g; peak %.3g)\n", e_f, pk_f, e_c, classic_err, pk_c);
    assert_true(pk_f > 0.1);                             /* the load did act */
    assert_true(fabs(e_f) < 1e-3);                       /* zero steady error, to the quantisation */
    assert_near(fabs(e_c), classic_err, 0.05 * classic_err);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_smithpid_init_should_refuse_bad_configs),
        cmocka_unit_test(test_smithpid_step_should_refuse_bad_input_and_keep_its_state),
        cmocka_unit_test(test_smithpid_with_no_delay_should_be_the_pid),
        cmocka_unit_test(test_smithpid_model_should_meet_its_conditions),
        cmocka_unit_test(test_smithpid_init_should_compute_its_coefficients_within_rho),
        cmocka_unit_test(test_smithpid_prediction_should_match_a_double_precision_model),
        cmocka_unit_test(test_smithpid_comparison_should_catch_planted_errors),
        cmocka_unit_test(test_smithpid_closed_loop_should_reject_a_step_load_where_the_classic_one_does_not),
    };
    return cmocka_run_group_tests_name("smithpid (" BUILD_NAME ")", tests, NULL, NULL);
}
