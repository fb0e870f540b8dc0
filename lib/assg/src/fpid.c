/*
 * Fuzzy self-tuning PID (fpid.h).
 */
#include <stddef.h>
#include "assg/fpid.h"
#include "assg/fuzzy.h"
#include "assg/fuzzy_rules.h"
#include "ctl_common.h"

#define ASSG_FPID_MAGIC 0x46504901u

int assg_fpid_init(assg_fpid_t *s, const assg_fpid_cfg_t *cfg)
{
    assg_sat_t sat = 0;
    assg_real_t mx[3];
    int st, i, j;
    if (s == NULL || cfg == NULL) {
        return ASSG_ERR_NULL;
    }
    s->magic = 0;
    mx[0] = cfg->dkp_max;
    mx[1] = cfg->dki_max;
    mx[2] = cfg->dkd_max;
    if (!assg__ok(cfg->e_scale) || !assg__ok(cfg->de_scale) || !(cfg->e_scale > ASSG_R(0.0)) ||
        !(cfg->de_scale > ASSG_R(0.0))) {
        return ASSG_ERR_CONFIG;
    }
    for (i = 0; i < 3; i++) {
        if (!assg__ok(mx[i]) || mx[i] < ASSG_R(0.0)) {
            return ASSG_ERR_CONFIG;
        }
    }
    if (assg_fuzzy_rulebase_check(&assg_fuzzy_fpid_kp) != ASSG_OK ||
        assg_fuzzy_rulebase_check(&assg_fuzzy_fpid_ki) != ASSG_OK ||
        assg_fuzzy_rulebase_check(&assg_fuzzy_fpid_kd) != ASSG_OK) {
        return ASSG_ERR_CONFIG;
    }
    st = assg_pid_init(&s->pid, &cfg->pid);
    if (st != ASSG_OK) {
        return st;
    }
    for (i = 0; i < 3; i++) {
        for (j = 0; j < 7; j++) { /* NB..PB = -max .. +max in steps of max/3 */
            s->centres[i][j] = assg_div(assg_mul_int(mx[i], j - 3, &sat), ASSG_R(3.0), &sat);
        }
    }
    s->inv_e_scale = assg_div(ASSG_R(1.0), cfg->e_scale, &sat);
    s->inv_de_scale = assg_div(ASSG_R(1.0), cfg->de_scale, &sat);
    if (sat != 0u) {
        return ASSG_ERR_CONFIG;
    }
#if !ASSG_FIXED
    {
        /* the envelope (docs/controller.md) with the largest gains k0 + dk_max (the fuzzy inputs are clamped) */
        float eb, deb;
        if (assg__pid_envelope(&s->pid.loop, cfg->pid.kp + mx[0], cfg->pid.ki + mx[1], cfg->pid.kd + mx[2],
                               s->pid.i_hi - s->pid.i_lo, &eb, &deb) != ASSG_OK) {
            s->pid.magic = 0u;
            return ASSG_ERR_OVERFLOW;
        }
    }
#endif
    s->magic = ASSG_FPID_MAGIC;
    return ASSG_OK;
}

int assg_fpid_reset(assg_fpid_t *s)
{
    if (s == NULL) {
        return ASSG_ERR_NULL;
    }
    if (s->magic != ASSG_FPID_MAGIC) {
        return ASSG_ERR_STATE;
    }
    return assg_pid_reset(&s->pid);
}

int assg_fpid_step(assg_fpid_t *s, assg_real_t r, assg_real_t y, assg_real_t *u, assg_fpid_info_t *info)
{
    assg_real_t x1, x2, dk[3], k[3];
    assg_sat_t *sat;
    int st, i;
    if (s == NULL || u == NULL) {
        if (u != NULL) {
            *u = ASSG_R(0.0);
        }
        return ASSG_ERR_NULL;
    }
    if (s->magic != ASSG_FPID_MAGIC) {
        *u = ASSG_R(0.0);
        return ASSG_ERR_STATE;
    }
    st = assg__loop_check_input(&s->pid.loop, r, y);
    if (st != ASSG_OK) {
        *u = assg__loop_safe_output(&s->pid.loop);
        return st;
    }
    sat = &s->pid.loop.sat;
    x1 = assg_mul(assg_sub(r, y, sat), s->inv_e_scale, sat);
    x2 = assg_mul(s->pid.loop.de, s->inv_de_scale, sat);
    (void)assg_fuzzy_eval(&assg_fuzzy_fpid_kp, s->centres[0], x1, x2, &dk[0], sat);
    (void)assg_fuzzy_eval(&assg_fuzzy_fpid_ki, s->centres[1], x1, x2, &dk[1], sat);
    (void)assg_fuzzy_eval(&assg_fuzzy_fpid_kd, s->centres[2], x1, x2, &dk[2], sat);
    k[0] = assg_add(s->pid.kp, dk[0], sat);
    k[1] = assg_add(s->pid.ki, dk[1], sat);
    k[2] = assg_add(s->pid.kd, dk[2], sat);
    for (i = 0; i < 3; i++) {
        k[i] = assg_max(k[i], ASSG_R(0.0));
    }
    st = assg__pid_step_gains(&s->pid, r, y, k[0], k[1], k[2], u, (info != NULL) ? &info->pid : NULL);
    if (st == ASSG_OK && info != NULL) {
        info->kp = k[0];
        info->ki = k[1];
        info->kd = k[2];
        info->dkp = dk[0];
        info->dki = dk[1];
        info->dkd = dk[2];
    }
    return st;
}
