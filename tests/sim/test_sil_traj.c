/*
 * The SIL's reference derivatives (host_sim/sil/scenario.c: sil_traj_eval3) on the committed
 * scenarios: r is sil_traj_eval's bit for bit, and r', r'' agree with central differences of
 * sil_traj_eval itself (an independent derivative of the reference the SIL runs) within the
 * truncation and rounding error of the differences, which the test derives from the shape.
 */
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <stdint.h>
#include <cmocka.h>

#include <float.h>
#include <math.h>
#include <string.h>

#include "scenario.h"

#define TWO_PI 6.28318530717958647692

static void load(const char *path, sil_scenario_t *s)
{
    char err[512] = "";
    const int rc = sil_scenario_load(path, s, err, sizeof err);
    if (rc != 0) {
        print_error("%s\n", err);
    }
    assert_int_equal(rc, 0);
}

/* bounds of |r'''| and |r''''| of a (multi)sine: sum of A w^3, A w^4 */
static void sine_bounds(const sil_traj_t *t, double *m3, double *m4, double *rmax)
{
    int i;
    *m3 = *m4 = 0.0;
    *rmax = fabs(t->offset_m);
    if (t->shape == SIL_TRAJ_SINE) {
        const double w = TWO_PI * t->frequency_hz;
        *m3 = fabs(t->amplitude_m) * w * w * w;
        *m4 = *m3 * w;
        *rmax += fabs(t->amplitude_m);
    }
    for (i = 0; t->shape == SIL_TRAJ_MULTISINE && i < t->n_sines; i++) {
        const double w = TWO_PI * t->sine_freq_hz[i];
        *m3 += fabs(t->sine_amp_m[i]) * w * w * w;
        *m4 += fabs(t->sine_amp_m[i]) * w * w * w * w;
        *rmax += fabs(t->sine_amp_m[i]);
    }
}

typedef struct {
    double worst1, worst2;          /* |r' - D1|, |r'' - D2| */
    double worst1_neg, worst2_drop; /* the same against a wrong sign of r' and a dropped r'' */
    long n;
} cmp_t;

/* every millisecond of the scenario: r bitwise, r' against (r(t+h1) - r(t-h1)) / 2h1, r'' against
 * (r(t+h2) - 2r(t) + r(t-h2)) / h2^2; skips a sample whose stencil crosses a trapezoid corner */
static void compare(const sil_scenario_t *s, double h1, double h2, double tol1, double tol2, cmp_t *c)
{
    long k;
    memset(c, 0, sizeof *c);
    for (k = 0; (double)k * 1e-3 <= s->duration_s; k++) {
        const double t = (double)k * 1e-3 + 2.5e-4; /* off the corners of the committed trapezoids */
        double r, rd, rdd, ra, rda, rdda, rb, rdb, rddb, d1, d2;
        sil_traj_eval3(&s->traj, t, &r, &rd, &rdd);
        assert_memory_equal(&r, &(double){ sil_traj_eval(&s->traj, t) }, sizeof r);
        sil_traj_eval3(&s->traj, t + h2, &ra, &rda, &rdda);
        sil_traj_eval3(&s->traj, t - h2, &rb, &rdb, &rddb);
        if (rda != rd || rdb != rd) {
            if (s->traj.shape == SIL_TRAJ_TRAPEZOID) {
                continue; /* a corner inside the stencil */
            }
        }
        d1 = (sil_traj_eval(&s->traj, t + h1) - sil_traj_eval(&s->traj, t - h1)) / (2.0 * h1);
        d2 = (ra - 2.0 * r + rb) / (h2 * h2);
        if (fabs(rd - d1) > tol1) {
            print_error("%s t = %.4f: r' = %.12g, central difference %.12g (+- %.3g)\n", s->path, t, rd, d1, tol1);
            fail();
        }
        if (fabs(rdd - d2) > tol2) {
            print_error("%s t = %.4f: r'' = %.12g, central difference %.12g (+- %.3g)\n", s->path, t, rdd, d2, tol2);
            fail();
        }
        c->worst1 = fmax(c->worst1, fabs(rd - d1));
        c->worst2 = fmax(c->worst2, fabs(rdd - d2));
        c->worst1_neg = fmax(c->worst1_neg, fabs(-rd - d1));
        c->worst2_drop = fmax(c->worst2_drop, fabs(0.0 - d2));
        c->n++;
    }
}

/* The error of a central difference with step h of a function bounded by rmax, with a k-th
 * derivative bounded by mk: truncation h^2/6 m3 (first), h^2/12 m4 (second); rounding: each
 * value of r carries 1/2 ulp <= eps rmax / 2, plus the rounding of the time t +- h (|t| <= 20 s:
 * eps 20 s times |r'|); a factor 4 of margin over both. */
static void check_sines(const char *path)
{
    sil_scenario_t s;
    double m3, m4, rmax;
    const double h1 = 1e-4, h2 = 1e-3, eps = DBL_EPSILON;
    double tol1, tol2, v1;
    cmp_t c;
    load(path, &s);
    sine_bounds(&s.traj, &m3, &m4, &rmax);
    v1 = 2.0 * rmax * 10.0; /* a loose bound of |r'| for the time rounding: A w <= 10 A for f < 1.6 Hz */
    tol1 = 4.0 * (h1 * h1 / 6.0 * m3 + (eps * rmax + eps * s.duration_s * v1) / (2.0 * h1));
    tol2 = 4.0 * (h2 * h2 / 12.0 * m4 + (2.0 * eps * rmax + 2.0 * eps * s.duration_s * v1) / (h2 * h2));
    compare(&s, h1, h2, tol1, tol2, &c);
    assert_true(c.n > 10000);
    /* the comparison would see a wrong sign of r' or a missing r'' */
    assert_true(c.worst1_neg > 1000.0 * tol1);
    assert_true(c.worst2_drop > 1000.0 * tol2);
}

static void test_sil_traj_eval3_should_give_the_sine_derivatives(void **state)
{
    (void)state;
    check_sines("scenarios/sine.ini");
}

static void test_sil_traj_eval3_should_give_the_multisine_derivatives(void **state)
{
    (void)state;
    check_sines("scenarios/tune_multisine.ini");
}

/* The trapezoid: r' is the slope on the ramps (the differences are exact there but for rounding),
 * 0 on the holds, r'' is 0 between the corners */
static void test_sil_traj_eval3_should_give_the_trapezoid_slopes(void **state)
{
    const char *paths[] = { "scenarios/trapezoid.ini", "scenarios/tune_trapezoid.ini" };
    int i;
    (void)state;
    for (i = 0; i < 2; i++) {
        sil_scenario_t s;
        cmp_t c;
        const double h1 = 1e-4, h2 = 1e-4, eps = DBL_EPSILON, rmax = 0.5;
        double r, rd, rdd, slope;
        load(paths[i], &s);
        assert_int_equal(s.traj.shape, SIL_TRAJ_TRAPEZOID);
        compare(&s, h1, h2, 4.0 * (eps * rmax + eps * s.duration_s) / (2.0 * h1),
                4.0 * (2.0 * eps * rmax + 2.0 * eps * s.duration_s) / (h2 * h2), &c);
        assert_true(c.n > 1000);
        assert_true(c.worst1_neg > 0.05); /* the ramps' slopes are tenths of m/s */
        /* the segments by name: before the start, on the rise, on the high hold, on the fall */
        slope = (s.traj.high_m - s.traj.low_m) / s.traj.rise_s;
        sil_traj_eval3(&s.traj, 0.5 * s.traj.start_s, &r, &rd, &rdd);
        assert_true(rd == 0.0 && rdd == 0.0 && r == s.traj.low_m);
        sil_traj_eval3(&s.traj, s.traj.start_s + 0.5 * s.traj.rise_s, &r, &rd, &rdd);
        assert_true(fabs(rd - slope) <= 4.0 * eps * fabs(slope) && rdd == 0.0);
        sil_traj_eval3(&s.traj, s.traj.start_s + s.traj.rise_s + 0.5 * s.traj.hold_high_s, &r, &rd, &rdd);
        assert_true(rd == 0.0 && r == s.traj.high_m);
        sil_traj_eval3(&s.traj, s.traj.start_s + s.traj.rise_s + s.traj.hold_high_s + 0.5 * s.traj.fall_s, &r, &rd, &rdd);
        assert_true(fabs(rd + (s.traj.high_m - s.traj.low_m) / s.traj.fall_s) <= 1e-12 && rdd == 0.0);
    }
}

/* a step and a hold have no derivative to feed forward (the step is a jump) */
static void test_sil_traj_eval3_should_give_zero_for_a_step_and_a_hold(void **state)
{
    sil_traj_t t;
    double r, rd, rdd;
    (void)state;
    memset(&t, 0, sizeof t);
    t.shape = SIL_TRAJ_STEP;
    t.offset_m = 0.1;
    t.step_to_m = 0.3;
    t.start_s = 1.0;
    sil_traj_eval3(&t, 0.5, &r, &rd, &rdd);
    assert_true(r == 0.1 && rd == 0.0 && rdd == 0.0);
    sil_traj_eval3(&t, 1.5, &r, &rd, &rdd);
    assert_true(r == 0.3 && rd == 0.0 && rdd == 0.0);
    t.shape = SIL_TRAJ_HOLD;
    sil_traj_eval3(&t, 1.5, &r, &rd, &rdd);
    assert_true(r == 0.1 && rd == 0.0 && rdd == 0.0);
}


/* The chirp (an identification sweep): its frequency is a triangle between f0 and f1 of period 2 sweep_s.
 * r against an independent phase: the frequency triangle integrated by the trapezoid rule on a grid that
 * holds the turning points (exact for a piecewise-linear frequency up to rounding); r' and r'' against
 * central differences as above, away from the turning points where r'' jumps. */
static void test_sil_traj_eval3_should_give_the_chirp_and_its_derivatives(void **state)
{
    sil_scenario_t s;
    const double A = 0.01, f0 = 0.5, f1 = 12.0, T = 4.0, w1 = TWO_PI * f1, k = (f1 - f0) / T;
    const double h1 = 1e-4, h2 = 1e-3, eps = DBL_EPSILON, rmax = 0.26, v1 = A * w1;
    const double m3 = A * (w1 * w1 * w1 + 3.0 * TWO_PI * TWO_PI * f1 * k);
    const double m4 = A * (w1 * w1 * w1 * w1 + 6.0 * TWO_PI * TWO_PI * TWO_PI * f1 * f1 * k +
                           3.0 * TWO_PI * TWO_PI * k * k);
    const double tol1 = 4.0 * (h1 * h1 / 6.0 * m3 + (eps * rmax + eps * 20.0 * v1) / (2.0 * h1));
    const double tol2 = 4.0 * (h2 * h2 / 12.0 * m4 + (2.0 * eps * rmax + 2.0 * eps * 20.0 * v1) / (h2 * h2));
    double turns = 0.0, f_prev = f0, worst = 0.0, lo, hi;
    long i, n_checked = 0;
    const long steps = 2000000; /* 20 s in 10 us steps: 5 turning points on the grid */
    (void)state;
    memset(&s, 0, sizeof s);
    s.duration_s = 20.0;
    s.traj.shape = SIL_TRAJ_CHIRP;
    s.traj.offset_m = 0.25;
    s.traj.amplitude_m = A;
    s.traj.f0_hz = f0;
    s.traj.f1_hz = f1;
    s.traj.sweep_s = T;
    for (i = 1; i <= steps; i++) {
        const double t = (double)i * 1e-5, tau = fmod(t, 2.0 * T);
        const double f = (tau <= T) ? f0 + k * tau : f1 - k * (tau - T);
        turns += 0.5 * (f + f_prev) * 1e-5;
        f_prev = f;
        if (i % 1000 == 7) {
            const double ref = 0.25 + A * sin(TWO_PI * (turns - floor(turns)));
            worst = fmax(worst, fabs(sil_traj_eval(&s.traj, t) - ref));
        }
    }
    assert_true(worst < 1e-9); /* the sum of 2e6 steps rounds to about 1e-10 of a turn */
    /* the first sweep is the textbook linear chirp */
    assert_true(fabs(sil_traj_eval(&s.traj, 1.3) - (0.25 + A * sin(TWO_PI * (f0 * 1.3 + 0.5 * k * 1.3 * 1.3)))) < 1e-12);
    /* continuous across a turning point */
    assert_true(fabs(sil_traj_eval(&s.traj, T + 1e-12) - sil_traj_eval(&s.traj, T - 1e-12)) < 1e-10);
    assert_int_equal(sil_traj_envelope(&s.traj, &lo, &hi), 0);
    assert_true(lo == 0.25 - A && hi == 0.25 + A);
    for (i = 0; i <= 20000; i++) {
        const double t = (double)i * 1e-3 + 2.5e-4;
        const double to_turn = fabs(t - T * floor(t / T + 0.5));
        double r, rd, rdd, ra, rda, rdda, rb, rdb, rddb, d1, d2;
        if (to_turn < 2.0 * h2) {
            continue; /* r'' jumps at a turning point */
        }
        sil_traj_eval3(&s.traj, t, &r, &rd, &rdd);
        assert_memory_equal(&r, &(double){ sil_traj_eval(&s.traj, t) }, sizeof r);
        sil_traj_eval3(&s.traj, t + h2, &ra, &rda, &rdda);
        sil_traj_eval3(&s.traj, t - h2, &rb, &rdb, &rddb);
        d1 = (sil_traj_eval(&s.traj, t + h1) - sil_traj_eval(&s.traj, t - h1)) / (2.0 * h1);
        d2 = (ra - 2.0 * r + rb) / (h2 * h2);
        if (fabs(rd - d1) > tol1 || fabs(rdd - d2) > tol2) {
            print_error("chirp t = %.4f: r' %.12g vs %.12g (+- %.3g), r'' %.12g vs %.12g (+- %.3g)\n", t, rd, d1, tol1,
                        rdd, d2, tol2);
            fail();
        }
        n_checked++;
    }
    assert_true(n_checked > 19000);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_sil_traj_eval3_should_give_the_sine_derivatives),
        cmocka_unit_test(test_sil_traj_eval3_should_give_the_multisine_derivatives),
        cmocka_unit_test(test_sil_traj_eval3_should_give_the_trapezoid_slopes),
        cmocka_unit_test(test_sil_traj_eval3_should_give_zero_for_a_step_and_a_hold),
        cmocka_unit_test(test_sil_traj_eval3_should_give_the_chirp_and_its_derivatives),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
