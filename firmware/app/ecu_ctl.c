/*
 * The selected controller (ecu_ctl.h).
 */
#include "ecu_ctl.h"

#include "ecu_num.h"

int ecu_ctl_check(void *work, uint32_t kind, const ecu_params_t *p)
{
    return ecu_ctl_init((ecu_ctl_t *)work, kind, p); /* checks work == NULL */
}

int ecu_ctl_init(ecu_ctl_t *c, uint32_t kind, const ecu_params_t *p)
{
    int st;
    if (c == NULL || p == NULL) {
        return ECU_ERR_NULL;
    }
    c->ready = 0u;
    switch (kind) {
    case ECU_CTL_PID: {
        assg_pid_cfg_t cfg;
        (void)ecu_ctl_pid_cfg(&p->pid, p->task.period_us, &cfg);
        st = assg_pid_init(&c->u.pid, &cfg);
        break;
    }
    case ECU_CTL_FPID: {
        assg_fpid_cfg_t cfg;
        (void)ecu_ctl_fpid_cfg(&p->fpid, p->task.period_us, &cfg);
        st = assg_fpid_init(&c->u.fpid, &cfg);
        break;
    }
    case ECU_CTL_SMCPID: {
        assg_smcpid_cfg_t cfg;
        (void)ecu_ctl_smcpid_cfg(&p->smcpid, p->task.period_us, &cfg);
        st = assg_smcpid_init(&c->u.smc, &cfg);
        break;
    }
    case ECU_CTL_ASSG: {
        assg_ctrl_cfg_t cfg;
        (void)ecu_ctl_assg_cfg(&p->assg, p->task.period_us, &cfg);
        st = assg_ctrl_init(&c->u.assg, &cfg);
        break;
    }
    case ECU_CTL_PID_FF: {
        assg_pid_ff_cfg_t cfg;
        (void)ecu_ctl_pid_ff_cfg(&p->pid_ff, p->task.period_us, &cfg);
        st = assg_pid_ff_init(&c->u.pid_ff, &cfg);
        break;
    }
    case ECU_CTL_ASSG_FF: {
        assg_ff_cfg_t cfg;
        (void)ecu_ctl_assg_ff_cfg(&p->assg_ff, p->task.period_us, &cfg);
        st = assg_ff_init(&c->u.assg_ff, &cfg);
        break;
    }
    case ECU_CTL_ADRC: {
        assg_adrc_cfg_t cfg;
        (void)ecu_ctl_adrc_cfg(&p->adrc, p->task.period_us, &cfg);
        st = assg_adrc_init(&c->u.adrc, &cfg);
        break;
    }
    case ECU_CTL_SMITHPID: {
        assg_smithpid_cfg_t cfg;
        (void)ecu_ctl_smithpid_cfg(&p->smithpid, p->task.period_us, &cfg);
        st = assg_smithpid_init(&c->u.smith, &cfg);
        break;
    }
    default:
        return ECU_ERR_ARG;
    }
    if (st != ASSG_OK) {
        return ECU_ERR_REJECTED;
    }
    c->kind = kind;
    c->ready = 1u;
    return ECU_OK;
}

int ecu_ctl_reset(ecu_ctl_t *c)
{
    int st;
    if (c == NULL) {
        return ECU_ERR_NULL;
    }
    if (c->ready != 1u) {
        return ECU_ERR_STATE;
    }
    switch (c->kind) {
    case ECU_CTL_PID:
        st = assg_pid_reset(&c->u.pid);
        break;
    case ECU_CTL_FPID:
        st = assg_fpid_reset(&c->u.fpid);
        break;
    case ECU_CTL_SMCPID:
        st = assg_smcpid_reset(&c->u.smc);
        break;
    case ECU_CTL_ASSG:
        st = assg_ctrl_reset(&c->u.assg);
        break;
    case ECU_CTL_PID_FF:
        st = assg_pid_ff_reset(&c->u.pid_ff);
        break;
    case ECU_CTL_ASSG_FF:
        st = assg_ff_reset(&c->u.assg_ff);
        break;
    case ECU_CTL_ADRC:
        st = assg_adrc_reset(&c->u.adrc);
        break;
    default:
        st = assg_smithpid_reset(&c->u.smith);
        break;
    }
    return (st == ASSG_OK) ? ECU_OK : ECU_CTL_LIB_ERR(st);
}

int ecu_ctl_uses_derivatives(uint32_t kind)
{
    return (kind == ECU_CTL_PID_FF || kind == ECU_CTL_ASSG_FF || kind == ECU_CTL_ADRC) ? 1 : 0;
}

/* x saturated to [-m, m] (m >= 0, the bound the library's init accepted); a value that is not a
 * number is left as it is, for the library to refuse */
static assg_real_t bound(assg_real_t x, assg_real_t m)
{
    return assg_is_finite(x) ? assg_clamp(x, ecu_neg(m), m) : x;
}

/* r', r'' saturated to the bounds of the running controller's cfg (rd_max, rdd_max): the
 * generator's derivatives exceed them only where the reference has no finite acceleration (a
 * raw step, ref.a_max_mm_s2 = 0) or the limits are set above them; the library would refuse
 * the step there (ASSG_ERR_RANGE) and the ECU fault (ecu_ctl.h) */
static void bound_derivatives(const ecu_ctl_t *c, assg_real_t *rd, assg_real_t *rdd)
{
    switch (c->kind) {
    case ECU_CTL_PID_FF:
        *rd = bound(*rd, c->u.pid_ff.ff.rd_max);
        *rdd = bound(*rdd, c->u.pid_ff.ff.rdd_max);
        break;
    case ECU_CTL_ASSG_FF:
        *rd = bound(*rd, c->u.assg_ff.ff.rd_max);
        *rdd = bound(*rdd, c->u.assg_ff.ff.rdd_max);
        break;
    case ECU_CTL_ADRC:
        *rd = bound(*rd, c->u.adrc.rd_max);
        *rdd = bound(*rdd, c->u.adrc.rdd_max);
        break;
    default:
        break; /* the others do not read them */
    }
}

int ecu_ctl_step(ecu_ctl_t *c, assg_real_t r, assg_real_t rd, assg_real_t rdd, assg_real_t y, assg_real_t *u)
{
    return ecu_ctl_step_info(c, r, rd, rdd, y, u, NULL);
}

/* the step without internals */
static int step_plain(ecu_ctl_t *c, assg_real_t r, assg_real_t rd, assg_real_t rdd, assg_real_t y, assg_real_t *u)
{
    switch (c->kind) {
    case ECU_CTL_PID:
        return assg_pid_step(&c->u.pid, r, y, u, NULL);
    case ECU_CTL_FPID:
        return assg_fpid_step(&c->u.fpid, r, y, u, NULL);
    case ECU_CTL_SMCPID:
        return assg_smcpid_step(&c->u.smc, r, y, u, NULL);
    case ECU_CTL_ASSG:
        return assg_ctrl_step(&c->u.assg, r, y, u, NULL);
    case ECU_CTL_PID_FF:
        return assg_pid_ff_step(&c->u.pid_ff, r, rd, rdd, y, u, NULL);
    case ECU_CTL_ASSG_FF:
        return assg_ff_step(&c->u.assg_ff, r, rd, rdd, y, u, NULL);
    case ECU_CTL_ADRC:
        return assg_adrc_step(&c->u.adrc, r, rd, rdd, y, u, NULL);
    default:
        return assg_smithpid_step(&c->u.smith, r, y, u, NULL);
    }
}

int ecu_ctl_step_info(ecu_ctl_t *c, assg_real_t r, assg_real_t rd, assg_real_t rdd, assg_real_t y, assg_real_t *u,
                      ecu_ctl_info_t *info)
{
    int st;
    if (c == NULL || u == NULL) {
        return ECU_ERR_NULL;
    }
    if (c->ready != 1u) {
        *u = ASSG_R(0.0);
        return ECU_ERR_STATE;
    }
    bound_derivatives(c, &rd, &rdd);
    if (info == NULL) {
        st = step_plain(c, r, rd, rdd, y, u);
        return (st == ASSG_OK) ? ECU_OK : ECU_CTL_LIB_ERR(st);
    }
    info->s = ASSG_R(0.0);
    info->delta = ASSG_R(0.0);
    info->y_hat = y;
    switch (c->kind) {
    case ECU_CTL_PID: {
        assg_pid_info_t in;
        st = assg_pid_step(&c->u.pid, r, y, u, &in);
        info->kp = c->u.pid.kp; /* fixed gains: the instance holds them */
        info->ki = c->u.pid.ki;
        info->kd = c->u.pid.kd;
        break;
    }
    case ECU_CTL_FPID: {
        assg_fpid_info_t in;
        st = assg_fpid_step(&c->u.fpid, r, y, u, &in);
        info->kp = in.kp;
        info->ki = in.ki;
        info->kd = in.kd;
        break;
    }
    case ECU_CTL_SMCPID: {
        assg_smcpid_info_t in;
        st = assg_smcpid_step(&c->u.smc, r, y, u, &in);
        info->kp = in.kp;
        info->ki = in.ki;
        info->kd = in.kd;
        info->s = in.s;
        break;
    }
    case ECU_CTL_ASSG: {
        assg_ctrl_info_t in;
        st = assg_ctrl_step(&c->u.assg, r, y, u, &in);
        info->kp = in.aspid.smc.kp;
        info->ki = in.aspid.smc.ki;
        info->kd = in.aspid.smc.kd;
        info->s = in.aspid.smc.s;
        info->delta = in.sgp.delta;
        info->y_hat = in.sgp.y_hat;
        break;
    }
    case ECU_CTL_PID_FF: {
        assg_pid_ff_info_t in;
        st = assg_pid_ff_step(&c->u.pid_ff, r, rd, rdd, y, u, &in);
        info->kp = c->u.pid_ff.pid.kp;
        info->ki = c->u.pid_ff.pid.ki;
        info->kd = c->u.pid_ff.pid.kd;
        info->delta = in.u_ff; /* the feedforward term k_v r' + k_a r'' [rpm] */
        break;
    }
    case ECU_CTL_ASSG_FF: {
        assg_ff_info_t in;
        st = assg_ff_step(&c->u.assg_ff, r, rd, rdd, y, u, &in);
        info->kp = in.assg.aspid.smc.kp;
        info->ki = in.assg.aspid.smc.ki;
        info->kd = in.assg.aspid.smc.kd;
        info->s = in.assg.aspid.smc.s;
        info->delta = in.assg.sgp.delta;
        info->y_hat = in.assg.sgp.y_hat;
        break;
    }
    case ECU_CTL_ADRC: {
        assg_adrc_info_t in;
        st = assg_adrc_step(&c->u.adrc, r, rd, rdd, y, u, &in);
        /* the law's gains on the observer's errors, omega_c^2 / b0 and 2 omega_c / b0 (no integral:
         * the disturbance estimate does its work) */
        info->kp = c->u.adrc.kp_b;
        info->ki = ASSG_R(0.0);
        info->kd = c->u.adrc.kd_b;
        info->delta = in.w;  /* the estimated total disturbance as a command, z3 / b0 [rpm] */
        info->y_hat = in.z1; /* the observer's position estimate */
        break;
    }
    default: {
        assg_smithpid_info_t in;
        st = assg_smithpid_step(&c->u.smith, r, y, u, &in);
        info->kp = c->u.smith.pid.kp;
        info->ki = c->u.smith.pid.ki;
        info->kd = c->u.smith.pid.kd;
        {
            assg_sat_t sat = 0; /* d <= ASSG_SMITHPID_DELAY_MAX: exact */
            info->delta = assg_from_int((int32_t)c->u.smith.d, &sat); /* the prediction horizon: the delay [periods] */
        }
        info->y_hat = in.y_p; /* the predicted output the PID saw */
        break;
    }
    }
    return (st == ASSG_OK) ? ECU_OK : ECU_CTL_LIB_ERR(st);
}

int ecu_ctl_saturations(const ecu_ctl_t *c, assg_sat_t *n)
{
    if (c == NULL || n == NULL) {
        return ECU_ERR_NULL;
    }
    if (c->ready != 1u) {
        return ECU_ERR_STATE;
    }
    switch (c->kind) {
    case ECU_CTL_PID:
        *n = c->u.pid.loop.sat;
        break;
    case ECU_CTL_FPID:
        *n = c->u.fpid.pid.loop.sat;
        break;
    case ECU_CTL_SMCPID:
        *n = c->u.smc.loop.sat;
        break;
    case ECU_CTL_ASSG:
        return (assg_ctrl_saturations(&c->u.assg, n) == ASSG_OK) ? ECU_OK : ECU_ERR_STATE;
    case ECU_CTL_PID_FF:
        *n = c->u.pid_ff.pid.loop.sat;
        break;
    case ECU_CTL_ASSG_FF:
        return (assg_ff_saturations(&c->u.assg_ff, n) == ASSG_OK) ? ECU_OK : ECU_ERR_STATE;
    case ECU_CTL_ADRC:
        *n = c->u.adrc.loop.sat;
        break;
    default:
        *n = c->u.smith.pid.loop.sat;
        break;
    }
    return ECU_OK;
}
