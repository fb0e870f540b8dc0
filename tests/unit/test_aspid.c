/*
 * ASPID (eq. 21 with bounds, dead zone and leakage): the update rule step by
 * step, each drift guard, bounds under a long noisy run, closed loop.
 */
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <stdint.h>
#include <cmocka.h>
#include <string.h>
#include "assg/aspid.h"
#include "test_util.h"

static assg_aspid_cfg_t base_cfg(void)
{
    assg_aspid_cfg_t c;
    memset(&c, 0, sizeof c);
    c.smc.loop.dt_us = 1000u;
    c.smc.loop.u_min = R(-200.0);
    c.smc.loop.u_max = R(200.0);
    c.smc.loop.y_min = R(-100.0);
    c.smc.loop.y_max = R(600.0);
    c.smc.loop.d_tau = R(0.0);
    c.smc.loop.d_ref_weight = R(1.0);
    c.smc.kp = R(10.0);
    c.smc.ki = R(5.0);
    c.smc.kd = R(0.05);
    c.smc.c1 = R(20.0);
    c.smc.c0 = R(100.0);
    c.smc.k_max = R(0.0);
    c.smc.beta = R(1.0);
    c.smc.integ_limit = R(10.0);
    c.eta_p = C(1e-3);
    c.eta_i = C(2e-3);
    c.eta_d = C(1e-4);
    c.kp_min = R(5.0);  c.kp_max = R(14.0);
    c.ki_min = R(0.0);  c.ki_max = R(10.0);
    c.kd_min = R(0.0);  c.kd_max = R(0.1);
    c.s_dead = R(0.0);
    c.leak = C(0.0);
    return c;
}

static void test_aspid_init_should_reject_invalid_configs(void **state)
{
    assg_aspid_t s;
    assg_aspid_cfg_t c;
    (void)state;
    c = base_cfg();
    assert_int_equal(assg_aspid_init(NULL, &c), ASSG_ERR_NULL);
    assert_int_equal(assg_aspid_init(&s, NULL), ASSG_ERR_NULL);
    c = base_cfg(); c.kp_max = R(9.0);   /* nominal above the upper bound */
    assert_int_equal(assg_aspid_init(&s, &c), ASSG_ERR_CONFIG);
    c = base_cfg(); c.ki_min = R(6.0);   /* nominal below the lower bound */
    assert_int_equal(assg_aspid_init(&s, &c), ASSG_ERR_CONFIG);
    c = base_cfg(); c.kd_min = R(-0.1);  /* negative gain allowed by the bounds */
    assert_int_equal(assg_aspid_init(&s, &c), ASSG_ERR_CONFIG);
    c = base_cfg(); c.eta_p = C(-1e-3);
    assert_int_equal(assg_aspid_init(&s, &c), ASSG_ERR_CONFIG);
    c = base_cfg(); c.leak = C(1.0);
    assert_int_equal(assg_aspid_init(&s, &c), ASSG_ERR_CONFIG);
    c = base_cfg(); c.s_dead = R(-1.0);
    assert_int_equal(assg_aspid_init(&s, &c), ASSG_ERR_CONFIG);
    c = base_cfg(); c.smc.c0 = R(0.0);   /* Hurwitz check of the inner SMCPID */
    assert_int_equal(assg_aspid_init(&s, &c), ASSG_ERR_CONFIG);
    c = base_cfg(); c.law = 2u;          /* no such law */
    assert_int_equal(assg_aspid_init(&s, &c), ASSG_ERR_CONFIG);
    c = base_cfg(); c.sigma_d = C(0.01); /* sigma under eq. 21 */
    assert_int_equal(assg_aspid_init(&s, &c), ASSG_ERR_CONFIG);
    c = base_cfg(); c.law = ASSG_ASPID_LAW_SIGMA; c.sigma_p = C(0.01); c.sigma_i = C(0.01); /* kd adapts, no sigma_d */
    assert_int_equal(assg_aspid_init(&s, &c), ASSG_ERR_CONFIG);
    c.sigma_d = C(1.0);
    assert_int_equal(assg_aspid_init(&s, &c), ASSG_ERR_CONFIG);
    c.sigma_d = C(-0.01);
    assert_int_equal(assg_aspid_init(&s, &c), ASSG_ERR_CONFIG);
    c.sigma_d = C(0.01);
    assert_int_equal(assg_aspid_init(&s, &c), ASSG_OK);
    c.eta_d = C(0.0); c.sigma_d = C(0.0); /* a gain that does not adapt needs no sigma */
    assert_int_equal(assg_aspid_init(&s, &c), ASSG_OK);
    c = base_cfg();
    assert_int_equal(assg_aspid_init(&s, &c), ASSG_OK);
}

/*
 * An independent double-precision ASPID, written from the equations (docs/controller.md, eqs. 6, 9, 15-16,
 * 21-23 and the guards of aspid.h), computed from r and y only: the error and its derivative, the clamped
 * and conditionally integrated int(e), S, the command with its clip, then eq. 21 with the dead zone, the
 * leak on adapting steps, the projection into [k_min, k_max] and, for law 1, sigma-modification on every
 * step.  Its configuration is the build's quantised one (tr/tc of the cfg), so the comparison sees only
 * the build's arithmetic.  Alongside, it accumulates a bound on how far the build may be from it
 * (ref_tol): each fixed Q16.16 operation rounds by 1/2 LSB, each binary32 one by 2^-24 relative (2^-21 for
 * a term of a few operations), dt (Q4.27) and 1/dt (Q16.16) are rounded, and a difference in S and in the
 * regressors enters the gains through eta, then the command through the gains.
 */
typedef struct {
    double dt, inv_dt, w, u_min, u_max, c1, c0, k_sw, beta, ilim;
    double k0[3], kmin[3], kmax[3], eta[3], leak, s_dead, sigma[3];
    int primed, sat_dir;
    double prev_dsig, prev_wr, de, ie, k[3];
    /* the bound on |build - reference| */
    double d_ie, d_k[3];
} aspid_ref_t;

typedef struct {
    double u, u_raw, e, de, ie, s, k_used[3], k_next[3];
    int adapted, ambiguous;
    double tol_u, tol_k[3], tol_s;
} aspid_ref_out_t;

static void ref_init(aspid_ref_t *m, const assg_aspid_cfg_t *c)
{
    memset(m, 0, sizeof *m);
    m->dt = (double)c->smc.loop.dt_us * 1e-6;
    m->inv_dt = 1.0 / m->dt;
    m->w = tr(c->smc.loop.d_ref_weight);
    m->u_min = tr(c->smc.loop.u_min);
    m->u_max = tr(c->smc.loop.u_max);
    m->c1 = tr(c->smc.c1);
    m->c0 = tr(c->smc.c0);
    m->k_sw = tr(c->smc.k_max);
    m->beta = tr(c->smc.beta);
    m->ilim = tr(c->smc.integ_limit);
    m->k0[0] = tr(c->smc.kp); m->kmin[0] = tr(c->kp_min); m->kmax[0] = tr(c->kp_max); m->eta[0] = tc(c->eta_p);
    m->k0[1] = tr(c->smc.ki); m->kmin[1] = tr(c->ki_min); m->kmax[1] = tr(c->ki_max); m->eta[1] = tc(c->eta_i);
    m->k0[2] = tr(c->smc.kd); m->kmin[2] = tr(c->kd_min); m->kmax[2] = tr(c->kd_max); m->eta[2] = tc(c->eta_d);
    m->leak = tc(c->leak);
    m->s_dead = tr(c->s_dead);
    m->sigma[0] = tc(c->sigma_p);
    m->sigma[1] = tc(c->sigma_i);
    m->sigma[2] = tc(c->sigma_d);
    memcpy(m->k, m->k0, sizeof m->k);
}

static double clampd(double x, double lo, double hi)
{
    return (x < lo) ? lo : ((x > hi) ? hi : x);
}

/* the adaptation decision of the step: |S| > s_dead without clipping; where |S| lies within the bound
 * tol_s of s_dead either decision is right, and the reference takes the build's (build_adapted) */
static void ref_step(aspid_ref_t *m, double r, double y, int build_adapted, aspid_ref_out_t *o)
{
#if ASSG_FIXED
    const double lsb = 1.0 / 65536.0, f = 0.0;  /* fixed: absolute roundings */
#else
    const double lsb = 0.0, f = 0x1p-21;         /* float: relative roundings of each term */
#endif
    const double e = r - y, dsig = m->w * r - y;
    double raw = 0.0, u_sw, d_de, d_s, d_iex, pid;
    int i;
    if (!m->primed) {
        m->primed = 1;
        m->de = 0.0;        /* the first derivative is 0 in the build too: no error */
        d_de = 0.0;
    } else {
        raw = (dsig - m->prev_dsig) * m->inv_dt;
        m->de = raw;        /* d_tau = 0 in these tests: no filter */
        /* fixed: w r - y exact (w, r on the 2^-8 grid), 1/dt and the product 1/2 LSB each;
         * float: w r - y in both samples (2^-23 of their size) times 1/dt, and the product */
        d_de = fabs(dsig - m->prev_dsig) * 0.5 * lsb + 0.5 * lsb +
               ((f > 0.0) ? 0x1p-24 * (fabs(m->w * r) + fabs(dsig) + m->prev_wr + fabs(m->prev_dsig)) * m->inv_dt +
                            0x1p-23 * fabs(raw) : 0.0);
    }
    m->prev_dsig = dsig;
    m->prev_wr = fabs(m->w * r);
    /* anti-windup by conditional integration, then the clamp to +-integ_limit (1-Lipschitz) */
    if (!((m->sat_dir > 0 && e > 0.0) || (m->sat_dir < 0 && e < 0.0))) {
        m->ie = clampd(m->ie + e * m->dt, -m->ilim, m->ilim);
        /* fixed: e dt with dt in Q4.27 (2^-28 |e|) and its rounding (2^-33); float: the sum */
        m->d_ie += fabs(e) * 0x1p-27 + 0x1p-32 + f * (fabs(m->ie) + fabs(e) * m->dt);
    }
    o->s = m->de + m->c1 * e + m->c0 * m->ie;                                   /* eq. 9 */
    d_s = d_de + m->c0 * m->d_ie + 2.0 * lsb + f * (fabs(m->de) + m->c1 * fabs(e) + m->c0 * fabs(m->ie));
    u_sw = m->k_sw * clampd(o->s / m->beta, -1.0, 1.0);                            /* eqs. 22-23 */
    pid = m->k[0] * e + m->k[1] * m->ie + m->k[2] * m->de;                         /* eq. 16 */
    o->u_raw = pid + u_sw;                                                       /* eq. 15 */
    o->u = clampd(o->u_raw, m->u_min, m->u_max);
    m->sat_dir = (o->u_raw > m->u_max) ? 1 : ((o->u_raw < m->u_min) ? -1 : 0);
    /* the command: the gains' differences times the regressors, the gains times the regressors'
     * differences, u_sw Lipschitz with k_sw / beta in S (and 1/beta's rounding: 1 LSB), the roundings */
    /* the build's int(e) as a regressor is its Q32.32 state rounded to Q16.16 (1/2 LSB) */
    d_iex = m->d_ie + 0.5 * lsb;
    o->tol_u = m->d_k[0] * fabs(e) + m->d_k[1] * fabs(m->ie) + m->d_k[2] * fabs(m->de) +
               m->k[1] * d_iex + m->k[2] * d_de + (m->d_k[1] * d_iex + m->d_k[2] * d_de) +
               m->k_sw / m->beta * d_s + m->k_sw * fabs(o->s) * lsb + 8.0 * lsb +
               f * (fabs(m->k[0] * e) + fabs(m->k[1] * m->ie) + fabs(m->k[2] * m->de) + fabs(u_sw) + fabs(o->u_raw));
    o->tol_s = d_s;
    o->e = e;
    o->de = m->de;
    o->ie = m->ie;
    memcpy(o->k_used, m->k, sizeof m->k);
    o->ambiguous = (fabs(fabs(o->s) - m->s_dead) <= d_s);
    o->adapted = (m->sat_dir == 0 && (o->ambiguous ? build_adapted : fabs(o->s) > m->s_dead));
    for (i = 0; i < 3; i++) {
        const double x = (i == 0) ? e : ((i == 1) ? m->ie : m->de);
        const double dx = (i == 0) ? 0.0 : ((i == 1) ? d_iex : d_de);
        if (o->adapted) {
            m->k[i] += m->eta[i] * o->s * x;                                     /* eq. 21 */
            m->k[i] -= m->leak * (m->k[i] - m->k0[i]);                           /* leak */
            m->k[i] = clampd(m->k[i], m->kmin[i], m->kmax[i]);                   /* projection */
            /* eta S x with S, x off by d_s, dx; the gain's rounding (float k + d, the leak term:
             * 2^-22 k; fixed: the Q32.32 products, 2^-31); leak and clamp do not grow a difference */
            m->d_k[i] += m->eta[i] * (d_s * fabs(x) + fabs(o->s) * dx + d_s * dx) +
                         (f > 0.0 ? m->eta[i] * f * fabs(o->s * x) + 0x1p-22 * m->kmax[i] : 0x1p-31);
        }
        if (m->sigma[i] > 0.0) {                                                 /* law 1, every step */
            m->k[i] = clampd(m->k[i] - m->sigma[i] * (m->k[i] - m->k0[i]), m->kmin[i], m->kmax[i]);
            m->d_k[i] += (f > 0.0) ? 0x1p-22 * m->kmax[i] : 0x1p-31;
        }
        o->k_next[i] = m->k[i];
        /* info reports the gains as Q16.16 (1/2 LSB) or binary32 (2^-24) */
        o->tol_k[i] = m->d_k[i] + 0.5 * lsb + 0x1p-24 * m->kmax[i];
    }
}

/* r, y on the 2^-8 grid (both builds hold them and w r exactly) */
static double grid8(double x)
{
    return floor(x * 256.0 + 0.5) / 256.0;
}

/* the build against the reference, step by step, over n steps of a reference sine and a lagging,
 * perturbed measurement; counts the steps that adapted and the gains' clamp hits */
static void aspid_against_reference(const assg_aspid_cfg_t *c, int n, int *n_adapted, int *n_clamped)
{
    assg_aspid_t s;
    aspid_ref_t m;
    aspid_ref_out_t o;
    assg_aspid_info_t in;
    assg_real_t u;
    int k, i, n_ambiguous = 0;
    double worst = 0.0;
    assert_int_equal(assg_aspid_init(&s, c), ASSG_OK);
    ref_init(&m, c);
    *n_adapted = 0;
    *n_clamped = 0;
    for (k = 0; k < n; k++) {
        const double t = k * 1e-3;
        const double r = grid8(100.0 + 20.0 * sin(2.0 * TEST_PI * 2.0 * t));
        const double y = grid8(100.0 + 17.0 * sin(2.0 * TEST_PI * 2.0 * t - 0.4) + 0.3 * sin(2.0 * TEST_PI * 37.0 * t));
        assert_int_equal(assg_aspid_step(&s, R(r), R(y), &u, &in), ASSG_OK);
        ref_step(&m, r, y, in.adapted, &o);
        /* the decisions must be the same in both (the dead zone's is, outside its ambiguous band); the
         * test's signal keeps the command away from its limits by more than the bound */
        n_ambiguous += o.ambiguous;
        if (o.u_raw >= m.u_max - o.tol_u || o.u_raw <= m.u_min + o.tol_u) {
            fail_msg("step %d: u_raw %g within %g of a limit: the test signal must avoid clipping", k, o.u_raw, o.tol_u);
        }
        assert_int_equal(in.adapted, o.adapted);
        assert_near(tr(in.smc.s), o.s, o.tol_s + 0.5 * REAL_LSB);
        assert_near(tr(u), o.u, o.tol_u);
        worst = fmax(worst, fabs(tr(u) - o.u) / o.tol_u);
        assert_near(tr(in.kp_next), o.k_next[0], o.tol_k[0]);
        assert_near(tr(in.ki_next), o.k_next[1], o.tol_k[1]);
        assert_near(tr(in.kd_next), o.k_next[2], o.tol_k[2]);
        *n_adapted += o.adapted;
        for (i = 0; i < 3; i++) {
            *n_clamped += (o.k_next[i] == m.kmin[i] || o.k_next[i] == m.kmax[i]);
        }
    }
    print_message("ASPID vs reference (law %u): largest |u - u_ref| / tol %.3g, %d adapting steps, "
                  "%d gain-steps at a bound, %d steps with |S| within the bound of s_dead (" BUILD_NAME ")\n",
                  (unsigned)c->law, worst, *n_adapted, *n_clamped, n_ambiguous);
    assert_true(n_ambiguous < n / 100);
}

/* the gradient, the leak and the projection, step by step: eq. 21 (law 0), and law 1 */
static assg_aspid_cfg_t reference_cfg(void)
{
    assg_aspid_cfg_t c = base_cfg();
    c.smc.k_max = R(2.0);
    c.eta_p = C(2e-3);
    c.eta_i = C(4e-2);    /* ki reaches its bounds */
    c.eta_d = C(1e-4);
    c.ki_min = R(3.0);
    c.ki_max = R(7.0);
    c.s_dead = R(30.0);   /* about a third of the steps in the dead zone */
    c.leak = C(0.01);     /* set before init: the instance leaks */
    c.smc.loop.u_min = R(-1000.0); /* no clipping: the anti-windup decision is tested elsewhere */
    c.smc.loop.u_max = R(1000.0);
    return c;
}

static void test_aspid_should_follow_an_independent_reference_of_eq21_with_leak_and_clamps(void **state)
{
    assg_aspid_cfg_t c = reference_cfg();
    int adapted, clamped;
    (void)state;
    aspid_against_reference(&c, 3000, &adapted, &clamped);
    /* the run exercised what it claims: adaptation, the dead zone and the projection */
    assert_true(adapted > 300 && adapted < 2900);
    assert_true(clamped > 100);
}

static void test_aspid_should_follow_an_independent_reference_of_the_sigma_law(void **state)
{
    assg_aspid_cfg_t c = reference_cfg();
    int adapted, clamped;
    (void)state;
    c.law = ASSG_ASPID_LAW_SIGMA;
    c.sigma_p = C(0.002);
    c.sigma_i = C(0.02);
    c.sigma_d = C(0.005);
    aspid_against_reference(&c, 3000, &adapted, &clamped);
    assert_true(adapted > 300 && adapted < 2900);
}

static void test_aspid_step_should_not_adapt_inside_the_dead_zone(void **state)
{
    assg_aspid_t s;
    assg_aspid_cfg_t c = base_cfg();
    assg_aspid_info_t in;
    assg_real_t u;
    (void)state;
    c.s_dead = R(5.0);
    assert_int_equal(assg_aspid_init(&s, &c), ASSG_OK);
    /* S = c1 e + c0 e dt = 20*0.1 + 0.01 = 2.01 < 5 */
    assert_int_equal(assg_aspid_step(&s, R(1.1), R(1.0), &u, &in), ASSG_OK);
    assert_int_equal(in.adapted, 0);
    assert_near(tr(in.kp_next), 10.0, 0.0);
    /* S ~ 20 > 5 */
    assert_int_equal(assg_aspid_step(&s, R(2.0), R(1.0), &u, &in), ASSG_OK);
    assert_int_equal(in.adapted, 1);
    assert_true(tr(in.kp_next) > 10.0);
}

/* the leak pulls an adapted gain back toward nominal: two instances pushed alike, with and without it
 * (the previous version set eta_p after init, so both phases ran with the same rate) */
static double leak_run(double leak, double *kp_peak)
{
    assg_aspid_t s;
    assg_aspid_cfg_t c = base_cfg();
    assg_aspid_info_t in;
    assg_real_t u;
    int k;
    c.leak = C(leak);
    c.eta_p = C(0.05);
    assert_int_equal(assg_aspid_init(&s, &c), ASSG_OK);
    for (k = 0; k < 20; k++) {  /* push kp up: e = 0.5, S > 0 */
        assert_int_equal(assg_aspid_step(&s, R(1.5), R(1.0), &u, &in), ASSG_OK);
    }
    *kp_peak = tr(in.kp_next);
    /* then a tiny error: S outside the zero dead zone, the gradient S e ~ 1e-4 per step */
    for (k = 0; k < 400; k++) {
        assert_int_equal(assg_aspid_step(&s, R(1.0001), R(1.0), &u, &in), ASSG_OK);
        assert_int_equal(in.adapted, 1);
    }
    return tr(in.kp_next);
}

static void test_aspid_step_should_leak_towards_the_nominal_gains(void **state)
{
    double peak_leak, peak_none;
    const double with_leak = leak_run(0.01, &peak_leak), without = leak_run(0.0, &peak_none);
    (void)state;
    assert_true(peak_leak > 10.5 && peak_none > 10.5);
    /* 400 leaking updates: (1 - 0.01)^400 = 0.018 of the excursion is left (plus the tiny gradient) */
    assert_true(with_leak - 10.0 < 0.1 * (peak_leak - 10.0));
    assert_true(without - 10.0 > 0.9 * (peak_none - 10.0));
}

static void test_aspid_step_should_freeze_the_gains_while_saturated(void **state)
{
    assg_aspid_t s;
    assg_aspid_cfg_t c = base_cfg();
    assg_aspid_info_t in;
    assg_real_t u;
    int k;
    (void)state;
    c.smc.loop.u_max = R(1.0);
    assert_int_equal(assg_aspid_init(&s, &c), ASSG_OK);
    for (k = 0; k < 50; k++) {
        assert_int_equal(assg_aspid_step(&s, R(50.0), R(0.0), &u, &in), ASSG_OK);
        assert_near(tr(u), 1.0, 0.0);
        assert_int_equal(in.adapted, 0);
    }
    assert_near(tr(in.kp_next), 10.0, 0.0);
}

/* eq. 21 under heavy noise and a moving reference: the gains never leave their bounds, and the run drives
 * kp and kd to both of their bounds, so the projection is checked on each side (the previous version
 * passed when either gain reached either bound) */
static void test_aspid_gains_should_stay_inside_their_bounds_in_a_long_noisy_run(void **state)
{
    assg_aspid_t s;
    assg_aspid_cfg_t c = base_cfg();
    assg_aspid_info_t in;
    assg_real_t u;
    uint32_t rng = 7u;
    int k, hit[3][2] = { { 0, 0 }, { 0, 0 }, { 0, 0 } };
    (void)state;
    c.eta_p = C(0.5);    /* aggressive on purpose */
    c.eta_i = C(0.5);
    c.eta_d = C(0.01);
    c.smc.loop.d_tau = R(0.001);
    assert_int_equal(assg_aspid_init(&s, &c), ASSG_OK);
    for (k = 0; k < 200000; k++) {
        double y;
        rng = rng * 1664525u + 1013904223u;
        y = 250.0 + ((double)(rng >> 8) / 16777216.0 - 0.5) * 20.0;
        assert_int_equal(assg_aspid_step(&s, R(250.0 + 5.0 * sin(k * 1e-3)), R(y), &u, &in), ASSG_OK);
        assert_true(tr(in.kp_next) >= 5.0 && tr(in.kp_next) <= 14.0);
        assert_true(tr(in.ki_next) >= 0.0 && tr(in.ki_next) <= 10.0);
        assert_true(tr(in.kd_next) >= 0.0 && tr(in.kd_next) <= 0.1 + REAL_LSB);
        hit[0][0] += tr(in.kp_next) <= 5.0;
        hit[0][1] += tr(in.kp_next) >= 14.0;
        hit[1][0] += tr(in.ki_next) <= 0.0;
        hit[1][1] += tr(in.ki_next) >= 10.0;
        hit[2][0] += tr(in.kd_next) <= 0.0;
        hit[2][1] += tr(in.kd_next) >= 0.1;
    }
    print_message("eq. 21 in noise, steps at the bounds (lower/upper): kp %d/%d, ki %d/%d, kd %d/%d of 200000 "
                  "(" BUILD_NAME ")\n", hit[0][0], hit[0][1], hit[1][0], hit[1][1], hit[2][0], hit[2][1]);
    /* the projection held on both sides of kp and kd: each bound was reached (and not crossed, above) */
    assert_true(hit[0][0] > 0 && hit[0][1] > 0);
    assert_true(hit[2][0] > 0 && hit[2][1] > 0);
}

static void test_aspid_reset_should_restore_the_nominal_gains(void **state)
{
    assg_aspid_t s;
    assg_aspid_cfg_t c = base_cfg();
    assg_aspid_info_t in;
    assg_real_t u;
    int k;
    (void)state;
    assert_int_equal(assg_aspid_init(&s, &c), ASSG_OK);
    for (k = 0; k < 100; k++) {
        assert_int_equal(assg_aspid_step(&s, R(2.0), R(1.0), &u, &in), ASSG_OK);
    }
    assert_true(tr(in.kp_next) > 10.0);
    assert_int_equal(assg_aspid_reset(&s), ASSG_OK);
    assert_int_equal(assg_aspid_step(&s, R(1.0), R(1.0), &u, &in), ASSG_OK);
    assert_near(tr(in.smc.kp), 10.0, 0.0);
    assert_near(tr(in.smc.ki), 5.0, 0.0);
}

static void test_aspid_step_should_reject_bad_input_and_keep_its_gains(void **state)
{
    assg_aspid_t s;
    assg_aspid_cfg_t c = base_cfg();
    assg_aspid_info_t in;
    assg_real_t u;
    (void)state;
    assert_int_equal(assg_aspid_init(&s, &c), ASSG_OK);
    assert_int_equal(assg_aspid_step(&s, R(2.0), R(1.0), &u, &in), ASSG_OK);
    assert_int_equal(assg_aspid_step(&s, R(2.0), R(-150.0), &u, NULL), ASSG_ERR_RANGE);
    assert_near(tr(u), 0.0, 0.0);
#if !ASSG_FIXED
    assert_int_equal(assg_aspid_step(&s, R(2.0), NAN, &u, NULL), ASSG_ERR_NONFINITE);
#endif
    {
        const assg_acc_t kp = s.smc.kp;
        assert_int_equal(assg_aspid_step(&s, R(2.0), R(1000.0), &u, NULL), ASSG_ERR_RANGE);
        assert_true(s.smc.kp == kp);
    }
}

/* y' = v, v' = (K u - v)/T: RMS tracking error of a 20 mm, 0.5 Hz sinusoid over the last 5 s */
static double aspid_track_rmse(const assg_aspid_cfg_t *c, double K)
{
    assg_aspid_t s;
    double y = 250.0, v = 0.0, sq = 0.0;
    const double T = 0.05, dt = 1e-3;
    int k, n = 0;
    assert_int_equal(assg_aspid_init(&s, c), ASSG_OK);
    for (k = 0; k < 10000; k++) {
        const double r = 250.0 + 20.0 * sin(2 * TEST_PI * 0.5 * k * dt);
        assg_real_t u;
        assert_int_equal(assg_aspid_step(&s, R(r), R(y), &u, NULL), ASSG_OK);
        plant2_step(&y, &v, K, T, tr(u), 0.0, dt);
        assert_true(fabs(y - 250.0) < 100.0);
        if (k >= 5000) {
            const double rn = 250.0 + 20.0 * sin(2 * TEST_PI * 0.5 * (k + 1) * dt);
            sq += (rn - y) * (rn - y);
            n++;
        }
    }
    return sqrt(sq / n);
}

static void test_aspid_closed_loop_should_track_better_than_its_fixed_gains(void **state)
{
    assg_aspid_cfg_t c = base_cfg();
    double adaptive, fixed_gains;
    (void)state;
    c.smc.kp = R(6.0); c.kp_max = R(14.0); c.kp_min = R(3.0);
    c.smc.ki = R(2.0); c.ki_max = R(40.0);
    c.smc.c1 = R(10.0);
    c.smc.c0 = R(25.0);
    c.smc.k_max = R(2.0);
    c.smc.beta = R(5.0);
    c.smc.loop.d_tau = R(0.003);
    c.eta_p = C(2e-4);
    c.eta_i = C(2e-3);
    c.eta_d = C(0.0);
    c.leak = C(1e-5);
    c.s_dead = R(0.05);
    adaptive = aspid_track_rmse(&c, 0.6);   /* plant gain well below what the nominal gains assume */
    c.eta_p = C(0.0);
    c.eta_i = C(0.0);
    fixed_gains = aspid_track_rmse(&c, 0.6);
    print_message("ASPID RMSE %.4f, fixed gains %.4f (" BUILD_NAME ")\n", adaptive, fixed_gains);
    assert_true(adaptive < 0.7 * fixed_gains);
}

/*
 * Issue 19, item 4: with noise only the gains must stay near nominal.  The controller: the ASPID of the
 * committed params/ctl_assg.ini (tuned 2026-12-22: gains, rates, dead zone, leak, S, loop); its [adapt]
 * upper bounds equal the nominal gains (GM0 = -inf), which would hide an upward drift, so the bounds here
 * are [k0 / 2, 2 k0].  The noise: scenarios/sine.ini [noise], in mm: white 0.005 (white_std_m = 5e-6),
 * a 50 Hz sine of 0.01 (sine_amp_m = 1e-5, sine_freq_hz = 50), quantised to 0.001 (quantisation_m = 1e-6),
 * as host_sim/src/eha_sensor.c adds them (y + n, + the sine, then the quantisation).  r = 250 mm constant,
 * y = r + noise, 1 ms, 60 s.
 */
static assg_aspid_cfg_t committed_assg_aspid(void)
{
    assg_aspid_cfg_t c;
    memset(&c, 0, sizeof c);
    c.smc.loop.dt_us = 1000u;
    c.smc.loop.u_min = R(-600.0);
    c.smc.loop.u_max = R(600.0);
    c.smc.loop.y_min = R(-10.0);
    c.smc.loop.y_max = R(510.0);
    c.smc.loop.d_tau = R(6.77229e-05);
    c.smc.loop.d_ref_weight = R(0.107977);
    c.smc.kp = R(19.627);
    c.smc.ki = R(460.187);
    c.smc.kd = R(7.12859e-05);
    c.smc.c1 = R(5.25809);
    c.smc.c0 = R(39.9445);
    c.smc.k_max = R(0.119709);
    c.smc.beta = R(0.199352);
    c.smc.integ_limit = R(20.0);
    c.eta_p = C(0.000111718);
    c.eta_i = C(5.83527e-05);
    c.eta_d = C(5.53544e-09);
    c.kp_min = R(19.627 / 2.0);     c.kp_max = R(19.627 * 2.0);
    c.ki_min = R(460.187 / 2.0);    c.ki_max = R(460.187 * 2.0);
    c.kd_min = R(7.12859e-05 / 2.0); c.kd_max = R(7.12859e-05 * 2.0);
    c.s_dead = R(2.87947);
    c.leak = C(1e-4);
    return c;
}

typedef struct {
    uint64_t x;
    int have;
    double spare;
} noise_t;

static double uni(noise_t *n)
{
    n->x ^= n->x << 13;
    n->x ^= n->x >> 7;
    n->x ^= n->x << 17;
    return ((double)(n->x >> 11) + 0.5) / 9007199254740992.0;
}

static double gauss(noise_t *n)
{
    double a, b;
    if (n->have) {
        n->have = 0;
        return n->spare;
    }
    a = sqrt(-2.0 * log(uni(n)));
    b = 2.0 * TEST_PI * uni(n);
    n->spare = a * sin(b);
    n->have = 1;
    return a * cos(b);
}

/* y = 250 mm + the scenario's noise at step k */
static double noisy_y(noise_t *n, int k)
{
    const double y = 250.0 + 0.005 * gauss(n) + 0.01 * sin(2.0 * TEST_PI * 50.0 * k * 1e-3);
    return 0.001 * floor(y / 0.001 + 0.5);
}

/* 60 s of noise; the largest |k - k0| / k0 of each gain, and the means of S x (e, int e, de) */
static void noise_run(const assg_aspid_cfg_t *c, double dev[3], double sx[3])
{
    assg_aspid_t s;
    assg_aspid_info_t in;
    assg_real_t u;
    noise_t n = { 88172645463325252ull, 0, 0.0 };
    const double k0[3] = { tr(c->smc.kp), tr(c->smc.ki), tr(c->smc.kd) };
    int k, i;
    assert_int_equal(assg_aspid_init(&s, c), ASSG_OK);
    for (i = 0; i < 3; i++) {
        dev[i] = 0.0;
        sx[i] = 0.0;
    }
    for (k = 0; k < 60000; k++) {
        assert_int_equal(assg_aspid_step(&s, R(250.0), R(noisy_y(&n, k)), &u, &in), ASSG_OK);
        sx[0] = fmax(sx[0], fabs(tr(in.smc.s) * tr(in.smc.e)));
        sx[1] = fmax(sx[1], fabs(tr(in.smc.s) * tr(in.smc.ie)));
        sx[2] = fmax(sx[2], fabs(tr(in.smc.s) * tr(in.smc.de)));
        dev[0] = fmax(dev[0], fabs(tr(in.kp_next) - k0[0]) / k0[0]);
        dev[1] = fmax(dev[1], fabs(tr(in.ki_next) - k0[1]) / k0[1]);
        dev[2] = fmax(dev[2], fabs(tr(in.kd_next) - k0[2]) / k0[2]);
    }
}

static void test_aspid_sigma_law_should_keep_the_gains_near_nominal_in_noise_where_eq21_drifts(void **state)
{
    assg_aspid_cfg_t c = committed_assg_aspid();
    double dev0[3], dev1[3], sx[3], sx1[3], sg[3];
    const double eta[3] = { tc(c.eta_p), tc(c.eta_i), tc(c.eta_d) };
    const double k0[3] = { tr(c.smc.kp), tr(c.smc.ki), tr(c.smc.kd) };
    int i;
    (void)state;
    /* eq. 21 (law 0), the paper's: the noise's gradient eta_d S de ~ eta_d de^2 > 0 ratchets kd */
    noise_run(&c, dev0, sx);
    /* law 1: each sigma from the law's bound |k - k0| <= (eta / sigma) max |S x| (aspid.h), set to 10 % of
     * the nominal gain with the largest |S x| of the noise (measured above): sigma_i = eta_i max |S x_i| /
     * (0.1 k0_i); kd's comes out at 0.6-0.9 per step (its gradient under this noise is noise), below the
     * init's limit of 1 (the 0.95 cap is only that limit) */
    for (i = 0; i < 3; i++) {
        sg[i] = fmin(0.95, eta[i] * sx[i] / (0.1 * k0[i]));
    }
    c.law = ASSG_ASPID_LAW_SIGMA;
    c.sigma_p = C(sg[0]);
    c.sigma_i = C(sg[1]);
    c.sigma_d = C(sg[2]);
    noise_run(&c, dev1, sx1);
    print_message("noise, 60 s: max |S x| = %.3g %.3g %.3g; eq. 21 largest |k - k0| / k0 = %.3g %.3g %.3g; sigma law "
                  "(sigma %.3g %.3g %.3g per step) %.3g %.3g %.3g (" BUILD_NAME ")\n", sx[0], sx[1], sx[2],
                  dev0[0], dev0[1], dev0[2], tc(c.sigma_p), tc(c.sigma_i), tc(c.sigma_d), dev1[0], dev1[1], dev1[2]);
    assert_true(dev0[2] > 0.1); /* eq. 21 drifts (kd): the test can fail */
    for (i = 0; i < 3; i++) {
        assert_true(dev1[i] <= 0.1);
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_aspid_init_should_reject_invalid_configs),
        cmocka_unit_test(test_aspid_should_follow_an_independent_reference_of_eq21_with_leak_and_clamps),
        cmocka_unit_test(test_aspid_should_follow_an_independent_reference_of_the_sigma_law),
        cmocka_unit_test(test_aspid_step_should_not_adapt_inside_the_dead_zone),
        cmocka_unit_test(test_aspid_step_should_leak_towards_the_nominal_gains),
        cmocka_unit_test(test_aspid_step_should_freeze_the_gains_while_saturated),
        cmocka_unit_test(test_aspid_gains_should_stay_inside_their_bounds_in_a_long_noisy_run),
        cmocka_unit_test(test_aspid_reset_should_restore_the_nominal_gains),
        cmocka_unit_test(test_aspid_step_should_reject_bad_input_and_keep_its_gains),
        cmocka_unit_test(test_aspid_closed_loop_should_track_better_than_its_fixed_gains),
        cmocka_unit_test(test_aspid_sigma_law_should_keep_the_gains_near_nominal_in_noise_where_eq21_drifts),
    };
    return cmocka_run_group_tests_name("aspid (" BUILD_NAME ")", tests, NULL, NULL);
}
