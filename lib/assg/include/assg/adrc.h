/**
 * \file adrc.h
 * \brief Second-order linear ADRC: a discrete extended state observer (ESO)
 *        and a PD law on its states, tuned by two bandwidths.
 *
 * Model (Gao 2003, "Scaling and bandwidth-parameterization based controller
 * tuning", Proc. ACC, pp. 4989-4996): y'' = f + b0 u, with the total
 * disturbance f as a third state.  For the EHA position loop the plant from
 * motor speed command to position is about Kv / (s (tau_m s + 1)), so
 * y'' = -y'/tau_m + (Kv/tau_m) u and b0 = Kv / tau_m (Kv = D / A_H in mm/s per
 * rpm, tau_m the motor time constant; docs/controller.md, "ADRC").
 *
 * Discrete form (Herbst 2013, "A simulative study on active disturbance
 * rejection control (ADRC) as a control tool for practitioners", Electronics
 * 2(3):246, 2013: the current observer, ZOH of the extended model):
 *
 *   Phi = [1 T T^2/2; 0 1 T; 0 0 1], Gamma = [b0 T^2/2; b0 T; 0], C = [1 0 0]
 *   predict  x- = Phi z(k-1) + Gamma u_sat(k-1)
 *   correct  z(k) = x- + L (y(k) - C x-)
 *   L = [1 - beta^3, (3 / (2 T)) (1 - beta)^2 (1 + beta), (1 - beta)^3 / T^2],
 *   beta = exp(-omega_o T)   (all three observer poles at beta)
 *   u = (omega_c^2 (r - z1) + 2 omega_c (rd - z2) + rdd - z3) / b0
 *       (Gao 2003: k_p = omega_c^2, k_d = 2 omega_c, both closed-loop poles at
 *        -omega_c; with rd = rdd = 0 it is Gao's set-point form, with the
 *        trajectory's derivatives the usual tracking form)
 *
 * u_sat(k-1) is the command after the output limits, so the observer sees what
 * the plant got and does not wind up (Herbst 2013).  The library keeps
 * the disturbance state scaled to command units, w = z3 / b0 (so that it fits
 * Q16.16 in the fixed build); the equations are the same.
 *
 * Bounded states (not in the papers): z1 is clamped to the loop's extended
 * range, |z2| to span / T and |w| to 2 (u_max - u_min), so that every term has a
 * bound (float envelope) and a faulty measurement cannot drive the observer
 * to infinity.  The clamps never bind in normal operation; info->clamped
 * reports it when one does.
 */
#ifndef ASSG_ADRC_H
#define ASSG_ADRC_H

#include <stdint.h>
#include "assg/scalar.h"
#include "assg/status.h"
#include "assg/types.h"

#ifdef __cplusplus
extern "C" {
#endif

/** Largest omega_o T accepted (docs/controller.md, "ADRC": beyond it beta < e^-1 and the
 *  observer is nearly dead-beat, its bandwidth no longer a continuous-time one). */
#define ASSG_ADRC_WT_MAX 1.0

/** \brief ADRC configuration. */
typedef struct {
    assg_loop_cfg_t loop;     /*!< period, output limits, measurement range; d_tau and d_ref_weight
                                   are validated as for every controller but not used */
    assg_real_t omega_o;      /*!< observer bandwidth [rad/s], > 0, omega_o T <= ASSG_ADRC_WT_MAX */
    assg_real_t omega_c;      /*!< controller bandwidth [rad/s], > 0, omega_c T <= ASSG_ADRC_WT_MAX
                                   (Gao 2003: omega_o about 3..10 omega_c) */
    assg_real_t b0;           /*!< input gain [y units / s^2 per u unit], > 0: Kv / tau_m */
    assg_real_t rd_max;       /*!< bound on |rd| accepted by the step [y units / s], >= 0 */
    assg_real_t rdd_max;      /*!< bound on |rdd| accepted by the step [y units / s^2], >= 0 */
} assg_adrc_cfg_t;

/** \brief What one ADRC step computed. */
typedef struct {
    assg_real_t z1;           /*!< estimated position */
    assg_real_t z2;           /*!< estimated velocity */
    assg_real_t w;            /*!< estimated total disturbance as a command, w = z3 / b0 (u units) */
    assg_real_t innov;        /*!< innovation y - C x- (0 on the first sample) */
    assg_real_t u0;           /*!< PD law and reference terms over b0 (u units) */
    assg_real_t u_raw;        /*!< u0 - w, before the output limits */
    assg_real_t u;            /*!< command */
    int8_t sat_dir;           /*!< +1/-1 if clipped at u_max/u_min */
    uint8_t clamped;          /*!< 1 if a state bound bound in this step */
} assg_adrc_info_t;

/** \brief ADRC instance: all state lives here, owned by the caller. */
typedef struct {
    assg_loop_t loop;         /*!< limits, ranges, saturation memory and counter */
    assg_coef_t t;            /*!< T [s] (Q4.27) */
    assg_coef_t g1;           /*!< b0 T^2 / 2 [y units per u unit] */
    assg_coef_t g2;           /*!< b0 T [y units / s per u unit] */
    assg_coef_t l1;           /*!< 1 - beta^3 */
    assg_real_t l2;           /*!< (3 / (2 T)) (1 - beta)^2 (1 + beta) [1/s] */
    assg_real_t l3b;          /*!< (1 - beta)^3 / (T^2 b0) [u units per y unit] */
    assg_real_t kp_b;         /*!< omega_c^2 / b0 */
    assg_real_t kd_b;         /*!< 2 omega_c / b0 */
    assg_coef_t inv_b0;       /*!< 1 / b0 */
    assg_real_t rd_max;       /*!< bounds of the reference derivatives */
    assg_real_t rdd_max;
    assg_real_t z2_max;       /*!< state bounds: |z2| <= z2_max, |w| <= w_max */
    assg_real_t w_max;
    assg_real_t z1, z2, w;    /*!< observer state (w = z3 / b0) */
    assg_real_t u_prev;       /*!< the saturated command of the previous step */
    uint32_t magic;           /*!< set by init */
} assg_adrc_t;

/**
 * \brief Validate \p cfg and initialise \p s.
 * \return ASSG_OK; ASSG_ERR_NULL; ASSG_ERR_CONFIG (a loop field, a non-positive or non-finite
 *  bandwidth or b0, a negative bound, omega_o T or omega_c T above ASSG_ADRC_WT_MAX);
 *  ASSG_ERR_OVERFLOW (a derived coefficient does not fit its number format, e.g. b0 T >= 16 or
 *  1 / b0 >= 16 in the fixed build, or, float build, the envelope of docs/controller.md).
 */
int assg_adrc_init(assg_adrc_t *s, const assg_adrc_cfg_t *cfg);
/** \brief Clear the observer: the next sample seeds z1 = y, z2 = w = 0, u_sat = 0. */
int assg_adrc_reset(assg_adrc_t *s);
/**
 * \brief One control step.
 * \param r reference, \param rd its first derivative (|rd| <= rd_max), \param rdd its second
 * derivative (|rdd| <= rdd_max), both from the trajectory generator (0, 0: set-point form),
 * \param y measurement, \param u command out (always written), \param info optional telemetry.
 * \return ASSG_OK, or an error (ASSG_ERR_NULL, ASSG_ERR_STATE, ASSG_ERR_NONFINITE, ASSG_ERR_RANGE)
 *  with *u the safe output (0 clamped to the limits) and the instance unchanged.
 */
int assg_adrc_step(assg_adrc_t *s, assg_real_t r, assg_real_t rd, assg_real_t rdd, assg_real_t y,
                   assg_real_t *u, assg_adrc_info_t *info);

#ifdef __cplusplus
}
#endif

#endif /* ASSG_ADRC_H */
