/*
 * Reference generator (ecu_ref.h).
 */
#include "ecu_ref.h"

#include <stddef.h>
#include <string.h>

#include "ecu_num.h"

#define ECU_REF_MAGIC_READY 1u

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

static assg_real_t trapezoid_at(const ecu_ref_t *g, uint32_t n)
{
    uint32_t tau;
    const assg_real_t span = ecu_real_sub(g->trap_high, g->trap_low);
    if (n < g->trap_start || g->trap_cycle == 0u) {
        return g->trap_low;
    }
    tau = (n - g->trap_start) % g->trap_cycle;
    if (tau < g->trap_rise) {
        return ecu_real_add(g->trap_low, ecu_real_scale(span, tau, g->trap_rise));
    }
    tau -= g->trap_rise;
    if (tau < g->trap_hold_high) {
        return g->trap_high;
    }
    tau -= g->trap_hold_high;
    if (tau < g->trap_fall) {
        return ecu_real_sub(g->trap_high, ecu_real_scale(span, tau, g->trap_fall));
    }
    return g->trap_low;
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
    g->ready = ECU_REF_MAGIC_READY;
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
    g->s_prev_valid = 0u;
    g->v = ASSG_R(0.0);
    g->limited = 0u;
    return ECU_OK;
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
    g->s_prev_valid = 0u;
    g->v_max = cfg->v_max_mm_s;
    g->a_max = cfg->a_max_mm_s2;
    g->a_dt = ecu_real_scale(cfg->a_max_mm_s2, g->period_us, 1000000u);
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
        break;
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
        /* the latest set-point, if any arrived, else hold until the first one */
        g->stream_seq = (stream != NULL) ? stream->seq : 0u;
        g->stream_have = (stream != NULL && stream->seq != 0u) ? 1u : 0u;
        g->level = g->stream_have ? stream->setpoint_mm : g->r;
        g->stream_age = 0u;
        g->stream_stale = 0u;
        g->stream_timeout = ecu_ms_to_ticks(cfg->stream_timeout_ms, g->period_us);
        break;
    case ECU_REF_HOLD:
    default:
        g->level = (level != NULL) ? *level : g->r;
        break;
    }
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
        g->stream_seq = in->seq;
        g->level = in->setpoint_mm;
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

/* sign(x) * mag */
static assg_real_t with_sign(assg_real_t x, assg_real_t mag)
{
    return (x < ASSG_R(0.0)) ? ecu_neg(mag) : mag;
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

/* a_max shapes this tick's feasibility test: always for the level shapes, for the
 * trajectories (sinusoid, trapezoid, stream) only while catching up after a jump */
static int accel_limited(const ecu_ref_t *g)
{
    const int trajectory =
        (g->mode == ECU_REF_SINE || g->mode == ECU_REF_TRAPEZOID || g->mode == ECU_REF_STREAM);
    return (g->a_max > ASSG_R(0.0) && (!trajectory || g->limited)) ? 1 : 0;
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
    vs = g->s_prev_valid ? ecu_real_scale(ecu_real_sub(s, g->s_prev), 1000000u, us) : vc;
    if ((g->v_max <= ASSG_R(0.0) || ecu_real_abs(vc) <= g->v_max) &&
        (!accel_limited(g) || (ecu_real_abs(ecu_real_sub(vc, g->v)) <= g->a_dt &&
                               ecu_real_abs(ecu_real_sub(vc, vs)) <= g->a_dt))) {
        g->r = s;
        g->v = vc;
        g->rem = 0;
        g->s_prev = s;
        g->s_prev_valid = 1u;
        g->limited = 0u;
        if (clamped) {
            g->limited_ticks++; /* the window changed the shape */
        }
        *r = s;
        return ECU_OK;
    }
    /* limited: braking law towards s */
    if (!g->s_prev_valid) {
        vs = ASSG_R(0.0);
    }
    if (g->a_max > ASSG_R(0.0)) {
        /* e0: the gap left if the output moved at the shape's speed this tick
         * (= the previous tracking error); the braking law of a_max on it,
         * linear (closing it in one tick) where that is the smaller speed */
        assg_sat_t sat = 0;
        const assg_real_t e0 = g->s_prev_valid ? ecu_real_sub(g->s_prev, g->r) : d;
        const assg_real_t ae = ecu_real_abs(e0);
        const assg_real_t half = assg_half(g->a_dt);
        const assg_real_t lin = ecu_real_scale(ae, 1000000u, us);
        assg_acc_t q = assg_acc_mac(ASSG_ACC_ZERO, g->a_max, ae, &sat);
        assg_real_t brake;
        q = assg_acc_add(q, q, &sat);
        q = assg_acc_mac(q, half, half, &sat);
        brake = ecu_real_sub(assg_acc_sqrt(q, &sat), half);
        vn = ecu_real_add(vs, with_sign(e0, assg_min(brake, lin)));
        vn = ecu_real_add(g->v, clamp_sym(ecu_real_sub(vn, g->v), g->a_dt));
    } else {
        vn = vc; /* a_max off: reach s in one tick if v_max allows */
    }
    if (g->v_max > ASSG_R(0.0)) {
        vn = clamp_sym(vn, g->v_max);
    }
    g->v = vn;
    g->r = ecu_real_add(g->r, advance(g, vn));
    g->s_prev = s;
    g->s_prev_valid = 1u;
    g->limited = 1u;
    g->limited_ticks++;
    *r = g->r;
    return ECU_OK;
}
