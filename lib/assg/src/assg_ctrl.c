/*
 * The ASSG controller (assg_ctrl.h).
 */
#include <stddef.h>
#include "assg/assg_ctrl.h"
#include "ctl_common.h"

/* initialised iff both parts are (assg_ctrl_init invalidates both first) */
static int ctrl_ok(const assg_ctrl_t *s)
{
    return s->aspid.magic == ASSG_ASPID_MAGIC && s->sgp.magic == ASSG_SGP_MAGIC;
}

int assg_ctrl_init(assg_ctrl_t *s, const assg_ctrl_cfg_t *cfg)
{
    int st;
    if (s == NULL || cfg == NULL) {
        return ASSG_ERR_NULL;
    }
    s->aspid.magic = 0u;
    s->sgp.magic = 0u;
    if (cfg->sgp.dt_us != cfg->aspid.smc.loop.dt_us) {
        return ASSG_ERR_CONFIG;
    }
    st = assg_aspid_init(&s->aspid, &cfg->aspid);
    if (st != ASSG_OK) {
        return st;
    }
    st = assg_sgp_init(&s->sgp, &cfg->sgp);
    if (st != ASSG_OK) {
        return st;
    }
#if !ASSG_FIXED
    {
        /* the envelope of the whole step (docs/controller.md): the ASPID sees |rhat| <= rb + 64 preview rb
         * (sgp.h, step 6), |yhat| <= rb (the extended range, the forecast clamp), |du| <= comp_limit */
        float rb, yb;
        assg__loop_input_bounds(&s->aspid.smc.loop, &rb, &yb);
        if (assg__sgp_envelope(&s->sgp, rb, yb) != ASSG_OK ||
            assg__aspid_envelope(&s->aspid, rb + assg__env_mul(s->sgp.preview * (float)ASSG_GM11_DELTA_MAX, 2.0f * rb),
                                 rb, s->sgp.comp_limit) != ASSG_OK) {
            s->aspid.magic = 0u;
            s->sgp.magic = 0u;
            return ASSG_ERR_OVERFLOW;
        }
    }
#endif
    return ASSG_OK;
}

int assg_ctrl_reset(assg_ctrl_t *s)
{
    int st;
    if (s == NULL) {
        return ASSG_ERR_NULL;
    }
    if (!ctrl_ok(s)) {
        return ASSG_ERR_STATE;
    }
    st = assg_aspid_reset(&s->aspid);
    if (st == ASSG_OK) {
        st = assg_sgp_reset(&s->sgp);
    }
    return st;
}

/* The step of assg and assg_ff, inlined into each (ctl_common.h: ASSG__ALWAYS_INLINE), so that
 * with_ff = 0 compiles the feedforward out of assg. */
ASSG__ALWAYS_INLINE int ctrl_step_core(assg_ctrl_t *s, assg_real_t r, assg_real_t y, assg_wide_t u_ff, int with_ff,
                             assg_real_t *u, assg_ctrl_info_t *info)
{
    assg_real_t y_hat, r_hat, du, lo, hi;
    int st;
    if (s == NULL || u == NULL) {
        if (u != NULL) {
            *u = ASSG_R(0.0);
        }
        return ASSG_ERR_NULL;
    }
    if (!ctrl_ok(s)) {
        *u = ASSG_R(0.0);
        return ASSG_ERR_STATE;
    }
    st = assg__loop_check_input(&s->aspid.smc.loop, r, y);
    if (st != ASSG_OK) {
        *u = assg__loop_safe_output(&s->aspid.smc.loop);
        return st;
    }
    /* validated: from here on nothing can fail.  The SGP's forecasts are clamped to the
     * extended range of the loop, which also holds the reference (assg__loop_check_input) */
    assg__loop_ext_range(&s->aspid.smc.loop, &lo, &hi);
    assg__sgp_step_in(&s->sgp, r, y, lo, hi, &y_hat, &r_hat, &du, (info != NULL) ? &info->sgp : NULL);
    if (with_ff && u_ff != assg_w_from_real(ASSG_R(0.0))) {
        /* assg_ff.h: the feedforward joins du, summed wide and saturated once (its bound keeps
         * du + u_ff inside the format); skipped when 0, so that -0 + 0 cannot change a bit */
        du = assg_w_to_real(assg_w_add(assg_w_from_real(du), u_ff), &s->aspid.smc.loop.sat);
    }
    /* eq. 41: the SGP compensation adds to the ASPID command before the limits */
    return assg__aspid_step_ex(&s->aspid, r_hat, y_hat, du, 0, u, (info != NULL) ? &info->aspid : NULL);
}

int assg_ctrl_step(assg_ctrl_t *s, assg_real_t r, assg_real_t y, assg_real_t *u, assg_ctrl_info_t *info)
{
    return ctrl_step_core(s, r, y, assg_w_from_real(ASSG_R(0.0)), 0, u, info);
}

int assg__ctrl_step_ff(assg_ctrl_t *s, assg_real_t r, assg_real_t y, assg_wide_t u_ff, assg_real_t *u,
                       assg_ctrl_info_t *info)
{
    return ctrl_step_core(s, r, y, u_ff, 1, u, info);
}

int assg_ctrl_saturations(const assg_ctrl_t *s, assg_sat_t *count)
{
    if (s == NULL || count == NULL) {
        return ASSG_ERR_NULL;
    }
    if (!ctrl_ok(s)) {
        return ASSG_ERR_STATE;
    }
    *count = s->aspid.smc.loop.sat + s->sgp.sat + s->sgp.gm1.sat + s->sgp.gm2.sat;
    return ASSG_OK;
}
