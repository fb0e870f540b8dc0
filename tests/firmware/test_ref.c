/*
 * The reference generator: the shapes (hold, step, ramp, sinusoid,
 * trapezoid, stream) and the velocity and acceleration limits.
 */
#include "fw_mock.h"

#include <math.h>
#include <string.h>

#include "ecu_num.h"

#define PI 3.14159265358979323846
#define DT 1e-3
#if ASSG_FIXED
#define LSB ASSG_REAL_LSB
#else
#define LSB 1e-4 /* binary32 near 500 mm: 3e-5 */
#endif

static ecu_ref_t g;
static ecu_page_ref_t cfg;

static void setup_cfg(double v_max, double a_max)
{
    ecu_params_t p;
    assert_int_equal(ecu_params_defaults(&p), ECU_OK);
    cfg = p.ref;
    cfg.v_max_mm_s = fw_r(v_max);
    cfg.a_max_mm_s2 = fw_r(a_max);
}

/* run n ticks into r[] (as double) */
static void run(double *r, unsigned n, const ecu_ref_stream_t *in)
{
    unsigned k;
    for (k = 0; k < n; k++) {
        assg_real_t x;
        assert_int_equal(ecu_ref_step(&g, in, &x), ECU_OK);
        r[k] = fw_d(x);
    }
}

/* the limits hold over r[] (r0 the output before r[0], at velocity v0) */
static void check_limits_v0(const double *r, unsigned n, double r0, double v0, double v_max, double a_max)
{
    double prev = r0, v_prev = v0;
    unsigned k;
    for (k = 0; k < n; k++) {
        const double v = (r[k] - prev) / DT;
        if (v_max > 0.0) {
            assert_true(fabs(v) <= v_max * (1.0 + 1e-6) + 2.0 * LSB / DT);
        }
        if (a_max > 0.0) {
            assert_true(fabs(v - v_prev) <= a_max * DT * (1.0 + 1e-5) + 4.0 * LSB / DT);
        }
        v_prev = v;
        prev = r[k];
    }
}

/* the same, starting at rest */
static void check_limits(const double *r, unsigned n, double r0, double v_max, double a_max)
{
    check_limits_v0(r, n, r0, 0.0, v_max, a_max);
}

static double r_buf[20000];

#if ASSG_FIXED
/* round(x num / den) against long double, ties away from zero, saturated to int32 */
static int64_t scale_ref(int32_t x, uint32_t num, uint32_t den)
{
    const long double v = (long double)x * (long double)num / (long double)den;
    long double q = (v >= 0.0L) ? floorl(v + 0.5L) : -floorl(-v + 0.5L);
    q = (q > 2147483647.0L) ? 2147483647.0L : ((q < -2147483648.0L) ? -2147483648.0L : q);
    return (int64_t)q;
}
#endif

/* round(a / b), ties away from zero, by the plain 64-bit division */
static int64_t div_ref(int64_t a, int64_t b)
{
    return (a >= 0) ? (a + b / 2) / b : -((-a + b / 2) / b);
}

/* the scalar layer's integer helpers the application uses take their short ways (a 32-bit
 * UDIV, an exact product when den | num) only where those give the same value as the
 * 64-bit division */
static void test_the_scaling_helpers_should_round_as_the_64_bit_division(void **state)
{
    uint32_t seed = 5u, i;
    assg_sat_t sat = 0;
    (void)state;
    for (i = 0; i < 100000u; i++) {
        static const uint32_t dens[6] = { 1000u, 250u, 1000000u, 999u, 7u, 1u };
        const int32_t x = (int32_t)(seed = seed * 1664525u + 1013904223u);
        const uint32_t den = dens[i % 6u];
        const uint32_t num = (i % 2u) ? den * (1u + (i % 1000u)) : (seed >> 12) + 1u;
        const int64_t a = (int64_t)x * (int64_t)(int32_t)(seed >> 3) / ((int64_t)1 << (i % 40u));
        const uint32_t b = 1u + (seed >> 17) % 90u;
        assert_true(assg_i64_div_round(a, (int64_t)b, &sat) == div_ref(a, (int64_t)b));
        assert_true(assg_i64_div_round(a & 0x7FFFFFFF, (int64_t)b, &sat) == div_ref(a & 0x7FFFFFFF, (int64_t)b));
#if ASSG_FIXED
        assert_true((int64_t)assg_scale(x, num, den, &sat) == scale_ref(x, num, den));
#else
        (void)num;
#endif
    }
}

static void test_the_fixed_point_sine_should_be_accurate_to_4e_9(void **state)
{
    uint32_t i;
    double worst = 0.0;
    (void)state;
    for (i = 0; i < 200000u; i++) {
        const uint32_t ph = i * 21475u + (i >> 3); /* sweeps every octant, odd phases included */
        const double exact = sin(2.0 * PI * (double)ph / 4294967296.0);
        const double e = fabs((double)ecu_sin_q30(ph) / 1073741824.0 - exact);
        if (e > worst) {
            worst = e;
        }
    }
    assert_true(worst < 4e-9);
    assert_int_equal(ecu_sin_q30(0u), 0);
    assert_int_equal(ecu_sin_q30(0x40000000u), 1 << 30);
    assert_int_equal(ecu_sin_q30(0xC0000000u), -(1 << 30));
}

static void test_hold_should_keep_the_level(void **state)
{
    unsigned k;
    (void)state;
    setup_cfg(1000.0, 20000.0);
    assert_int_equal(ecu_ref_init(&g, 1000u, fw_r(123.25)), ECU_OK);
    assert_int_equal(ecu_ref_start(&g, &cfg, ECU_REF_HOLD, NULL, NULL), ECU_OK);
    run(r_buf, 100, NULL);
    for (k = 0; k < 100; k++) {
        assert_true(r_buf[k] == fw_d(fw_r(123.25)));
    }
}

static void test_a_step_should_respect_both_limits_and_stop_on_the_target(void **state)
{
    const double v_max = 300.0, a_max = 5000.0, target = 180.0;
    unsigned k, first = 0;
    double top = 0.0;
    (void)state;
    setup_cfg(v_max, a_max);
    assert_int_equal(ecu_ref_init(&g, 1000u, fw_r(250.0)), ECU_OK);
    assert_int_equal(ecu_ref_start(&g, &cfg, ECU_REF_STEP, &(assg_real_t){ fw_r(target) }, NULL), ECU_OK);
    run(r_buf, 2000, NULL);
    check_limits(r_buf, 2000, 250.0, v_max, a_max);
    for (k = 0; k < 2000; k++) {
        if (r_buf[k] < target) {
            top = fmax(top, target - r_buf[k]);
        }
        if (first == 0 && r_buf[k] == fw_d(fw_r(target))) {
            first = k;
        }
    }
    /* time-optimal shape: 70 mm at 300 mm/s with 5000 mm/s^2 ramps takes 70/300 + 300/5000 = 0.293 s */
    assert_true(first > 280 && first < 310);
    for (k = first; k < 2000; k++) {
        assert_true(r_buf[k] == fw_d(fw_r(target)));
    }
    assert_true(top <= 0.25 * a_max * DT * DT + 4.0 * LSB); /* overshoot below a dt^2 / 4 */
    assert_true(g.limited_ticks > 200u);
}

static void test_a_step_without_limits_should_jump(void **state)
{
    (void)state;
    setup_cfg(0.0, 0.0);
    assert_int_equal(ecu_ref_init(&g, 1000u, fw_r(250.0)), ECU_OK);
    assert_int_equal(ecu_ref_start(&g, &cfg, ECU_REF_STEP, &(assg_real_t){ fw_r(300.0) }, NULL), ECU_OK);
    run(r_buf, 2, NULL);
    assert_true(r_buf[0] == fw_d(fw_r(300.0)));
}

static void test_a_velocity_limit_alone_should_give_a_constant_slope(void **state)
{
    unsigned k;
    (void)state;
    setup_cfg(100.0, 0.0);
    assert_int_equal(ecu_ref_init(&g, 1000u, fw_r(200.0)), ECU_OK);
    assert_int_equal(ecu_ref_start(&g, &cfg, ECU_REF_STEP, &(assg_real_t){ fw_r(210.0) }, NULL), ECU_OK);
    run(r_buf, 200, NULL);
    for (k = 0; k < 99; k++) {
        assert_true(fabs(r_buf[k] - (200.0 + 0.1 * (double)(k + 1))) < 2.0 * LSB + (ASSG_FIXED ? 0.0 : 2e-5 * k));
    }
    assert_true(r_buf[150] == fw_d(fw_r(210.0)));
}

static void test_a_ramp_should_move_at_its_rate_and_hold_the_target(void **state)
{
    unsigned k;
    (void)state;
    setup_cfg(0.0, 0.0); /* the ramp's own rate only */
    cfg.ramp_rate_mm_s = fw_r(50.0);
    assert_int_equal(ecu_ref_init(&g, 1000u, fw_r(250.0)), ECU_OK);
    assert_int_equal(ecu_ref_start(&g, &cfg, ECU_REF_RAMP, &(assg_real_t){ fw_r(240.0) }, NULL), ECU_OK);
    run(r_buf, 400, NULL);
    for (k = 0; k < 200; k++) {
        assert_true(fabs(r_buf[k] - (250.0 - 0.05 * (double)k)) < 2.0 * LSB);
    }
    for (k = 200; k < 400; k++) {
        assert_true(r_buf[k] == fw_d(fw_r(240.0)));
    }
}

/* the paper's sinusoid, exact to 4 LSB */
static void check_sine_shape(void)
{
    unsigned k;
    double worst = 0.0;
    for (k = 0; k < 20000; k++) {
        assg_real_t sh;
        const double exact = 250.0 + 100.0 * sin(2.0 * PI * 0.5 * (double)k * DT);
        assert_int_equal(ecu_ref_shape_at(&g, k, &sh), ECU_OK);
        worst = fmax(worst, fabs(fw_d(sh) - exact));
    }
    assert_true(worst < 4.0 * LSB + 1e-6);
}

static void test_the_sinusoid_should_pass_unchanged_from_its_start_with_the_limits_set(void **state)
{
    unsigned k;
    (void)state;
    setup_cfg(1000.0, 20000.0); /* defaults: 250 mm + 100 mm sin(2 pi 0.5 t) */
    assert_int_equal(ecu_ref_init(&g, 1000u, fw_r(250.0)), ECU_OK);
    assert_int_equal(ecu_ref_start(&g, &cfg, ECU_REF_SINE, NULL, NULL), ECU_OK);
    run(r_buf, 20000, NULL);
    check_sine_shape();
    /* its start at 314 mm/s from rest is the paper's (and the SIL's): a_max does not round it */
    for (k = 0; k < 20000; k++) {
        assg_real_t sh;
        assert_int_equal(ecu_ref_shape_at(&g, k, &sh), ECU_OK);
        assert_true(r_buf[k] == fw_d(sh));
    }
    assert_int_equal(g.limited_ticks, 0u);
    check_limits(r_buf, 20000, 250.0, 1000.0, 0.0);
}

static void test_a_sinusoid_started_away_should_be_caught_up_within_the_limits(void **state)
{
    const double v_max = 1000.0, a_max = 20000.0;
    unsigned k, locked = 0;
    (void)state;
    setup_cfg(v_max, a_max);
    assert_int_equal(ecu_ref_init(&g, 1000u, fw_r(200.0)), ECU_OK); /* 50 mm below the start */
    assert_int_equal(ecu_ref_start(&g, &cfg, ECU_REF_SINE, NULL, NULL), ECU_OK);
    run(r_buf, 20000, NULL);
    check_sine_shape();
    for (k = 0; k < 20000; k++) {
        assg_real_t sh;
        assert_int_equal(ecu_ref_shape_at(&g, k, &sh), ECU_OK);
        if (locked == 0 && r_buf[k] == fw_d(sh)) {
            locked = k;
        }
        if (locked != 0) {
            assert_true(r_buf[k] == fw_d(sh)); /* once caught up, bit for bit */
        }
    }
    /* the catch-up keeps both limits: 50 mm plus the shape's motion, about 0.1 s */
    assert_true(locked > 50 && locked < 200);
    check_limits(r_buf, locked, 200.0, v_max, a_max);
}

static void test_the_trapezoid_should_equal_the_sil_shape(void **state)
{
    unsigned k;
    (void)state;
    setup_cfg(1000.0, 20000.0); /* defaults: scenarios/trapezoid.ini */
    assert_int_equal(ecu_ref_init(&g, 1000u, fw_r(150.0)), ECU_OK);
    assert_int_equal(ecu_ref_start(&g, &cfg, ECU_REF_TRAPEZOID, NULL, NULL), ECU_OK);
    run(r_buf, 12000, NULL);
    check_limits(r_buf, 12000, 150.0, 1000.0, 0.0);
    for (k = 0; k < 12000; k++) {
        const double t = (double)k * DT;
        double exact;
        if (t < 1.0) {
            exact = 150.0;
        } else {
            const double tau = fmod(t - 1.0, 5.0);
            exact = (tau < 1.0) ? 150.0 + 200.0 * tau
                    : (tau < 2.5) ? 350.0 : (tau < 3.5) ? 350.0 - 200.0 * (tau - 2.5) : 150.0;
        }
        /* the corners (200 mm/s speed steps) are the paper's: a_max does not round them */
        assert_true(fabs(r_buf[k] - exact) < 4.0 * LSB + (ASSG_FIXED ? 0.0 : 1e-4));
    }
}

static void test_the_stream_should_follow_set_points_and_hold_a_stale_one(void **state)
{
    ecu_ref_stream_t in;
    unsigned k;
    (void)state;
    setup_cfg(100.0, 0.0);
    cfg.stream_timeout_ms = 20u;
    memset(&in, 0, sizeof in);
    assert_int_equal(ecu_ref_init(&g, 1000u, fw_r(250.0)), ECU_OK);
    assert_int_equal(ecu_ref_start(&g, &cfg, ECU_REF_STREAM, NULL, &in), ECU_OK);
    run(r_buf, 5, &in);
    assert_true(r_buf[4] == fw_d(fw_r(250.0))); /* no set-point yet: hold */
    for (k = 0; k < 10; k++) {                    /* a set-point per tick, each reachable */
        in.setpoint_mm = fw_r(250.0 + 0.05 * (double)(k + 1));
        in.seq++;
        run(r_buf, 1, &in);
        assert_true(r_buf[0] == fw_d(in.setpoint_mm));
    }
    in.setpoint_mm = fw_r(255.0); /* a jump: rate limited */
    in.seq++;
    run(r_buf, 1, &in);
    assert_true(fabs(r_buf[0] - (250.5 + 0.1)) < 2.0 * LSB);
    run(r_buf, 100, &in); /* no more set-points: stale after 20 ms, the last one is held */
    assert_int_equal(g.stale_events, 1u);
    assert_true(r_buf[99] == fw_d(fw_r(255.0)));
}

static void test_a_change_of_shape_should_not_jump(void **state)
{
    (void)state;
    setup_cfg(1000.0, 20000.0);
    assert_int_equal(ecu_ref_init(&g, 1000u, fw_r(250.0)), ECU_OK);
    assert_int_equal(ecu_ref_start(&g, &cfg, ECU_REF_SINE, NULL, NULL), ECU_OK);
    run(r_buf, 400, NULL);
    assert_int_equal(ecu_ref_start(&g, &cfg, ECU_REF_HOLD, &(assg_real_t){ fw_r(200.0) }, NULL), ECU_OK);
    run(r_buf + 400, 1000, NULL);
    /* the hold's move starts at the sinusoid's present speed and keeps both limits */
    check_limits_v0(r_buf + 400, 1000, r_buf[399], (r_buf[399] - r_buf[398]) / DT, 1000.0, 20000.0);
    assert_true(r_buf[1399] == fw_d(fw_r(200.0)));
}

static void test_the_reference_should_stay_inside_the_stroke_window(void **state)
{
    const double lo = ECU_REF_MARGIN_MM, hi = ECU_STROKE_MM - ECU_REF_MARGIN_MM;
    unsigned k;
    (void)state;
    assert_true(lo == 5.0 && hi == 495.0);
    setup_cfg(1000.0, 1000.0);
    assert_int_equal(ecu_ref_init(&g, 1000u, fw_r(250.0)), ECU_OK);
    assert_int_equal(ecu_ref_start(&g, &cfg, ECU_REF_HOLD, &(assg_real_t){ fw_r(499.0) }, NULL), ECU_OK);
    run(r_buf, 3000, NULL);
    check_limits(r_buf, 3000, 250.0, 1000.0, 1000.0); /* a shaped move, at the default limits */
    for (k = 0; k < 3000; k++) {
        assert_true(r_buf[k] <= hi + 4.0 * LSB);
    }
    assert_true(r_buf[2999] == fw_d(fw_r(hi)));     /* 499 mm holds at 495 mm */
    assert_true(g.limited_ticks >= 3000u);          /* every tick: the window, then the limiter too */
    /* the other end, and a trajectory (a sinusoid over the whole stroke) */
    assert_int_equal(ecu_ref_start(&g, &cfg, ECU_REF_STEP, &(assg_real_t){ fw_r(0.0) }, NULL), ECU_OK);
    run(r_buf, 3000, NULL);
    assert_true(r_buf[2999] == fw_d(fw_r(lo)));
    cfg.sine_offset_mm = fw_r(250.0);
    cfg.sine_amplitude_mm = fw_r(250.0);
    assert_int_equal(ecu_ref_init(&g, 1000u, fw_r(250.0)), ECU_OK);
    assert_int_equal(ecu_ref_start(&g, &cfg, ECU_REF_SINE, NULL, NULL), ECU_OK);
    run(r_buf, 4000, NULL);
    for (k = 0; k < 4000; k++) {
        assert_true(r_buf[k] >= lo - 4.0 * LSB && r_buf[k] <= hi + 4.0 * LSB);
    }
    assert_true(r_buf[500] == fw_d(fw_r(hi)) && r_buf[1500] == fw_d(fw_r(lo))); /* clamped at the crests */
}

static void test_levels_outside_the_stroke_should_be_refused(void **state)
{
    (void)state;
    assert_int_equal(ecu_ref_level_ok(fw_r(0.0)), 1);
    assert_int_equal(ecu_ref_level_ok(fw_r(499.0)), 1);
    assert_int_equal(ecu_ref_level_ok(fw_r(ECU_STROKE_MM)), 1);
    assert_int_equal(ecu_ref_level_ok(fw_r(ECU_STROKE_MM + 0.01)), 0);
    assert_int_equal(ecu_ref_level_ok(fw_r(-0.01)), 0);
#if !ASSG_FIXED
    assert_int_equal(ecu_ref_level_ok(NAN), 0);
    assert_int_equal(ecu_ref_level_ok(INFINITY), 0);
#endif
}

static void test_a_streamed_jump_should_be_shaped_and_a_smooth_stream_pass(void **state)
{
    ecu_ref_stream_t in;
    unsigned k;
    (void)state;
    setup_cfg(1000.0, 1000.0); /* the defaults */
    memset(&in, 0, sizeof in);
    assert_int_equal(ecu_ref_init(&g, 1000u, fw_r(250.0)), ECU_OK);
    assert_int_equal(ecu_ref_start(&g, &cfg, ECU_REF_STREAM, NULL, &in), ECU_OK);
    for (k = 0; k < 200; k++) { /* 100 mm/s from rest, one set-point per tick: passes unchanged */
        in.setpoint_mm = fw_r(250.0 + 0.1 * (double)(k + 1));
        in.seq++;
        run(r_buf, 1, &in);
        assert_true(r_buf[0] == fw_d(in.setpoint_mm));
    }
    assert_int_equal(g.limited_ticks, 0u);
    in.setpoint_mm = fw_r(320.0); /* a 50 mm jump: a shaped catch-up */
    in.seq++;
    run(r_buf + 1, 2000, &in);
    r_buf[0] = 270.0;
    check_limits_v0(r_buf + 1, 2000, 270.0, 100.0, 1000.0, 1000.0);
    assert_true(r_buf[2000] == fw_d(fw_r(320.0)));
    assert_true(g.limited_ticks > 300u);
}

/* ---- issue 25: the limiter joins a moving shape inside its range --------------------- */

/* one sinusoid started at r0 (at rest): the reference's range over 10 s, and the first
 * tick from which it equals the shape bit for bit to the end (0: never) */
static unsigned sine_run(double r0, double off, double amp, double f, double a_max, double *lo, double *hi)
{
    unsigned k, joined = 0;
    setup_cfg(1000.0, a_max);
    cfg.sine_offset_mm = fw_r(off);
    cfg.sine_amplitude_mm = fw_r(amp);
    cfg.sine_freq_hz = fw_r(f);
    cfg.sine_phase_rad = fw_r(0.0);
    assert_int_equal(ecu_ref_init(&g, 1000u, fw_r(r0)), ECU_OK);
    assert_int_equal(ecu_ref_start(&g, &cfg, ECU_REF_SINE, NULL, NULL), ECU_OK);
    run(r_buf, 10000, NULL);
    *lo = 1e9;
    *hi = -1e9;
    for (k = 0; k < 10000; k++) {
        assg_real_t sh;
        assert_int_equal(ecu_ref_shape_at(&g, k, &sh), ECU_OK);
        *lo = fmin(*lo, r_buf[k]);
        *hi = fmax(*hi, r_buf[k]);
        if (r_buf[k] != fw_d(sh)) {
            joined = 0;
        } else if (joined == 0) {
            joined = k;
        }
    }
    return joined;
}

/* The table of issue 25: the vECU idles at 253.5 mm, the sinusoids start at their offset.
 * The old limiter's reference ran 83.4-406.0 mm for the defaults (and hunted to the end);
 * the reference must stay inside the commanded range (0.5 mm, the tolerance) and
 * join the shape.  Fails on the old code (its braking law ignored the shape's own motion). */
static void test_a_sinusoid_started_off_its_start_should_stay_inside_its_range(void **state)
{
    static const double rows[5][4] = {
        /* offset, amplitude, frequency, a_max (the rows, then at the new default) */
        { 250.0, 100.0, 0.5, 1000.0 }, { 240.0, 120.0, 0.45, 1000.0 }, { 250.0, 60.0, 0.5, 1000.0 },
        { 250.0, 100.0, 0.5, 5000.0 }, { 250.0, 100.0, 0.5, 2000.0 },
    };
    unsigned i;
    (void)state;
    for (i = 0; i < 5u; i++) {
        double lo, hi;
        const unsigned joined = sine_run(253.5, rows[i][0], rows[i][1], rows[i][2], rows[i][3], &lo, &hi);
        print_message("sine %.0f+-%.0f mm %.2f Hz, a_max %.0f: reference %.2f..%.2f mm, joined at %u ms\n",
                      rows[i][0], rows[i][1], rows[i][2], rows[i][3], lo, hi, joined);
        assert_true(lo >= rows[i][0] - rows[i][1] - 0.5 && hi <= rows[i][0] + rows[i][1] + 0.5);
        assert_true(joined > 0u && joined < 2000u);
    }
}

/* a small deterministic generator (the property test's draws) */
static uint32_t rng_state;
static double rnd(double lo, double hi)
{
    rng_state = rng_state * 1664525u + 1013904223u;
    return lo + (hi - lo) * (double)(rng_state >> 8) / 16777216.0;
}

/* the braking curves' share of the acceleration (ecu_ref.h: 15/16) */
#define CURVE (15.0 / 16.0)

/* time-optimal rest-to-rest move over d at v, a (ticks of 1 ms) */
static double move_ticks(double d, double v, double a)
{
    const double t = (v <= 0.0 || d * a < v * v) ? 2.0 * sqrt(d / a) : d / v + v / a;
    return t / DT;
}

/*
 * Property: over random shapes (sinusoid, trapezoid, ramp, step, stream), start points and
 * limits, the reference (1) stays inside the envelope: the range of the commanded shape
 * widened by the start point, and once inside the range it never leaves it again (to
 * a_max dt^2 / 4 + 4 LSB); (2) keeps v_max and a_max while it differs from the shape;
 * (3) joins the shape within the documented time (ecu_ref.h) and (4) then equals it bit for
 * bit.  The range is computed here from the parameters, not from the generator.
 */
static void test_the_limiter_should_keep_the_envelope_join_in_time_and_then_follow_exactly(void **state)
{
    unsigned trial;
    (void)state;
    rng_state = 25u;
    for (trial = 0; trial < 400u; trial++) {
        const unsigned kind = trial % 5u, n = 8000u;
        const double v_max = rnd(200.0, 3000.0), a_max = rnd(500.0, 20000.0);
        const double r0 = rnd(20.0, 480.0);
        double lo, hi, join_bound, tol = 0.25 * a_max * DT * DT + 4.0 * LSB;
        unsigned k, joined = 0, inside_lo = 0, inside_hi = 0, last_off = 0;
        double last_e = 0.0;
        ecu_ref_stream_t in;
        memset(&in, 0, sizeof in);
        setup_cfg(v_max, a_max);
        assert_int_equal(ecu_ref_init(&g, 1000u, fw_r(r0)), ECU_OK);
        if (kind == 0u) { /* sinusoid within 90 % of both limits */
            const double f = rnd(0.05, 2.0);
            const double w = 2.0 * PI * f, amax_amp = fmin(0.9 * v_max / w, 0.9 * a_max / (w * w));
            const double amp = rnd(1.0, fmin(150.0, amax_amp)), off = rnd(20.0 + amp, 480.0 - amp);
            const double ph = rnd(-3.0, 3.0);
            const double R = CURVE * (a_max - amp * w * w), V = v_max - amp * w;
            const double e0 = fabs(r0 - (off + amp * sin(ph))), d0 = amp * w;
            const double dist = e0 + d0 * d0 / (2.0 * R);
            cfg.sine_offset_mm = fw_r(off);
            cfg.sine_amplitude_mm = fw_r(amp);
            cfg.sine_freq_hz = fw_r(f);
            cfg.sine_phase_rad = fw_r(ph);
            lo = off - amp;
            hi = off + amp;
            join_bound = d0 / R / DT + move_ticks(dist, V, R) + 10.0;
            assert_int_equal(ecu_ref_start(&g, &cfg, ECU_REF_SINE, NULL, NULL), ECU_OK);
        } else if (kind == 1u) { /* trapezoid with edges below v_max */
            const double a = rnd(20.0, 480.0), b = rnd(20.0, 480.0), span = fabs(a - b);
            const double rise = fmax(span / v_max, 0.001) * rnd(1.0, 3.0), fall = fmax(span / v_max, 0.001) * rnd(1.0, 3.0);
            cfg.trap_low_mm = fw_r(a);
            cfg.trap_high_mm = fw_r(b);
            cfg.trap_start_s = fw_r(rnd(0.0, 1.0));
            cfg.trap_rise_s = fw_r(rise);
            cfg.trap_fall_s = fw_r(fall);
            cfg.trap_hold_high_s = fw_r(rnd(0.0, 2.0));
            cfg.trap_hold_low_s = fw_r(rnd(0.0, 2.0));
            lo = fmin(a, b);
            hi = fmax(a, b);
            /* a start away from a corner-free shape: as a standing target, plus its motion */
            join_bound = move_ticks(fabs(r0 - a) + span, v_max - span / rise, CURVE * a_max) +
                         (span / rise) / (CURVE * a_max) / DT * 2.0 + 10.0;
            assert_int_equal(ecu_ref_start(&g, &cfg, ECU_REF_TRAPEZOID, NULL, NULL), ECU_OK);
        } else if (kind == 2u) { /* ramp */
            const double target = rnd(20.0, 480.0), rate = rnd(1.0, 500.0);
            const double d = fabs(target - r0), vr = fmin(rate, v_max);
            cfg.ramp_rate_mm_s = fw_r(rate);
            lo = fmin(r0, target);
            hi = fmax(r0, target);
            join_bound = d / vr / DT + 2.0 * vr / (CURVE * a_max) / DT + 10.0; /* reaches the target for good */
            assert_int_equal(ecu_ref_start(&g, &cfg, ECU_REF_RAMP, &(assg_real_t){ fw_r(target) }, NULL), ECU_OK);
        } else if (kind == 3u) { /* step: time-optimal rest to rest */
            const double target = rnd(20.0, 480.0);
            lo = fmin(r0, target);
            hi = fmax(r0, target);
            join_bound = move_ticks(fabs(target - r0), v_max, CURVE * a_max) + 3.0;
            assert_int_equal(ecu_ref_start(&g, &cfg, ECU_REF_STEP, &(assg_real_t){ fw_r(target) }, NULL), ECU_OK);
        } else { /* stream: set-points at random times, then the last one held */
            lo = hi = r0;
            join_bound = 0.0;
            assert_int_equal(ecu_ref_start(&g, &cfg, ECU_REF_STREAM, NULL, &in), ECU_OK);
        }
        {
            double prev = r0, v_prev = 0.0, last_sp_tick = 0.0;
            for (k = 0; k < n; k++) {
                assg_real_t x, sh;
                double rk, v;
                if (kind == 4u && k < 3000u && rnd(0.0, 1.0) < 0.004) {
                    const double sp = rnd(20.0, 480.0);
                    in.setpoint_mm = fw_r(sp);
                    in.seq++;
                    /* the set-point, and where the output stops from its present speed at a_max */
                    const double stop = v_prev * fabs(v_prev) / (2.0 * a_max) + v_prev * DT;
                    lo = fmin(fmin(lo, sp), prev + fmin(stop, 0.0));
                    hi = fmax(fmax(hi, sp), prev + fmax(stop, 0.0));
                    last_sp_tick = (double)k;
                    /* from wherever the output is, at any speed: stop, then a rest-to-rest move */
                    join_bound = (double)k + v_max / a_max / DT +
                                 move_ticks(hi - lo + 0.5 * v_max * v_max / a_max, v_max, CURVE * a_max) + 3.0;
                    inside_lo = inside_hi = 0u;
                }
                assert_int_equal(ecu_ref_step(&g, &in, &x), ECU_OK);
                assert_int_equal(ecu_ref_shape_at(&g, k, &sh), ECU_OK);
                rk = fw_d(x);
                /* (1) the envelope */
                if (kind != 4u || last_sp_tick == 0.0 || rk >= lo) {
                    inside_lo |= (rk >= lo) ? 1u : 0u;
                }
                inside_hi |= (rk <= hi) ? 1u : 0u;
                assert_true(rk >= fmin(lo, r0) - tol && rk <= fmax(hi, r0) + tol);
                if (kind != 4u) {
                    assert_true(!inside_lo || rk >= lo - tol);
                    assert_true(!inside_hi || rk <= hi + tol);
                }
                /* (4) exact once joined (ramp, step, stream: the final level) */
                if (rk == fw_d(sh)) {
                    if (joined == 0u) {
                        joined = k + 1u;
                    }
                } else {
                    joined = 0u;
                    last_off = k;
                    last_e = rk - fw_d(sh);
                    /* (2) the limits while joining */
                    v = (rk - prev) / DT;
                    assert_true(fabs(v) <= v_max * (1.0 + 1e-6) + 2.0 * LSB / DT);
                    if (!(fabs(v - v_prev) <= a_max * DT * (1.0 + 1e-5) + 4.0 * LSB / DT)) {
                        print_message("trial %u kind %u k %u: r %.5f s %.5f v %.4f v_prev %.4f a_dt %.4f\n", trial, kind, k, rk, fw_d(sh), v, v_prev, a_max * DT);
                    }
                    assert_true(fabs(v - v_prev) <= a_max * DT * (1.0 + 1e-5) + 4.0 * LSB / DT);
                }
                v_prev = (rk - prev) / DT;
                prev = rk;
            }
        }
        /* (3) joined in time, and (4) exact from then to the end */
        if (!(joined > 0u && (double)joined <= join_bound)) {
            print_message("trial %u kind %u: r0 %.2f v_max %.0f a_max %.0f: joined at %u, bound %.0f; last off at %u by %g "
                          "(sine %g+-%g %g Hz %g)\n", trial, kind, r0, v_max, a_max, joined, join_bound, last_off, last_e,
                          fw_d(cfg.sine_offset_mm), fw_d(cfg.sine_amplitude_mm), fw_d(cfg.sine_freq_hz), fw_d(cfg.sine_phase_rad));
        }
        assert_true(joined > 0u && (double)joined <= join_bound);
    }
}

/* The identification chirp (ECU_REF_IDENT) against the double-precision model written from
 * its definition, s(t) = offset + A sin(2 pi (f0 t + (f1 - f0) t^2 / (2 T))), and its analytic
 * derivatives; started at the working point it passes the limiter unchanged, stays in
 * [offset - A, offset + A] and holds the working point after T (issue 21: there was no such shape). */
static void test_the_identification_chirp_should_follow_its_model_and_end_at_the_working_point(void **state)
{
    const double off = 200.0, amp = 2.0, f0 = 0.5, f1 = 4.0, T = 10.0;
    const unsigned n_sweep = 10000u, n_all = 12000u;
    double worst = 0.0, worst_rd = 0.0, worst_rdd = 0.0;
    unsigned k;
    (void)state;
    setup_cfg(1000.0, 2000.0);
    cfg.ident_offset_mm = fw_r(off);
    cfg.ident_amplitude_mm = fw_r(amp);
    cfg.ident_f0_hz = fw_r(f0);
    cfg.ident_f1_hz = fw_r(f1);
    cfg.ident_duration_s = fw_r(T);
    assert_int_equal(ecu_params_ident_ok(&cfg), 1);
    assert_int_equal(ecu_ref_init(&g, 1000u, fw_r(off)), ECU_OK);
    assert_int_equal(ecu_ref_start(&g, &cfg, ECU_REF_IDENT, NULL, NULL), ECU_OK);
    for (k = 0; k < n_all; k++) {
        const double t = (double)k * DT;
        const double th = 2.0 * PI * (f0 * t + (f1 - f0) * t * t / (2.0 * T));
        const double w = 2.0 * PI * (f0 + (f1 - f0) * t / T);
        assg_real_t x, rd, rdd;
        assert_int_equal(ecu_ref_step(&g, NULL, &x), ECU_OK);
        assert_int_equal(ecu_ref_derivatives(&g, &rd, &rdd), ECU_OK);
        r_buf[k] = fw_d(x);
        assert_true(r_buf[k] >= off - amp - 2.0 * LSB && r_buf[k] <= off + amp + 2.0 * LSB);
        if (k < n_sweep) {
            const double e = fabs(r_buf[k] - (off + amp * sin(th)));
            const double erd = fabs(fw_d(rd) - amp * w * cos(th));
            const double erdd = fabs(fw_d(rdd) - (-amp * w * w * sin(th) + amp * 2.0 * PI * (f1 - f0) / T * cos(th)));
            worst = (e > worst) ? e : worst;
            worst_rd = (erd > worst_rd) ? erd : worst_rd;
            worst_rdd = (erdd > worst_rdd) ? erdd : worst_rdd;
        }
    }
    /* the shape, bit for bit through the limiter during the sweep */
    for (k = 0; k < n_sweep; k++) {
        assg_real_t sh;
        assert_int_equal(ecu_ref_shape_at(&g, k, &sh), ECU_OK);
        assert_true(r_buf[k] == fw_d(sh));
    }
    assert_true(worst < 2e-3 + 4.0 * LSB);       /* mm, of 2 mm */
    assert_true(worst_rd < 0.05 + 0.01);         /* mm/s, of 50 */
    assert_true(worst_rdd < 2.0);                /* mm/s^2, of 1264 */
    /* after T: back at the working point, within the limits */
    assert_true(fabs(r_buf[n_all - 1u] - off) < 2.0 * LSB);
    check_limits_v0(r_buf + n_sweep, n_all - n_sweep, r_buf[n_sweep - 1u],
                    (r_buf[n_sweep - 1u] - r_buf[n_sweep - 2u]) / DT, 1000.0, 2000.0);
}

/* The chirp's feasibility: f1 below f0, or a band whose peak acceleration A (2 pi f1)^2 needs
 * more than 90 % of a_max, is refused (the page check refuses the parameter write) */
static void test_an_infeasible_identification_chirp_should_be_refused(void **state)
{
    (void)state;
    setup_cfg(1000.0, 2000.0);
    assert_int_equal(ecu_params_ident_ok(&cfg), 1); /* the defaults: 2 mm, 0.2 .. 4 Hz */
    cfg.ident_f1_hz = fw_r(4.8);                    /* 2 mm (2 pi 4.8)^2 = 1819 > 1800 */
    assert_int_equal(ecu_params_ident_ok(&cfg), 0);
    cfg.ident_f1_hz = fw_r(4.7);                    /* 1744 + the sweep's 2 */
    assert_int_equal(ecu_params_ident_ok(&cfg), 1);
    cfg.ident_f1_hz = fw_r(0.1);                    /* below f0 */
    assert_int_equal(ecu_params_ident_ok(&cfg), 0);
    cfg.ident_f1_hz = fw_r(4.0);
    cfg.a_max_mm_s2 = fw_r(0.0);                    /* a limit of 0 is off */
    cfg.ident_amplitude_mm = fw_r(20.0);            /* 20 mm 2 pi 4 Hz = 503 mm/s of 900 */
    assert_int_equal(ecu_params_ident_ok(&cfg), 1);
    cfg.ident_amplitude_mm = fw_r(40.0);            /* 1005 mm/s > 900 */
    assert_int_equal(ecu_params_ident_ok(&cfg), 0);
    assert_int_equal(ecu_params_ident_ok(NULL), 0);
}

static void test_ecu_ref_functions_should_check_their_arguments(void **state)
{
    assg_real_t x;
    (void)state;
    memset(&g, 0, sizeof g);
    assert_int_equal(ecu_ref_step(&g, NULL, &x), ECU_ERR_STATE);
    assert_int_equal(ecu_ref_init(NULL, 1000u, ASSG_R(0.0)), ECU_ERR_NULL);
    assert_int_equal(ecu_ref_init(&g, 0u, ASSG_R(0.0)), ECU_ERR_ARG);
    assert_int_equal(ecu_ref_init(&g, 1000u, ASSG_R(0.0)), ECU_OK);
    assert_int_equal(ecu_ref_start(&g, NULL, ECU_REF_HOLD, NULL, NULL), ECU_ERR_NULL);
    setup_cfg(0.0, 0.0);
    assert_int_equal(ecu_ref_start(&g, &cfg, 42u, NULL, NULL), ECU_ERR_ARG);
    assert_int_equal(ecu_ref_step(&g, NULL, NULL), ECU_ERR_NULL);
    assert_int_equal(ecu_ref_shape_at(NULL, 0u, &x), ECU_ERR_NULL);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_the_fixed_point_sine_should_be_accurate_to_4e_9),
        cmocka_unit_test(test_the_scaling_helpers_should_round_as_the_64_bit_division),
        cmocka_unit_test(test_hold_should_keep_the_level),
        cmocka_unit_test(test_a_step_should_respect_both_limits_and_stop_on_the_target),
        cmocka_unit_test(test_a_step_without_limits_should_jump),
        cmocka_unit_test(test_a_velocity_limit_alone_should_give_a_constant_slope),
        cmocka_unit_test(test_a_ramp_should_move_at_its_rate_and_hold_the_target),
        cmocka_unit_test(test_the_sinusoid_should_pass_unchanged_from_its_start_with_the_limits_set),
        cmocka_unit_test(test_a_sinusoid_started_away_should_be_caught_up_within_the_limits),
        cmocka_unit_test(test_the_trapezoid_should_equal_the_sil_shape),
        cmocka_unit_test(test_the_stream_should_follow_set_points_and_hold_a_stale_one),
        cmocka_unit_test(test_a_change_of_shape_should_not_jump),
        cmocka_unit_test(test_the_reference_should_stay_inside_the_stroke_window),
        cmocka_unit_test(test_levels_outside_the_stroke_should_be_refused),
        cmocka_unit_test(test_a_streamed_jump_should_be_shaped_and_a_smooth_stream_pass),
        cmocka_unit_test(test_a_sinusoid_started_off_its_start_should_stay_inside_its_range),
        cmocka_unit_test(test_the_limiter_should_keep_the_envelope_join_in_time_and_then_follow_exactly),
        cmocka_unit_test(test_the_identification_chirp_should_follow_its_model_and_end_at_the_working_point),
        cmocka_unit_test(test_an_infeasible_identification_chirp_should_be_refused),
        cmocka_unit_test(test_ecu_ref_functions_should_check_their_arguments),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
