/**
 * \file ecu_params.h
 * \brief The ECU's parameter set: one page per controller (gains and
 *        limits), the reference generator, the monitors and the task.
 *
 * Defaults are compiled in.  The controller pages come from the same files
 * as the SIL's (params/ctl_<controller>.ini, through the generated header
 * ecu_param_defaults.h), the sinusoid and trapezoid defaults from
 * scenarios/sine.ini and scenarios/trapezoid.ini; the task, monitor and
 * rate-limit defaults are firmware choices documented in docs/firmware.md.
 *
 * Every parameter has a descriptor (name, page, type, range, default).  A
 * write goes through ecu_params_write(): the value is range-checked, applied
 * to a shadow copy, the whole set is validated (cross-checks and the
 * library's own *_init on a scratch instance) and only then committed; a
 * rejected write leaves the old value in place.
 *
 * In the non-volatile store each page is one NV page: a header (magic,
 * schema CRC of the page's descriptors, page id, length), the page struct and
 * a CRC-32 of both.  A blank, short, corrupt, foreign or invalid page falls
 * back to its defaults and is counted (ecu_nv_report_t).
 */
#ifndef ECU_PARAMS_H
#define ECU_PARAMS_H

#include <stdint.h>

#include "assg/scalar.h"
#include "hal.h"
#include "ecu_status.h"

#ifdef __cplusplus
extern "C" {
#endif

/** \brief The controllers (values of task.controller): the paper's four, then issue 20's baselines. */
typedef enum {
    ECU_CTL_PID = 0,
    ECU_CTL_FPID = 1,
    ECU_CTL_SMCPID = 2,
    ECU_CTL_ASSG = 3,
    ECU_CTL_PID_FF = 4,
    ECU_CTL_ASSG_FF = 5,
    ECU_CTL_ADRC = 6,
    ECU_CTL_SMITHPID = 7,
    ECU_CTL_COUNT = 8
} ecu_ctl_kind_t;

/**
 * Stroke of the actuator [mm]: Table 3, HJ020, length of stroke 0.5 m
 * (params/eha_default.ini [cylinder] stroke_m; tests/firmware/test_params_sil.c checks
 * that the two agree).  The reference page's shapes must stay inside it (ecu_params_validate),
 * and the reference generator refuses levels outside [0, ECU_STROKE_MM] (ecu_ref.h).
 */
#define ECU_STROKE_MM 500.0

/**
 * The largest command limit a controller page accepts, loop.u_max_rpm in [1, ECU_U_MAX_RPM_LIMIT]
 * [rpm]: also the bound of the output check before the HAL (ecu_app.c, FAULT CommandInvalid).
 */
#define ECU_U_MAX_RPM_LIMIT 3000.0

/** \brief Reference generator modes (values of ref.mode). */
typedef enum {
    ECU_REF_HOLD = 0,          /*!< hold the position where RUN started (or the commanded level) */
    ECU_REF_STEP = 1,          /*!< go to ref.step_mm, shaped by the rate limits */
    ECU_REF_RAMP = 2,          /*!< go to ref.ramp_target_mm at ref.ramp_rate_mm_s */
    ECU_REF_SINE = 3,          /*!< the paper's sinusoid: offset + amplitude sin(2 pi f t + phase) */
    ECU_REF_TRAPEZOID = 4,     /*!< the paper's trapezoid */
    ECU_REF_STREAM = 5,        /*!< set-points streamed by the protocol layer (CAN) */
    ECU_REF_IDENT = 6,         /*!< identification: a linear chirp around a working point (ecu_ref.h) */
    ECU_REF_MODE_COUNT = 7
} ecu_ref_mode_t;

/** \brief Parameter pages. */
typedef enum {
    ECU_PAGE_TASK = 0,
    ECU_PAGE_MON = 1,
    ECU_PAGE_REF = 2,
    ECU_PAGE_PID = 3,
    ECU_PAGE_FPID = 4,
    ECU_PAGE_SMCPID = 5,
    ECU_PAGE_ASSG = 6,
    ECU_PAGE_CAN = 7,
    ECU_PAGE_PID_FF = 8,
    ECU_PAGE_ASSG_FF = 9,
    ECU_PAGE_ADRC = 10,
    ECU_PAGE_SMITHPID = 11,
    ECU_PAGE_COUNT = 12
} ecu_page_id_t;

/** \brief [loop] of params/ctl_*.ini: the limits every controller shares. */
typedef struct {
    assg_real_t u_max_rpm;     /*!< |command| limit; u_min = -u_max */
    assg_real_t d_tau_s;       /*!< derivative filter time constant */
    assg_real_t d_ref_weight;  /*!< derivative acts on w r - y */
    assg_real_t y_min_mm;      /*!< lowest measurement the controller accepts */
    assg_real_t y_max_mm;      /*!< highest measurement the controller accepts */
} ecu_p_loop_t;

/** \brief params/ctl_pid.ini */
typedef struct {
    ecu_p_loop_t loop;
    assg_real_t kp, ki, kd;
    assg_real_t i_max_rpm;     /*!< integrator limit; i_min = -i_max */
} ecu_page_pid_t;

/** \brief params/ctl_fpid.ini */
typedef struct {
    ecu_page_pid_t pid;        /*!< nominal PID */
    assg_real_t e_scale_mm, de_scale_mm_s;
    assg_real_t dkp_max, dki_max, dkd_max;
} ecu_page_fpid_t;

/** \brief params/ctl_smcpid.ini */
typedef struct {
    ecu_p_loop_t loop;
    assg_real_t kp, ki, kd;
    assg_real_t c1, c0;
    assg_real_t k_max_rpm, beta, integ_limit;
} ecu_page_smcpid_t;

/** \brief params/ctl_assg.ini */
typedef struct {
    ecu_page_smcpid_t smc;     /*!< nominal ASPID */
    assg_coef_t eta_p, eta_i, eta_d;
    assg_real_t kp_min, kp_max, ki_min, ki_max, kd_min, kd_max;
    assg_real_t s_dead;
    assg_coef_t leak;
    uint32_t law;              /*!< ASSG_ASPID_LAW_EQ21 (0) or ASSG_ASPID_LAW_SIGMA (1) */
    assg_coef_t sigma_p, sigma_i, sigma_d;
    uint32_t gm1_n;
    assg_real_t gm1_level_mm;
    uint32_t gm2_n;
    assg_real_t gm2_level_mm;
    assg_real_t delta_min, delta_max, delta_init;
    assg_real_t gamma_es, gamma_s, gamma_m, gamma_l;
    assg_real_t e_scale_mm, de_scale_mm_s, r_scale_mm, dr_scale_mm_s;
    assg_real_t de_tau_s, k_sg, comp_limit_rpm, preview;
} ecu_page_assg_t;

/** \brief [ff] of params/ctl_pid_ff.ini and ctl_assg_ff.ini: the reference feedforward (feedforward.h). */
typedef struct {
    assg_real_t k_v_rpm_per_mm_s;   /*!< velocity gain */
    assg_real_t k_a_rpm_per_mm_s2;  /*!< acceleration gain */
    assg_real_t rd_max_mm_s;        /*!< largest |r'| accepted */
    assg_real_t rdd_max_mm_s2;      /*!< largest |r''| accepted */
} ecu_p_ff_t;

/** \brief params/ctl_pid_ff.ini */
typedef struct {
    ecu_page_pid_t pid;        /*!< the PID */
    ecu_p_ff_t ff;
} ecu_page_pid_ff_t;

/** \brief params/ctl_assg_ff.ini */
typedef struct {
    ecu_page_assg_t assg;      /*!< the ASSG controller */
    ecu_p_ff_t ff;
} ecu_page_assg_ff_t;

/** \brief params/ctl_adrc.ini (its loop's d_tau_s and d_ref_weight have no id: ADRC does not use them) */
typedef struct {
    ecu_p_loop_t loop;
    assg_real_t omega_c_rad_s, omega_o_rad_s, b0_mm_s2_per_rpm;
    assg_real_t rd_max_mm_s, rdd_max_mm_s2;
} ecu_page_adrc_t;

/** \brief params/ctl_smithpid.ini */
typedef struct {
    ecu_page_pid_t pid;        /*!< the PID on the predicted output */
    assg_real_t kv_mm_s_per_rpm, tau_m_s, t_f_s;
    uint32_t delay_periods;    /*!< loop delay [control periods], 0 .. ASSG_SMITHPID_DELAY_MAX */
} ecu_page_smithpid_t;

/** \brief The control task and the mode transitions. */
typedef struct {
    uint32_t period_us;        /*!< control period (1000 = 1 kHz) */
    uint32_t controller;       /*!< ecu_ctl_kind_t used in RUN */
    assg_real_t idle_ramp_rpm_per_ms;     /*!< RUN -> IDLE: the command ramps to 0 at this rate */
    assg_real_t fault_ramp_rpm_per_ms;    /*!< FAULT: quick stop to 0 at this rate */
    assg_real_t bumpless_rpm_per_ms;      /*!< a transfer offset decays at this rate */
    uint32_t init_samples;     /*!< valid sensor samples INIT needs before IDLE */
} ecu_page_task_t;

/** \brief The monitors. */
typedef struct {
    assg_real_t pos_min_mm, pos_max_mm; /*!< valid sensor range */
    assg_real_t rate_max_mm_s;          /*!< fastest physically possible motion (plus noise) */
    uint32_t stuck_ms;                  /*!< no change for this long while commanding ... */
    assg_real_t stuck_u_min_rpm;        /*!< ... at least this speed: SENSOR_STUCK */
    assg_real_t follow_max_mm;          /*!< following error limit in RUN ... */
    uint32_t follow_ms;                 /*!< ... exceeded for this long: FOLLOWING */
    uint32_t overrun_limit;             /*!< consecutive overruns that make a FAULT (0: never) */
} ecu_page_mon_t;

/** \brief The reference generator. */
typedef struct {
    uint32_t mode;                      /*!< ecu_ref_mode_t used when RUN starts */
    assg_real_t v_max_mm_s;             /*!< rate limit of the reference (0: off) */
    assg_real_t a_max_mm_s2;            /*!< acceleration limit of the reference (0: off) */
    assg_real_t sine_offset_mm, sine_amplitude_mm, sine_freq_hz, sine_phase_rad;
    assg_real_t trap_low_mm, trap_high_mm;
    assg_real_t trap_start_s, trap_rise_s, trap_hold_high_s, trap_fall_s, trap_hold_low_s;
    assg_real_t step_mm;
    assg_real_t ramp_target_mm, ramp_rate_mm_s;
    uint32_t stream_timeout_ms;         /*!< a streamed set-point older than this is stale */
    /* appended (issue 21): the identification chirp, ECU_REF_IDENT */
    assg_real_t ident_offset_mm;        /*!< working point */
    assg_real_t ident_amplitude_mm;     /*!< amplitude of the chirp */
    assg_real_t ident_f0_hz;            /*!< frequency at the start */
    assg_real_t ident_f1_hz;            /*!< frequency at the end (>= ident_f0_hz) */
    assg_real_t ident_duration_s;       /*!< length of the sweep; then the working point is held */
} ecu_page_ref_t;

/** \brief The CAN protocol layer (docs/can.md): node, master timeout, telemetry periods. */
typedef struct {
    uint32_t node_id;                   /*!< 1..31: every CAN ID is its message's base + node_id */
    uint32_t master_timeout_ms;         /*!< RUN without a valid master frame for this long: FAULT (0: off) */
    uint32_t telem_fast_ms;             /*!< TelemetryFast period (0: off) */
    uint32_t telem_ctl_ms;              /*!< ControlGains/Sliding/Predictor and Pressures period (0: off) */
    uint32_t status_ms;                 /*!< Status period (0: off) */
    uint32_t heartbeat_ms;              /*!< CANopen heartbeat producer time (0: off) */
    uint32_t diag_ms;                   /*!< Diagnostics period, all pages (0: off) */
} ecu_page_can_t;

/** \brief The whole parameter set (plain data: copy it with `=`). */
typedef struct {
    ecu_page_task_t task;
    ecu_page_mon_t mon;
    ecu_page_ref_t ref;
    ecu_page_pid_t pid;
    ecu_page_fpid_t fpid;
    ecu_page_smcpid_t smcpid;
    ecu_page_assg_t assg;
    ecu_page_can_t can;
    ecu_page_pid_ff_t pid_ff;
    ecu_page_assg_ff_t assg_ff;
    ecu_page_adrc_t adrc;
    ecu_page_smithpid_t smithpid;
} ecu_params_t;

/** \brief Type of a parameter's value. */
typedef enum {
    ECU_PT_REAL = 0,           /*!< assg_real_t (signals, gains, limits) */
    ECU_PT_COEF = 1,           /*!< assg_coef_t (adaptation rates, leakage: below Q16.16's resolution) */
    ECU_PT_U32 = 2             /*!< uint32_t (periods, counts, enums) */
} ecu_param_type_t;

/** \brief A parameter value; the member in use follows the parameter's type. */
typedef union {
    assg_real_t r;
    assg_coef_t c;
    uint32_t u;
} ecu_pval_t;

/* Parameter names cost about 2.5 KiB of flash.  The target images leave them
 * out (-DECU_PARAM_NAMES=0): on the wire a parameter is its id (the index of
 * the table), and the names live in the DBC (firmware/can/assg.dbc), the host
 * tools and the host builds. */
#ifndef ECU_PARAM_NAMES
#define ECU_PARAM_NAMES 1
#endif

/** \brief What describes one parameter (a const table in flash). */
typedef struct {
#if ECU_PARAM_NAMES
    const char *name;          /*!< "page.section.key", e.g. "assg.pid.kp" */
#endif
    uint8_t page;              /*!< ecu_page_id_t */
    uint8_t type;              /*!< ecu_param_type_t */
    uint16_t offset;           /*!< byte offset in the page struct */
    ecu_pval_t lo, hi;         /*!< closed range */
    ecu_pval_t def;            /*!< default */
} ecu_param_desc_t;

/** \brief What a load or a save did, page by page. */
typedef struct {
    uint8_t loaded;            /*!< pages taken from the store */
    uint8_t blank;             /*!< pages never written (defaults, not an error) */
    uint8_t crc_errors;        /*!< pages whose CRC failed (defaults) */
    uint8_t foreign;           /*!< pages of another layout, page id or build (defaults) */
    uint8_t invalid;           /*!< pages with a good CRC whose values failed validation (defaults) */
    uint8_t io_errors;         /*!< pages the HAL could not read or write */
    uint8_t saved;             /*!< pages written by a save */
    uint16_t failed_pages;      /*!< load: bit n set when page n fell back to its defaults for an error
                                    (io_errors, crc_errors, foreign, invalid); blank pages are not errors */
} ecu_nv_report_t;

/** Largest NV image of one page (header + payload + CRC); nv_page_size must be at least this. */
#define ECU_NV_HDR_BYTES 12u
#define ECU_NV_IMAGE_MAX (ECU_NV_HDR_BYTES + (uint32_t)sizeof(ecu_page_assg_ff_t) + 4u) /* the largest page */

/** Number of parameters (the size of the descriptor table). */
uint32_t ecu_param_count(void);
/** \brief Descriptor of parameter \p id (0 .. ecu_param_count()-1). */
int ecu_param_desc(uint32_t id, const ecu_param_desc_t **desc);
/** Id of task.controller (the table's order is part of the CAN protocol). */
#define ECU_PID_TASK_CONTROLLER 1u
/** Id of can.node_id. */
#define ECU_PID_CAN_NODE_ID 111u

/** \brief Find a parameter by its name (ECU_ERR_ARG when unknown, or when the
 *         build leaves the names out: ECU_PARAM_NAMES=0). */
int ecu_param_find(const char *name, uint32_t *id);

/**
 * Distance [mm] the reference keeps from each end of the stroke.  With the default
 * limits (ref.v_max_mm_s 1000, ref.a_max_mm_s2 1000) a step to the window's edge
 * overshoots it by at most 0.84 mm on the plant of the virtual ECU (ASSG; PID,
 * FPID, SMCPID 0.62-0.68 mm), and the scenario's 150 N load pulses move a held piston
 * by at most 0.3 mm: 1.2 mm together.  5 mm is four times that, for a slower plant and
 * for a_max up to 5000 mm/s^2 (3.6 mm overshoot); it keeps the piston off the
 * penalty end stops at 0 and 500 mm and inside the sensor window of the monitors
 * (mon.pos_min_mm, mon.pos_max_mm: -10 and 510 mm).  A raw step (a_max = 0) overshoots
 * by up to 22 mm (a 50 mm step at 1000 mm/s) and can still reach them.
 */
#define ECU_REF_MARGIN_MM 5.0

/**
 * Share [%] of ref.v_max_mm_s and ref.a_max_mm_s2 a sinusoid may need for itself
 * (ecu_params_sine_ok): the rest is the authority with which the limiter joins it.
 */
#define ECU_REF_SHARE_PCT 90u

/**
 * \brief The sinusoid's own peak speed A 2 pi f and acceleration A (2 pi f)^2 (saturated).
 * \return ECU_OK, ECU_ERR_NULL
 */
int ecu_params_sine_peaks(assg_real_t amplitude_mm, assg_real_t freq_hz, assg_real_t *v_peak, assg_real_t *a_peak);

/**
 * \brief Whether the page's sinusoid is feasible: its own peak speed and acceleration are
 *        at most ECU_REF_SHARE_PCT of v_max and a_max (a limit of 0 is off).
 * \return 1 if it is, else 0 (the parameter set is refused)
 */
int ecu_params_sine_ok(const ecu_page_ref_t *cfg);

/**
 * \brief Whether the identification chirp is feasible: ident_f0_hz <= ident_f1_hz, and its peak
 *        speed A w1 and acceleration A w1^2 + A 2 pi (f1 - f0) / T (w1 = 2 pi f1, T the
 *        duration) need at most ECU_REF_SHARE_PCT of v_max and a_max (a limit of 0 is off).
 * \return 1 if it is, else 0 (the parameter set is refused: ECU_REJ_INFEASIBLE)
 */
int ecu_params_ident_ok(const ecu_page_ref_t *cfg);

/** \brief Why the ECU refused a command, a reference, a set-point or a parameter write
 *         (Diagnostics page 8; ParamResponse Result Envelope and Infeasible). */
typedef enum {
    ECU_REJ_NONE = 0,
    ECU_REJ_RANGE = 1,      /*!< the value is outside its own range (parameter or signal) */
    ECU_REJ_WINDOW = 2,     /*!< a level or shape outside the reference window (ecu_params_ref_window) */
    ECU_REJ_INFEASIBLE = 3, /*!< the sinusoid needs more than ECU_REF_SHARE_PCT of v_max or a_max */
    ECU_REJ_STATE = 4,      /*!< not accepted in this mode or shape (a set-point while not streaming) */
    ECU_REJ_CONFIG = 5,     /*!< the controller or the monitors refuse the configuration */
    ECU_REJ_POSITION = 6,   /*!< in RUN: the present position or reference would leave the controller's range */
    ECU_REJ_COUNT = 7
} ecu_reject_t;

/**
 * \brief The window every commanded level and every shape must stay in:
 *        [max(0, mon.pos_min_mm, y_min + ECU_REF_MARGIN_MM), min(ECU_STROKE_MM, mon.pos_max_mm,
 *        y_max - ECU_REF_MARGIN_MM)], y_min and y_max of the controller task.controller selects
 *        (that controller faults outside its range; the margin is the overshoot's, ecu_ref.h).
 * \return ECU_OK, ECU_ERR_NULL
 */
int ecu_params_ref_window(const ecu_params_t *p, assg_real_t *lo, assg_real_t *hi);

/** \brief The [loop] limits of the selected controller (task.controller; an out-of-range kind: ASSG's).
 *  NULL if \p p is NULL. */
const ecu_p_loop_t *ecu_params_ctl_loop(const ecu_params_t *p);
/** \brief The measurement range [y_min, y_max] of the controller task.controller selects. */
int ecu_params_ctl_range(const ecu_params_t *p, assg_real_t *y_min, assg_real_t *y_max);

/** \brief Fill every page with its defaults. */
int ecu_params_defaults(ecu_params_t *p);
/** \brief Fill one page with its defaults. */
int ecu_params_page_defaults(ecu_params_t *p, uint32_t page);
/** \brief Read a value. */
int ecu_params_get(const ecu_params_t *p, uint32_t id, ecu_pval_t *v);

/**
 * \brief The controller module's check of a parameter set (ecu_ctl.h: ecu_ctl_check runs the
 *        library's init of controller \p kind on the work instance \p work).  The caller
 *        passes it: this module does not include ecu_ctl.h, which includes this header.
 */
typedef struct {
    int (*check)(void *work, uint32_t kind, const ecu_params_t *p); /*!< ECU_OK if kind's pages of p initialise */
    void *work;                                                    /*!< its work instance (an ecu_ctl_t) */
} ecu_params_check_t;

/**
 * \brief Check the whole set: every value inside its range, the cross-checks
 *        of every page, and every controller page accepted by the library's
 *        init at task.period_us (\p scratch: the controller module's check).
 * \param bad_page optional: the first page that failed
 * \return ECU_OK, ECU_ERR_NULL, ECU_ERR_RANGE or ECU_ERR_REJECTED
 */
int ecu_params_validate(const ecu_params_t *p, const ecu_params_check_t *scratch, uint32_t *bad_page);

/**
 * \brief Why \p p does not validate (call after ecu_params_validate failed).
 * \return an ecu_reject_t: ECU_REJ_RANGE, ECU_REJ_WINDOW, ECU_REJ_INFEASIBLE or ECU_REJ_CONFIG
 *         (ECU_REJ_NONE if it validates, or for NULL arguments)
 */
uint32_t ecu_params_reason(const ecu_params_t *p, const ecu_params_check_t *scratch);

/**
 * \brief Validated write with rollback: range check, then the new value is
 *        applied to \p shadow (a copy of \p live), the copy is validated, and
 *        only a valid copy is committed to \p live.
 * \param v the value, in the member of ecu_pval_t that the descriptor's type names
 * \return ECU_OK; ECU_ERR_NULL, ECU_ERR_ARG (unknown id), ECU_ERR_RANGE,
 *         ECU_ERR_REJECTED: in every error case \p live is unchanged.
 */
int ecu_params_write(ecu_params_t *live, ecu_params_t *shadow, const ecu_params_check_t *scratch, uint32_t id,
                     ecu_pval_t v);

/** \brief Bytes and address of one page inside \p p (for the store and for block transfers). */
int ecu_params_page_ref(const ecu_params_t *p, uint32_t page, const void **data, uint32_t *len);

/**
 * \brief Schema CRC of a page: CRC-32 of its descriptors (names, types,
 *        offsets), the page size and the number build.  A stored page with
 *        another schema CRC is foreign.
 */
uint32_t ecu_params_schema_crc(uint32_t page);

/**
 * \brief Load every page from the store; each page that is blank, unreadable,
 *        corrupt, foreign or invalid falls back to its defaults.
 * \param buf work buffer of at least ECU_NV_IMAGE_MAX bytes
 * \return ECU_OK (the set is valid, maybe all defaults), ECU_ERR_NULL,
 *         ECU_ERR_NV (the store's pages are too small or too few: defaults everywhere)
 */
int ecu_params_load(ecu_params_t *p, const ecu_hal_t *hal, const ecu_params_check_t *scratch, uint8_t *buf,
                    uint32_t buflen, ecu_nv_report_t *rep);

/** \brief Write every page to the store. \return ECU_OK, ECU_ERR_NULL, ECU_ERR_NV */
int ecu_params_save(const ecu_params_t *p, const ecu_hal_t *hal, uint8_t *buf, uint32_t buflen,
                    ecu_nv_report_t *rep);

/** \brief CRC-32 (IEEE 802.3, reflected, init and xor-out 0xFFFFFFFF; "123456789" -> 0xCBF43926). */
uint32_t ecu_crc32(uint32_t crc, const void *data, uint32_t len);

#ifdef __cplusplus
}
#endif

#endif /* ECU_PARAMS_H */
