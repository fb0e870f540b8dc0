/**
 * \file ecu_app.h
 * \brief The ECU application: the fixed-period control task, the mode state
 *        machine, the request inbox, parameters and diagnostics.
 *
 * One instance (ecu_app_t) holds the whole application state; the port owns
 * it (normally the one static instance of the image) and calls
 * ecu_app_tick() once per period.  No heap, no hidden static state.
 *
 * Modes and the entry condition of each transition (docs/firmware.md):
 *
 *   INIT  -> IDLE   task.init_samples consecutive valid sensor samples
 *   INIT  -> FAULT  a sensor fault, or the MCU was reset by the watchdog
 *   IDLE  -> RUN    ECU_REQ_ENABLE, this tick's sample valid, the selected
 *                   controller configured; the controller is reset, the
 *                   reference starts at the measured position at rest, and
 *                   the command is transferred bumplessly
 *   RUN   -> IDLE   ECU_REQ_DISABLE; the command ramps to 0 at task.idle_ramp
 *   any   -> FAULT  a monitor fault (ecu_fault_t); sensor faults in every mode,
 *                   following error and controller errors in RUN, overruns,
 *                   actuator and time-base failures in every mode
 *   FAULT -> INIT   ECU_REQ_RESET (the only way out: FAULT is latched)
 *
 * Every start but a power-on begins in FAULT (the reset cause's fault code:
 * ECU_FAULT_WATCHDOG_RESET, _CRASH_RESET, _STACK_OVERFLOW, _CLOCK,
 * _SOFTWARE_RESET, _OTHER_RESET), and so does a start with CAN on a fallback
 * clock (ECU_FAULT_CLOCK).  A Save (ECU_REQ_SAVE) is refused in RUN and
 * otherwise waits until the command written to the motor has been 0 for
 * ECU_SAVE_HOLD_US, so that no flash operation stalls the core while the
 * motor turns.
 *
 * In INIT, IDLE and FAULT the command goes to 0 (FAULT at the quick-stop rate
 * task.fault_ramp, the others at task.idle_ramp), so no transition makes the
 * command jump.
 *
 * Threading: every ecu_app_* function must be called from the context that
 * runs ecu_app_tick() (the protocol layer runs between ticks, or the port
 * masks the tick while it calls in).  The inbox functions only leave a
 * request; the tick acts on it, in a fixed order: RESET, DISABLE, controller
 * and reference changes, ENABLE, SAVE.
 */
#ifndef ECU_APP_H
#define ECU_APP_H

#include <stdint.h>

#include "assg/scalar.h"
#include "hal.h"
#include "ecu_bumpless.h"
#include "ecu_ctl.h"
#include "ecu_monitor.h"
#include "ecu_params.h"
#include "ecu_proto.h"
#include "ecu_ref.h"
#include "ecu_status.h"
#include "ecu_xcp.h"

#ifdef __cplusplus
extern "C" {
#endif

/* The modes (ecu_mode_t) and the requests (ECU_REQ_*) are in ecu_status.h, with the
 * status and fault codes: the protocol layer uses them without including this header. */

/** How long the motor command must have been 0 before a Save writes the store [us]. */
#define ECU_SAVE_HOLD_US 100000u

/** \brief What the protocol layer (CAN) leaves for the next tick. */
typedef struct {
    uint32_t req;              /*!< ECU_REQ_* bits */
    uint32_t ref_pending;      /*!< 1: start ref_mode at the next RUN tick */
    uint32_t ref_mode;         /*!< ecu_ref_mode_t */
    assg_real_t ref_level;     /*!< level for HOLD/STEP/RAMP when ref_has_level */
    uint32_t ref_has_level;    /*!< 1: use ref_level */
    ecu_ref_stream_t stream;   /*!< streamed set-point and its sequence number */
} ecu_inbox_t;

/** \brief Diagnostics counters (all wrap-free within 2^32 ticks: 49 days at 1 kHz). */
typedef struct {
    uint32_t ticks;            /*!< control task executions */
    uint32_t overruns;         /*!< ticks whose execution took longer than the period */
    uint32_t overrun_run;      /*!< present run of consecutive overruns */
    uint32_t late_starts;      /*!< ticks that started more than 1.5 periods after the previous one */
    uint32_t exec_us_last;     /*!< execution time of the last tick */
    uint32_t exec_us_max;      /*!< longest execution time */
    uint32_t transitions;      /*!< mode changes */
    uint32_t faults;           /*!< FAULT entries */
    uint32_t faults_ignored;   /*!< further faults while FAULT was already latched */
    uint16_t last_fault;       /*!< code of the last FAULT entry */
    uint32_t fault_tick;       /*!< tick of the last FAULT entry */
    uint32_t resets;           /*!< FAULT -> INIT */
    uint32_t req_rejected;     /*!< requests not allowed in the mode they arrived in */
    uint32_t param_writes;     /*!< accepted parameter writes */
    uint32_t param_rejects;    /*!< rejected parameter writes */
    uint32_t ctl_switches;     /*!< controller (re)configurations with a bumpless transfer */
    uint32_t ctl_errors;       /*!< controller steps that returned an error */
    uint32_t ctl_saturations;  /*!< number-format saturations in the active controller */
    uint32_t wdg_feeds;        /*!< watchdog feeds */
    uint32_t wdg_withheld;     /*!< ticks without a feed (loop unhealthy) */
    uint32_t setpoints;        /*!< streamed set-points received */
    uint32_t stream_stale;     /*!< streamed set-point timeouts */
    uint32_t ref_limited;      /*!< ticks in which the reference limiter acted */
    uint32_t rejections;       /*!< refused references, set-points and parameter writes */
    uint32_t rej_reason;       /*!< ecu_reject_t of the last of them */
    uint32_t hal_errors;       /*!< failed status outputs and other non-fatal HAL errors */
    uint32_t nv_saves;         /*!< parameter saves */
    ecu_nv_report_t nv_load;   /*!< what the load at start-up found */
    ecu_nv_report_t nv_save;   /*!< what the last save did */
    uint32_t reset_cause;      /*!< ecu_reset_cause_t the HAL reported at start; ECU_DIAG_RESET_UNKNOWN
                                    when its reset_cause failed (Diagnostics page 9 ResetCause) */
} ecu_diag_t;

/** ecu_diag_t.reset_cause when the HAL could not tell why the MCU started. */
#define ECU_DIAG_RESET_UNKNOWN 15u

/** \brief Snapshot of the loop after the last tick. */
typedef struct {
    uint32_t mode;             /*!< ecu_mode_t */
    uint32_t fault;            /*!< ecu_fault_t latched (ECU_FAULT_NONE outside FAULT) */
    uint32_t controller;       /*!< ecu_ctl_kind_t selected */
    uint32_t ref_mode;         /*!< ecu_ref_mode_t of the running shape */
    uint32_t y_valid;          /*!< 1 if the last sample passed the sensor checks */
    assg_real_t y_mm;          /*!< last sample */
    assg_real_t r_mm;          /*!< reference of the last tick */
    assg_real_t u_ctl_rpm;     /*!< controller output of the last RUN tick */
    assg_real_t u_rpm;         /*!< command written to the motor */
    uint32_t tick;             /*!< diag.ticks */
} ecu_app_status_t;

/** \brief The application.  Treat the members as private: use the functions. */
typedef struct ecu_app {
    uint32_t magic_head;       /*!< integrity check, set by init */
    const ecu_hal_t *hal;      /*!< the port's HAL */
    ecu_params_t params;       /*!< the live parameter set */
    ecu_params_t shadow;       /*!< work copy for validated writes */
    ecu_ctl_t ctl;             /*!< the active controller */
    ecu_ctl_t scratch;         /*!< work instance for parameter validation */
    ecu_ref_t ref;             /*!< reference generator */
    ecu_monitor_t mon;         /*!< monitors */
    ecu_bumpless_t bump;       /*!< bumpless transfer */
    ecu_inbox_t inbox;         /*!< requests for the next tick */
    ecu_diag_t diag;           /*!< counters */
    ecu_proto_t proto;         /*!< CAN protocol layer (idle when the HAL has no CAN) */
    ecu_xcp_t xcp;             /*!< XCP-on-CAN slave (idle when the HAL has no CAN) */
    ecu_ctl_info_t ctl_info;   /*!< controller internals of the last RUN step that sent them (telemetry) */
    uint8_t nv_buf[ECU_NV_IMAGE_MAX]; /*!< work buffer of the store */
    uint32_t mode;             /*!< ecu_mode_t */
    uint32_t fault;            /*!< latched ecu_fault_t */
    uint32_t ctl_dirty;        /*!< the selected controller's parameters changed */
    uint32_t run_first;        /*!< the next RUN tick is the first after a transfer */
    uint32_t init_valid;       /*!< consecutive valid samples in INIT */
    uint32_t period_us;        /*!< task.period_us in effect */
    uint32_t t_last;           /*!< start time of the previous tick */
    uint32_t have_t_last;      /*!< t_last is valid */
    uint32_t y_valid;          /*!< this tick's sample passed the checks */
    uint32_t zero_us;          /*!< how long the command written to the motor has been 0 (up to ECU_SAVE_HOLD_US) */
    assg_real_t y, r, u_ctl, u_out; /*!< signals of the last tick */
    assg_real_t idle_step, fault_step, bump_step; /*!< ramps per tick [rpm] */
    uint32_t magic_tail;       /*!< integrity check, set by init */
} ecu_app_t;

/**
 * \brief Initialise the application on a HAL: load the parameters (a page that
 *        fails its CRC or validation falls back to its defaults), configure the
 *        controller, the reference and the monitors; mode INIT, or FAULT
 *        after any reset but a power-on (the reset cause's fault code) and on
 *        a fallback clock with CAN (ECU_FAULT_CLOCK).
 * \return ECU_OK; ECU_ERR_NULL (app, hal or a required HAL function missing);
 *         ECU_ERR_REJECTED if even the default configuration is refused
 */
int ecu_app_init(ecu_app_t *app, const ecu_hal_t *hal);

/**
 * \brief One execution of the control task: requests, sensor and monitors,
 *        mode logic, reference, controller, motor command, status output,
 *        overrun check, watchdog feed (only while the loop is healthy).
 * \return ECU_OK (a fault is not an error of the call: see the status);
 *         ECU_ERR_NULL; ECU_ERR_STATE if the instance failed its integrity check
 *         (then the command is set to 0 and the watchdog is not fed)
 */
int ecu_app_tick(ecu_app_t *app);

/** \brief Leave requests (ECU_REQ_* bits) for the next tick. \return ECU_OK, ECU_ERR_NULL, ECU_ERR_ARG */
int ecu_app_request(ecu_app_t *app, uint32_t req);

/**
 * \brief Start reference shape \p mode at the next RUN tick (or when RUN starts).
 * \param level optional level for HOLD, STEP and RAMP (NULL: the page's values); the
 *              reference keeps ECU_REF_MARGIN_MM off the stroke's ends (ecu_ref.h)
 * \return ECU_OK, ECU_ERR_NULL, ECU_ERR_ARG, ECU_ERR_RANGE (level outside the stroke
 *         [0, ECU_STROKE_MM] or the sensor range, or not finite)
 */
int ecu_app_set_reference(ecu_app_t *app, uint32_t mode, const assg_real_t *level);

/** \brief A new streamed set-point [mm] for ECU_REF_STREAM. \return ECU_OK, ECU_ERR_NULL, ECU_ERR_RANGE (outside the stroke or the sensor range, or not finite) */
int ecu_app_stream_setpoint(ecu_app_t *app, assg_real_t setpoint_mm);

/** \brief Select the controller (the same as writing task.controller). */
int ecu_app_select_controller(ecu_app_t *app, uint32_t kind);

/**
 * \brief Validated parameter write with rollback (ecu_params_write), and its
 *        effects: a change of the selected controller's page (or of
 *        task.controller) re-configures the controller at the next tick with a
 *        bumpless transfer; monitor and ramp changes apply at once; reference
 *        changes apply when the next shape starts.
 * \return ECU_OK; ECU_ERR_NULL, ECU_ERR_ARG, ECU_ERR_RANGE, ECU_ERR_REJECTED;
 *         ECU_ERR_STATE for task.period_us in RUN.  On error nothing changed.
 */
int ecu_app_param_write(ecu_app_t *app, uint32_t id, ecu_pval_t v);
/** \brief ecu_app_param_write by name ("assg.pid.kp"). */
int ecu_app_param_write_name(ecu_app_t *app, const char *name, ecu_pval_t v);
/** \brief Read a parameter. */
int ecu_app_param_read(const ecu_app_t *app, uint32_t id, ecu_pval_t *v);

/** \brief The status snapshot. */
int ecu_app_get_status(const ecu_app_t *app, ecu_app_status_t *st);
/** \brief A copy of the diagnostics counters. */
int ecu_app_get_diag(const ecu_app_t *app, ecu_diag_t *d);
/**
 * \brief Set the CAN node id (can.node_id) before the first tick: the port's
 *        start-up configuration (a DIP switch, a command-line option).  Later
 *        changes of can.node_id take effect at the next start.
 * \return ECU_OK; ECU_ERR_NULL; ECU_ERR_RANGE (not 1..31); ECU_ERR_STATE (after the first tick)
 */
int ecu_app_can_node(ecu_app_t *app, uint32_t node);
/**
 * \brief Hand one received CAN frame to the protocol layer (ecu_proto_rx with the
 *        application's view): what ecu_app_tick does for every frame it takes from the
 *        HAL, and the entry point of the fuzzer.
 * \param verdict ecu_proto_verdict_t (may be NULL)
 * \return ECU_OK (whatever the verdict); ECU_ERR_NULL
 */
int ecu_app_can_rx(ecu_app_t *app, const ecu_can_frame_t *f, uint32_t *verdict);
/**
 * \brief Switch XCP calibration on (1) or off (0): with it off, a DOWNLOAD to a parameter
 *        answers ERR_WRITE_PROTECTED (ecu_xcp.h).  A build with ECU_XCP_CAL=0 keeps it off.
 * \return ECU_OK; ECU_ERR_NULL; ECU_ERR_ARG; ECU_ERR_STATE
 */
int ecu_app_xcp_calibration(ecu_app_t *app, uint32_t on);
/** \brief A copy of the XCP slave's counters. */
int ecu_app_get_xcp_diag(const ecu_app_t *app, ecu_xcp_diag_t *d);
/** \brief A copy of the protocol layer's counters. */
int ecu_app_get_proto_diag(const ecu_app_t *app, ecu_proto_diag_t *d);
/** \brief The control period in effect [us] (the port programs its timer with it). */
int ecu_app_period_us(const ecu_app_t *app, uint32_t *period_us);

/** \brief Constant name of a mode. */
const char *ecu_mode_str(uint32_t mode);

#ifdef __cplusplus
}
#endif

#endif /* ECU_APP_H */
