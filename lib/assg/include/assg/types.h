/**
 * \file types.h
 * \brief Configuration and state shared by every controller of the PID family.
 */
#ifndef ASSG_TYPES_H
#define ASSG_TYPES_H

#include <stdint.h>
#include "assg/scalar.h"

#ifdef __cplusplus
extern "C" {
#endif

/**
 * \brief The part of a controller configuration that every controller shares.
 *
 * Float build: every init also refuses, with ASSG_ERR_OVERFLOW, a configuration for
 * which a step could overflow binary32 for some accepted input (the envelope,
 * docs/controller.md "Input bounds and the envelope").
 */
typedef struct {
    uint32_t dt_us;           /*!< control period [us], 31 .. 10 000 000 (an integer, so it is exact in both builds) */
    assg_real_t u_min;        /*!< lower output limit, u_min < u_max */
    assg_real_t u_max;        /*!< upper output limit */
    assg_real_t y_min;        /*!< lowest valid measurement, y_min < y_max; a step refuses y outside
                                   [y_min, y_max] and a reference outside the extended range
                                   [y_min - (y_max - y_min), y_max + (y_max - y_min)] (ASSG_ERR_RANGE) */
    assg_real_t y_max;        /*!< highest valid measurement */
    assg_real_t d_tau;        /*!< derivative low-pass time constant [s], >= 0 (0: unfiltered) */
    assg_real_t d_ref_weight; /*!< w in [0, 1]: the derivative acts on w*r - y (0: on the measurement only) */
} assg_loop_cfg_t;

/** \brief Error dynamics of one loop: derivative filter, saturation memory. */
typedef struct {
    assg_real_t u_min;        /*!< lower output limit (from the configuration) */
    assg_real_t u_max;        /*!< upper output limit */
    assg_real_t y_min;        /*!< lowest valid measurement */
    assg_real_t y_max;        /*!< highest valid measurement */
    assg_real_t d_ref_weight; /*!< w of the derivative signal w*r - y */
    assg_coef_t dt;           /*!< dt [s] in the coefficient format (Q4.27: 2e-6 relative at 1 ms) */
    assg_real_t inv_dt;       /*!< 1/dt [1/s] */
    assg_real_t d_alpha;      /*!< filter gain dt/(d_tau + dt), in (0, 1] */
    assg_real_t prev_dsig;    /*!< previous w*r - y */
    assg_real_t de;           /*!< filtered derivative of w*r - y */
    int8_t sat_dir;           /*!< +1/-1: last output clipped at u_max/u_min, 0: not clipped */
    uint8_t primed;           /*!< 0 until the first sample after a reset */
    assg_sat_t sat;           /*!< number-format saturations counted in this instance */
} assg_loop_t;

#ifdef __cplusplus
}
#endif

#endif /* ASSG_TYPES_H */
