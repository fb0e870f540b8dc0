/**
 * \file pid.h
 * \brief Discrete PID: derivative on the (weighted) measurement with a
 *        first-order filter, output limits, integrator clamp with
 *        conditional-integration anti-windup, bumpless first sample.
 *
 * u = kp e + I + kd d/dt(w r - y)_filtered, with I = sum(ki e dt) clamped to
 * [i_min, i_max] and frozen while the previous output was clipped in the
 * direction of e.  The integrator stores ki*e*dt, so a gain change does not
 * make the output jump.  This is the PID part of eq. 16.
 */
#ifndef ASSG_PID_H
#define ASSG_PID_H

#include <stdint.h>
#include "assg/scalar.h"
#include "assg/status.h"
#include "assg/types.h"

#ifdef __cplusplus
extern "C" {
#endif

/** \brief PID configuration. */
typedef struct {
    assg_loop_cfg_t loop;     /*!< period, limits, derivative filter */
    assg_real_t kp;           /*!< proportional gain, >= 0 */
    assg_real_t ki;           /*!< integral gain [1/s], >= 0 */
    assg_real_t kd;           /*!< derivative gain [s], >= 0 */
    assg_real_t i_min;        /*!< lower integrator limit (output units), <= 0 */
    assg_real_t i_max;        /*!< upper integrator limit (output units), >= 0 */
} assg_pid_cfg_t;

/** \brief What one PID step computed, for telemetry. */
typedef struct {
    assg_real_t e;            /*!< tracking error r - y */
    assg_real_t de;           /*!< filtered derivative of w r - y */
    assg_real_t p;            /*!< proportional term */
    assg_real_t i;            /*!< integrator term */
    assg_real_t d;            /*!< derivative term */
    assg_real_t u_raw;        /*!< command before the output limits */
    assg_real_t u;            /*!< command after the output limits */
    int8_t sat_dir;           /*!< +1/-1 if clipped at u_max/u_min */
} assg_pid_info_t;

/** \brief PID instance: all state lives here, owned by the caller. */
typedef struct {
    assg_loop_t loop;         /*!< error dynamics */
    assg_real_t kp;           /*!< current gains */
    assg_real_t ki;
    assg_real_t kd;
    assg_acc_t i_lo;          /*!< integrator limits in accumulator format */
    assg_acc_t i_hi;
    assg_acc_t integ;         /*!< integrator, sum of ki e dt, in [i_lo, i_hi] */
    uint32_t magic;           /*!< set by init */
} assg_pid_t;

/** \brief Validate \p cfg and initialise \p s. \return ASSG_OK or ASSG_ERR_NULL / ASSG_ERR_CONFIG /
 *  ASSG_ERR_OVERFLOW (float build: the envelope, types.h). */
int assg_pid_init(assg_pid_t *s, const assg_pid_cfg_t *cfg);
/** \brief Clear the integrator and the derivative filter. */
int assg_pid_reset(assg_pid_t *s);
/** \brief Change the gains at run time (bumpless: the integrator keeps its output).
 *  \return ASSG_OK, ASSG_ERR_ARG (negative or non-finite), ASSG_ERR_OVERFLOW (float build: the envelope;
 *  the gains are unchanged), ASSG_ERR_NULL, ASSG_ERR_STATE. */
int assg_pid_set_gains(assg_pid_t *s, assg_real_t kp, assg_real_t ki, assg_real_t kd);
/**
 * \brief One control step.
 * \param r reference, \param y measurement, \param u command out (always written),
 * \param info optional telemetry (may be NULL).
 * \return ASSG_OK, or an error with *u the safe output (0 clamped to the limits) and the state unchanged.
 */
int assg_pid_step(assg_pid_t *s, assg_real_t r, assg_real_t y, assg_real_t *u, assg_pid_info_t *info);

/* Internal: the step with explicit gains and an additive term (used by FPID). */
int assg__pid_step_gains(assg_pid_t *s, assg_real_t r, assg_real_t y, assg_real_t kp,
                         assg_real_t ki, assg_real_t kd, assg_real_t *u, assg_pid_info_t *info);
/* Internal: the same with a feedforward term u_ff added to the sum before its one saturation
 * (pid_ff.h), so that the limits and the anti-windup see the total command. */
int assg__pid_step_ff(assg_pid_t *s, assg_real_t r, assg_real_t y, assg_real_t kp, assg_real_t ki,
                      assg_real_t kd, assg_wide_t u_ff, assg_real_t *u, assg_pid_info_t *info);
#if !ASSG_FIXED
/* Internal, float build: the envelope of init (docs/controller.md) of the initialised loop l with the
 * gains kp, ki, kd and |I| <= ilim; *eb, *deb receive the bounds of |e| and |de|.
 * ASSG_OK or ASSG_ERR_OVERFLOW. */
int assg__pid_envelope(const assg_loop_t *l, float kp, float ki, float kd, float ilim, float *eb, float *deb);
#endif

#ifdef __cplusplus
}
#endif

#endif /* ASSG_PID_H */
