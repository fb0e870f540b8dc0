/**
 * \file smithpid.h
 * \brief PID with a filtered Smith predictor for a known loop delay, in the
 *        form that rejects a step load on an integrating plant.
 *
 * Plant model: P(s) = G_n(s) e^(-theta s), G_n = Kv / (s (tau_m s + 1)), theta = d T
 * (d control periods).  The PID (pid.h) acts on r and the predicted output
 *
 *   y_p = F_r y + S u,   S = G_n (1 - F_r z^-d)   (the filtered Smith predictor
 *        of Normey-Rico & Camacho, "A unified approach to design dead-time
 *        compensators for stable and integrative processes with dead-time",
 *        IEEE TAC 47(2), 2002, and "Control of Dead-time Processes",
 *        Springer 2007: F_r(1) = 1 and, for an integrating G_n, S stable
 *        with S(1) = 0)
 *
 * with the first-order predictor filter that meets those conditions on the
 * sampling grid (derived in docs/controller.md, "Smith-predictor PID"), pole
 * c = exp(-T / t_f):
 *
 *   F_r(z) = 1 + d (1 - c) (1 - z^-1) / (1 - c z^-1)
 *
 * F_r(1) = 1 and d/dz (F_r z^-d) = 0 at z = 1, so 1 - F_r z^-d has a double zero
 * at z = 1: it cancels the model's integrator and makes S(1) = 0, hence zero
 * steady error under a constant load at the plant input (the continuous
 * counterpart is Normey-Rico's F_r = (1 + (t_f + theta) s) / (1 + t_f s)).
 * The classic Smith predictor (F_r = 1) has S(1) = Kv theta and leaves the
 * steady error Kv theta q for an input load q.
 *
 * Realisation (stable: no state ramps under a constant load).  G_n splits into
 * Kv T / (z - 1) (ZOH of Kv / s) and the lag l(k+1) = a l(k) - Kv tau_m (1 - a) u(k),
 * a = exp(-T / tau_m); then
 *
 *   y_p(k) = y(k) + Kv T sum_{j=1..d} u(k-j) + l(k) - l(k-d) + p(k)
 *   p(k)   = c p(k-1) + d (1 - c) [(y(k) - y(k-1)) - Kv T u(k-d-1) - (l(k-d) - l(k-d-1))]
 *
 * (the first line is the classic predictor y + yhat(k) - yhat(k-d) written
 * without the model's integrator; p is (F_r - 1) applied to the prediction error
 * y - yhat(k-d), through its increments).  u is the command after the output
 * limits.  With d = 0 the step is exactly assg_pid_step (y_p = y).  y_p is
 * clamped to the PID's measurement range, the loop's extended range.
 */
#ifndef ASSG_SMITHPID_H
#define ASSG_SMITHPID_H

#include <stdint.h>
#include "assg/scalar.h"
#include "assg/status.h"
#include "assg/types.h"
#include "assg/pid.h"

#ifdef __cplusplus
extern "C" {
#endif

/** Largest loop delay in control periods: the size of the instance's static buffers
 *  (two of ASSG_SMITHPID_DELAY_MAX + 1 values); the step costs O(d). */
#define ASSG_SMITHPID_DELAY_MAX 32u

/** \brief Smith-predictor PID configuration. */
typedef struct {
    assg_pid_cfg_t pid;       /*!< the PID on (r, y_p): period, limits, ranges, derivative filter, gains;
                                   the step checks y against pid.loop's [y_min, y_max] as every controller */
    assg_real_t kv;           /*!< model gain Kv [y units / s per u unit], > 0, Kv T < 16 */
    assg_real_t tau_m;        /*!< model lag tau_m [s], >= 0 (0: a pure integrator) */
    assg_real_t t_f;          /*!< predictor filter time constant [s], >= 0 (0: c = 0) */
    uint32_t delay;           /*!< loop delay d [control periods], 0 .. ASSG_SMITHPID_DELAY_MAX */
} assg_smithpid_cfg_t;

/** \brief What one step computed. */
typedef struct {
    assg_real_t y_p;          /*!< predicted output the PID saw */
    assg_real_t y_sp;         /*!< classic Smith term Kv T sum u + l(k) - l(k-d) */
    assg_real_t p;            /*!< filter term p(k) */
    assg_pid_info_t pid;      /*!< the PID's step (e = r - y_p) */
} assg_smithpid_info_t;

/** \brief Instance: all state lives here, owned by the caller. */
typedef struct {
    assg_pid_t pid;           /*!< the PID on the predicted output (ranges widened to the extended range) */
    assg_loop_t meas;         /*!< the caller's loop: the checks of r and y, the safe output */
    assg_coef_t kvt;          /*!< Kv T */
    assg_coef_t a;            /*!< exp(-T / tau_m) */
    assg_coef_t gl;           /*!< Kv tau_m (1 - a) */
    assg_coef_t c;            /*!< exp(-T / t_f) */
    assg_real_t kq;           /*!< d (1 - c) */
    uint32_t d;               /*!< delay [periods] */
    uint32_t head;            /*!< index of u(k-1), l(k-1) in the rings */
    assg_acc_t l;             /*!< lag state l(k) */
    assg_real_t p;            /*!< filter state */
    assg_real_t y_prev;       /*!< y(k-1) */
    uint8_t primed;           /*!< 0 until the first sample after a reset */
    assg_real_t u_hist[ASSG_SMITHPID_DELAY_MAX + 1u]; /*!< u(k-1) .. u(k-d-1) (ring) */
    assg_real_t l_hist[ASSG_SMITHPID_DELAY_MAX + 1u]; /*!< l(k-1) .. l(k-d-1) (ring) */
    uint32_t magic;           /*!< set by init */
} assg_smithpid_t;

/**
 * \brief Validate \p cfg and initialise \p s.
 * \return ASSG_OK; ASSG_ERR_NULL; ASSG_ERR_CONFIG (the PID's configuration, kv <= 0, tau_m < 0,
 *  t_f < 0, non-finite, delay > ASSG_SMITHPID_DELAY_MAX); ASSG_ERR_OVERFLOW (Kv T or Kv tau_m (1 - a)
 *  >= 16 in the coefficient format, d (1 - c) out of range, or, float build, the envelope).
 */
int assg_smithpid_init(assg_smithpid_t *s, const assg_smithpid_cfg_t *cfg);
/** \brief Clear the PID and the predictor (model at rest, no past commands). */
int assg_smithpid_reset(assg_smithpid_t *s);
/**
 * \brief One control step.
 * \return ASSG_OK, or an error (ASSG_ERR_NULL, ASSG_ERR_STATE, ASSG_ERR_NONFINITE, ASSG_ERR_RANGE)
 *  with *u the safe output and the instance unchanged.
 */
int assg_smithpid_step(assg_smithpid_t *s, assg_real_t r, assg_real_t y, assg_real_t *u,
                       assg_smithpid_info_t *info);

#ifdef __cplusplus
}
#endif

#endif /* ASSG_SMITHPID_H */
