/**
 * \file assg_ff.h
 * \brief ASSG with velocity and acceleration feedforward (assg_ff).
 *
 *   (rhat, yhat, du) = SGP(r, y)                                           (eqs. 24-41)
 *   u = clamp(ASPID(rhat, yhat) + du + k_v r' + k_a r'', u_min, u_max)     (eqs. 6-23, 41; feedforward.h)
 *
 * The ASSG of assg_ctrl.h plus the feedforward of feedforward.h on the reference's derivatives
 * from the trajectory generator (the textbook two-degree-of-freedom structure: K. J. Astrom and
 * T. Hagglund, Advanced PID Control, ISA 2006, ch. 5 "Feedforward Design"; G. Ellis, Control
 * System Design Guide, 4th ed., 2012, the chapter "Feed-Forward").  The feedforward joins the
 * SGP's compensation du (the additive term of eq. 41) before the ASPID's sum, which is saturated
 * once and limited; the anti-windup, the "no adaptation while clipped" rule and the sliding
 * variable see the total command.  The SGP and the ASPID's adaptation see the same r, y as in
 * ASSG: the feedforward changes only the command.
 *
 * With k_v = k_a = 0 every step is exactly assg_ctrl_step (the same bits of the command, the
 * telemetry and the whole state, in both builds): assg is the nested point of assg_ff.
 * Init refuses (ASSG_ERR_CONFIG) an SGP comp_limit >= ASSG_FF_U_MAX, so that du plus the largest
 * feedforward is still a number of the fixed format (no saturation before the ASPID's sum).
 */
#ifndef ASSG_ASSG_FF_H
#define ASSG_ASSG_FF_H

#include "assg/assg_ctrl.h"
#include "assg/feedforward.h"

#ifdef __cplusplus
extern "C" {
#endif

/** \brief assg_ff configuration. */
typedef struct {
    assg_ctrl_cfg_t assg;            /*!< the ASSG controller */
    assg_feedforward_cfg_t ff;       /*!< k_v, k_a and the bounds of r', r'' */
} assg_ff_cfg_t;

/** \brief What one assg_ff step computed. */
typedef struct {
    assg_ctrl_info_t assg;           /*!< the ASSG's internals; assg.aspid.smc.u_add is du + u_ff */
    assg_real_t u_ff;                /*!< the feedforward term k_v r' + k_a r'' */
} assg_ff_info_t;

/** \brief assg_ff instance; initialised when its parts are. */
typedef struct {
    assg_ctrl_t assg;                /*!< the ASSG controller */
    assg_feedforward_t ff;           /*!< the feedforward */
} assg_ff_t;

/** \brief Validate \p cfg and initialise. \return ASSG_OK, ASSG_ERR_NULL, ASSG_ERR_CONFIG, ASSG_ERR_OVERFLOW. */
int assg_ff_init(assg_ff_t *s, const assg_ff_cfg_t *cfg);
/** \brief Reset the controller and the predictor. */
int assg_ff_reset(assg_ff_t *s);
/**
 * \brief One control step.
 * \param r reference, \param rd r' [position unit / s], \param rdd r'' [position unit / s^2] (from the
 *        trajectory generator), \param y measurement, \param u command out (always written),
 *        \param info optional telemetry (may be NULL).
 * \return ASSG_OK, or an error with *u the safe output and the instance unchanged.
 */
int assg_ff_step(assg_ff_t *s, assg_real_t r, assg_real_t rd, assg_real_t rdd, assg_real_t y, assg_real_t *u,
                 assg_ff_info_t *info);
/** \brief Number-format saturations counted in the instance (as assg_ctrl_saturations). */
int assg_ff_saturations(const assg_ff_t *s, assg_sat_t *count);

#ifdef __cplusplus
}
#endif

#endif /* ASSG_ASSG_FF_H */
