/**
 * \file aspid.h
 * \brief Adaptive sliding-mode PID (ASPID): SMCPID whose PID gains follow
 *        the gradient rule of eq. 21 inside robust bounds.
 *
 *   kp <- kp + eta_p S e,  ki <- ki + eta_i S int(e),  kd <- kd + eta_d S de   (eq. 21)
 *
 * Guards against parameter drift (documented in docs/controller.md):
 *  - dead zone: no adaptation while |S| <= s_dead (noise floor of S);
 *  - leakage: at each adaptation update (not while the dead zone or clipping
 *    holds the gains), after the gradient step, k <- k - leak (k - k_nominal)
 *    (sigma modification);
 *  - no adaptation while the output is clipped;
 *  - projection: each gain is clamped into [k_min, k_max] ("robust checking",
 *    the bounds come from the 3 dB gain-margin rule of docs/controller.md).
 * The updated gains act from the next sample on (k(t + dt)).
 *
 * Adaptive law (cfg.law): ASSG_ASPID_LAW_EQ21 (0, the default of a zeroed cfg) is
 * the above.  ASSG_ASPID_LAW_SIGMA (1), not in the paper, adds sigma-modification
 * on every step, also inside the dead zone and while clipped, one rate per gain:
 *   k <- clamp(k - sigma (k - k_nominal), k_min, k_max)   after the update above,
 * so that k - k_nominal is a first-order low-pass of (eta / sigma) S x with unit
 * DC gain: |k - k_nominal| <= (eta / sigma) max |S x| whatever the signals, and a
 * gradient with a non-negative mean (noise: eta_d S de ~ eta_d de^2) moves the
 * gain by (eta / sigma) E[S x] instead of ratcheting it to a bound
 * (docs/controller.md, "Adaptive law").
 */
#ifndef ASSG_ASPID_H
#define ASSG_ASPID_H

#include <stdint.h>
#include "assg/smcpid.h"

#ifdef __cplusplus
extern "C" {
#endif

/** \brief The adaptive laws of ASPID (assg_aspid_cfg_t.law). */
#define ASSG_ASPID_LAW_EQ21 0u  /*!< eq. 21 with dead zone, leak on adapting steps, projection (the paper) */
#define ASSG_ASPID_LAW_SIGMA 1u /*!< eq. 21 as above plus sigma-modification toward k_nominal on every step */

/** \brief ASPID configuration: nominal SMCPID plus the adaptation law. */
typedef struct {
    assg_smcpid_cfg_t smc;    /*!< nominal controller; smc.kp/ki/kd are the nominal gains */
    assg_coef_t eta_p;        /*!< adaptation rate of kp per sample, >= 0 */
    assg_coef_t eta_i;        /*!< adaptation rate of ki per sample, >= 0 */
    assg_coef_t eta_d;        /*!< adaptation rate of kd per sample, >= 0 */
    assg_real_t kp_min, kp_max; /*!< bounds, kp_min <= kp <= kp_max, 0 <= kp_min */
    assg_real_t ki_min, ki_max; /*!< bounds on ki */
    assg_real_t kd_min, kd_max; /*!< bounds on kd */
    assg_real_t s_dead;       /*!< dead zone on |S|, >= 0 */
    assg_coef_t leak;         /*!< leakage per adaptation update, in [0, 1) */
    uint8_t law;              /*!< ASSG_ASPID_LAW_EQ21 (0) or ASSG_ASPID_LAW_SIGMA (1) */
    assg_coef_t sigma_p;      /*!< law 1: pull of kp toward nominal per step, in [0, 1); law 0: 0 */
    assg_coef_t sigma_i;      /*!< law 1: the same for ki */
    assg_coef_t sigma_d;      /*!< law 1: the same for kd; law 1 needs sigma > 0 wherever eta > 0 */
} assg_aspid_cfg_t;

/** \brief What one ASPID step computed. */
typedef struct {
    assg_smcpid_info_t smc;   /*!< the SMCPID part (gains used in this step) */
    assg_real_t kp_next;      /*!< gains after the update (used from the next sample) */
    assg_real_t ki_next;
    assg_real_t kd_next;
    uint8_t adapted;          /*!< 1 if eq. 21 was applied this step */
} assg_aspid_info_t;

/** \brief ASPID instance. */
typedef struct {
    assg_smcpid_t smc;        /*!< the SMCPID whose gains are adapted */
    assg_real_t k0[3];        /*!< nominal kp, ki, kd */
    assg_real_t kmin[3];      /*!< lower bounds */
    assg_real_t kmax[3];      /*!< upper bounds */
    assg_coef_t eta[3];       /*!< adaptation rates */
    assg_coef_t leak;         /*!< leakage */
    assg_real_t s_dead;       /*!< dead zone */
    assg_coef_t sigma[3];     /*!< sigma-modification per step (law 1), 0 for eq. 21 */
    uint32_t magic;           /*!< set by init */
} assg_aspid_t;

/** \brief Validate \p cfg and initialise; the nominal gains must lie inside the bounds. */
int assg_aspid_init(assg_aspid_t *s, const assg_aspid_cfg_t *cfg);
/** \brief Reset the dynamics and put the gains back to nominal. */
int assg_aspid_reset(assg_aspid_t *s);
/** \brief One step; on error *u is the safe output and nothing (gains included) changes. */
int assg_aspid_step(assg_aspid_t *s, assg_real_t r, assg_real_t y, assg_real_t *u, assg_aspid_info_t *info);

/* Internal: the step with an additive term; check_y = 0 skips the measurement range check. */
int assg__aspid_step_ex(assg_aspid_t *s, assg_real_t r, assg_real_t y, assg_real_t u_add,
                        int check_y, assg_real_t *u, assg_aspid_info_t *info);
#if !ASSG_FIXED
/* Internal, float build: the envelope (docs/controller.md) of the initialised instance for |r| <= rb,
 * |y| <= yb, |u_add| <= u_add, with the gains at their upper bounds and the adaptation. */
int assg__aspid_envelope(const assg_aspid_t *s, float rb, float yb, float u_add);
#endif

#ifdef __cplusplus
}
#endif

#endif /* ASSG_ASPID_H */
