/*
 * ADRC (adrc.h): configuration refusals, bad input, agreement with an
 * independent double-precision model (observer gains derived here by
 * Ackermann's formula, not from Herbst's closed form) within a tolerance
 * derived from the roundings, planted errors that the comparison catches,
 * and two closed loops on a discrete motor + integrator plant: a step load
 * rejected with zero steady error, and no wind-up after saturation.
 *
 * Plant figures (params/eha_default.ini, /work/shared/reference/FACTS.md):
 * D = 100 cc/rev (Table 3, pump PU001), piston 25 mm so A_H = 4.909e-4 m^2,
 * Kv = D / A_H = (1e-4 / 60) / 4.909e-4 m/s per rpm = 3.3953 mm/s per rpm;
 * tau_m = 0.01 s ("a 10 ms motor lag"); b0 = Kv / tau_m = 339.53 mm/s^2 per rpm.
 */
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <stdint.h>
#include <cmocka.h>
#include <string.h>
#include "assg/adrc.h"
#include "test_util.h"

#define KV    3.3953   /* mm/s per rpm */
#define TAU_M 0.01     /* s */
#define B0    (KV / TAU_M)
#define DT    0.001

static assg_adrc_cfg_t base_cfg(void)
{
    assg_adrc_cfg_t c;
    memset(&c, 0, sizeof c);
    c.loop.dt_us = 1000u;
    c.loop.u_min = R(-600.0);
    c.loop.u_max = R(600.0);
    c.loop.y_min = R(-10.0);
    c.loop.y_max = R(510.0);
    c.omega_o = R(300.0);
    c.omega_c = R(50.0);
    c.b0 = R(B0);
    c.rd_max = R(2000.0);
    c.rdd_max = R(20000.0);
    return c;
}

static void test_adrc_init_should_refuse_bad_configs(void **state)
{
    assg_adrc_t s;
    assg_adrc_cfg_t c;
    (void)state;
    c = base_cfg();
    assert_int_equal(assg_adrc_init(NULL, &c), ASSG_ERR_NULL);
    assert_int_equal(assg_adrc_init(&s, NULL), ASSG_ERR_NULL);
    c = base_cfg(); c.loop.dt_us = 0u;
    assert_int_equal(assg_adrc_init(&s, &c), ASSG_ERR_CONFIG);
    c = base_cfg(); c.loop.u_min = R(600.0);
    assert_int_equal(assg_adrc_init(&s, &c), ASSG_ERR_CONFIG);
    c = base_cfg(); c.omega_o = R(0.0);
    assert_int_equal(assg_adrc_init(&s, &c), ASSG_ERR_CONFIG);
    c = base_cfg(); c.omega_c = R(-1.0);
    assert_int_equal(assg_adrc_init(&s, &c), ASSG_ERR_CONFIG);
    c = base_cfg(); c.b0 = R(0.0);
    assert_int_equal(assg_adrc_init(&s, &c), ASSG_ERR_CONFIG);
    c = base_cfg(); c.rd_max = R(-1.0);
    assert_int_equal(assg_adrc_init(&s, &c), ASSG_ERR_CONFIG);
    c = base_cfg(); c.rdd_max = R(-1.0);
    assert_int_equal(assg_adrc_init(&s, &c), ASSG_ERR_CONFIG);
    /* omega T beyond the discretisation's range (ASSG_ADRC_WT_MAX = 1): 1001 rad/s at 1 ms */
    c = base_cfg(); c.omega_o = R(1001.0);
    assert_int_equal(assg_adrc_init(&s, &c), ASSG_ERR_CONFIG);
    c = base_cfg(); c.omega_c = R(1001.0);
    assert_int_equal(assg_adrc_init(&s, &c), ASSG_ERR_CONFIG);
    c = base_cfg(); c.omega_o = R(999.0); /* just inside (the fixed build's T is 1.000002 ms) */
    assert_int_equal(assg_adrc_init(&s, &c), ASSG_OK);
#if ASSG_FIXED
    /* b0 T >= 16 and 1 / b0 >= 16 do not fit Q4.27: refused, not wrapped */
    c = base_cfg(); c.b0 = R(20000.0);
    assert_int_equal(assg_adrc_init(&s, &c), ASSG_ERR_OVERFLOW);
    c = base_cfg(); c.b0 = R(0.05);
    assert_int_equal(assg_adrc_init(&s, &c), ASSG_ERR_OVERFLOW);
#else
    c = base_cfg(); c.omega_o = NAN;
    assert_int_equal(assg_adrc_init(&s, &c), ASSG_ERR_CONFIG);
    c = base_cfg(); c.b0 = INFINITY;
    assert_int_equal(assg_adrc_init(&s, &c), ASSG_ERR_CONFIG);
    /* a b0 so small that the observer's l3 / b0 times an innovation leaves the envelope */
    c = base_cfg(); c.b0 = R(1e-30);
    assert_int_equal(assg_adrc_init(&s, &c), ASSG_ERR_OVERFLOW);
#endif
    c = base_cfg();
    assert_int_equal(assg_adrc_init(&s, &c), ASSG_OK);
}

static void test_adrc_step_should_refuse_bad_input_and_keep_its_state(void **state)
{
    assg_adrc_t s, before;
    assg_adrc_cfg_t c = base_cfg();
    assg_real_t u = R(7.0);
    int k;
    (void)state;
    memset(&s, 0, sizeof s);
    assert_int_equal(assg_adrc_step(&s, R(1.0), R(0.0), R(0.0), R(0.0), &u, NULL), ASSG_ERR_STATE);
    assert_near(tr(u), 0.0, 0.0);
    assert_int_equal(assg_adrc_reset(&s), ASSG_ERR_STATE);
    assert_int_equal(assg_adrc_reset(NULL), ASSG_ERR_NULL);
    assert_int_equal(assg_adrc_init(&s, &c), ASSG_OK);
    assert_int_equal(assg_adrc_step(NULL, R(1.0), R(0.0), R(0.0), R(0.0), &u, NULL), ASSG_ERR_NULL);
    assert_int_equal(assg_adrc_step(&s, R(1.0), R(0.0), R(0.0), R(0.0), NULL, NULL), ASSG_ERR_NULL);
    for (k = 0; k < 20; k++) {
        assert_int_equal(assg_adrc_step(&s, R(100.0), R(10.0), R(0.0), R(99.0 + 0.01 * k), &u, NULL), ASSG_OK);
    }
    memcpy(&before, &s, sizeof s);
    u = R(7.0);
    assert_int_equal(assg_adrc_step(&s, R(100.0), R(0.0), R(0.0), R(511.0), &u, NULL), ASSG_ERR_RANGE);
    assert_near(tr(u), 0.0, 0.0);
    assert_int_equal(assg_adrc_step(&s, R(1100.0), R(0.0), R(0.0), R(100.0), &u, NULL), ASSG_ERR_RANGE);
    assert_int_equal(assg_adrc_step(&s, R(100.0), R(2001.0), R(0.0), R(100.0), &u, NULL), ASSG_ERR_RANGE);
    assert_int_equal(assg_adrc_step(&s, R(100.0), R(0.0), R(-20001.0), R(100.0), &u, NULL), ASSG_ERR_RANGE);
#if !ASSG_FIXED
    assert_int_equal(assg_adrc_step(&s, R(100.0), NAN, R(0.0), R(100.0), &u, NULL), ASSG_ERR_NONFINITE);
    assert_int_equal(assg_adrc_step(&s, R(100.0), R(0.0), INFINITY, R(100.0), &u, NULL), ASSG_ERR_NONFINITE);
    assert_int_equal(assg_adrc_step(&s, R(100.0), R(0.0), R(0.0), NAN, &u, NULL), ASSG_ERR_NONFINITE);
#endif
    assert_memory_equal(&before, &s, sizeof s);
}

/* ---- the independent double model ------------------------------------------------------------ */

typedef double m3[3][3];

static void m3_mul(m3 out, m3 a, m3 b)
{
    m3 t;
    int i, j, k;
    for (i = 0; i < 3; i++) {
        for (j = 0; j < 3; j++) {
            t[i][j] = 0.0;
            for (k = 0; k < 3; k++) {
                t[i][j] += a[i][k] * b[k][j];
            }
        }
    }
    memcpy(out, t, sizeof t);
}

/* x solves M x = b (Cramer's rule) */
static void m3_solve(m3 m, const double *b, double *x)
{
    const double det = m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1]) -
                       m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0]) +
                       m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]);
    int c, i, j;
    for (c = 0; c < 3; c++) {
        m3 t;
        for (i = 0; i < 3; i++) {
            for (j = 0; j < 3; j++) {
                t[i][j] = (j == c) ? b[i] : m[i][j];
            }
        }
        x[c] = (t[0][0] * (t[1][1] * t[2][2] - t[1][2] * t[2][1]) - t[0][1] * (t[1][0] * t[2][2] - t[1][2] * t[2][0]) +
                t[0][2] * (t[1][0] * t[2][1] - t[1][1] * t[2][0])) / det;
    }
}

typedef struct {
    double T, b0, kp, kd;
    double phi[3][3], gam[3], L[3];
    double z[3];
    double u_min, u_max;
    int primed;
    int feed_raw;  /* planted error: the observer sees the unlimited command */
    double u_raw_prev;
} ref_adrc_t;

/*
 * The model written from the equations: the ZOH of x' = [0 1 0; 0 0 1; 0 0 0] x + [0 b0 0]' u (Gao's
 * extended state), the current observer x(k) = x- + L (y - C x-) with L placed by Ackermann's formula
 * for the pair (Phi, C Phi) so that Phi - L C Phi has the triple eigenvalue exp(-omega_o T), and
 * Gao's law u = (omega_c^2 (r - z1) + 2 omega_c (rd - z2) + rdd - z3) / b0.
 */
static void ref_init(ref_adrc_t *m, double T, double wo, double wc, double b0, double u_min, double u_max)
{
    const double beta = exp(-wo * T);
    m3 h, phi, phi2, a, a2;
    double col[3], e3[3] = { 0.0, 0.0, 1.0 };
    int i, j;
    memset(m, 0, sizeof *m);
    m->T = T;
    m->b0 = b0;
    m->kp = wc * wc;
    m->kd = 2.0 * wc;
    m->u_min = u_min;
    m->u_max = u_max;
    for (i = 0; i < 3; i++) {
        for (j = 0; j < 3; j++) {
            m->phi[i][j] = (i == j) ? 1.0 : 0.0;
        }
    }
    m->phi[0][1] = T;
    m->phi[0][2] = T * T / 2.0;
    m->phi[1][2] = T;
    m->gam[0] = b0 * T * T / 2.0;
    m->gam[1] = b0 * T;
    m->gam[2] = 0.0;
    /* observability matrix of (Phi, H), H = C Phi: rows H, H Phi, H Phi^2 */
    memcpy(phi, m->phi, sizeof phi);
    m3_mul(phi2, phi, phi);
    for (j = 0; j < 3; j++) {
        h[0][j] = m->phi[0][j];
        h[1][j] = phi2[0][j];
    }
    {
        m3 phi3;
        m3_mul(phi3, phi2, phi);
        for (j = 0; j < 3; j++) {
            h[2][j] = phi3[0][j];
        }
    }
    /* alpha(Phi) = (Phi - beta I)^3 */
    memcpy(a, m->phi, sizeof a);
    for (i = 0; i < 3; i++) {
        a[i][i] -= beta;
    }
    m3_mul(a2, a, a);
    m3_mul(a2, a2, a);
    m3_solve(h, e3, col);
    for (i = 0; i < 3; i++) {
        m->L[i] = a2[i][0] * col[0] + a2[i][1] * col[1] + a2[i][2] * col[2];
    }
}

static double ref_step(ref_adrc_t *m, double r, double rd, double rdd, double y, double u_sat_prev, double *u_raw)
{
    double u;
    if (!m->primed) {
        m->z[0] = y;
        m->z[1] = 0.0;
        m->z[2] = 0.0;
        m->primed = 1;
    } else {
        const double up = m->feed_raw ? m->u_raw_prev : u_sat_prev;
        double xm[3], inn;
        int i;
        for (i = 0; i < 3; i++) {
            xm[i] = m->phi[i][0] * m->z[0] + m->phi[i][1] * m->z[1] + m->phi[i][2] * m->z[2] + m->gam[i] * up;
        }
        inn = y - xm[0];
        for (i = 0; i < 3; i++) {
            m->z[i] = xm[i] + m->L[i] * inn;
        }
    }
    *u_raw = (m->kp * (r - m->z[0]) + m->kd * (rd - m->z[1]) + rdd - m->z[2]) / m->b0;
    m->u_raw_prev = *u_raw;
    u = *u_raw;
    return (u > m->u_max) ? m->u_max : ((u < m->u_min) ? m->u_min : u);
}

static void test_adrc_model_gains_should_be_herbsts(void **state)
{
    /* Ackermann's L against the closed form of FACTS.md (Herbst 2013): omega_o = 300 rad/s, T = 1 ms
     * gives beta = 0.741, L = [0.593, 175.4, 17411]: a check of the reference model itself */
    ref_adrc_t m;
    (void)state;
    ref_init(&m, DT, 300.0, 50.0, B0, -600.0, 600.0);
    assert_near(m.L[0], 0.593, 0.001);
    assert_near(m.L[1], 175.4, 0.1);
    assert_near(m.L[2], 17411.0, 2.0);
}

/* the premise of the comparison's tolerance: every coefficient of init lies within rho |c| + 2 LSB of its
 * exact value (from the double model: Ackermann's L, the ZOH's Gamma, Gao's gains) */
static void test_adrc_init_should_compute_its_coefficients_within_rho(void **state)
{
    const double rho = ASSG_FIXED ? 2e-5 : 2e-6;
    const double lc = ASSG_FIXED ? 2.0 * ASSG_COEF_LSB : 0.0, lr = ASSG_FIXED ? 2.0 * ASSG_REAL_LSB : 0.0;
    assg_adrc_t s;
    assg_adrc_cfg_t c = base_cfg();
    ref_adrc_t m;
    int k;
    (void)state;
    for (k = 0; k < 3; k++) {
        static const double wo[3] = { 300.0, 50.0, 990.0 }, wc[3] = { 50.0, 5.0, 200.0 };
        c.omega_o = R(wo[k]);
        c.omega_c = R(wc[k]);
        assert_int_equal(assg_adrc_init(&s, &c), ASSG_OK);
        ref_init(&m, DT, wo[k], wc[k], tr(c.b0), -600.0, 600.0);
        assert_near(tc(s.t), DT, rho * DT + lc);
        assert_near(tc(s.g1), m.gam[0], rho * m.gam[0] + lc);
        assert_near(tc(s.g2), m.gam[1], rho * m.gam[1] + lc);
        assert_near(tc(s.l1), m.L[0], rho * m.L[0] + lc);
        assert_near(tr(s.l2), m.L[1], rho * m.L[1] + lr);
        assert_near(tr(s.l3b), m.L[2] / m.b0, rho * m.L[2] / m.b0 + lr);
        assert_near(tr(s.kp_b), m.kp / m.b0, rho * m.kp / m.b0 + lr);
        assert_near(tr(s.kd_b), m.kd / m.b0, rho * m.kd / m.b0 + lr);
        assert_near(tc(s.inv_b0), 1.0 / m.b0, rho / m.b0 + lc);
    }
}

/* planted errors of the model, which the comparison must catch */
enum { MUT_NONE, MUT_L2_SIGN, MUT_B0, MUT_FEED_RAW, MUT_N };

/* Runs the library and the model on the same inputs (the model observes the library's saturated
 * command, so that the comparison measures the step, not an open integrator); returns the largest
 * |u - u_ref| divided by the tolerance derived below. */
#define NPOW 400
static double adrc_compare(int mut)
{
    /*
     * The tolerance, from the roundings, step by step.  Per step, each state of the library picks up
     *  - the rounding of its products and sums: fixed 0.5 LSB (Q16.16) per rounded product, float
     *    one ulp (2^-24 relative) per operation at the state's magnitude;
     *  - its coefficients' own errors times the signal they multiply: every coefficient lies within
     *    rho |c| of its exact value, rho = 2e-5 fixed (T is 134218 / 2^27 s, 2e-6 relative, and the
     *    chains through 1 - beta, 1 / b0, inv_dt / b0 add a few LSB each), 2e-6 float (~32 ulp).
     * The error of the observer's state obeys e(k) = A e(k-1) + delta(k), A = Phi - L C Phi in the
     * library's coordinates (z1, z2, w = z3 / b0), so |e(k)| <= sum_n |A^n| |delta(k - n)|
     * elementwise: eb below, over the last NPOW steps (|A^NPOW| < 1e-30: the rest is nothing).  The command adds the law's gains times eb, the gains' own errors times their
     * signals, and its rounding.  The signals are the library's (info), so that a planted error of
     * the model cannot widen its own tolerance.
     */
    const double rho = ASSG_FIXED ? 2e-5 : 2e-6;
    const double ulp = 0x1p-24;
    assg_adrc_t s;
    assg_adrc_cfg_t c = base_cfg();
    ref_adrc_t m, mm;
    double worst = 0.0, tol_min = 1e9, eb[3], u_prev = 0.0;
    static m3 pw[NPOW];          /* |A^n| */
    static double hist[3000][3]; /* delta(k) */
    m3 a, p;
    int i, j, k, n, n_sat = 0;
    const int N = 3000;
    assert_int_equal(assg_adrc_init(&s, &c), ASSG_OK);
    ref_init(&mm, DT, 300.0, 50.0, B0, -600.0, 600.0);
    for (i = 0; i < 3; i++) {
        for (j = 0; j < 3; j++) {
            a[i][j] = mm.phi[i][j] - mm.L[i] * mm.phi[0][j];
            p[i][j] = (i == j) ? 1.0 : 0.0;
        }
    }
    for (i = 0; i < 3; i++) { /* into the coordinates (z1, z2, z3 / b0) */
        a[i][2] *= mm.b0;
        a[2][i] /= mm.b0;
    }
    for (n = 0; n < NPOW; n++) {
        for (i = 0; i < 3; i++) {
            for (j = 0; j < 3; j++) {
                pw[n][i][j] = fabs(p[i][j]);
            }
        }
        m3_mul(p, p, a);
    }
    assert_true(fabs(p[0][0]) + fabs(p[1][1]) + fabs(p[2][2]) + fabs(p[0][2]) + fabs(p[2][0]) < 1e-30);
    m = mm;
    if (mut == MUT_L2_SIGN) {
        m.L[1] = -m.L[1];
    } else if (mut == MUT_B0) {
        m.b0 *= 1.1;
        m.gam[0] *= 1.1;
        m.gam[1] *= 1.1;
    } else if (mut == MUT_FEED_RAW) {
        m.feed_raw = 1;
    }
    for (k = 0; k < N; k++) {
        const double t = k * DT, w = 2.0 * TEST_PI * 0.5;
        /* a sine reference with its derivatives; a measurement that lags it, with a 20 mm step at
         * 1.5 s that drives the command into its limit for a while */
        const double r = 250.0 + 100.0 * sin(w * t), rd = 100.0 * w * cos(w * t), rdd = -100.0 * w * w * sin(w * t);
        const double y = 250.0 + 97.0 * sin(w * t - 0.05) + ((k >= 1500) ? 20.0 : 0.0) + 0.02 * sin(977.0 * t);
        const assg_real_t rq = R(r), rdq = R(rd), rddq = R(rdd), yq = R(y);
        assg_real_t u;
        assg_adrc_info_t info;
        double ur, um, tol;
        const double z2 = fabs(tr(s.z2)), v = fabs(tr(s.w)) + fabs(u_prev);
        assert_int_equal(assg_adrc_step(&s, rq, rdq, rddq, yq, &u, &info), ASSG_OK);
        um = ref_step(&m, tr(rq), tr(rdq), tr(rddq), tr(yq), u_prev, &ur);
        n_sat += (info.sat_dir != 0);
        assert_int_equal(info.clamped, 0);
        {
            const double inn = fabs(tr(info.innov));
            const double l1 = ASSG_FIXED ? ASSG_REAL_LSB : fabs(tr(info.z1)) * ulp;
            const double l2 = ASSG_FIXED ? ASSG_REAL_LSB : (z2 + fabs(tr(info.z2))) * ulp;
            const double l3 = ASSG_FIXED ? ASSG_REAL_LSB : (v + fabs(tr(info.w))) * ulp;
            const double lu = ASSG_FIXED ? ASSG_REAL_LSB : fabs(tr(info.u_raw)) * ulp;
            double dl[3];
            dl[0] = 3.0 * l1 + rho * (DT * z2 + mm.gam[0] * v + mm.L[0] * inn);
            dl[1] = 2.0 * l2 + rho * (mm.gam[1] * v + mm.L[1] * inn);
            dl[2] = 2.0 * l3 + rho * (mm.L[2] / mm.b0 * inn);
            if (k == 0) {
                dl[0] = l1; /* the seed z1 = y */
                dl[1] = 0.0;
                dl[2] = 0.0;
            }
            memcpy(hist[k], dl, sizeof dl);
            for (i = 0; i < 3; i++) {
                eb[i] = 0.0;
                for (n = 0; n < NPOW && n <= k; n++) {
                    eb[i] += pw[n][i][0] * hist[k - n][0] + pw[n][i][1] * hist[k - n][1] + pw[n][i][2] * hist[k - n][2];
                }
            }
            tol = mm.kp / mm.b0 * eb[0] + mm.kd / mm.b0 * eb[1] + eb[2] +
                  rho * (mm.kp / mm.b0 * fabs(tr(rq) - tr(info.z1)) + mm.kd / mm.b0 * fabs(tr(rdq) - tr(info.z2)) +
                         fabs(tr(rddq)) / mm.b0) +
                  4.0 * lu + 4.0 * (ASSG_FIXED ? ASSG_REAL_LSB : 600.0 * ulp);
        }
        tol_min = fmin(tol_min, tol);
        worst = fmax(worst, fabs(tr(u) - um) / tol);
        u_prev = tr(u);
    }
    if (mut == MUT_NONE) {
        print_message("adrc (" BUILD_NAME "): tolerance from %.3g rpm, worst |du| / tol = %.3g\n", tol_min, worst);
        assert_true(n_sat > 10);  /* the step did saturate the command */
    }
    return worst;
}

static void test_adrc_step_should_match_a_double_precision_model(void **state)
{
    (void)state;
    assert_true(adrc_compare(MUT_NONE) <= 1.0);
}

static void test_adrc_comparison_should_catch_planted_errors(void **state)
{
    int mut;
    (void)state;
    for (mut = MUT_L2_SIGN; mut < MUT_N; mut++) {
        const double w = adrc_compare(mut);
        if (!(w > 1.0)) {
            print_error("planted error %d not caught (worst/tol %.3g)\n", mut, w);
            fail();
        }
    }
}

/* ---- closed loops ------------------------------------------------------------------------------ */

typedef struct {
    double final_err;  /* |r - y| at the end */
    double peak_dev;   /* largest |r - y| after the load */
    double overshoot;  /* largest y - r_final after the step */
    int n_sat;
} cl_result_t;

/*
 * Plant (test_util.h plant2_step): y' = v, v' = (Kv (u + q) - v) / tau_m, q an input load in rpm
 * (d = Kv q / tau_m).  The reference steps from r0 to r1 at t = 0.1 s; the load q steps in at t_load.
 */
static cl_result_t adrc_closed_loop(double r0, double r1, double q, double t_load, int windup_model)
{
    assg_adrc_t s;
    assg_adrc_cfg_t c = base_cfg();
    ref_adrc_t m;
    cl_result_t res = { 0.0, 0.0, 0.0, 0 };
    double y = r0, v = 0.0;
    int k;
    const int N = 4000;
    c.omega_c = R(30.0);
    c.omega_o = R(200.0);
    assert_int_equal(assg_adrc_init(&s, &c), ASSG_OK);
    ref_init(&m, DT, 200.0, 30.0, B0, -600.0, 600.0);
    m.feed_raw = 1;
    for (k = 0; k < N; k++) {
        const double t = k * DT;
        const double r = (t >= 0.1) ? r1 : r0;
        const double ql = (t >= t_load) ? q : 0.0;
        double u;
        if (windup_model) {
            double ur;
            u = ref_step(&m, r, 0.0, 0.0, y, 0.0, &ur);
        } else {
            assg_real_t uq;
            assg_adrc_info_t info;
            assert_int_equal(assg_adrc_step(&s, R(r), R(0.0), R(0.0), R(y), &uq, &info), ASSG_OK);
            u = tr(uq);
            res.n_sat += (info.sat_dir != 0);
        }
        plant2_step(&y, &v, KV, TAU_M, u, KV * ql / TAU_M, DT);
        if (t >= 0.1) {
            res.overshoot = fmax(res.overshoot, (r1 > r0) ? y - r1 : r1 - y);
        }
        if (t >= t_load) {
            res.peak_dev = fmax(res.peak_dev, fabs(r - y));
        }
    }
    res.final_err = fabs(r1 - y);
    return res;
}

static void test_adrc_closed_loop_should_reject_a_step_load_with_zero_steady_error(void **state)
{
    /* a 50 rpm input load (in command units: a speed the motor must hold against it) at 1 s, set point 250 mm */
    const cl_result_t res = adrc_closed_loop(250.0, 250.0, 50.0, 1.0, 0);
    (void)state;
    print_message("adrc load: peak %.4g mm, final %.3g mm\n", res.peak_dev, res.final_err);
    assert_true(res.peak_dev > 0.1);   /* the load did act */
    assert_true(res.peak_dev < 10.0);
    assert_true(res.final_err < 1e-3); /* zero steady error, to the quantisation */
}

static void test_adrc_closed_loop_should_not_wind_up_after_saturation(void **state)
{
    /*
     * A 400 mm step: omega_c^2 / b0 400 mm = 1060 rpm, beyond the 600 rpm limit (2037 mm/s), against
     * a 100 mm step that never saturates.  Both overshoot a little, because the motor lag's -y'/tau_m
     * is part of the "total disturbance" the ESO must track; with the saturated command fed back the
     * saturated step overshoots no more (relative to its size) than the linear one, while the same
     * observer fed the unlimited command (the double model with that planted) winds up.
     */
    const cl_result_t lin = adrc_closed_loop(50.0, 150.0, 0.0, 10.0, 0);
    const cl_result_t lib = adrc_closed_loop(50.0, 450.0, 0.0, 10.0, 0);
    const cl_result_t raw = adrc_closed_loop(50.0, 450.0, 0.0, 10.0, 1);
    (void)state;
    print_message("adrc overshoot: 100 mm step (linear) %.3g mm; 400 mm step %.3g mm (saturated u fed back), "
                  "%.3g mm (raw u fed back)\n", lin.overshoot, lib.overshoot, raw.overshoot);
    assert_int_equal(lin.n_sat, 0);
    assert_true(lib.n_sat > 20);                              /* the command did saturate */
    assert_true(lib.overshoot / 400.0 <= lin.overshoot / 100.0);
    assert_true(lib.final_err < 1e-3);
    assert_true(raw.overshoot > 4.0 * lib.overshoot);         /* the observer fed u_raw winds up */
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_adrc_init_should_refuse_bad_configs),
        cmocka_unit_test(test_adrc_step_should_refuse_bad_input_and_keep_its_state),
        cmocka_unit_test(test_adrc_model_gains_should_be_herbsts),
        cmocka_unit_test(test_adrc_init_should_compute_its_coefficients_within_rho),
        cmocka_unit_test(test_adrc_step_should_match_a_double_precision_model),
        cmocka_unit_test(test_adrc_comparison_should_catch_planted_errors),
        cmocka_unit_test(test_adrc_closed_loop_should_reject_a_step_load_with_zero_steady_error),
        cmocka_unit_test(test_adrc_closed_loop_should_not_wind_up_after_saturation),
    };
    return cmocka_run_group_tests_name("adrc (" BUILD_NAME ")", tests, NULL, NULL);
}
