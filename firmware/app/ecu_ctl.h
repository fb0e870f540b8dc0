/**
 * \file ecu_ctl.h
 * \brief The selected controller: one of lib/assg's PID, FPID, SMCPID, ASSG, PID_FF,
 *        ASSG_FF, ADRC or SMITHPID in one caller-owned union, configured from the parameter set.
 *
 * The configurations come from the pages through ecu_ctl_cfg.h, the mapping
 * the SIL uses too (host_sim/sil/ctl_params.c), at the period task.period_us.
 */
#ifndef ECU_CTL_H
#define ECU_CTL_H

#include <stdint.h>

#include "assg/assg.h"
#include "ecu_ctl_cfg.h" /* the configurations from the pages: ecu_ctl_pid_cfg, ... */
#include "ecu_params.h"

#ifdef __cplusplus
extern "C" {
#endif

/** \brief A controller instance of any kind (ecu_ctl_kind_t). */
typedef struct ecu_ctl {
    uint32_t kind;             /*!< ecu_ctl_kind_t; valid after a successful ecu_ctl_init */
    uint32_t ready;            /*!< 1 after a successful ecu_ctl_init */
    union {
        assg_pid_t pid;
        assg_fpid_t fpid;
        assg_smcpid_t smc;
        assg_ctrl_t assg;
        assg_pid_ff_t pid_ff;
        assg_ff_t assg_ff;
        assg_adrc_t adrc;
        assg_smithpid_t smith;
    } u;
} ecu_ctl_t;

/** \brief Controller internals of one step, for telemetry (docs/can.md: ControlGains, ControlSliding,
 *         ControlPredictor). */
typedef struct {
    assg_real_t kp, ki, kd;    /*!< gains used in the step (ASSG, ASSG_FF: the adapted gains; ADRC: its
                                    law's omega_c^2 / b0 and 2 omega_c / b0 on the observer's errors, ki 0) */
    assg_real_t s;             /*!< sliding variable S (SMCPID, ASSG, ASSG_FF; 0 for the others) */
    assg_real_t delta;         /*!< ASSG, ASSG_FF: grey-predictor step [samples]; PID_FF: the feedforward
                                    k_v r' + k_a r'' [rpm]; ADRC: the estimated total disturbance as a
                                    command, z3 / b0 [rpm]; SMITHPID: the loop delay d [periods]; 0 otherwise */
    assg_real_t y_hat;         /*!< predicted position [mm]: ASSG, ASSG_FF: the grey prediction; ADRC: the
                                    observer's z1; SMITHPID: the predicted output y_p the PID sees; the
                                    measurement otherwise */
} ecu_ctl_info_t;

/**
 * \brief Initialise \p c as controller \p kind from \p p (period p->task.period_us).
 * \return ECU_OK, ECU_ERR_NULL, ECU_ERR_ARG (kind), ECU_ERR_REJECTED (the library's init
 *         refused the configuration: \p c is then not ready)
 */
int ecu_ctl_init(ecu_ctl_t *c, uint32_t kind, const ecu_params_t *p);
/** \brief ecu_ctl_init on \p work (an ecu_ctl_t), the check of ecu_params_check_t: the
 *         parameter module validates the controller pages through it. */
int ecu_ctl_check(void *work, uint32_t kind, const ecu_params_t *p);
/** \brief Clear the controller's dynamic state (integrators, filters, windows, adapted gains). */
int ecu_ctl_reset(ecu_ctl_t *c);
/**
 * \brief One step of the controller: reference r, its derivatives r' [mm/s] and r'' [mm/s^2] (from
 *        the reference generator, ecu_ref_derivatives; only the feedforward kinds and ADRC read
 *        them), measurement y [mm] -> command u [rpm].  r' and r'' are first saturated to the
 *        controller's bounds (ff.rd_max_mm_s, ff.rdd_max_mm_s2; adrc.rd_max_mm_s, adrc.rdd_max_mm_s2):
 *        the generator exceeds them only where the reference has no finite acceleration (a raw
 *        step, ref.a_max_mm_s2 = 0) or its limits are set above them, and a step the library
 *        refused there would fault the ECU.  Values that are not numbers still go to the library,
 *        which refuses them.
 * \return ECU_OK; ECU_ERR_NULL, ECU_ERR_STATE (not ready); or the library's negative status,
 *         offset by -100 (ECU_CTL_LIB_ERR(st)), with *u the library's safe output.
 */
int ecu_ctl_step(ecu_ctl_t *c, assg_real_t r, assg_real_t rd, assg_real_t rdd, assg_real_t y, assg_real_t *u);
/** \brief ecu_ctl_step that also reports the internals (\p info may be NULL). */
int ecu_ctl_step_info(ecu_ctl_t *c, assg_real_t r, assg_real_t rd, assg_real_t rdd, assg_real_t y, assg_real_t *u,
                      ecu_ctl_info_t *info);
/** \brief 1 if controller \p kind reads r' and r'' (pid_ff, assg_ff, adrc), else 0. */
int ecu_ctl_uses_derivatives(uint32_t kind);
/** \brief Number-format saturations counted in the instance. */
int ecu_ctl_saturations(const ecu_ctl_t *c, assg_sat_t *n);

/** A library status st < 0 as returned by ecu_ctl_step. */
#define ECU_CTL_LIB_ERR(st) (-100 + (st))

#ifdef __cplusplus
}
#endif

#endif /* ECU_CTL_H */
