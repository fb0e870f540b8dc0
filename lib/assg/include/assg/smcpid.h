/**
 * \file smcpid.h
 * \brief Sliding-mode PID (SMCPID): a PID equivalent control plus a
 *        boundary-layer switching term on an integral sliding surface.
 *
 *   S     = de + c1 e + c0 int(e)            (eqs. 7-9; Hurwitz: s^2 + c1 s + c0)
 *   u_eq  = kp e + ki int(e) + kd de         (eq. 16)
 *   u_sw  = k_max sat(S / beta)              (eqs. 22-23)
 *   u     = clamp(u_eq + u_sw + u_add)       (eq. 15)
 *
 * de is the filtered derivative of (w r - y) (see assg_loop_cfg_t); with
 * w = 1 it is the error derivative of eq. 9.  int(e) is clamped to
 * +-integ_limit and frozen while the output is clipped in the direction of e.
 */
#ifndef ASSG_SMCPID_H
#define ASSG_SMCPID_H

#include <stdint.h>
#include "assg/scalar.h"
#include "assg/status.h"
#include "assg/types.h"

#ifdef __cplusplus
extern "C" {
#endif

/** \brief SMCPID configuration. */
typedef struct {
    assg_loop_cfg_t loop;     /*!< period, limits, derivative filter */
    assg_real_t kp;           /*!< proportional gain, >= 0 */
    assg_real_t ki;           /*!< integral gain, >= 0 */
    assg_real_t kd;           /*!< derivative gain, >= 0 */
    assg_real_t c1;           /*!< sliding-surface weight of e [1/s], > 0 */
    assg_real_t c0;           /*!< sliding-surface weight of int(e) [1/s^2], > 0 */
    assg_real_t k_max;        /*!< switching gain (output units), >= 0 */
    assg_real_t beta;         /*!< boundary-layer width (units of S), > 0 */
    assg_real_t integ_limit;  /*!< bound on |int(e)| [error units * s], > 0 */
} assg_smcpid_cfg_t;

/** \brief What one SMCPID step computed. */
typedef struct {
    assg_real_t e;            /*!< error r - y */
    assg_real_t de;           /*!< filtered derivative */
    assg_real_t ie;           /*!< int(e) */
    assg_real_t s;            /*!< sliding variable S (eq. 9) */
    assg_real_t u_pid;        /*!< equivalent control (eq. 16) */
    assg_real_t u_sw;         /*!< switching control (eq. 23) */
    assg_real_t u_add;        /*!< additive input (SGP compensation in ASSG) */
    assg_real_t u_raw;        /*!< sum before the output limits */
    assg_real_t u;            /*!< command */
    assg_real_t kp, ki, kd;   /*!< gains used in this step */
    int8_t sat_dir;           /*!< +1/-1 if clipped at u_max/u_min */
} assg_smcpid_info_t;

/** \brief SMCPID instance. */
typedef struct {
    assg_loop_t loop;         /*!< error dynamics */
    assg_acc_t kp, ki, kd;    /*!< gains (accumulator format, so ASPID can adapt them finely) */
    assg_real_t c1, c0;       /*!< sliding surface */
    assg_real_t k_max;        /*!< switching gain */
    assg_real_t inv_beta;     /*!< 1/beta */
    assg_acc_t ie;            /*!< int(e) */
    assg_real_t ie_lim;       /*!< integ_limit: |int(e)| <= ie_lim */
    uint32_t magic;           /*!< set by init */
} assg_smcpid_t;

/** \brief Validate \p cfg (including the Hurwitz condition c0 > 0, c1 > 0) and initialise. */
int assg_smcpid_init(assg_smcpid_t *s, const assg_smcpid_cfg_t *cfg);
/** \brief Clear int(e) and the derivative filter. */
int assg_smcpid_reset(assg_smcpid_t *s);
/** \brief One step; on error *u is the safe output and the state is unchanged. */
int assg_smcpid_step(assg_smcpid_t *s, assg_real_t r, assg_real_t y, assg_real_t *u, assg_smcpid_info_t *info);

/* Internal: shared validation and the step with an additive term; check_y = 0 skips the measurement range
 * check; info may be NULL, and info->kp, ki, kd are only written if gains != 0 (the ASPID needs the rest). */
int assg__smcpid_cfg_check(const assg_smcpid_cfg_t *cfg);
int assg__smcpid_step_ex(assg_smcpid_t *s, assg_real_t r, assg_real_t y, assg_real_t u_add,
                         int check_y, assg_real_t *u, assg_smcpid_info_t *info, int gains);
#if !ASSG_FIXED
/* Internal, float build: the envelope (docs/controller.md) of the initialised instance s with the
 * gains k (kp, ki, kd; for ASPID their upper bounds), |r| <= rb, |y| <= yb, |u_add| <= u_add and,
 * if eta is not NULL, the adaptation of eq. 21 with the rates eta[3].  ASSG_OK or ASSG_ERR_OVERFLOW. */
int assg__smcpid_envelope(const assg_smcpid_t *s, const float k[3], const assg_coef_t *eta, float rb, float yb,
                          float u_add);
#endif

#ifdef __cplusplus
}
#endif

#endif /* ASSG_SMCPID_H */
