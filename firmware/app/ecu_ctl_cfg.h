/**
 * \file ecu_ctl_cfg.h
 * \brief The one mapping from a controller's parameter page to the library's
 *        configuration: used by the firmware (ecu_ctl.c) and by the SIL, whose
 *        reader fills the same page from params/ctl_<controller>.ini
 *        (host_sim/sil/ctl_params.c), so both build the configuration alike.
 *
 * Which page member sets which cfg field is the parameter schema's
 * (params/schema.toml: cfg, cfg_prefix; tests/firmware/test_param_schema.c
 * checks these functions against it).  Besides the schema's fields they set:
 * u_min = -u_max, i_min = -i_max, both grey models shifted to a level, the
 * period from \p period_us, and ASSG's sgp.pred_weight (no firmware id) to the
 * value of params/ctl_assg.ini at build time (the SIL then sets its own).
 */
#ifndef ECU_CTL_CFG_H
#define ECU_CTL_CFG_H

#include <stdint.h>

#include "assg/assg.h"
#include "ecu_params.h"

#ifdef __cplusplus
extern "C" {
#endif

/** \brief Library configuration of each controller from its page.  \return ECU_OK, ECU_ERR_NULL */
int ecu_ctl_pid_cfg(const ecu_page_pid_t *pg, uint32_t period_us, assg_pid_cfg_t *cfg);
int ecu_ctl_fpid_cfg(const ecu_page_fpid_t *pg, uint32_t period_us, assg_fpid_cfg_t *cfg);
int ecu_ctl_smcpid_cfg(const ecu_page_smcpid_t *pg, uint32_t period_us, assg_smcpid_cfg_t *cfg);
int ecu_ctl_assg_cfg(const ecu_page_assg_t *pg, uint32_t period_us, assg_ctrl_cfg_t *cfg);
int ecu_ctl_pid_ff_cfg(const ecu_page_pid_ff_t *pg, uint32_t period_us, assg_pid_ff_cfg_t *cfg);
int ecu_ctl_assg_ff_cfg(const ecu_page_assg_ff_t *pg, uint32_t period_us, assg_ff_cfg_t *cfg);
/** ADRC does not use the loop's derivative filter: d_tau = 0 and d_ref_weight = 1 (valid for every loop). */
int ecu_ctl_adrc_cfg(const ecu_page_adrc_t *pg, uint32_t period_us, assg_adrc_cfg_t *cfg);
int ecu_ctl_smithpid_cfg(const ecu_page_smithpid_t *pg, uint32_t period_us, assg_smithpid_cfg_t *cfg);

#ifdef __cplusplus
}
#endif

#endif /* ECU_CTL_CFG_H */
