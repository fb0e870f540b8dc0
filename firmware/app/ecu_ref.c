/*
 * Reference generator (ecu_ref.h).
 */
#include "ecu_ref.h"

#include <stddef.h>
#include <string.h>

#include "ecu_num.h"

#define ECU_REF_MAGIC_READY 1u
/* The braking curves use 15/16 of the acceleration they may use: riding a discrete curve
 * at its full acceleration ends up to a dt^2 / 8 beyond its end (the last tick's fraction),
 * the spare 1/16 absorbs that and the rounding, so the output lands without overshoot. */
#define ECU_REF_CURVE_NUM 15u

static assg_real_t shape_at(const ecu_ref_t *g, uint32_t n);

/* sign(x) * mag */
static assg_real_t with_sign(assg_real_t x, assg_real_t mag)
{
    return (x < ASSG_R(0.0)) ? ecu_neg(mag) : mag;
}

/* f [Hz] as a Q16.16 integer (both builds: the phase arithmetic is integer), round to nearest */
static uint32_t freq_q16(assg_real_t f)
{
    assg_sat_t limit = 0;
    return (f > ASSG_R(0.0)) ? (uint32_t)assg_to_q(f, 16u, &limit) : 0u;
}

/* phi [rad] as a Q16.16 integer, round to nearest */
static int32_t rad_q16(assg_real_t phi)
{
    assg_sat_t limit = 0;
    return assg_to_q(phi, 16u, &limit);
}

/* phase increment per tick: f dt 2^48 = f_q16 period_us 2^32 / 1e6, rounded */
static uint64_t phase_increment(assg_real_t f_hz, uint32_t period_us)
{
    const uint64_t q = (uint64_t)freq_q16(f_hz) * (uint64_t)period_us; /* < 2^39 */
    const uint64_t whole = q / 1000000u;
    const uint64_t rem = q % 1000000u;
    return (whole << 32) + (((rem << 32) + 500000u) / 1000000u);
}

/* phi / (2 pi) * 2^48 = phi_q16 * 2^32 / (2 pi), modulo 2^48 */
static uint64_t phase_offset(assg_real_t phi)
{
    const int64_t k = 683565276; /* 2^32 / (2 pi), rounded */
    return (uint64_t)((int64_t)rad_q16(phi) * k);
}

static assg_real_t sine_at(const ecu_ref_t *g, uint64_t phase)
{
    const int32_t s = ecu_sin_q30((uint32_t)(phase >> 16));
    return ecu_real_add(g->sine_offset, ecu_real_mul_q30(g->sine_amp, s));
}

/* the chirp's phase at tick n < chirp_ticks: n inc0 + dinc n^2 / 2, modulo 2^64 (the turn is
 * its low 48 bits, which the halving of the wrapped product keeps) */
static uint64_t chirp_phase(const ecu_ref_t *g, uint32_t n)
{
    const uint64_t nn = (uint64_t)n * (uint64_t)n;
    return g->phase + (uint64_t)n * g->phase_inc + ((g->chirp_dinc * nn) >> 1);
}

static assg_real_t chirp_at(const ecu_ref_t *g, uint32_t n)
{
    return (n < g->chirp_ticks) ? sine_at(g, chirp_phase(g, n)) : g->sine_offset;
}

/* A w and A w^2 of the chirp at tick k (w = 2 pi (f0 + (f1 - f0) k / T)), and the sweep's A 2 pi (f1 - f0) / T */
static void chirp_peaks(const ecu_ref_t *g, uint32_t k, assg_real_t *aw, assg_real_t *aww, assg_real_t *a_sweep)
{
    assg_real_t unused;
    const assg_real_t f = ecu_real_add(g->sine_freq, ecu_real_scale(g->chirp_df, k, g->chirp_ticks));
    (void)ecu_params_sine_peaks(g->sine_amp, f, aw, aww);
    (void)ecu_params_sine_peaks(g->sine_amp, g->chirp_rate, a_sweep, &unused);
}

enum { TRAP_LOW = 0, TRAP_RISE, TRAP_HIGH, TRAP_FALL };

/* the segment of the trapezoid at tick n, and the ticks *tau since the segment began (rise, fall) */
static int trapezoid_segment(const ecu_ref_t *g, uint32_t n, uint32_t *tau)
{
    *tau = 0u;
    if (n < g->trap_start || g->trap_cycle == 0u) {
        return TRAP_LOW;
    }
    *tau = (n - g->trap_start) % g->trap_cycle;
    if (*tau < g->trap_rise) {
        return TRAP_RISE;
    }
    *tau -= g->trap_rise;
    if (*tau < g->trap_hold_high) {
        return TRAP_HIGH;
    }
    *tau -= g->trap_hold_high;
    return (*tau < g->trap_fall) ? TRAP_FALL : TRAP_LOW;
}

static assg_real_t trapezoid_at(const ecu_ref_t *g, uint32_t n)
{
    uint32_t tau;
    const assg_real_t span = ecu_real_sub(g->trap_high, g->trap_low);
    switch (trapezoid_segment(g, n, &tau)) {
    case TRAP_RISE:
        return ecu_real_add(g->trap_low, ecu_real_scale(span, tau, g->trap_rise));
    case TRAP_HIGH:
        return g->trap_high;
    case TRAP_FALL:
        return ecu_real_sub(g->trap_high, ecu_real_scale(span, tau, g->trap_fall));
    default:
        return g->trap_low;
    }
}

/* distance a ramp of `rate` covers in n ticks, without overflow for long ramps */
static assg_real_t ramp_distance(assg_real_t rate, uint32_t n, uint32_t period_us)
{
    const uint64_t t_us = (uint64_t)n * period_us;
    const uint64_t secs = t_us / 1000000u;
    const uint32_t rem = (uint32_t)(t_us % 1000000u);
    const assg_real_t part = ecu_real_scale(rate, rem, 1000000u);
    assg_sat_t sat = 0;
    const assg_real_t whole =
        (secs > 32767u) ? ASSG_REAL_MAX : assg_mul_int(rate, (int32_t)secs, &sat);
    return assg_add(whole, part, &sat);
}

static assg_real_t ramp_at(const ecu_ref_t *g, uint32_t n)
{
    const assg_real_t dist = ecu_real_abs(ecu_real_sub(g->level, g->start));
    const assg_real_t moved = ramp_distance(g->ramp_rate, n, g->period_us);
    if (moved >= dist) {
        return g->level;
    }
    return (g->level > g->start) ? ecu_real_add(g->start, moved) : ecu_real_sub(g->start, moved);
}

/* The stream's tracking differentiator (ecu_ref.h, ecu_ref_derivatives).  Its state is the lag
 * e = r - x of its position x behind the output r, and z = its velocity / omega: both small, so
 * that the float build keeps their precision (x itself near 250 mm would lose 3e-5 mm a tick).
 * It starts on the output's ramp in steady state: z = v / omega, e = (2 - h) z (the lag of the
 * discrete filter on a ramp), so that its r' is v at once and stays there on a constant speed. */
static void td_start(ecu_ref_t *g)
{
    assg_sat_t limit = 0;
    g->td_z = assg_acc_from_real(assg_div(g->v, ASSG_R(ECU_REF_TD_OMEGA), &limit));
    g->td_e = assg_acc_sub(assg_acc_add(g->td_z, g->td_z, &limit), assg_acc_mul_coef(g->td_z, g->td_h, &limit), &limit);
    g->td_r = g->r;
    g->td_rd = g->v;
    g->td_rdd = ASSG_R(0.0);
}

/* one tick of it on the output r: with d = r(k) - x(k-1) = e + (r(k) - r(k-1)),
 *   q = d - 2 z;  z += h q;  e = d - h z     (x += h z: semi-implicit Euler of x' = omega z, z' = omega q)
 *   r' = omega z,  r'' = omega^2 q.
 * Q32.32 states, so that increments far below one Q16.16 LSB accumulate; the saturations are
 * limits (not counted) */
static void td_step(ecu_ref_t *g)
{
    assg_sat_t limit = 0;
    const assg_acc_t d = assg_acc_add(g->td_e, assg_acc_from_real(ecu_real_sub(g->r, g->td_r)), &limit);
    const assg_real_t q = assg_acc_to_real(assg_acc_sub(d, assg_acc_add(g->td_z, g->td_z, &limit), &limit), &limit);
    g->td_z = assg_acc_add(g->td_z, assg_acc_mul_coef(assg_acc_from_real(q), g->td_h, &limit), &limit);
    g->td_e = assg_acc_sub(d, assg_acc_mul_coef(g->td_z, g->td_h, &limit), &limit);
    g->td_r = g->r;
    g->td_rd = assg_acc_mul_real(g->td_z, ASSG_R(ECU_REF_TD_OMEGA), &limit);
    g->td_rdd = assg_mul(ASSG_R(ECU_REF_TD_OMEGA * ECU_REF_TD_OMEGA), q, &limit);
}

int ecu_ref_init(ecu_ref_t *g, uint32_t period_us, assg_real_t r0)
{
    if (g == NULL) {
        return ECU_ERR_NULL;
    }
    if (period_us == 0u) {
        return ECU_ERR_ARG;
    }
    memset(g, 0, sizeof *g);
    g->period_us = period_us;
    g->mode = ECU_REF_HOLD;
    g->start = r0;
    g->level = r0;
    g->r = r0;
    g->s_prev = r0;
    g->v = ASSG_R(0.0);
    g->lo = ASSG_R(ECU_REF_MARGIN_MM);
    g->hi = ASSG_R(ECU_STROKE_MM - ECU_REF_MARGIN_MM);
    g->env_lo = r0;
    g->env_hi = r0;
    g->shape_lo = r0;
    g->shape_hi = r0;
    {
        assg_sat_t limit = 0; /* omega dt: 0.125 at 1 ms */
        g->td_h = assg_c_from_real(ecu_real_scale(ASSG_R(ECU_REF_TD_OMEGA), period_us, 1000000u), &limit);
    }
    td_start(g);
    g->td_on = 1u;
    g->ready = ECU_REF_MAGIC_READY;
    return ECU_OK;
}

int ecu_ref_use_derivatives(ecu_ref_t *g, int on)
{
    if (g == NULL) {
        return ECU_ERR_NULL;
    }
    if (g->ready != ECU_REF_MAGIC_READY) {
        return ECU_ERR_STATE;
    }
    if (on != 0 && on != 1) {
        return ECU_ERR_ARG;
    }
    if (on == 1 && g->td_on == 0u) {
        td_start(g); /* from the present output and its velocity */
    }
    g->td_on = (uint8_t)on;
    return ECU_OK;
}

int ecu_ref_level_ok(assg_real_t level)
{
    return (assg_is_finite(level) && level >= ASSG_R(0.0) && level <= ASSG_R(ECU_STROKE_MM)) ? 1 : 0;
}

int ecu_ref_track(ecu_ref_t *g, assg_real_t r0)
{
    if (g == NULL) {
        return ECU_ERR_NULL;
    }
    if (g->ready != ECU_REF_MAGIC_READY) {
        return ECU_ERR_STATE;
    }
    g->mode = ECU_REF_HOLD;
    g->n = 0u;
    g->start = r0;
    g->level = r0;
    g->r = r0;
    g->s_prev = r0;
    g->vs_prev = ASSG_R(0.0);
    g->v = ASSG_R(0.0);
    g->v_prev = ASSG_R(0.0);
    td_start(g);
    g->limited = 0u;
    g->env_lo = r0;
    g->env_hi = r0;
    g->shape_lo = r0;
    g->shape_hi = r0;
    return ECU_OK;
}

static int is_trajectory(uint32_t mode)
{
    return (mode == ECU_REF_SINE || mode == ECU_REF_TRAPEZOID || mode == ECU_REF_STREAM || mode == ECU_REF_IDENT)
               ? 1
               : 0;
}

/* the running shape is a trajectory at the tick the last step took (n - 1): the chirp only
 * during its sweep; after it, its hold of the working point is a level move, shaped by a_max */
static int follows_trajectory(const ecu_ref_t *g)
{
    return (is_trajectory(g->mode) && !(g->mode == ECU_REF_IDENT && g->n > g->chirp_ticks)) ? 1 : 0;
}

/* the range of the shape's values over the motion, inside the stroke window */
static void shape_range(const ecu_ref_t *g, assg_real_t *lo, assg_real_t *hi)
{
    assg_real_t a, b;
    switch (g->mode) {
    case ECU_REF_RAMP:
        a = g->start;
        b = g->level;
        break;
    case ECU_REF_SINE:
    case ECU_REF_IDENT:
        a = ecu_real_sub(g->sine_offset, ecu_real_abs(g->sine_amp));
        b = ecu_real_add(g->sine_offset, ecu_real_abs(g->sine_amp));
        break;
    case ECU_REF_TRAPEZOID:
        a = g->trap_low;
        b = g->trap_high;
        break;
    default: /* HOLD, STEP, STREAM (widened by every set-point) */
        a = g->level;
        b = g->level;
        break;
    }
    *lo = assg_clamp(assg_min(a, b), g->lo, g->hi);
    *hi = assg_clamp(assg_max(a, b), g->lo, g->hi);
}

/* where the output stops from its present speed at a_max: r + sgn(v) (v^2 / (2 a_max) +
 * |v| dt), the discrete stopping distance rounded up, a_max taken in whole mm/s^2 rounded
 * down (the output itself if a_max is off or below 1 mm/s^2) */
static assg_real_t stop_point(const ecu_ref_t *g)
{
    assg_real_t stop = ASSG_R(0.0);
    if (g->a2 > 0) {
        assg_sat_t sat = 0;
        const assg_acc_t vv = assg_acc_mac(ASSG_ACC_ZERO, g->v, g->v, &sat);
        stop = ecu_real_add(assg_acc_to_real(assg_acc_div_int(vv, g->a2), &sat),
                            ecu_real_scale(ecu_real_abs(g->v), g->period_us, 1000000u));
    }
    return ecu_real_add(g->r, with_sign(g->v, stop));
}

/* widen the envelope by the output and the point where it stops */
static void envelope_widen(ecu_ref_t *g)
{
    const assg_real_t p = stop_point(g);
    g->env_lo = assg_min(g->env_lo, assg_min(g->r, p));
    g->env_hi = assg_max(g->env_hi, assg_max(g->r, p));
}

/* the envelope shrinks to the shape's range as the output enters it and can stop inside
 * it: once it has, the output never leaves the range again */
static void envelope_tighten(ecu_ref_t *g)
{
    const assg_real_t p = stop_point(g);
    g->env_lo = assg_max(g->env_lo, assg_min(g->shape_lo, assg_min(g->r, p)));
    g->env_hi = assg_min(g->env_hi, assg_max(g->shape_hi, assg_max(g->r, p)));
}

/* The limiter's state at the start of a shape: the envelope (the shape's range, the
 * start point and the distance the output needs to stop from its present speed), the
 * shape's value and speed one tick before its start (a trajectory's own start speed,
 * a level shape at rest), and the acceleration left over by the shape's own. */
static void limiter_start(ecu_ref_t *g)
{
    const uint32_t us = g->period_us;
    const assg_real_t s0 = assg_clamp(shape_at(g, 0u), g->lo, g->hi);
    const assg_real_t s1 = assg_clamp(shape_at(g, 1u), g->lo, g->hi);
    assg_real_t a_own = ASSG_R(0.0);
    shape_range(g, &g->shape_lo, &g->shape_hi);
    g->env_lo = g->shape_lo;
    g->env_hi = g->shape_hi;
    envelope_widen(g);
    if (is_trajectory(g->mode) && g->mode != ECU_REF_STREAM) {
        g->vs_prev = ecu_real_scale(ecu_real_sub(s1, s0), 1000000u, us);
        g->s_prev = ecu_real_sub(s0, ecu_real_sub(s1, s0));
    } else {
        g->vs_prev = ASSG_R(0.0);
        g->s_prev = s0;
    }
    if (g->mode == ECU_REF_SINE) {
        assg_real_t vp;
        (void)ecu_params_sine_peaks(g->sine_amp, g->sine_freq, &vp, &a_own);
    } else if (g->mode == ECU_REF_IDENT) {
        assg_real_t aw, a_sweep;
        chirp_peaks(g, g->chirp_ticks, &aw, &a_own, &a_sweep);
        a_own = ecu_real_add(a_own, a_sweep);
    }
    /* the tracker's authority: what the shape leaves of a_max, at least a tenth of it
     * (ecu_params_sine_ok refuses a sinusoid that needs more than ECU_REF_SHARE_PCT) */
    g->r_acc = ecu_real_scale(assg_max(ecu_real_sub(g->a_max, a_own), ecu_real_scale(g->a_max, 100u - ECU_REF_SHARE_PCT, 100u)),
                              ECU_REF_CURVE_NUM, 16u);
    g->r_dt = ecu_real_scale(g->r_acc, us, 1000000u);
    g->r_half = assg_half(g->r_dt);
    g->shape_limited_ticks = 0u;
    g->shape_worst = ASSG_R(0.0);
    g->limited = 0u;
}

int ecu_ref_start(ecu_ref_t *g, const ecu_page_ref_t *cfg, uint32_t mode, const assg_real_t *level,
                  const ecu_ref_stream_t *stream)
{
    if (g == NULL || cfg == NULL) {
        return ECU_ERR_NULL;
    }
    if (g->ready != ECU_REF_MAGIC_READY) {
        return ECU_ERR_STATE;
    }
    if (mode >= (uint32_t)ECU_REF_MODE_COUNT) {
        return ECU_ERR_ARG;
    }
    g->mode = mode;
    g->n = 0u;
    g->start = g->r;
    g->v_max = cfg->v_max_mm_s;
    g->a_max = cfg->a_max_mm_s2;
    g->a_dt = ecu_real_scale(cfg->a_max_mm_s2, g->period_us, 1000000u);
    g->a_half = assg_half(g->a_dt);
    {
        assg_sat_t sat = 0;
        const int64_t a_int = assg_to_int_scaled(ecu_real_sub(g->a_max, ASSG_R(0.5)), 1u, 1u, &sat);
        g->a2 = (a_int > 0 && a_int < 0x3FFFFFFF) ? (int32_t)(2 * a_int) : 0;
    }
    g->a_wall = ecu_real_scale(cfg->a_max_mm_s2, ECU_REF_CURVE_NUM, 16u);
    g->wall_half = assg_half(ecu_real_scale(g->a_wall, g->period_us, 1000000u));
    g->env_tol = assg_min(assg_half(assg_half(ecu_real_scale(g->a_dt, g->period_us, 1000000u))),
                          ASSG_R(ECU_REF_ENV_TOL_MM));
    switch (mode) {
    case ECU_REF_STEP:
        g->level = (level != NULL) ? *level : cfg->step_mm;
        break;
    case ECU_REF_RAMP:
        g->level = (level != NULL) ? *level : cfg->ramp_target_mm;
        g->ramp_rate = cfg->ramp_rate_mm_s;
        break;
    case ECU_REF_SINE:
        g->sine_offset = cfg->sine_offset_mm;
        g->sine_amp = cfg->sine_amplitude_mm;
        g->phase = phase_offset(cfg->sine_phase_rad);
        g->phase_inc = phase_increment(cfg->sine_freq_hz, g->period_us);
        g->sine_freq = cfg->sine_freq_hz;
        break;
    case ECU_REF_IDENT: {
        assg_sat_t sat = 0;
        uint64_t inc_df;
        g->sine_offset = cfg->ident_offset_mm;
        g->sine_amp = cfg->ident_amplitude_mm;
        g->sine_freq = cfg->ident_f0_hz;
        g->chirp_df = assg_max(ecu_real_sub(cfg->ident_f1_hz, cfg->ident_f0_hz), ASSG_R(0.0));
        g->chirp_rate = (cfg->ident_duration_s > ASSG_R(0.0)) ? assg_div(g->chirp_df, cfg->ident_duration_s, &sat)
                                                              : ASSG_R(0.0);
        g->chirp_ticks = ecu_seconds_to_ticks(cfg->ident_duration_s, g->period_us);
        if (g->chirp_ticks == 0u) {
            g->chirp_ticks = 1u;
        }
        g->phase = 0u;
        g->phase_inc = phase_increment(cfg->ident_f0_hz, g->period_us);
        inc_df = phase_increment(g->chirp_df, g->period_us);
        g->chirp_dinc = (inc_df + (uint64_t)(g->chirp_ticks / 2u)) / (uint64_t)g->chirp_ticks;
        break;
    }
    case ECU_REF_TRAPEZOID:
        g->trap_low = cfg->trap_low_mm;
        g->trap_high = cfg->trap_high_mm;
        g->trap_start = ecu_seconds_to_ticks(cfg->trap_start_s, g->period_us);
        g->trap_rise = ecu_seconds_to_ticks(cfg->trap_rise_s, g->period_us);
        g->trap_hold_high = ecu_seconds_to_ticks(cfg->trap_hold_high_s, g->period_us);
        g->trap_fall = ecu_seconds_to_ticks(cfg->trap_fall_s, g->period_us);
        if (g->trap_rise == 0u) {
            g->trap_rise = 1u;
        }
        if (g->trap_fall == 0u) {
            g->trap_fall = 1u;
        }
        g->trap_cycle = g->trap_rise + g->trap_hold_high + g->trap_fall +
                        ecu_seconds_to_ticks(cfg->trap_hold_low_s, g->period_us);
        break;
    case ECU_REF_STREAM:
        /* hold the present output until a set-point arrives in this run: one stored
         * before the start, however recent, never moves the output */
        g->stream_seq = (stream != NULL) ? stream->seq : 0u;
        g->stream_have = 0u;
        g->level = g->r;
        g->stream_age = 0u;
        g->stream_stale = 0u;
        g->stream_timeout = ecu_ms_to_ticks(cfg->stream_timeout_ms, g->period_us);
        td_start(g);
        break;
    case ECU_REF_HOLD:
    default:
        g->level = (level != NULL) ? *level : g->r;
        break;
    }
    limiter_start(g);
    return ECU_OK;
}

/* the unlimited shape at tick n (STREAM: the held level) */
static assg_real_t shape_at(const ecu_ref_t *g, uint32_t n)
{
    switch (g->mode) {
    case ECU_REF_RAMP:
        return ramp_at(g, n);
    case ECU_REF_SINE:
        return sine_at(g, g->phase + (uint64_t)n * g->phase_inc);
    case ECU_REF_IDENT:
        return chirp_at(g, n);
    case ECU_REF_TRAPEZOID:
        return trapezoid_at(g, n);
    default: /* HOLD, STEP, STREAM */
        return g->level;
    }
}

int ecu_ref_shape_at(const ecu_ref_t *g, uint32_t n, assg_real_t *s)
{
    if (g == NULL || s == NULL) {
        return ECU_ERR_NULL;
    }
    if (g->ready != ECU_REF_MAGIC_READY) {
        return ECU_ERR_STATE;
    }
    *s = shape_at(g, n);
    return ECU_OK;
}

static void stream_update(ecu_ref_t *g, const ecu_ref_stream_t *in)
{
    if (in != NULL && in->seq != g->stream_seq) {
        const assg_real_t sp = assg_clamp(in->setpoint_mm, g->lo, g->hi);
        g->stream_seq = in->seq;
        g->level = in->setpoint_mm;
        /* the range of the stream: every set-point of this run */
        g->shape_lo = assg_min(g->shape_lo, sp);
        g->shape_hi = assg_max(g->shape_hi, sp);
        g->env_lo = assg_min(g->env_lo, sp);
        g->env_hi = assg_max(g->env_hi, sp);
        envelope_widen(g); /* a set-point may find the output too fast to stop before it */
        g->stream_have = 1u;
        g->stream_age = 0u;
        g->stream_stale = 0u;
        return;
    }
    if (g->stream_age < UINT32_MAX) {
        g->stream_age++;
    }
    if (g->stream_have && !g->stream_stale && g->stream_age > g->stream_timeout) {
        g->stream_stale = 1u; /* hold the last set-point; counted once per timeout */
        g->stale_events++;
    }
}

static assg_real_t clamp_sym(assg_real_t x, assg_real_t lim)
{
    return assg_clamp(x, ecu_neg(lim), lim);
}

/* v dt, with the remainder of the division carried to the next tick (fixed
 * build), so that a limited motion covers exactly the distance of its speed */
static assg_real_t advance(ecu_ref_t *g, assg_real_t v)
{
#if ASSG_FIXED
    const int64_t num = (int64_t)v * (int64_t)g->period_us + g->rem;
    int64_t q = num / 1000000;
    if (num - q * 1000000 < 0) {
        q--; /* floor */
    }
    g->rem = num - q * 1000000;
    return (assg_real_t)q;
#else
    return v * ((float)g->period_us * 1e-6f);
#endif
}

/* The discrete braking speed of an acceleration a over a distance e >= 0 (Han's switching
 * curve, the (a0 - d) / 2 of fhan): the largest speed v such that decelerating by a dt a
 * tick from v stops within e, v = sqrt(2 a e + (a dt / 2)^2) - a dt / 2; `half` is
 * a dt / 2.  Range: a e <= 1e7 mm^2/s^2 in the accumulator (Q32.32: < 2^31). */
static assg_real_t brake_speed(assg_real_t a, assg_real_t e, assg_real_t half)
{
    assg_sat_t sat = 0;
    assg_acc_t q = assg_acc_mac(ASSG_ACC_ZERO, a, assg_max(e, ASSG_R(0.0)), &sat);
    q = assg_acc_add(q, q, &sat);
    q = assg_acc_mac(q, half, half, &sat);
    return assg_max(ecu_real_sub(assg_acc_sqrt(q, &sat), half), ASSG_R(0.0));
}

/* a_max shapes this tick's feasibility test: always for the level shapes, for the
 * trajectories (sinusoid, trapezoid, stream) only while catching up after a jump */
static int accel_limited(const ecu_ref_t *g)
{
    return (g->a_max > ASSG_R(0.0) && (!follows_trajectory(g) || g->limited)) ? 1 : 0;
}

/* the exact value would also let a level move stop inside the envelope (level shapes
 * only: a trajectory's own speed steps pass, as the paper defines them) */
static int stoppable(const ecu_ref_t *g, assg_real_t vc)
{
    if (follows_trajectory(g) || g->a_max <= ASSG_R(0.0)) {
        return 1;
    }
    if (vc > ASSG_R(0.0)) {
        return (vc <= brake_speed(g->a_wall, ecu_real_sub(g->env_hi, g->r), g->wall_half)) ? 1 : 0;
    }
    return (ecu_neg(vc) <= brake_speed(g->a_wall, ecu_real_sub(g->r, g->env_lo), g->wall_half)) ? 1 : 0;
}

/* statistics of a tick in which the output differs from the shape */
static void note_limited(ecu_ref_t *g, assg_real_t s_shape)
{
    const assg_real_t dist = ecu_real_abs(ecu_real_sub(g->r, s_shape));
    g->limited_ticks++;
    if (g->shape_limited_ticks < UINT32_MAX) {
        g->shape_limited_ticks++;
    }
    g->shape_worst = assg_max(g->shape_worst, dist);
}

/*
 * The limited step: a discrete time-optimal tracker of the moving target s.
 *
 * Han's tracking differentiator fhan (J. Han, "From PID to Active Disturbance Rejection
 * Control", IEEE Trans. Ind. Electron. 56(3), 900-906, 2009, eq. (16)), applied to the
 * error between the output and the shape: e = r - s, de = v - v_s, driven to the origin
 * by the acceleration authority R = a_max - a_s left over by the shape's own peak
 * acceleration a_s (ecu_ref_start), so that the shape's own speed and acceleration are
 * accounted for, not treated as a standing target.  fhan's rule with h0 = dt:
 *   y = e + dt de;  if |y| > R dt^2:  w = -sgn(y) (sqrt(R^2 dt^2 + 8 R |y|) - R dt) / 2
 *                   else:             w = -y / dt
 *   de(k) = de(k-1) + clamp(w - de(k-1), R dt)
 * which joins the origin in finite time without overshoot.  The output's velocity
 * v = v_s + de is then clamped to a_max dt of change and to v_max, and to the braking
 * speeds of the envelope [env_lo, env_hi] (the range of the shape, widened by the
 * start point and the stopping distance at the start), and the position to the envelope:
 * the output never leaves the envelope, by construction.
 */
static assg_real_t track(ecu_ref_t *g, assg_real_t s, assg_real_t vs)
{
    const uint32_t us = g->period_us;
    assg_real_t vn;
    if (g->a_max > ASSG_R(0.0)) {
        const assg_real_t e = ecu_real_sub(g->r, g->s_prev);   /* e(k-1) */
        /* the output integrates the new speed (r(k) = r(k-1) + v(k) dt), so fhan's
         * predicted error y = x1 + h x2 is e(k-1) itself (x1 = e(k-2), x2 = de(k-1)) */
        const assg_real_t y = e;
        const assg_real_t ay = ecu_real_abs(y);
        const assg_real_t d0 = ecu_real_scale(g->r_dt, us, 1000000u); /* R dt^2 */
        const assg_real_t w = (ay > d0) ? ecu_neg(with_sign(y, brake_speed(g->r_acc, ay, g->r_half)))
                                        : ecu_neg(ecu_real_scale(y, 1000000u, us));
        /* fhan clamps the change of de to R dt; here the change of the output's own speed is
         * clamped to a_max dt instead, which is R dt plus what the shape's own acceleration
         * gives in this tick in the direction of w (more than R dt while speeding up;
         * at least R dt while braking along w, which uses R only: no overshoot) */
        vn = ecu_real_add(g->v, clamp_sym(ecu_real_sub(ecu_real_add(vs, w), g->v), g->a_dt));
    } else {
        vn = ecu_real_scale(ecu_real_sub(s, g->r), 1000000u, us); /* a_max off: reach s in one tick */
    }
    if (g->v_max > ASSG_R(0.0)) {
        vn = clamp_sym(vn, g->v_max);
    }
    if (g->a_max > ASSG_R(0.0)) {
        /* the envelope's walls: stop in front of them at a_max (the discrete braking
         * curve; where it asks for more than a_max dt in one tick, a_max wins and the
         * position clamp of ecu_ref_step takes the rest, below a_max dt^2 / 4) */
        vn = assg_min(vn, brake_speed(g->a_wall, ecu_real_sub(g->env_hi, g->r), g->wall_half));
        vn = assg_max(vn, ecu_neg(brake_speed(g->a_wall, ecu_real_sub(g->r, g->env_lo), g->wall_half)));
        vn = ecu_real_add(g->v, clamp_sym(ecu_real_sub(vn, g->v), g->a_dt));
    }
    return vn;
}

int ecu_ref_step(ecu_ref_t *g, const ecu_ref_stream_t *stream, assg_real_t *r)
{
    assg_real_t s, s_shape, vc, vs, d, vn;
    int clamped;
    const uint32_t us = g != NULL ? g->period_us : 0u;
    if (g == NULL || r == NULL) {
        return ECU_ERR_NULL;
    }
    if (g->ready != ECU_REF_MAGIC_READY) {
        return ECU_ERR_STATE;
    }
    g->v_prev = g->v;
    if (g->mode == ECU_REF_STREAM) {
        stream_update(g, stream);
    }
    /* the stroke window: the shape never asks for the end stops (ECU_REF_MARGIN_MM) */
    s_shape = shape_at(g, g->n);
    s = assg_clamp(s_shape, g->lo, g->hi);
    clamped = (s != s_shape) ? 1 : 0;
    if (g->n < UINT32_MAX) {
        g->n++;
    }
    /* reachable within the limits, and the shape's own speed reachable from there
     * in the next tick: take it exactly */
    d = ecu_real_sub(s, g->r);
    vc = ecu_real_scale(d, 1000000u, us);
    vs = ecu_real_scale(ecu_real_sub(s, g->s_prev), 1000000u, us);
    if ((g->v_max <= ASSG_R(0.0) || ecu_real_abs(vc) <= g->v_max) &&
        (!accel_limited(g) || (ecu_real_abs(ecu_real_sub(vc, g->v)) <= g->a_dt &&
                               ecu_real_abs(ecu_real_sub(vc, vs)) <= g->a_dt && stoppable(g, vc)))) {
        g->r = s;
        g->v = vc;
        g->rem = 0;
        g->s_prev = s;
        g->vs_prev = vs;
        g->limited = 0u;
        envelope_tighten(g);
        if (clamped) {
            note_limited(g, s_shape); /* the window changed the shape */
        }
        if (g->mode == ECU_REF_STREAM && g->td_on) {
            td_step(g);
        }
        *r = s;
        return ECU_OK;
    }
    vn = track(g, s, vs);
    g->v = vn;
    g->r = assg_clamp(ecu_real_add(g->r, advance(g, vn)), ecu_real_sub(g->env_lo, g->env_tol),
                      ecu_real_add(g->env_hi, g->env_tol));
    g->s_prev = s;
    g->vs_prev = vs;
    g->limited = 1u;
    envelope_tighten(g);
    note_limited(g, s_shape);
    if (g->mode == ECU_REF_STREAM && g->td_on) {
        td_step(g);
    }
    *r = g->r;
    return ECU_OK;
}

/* the slope span / (ticks dt) of a trapezoid ramp [mm/s], in one rounding where ticks * period_us fits */
static assg_real_t ramp_slope(const ecu_ref_t *g, assg_real_t span, uint32_t ticks)
{
    if ((uint64_t)ticks * g->period_us <= (uint64_t)UINT32_MAX) {
        return ecu_real_scale(span, 1000000u, ticks * g->period_us);
    }
    return ecu_real_scale(ecu_real_scale(span, 1000u, ticks), 1000u, g->period_us);
}

int ecu_ref_derivatives(const ecu_ref_t *g, assg_real_t *rd, assg_real_t *rdd)
{
    if (g == NULL || rd == NULL || rdd == NULL) {
        return ECU_ERR_NULL;
    }
    if (g->ready != ECU_REF_MAGIC_READY) {
        return ECU_ERR_STATE;
    }
    *rd = ASSG_R(0.0);
    *rdd = ASSG_R(0.0);
    if (g->mode == ECU_REF_STREAM) {
        if (!g->td_on) {
            return ECU_ERR_STATE; /* not computed: ecu_ref_use_derivatives */
        }
        *rd = g->td_rd; /* the tracking differentiator of the set-points' staircase */
        *rdd = g->td_rdd;
    } else if (g->limited || !follows_trajectory(g) || g->n == 0u) {
        /* the limited motion's own velocity and its change (r(k) = r(k-1) + v(k) dt) */
        *rd = g->v;
        *rdd = ecu_real_scale(ecu_real_sub(g->v, g->v_prev), 1000000u, g->period_us);
    } else {
        /* the shape followed exactly: its derivatives at the tick of the last output */
        const uint32_t k = g->n - 1u;
        const assg_real_t s = shape_at(g, k);
        if (s < g->lo || s > g->hi) {
            return ECU_OK; /* the stroke window holds the output */
        }
        if (g->mode == ECU_REF_SINE) {
            assg_real_t aw, aww; /* A w, A w^2 */
            const uint32_t turn = (uint32_t)((g->phase + (uint64_t)k * g->phase_inc) >> 16);
            (void)ecu_params_sine_peaks(g->sine_amp, g->sine_freq, &aw, &aww);
            if (g->sine_amp < ASSG_R(0.0)) {
                aw = ecu_neg(aw);
                aww = ecu_neg(aww);
            }
            *rd = ecu_real_mul_q30(aw, ecu_sin_q30(turn + 0x40000000u));   /* A w cos */
            *rdd = ecu_neg(ecu_real_mul_q30(aww, ecu_sin_q30(turn)));       /* -A w^2 sin */
        } else if (g->mode == ECU_REF_IDENT) {
            if (k < g->chirp_ticks) {
                assg_real_t aw, aww, a_sweep;
                const uint32_t turn = (uint32_t)(chirp_phase(g, k) >> 16);
                const int32_t c = ecu_sin_q30(turn + 0x40000000u);
                chirp_peaks(g, k, &aw, &aww, &a_sweep);
                if (g->sine_amp < ASSG_R(0.0)) {
                    aw = ecu_neg(aw);
                    aww = ecu_neg(aww);
                    a_sweep = ecu_neg(a_sweep);
                }
                *rd = ecu_real_mul_q30(aw, c); /* A w(t) cos */
                *rdd = ecu_real_sub(ecu_real_mul_q30(a_sweep, c), ecu_real_mul_q30(aww, ecu_sin_q30(turn)));
            }
        } else {
            uint32_t tau;
            const assg_real_t span = ecu_real_sub(g->trap_high, g->trap_low);
            const int seg = trapezoid_segment(g, k, &tau);
            if (seg == TRAP_RISE) {
                *rd = ramp_slope(g, span, g->trap_rise);
            } else if (seg == TRAP_FALL) {
                *rd = ecu_neg(ramp_slope(g, span, g->trap_fall));
            }
        }
    }
    return ECU_OK;
}
