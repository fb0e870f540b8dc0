/*
 * The mapping from the controller pages to the library's configurations (ecu_ctl_cfg.h).
 */
#include "ecu_ctl_cfg.h"

#include <string.h>

#include "ecu_num.h"
#include "ecu_param_defaults.h" /* generated from params/ctl_<kind>.ini */

static void loop_cfg(const ecu_p_loop_t *l, uint32_t period_us, assg_loop_cfg_t *c)
{
    c->dt_us = period_us;
    c->u_max = l->u_max_rpm;
    c->u_min = ecu_neg(l->u_max_rpm);
    c->y_min = l->y_min_mm;
    c->y_max = l->y_max_mm;
    c->d_tau = l->d_tau_s;
    c->d_ref_weight = l->d_ref_weight;
}

int ecu_ctl_pid_cfg(const ecu_page_pid_t *pg, uint32_t period_us, assg_pid_cfg_t *cfg)
{
    if (pg == NULL || cfg == NULL) {
        return ECU_ERR_NULL;
    }
    memset(cfg, 0, sizeof *cfg);
    loop_cfg(&pg->loop, period_us, &cfg->loop);
    cfg->kp = pg->kp;
    cfg->ki = pg->ki;
    cfg->kd = pg->kd;
    cfg->i_max = pg->i_max_rpm;
    cfg->i_min = ecu_neg(pg->i_max_rpm);
    return ECU_OK;
}

int ecu_ctl_fpid_cfg(const ecu_page_fpid_t *pg, uint32_t period_us, assg_fpid_cfg_t *cfg)
{
    if (pg == NULL || cfg == NULL) {
        return ECU_ERR_NULL;
    }
    memset(cfg, 0, sizeof *cfg);
    (void)ecu_ctl_pid_cfg(&pg->pid, period_us, &cfg->pid);
    cfg->e_scale = pg->e_scale_mm;
    cfg->de_scale = pg->de_scale_mm_s;
    cfg->dkp_max = pg->dkp_max;
    cfg->dki_max = pg->dki_max;
    cfg->dkd_max = pg->dkd_max;
    return ECU_OK;
}

int ecu_ctl_smcpid_cfg(const ecu_page_smcpid_t *pg, uint32_t period_us, assg_smcpid_cfg_t *cfg)
{
    if (pg == NULL || cfg == NULL) {
        return ECU_ERR_NULL;
    }
    memset(cfg, 0, sizeof *cfg);
    loop_cfg(&pg->loop, period_us, &cfg->loop);
    cfg->kp = pg->kp;
    cfg->ki = pg->ki;
    cfg->kd = pg->kd;
    cfg->c1 = pg->c1;
    cfg->c0 = pg->c0;
    cfg->k_max = pg->k_max_rpm;
    cfg->beta = pg->beta;
    cfg->integ_limit = pg->integ_limit;
    return ECU_OK;
}

int ecu_ctl_assg_cfg(const ecu_page_assg_t *pg, uint32_t period_us, assg_ctrl_cfg_t *cfg)
{
    if (pg == NULL || cfg == NULL) {
        return ECU_ERR_NULL;
    }
    memset(cfg, 0, sizeof *cfg);
    (void)ecu_ctl_smcpid_cfg(&pg->smc, period_us, &cfg->aspid.smc);
    cfg->aspid.eta_p = pg->eta_p;
    cfg->aspid.eta_i = pg->eta_i;
    cfg->aspid.eta_d = pg->eta_d;
    cfg->aspid.kp_min = pg->kp_min;
    cfg->aspid.kp_max = pg->kp_max;
    cfg->aspid.ki_min = pg->ki_min;
    cfg->aspid.ki_max = pg->ki_max;
    cfg->aspid.kd_min = pg->kd_min;
    cfg->aspid.kd_max = pg->kd_max;
    cfg->aspid.s_dead = pg->s_dead;
    cfg->aspid.leak = pg->leak;
    cfg->aspid.law = (uint8_t)pg->law; /* the page's range is [0, 1] */
    cfg->aspid.sigma_p = pg->sigma_p;
    cfg->aspid.sigma_i = pg->sigma_i;
    cfg->aspid.sigma_d = pg->sigma_d;
    cfg->sgp.gm1.n = (uint8_t)pg->gm1_n;
    cfg->sgp.gm1.shift = ASSG_GM11_SHIFT_TO_LEVEL;
    cfg->sgp.gm1.level = pg->gm1_level_mm;
    cfg->sgp.gm2.n = (uint8_t)pg->gm2_n;
    cfg->sgp.gm2.shift = ASSG_GM11_SHIFT_TO_LEVEL;
    cfg->sgp.gm2.level = pg->gm2_level_mm;
    cfg->sgp.dt_us = period_us;
    cfg->sgp.delta_min = pg->delta_min;
    cfg->sgp.delta_max = pg->delta_max;
    cfg->sgp.delta_init = pg->delta_init;
    cfg->sgp.gamma_c[0] = pg->gamma_es;
    cfg->sgp.gamma_c[1] = pg->gamma_s;
    cfg->sgp.gamma_c[2] = pg->gamma_m;
    cfg->sgp.gamma_c[3] = pg->gamma_l;
    cfg->sgp.e_scale = pg->e_scale_mm;
    cfg->sgp.de_scale = pg->de_scale_mm_s;
    cfg->sgp.r_scale = pg->r_scale_mm;
    cfg->sgp.dr_scale = pg->dr_scale_mm_s;
    cfg->sgp.de_tau = pg->de_tau_s;
    cfg->sgp.k_sg = pg->k_sg;
    cfg->sgp.comp_limit = pg->comp_limit_rpm;
    cfg->sgp.preview = pg->preview;
    /* not a CAN parameter: the tuned value of params/ctl_assg.ini at build time (1 would be the paper's
     * predictor at full weight) */
    cfg->sgp.pred_weight = ASSG_R(ECU_DEF_ASSG_SGP_PRED_WEIGHT);
    return ECU_OK;
}

static void ff_cfg(const ecu_p_ff_t *f, assg_feedforward_cfg_t *c)
{
    c->k_v = f->k_v_rpm_per_mm_s;
    c->k_a = f->k_a_rpm_per_mm_s2;
    c->rd_max = f->rd_max_mm_s;
    c->rdd_max = f->rdd_max_mm_s2;
}

int ecu_ctl_pid_ff_cfg(const ecu_page_pid_ff_t *pg, uint32_t period_us, assg_pid_ff_cfg_t *cfg)
{
    if (pg == NULL || cfg == NULL) {
        return ECU_ERR_NULL;
    }
    memset(cfg, 0, sizeof *cfg);
    (void)ecu_ctl_pid_cfg(&pg->pid, period_us, &cfg->pid);
    ff_cfg(&pg->ff, &cfg->ff);
    return ECU_OK;
}

int ecu_ctl_assg_ff_cfg(const ecu_page_assg_ff_t *pg, uint32_t period_us, assg_ff_cfg_t *cfg)
{
    if (pg == NULL || cfg == NULL) {
        return ECU_ERR_NULL;
    }
    memset(cfg, 0, sizeof *cfg);
    (void)ecu_ctl_assg_cfg(&pg->assg, period_us, &cfg->assg);
    ff_cfg(&pg->ff, &cfg->ff);
    return ECU_OK;
}

int ecu_ctl_adrc_cfg(const ecu_page_adrc_t *pg, uint32_t period_us, assg_adrc_cfg_t *cfg)
{
    if (pg == NULL || cfg == NULL) {
        return ECU_ERR_NULL;
    }
    memset(cfg, 0, sizeof *cfg);
    loop_cfg(&pg->loop, period_us, &cfg->loop);
    cfg->loop.d_tau = ASSG_R(0.0);
    cfg->loop.d_ref_weight = ASSG_R(1.0);
    cfg->omega_c = pg->omega_c_rad_s;
    cfg->omega_o = pg->omega_o_rad_s;
    cfg->b0 = pg->b0_mm_s2_per_rpm;
    cfg->rd_max = pg->rd_max_mm_s;
    cfg->rdd_max = pg->rdd_max_mm_s2;
    return ECU_OK;
}

int ecu_ctl_smithpid_cfg(const ecu_page_smithpid_t *pg, uint32_t period_us, assg_smithpid_cfg_t *cfg)
{
    if (pg == NULL || cfg == NULL) {
        return ECU_ERR_NULL;
    }
    memset(cfg, 0, sizeof *cfg);
    (void)ecu_ctl_pid_cfg(&pg->pid, period_us, &cfg->pid);
    cfg->kv = pg->kv_mm_s_per_rpm;
    cfg->tau_m = pg->tau_m_s;
    cfg->t_f = pg->t_f_s;
    cfg->delay = pg->delay_periods;
    return ECU_OK;
}
