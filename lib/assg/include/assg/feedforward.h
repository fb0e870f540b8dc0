/**
 * \file feedforward.h
 * \brief Velocity and acceleration feedforward from the reference's derivatives.
 *
 *   u_ff = k_v r' + k_a r''
 *
 * The textbook velocity/acceleration feedforward of motion control (G. Ellis, Control
 * System Design Guide, 4th ed., Elsevier 2012, the chapter "Feed-Forward"; K. J. Astrom and
 * T. Hagglund, Advanced PID Control, ISA 2006, ch. 5 "Feedforward Design": the set-point
 * response shaped by the inverse of a plant model, outside the loop).  For a plant y/u = Kv / (s (tau_m s + 1))
 * (an electro-hydrostatic axis: pump speed to piston position, Kv = D / A_H, tau_m the
 * motor's time constant) the model inverse is u = (r' + tau_m r'') / Kv, so the ideal gains
 * are k_v = 1 / Kv and k_a = tau_m / Kv.  With the SIL's units (positions mm, commands rpm)
 * and the plant file params/eha_default.ini (D = 100 cc/rev, piston 25 mm: A_H = 4.909e-4 m^2,
 * tau_m = 0.01 s; FACTS.md "Baselines an engineer would flash"):
 * Kv = 1e-4 m^3 / 60 s / 4.909e-4 m^2 = 3.395 mm/s per rpm, so
 * k_v = 0.2945 rpm per mm/s and k_a = 2.945e-3 rpm per mm/s^2 are the starting values.
 *
 * The feedforward acts outside the loop: it changes the response to the reference, not the
 * stability of the loop.  r' and r'' must come from the trajectory generator (the SIL's
 * sil_traj_eval3, the ECU's ecu_ref_derivatives), not from differencing a measured signal.
 *
 * Input bounds (docs/controller.md "Input bounds and the envelope"): a step refuses a
 * non-finite r' or r'' (ASSG_ERR_NONFINITE) and |r'| > rd_max or |r''| > rdd_max
 * (ASSG_ERR_RANGE), with *u_ff = 0 and the instance unchanged.  Init refuses negative or
 * non-finite gains and bounds, bounds <= 0, and gains whose largest output
 * k_v rd_max + k_a rdd_max exceeds ASSG_FF_U_MAX (ASSG_ERR_CONFIG), so that for every accepted
 * input |u_ff| <= k_v rd_max + k_a rdd_max <= ASSG_FF_U_MAX in both builds.
 *
 * Scaling (fixed build): k_v, k_a, r', r'' are Q16.16; the two products are rounded to
 * Q16.16 (ties away from zero) and summed in 64 bits (assg_wide_t), exact; the bound of init
 * keeps the sum inside Q16.16, so nothing saturates.  k_a = 2.945e-3 is 193 LSB: 0.26 % of
 * quantisation, 0.008 rpm at 1000 mm/s^2.
 */
#ifndef ASSG_FEEDFORWARD_H
#define ASSG_FEEDFORWARD_H

#include <stdint.h>
#include "assg/scalar.h"
#include "assg/status.h"

#ifdef __cplusplus
extern "C" {
#endif

/** Largest output a configuration may produce: k_v rd_max + k_a rdd_max <= ASSG_FF_U_MAX (output units);
 *  half the fixed build's Q16.16 range, so that the feedforward plus a controller's command of the same size
 *  is still a number of the format in both builds. */
#define ASSG_FF_U_MAX 16384.0

/** \brief Feedforward configuration (units of the SIL: rpm, mm/s, mm/s^2). */
typedef struct {
    assg_real_t k_v;          /*!< velocity gain [output per (position unit / s)], >= 0; start: 1 / Kv */
    assg_real_t k_a;          /*!< acceleration gain [output per (position unit / s^2)], >= 0; start: tau_m / Kv */
    assg_real_t rd_max;       /*!< bound of |r'| [position unit / s], > 0: a larger |r'| is refused */
    assg_real_t rdd_max;      /*!< bound of |r''| [position unit / s^2], > 0: a larger |r''| is refused */
} assg_feedforward_cfg_t;

/** \brief Feedforward instance (no dynamic state: the derivatives come from the generator). */
typedef struct {
    assg_real_t k_v;          /*!< velocity gain */
    assg_real_t k_a;          /*!< acceleration gain */
    assg_real_t rd_max;       /*!< |r'| <= rd_max */
    assg_real_t rdd_max;      /*!< |r''| <= rdd_max */
    uint32_t magic;           /*!< set by init */
} assg_feedforward_t;

/** \brief Validate \p cfg and initialise \p s. \return ASSG_OK, ASSG_ERR_NULL, ASSG_ERR_CONFIG. */
int assg_feedforward_init(assg_feedforward_t *s, const assg_feedforward_cfg_t *cfg);
/** \brief Nothing to clear (the block has no dynamic state); checks \p s. \return ASSG_OK, ASSG_ERR_NULL, ASSG_ERR_STATE. */
int assg_feedforward_reset(assg_feedforward_t *s);
/** \brief Change k_v, k_a at run time (the bounds of init apply; on error nothing changes).
 *  \return ASSG_OK, ASSG_ERR_ARG (negative, non-finite, or k_v rd_max + k_a rdd_max > ASSG_FF_U_MAX),
 *  ASSG_ERR_NULL, ASSG_ERR_STATE. */
int assg_feedforward_set_gains(assg_feedforward_t *s, assg_real_t k_v, assg_real_t k_a);
/**
 * \brief u_ff = k_v rd + k_a rdd.
 * \param rd r' [position unit / s], \param rdd r'' [position unit / s^2], \param u_ff out (always written).
 * \return ASSG_OK, or ASSG_ERR_NONFINITE / ASSG_ERR_RANGE / ASSG_ERR_NULL / ASSG_ERR_STATE with *u_ff = 0.
 */
int assg_feedforward_step(const assg_feedforward_t *s, assg_real_t rd, assg_real_t rdd, assg_real_t *u_ff);

/* Internal: the checked term as a wide sum (pid_ff.c, assg_ff.c add it to their sums before the one
 * saturation); ASSG_OK or the status of assg_feedforward_step, *w = 0 on error. */
int assg__feedforward_term(const assg_feedforward_t *s, assg_real_t rd, assg_real_t rdd, assg_wide_t *w);
/* Internal: 1 if \p s (not NULL) is initialised. */
int assg__feedforward_ready(const assg_feedforward_t *s);

#ifdef __cplusplus
}
#endif

#endif /* ASSG_FEEDFORWARD_H */
