/**
 * \file sgp.h
 * \brief Smart grey predictor (SGP): GM1 predicts the output at t + delta
 *        with a fuzzy-adapted step; GM2 predicts the residual of GM1 and
 *        gives the compensation term.
 *
 * Each sample k (the order of eqs. 33-41; docs/controller.md, "The use of the prediction"):
 *  1. residual eps(k) = y(k) - yhat(k | k-1), the one-step GM1 prediction made
 *     at k-1 (eq. 34); it enters the GM2 window (eq. 33);
 *  2. y(k) enters the GM1 window (eq. 24);
 *  3. delta_AS = APS(e / e_scale, de / de_scale)       (Table 1, e = r - y);
 *     gamma    = AEF(eps / r_scale, deps / dr_scale)   (Table 2);
 *     delta(k) = gamma delta(k-1) + (1 - gamma) delta_AS  (eq. 32);
 *  4. GM1 fit (eqs. 25-29), yhat(k + delta) and yhat(k + 1) (eqs. 30-31);
 *  5. GM2 fit (eqs. 35-38), epshat(k + 1) (eqs. 39-40);
 *     du = clamp(k_SG epshat(k + 1), +-comp_limit)   (eq. 41);
 *  6. the reference is carried to the same horizon,
 *     rhat = r + preview delta (r(k) - r(k-1)),
 * and the ASPID then acts on (rhat, yhat): the classic grey-prediction
 * control scheme, where the controller sees the predicted output.
 * Until a window is full, or when a fit fails, the SGP falls back to
 * yhat = y (delta has no effect) and du = 0, and reports it.
 *
 * Forecast bound (not in the paper; docs/controller.md, "Input bounds"): both GM1
 * predictions are clamped to [lo, hi] and the GM2 prediction to +-(hi - lo), the
 * bound of the residual, in both builds alike; a prediction that left the number
 * range or the growth limit (ASSG_ERR_RANGE from gm11) is clamped the same way.
 * For assg_sgp_step [lo, hi] is [ASSG_SGP_IN_MIN, ASSG_SGP_IN_MAX], which r and y
 * must lie in (ASSG_ERR_RANGE); the ASSG uses its extended measurement range.
 *
 * Not in the paper: pred_weight w scales the prediction the controller sees,
 * yhat = y + w (yhat_GM1 - y).  w = 1 is the paper's scheme; w = 0 switches
 * the predictor off exactly (yhat = y), so that with preview = 0 and
 * k_SG = 0 the ASSG is its ASPID, which a tuner and an ablation need.
 * Set it explicitly: a configuration cleared with memset or `= {0}` has w = 0,
 * the predictor off.
 *
 * Ramp-in: the predictor does not switch on at once.  With j the number of
 * consecutive good GM1 predictions and w1 = min(j, R) / R, the controller
 * sees yhat = y + w1 (yhat_GM1 - y), and the AEF output that enters eq. 32
 * is gamma = gamma_L + w1 (gamma_AEF - gamma_L) (gamma_L is the AEF's value
 * for a zero residual, i.e. its value before the first prediction); with j
 * good GM2 predictions, du = clamp(w2 k_SG epshat), w2 = min(j, R) / R.
 * R = ASSG_SGP_RAMP samples.  A failed fit sets its weight back to 0 (the
 * fall-back above).  Without the ramp, the first residual turned gamma from
 * gamma_L to gamma_ES in one sample, delta jumped by ~8 samples and the
 * command by ~75 rpm at the moment the GM1 window filled (docs/controller.md).
 */
#ifndef ASSG_SGP_H
#define ASSG_SGP_H

#include <stdint.h>
#include "assg/scalar.h"
#include "assg/status.h"
#include "assg/gm11.h"

#ifdef __cplusplus
extern "C" {
#endif

#define ASSG_SGP_RAMP 16u       /*!< samples over which the prediction and the compensation are blended in (a power of 2) */
/** The input range of assg_sgp_step, and its forecast bound: the range of the fixed build's assg_real_t
 *  (Q16.16), in both builds.  The ASSG uses the tighter bound of its measurement range (assg_ctrl.h). */
#define ASSG_SGP_IN_MIN ASSG_R(-32768.0)
#define ASSG_SGP_IN_MAX ASSG_R(32767.9999847412109375)

/** \brief SGP configuration. */
typedef struct {
    assg_gm11_cfg_t gm1;        /*!< output predictor window */
    assg_gm11_cfg_t gm2;        /*!< residual predictor window */
    uint32_t dt_us;             /*!< sample period [us] */
    assg_real_t delta_min;      /*!< APS output ES centre [samples], > 0 */
    assg_real_t delta_max;      /*!< APS output EL centre [samples], <= 32; ES..EL evenly spaced */
    assg_real_t delta_init;     /*!< delta(0), in [delta_min, delta_max] */
    assg_real_t gamma_c[4];     /*!< AEF output centres ES, S, M, L, ascending in [0, 1) */
    assg_real_t e_scale;        /*!< APS input 1 is e / e_scale, > 0 */
    assg_real_t de_scale;       /*!< APS input 2 is de / de_scale, > 0 */
    assg_real_t r_scale;        /*!< AEF input 1 is eps / r_scale, > 0 */
    assg_real_t dr_scale;       /*!< AEF input 2 is (eps(k) - eps(k-1)) / dt / dr_scale, > 0 */
    assg_real_t de_tau;         /*!< low-pass time constant of de [s], >= 0 */
    assg_real_t k_sg;           /*!< compensation gain k_SG of eq. 41 (any sign) */
    assg_real_t comp_limit;     /*!< |du| <= comp_limit, >= 0 */
    assg_real_t preview;        /*!< reference extrapolation weight in [0, 1] */
    assg_real_t pred_weight;    /*!< weight of the prediction in yhat, in [0, 1]: 1 the paper, 0 off (not in the paper) */
} assg_sgp_cfg_t;

/** \brief What one SGP step computed. */
typedef struct {
    assg_real_t delta;          /*!< prediction step used [samples] (eq. 32) */
    assg_real_t delta_as;       /*!< APS output */
    assg_real_t gamma;          /*!< AEF output as used in eq. 32 (blended from gamma_L while the ramp runs) */
    assg_real_t y_hat;          /*!< the output the controller sees: y + w1 (yhat(k + delta) - y), y when not ready */
    assg_real_t r_hat;          /*!< reference carried to k + delta */
    assg_real_t resid;          /*!< eps(k) = y(k) - yhat(k | k-1) (eq. 34) */
    assg_real_t resid_hat;      /*!< epshat(k + 1) from GM2 */
    assg_real_t du;             /*!< compensation (eq. 41), times the ramp weight w2 */
    int8_t gm1_status;          /*!< status of the GM1 fit this step */
    int8_t gm2_status;          /*!< status of the GM2 fit this step */
} assg_sgp_info_t;

/** \brief SGP instance. */
typedef struct {
    assg_gm11_t gm1;            /*!< output model */
    assg_gm11_t gm2;            /*!< residual model */
    assg_real_t delta_c[5];     /*!< APS output centres ES..EL; delta_c[0] = delta_min, delta_c[4] = delta_max */
    assg_real_t gamma_c[4];     /*!< AEF output centres ES..L */
    assg_real_t delta;          /*!< current step */
    assg_real_t delta_init;     /*!< delta after a reset */
    assg_real_t inv_e_scale, inv_de_scale, inv_r_scale, inv_dr_scale;
    assg_real_t inv_dt;         /*!< 1/dt */
    assg_real_t de_alpha;       /*!< filter gain of de */
    assg_real_t k_sg, comp_limit, preview;
    assg_real_t pred_weight;    /*!< weight of the prediction in yhat (not in the paper) */
    assg_real_t prev_e;         /*!< e(k-1) */
    assg_real_t de;             /*!< filtered de/dt */
    assg_real_t prev_r;         /*!< r(k-1) */
    assg_real_t prev_resid;     /*!< eps(k-1) */
    assg_real_t y_hat1;         /*!< yhat(k+1 | k), for the next residual */
    uint8_t have_y_hat1;        /*!< y_hat1 is valid */
    uint8_t primed;             /*!< 0 until the first sample */
    uint8_t ramp1;              /*!< consecutive good GM1 predictions, saturating at ASSG_SGP_RAMP (weight of the prediction) */
    uint8_t ramp2;              /*!< consecutive good GM2 predictions, saturating at ASSG_SGP_RAMP (weight of du) */
    assg_sat_t sat;             /*!< format saturations */
    uint32_t magic;             /*!< set by init */
} assg_sgp_t;

/** \brief Validate \p cfg and initialise. */
int assg_sgp_init(assg_sgp_t *s, const assg_sgp_cfg_t *cfg);
/** \brief Empty both windows and restart delta from delta_init. */
int assg_sgp_reset(assg_sgp_t *s);
/**
 * \brief One sample.
 * \param r reference, \param y measurement (finite, checked by the caller's range check),
 * \param y_hat predicted output for the controller, \param r_hat reference at the same horizon,
 * \param du compensation to add to the command, \param info optional telemetry.
 * \return ASSG_OK (the fall-backs are normal operation, reported in info), or
 *         ASSG_ERR_NULL / ASSG_ERR_STATE / ASSG_ERR_NONFINITE / ASSG_ERR_RANGE (r or y outside
 *         [ASSG_SGP_IN_MIN, ASSG_SGP_IN_MAX]) with y_hat = y, r_hat = r, du = 0 and the state unchanged.
 */
int assg_sgp_step(assg_sgp_t *s, assg_real_t r, assg_real_t y, assg_real_t *y_hat,
                  assg_real_t *r_hat, assg_real_t *du, assg_sgp_info_t *info);

/* Internal (the ASSG): the step for checked, finite r and y with the forecast bound [lo, hi]
 * (lo <= y <= hi); it cannot fail. */
void assg__sgp_step_in(assg_sgp_t *s, assg_real_t r, assg_real_t y, assg_real_t lo, assg_real_t hi,
                       assg_real_t *y_hat, assg_real_t *r_hat, assg_real_t *du, assg_sgp_info_t *info);
#if !ASSG_FIXED
/* Internal, float build: the envelope (docs/controller.md) of the initialised instance for |r| <= rb,
 * |y| <= yb.  ASSG_OK or ASSG_ERR_OVERFLOW. */
int assg__sgp_envelope(const assg_sgp_t *s, float rb, float yb);
#endif

#ifdef __cplusplus
}
#endif

#endif /* ASSG_SGP_H */
