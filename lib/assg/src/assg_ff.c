/*
 * ASSG with velocity and acceleration feedforward (assg_ff.h).
 */
#include <stddef.h>
#include "assg/assg_ff.h"
#include "ctl_common.h"

static int parts_ok(const assg_ff_t *s)
{
    return s->assg.aspid.magic == ASSG_ASPID_MAGIC && s->assg.sgp.magic == ASSG_SGP_MAGIC;
}

int assg_ff_init(assg_ff_t *s, const assg_ff_cfg_t *cfg)
{
    int st;
    if (s == NULL || cfg == NULL) {
        return ASSG_ERR_NULL;
    }
    s->ff.magic = 0u;
    s->assg.aspid.magic = 0u;
    s->assg.sgp.magic = 0u;
    /* |du| < ASSG_FF_U_MAX and |u_ff| <= ASSG_FF_U_MAX: du + u_ff is inside Q16.16 (and, float build,
     * far inside the envelope the ASSG's init checked with |u_add| <= comp_limit) */
    if (!assg__ok(cfg->assg.sgp.comp_limit) || !(cfg->assg.sgp.comp_limit < ASSG_R(ASSG_FF_U_MAX))) {
        return ASSG_ERR_CONFIG;
    }
    st = assg_ctrl_init(&s->assg, &cfg->assg);
    if (st != ASSG_OK) {
        return st;
    }
    st = assg_feedforward_init(&s->ff, &cfg->ff);
    if (st != ASSG_OK) {
        s->assg.aspid.magic = 0u;
        s->assg.sgp.magic = 0u;
    }
    return st;
}

int assg_ff_reset(assg_ff_t *s)
{
    int st;
    if (s == NULL) {
        return ASSG_ERR_NULL;
    }
    st = assg_feedforward_reset(&s->ff);
    return (st == ASSG_OK) ? assg_ctrl_reset(&s->assg) : st;
}

int assg_ff_step(assg_ff_t *s, assg_real_t r, assg_real_t rd, assg_real_t rdd, assg_real_t y, assg_real_t *u,
                 assg_ff_info_t *info)
{
    assg_wide_t ff;
    int st;
    if (s == NULL || u == NULL) {
        if (u != NULL) {
            *u = ASSG_R(0.0);
        }
        return ASSG_ERR_NULL;
    }
    if (!parts_ok(s)) {
        *u = ASSG_R(0.0);
        return ASSG_ERR_STATE;
    }
    /* the feedforward's inputs first (the block has no state), then r and y by the ASSG step,
     * before anything moves */
    st = assg__feedforward_term(&s->ff, rd, rdd, &ff);
    if (st != ASSG_OK) {
        *u = (st == ASSG_ERR_STATE) ? ASSG_R(0.0) : assg__loop_safe_output(&s->assg.aspid.smc.loop);
        return st;
    }
    st = assg__ctrl_step_ff(&s->assg, r, y, ff, u, (info != NULL) ? &info->assg : NULL);
    if (st == ASSG_OK && info != NULL) {
        assg_sat_t unused = 0; /* inside the format: the bound of feedforward.h */
        info->u_ff = assg_w_to_real(ff, &unused);
    }
    return st;
}

int assg_ff_saturations(const assg_ff_t *s, assg_sat_t *count)
{
    if (s == NULL || count == NULL) {
        return ASSG_ERR_NULL;
    }
    if (!assg__feedforward_ready(&s->ff)) {
        return ASSG_ERR_STATE;
    }
    return assg_ctrl_saturations(&s->assg, count);
}
