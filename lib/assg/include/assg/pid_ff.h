/**
 * \file pid_ff.h
 * \brief PID with velocity and acceleration feedforward (pid_ff).
 *
 *   u = clamp(kp e + I + kd d/dt(w r - y)_filtered + k_v r' + k_a r'', u_min, u_max)
 *
 * The two-degree-of-freedom PID of motion control (K. J. Astrom and T. Hagglund, Advanced PID
 * Control, ISA 2006, ch. 5 "Feedforward Design"; G. Ellis, Control System Design Guide, 4th ed.,
 * 2012, the chapter "Feed-Forward"): the PID of pid.h on the error, plus the feedforward of
 * feedforward.h on the reference's derivatives r', r'' from the trajectory generator.
 * The terms are summed in the wide accumulator and saturated once (scalar.h: assg_wide_t),
 * then limited to [u_min, u_max]; the PID's anti-windup sees that total command (the
 * integrator stops while the PID plus the feedforward is clipped in the direction of e).
 *
 * With k_v = k_a = 0 every step is exactly assg_pid_step (the same bits of the command, the
 * telemetry and the PID's state, in both builds): pid is the nested point of pid_ff.
 * Starting values of k_v, k_a for the EHA of the SIL: feedforward.h (1/Kv and tau_m/Kv).
 */
#ifndef ASSG_PID_FF_H
#define ASSG_PID_FF_H

#include "assg/pid.h"
#include "assg/feedforward.h"

#ifdef __cplusplus
extern "C" {
#endif

/** \brief pid_ff configuration. */
typedef struct {
    assg_pid_cfg_t pid;              /*!< the PID (its loop limits are the actuator limits) */
    assg_feedforward_cfg_t ff;       /*!< k_v, k_a and the bounds of r', r'' */
} assg_pid_ff_cfg_t;

/** \brief What one pid_ff step computed. */
typedef struct {
    assg_pid_info_t pid;             /*!< the PID's terms; pid.u_raw and pid.u include the feedforward */
    assg_real_t u_ff;                /*!< the feedforward term k_v r' + k_a r'' */
} assg_pid_ff_info_t;

/** \brief pid_ff instance; initialised when both parts are. */
typedef struct {
    assg_pid_t pid;                  /*!< the PID */
    assg_feedforward_t ff;           /*!< the feedforward */
} assg_pid_ff_t;

/** \brief Validate \p cfg and initialise. \return ASSG_OK, ASSG_ERR_NULL, ASSG_ERR_CONFIG, ASSG_ERR_OVERFLOW. */
int assg_pid_ff_init(assg_pid_ff_t *s, const assg_pid_ff_cfg_t *cfg);
/** \brief Clear the PID's integrator and derivative filter. */
int assg_pid_ff_reset(assg_pid_ff_t *s);
/**
 * \brief One control step.
 * \param r reference, \param rd its derivative r' [position unit / s], \param rdd r'' [position unit / s^2]
 *        (from the trajectory generator), \param y measurement, \param u command out (always written),
 *        \param info optional telemetry (may be NULL).
 * \return ASSG_OK, or an error (ASSG_ERR_NONFINITE, ASSG_ERR_RANGE: r, y as in pid.h, r', r'' beyond the
 *         bounds of feedforward.h) with *u the safe output and the instance unchanged.
 */
int assg_pid_ff_step(assg_pid_ff_t *s, assg_real_t r, assg_real_t rd, assg_real_t rdd, assg_real_t y,
                     assg_real_t *u, assg_pid_ff_info_t *info);

#ifdef __cplusplus
}
#endif

#endif /* ASSG_PID_FF_H */
