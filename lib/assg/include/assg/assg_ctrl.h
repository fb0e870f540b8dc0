/**
 * \file assg_ctrl.h
 * \brief The ASSG controller: ASPID driven by the smart grey predictor.
 *
 *   (rhat, yhat, du) = SGP(r, y)                  (eqs. 24-41)
 *   u = clamp(ASPID(rhat, yhat) + du, u_min, u_max) (eqs. 6-23, 41)
 *
 * The measurement range check and the non-finite check act on the real
 * measurement y; the ASPID's anti-windup sees the final, clipped command.
 */
#ifndef ASSG_ASSG_CTRL_H
#define ASSG_ASSG_CTRL_H

#include <stdint.h>
#include "assg/aspid.h"
#include "assg/sgp.h"

#ifdef __cplusplus
extern "C" {
#endif

/** \brief ASSG configuration. */
typedef struct {
    assg_aspid_cfg_t aspid;     /*!< the adaptive sliding-mode PID (its loop limits are the actuator limits) */
    assg_sgp_cfg_t sgp;         /*!< the predictor; sgp.dt_us must equal aspid.smc.loop.dt_us */
} assg_ctrl_cfg_t;

/** \brief What one ASSG step computed. */
typedef struct {
    assg_aspid_info_t aspid;    /*!< controller internals (gains, S, ...) */
    assg_sgp_info_t sgp;        /*!< predictor internals (delta, gamma, predictions, du) */
} assg_ctrl_info_t;

/** \brief ASSG instance. */
typedef struct {
    assg_aspid_t aspid;         /*!< controller */
    assg_sgp_t sgp;             /*!< predictor; the instance is initialised when both parts are */
} assg_ctrl_t;

/** \brief Validate \p cfg and initialise. */
int assg_ctrl_init(assg_ctrl_t *s, const assg_ctrl_cfg_t *cfg);
/** \brief Reset controller and predictor. */
int assg_ctrl_reset(assg_ctrl_t *s);
/** \brief One step; on error *u is the safe output and nothing changes. */
int assg_ctrl_step(assg_ctrl_t *s, assg_real_t r, assg_real_t y, assg_real_t *u, assg_ctrl_info_t *info);
/* Internal: the step with a feedforward term u_ff added to the SGP's du before the ASPID's sum
 * (assg_ff.h); u_ff = 0 is assg_ctrl_step. */
int assg__ctrl_step_ff(assg_ctrl_t *s, assg_real_t r, assg_real_t y, assg_wide_t u_ff, assg_real_t *u,
                       assg_ctrl_info_t *info);
/** \brief Number-format saturations counted in the instance (controller, predictor, both grey models). */
int assg_ctrl_saturations(const assg_ctrl_t *s, assg_sat_t *count);

#ifdef __cplusplus
}
#endif

#endif /* ASSG_ASSG_CTRL_H */
