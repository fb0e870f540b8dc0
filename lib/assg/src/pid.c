/*
 * Discrete PID (pid.h).  Scaling: all signals assg_real_t; the integrator
 * is an assg_acc_t (Q32.32 in the fixed build) so that ki*e*dt increments far
 * below one Q16.16 LSB still accumulate.
 */
#include <stddef.h>
#include "assg/pid.h"
#include "ctl_common.h"

#if !ASSG_FIXED
int assg__pid_envelope(const assg_loop_t *l, float kp, float ki, float kd, float ilim, float *eb, float *deb)
{
    float rb, yb;
    assg__loop_input_bounds(l, &rb, &yb);
    assg__loop_bounds(l, rb, yb, eb, deb);
    {
        /* e, de (the filter's state); kp e, ki e (the integrator's input), I, kd de: the terms of the sum */
        const float ab[12] = { *eb, 1.0f, *deb, 1.0f, kp, *eb, ki, *eb, ilim, 1.0f, kd, *deb };
        return assg__env_all(ab, 6u);
    }
}
#endif

int assg_pid_init(assg_pid_t *s, const assg_pid_cfg_t *cfg)
{
    int st;
    if (s == NULL || cfg == NULL) {
        return ASSG_ERR_NULL;
    }
    s->magic = 0;
    st = assg__loop_cfg_check(&cfg->loop);
    if (st != ASSG_OK) {
        return st;
    }
    if (!assg__ok(cfg->kp) || !assg__ok(cfg->ki) || !assg__ok(cfg->kd) ||
        !assg__ok(cfg->i_min) || !assg__ok(cfg->i_max)) {
        return ASSG_ERR_CONFIG;
    }
    if (cfg->kp < ASSG_R(0.0) || cfg->ki < ASSG_R(0.0) || cfg->kd < ASSG_R(0.0) ||
        cfg->i_min > ASSG_R(0.0) || cfg->i_max < ASSG_R(0.0)) {
        return ASSG_ERR_CONFIG;
    }
    assg__loop_init(&s->loop, &cfg->loop);
#if !ASSG_FIXED
    {
        float eb, deb;
        if (assg__pid_envelope(&s->loop, cfg->kp, cfg->ki, cfg->kd, cfg->i_max - cfg->i_min, &eb, &deb) != ASSG_OK) {
            return ASSG_ERR_OVERFLOW;
        }
    }
#endif
    s->kp = cfg->kp;
    s->ki = cfg->ki;
    s->kd = cfg->kd;
    s->i_lo = assg_acc_from_real(cfg->i_min);
    s->i_hi = assg_acc_from_real(cfg->i_max);
    s->integ = ASSG_ACC_ZERO;
    s->magic = ASSG_PID_MAGIC;
    return ASSG_OK;
}

int assg_pid_reset(assg_pid_t *s)
{
    if (s == NULL) {
        return ASSG_ERR_NULL;
    }
    if (s->magic != ASSG_PID_MAGIC) {
        return ASSG_ERR_STATE;
    }
    assg__loop_reset(&s->loop);
    s->integ = ASSG_ACC_ZERO;
    return ASSG_OK;
}

int assg_pid_set_gains(assg_pid_t *s, assg_real_t kp, assg_real_t ki, assg_real_t kd)
{
    if (s == NULL) {
        return ASSG_ERR_NULL;
    }
    if (s->magic != ASSG_PID_MAGIC) {
        return ASSG_ERR_STATE;
    }
    if (!assg__ok(kp) || !assg__ok(ki) || !assg__ok(kd) ||
        kp < ASSG_R(0.0) || ki < ASSG_R(0.0) || kd < ASSG_R(0.0)) {
        return ASSG_ERR_ARG;
    }
#if !ASSG_FIXED
    {
        float eb, deb; /* the envelope of init with the new gains */
        if (assg__pid_envelope(&s->loop, kp, ki, kd, s->i_hi - s->i_lo, &eb, &deb) != ASSG_OK) {
            return ASSG_ERR_OVERFLOW;
        }
    }
#endif
    s->kp = kp;
    s->ki = ki;
    s->kd = kd;
    return ASSG_OK;
}

/* The step of pid, fpid and pid_ff, inlined into each (ctl_common.h: ASSG__ALWAYS_INLINE), so that
 * with_ff = 0 compiles the feedforward out of pid and fpid, which then pay nothing for it. */
ASSG__ALWAYS_INLINE int pid_step_core(assg_pid_t *s, assg_real_t r, assg_real_t y, assg_real_t kp, assg_real_t ki,
                            assg_real_t kd, assg_wide_t u_ff, int with_ff, assg_real_t *u, assg_pid_info_t *info)
{
    assg_real_t e, de, p, i, d, u_raw;
    assg_sat_t *sat;
    int st;
    if (s == NULL || u == NULL) {
        if (u != NULL) {
            *u = ASSG_R(0.0);
        }
        return ASSG_ERR_NULL;
    }
    if (s->magic != ASSG_PID_MAGIC) {
        *u = ASSG_R(0.0);
        return ASSG_ERR_STATE;
    }
    st = assg__loop_check_input(&s->loop, r, y);
    if (st != ASSG_OK) {
        *u = assg__loop_safe_output(&s->loop);
        return st;
    }
    sat = &s->loop.sat;
    assg__loop_errors(&s->loop, r, y, &e, &de);
    /* integrator with conditional integration (anti-windup) and clamp */
    if (assg__loop_may_integrate(&s->loop, e)) {
        s->integ = assg__loop_integrate(&s->loop, s->integ, assg_mul(ki, e, sat));
        if (s->integ > s->i_hi) {
            s->integ = s->i_hi;
        } else if (s->integ < s->i_lo) {
            s->integ = s->i_lo;
        }
    }
    /* eq. 16: u_PID = kp e + ki int(e) + kd de/dt */
    /* the terms summed wide and saturated once (scalar.h: assg_wide_t), so that a
     * saturated term cannot reverse the sign of the command */
    {
        assg_sat_t tsat = 0; /* the telemetry copies of the terms: not counted */
        const assg_wide_t pw = assg_w_mul(kp, e);
        const assg_wide_t dw = assg_w_mul(kd, de);
        assg_wide_t sum;
        i = assg_acc_to_real(s->integ, sat);
        sum = assg_w_add(assg_w_add(pw, assg_w_from_real(i)), dw);
        if (with_ff && u_ff != assg_w_from_real(ASSG_R(0.0))) {
            /* pid_ff.h: the feedforward joins the sum before its one saturation (skipped when it is 0,
             * so that the float build's -0 + 0 cannot change the sign of a zero command) */
            sum = assg_w_add(sum, u_ff);
        }
        u_raw = assg_w_to_real(sum, sat);
        p = assg_w_to_real(pw, &tsat);
        d = assg_w_to_real(dw, &tsat);
    }
    *u = assg__loop_output(&s->loop, u_raw);
    if (info != NULL) {
        info->e = e;
        info->de = de;
        info->p = p;
        info->i = i;
        info->d = d;
        info->u_raw = u_raw;
        info->u = *u;
        info->sat_dir = s->loop.sat_dir;
    }
    return ASSG_OK;
}

int assg__pid_step_gains(assg_pid_t *s, assg_real_t r, assg_real_t y, assg_real_t kp,
                         assg_real_t ki, assg_real_t kd, assg_real_t *u, assg_pid_info_t *info)
{
    return pid_step_core(s, r, y, kp, ki, kd, assg_w_from_real(ASSG_R(0.0)), 0, u, info);
}

int assg__pid_step_ff(assg_pid_t *s, assg_real_t r, assg_real_t y, assg_real_t kp, assg_real_t ki,
                      assg_real_t kd, assg_wide_t u_ff, assg_real_t *u, assg_pid_info_t *info)
{
    return pid_step_core(s, r, y, kp, ki, kd, u_ff, 1, u, info);
}

int assg_pid_step(assg_pid_t *s, assg_real_t r, assg_real_t y, assg_real_t *u, assg_pid_info_t *info)
{
    if (s == NULL) {
        if (u != NULL) {
            *u = ASSG_R(0.0);
        }
        return ASSG_ERR_NULL;
    }
    return assg__pid_step_gains(s, r, y, s->kp, s->ki, s->kd, u, info);
}
