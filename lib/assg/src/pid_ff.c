/*
 * PID with velocity and acceleration feedforward (pid_ff.h).
 */
#include <stddef.h>
#include "assg/pid_ff.h"
#include "ctl_common.h"

int assg_pid_ff_init(assg_pid_ff_t *s, const assg_pid_ff_cfg_t *cfg)
{
    int st;
    if (s == NULL || cfg == NULL) {
        return ASSG_ERR_NULL;
    }
    s->ff.magic = 0u;
    st = assg_pid_init(&s->pid, &cfg->pid);
    if (st != ASSG_OK) {
        return st;
    }
    st = assg_feedforward_init(&s->ff, &cfg->ff);
    if (st != ASSG_OK) {
        s->pid.magic = 0u;
    }
    return st;
}

int assg_pid_ff_reset(assg_pid_ff_t *s)
{
    int st;
    if (s == NULL) {
        return ASSG_ERR_NULL;
    }
    st = assg_feedforward_reset(&s->ff);
    return (st == ASSG_OK) ? assg_pid_reset(&s->pid) : st;
}

int assg_pid_ff_step(assg_pid_ff_t *s, assg_real_t r, assg_real_t rd, assg_real_t rdd, assg_real_t y,
                     assg_real_t *u, assg_pid_ff_info_t *info)
{
    assg_wide_t ff;
    int st;
    if (s == NULL || u == NULL) {
        if (u != NULL) {
            *u = ASSG_R(0.0);
        }
        return ASSG_ERR_NULL;
    }
    /* everything is checked before anything moves: the feedforward's inputs here (the
     * block has no state), r and y by the PID step before its state changes */
    if (s->pid.magic != ASSG_PID_MAGIC) {
        *u = ASSG_R(0.0);
        return ASSG_ERR_STATE;
    }
    st = assg__feedforward_term(&s->ff, rd, rdd, &ff);
    if (st != ASSG_OK) {
        *u = (st == ASSG_ERR_STATE) ? ASSG_R(0.0) : assg__loop_safe_output(&s->pid.loop);
        return st;
    }
    /* u = PID + k_v r' + k_a r'', one saturation, the limits and the anti-windup on the total */
    st = assg__pid_step_ff(&s->pid, r, y, s->pid.kp, s->pid.ki, s->pid.kd, ff, u,
                           (info != NULL) ? &info->pid : NULL);
    if (st == ASSG_OK && info != NULL) {
        assg_sat_t unused = 0; /* inside the format: the bound of feedforward.h */
        info->u_ff = assg_w_to_real(ff, &unused);
    }
    return st;
}
