/*
 * The feedforward block, pid_ff and assg_ff: configuration checks, refused inputs that change
 * nothing, agreement with an independent double-precision model written from the equations
 * (u = PID + k_v r' + k_a r'', one saturation, anti-windup on the total), a check that the
 * comparison detects a wrong k_v sign and a dropped r'' term, the nesting (k_v = k_a = 0 is
 * pid / assg bit for bit, state included), and a closed loop where the model-inverse gains
 * remove the velocity lag.
 */
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <stdint.h>
#include <cmocka.h>
#include <string.h>
#include "assg/feedforward.h"
#include "assg/pid_ff.h"
#include "assg/assg_ff.h"
#include "assg_test_cfg.h"
#include "test_util.h"

/* The starting gains of feedforward.h for the SIL's EHA, computed here from the plant file's
 * values (params/eha_default.ini: displacement 100 cc/rev, piston 0.025 m, motor time constant
 * 0.01 s; FACTS.md "Plant": A_H = 4.909e-4 m^2): Kv = D / A_H in mm/s per rpm. */
#define EHA_D_M3_PER_REV 100e-6
#define EHA_PISTON_M 0.025
#define EHA_TAU_M_S 0.01

static double eha_kv_mm_s_per_rpm(void)
{
    const double a_h = TEST_PI / 4.0 * EHA_PISTON_M * EHA_PISTON_M;
    return EHA_D_M3_PER_REV / 60.0 / a_h * 1e3;
}

static assg_feedforward_cfg_t ff_cfg(void)
{
    assg_feedforward_cfg_t c;
    memset(&c, 0, sizeof c);
    c.k_v = R(1.0 / eha_kv_mm_s_per_rpm());
    c.k_a = R(EHA_TAU_M_S / eha_kv_mm_s_per_rpm());
    c.rd_max = R(2000.0);
    c.rdd_max = R(20000.0);
    return c;
}

static assg_pid_cfg_t pid_cfg(void)
{
    assg_pid_cfg_t c;
    memset(&c, 0, sizeof c);
    c.loop.dt_us = 1000u;
    c.loop.u_min = R(-60.0);
    c.loop.u_max = R(60.0);
    c.loop.y_min = R(-10.0);
    c.loop.y_max = R(510.0);
    c.loop.d_tau = R(0.004);
    c.loop.d_ref_weight = R(0.0);
    c.kp = R(8.0);
    c.ki = R(40.0);
    c.kd = R(0.05);
    c.i_min = R(-20.0);
    c.i_max = R(20.0);
    return c;
}

static assg_pid_ff_cfg_t pid_ff_cfg(void)
{
    assg_pid_ff_cfg_t c;
    memset(&c, 0, sizeof c);
    c.pid = pid_cfg();
    c.ff = ff_cfg();
    return c;
}

static assg_ff_cfg_t assg_ff_cfg(void)
{
    assg_ff_cfg_t c;
    memset(&c, 0, sizeof c);
    c.assg = assg_test_ctrl_cfg();
    c.ff = ff_cfg();
    return c;
}

/* ---- the independent model, written from the equations of pid.h and pid_ff.h ---------------- */
typedef struct {
    double kp, ki, kd, kv, ka, dt, alpha, w, umin, umax, imin, imax;
    double integ, prev, de;
    int primed, sat_dir;
    int flip_kv, drop_ka; /* planted faults: the comparison must see them */
} ref_pid_ff_t;

static void ref_init(ref_pid_ff_t *m, const assg_pid_ff_cfg_t *c)
{
    memset(m, 0, sizeof *m);
    m->kp = tr(c->pid.kp);
    m->ki = tr(c->pid.ki);
    m->kd = tr(c->pid.kd);
    m->kv = tr(c->ff.k_v);
    m->ka = tr(c->ff.k_a);
    m->dt = (double)c->pid.loop.dt_us * 1e-6;
    m->alpha = m->dt / (tr(c->pid.loop.d_tau) + m->dt);
    m->w = tr(c->pid.loop.d_ref_weight);
    m->umin = tr(c->pid.loop.u_min);
    m->umax = tr(c->pid.loop.u_max);
    m->imin = tr(c->pid.i_min);
    m->imax = tr(c->pid.i_max);
}

/* u = clamp(kp e + I + kd de + k_v r' + k_a r''), I += ki e dt unless the last command was
 * clipped in the direction of e, I in [i_min, i_max]; de: first-order low-pass of d(w r - y)/dt,
 * zero on the first sample */
static double ref_step(ref_pid_ff_t *m, double r, double rd, double rdd, double y)
{
    const double e = r - y, sig = m->w * r - y;
    double u;
    if (!m->primed) {
        m->prev = sig;
        m->de = 0.0;
        m->primed = 1;
    } else {
        m->de += m->alpha * ((sig - m->prev) / m->dt - m->de);
        m->prev = sig;
    }
    if (!((m->sat_dir > 0 && e > 0.0) || (m->sat_dir < 0 && e < 0.0))) {
        m->integ += m->ki * e * m->dt;
        m->integ = (m->integ > m->imax) ? m->imax : ((m->integ < m->imin) ? m->imin : m->integ);
    }
    u = m->kp * e + m->integ + m->kd * m->de + (m->flip_kv ? -m->kv : m->kv) * rd + (m->drop_ka ? 0.0 : m->ka * rdd);
    m->sat_dir = (u > m->umax) ? 1 : ((u < m->umin) ? -1 : 0);
    return (u > m->umax) ? m->umax : ((u < m->umin) ? m->umin : u);
}

/* The reference of the model runs: r = 250 + A sin(2 pi f t) with its analytic derivatives,
 * a measurement that lags it by 20 ms with 5 um of noise; A large enough that the command clips
 * at +-60 around the turning points (the anti-windup on the total command is exercised). */
typedef struct {
    double r, rd, rdd, y;
} sample_t;

static sample_t sample_at(int k, uint32_t *rng)
{
    const double a = 40.0, f = 1.5, w = 2.0 * TEST_PI * f, t = (double)k * 1e-3;
    sample_t s;
    *rng = *rng * 1664525u + 1013904223u;
    s.r = 250.0 + a * sin(w * t);
    s.rd = a * w * cos(w * t);
    s.rdd = -a * w * w * sin(w * t);
    s.y = 250.0 + a * sin(w * (t - 0.02)) + ((double)(*rng >> 8) / 16777216.0 - 0.5) * 0.01;
    return s;
}

/* 8 mm at 2 Hz, the measurement 2 ms behind */
static sample_t small_sample_at(int k, uint32_t *rng)
{
    const double a = 8.0, w = 2.0 * TEST_PI * 2.0, t = (double)k * 1e-3;
    sample_t s;
    *rng = *rng * 1664525u + 1013904223u;
    s.r = 250.0 + a * sin(w * t);
    s.rd = a * w * cos(w * t);
    s.rdd = -a * w * w * sin(w * t);
    s.y = 250.0 + a * sin(w * (t - 0.002)) + ((double)(*rng >> 8) / 16777216.0 - 0.5) * 0.01;
    return s;
}

/* the worst |u - model| over a run of the library against the model m; *clipped counts the
 * samples the library clipped */
static double pid_ff_worst(ref_pid_ff_t *m, int *clipped)
{
    assg_pid_ff_t s;
    const assg_pid_ff_cfg_t c = pid_ff_cfg();
    uint32_t rng = 777u;
    double worst = 0.0;
    int k;
    assert_int_equal(assg_pid_ff_init(&s, &c), ASSG_OK);
    *clipped = 0;
    for (k = 0; k < 4000; k++) {
        const sample_t x = sample_at(k, &rng);
        const assg_real_t r = R(x.r), rd = R(x.rd), rdd = R(x.rdd), y = R(x.y);
        assg_real_t u;
        /* the model sees the quantised inputs of the build */
        const double um = ref_step(m, tr(r), tr(rd), tr(rdd), tr(y));
        assert_int_equal(assg_pid_ff_step(&s, r, rd, rdd, y, &u, NULL), ASSG_OK);
        if (fabs(tr(u) - um) > worst) {
            worst = fabs(tr(u) - um);
        }
        if (s.pid.loop.sat_dir != 0) {
            (*clipped)++;
        }
    }
    assert_int_equal(s.pid.loop.sat, 0u);
    return worst;
}

/* The tolerance of the comparison, from the roundings of each build (measured: 2.1 LSB fixed,
 * 1.6 ulp of 60 float).  Fixed: the four products kp e, kd de, k_v r', k_a r'' rounded to 1/2 LSB
 * each (2 LSB), the filter state's 1/2 LSB per step seen through kd / alpha = 0.25, and the
 * Q16.16 rounding of alpha = dt / (tau + dt) (4e-5 relative) on a transient of de: 8 LSB.
 * Float: the binary32 roundings of those terms and of the sum, below 2^-24 of |u| <= 60 each:
 * 8 ulp of 60 (3.05e-5). */
#if ASSG_FIXED
#define PID_FF_TOL (8.0 * ASSG_REAL_LSB)
#else
#define PID_FF_TOL (8.0 * 0x1p-18) /* ulp(60) = 2^-18 */
#endif

static void test_pid_ff_step_should_match_a_double_precision_model(void **state)
{
    ref_pid_ff_t m;
    assg_pid_ff_cfg_t c = pid_ff_cfg();
    int clipped = 0;
    (void)state;
    ref_init(&m, &c);
    assert_near(pid_ff_worst(&m, &clipped), 0.0, PID_FF_TOL);
    assert_true(clipped > 100); /* the limits and the anti-windup on the total command took part */
    assert_true(clipped < 3000);
}

static void test_pid_ff_comparison_should_detect_a_wrong_kv_sign_and_a_dropped_rdd_term(void **state)
{
    ref_pid_ff_t m;
    assg_pid_ff_cfg_t c = pid_ff_cfg();
    int clipped = 0;
    (void)state;
    ref_init(&m, &c);
    m.flip_kv = 1;
    assert_true(pid_ff_worst(&m, &clipped) > 100.0 * PID_FF_TOL);
    ref_init(&m, &c);
    m.drop_ka = 1;
    assert_true(pid_ff_worst(&m, &clipped) > 100.0 * PID_FF_TOL);
}

/* ---- the block ------------------------------------------------------------------------------ */
static void test_feedforward_init_should_reject_invalid_configs(void **state)
{
    assg_feedforward_t s;
    assg_feedforward_cfg_t c;
    (void)state;
    c = ff_cfg();
    assert_int_equal(assg_feedforward_init(NULL, &c), ASSG_ERR_NULL);
    assert_int_equal(assg_feedforward_init(&s, NULL), ASSG_ERR_NULL);
    c = ff_cfg(); c.k_v = R(-0.1);
    assert_int_equal(assg_feedforward_init(&s, &c), ASSG_ERR_CONFIG);
    c = ff_cfg(); c.k_a = R(-1e-3);
    assert_int_equal(assg_feedforward_init(&s, &c), ASSG_ERR_CONFIG);
    c = ff_cfg(); c.rd_max = R(0.0);
    assert_int_equal(assg_feedforward_init(&s, &c), ASSG_ERR_CONFIG);
    c = ff_cfg(); c.rdd_max = R(-1.0);
    assert_int_equal(assg_feedforward_init(&s, &c), ASSG_ERR_CONFIG);
    /* huge gains: the largest output k_v rd_max + k_a rdd_max beyond ASSG_FF_U_MAX */
    c = ff_cfg(); c.k_v = R(9.0); /* 9 * 2000 = 18000 */
    assert_int_equal(assg_feedforward_init(&s, &c), ASSG_ERR_CONFIG);
    c = ff_cfg(); c.k_v = R(0.0); c.k_a = R(1.0); c.rdd_max = R(16384.5);
    assert_int_equal(assg_feedforward_init(&s, &c), ASSG_ERR_CONFIG);
    c = ff_cfg(); c.k_v = R(0.0); c.k_a = R(1.0); c.rdd_max = R(16384.0); /* 16384 exactly: accepted */
    assert_int_equal(assg_feedforward_init(&s, &c), ASSG_OK);
    c = ff_cfg(); c.k_v = R(30000.0); c.rd_max = R(30000.0); /* the product leaves the format */
    assert_int_equal(assg_feedforward_init(&s, &c), ASSG_ERR_CONFIG);
#if !ASSG_FIXED
    c = ff_cfg(); c.k_v = NAN;
    assert_int_equal(assg_feedforward_init(&s, &c), ASSG_ERR_CONFIG);
    c = ff_cfg(); c.k_a = INFINITY;
    assert_int_equal(assg_feedforward_init(&s, &c), ASSG_ERR_CONFIG);
    c = ff_cfg(); c.rd_max = INFINITY;
    assert_int_equal(assg_feedforward_init(&s, &c), ASSG_ERR_CONFIG);
    c = ff_cfg(); c.rdd_max = NAN;
    assert_int_equal(assg_feedforward_init(&s, &c), ASSG_ERR_CONFIG);
    c = ff_cfg(); c.k_v = 1e30f; c.rd_max = 1e30f; /* the product is +inf in binary32 */
    assert_int_equal(assg_feedforward_init(&s, &c), ASSG_ERR_CONFIG);
#endif
    c = ff_cfg();
    assert_int_equal(assg_feedforward_init(&s, &c), ASSG_OK);
    /* the same checks at run time; a refused change leaves the gains */
    assert_int_equal(assg_feedforward_set_gains(&s, R(-1.0), R(0.0)), ASSG_ERR_ARG);
    assert_int_equal(assg_feedforward_set_gains(&s, R(9.0), R(0.0)), ASSG_ERR_ARG);
    assert_true(s.k_v == c.k_v && s.k_a == c.k_a);
    assert_int_equal(assg_feedforward_set_gains(&s, R(0.5), R(0.01)), ASSG_OK);
    assert_true(s.k_v == R(0.5) && s.k_a == R(0.01));
    assert_int_equal(assg_feedforward_set_gains(NULL, R(0.5), R(0.01)), ASSG_ERR_NULL);
    memset(&s, 0, sizeof s);
    assert_int_equal(assg_feedforward_set_gains(&s, R(0.5), R(0.01)), ASSG_ERR_STATE);
    assert_int_equal(assg_feedforward_reset(&s), ASSG_ERR_STATE);
    assert_int_equal(assg_feedforward_reset(NULL), ASSG_ERR_NULL);
}

static void test_feedforward_step_should_refuse_inputs_beyond_their_bounds(void **state)
{
    assg_feedforward_t s;
    const assg_feedforward_cfg_t c = ff_cfg();
    assg_real_t u = R(5.0);
    (void)state;
    assert_int_equal(assg_feedforward_init(&s, &c), ASSG_OK);
    assert_int_equal(assg_feedforward_step(&s, R(2000.5), R(0.0), &u), ASSG_ERR_RANGE);
    assert_true(u == R(0.0));
    assert_int_equal(assg_feedforward_step(&s, R(0.0), R(-20000.5), &u), ASSG_ERR_RANGE);
    assert_int_equal(assg_feedforward_step(&s, R(-2000.0), R(20000.0), &u), ASSG_OK); /* the bounds themselves */
    assert_int_equal(assg_feedforward_step(NULL, R(0.0), R(0.0), &u), ASSG_ERR_NULL);
    assert_int_equal(assg_feedforward_step(&s, R(0.0), R(0.0), NULL), ASSG_ERR_NULL);
#if !ASSG_FIXED
    u = 5.0f;
    assert_int_equal(assg_feedforward_step(&s, NAN, 0.0f, &u), ASSG_ERR_NONFINITE);
    assert_true(u == 0.0f);
    assert_int_equal(assg_feedforward_step(&s, 0.0f, -INFINITY, &u), ASSG_ERR_NONFINITE);
#endif
}

/* the block against k_v r' + k_a r'' in double on a table of edge and drawn values; tolerance from
 * the two roundings of the build (fixed: 1/2 LSB per product, the sum exact; float: 1/2 ulp per
 * product and for the sum) */
static void test_feedforward_step_should_match_kv_rd_plus_ka_rdd(void **state)
{
    assg_feedforward_t s;
    const assg_feedforward_cfg_t c = ff_cfg();
    const double edge[] = { 0.0, 1.0 / 65536.0, -1.0 / 65536.0, 0.5, -1.0, 314.159, -987.0, 1999.99, -2000.0 };
    uint32_t rng = 99u;
    int i, j;
    (void)state;
    assert_int_equal(assg_feedforward_init(&s, &c), ASSG_OK);
    for (i = 0; i < (int)(sizeof edge / sizeof edge[0]); i++) {
        for (j = 0; j < 200; j++) {
            const double rdd_d = (j < 9) ? 10.0 * edge[j] : ((double)(rng >> 8) / 16777216.0 - 0.5) * 40000.0;
            const assg_real_t rd = R(edge[i]), rdd = R(rdd_d);
            const double p1 = tr(c.k_v) * tr(rd), p2 = tr(c.k_a) * tr(rdd);
            assg_real_t u;
#if ASSG_FIXED
            const double tol = ASSG_REAL_LSB;
#else
            const double tol = ldexp(fabs(p1) + fabs(p2), -23);
#endif
            rng = rng * 1664525u + 1013904223u;
            assert_int_equal(assg_feedforward_step(&s, rd, rdd, &u), ASSG_OK);
            assert_near(tr(u), p1 + p2, tol);
        }
    }
}

/* ---- pid_ff --------------------------------------------------------------------------------- */
static void test_pid_ff_init_should_reject_invalid_configs(void **state)
{
    assg_pid_ff_t s;
    assg_pid_ff_cfg_t c;
    assg_real_t u = R(3.0);
    (void)state;
    c = pid_ff_cfg();
    assert_int_equal(assg_pid_ff_init(NULL, &c), ASSG_ERR_NULL);
    assert_int_equal(assg_pid_ff_init(&s, NULL), ASSG_ERR_NULL);
    c = pid_ff_cfg(); c.pid.kp = R(-1.0);
    assert_int_equal(assg_pid_ff_init(&s, &c), ASSG_ERR_CONFIG);
    c = pid_ff_cfg(); c.ff.k_v = R(-0.3);
    assert_int_equal(assg_pid_ff_init(&s, &c), ASSG_ERR_CONFIG);
    c = pid_ff_cfg(); c.ff.k_a = R(1.0); /* 1 * 20000 */
    assert_int_equal(assg_pid_ff_init(&s, &c), ASSG_ERR_CONFIG);
    /* a refused feedforward leaves the instance uninitialised: no step runs on half of it */
    assert_int_equal(assg_pid_ff_step(&s, R(1.0), R(0.0), R(0.0), R(0.0), &u, NULL), ASSG_ERR_STATE);
    assert_true(u == R(0.0));
    assert_int_equal(assg_pid_ff_reset(&s), ASSG_ERR_STATE);
    assert_int_equal(assg_pid_ff_reset(NULL), ASSG_ERR_NULL);
    c = pid_ff_cfg();
    assert_int_equal(assg_pid_ff_init(&s, &c), ASSG_OK);
    assert_int_equal(assg_pid_ff_reset(&s), ASSG_OK);
    assert_int_equal(assg_pid_ff_step(NULL, R(1.0), R(0.0), R(0.0), R(0.0), &u, NULL), ASSG_ERR_NULL);
    assert_int_equal(assg_pid_ff_step(&s, R(1.0), R(0.0), R(0.0), R(0.0), NULL, NULL), ASSG_ERR_NULL);
}

static void test_pid_ff_step_should_refuse_bad_input_and_change_nothing(void **state)
{
    assg_pid_ff_t s, before;
    assg_pid_ff_cfg_t c = pid_ff_cfg();
    assg_real_t u;
    int k;
    (void)state;
    c.pid.loop.u_min = R(10.0); /* the safe output is 0 clamped to the limits */
    memset(&s, 0, sizeof s);
    assert_int_equal(assg_pid_ff_init(&s, &c), ASSG_OK);
    for (k = 0; k < 50; k++) {
        assert_int_equal(assg_pid_ff_step(&s, R(250.0 + k), R(100.0), R(5.0), R(249.0), &u, NULL), ASSG_OK);
    }
    memcpy(&before, &s, sizeof s);
    assert_int_equal(assg_pid_ff_step(&s, R(250.0), R(2001.0), R(0.0), R(249.0), &u, NULL), ASSG_ERR_RANGE);
    assert_true(u == R(10.0));
    assert_int_equal(assg_pid_ff_step(&s, R(250.0), R(0.0), R(-20001.0), R(249.0), &u, NULL), ASSG_ERR_RANGE);
    assert_int_equal(assg_pid_ff_step(&s, R(250.0), R(0.0), R(0.0), R(600.0), &u, NULL), ASSG_ERR_RANGE);
    assert_int_equal(assg_pid_ff_step(&s, R(2000.0), R(0.0), R(0.0), R(249.0), &u, NULL), ASSG_ERR_RANGE);
#if !ASSG_FIXED
    assert_int_equal(assg_pid_ff_step(&s, 250.0f, NAN, 0.0f, 249.0f, &u, NULL), ASSG_ERR_NONFINITE);
    assert_int_equal(assg_pid_ff_step(&s, 250.0f, 0.0f, INFINITY, 249.0f, &u, NULL), ASSG_ERR_NONFINITE);
    assert_int_equal(assg_pid_ff_step(&s, 250.0f, 0.0f, 0.0f, NAN, &u, NULL), ASSG_ERR_NONFINITE);
    assert_true(u == 10.0f);
#endif
    assert_memory_equal(&before, &s, sizeof s);
}

/* the telemetry bit for bit, member by member: a struct copy inside the library (info->smc = si) may
 * carry the padding of a local along, so the padding bytes of two equal telemetries can differ */
#define SAME(a, b, f) assert_memory_equal(&(a)->f, &(b)->f, sizeof (a)->f)

static void same_pid_info(const assg_pid_info_t *a, const assg_pid_info_t *b)
{
    SAME(a, b, e); SAME(a, b, de); SAME(a, b, p); SAME(a, b, i); SAME(a, b, d);
    SAME(a, b, u_raw); SAME(a, b, u); SAME(a, b, sat_dir);
}

static void same_ctrl_info(const assg_ctrl_info_t *a, const assg_ctrl_info_t *b)
{
    SAME(a, b, aspid.smc.e); SAME(a, b, aspid.smc.de); SAME(a, b, aspid.smc.ie); SAME(a, b, aspid.smc.s);
    SAME(a, b, aspid.smc.u_pid); SAME(a, b, aspid.smc.u_sw); SAME(a, b, aspid.smc.u_add);
    SAME(a, b, aspid.smc.u_raw); SAME(a, b, aspid.smc.u); SAME(a, b, aspid.smc.kp); SAME(a, b, aspid.smc.ki);
    SAME(a, b, aspid.smc.kd); SAME(a, b, aspid.smc.sat_dir);
    SAME(a, b, aspid.kp_next); SAME(a, b, aspid.ki_next); SAME(a, b, aspid.kd_next); SAME(a, b, aspid.adapted);
    SAME(a, b, sgp.delta); SAME(a, b, sgp.delta_as); SAME(a, b, sgp.gamma); SAME(a, b, sgp.y_hat);
    SAME(a, b, sgp.r_hat); SAME(a, b, sgp.resid); SAME(a, b, sgp.resid_hat); SAME(a, b, sgp.du);
    SAME(a, b, sgp.gm1_status); SAME(a, b, sgp.gm2_status);
}

/* k_v = k_a = 0: pid_ff is pid, the command, the telemetry and the state bit for bit, through
 * clipping in both directions and with drawn derivatives */
static void test_pid_ff_with_zero_gains_should_be_exactly_pid(void **state)
{
    assg_pid_ff_t s;
    assg_pid_t p;
    assg_pid_ff_cfg_t c = pid_ff_cfg();
    uint32_t rng = 4242u;
    int k, clipped = 0;
    (void)state;
    c.ff.k_v = R(0.0);
    c.ff.k_a = R(0.0);
    memset(&s, 0, sizeof s);
    memset(&p, 0, sizeof p);
    assert_int_equal(assg_pid_ff_init(&s, &c), ASSG_OK);
    assert_int_equal(assg_pid_init(&p, &c.pid), ASSG_OK);
    for (k = 0; k < 5000; k++) {
        const sample_t x = sample_at(k, &rng);
        assg_pid_ff_info_t fi;
        assg_pid_info_t pi;
        assg_real_t uf, up;
        /* a reference far off now and then: the command clips at both limits */
        const double off = ((k / 700) % 3 == 1) ? 30.0 : (((k / 700) % 3 == 2) ? -30.0 : 0.0);
        const assg_real_t r = R(x.r + off), y = R(x.y);
        memset(&fi, 0, sizeof fi);
        memset(&pi, 0, sizeof pi);
        assert_int_equal(assg_pid_ff_step(&s, r, R(x.rd), R(x.rdd), y, &uf, &fi), ASSG_OK);
        assert_int_equal(assg_pid_step(&p, r, y, &up, &pi), ASSG_OK);
        assert_memory_equal(&uf, &up, sizeof uf);
        same_pid_info(&fi.pid, &pi);
        assert_memory_equal(&s.pid, &p, sizeof p);
        assert_true(fi.u_ff == R(0.0));
        if (p.loop.sat_dir != 0) {
            clipped++;
        }
        if (k == 2500) { /* and through a reset */
            assert_int_equal(assg_pid_ff_reset(&s), ASSG_OK);
            assert_int_equal(assg_pid_reset(&p), ASSG_OK);
        }
    }
    assert_true(clipped > 500);
}

/* With the output clipped by the feedforward, the PID's integrator stops (it sees the total command) */
static void test_pid_ff_anti_windup_should_see_the_total_command(void **state)
{
    assg_pid_ff_t s;
    assg_pid_ff_cfg_t c = pid_ff_cfg();
    assg_pid_ff_info_t in;
    assg_real_t u;
    assg_acc_t i0;
    int k;
    (void)state;
    assert_int_equal(assg_pid_ff_init(&s, &c), ASSG_OK);
    /* e = +1, PID alone ~ 8 (far from +60), the feedforward 0.2945 * 300 = 88: clipped */
    assert_int_equal(assg_pid_ff_step(&s, R(101.0), R(300.0), R(0.0), R(100.0), &u, &in), ASSG_OK);
    assert_true(u == c.pid.loop.u_max);
    assert_int_equal(in.pid.sat_dir, 1);
    i0 = s.pid.integ;
    for (k = 0; k < 100; k++) {
        assert_int_equal(assg_pid_ff_step(&s, R(101.0), R(300.0), R(0.0), R(100.0), &u, &in), ASSG_OK);
        assert_true(u == c.pid.loop.u_max);
    }
    assert_true(s.pid.integ == i0);
    /* the feedforward gone, the same error integrates again */
    assert_int_equal(assg_pid_ff_step(&s, R(101.0), R(0.0), R(0.0), R(100.0), &u, &in), ASSG_OK);
    assert_int_equal(assg_pid_ff_step(&s, R(101.0), R(0.0), R(0.0), R(100.0), &u, &in), ASSG_OK);
    assert_true(s.pid.integ > i0);
    /* and the feedforward of the other sign brings the command down from the limit in one step */
    assert_int_equal(assg_pid_ff_step(&s, R(101.0), R(-30.0), R(0.0), R(100.0), &u, &in), ASSG_OK);
    assert_near(tr(u), tr(in.pid.u_raw), 0.0);
    assert_near(tr(in.u_ff), -30.0 * tr(c.ff.k_v), ASSG_REAL_LSB + 30.0 * 1e-6); /* 1/2 LSB; float: 1/2 ulp */
}

/* Closed loop on y' = v, v' = (K u - v) / T (test_util.h): with the model-inverse gains k_v = 1/K,
 * k_a = T/K the feedforward removes the PID's velocity lag on a sine */
static double closed_loop_rmse(const assg_pid_ff_cfg_t *c)
{
    assg_pid_ff_t s;
    const double K = 3.395, T = 0.01, f = 0.5, a = 100.0, w = 2.0 * TEST_PI * f;
    double y = 250.0, v = 0.0, se = 0.0;
    int k, n = 0;
    assert_int_equal(assg_pid_ff_init(&s, c), ASSG_OK);
    for (k = 0; k < 6000; k++) {
        const double t = (double)k * 1e-3;
        const double r = 250.0 + a * sin(w * t), rd = a * w * cos(w * t), rdd = -a * w * w * sin(w * t);
        assg_real_t u;
        assert_int_equal(assg_pid_ff_step(&s, R(r), R(rd), R(rdd), R(y), &u, NULL), ASSG_OK);
        plant2_step(&y, &v, K, T, tr(u), 0.0, 1e-3);
        if (k >= 2000) {
            se += (r - y) * (r - y);
            n++;
        }
    }
    return sqrt(se / n);
}

static void test_pid_ff_closed_loop_should_remove_the_velocity_lag(void **state)
{
    assg_pid_ff_cfg_t c = pid_ff_cfg();
    double without, with;
    (void)state;
    c.pid.loop.u_min = R(-600.0);
    c.pid.loop.u_max = R(600.0);
    c.pid.kp = R(10.0);
    c.pid.ki = R(0.0);
    c.pid.kd = R(0.0);
    c.ff.k_v = R(1.0 / 3.395);
    c.ff.k_a = R(0.01 / 3.395);
    with = closed_loop_rmse(&c);
    c.ff.k_v = R(0.0);
    c.ff.k_a = R(0.0);
    without = closed_loop_rmse(&c);
    /* P only, kp K = 34 1/s: the lag error is about A w / (kp K) = 9 mm; the model inverse leaves
     * only what the sampling and the sub-stepped plant add */
    assert_true(without > 5.0);
    assert_true(with < 0.05 * without);
}

/* ---- assg_ff -------------------------------------------------------------------------------- */
static void test_assg_ff_init_should_reject_invalid_configs(void **state)
{
    assg_ff_t s;
    assg_ff_cfg_t c;
    assg_real_t u = R(3.0);
    (void)state;
    c = assg_ff_cfg();
    assert_int_equal(assg_ff_init(NULL, &c), ASSG_ERR_NULL);
    assert_int_equal(assg_ff_init(&s, NULL), ASSG_ERR_NULL);
    c = assg_ff_cfg(); c.assg.aspid.smc.c1 = R(-1.0);
    assert_int_equal(assg_ff_init(&s, &c), ASSG_ERR_CONFIG);
    c = assg_ff_cfg(); c.ff.k_v = R(-1.0);
    assert_int_equal(assg_ff_init(&s, &c), ASSG_ERR_CONFIG);
    assert_int_equal(assg_ff_step(&s, R(1.0), R(0.0), R(0.0), R(0.0), &u, NULL), ASSG_ERR_STATE);
    assert_true(u == R(0.0));
    c = assg_ff_cfg(); c.ff.rdd_max = R(0.0);
    assert_int_equal(assg_ff_init(&s, &c), ASSG_ERR_CONFIG);
    /* du + u_ff must stay inside the format: comp_limit below ASSG_FF_U_MAX */
    c = assg_ff_cfg(); c.assg.sgp.comp_limit = R(ASSG_FF_U_MAX);
    assert_int_equal(assg_ff_init(&s, &c), ASSG_ERR_CONFIG);
    assert_int_equal(assg_ff_reset(&s), ASSG_ERR_STATE);
    assert_int_equal(assg_ff_reset(NULL), ASSG_ERR_NULL);
    {
        assg_sat_t n = 7u;
        assert_int_equal(assg_ff_saturations(&s, &n), ASSG_ERR_STATE);
        c = assg_ff_cfg();
        assert_int_equal(assg_ff_init(&s, &c), ASSG_OK);
        assert_int_equal(assg_ff_saturations(&s, &n), ASSG_OK);
        assert_int_equal(n, 0u);
        assert_int_equal(assg_ff_saturations(NULL, &n), ASSG_ERR_NULL);
        assert_int_equal(assg_ff_saturations(&s, NULL), ASSG_ERR_NULL);
    }
    assert_int_equal(assg_ff_reset(&s), ASSG_OK);
    assert_int_equal(assg_ff_step(NULL, R(1.0), R(0.0), R(0.0), R(0.0), &u, NULL), ASSG_ERR_NULL);
}

static void test_assg_ff_step_should_refuse_bad_input_and_change_nothing(void **state)
{
    static assg_ff_t s, before;
    const assg_ff_cfg_t c = assg_ff_cfg();
    assg_real_t u;
    int k;
    (void)state;
    memset(&s, 0, sizeof s);
    assert_int_equal(assg_ff_init(&s, &c), ASSG_OK);
    for (k = 0; k < 50; k++) {
        assert_int_equal(assg_ff_step(&s, R(250.0 + 0.1 * k), R(100.0), R(5.0), R(249.0), &u, NULL), ASSG_OK);
    }
    memcpy(&before, &s, sizeof s);
    assert_int_equal(assg_ff_step(&s, R(250.0), R(-2001.0), R(0.0), R(249.0), &u, NULL), ASSG_ERR_RANGE);
    assert_true(u == R(0.0));
    assert_int_equal(assg_ff_step(&s, R(250.0), R(0.0), R(20001.0), R(249.0), &u, NULL), ASSG_ERR_RANGE);
    assert_int_equal(assg_ff_step(&s, R(250.0), R(0.0), R(0.0), R(-11.0), &u, NULL), ASSG_ERR_RANGE);
#if !ASSG_FIXED
    assert_int_equal(assg_ff_step(&s, 250.0f, NAN, 0.0f, 249.0f, &u, NULL), ASSG_ERR_NONFINITE);
    assert_int_equal(assg_ff_step(&s, NAN, 0.0f, 0.0f, 249.0f, &u, NULL), ASSG_ERR_NONFINITE);
#endif
    assert_memory_equal(&before, &s, sizeof s);
}

/* k_v = k_a = 0: assg_ff is assg, the command, the telemetry and the whole state bit for bit */
static void test_assg_ff_with_zero_gains_should_be_exactly_assg(void **state)
{
    static assg_ff_t s;
    static assg_ctrl_t a;
    assg_ff_cfg_t c = assg_ff_cfg();
    uint32_t rng = 31337u;
    int k, clipped = 0;
    (void)state;
    c.ff.k_v = R(0.0);
    c.ff.k_a = R(0.0);
    memset(&s, 0, sizeof s);
    memset(&a, 0, sizeof a);
    assert_int_equal(assg_ff_init(&s, &c), ASSG_OK);
    assert_int_equal(assg_ctrl_init(&a, &c.assg), ASSG_OK);
    for (k = 0; k < 4000; k++) {
        const sample_t x = sample_at(k, &rng);
        assg_ff_info_t fi;
        assg_ctrl_info_t ai;
        assg_real_t uf, ua;
        const double off = ((k / 500) % 3 == 1) ? 60.0 : 0.0; /* clips at +200 now and then */
        const assg_real_t r = R(x.r + off), y = R(x.y);
        memset(&fi, 0, sizeof fi);
        memset(&ai, 0, sizeof ai);
        assert_int_equal(assg_ff_step(&s, r, R(x.rd), R(x.rdd), y, &uf, &fi), ASSG_OK);
        assert_int_equal(assg_ctrl_step(&a, r, y, &ua, &ai), ASSG_OK);
        assert_memory_equal(&uf, &ua, sizeof uf);
        same_ctrl_info(&fi.assg, &ai);
        assert_memory_equal(&s.assg, &a, sizeof a);
        if (a.aspid.smc.loop.sat_dir != 0) {
            clipped++;
        }
    }
    assert_true(clipped > 100);
}

/* Open loop (y does not depend on u) and no clipping: the ASSG's state is the same with and without
 * the feedforward, so the commands differ by k_v r' + k_a r'' exactly as the double model gives it
 * (fixed: the two products rounded, the sums exact; float: 1/2 ulp of each product and of the sums);
 * a wrong k_v sign or a dropped r'' term would be seen */
static void test_assg_ff_step_should_add_kv_rd_plus_ka_rdd_to_the_assg_command(void **state)
{
    static assg_ff_t s;
    static assg_ctrl_t a;
    const assg_ff_cfg_t c = assg_ff_cfg();
    uint32_t rng = 5u;
    double worst = 0.0, worst_flip = 0.0, worst_drop = 0.0;
    int k;
    (void)state;
    assert_int_equal(assg_ff_init(&s, &c), ASSG_OK);
    assert_int_equal(assg_ctrl_init(&a, &c.assg), ASSG_OK);
    for (k = 0; k < 3000; k++) {
        /* a smaller motion than sample_at's, so that neither command clips */
        const sample_t x = small_sample_at(k, &rng);
        const assg_real_t r = R(x.r), rd = R(x.rd), rdd = R(x.rdd), y = R(x.y);
        const double p1 = tr(c.ff.k_v) * tr(rd), p2 = tr(c.ff.k_a) * tr(rdd);
        assg_real_t uf, ua;
        double d;
#if ASSG_FIXED
        const double tol = ASSG_REAL_LSB;
#else
        double tol;
#endif
        assert_int_equal(assg_ff_step(&s, r, rd, rdd, y, &uf, NULL), ASSG_OK);
        assert_int_equal(assg_ctrl_step(&a, r, y, &ua, NULL), ASSG_OK);
        assert_int_equal(s.assg.aspid.smc.loop.sat_dir, 0);
        assert_int_equal(a.aspid.smc.loop.sat_dir, 0);
#if !ASSG_FIXED
        tol = ldexp(fabs(p1) + fabs(p2) + 2.0 * fabs(tr(uf)) + 2.0 * fabs(tr(ua)), -23);
#endif
        d = tr(uf) - tr(ua);
        assert_near(d, p1 + p2, tol);
        worst = fmax(worst, fabs(d - (p1 + p2)));
        worst_flip = fmax(worst_flip, fabs(d - (-p1 + p2)));
        worst_drop = fmax(worst_drop, fabs(d - p1));
    }
    assert_true(worst_flip > 1000.0 * fmax(worst, ASSG_REAL_LSB));
    assert_true(worst_drop > 1000.0 * fmax(worst, ASSG_REAL_LSB));
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_feedforward_init_should_reject_invalid_configs),
        cmocka_unit_test(test_feedforward_step_should_refuse_inputs_beyond_their_bounds),
        cmocka_unit_test(test_feedforward_step_should_match_kv_rd_plus_ka_rdd),
        cmocka_unit_test(test_pid_ff_init_should_reject_invalid_configs),
        cmocka_unit_test(test_pid_ff_step_should_refuse_bad_input_and_change_nothing),
        cmocka_unit_test(test_pid_ff_step_should_match_a_double_precision_model),
        cmocka_unit_test(test_pid_ff_comparison_should_detect_a_wrong_kv_sign_and_a_dropped_rdd_term),
        cmocka_unit_test(test_pid_ff_with_zero_gains_should_be_exactly_pid),
        cmocka_unit_test(test_pid_ff_anti_windup_should_see_the_total_command),
        cmocka_unit_test(test_pid_ff_closed_loop_should_remove_the_velocity_lag),
        cmocka_unit_test(test_assg_ff_init_should_reject_invalid_configs),
        cmocka_unit_test(test_assg_ff_step_should_refuse_bad_input_and_change_nothing),
        cmocka_unit_test(test_assg_ff_with_zero_gains_should_be_exactly_assg),
        cmocka_unit_test(test_assg_ff_step_should_add_kv_rd_plus_ka_rdd_to_the_assg_command),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
