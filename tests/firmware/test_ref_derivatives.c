/*
 * The derivatives of the ECU's reference (ecu_ref_derivatives), for a feedforward: the sinusoid
 * and the trapezoid against their closed forms and against central differences of the reference
 * the generator produced; the limiter's motion against its own increments and a_max; the
 * stream's tracking differentiator against a double-precision model of its documented
 * equations, its delay (2 / omega) and its noise gain.
 */
#include "fw_mock.h"

#include <math.h>
#include <string.h>

#include "ecu_num.h"

#define PI 3.14159265358979323846
#define DT 1e-3
#define OMEGA ECU_REF_TD_OMEGA
#if ASSG_FIXED
#define LSB ASSG_REAL_LSB
#else
#define LSB 3e-5 /* binary32 near 250 mm */
#endif

/* |got - want| <= tol, with the values in the message */
#define assert_near(got, want, tol)                                                          \
    do {                                                                                     \
        const double g_ = (got), w_ = (want), t_ = (tol);                                   \
        if (!(fabs(g_ - w_) <= t_)) {                                                        \
            print_error("%s:%d: %s = %.10g, expected %.10g +- %.3g\n", __FILE__, __LINE__, #got, \
                        g_, w_, t_);                                                         \
            fail();                                                                          \
        }                                                                                    \
    } while (0)

static ecu_ref_t g;
static ecu_page_ref_t cfg;
static double r_buf[20001], rd_buf[20001], rdd_buf[20001];

static void setup_cfg(double v_max, double a_max)
{
    ecu_params_t p;
    assert_int_equal(ecu_params_defaults(&p), ECU_OK);
    cfg = p.ref;
    cfg.v_max_mm_s = fw_r(v_max);
    cfg.a_max_mm_s2 = fw_r(a_max);
}

/* n ticks: the reference and its derivatives after each (as double) */
static void run3(unsigned n, const ecu_ref_stream_t *in)
{
    unsigned k;
    for (k = 0; k < n; k++) {
        assg_real_t x, d1, d2;
        assert_int_equal(ecu_ref_step(&g, in, &x), ECU_OK);
        assert_int_equal(ecu_ref_derivatives(&g, &d1, &d2), ECU_OK);
        r_buf[k] = fw_d(x);
        rd_buf[k] = fw_d(d1);
        rdd_buf[k] = fw_d(d2);
    }
}

static void test_ecu_ref_derivatives_should_check_its_arguments(void **state)
{
    assg_real_t a, b;
    (void)state;
    memset(&g, 0, sizeof g);
    assert_int_equal(ecu_ref_derivatives(&g, &a, &b), ECU_ERR_STATE);
    assert_int_equal(ecu_ref_derivatives(NULL, &a, &b), ECU_ERR_NULL);
    assert_int_equal(ecu_ref_init(&g, 1000u, fw_r(250.0)), ECU_OK);
    assert_int_equal(ecu_ref_derivatives(&g, NULL, &b), ECU_ERR_NULL);
    assert_int_equal(ecu_ref_derivatives(&g, &a, NULL), ECU_ERR_NULL);
    assert_int_equal(ecu_ref_derivatives(&g, &a, &b), ECU_OK); /* at rest */
    assert_true(fw_d(a) == 0.0 && fw_d(b) == 0.0);
}

/* The default sinusoid (250 +- 100 mm, 0.5 Hz) started on its own value, so it is followed exactly
 * from the first tick: r' = A w cos(w t), r'' = -A w^2 sin(w t).  Tolerance: the Q16.16 roundings
 * of w = 2 pi f, A w, A w^2 (fixed: A dw = 100 x 1e-5 = 1e-3 mm/s, w dAw + Aw dw = 6e-3 mm/s^2)
 * and of the Q30 sine (4e-9): 4e-3 mm/s and 0.02 mm/s^2 in both builds.  The central difference of
 * the produced r checks r' against the reference itself: (r(k+1) - r(k-1)) / 2 dt has a truncation
 * error A w^3 dt^2 / 6 = 5e-6 mm/s and a rounding error of LSB / dt. */
static void test_sine_derivatives_should_be_the_shapes_own(void **state)
{
    const double a = 100.0, w = 2.0 * PI * 0.5;
    double worst_rd = 0.0, worst_rdd = 0.0, worst_neg = 0.0, worst_cd = 0.0;
    unsigned k;
    (void)state;
    setup_cfg(1000.0, 2000.0);
    cfg.sine_offset_mm = fw_r(250.0);
    cfg.sine_amplitude_mm = fw_r(a);
    cfg.sine_freq_hz = fw_r(0.5);
    cfg.sine_phase_rad = fw_r(0.0);
    assert_int_equal(ecu_ref_init(&g, 1000u, fw_r(250.0)), ECU_OK);
    assert_int_equal(ecu_ref_start(&g, &cfg, ECU_REF_SINE, NULL, NULL), ECU_OK);
    run3(4000u, NULL);
    assert_int_equal(g.limited_ticks, 0u); /* followed exactly */
    for (k = 0; k < 4000u; k++) {
        const double t = (double)k * DT;
        worst_rd = fmax(worst_rd, fabs(rd_buf[k] - a * w * cos(w * t)));
        worst_rdd = fmax(worst_rdd, fabs(rdd_buf[k] + a * w * w * sin(w * t)));
        worst_neg = fmax(worst_neg, fabs(rd_buf[k] + a * w * cos(w * t)));
        if (k > 0u && k < 3999u) {
            worst_cd = fmax(worst_cd, fabs(rd_buf[k] - (r_buf[k + 1u] - r_buf[k - 1u]) / (2.0 * DT)));
        }
    }
    assert_true(worst_rd <= 4e-3);
    assert_true(worst_rdd <= 0.02);
    assert_true(worst_cd <= 4e-3 + 2.0 * LSB / DT);
    assert_true(worst_neg > 600.0); /* a wrong sign would be seen */
}

/* A trapezoid followed exactly: the ramps' slopes, 0 on the holds, r'' = 0; the slope against the
 * produced r's increments (exact on a ramp but for the rounding of each value: 2 LSB / dt) */
static void test_trapezoid_derivatives_should_be_the_ramp_slopes(void **state)
{
    unsigned k, on_ramp = 0u;
    (void)state;
    setup_cfg(1000.0, 2000.0);
    cfg.trap_low_mm = fw_r(150.0);
    cfg.trap_high_mm = fw_r(350.0);
    cfg.trap_start_s = fw_r(0.5);
    cfg.trap_rise_s = fw_r(1.0);
    cfg.trap_hold_high_s = fw_r(1.5);
    cfg.trap_fall_s = fw_r(0.8);
    cfg.trap_hold_low_s = fw_r(1.5);
    assert_int_equal(ecu_ref_init(&g, 1000u, fw_r(150.0)), ECU_OK);
    assert_int_equal(ecu_ref_start(&g, &cfg, ECU_REF_TRAPEZOID, NULL, NULL), ECU_OK);
    run3(6000u, NULL);
    assert_int_equal(g.limited_ticks, 0u);
    for (k = 0; k < 6000u; k++) {
        const double t = (double)k * DT;
        const double tc = fmod(t - 0.5, 4.8);
        double want = 0.0;
        if (t >= 0.5 && tc < 1.0) {
            want = 200.0;
        } else if (t >= 0.5 && tc >= 2.5 && tc < 3.3) {
            want = -250.0;
        }
        assert_near(rd_buf[k], want, 1e-3 + LSB);
        assert_true(rdd_buf[k] == 0.0);
        if (want != 0.0 && k > 0u && k < 5999u && fabs(r_buf[k] - r_buf[k - 1u] - want * DT) < 0.5 * fabs(want) * DT) {
            /* inside a ramp: the produced increments */
            assert_near(rd_buf[k], (r_buf[k + 1u] - r_buf[k]) / DT, 2.0 * LSB / DT + 1e-3);
            on_ramp++;
        }
    }
    assert_true(on_ramp > 2000u); /* 1000 + 800 + 700 ticks on the ramps */
}

/* A step the limiter shapes: r' is the limited motion's velocity (the produced increments, to the
 * rounding of one value: LSB / dt), r'' its change, within a_max; at rest at the end both are 0 */
static void test_limited_move_derivatives_should_be_the_limiters_motion(void **state)
{
    const double v_max = 300.0, a_max = 2000.0;
    const assg_real_t level = fw_r(400.0);
    double peak_v = 0.0;
    unsigned k;
    (void)state;
    setup_cfg(v_max, a_max);
    assert_int_equal(ecu_ref_init(&g, 1000u, fw_r(100.0)), ECU_OK);
    assert_int_equal(ecu_ref_start(&g, &cfg, ECU_REF_STEP, &level, NULL), ECU_OK);
    run3(3000u, NULL);
    for (k = 1; k < 3000u; k++) {
        assert_near(rd_buf[k], (r_buf[k] - r_buf[k - 1u]) / DT, 2.0 * LSB / DT);
        assert_near(rdd_buf[k], (rd_buf[k] - rd_buf[k - 1u]) / DT, 2.0 * LSB / DT / DT * DT + 1e-3);
        assert_true(fabs(rdd_buf[k]) <= a_max * (1.0 + 1e-5) + 4.0 * LSB / DT / DT);
        peak_v = fmax(peak_v, rd_buf[k]);
    }
    assert_near(peak_v, v_max, 1e-3);
    assert_near(r_buf[2999], 400.0, LSB);
    assert_true(rd_buf[2999] == 0.0 && rdd_buf[2999] == 0.0);
}

/* ---- the stream's tracking differentiator ---------------------------------------------------- */
/* the documented equations in double: q = (r - x) - 2 z; z += h q; x += h z; r' = w z, r'' = w^2 q */
typedef struct {
    double x, z, h;
} td_model_t;

static void td_model_step(td_model_t *m, double r, double *rd, double *rdd)
{
    const double q = (r - m->x) - 2.0 * m->z;
    m->z += m->h * q;
    m->x += m->h * m->z;
    *rd = OMEGA * m->z;
    *rdd = OMEGA * OMEGA * q;
}

static uint32_t rng_state;
static double uniform(void) /* in [-0.5, 0.5) */
{
    rng_state = rng_state * 1664525u + 1013904223u;
    return (double)(rng_state >> 8) / 16777216.0 - 0.5;
}

/* stream n ticks of set-points sp(k), one per `every` ticks */
static void stream(ecu_ref_stream_t *in, unsigned n, unsigned every, double (*sp)(unsigned))
{
    unsigned k;
    for (k = 0; k < n; k++) {
        assg_real_t x, d1, d2;
        if (k % every == 0u) {
            in->setpoint_mm = fw_r(sp(k));
            in->seq++;
        }
        assert_int_equal(ecu_ref_step(&g, in, &x), ECU_OK);
        assert_int_equal(ecu_ref_derivatives(&g, &d1, &d2), ECU_OK);
        r_buf[k] = fw_d(x);
        rd_buf[k] = fw_d(d1);
        rdd_buf[k] = fw_d(d2);
    }
}

static void start_stream(ecu_ref_stream_t *in, double r0)
{
    setup_cfg(1000.0, 2000.0);
    cfg.stream_timeout_ms = 1000u;
    memset(in, 0, sizeof *in);
    assert_int_equal(ecu_ref_init(&g, 1000u, fw_r(r0)), ECU_OK);
    assert_int_equal(ecu_ref_start(&g, &cfg, ECU_REF_STREAM, NULL, in), ECU_OK);
}

static double sp_sine_100hz(unsigned k)
{
    return 250.0 + 100.0 * sin(2.0 * PI * 0.5 * (double)k * DT) + 0.02 * uniform();
}

/* The filter against the double model of its equations, fed with the reference the generator
 * produced (a 0.5 Hz sine streamed at 100 Hz with 20 um of noise: a noisy staircase).
 * Tolerance (measured: fixed 3.3e-4 mm/s and 0.2 mm/s^2, float 1.1e-4 and 0.018): fixed: q is
 * rounded to Q16.16 each tick (1/2 LSB), seen by r'' through w^2 = 15625 (0.12 mm/s^2) and
 * integrated into z, which the loop pulls back (r': w LSB = 2e-3 mm/s); r'' gets a factor 4:
 * 0.5 mm/s^2.  Float: the state is the small lag and z, rounded relative to themselves. */
static void test_stream_derivatives_should_follow_the_documented_filter(void **state)
{
    ecu_ref_stream_t in;
    td_model_t m;
    double worst1 = 0.0, worst2 = 0.0;
    unsigned k;
    (void)state;
    rng_state = 7u;
    start_stream(&in, 250.0);
    stream(&in, 6000u, 10u, sp_sine_100hz);
    m.x = 250.0;
    m.z = 0.0;
    m.h = OMEGA * DT;
    for (k = 0; k < 6000u; k++) {
        double d1, d2;
        td_model_step(&m, r_buf[k], &d1, &d2);
        worst1 = fmax(worst1, fabs(rd_buf[k] - d1));
        worst2 = fmax(worst2, fabs(rdd_buf[k] - d2));
    }
    print_message("stream differentiator against its double model: r' %.2g mm/s, r'' %.2g mm/s^2\n", worst1, worst2);
    assert_true(worst1 <= 2e-3);
    assert_true(worst2 <= 0.5);
}

static double sp_sine_1khz(unsigned k)
{
    return 250.0 + 100.0 * sin(2.0 * PI * 0.5 * (double)k * DT);
}

/* Its delay: on a slow sine the estimate of r' is r' delayed by 2 / omega (16 ms); the best delay
 * of a fit over 0 .. 40 ms lies within 1 ms of it, and the fitted error is small next to the lag
 * the delay represents (A w^2 16 ms = 15.8 mm/s) */
static void test_stream_derivative_should_lag_by_two_over_omega(void **state)
{
    ecu_ref_stream_t in;
    const double a = 100.0, w = 2.0 * PI * 0.5;
    double best_d = -1.0, best_err = 1e30, err_at_0 = 0.0;
    int j;
    unsigned k;
    (void)state;
    start_stream(&in, 250.0);
    stream(&in, 5000u, 1u, sp_sine_1khz);
    for (j = 0; j <= 400; j++) {
        const double d = (double)j * 1e-4;
        double e = 0.0;
        for (k = 1000u; k < 5000u; k++) { /* after the start */
            e = fmax(e, fabs(rd_buf[k] - a * w * cos(w * ((double)k * DT - d))));
        }
        if (j == 0) {
            err_at_0 = e;
        }
        if (e < best_err) {
            best_err = e;
            best_d = d;
        }
    }
    print_message("stream differentiator: delay %.2f ms (2 / omega = %.2f ms), error %.3f mm/s there, "
                  "%.2f mm/s without the delay\n", best_d * 1e3, 2e3 / OMEGA, best_err, err_at_0);
    assert_near(best_d, 2.0 / OMEGA, 1e-3);
    assert_true(best_err < 1.0);
    assert_true(err_at_0 > 10.0);
}

static double sp_ramp(unsigned k)
{
    return 100.0 + 0.1 * (double)k; /* 100 mm/s */
}

/* no error on a ramp in steady state: r' -> the slope, r'' -> 0 */
static void test_stream_derivative_should_have_no_error_on_a_ramp(void **state)
{
    ecu_ref_stream_t in;
    unsigned k;
    (void)state;
    start_stream(&in, 100.0);
    stream(&in, 2000u, 1u, sp_ramp);
    for (k = 500u; k < 2000u; k++) {
        assert_near(rd_buf[k], 100.0, 0.01);
        assert_near(rdd_buf[k], 0.0, 0.5);
    }
}

static double sp_noise(unsigned k)
{
    (void)k;
    return 250.0 + 0.02 * uniform(); /* uniform, sigma = 0.02 / sqrt(12) */
}

/* Its noise gain: white set-point noise sigma gives sigma sqrt(w^3 dt / 4) on r' for the
 * continuous filter, sqrt(sum of the squared impulse response) for the discrete one (the double
 * model); the measured standard deviation over 19 000 ticks (about 1200 independent samples at a
 * correlation time of 2 / omega: 2 % statistical error) within 10 % of the discrete value, the
 * continuous one within 25 %, and 30 times below the raw difference's sqrt(2) sigma / dt */
static void test_stream_derivative_should_attenuate_set_point_noise(void **state)
{
    ecu_ref_stream_t in;
    td_model_t m;
    const double sigma = 0.02 / sqrt(12.0);
    double s2 = 0.0, mean = 0.0, gain2 = 0.0, sd, sd_discrete, sd_cont;
    unsigned k;
    (void)state;
    rng_state = 11u;
    start_stream(&in, 250.0);
    stream(&in, 20000u, 1u, sp_noise);
    for (k = 1000u; k < 20000u; k++) {
        mean += rd_buf[k];
    }
    mean /= 19000.0;
    for (k = 1000u; k < 20000u; k++) {
        s2 += (rd_buf[k] - mean) * (rd_buf[k] - mean);
    }
    sd = sqrt(s2 / 19000.0);
    /* the discrete filter's impulse response on r' */
    m.x = 0.0;
    m.z = 0.0;
    m.h = OMEGA * DT;
    for (k = 0; k < 5000u; k++) {
        double d1, d2;
        td_model_step(&m, (k == 0u) ? 1.0 : 0.0, &d1, &d2);
        gain2 += d1 * d1;
    }
    sd_discrete = sigma * sqrt(gain2);
    sd_cont = sigma * sqrt(OMEGA * OMEGA * OMEGA * DT / 4.0);
    print_message("stream differentiator: noise on r' %.4f mm/s for sigma %.4f mm (discrete model %.4f, "
                  "continuous %.4f, raw difference %.3f)\n", sd, sigma, sd_discrete, sd_cont, sqrt(2.0) * sigma / DT);
    assert_near(sd, sd_discrete, 0.10 * sd_discrete);
    assert_near(sd, sd_cont, 0.25 * sd_cont);
    assert_true(sd < sqrt(2.0) * sigma / DT / 30.0);
}

/* a stream started on a moving output takes over its velocity: no bump of r' */
static void test_stream_derivative_should_start_without_a_bump(void **state)
{
    ecu_ref_stream_t in;
    const assg_real_t level = fw_r(400.0);
    assg_real_t d1, d2, x;
    double v;
    (void)state;
    setup_cfg(300.0, 2000.0);
    assert_int_equal(ecu_ref_init(&g, 1000u, fw_r(100.0)), ECU_OK);
    assert_int_equal(ecu_ref_start(&g, &cfg, ECU_REF_STEP, &level, NULL), ECU_OK);
    run3(400u, NULL); /* cruising at 300 mm/s */
    v = rd_buf[399];
    assert_near(v, 300.0, 1e-3);
    memset(&in, 0, sizeof in);
    assert_int_equal(ecu_ref_start(&g, &cfg, ECU_REF_STREAM, NULL, &in), ECU_OK);
    assert_int_equal(ecu_ref_derivatives(&g, &d1, &d2), ECU_OK);
    assert_near(fw_d(d1), v, 0.01);
    assert_int_equal(ecu_ref_step(&g, &in, &x), ECU_OK);
    assert_int_equal(ecu_ref_derivatives(&g, &d1, &d2), ECU_OK);
    assert_true(fabs(fw_d(d1) - v) < 10.0); /* the output brakes at a_max: 2 mm/s a tick */
}

static double sp_ramp_from_100(unsigned k)
{
    return 100.0 + 0.1 * (double)k; /* 100 mm/s */
}

/* Switched off (a controller that does not read r', r''), the stream's differentiator costs no
 * update: the output is the same bit for bit, its state does not move and its derivatives are
 * refused; switched on mid-stream it starts at the output's velocity (no bump) and is then the
 * documented filter again (no error on the ramp). */
static void test_stream_differentiator_switched_off_should_not_run_and_restart_without_a_bump(void **state)
{
    static double r_on[2000];
    ecu_ref_stream_t in;
    assg_real_t x, d1, d2;
    assg_acc_t z_before;
    unsigned k;
    (void)state;
    start_stream(&in, 100.0);
    stream(&in, 2000u, 1u, sp_ramp_from_100);
    memcpy(r_on, r_buf, sizeof r_on);
    start_stream(&in, 100.0);
    assert_int_equal(ecu_ref_use_derivatives(&g, 0), ECU_OK);
    z_before = g.td_z;
    for (k = 0; k < 1000u; k++) {
        in.setpoint_mm = fw_r(sp_ramp_from_100(k));
        in.seq++;
        assert_int_equal(ecu_ref_step(&g, &in, &x), ECU_OK);
        assert_true(fw_d(x) == r_on[k]);
        assert_int_equal(ecu_ref_derivatives(&g, &d1, &d2), ECU_ERR_STATE);
        assert_true(d1 == ASSG_R(0.0) && d2 == ASSG_R(0.0));
    }
    assert_true(g.td_z == z_before); /* not updated once */
    assert_int_equal(ecu_ref_use_derivatives(&g, 1), ECU_OK);
    assert_int_equal(ecu_ref_derivatives(&g, &d1, &d2), ECU_OK);
    assert_near(fw_d(d1), 100.0, 0.01); /* the output's velocity at once */
    for (k = 1000u; k < 2000u; k++) {
        in.setpoint_mm = fw_r(sp_ramp_from_100(k));
        in.seq++;
        assert_int_equal(ecu_ref_step(&g, &in, &x), ECU_OK);
        assert_true(fw_d(x) == r_on[k]);
        assert_int_equal(ecu_ref_derivatives(&g, &d1, &d2), ECU_OK);
        assert_near(fw_d(d1), 100.0, 0.01);
        /* float: r near 200 mm is rounded to 1.5e-5 mm, which omega^2 q shows (measured 0.54 mm/s^2);
         * a restart from rest would give omega 100 mm/s = 12500 mm/s^2 */
        assert_near(fw_d(d2), 0.0, 1.0);
    }
    assert_int_equal(ecu_ref_use_derivatives(NULL, 1), ECU_ERR_NULL);
    assert_int_equal(ecu_ref_use_derivatives(&g, 2), ECU_ERR_ARG);
}

/* the application runs the stream's differentiator exactly for the kinds that read it */
static void test_the_app_should_run_the_stream_differentiator_only_for_controllers_that_read_it(void **state)
{
    static ecu_app_t app;
    static ecu_hal_t hal;
    uint32_t k;
    (void)state;
    for (k = 0; k < ECU_CTL_COUNT; k++) {
        fw_start(&app, &hal);
        assert_int_equal(ecu_app_select_controller(&app, k), ECU_OK);
        fw_run_until(&app, ECU_MODE_IDLE, 10);
        assert_int_equal(ecu_app_set_reference(&app, ECU_REF_STREAM, NULL), ECU_OK);
        assert_int_equal(ecu_app_request(&app, ECU_REQ_ENABLE), ECU_OK);
        fw_run(&app, 5);
        assert_int_equal(fw_mode(&app), ECU_MODE_RUN);
        assert_int_equal(app.ref.mode, ECU_REF_STREAM);
        assert_int_equal(app.ref.td_on, (uint8_t)ecu_ctl_uses_derivatives(k));
        assert_int_equal(ecu_ctl_uses_derivatives(k),
                         (k == ECU_CTL_PID_FF || k == ECU_CTL_ASSG_FF || k == ECU_CTL_ADRC) ? 1 : 0);
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_ecu_ref_derivatives_should_check_its_arguments),
        cmocka_unit_test(test_sine_derivatives_should_be_the_shapes_own),
        cmocka_unit_test(test_trapezoid_derivatives_should_be_the_ramp_slopes),
        cmocka_unit_test(test_limited_move_derivatives_should_be_the_limiters_motion),
        cmocka_unit_test(test_stream_derivatives_should_follow_the_documented_filter),
        cmocka_unit_test(test_stream_derivative_should_lag_by_two_over_omega),
        cmocka_unit_test(test_stream_derivative_should_have_no_error_on_a_ramp),
        cmocka_unit_test(test_stream_derivative_should_attenuate_set_point_noise),
        cmocka_unit_test(test_stream_derivative_should_start_without_a_bump),
        cmocka_unit_test(test_stream_differentiator_switched_off_should_not_run_and_restart_without_a_bump),
        cmocka_unit_test(test_the_app_should_run_the_stream_differentiator_only_for_controllers_that_read_it),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
