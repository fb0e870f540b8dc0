/* The shared ASSG test configuration (assg_test_cfg.h). */
#include <string.h>
#include "assg_test_cfg.h"

assg_sgp_cfg_t assg_test_sgp_cfg(void)
{
    assg_sgp_cfg_t c;
    memset(&c, 0, sizeof c);
    c.gm1.n = 8u;
    c.gm1.shift = ASSG_GM11_SHIFT_TO_LEVEL;
    c.gm1.level = ASSG_R(100.0);
    c.gm2.n = 6u;
    c.gm2.shift = ASSG_GM11_SHIFT_TO_LEVEL;
    c.gm2.level = ASSG_R(10.0);
    c.dt_us = 1000u;
    c.delta_min = ASSG_R(1.0);
    c.delta_max = ASSG_R(5.0);
    c.delta_init = ASSG_R(2.0);
    c.gamma_c[0] = ASSG_R(0.05);
    c.gamma_c[1] = ASSG_R(0.3);
    c.gamma_c[2] = ASSG_R(0.6);
    c.gamma_c[3] = ASSG_R(0.9);
    c.e_scale = ASSG_R(2.0);
    c.de_scale = ASSG_R(50.0);
    c.r_scale = ASSG_R(0.05);
    c.dr_scale = ASSG_R(5.0);
    c.de_tau = ASSG_R(0.0);
    c.k_sg = ASSG_R(-2.0);
    c.comp_limit = ASSG_R(1.0);
    c.preview = ASSG_R(1.0);
    c.pred_weight = ASSG_R(1.0);
    return c;
}

assg_ctrl_cfg_t assg_test_ctrl_cfg(void)
{
    assg_ctrl_cfg_t c;
    memset(&c, 0, sizeof c);
    c.aspid.smc.loop.dt_us = 1000u;
    c.aspid.smc.loop.u_min = ASSG_R(-200.0);
    c.aspid.smc.loop.u_max = ASSG_R(200.0);
    c.aspid.smc.loop.y_min = ASSG_R(-10.0);
    c.aspid.smc.loop.y_max = ASSG_R(510.0);
    c.aspid.smc.loop.d_tau = ASSG_R(0.003);
    c.aspid.smc.loop.d_ref_weight = ASSG_R(1.0);
    c.aspid.smc.kp = ASSG_R(12.0);
    c.aspid.smc.ki = ASSG_R(5.0);
    c.aspid.smc.kd = ASSG_R(0.05);
    c.aspid.smc.c1 = ASSG_R(10.0);
    c.aspid.smc.c0 = ASSG_R(25.0);
    c.aspid.smc.k_max = ASSG_R(2.0);
    c.aspid.smc.beta = ASSG_R(5.0);
    c.aspid.smc.integ_limit = ASSG_R(20.0);
    c.aspid.eta_p = ASSG_C(1e-4);
    c.aspid.eta_i = ASSG_C(1e-4);
    c.aspid.eta_d = ASSG_C(1e-7);
    c.aspid.kp_min = ASSG_R(6.0);
    c.aspid.kp_max = ASSG_R(16.0);
    c.aspid.ki_min = ASSG_R(2.5);
    c.aspid.ki_max = ASSG_R(7.0);
    c.aspid.kd_min = ASSG_R(0.025);
    c.aspid.kd_max = ASSG_R(0.07);
    c.aspid.s_dead = ASSG_R(0.05);
    c.aspid.leak = ASSG_C(1e-4);
    c.sgp = assg_test_sgp_cfg();
    c.sgp.delta_max = ASSG_R(4.0);
    c.sgp.de_tau = c.aspid.smc.loop.d_tau;          /* the loop's derivative filter */
    c.sgp.comp_limit = ASSG_R(10.0);
    return c;
}
