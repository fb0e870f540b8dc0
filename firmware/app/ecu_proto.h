/**
 * \file ecu_proto.h
 * \brief The CAN protocol layer of the ECU (docs/can.md): the master's
 *        commands, references, set-points and parameter requests in, the
 *        telemetry, status, diagnostics and CANopen heartbeat out.
 *
 * The frames are those of firmware/can/assg.dbc, packed and unpacked by the
 * codec that cantools generates from it (firmware/can/gen/assg_can.[ch]).
 * Every identifier is its message's base plus the node id (can.node_id,
 * latched at start-up).
 *
 * Each received frame for this node goes through, in this order:
 *  1. format: a remote frame or an extended identifier -> rejected (format)
 *  2. length: the DLC must be the message's length    -> rejected (length)
 *  3. CRC-8 of E2E Profile 1 (ecu_e2e.h)               -> rejected (crc)
 *  4. alive counter                                    -> rejected (counter)
 *  5. the values' ranges                               -> rejected (range)
 *  6. whether the request is allowed in this mode      -> rejected (state)
 * A rejected frame changes nothing in the application and is counted by its
 * reason.  An accepted frame refreshes the master's keep-alive.  Parameter
 * requests that pass 1-4 are always answered with a ParamResponse (a value
 * rejected by 5-6 answers with the reason and the value still in effect).
 *
 * Master supervision: in RUN, no accepted master frame for
 * can.master_timeout_ms makes the application enter FAULT
 * (ECU_FAULT_MASTER_TIMEOUT): the motor stops at the quick-stop rate.  After
 * the same silence (500 ms when the timeout is off) the E2E receiver forgets
 * the counter, so a new master session is accepted from its first frame.
 *
 * Link statistics: when the HAL has can_stats, the protocol layer reads it
 * once per Diagnostics period and reports the frames the driver or kernel
 * dropped before the application could read them (Diagnostics page 4
 * RxDropped), so that a lost master frame is counted where it was lost.  The
 * alive counter alone cannot tell: it sees a loss of 1..2 frames in a row as
 * an accepted jump, 3..13 as a rejected (stale) counter, and a loss of a
 * multiple of 15 frames not at all (docs/can.md, "Frame loss").
 *
 * All functions run in the control task (ecu_app_tick calls them).
 *
 * The protocol does not include ecu_app.h: the application calls it with an
 * ecu_proto_app_t, its view of the application (the state of this tick and the
 * requests the protocol may make), so the two modules do not depend on each
 * other (scripts/include_cycles.py).
 */
#ifndef ECU_PROTO_H
#define ECU_PROTO_H

#include <stdint.h>

#include "assg/scalar.h"
#include "ecu_ctl.h"
#include "ecu_e2e.h"
#include "ecu_params.h"
#include "ecu_status.h"
#include "hal.h"

#ifdef __cplusplus
extern "C" {
#endif

/** Frames taken from the HAL per tick at most (the rest wait for the next tick). */
#define ECU_PROTO_RX_PER_TICK 16u
/** E2E resynchronisation time when can.master_timeout_ms is 0 (off). */
#define ECU_PROTO_RESYNC_MS 500u
/** Number of master-to-ECU identifiers (ecu_proto_filters). */
#define ECU_PROTO_RX_IDS 4u

/** \brief What became of one received frame (ecu_proto_rx). */
typedef enum {
    ECU_PROTO_ACCEPTED = 0,
    ECU_PROTO_FOREIGN = 1,         /*!< not a frame for this node: ignored, not an error */
    ECU_PROTO_REJ_FORMAT = 2,
    ECU_PROTO_REJ_LENGTH = 3,
    ECU_PROTO_REJ_CRC = 4,
    ECU_PROTO_REJ_COUNTER = 5,
    ECU_PROTO_REJ_RANGE = 6,
    ECU_PROTO_REJ_STATE = 7,
    ECU_PROTO_VERDICTS = 8
} ecu_proto_verdict_t;

/** \brief Counters of the protocol layer (wrap-free in 2^32). */
typedef struct {
    uint32_t rx[ECU_PROTO_VERDICTS]; /*!< received frames by verdict (ecu_proto_verdict_t):
                                          accepted, foreign (ignored) and each rejection reason */
    uint32_t master_timeouts;      /*!< RUN stopped because the master went silent */
    uint32_t resyncs;              /*!< E2E receiver resets after master silence */
    uint32_t tx_frames;            /*!< frames the HAL accepted for transmission */
    uint32_t tx_failed;            /*!< frames the HAL refused (queue full, bus off) */
    uint32_t rx_overflow;          /*!< ticks that left frames in the HAL for the next tick */
    ecu_can_stats_t link;          /*!< the HAL's link statistics (can_stats), as of the last
                                        Diagnostics period; all 0 without can_stats */
    uint32_t link_reads;           /*!< can_stats calls that succeeded */
    ecu_clock_state_t clock;       /*!< the HAL's clock_state as of the last Diagnostics period;
                                        source ECU_CLOCK_NOT_MEASURED without clock_state */
    ecu_nv_stats_t nv;             /*!< the HAL's nv_stats as of the last Diagnostics period */
    uint32_t nv_measured;          /*!< 1: nv holds the store's counters (the HAL has nv_stats) */
    uint32_t rej_source;           /*!< the message of the last refusal with a reason (Diagnostics page 8:
                                        1 Command, 2 Reference, 3 Setpoint, 4 ParamRequest; 0 none) */
    uint32_t rej_reason;           /*!< its ecu_reject_t */
    uint32_t rej_param;            /*!< its parameter id (0xFFFF for the other messages) */
} ecu_proto_diag_t;

/** \brief State of the protocol layer (part of ecu_app_t). */
typedef struct {
    uint32_t node;                 /*!< node id in effect (1..31) */
    uint32_t period_us;            /*!< control period */
    uint32_t n_fast, n_ctl, n_status, n_hb, n_diag; /*!< send every n ticks (0: off) */
    uint32_t c_fast, c_ctl, c_status, c_hb, c_diag; /*!< ticks since the last send */
    uint32_t timeout_us;           /*!< master timeout in RUN (0: off) */
    uint32_t resync_us;            /*!< E2E resynchronisation time */
    uint32_t silent_us;            /*!< time since the last accepted master frame (saturating) */
    uint32_t master_seen;          /*!< a master frame has been accepted since start */
    uint32_t boot_sent;            /*!< the CANopen boot-up frame has gone out */
    ecu_e2e_rx_t e2e;              /*!< alive-counter receiver (one sequence for all master frames) */
    ecu_proto_diag_t diag;
} ecu_proto_t;

struct ecu_app; /* the application: opaque here, passed back to the actions */

/** \brief The application functions the master's frames may call (ecu_app.h: ecu_app_request, ...). */
typedef struct {
    int (*request)(struct ecu_app *app, uint32_t req);
    int (*select_controller)(struct ecu_app *app, uint32_t kind);
    int (*set_reference)(struct ecu_app *app, uint32_t mode, const assg_real_t *level);
    int (*stream_setpoint)(struct ecu_app *app, assg_real_t setpoint_mm);
    int (*param_write)(struct ecu_app *app, uint32_t id, ecu_pval_t v);
    int (*param_read)(const struct ecu_app *app, uint32_t id, ecu_pval_t *v);
    uint32_t (*reject_reason)(const struct ecu_app *app); /*!< ecu_reject_t of the last refused call */
} ecu_proto_actions_t;

/** \brief What the protocol layer sees of the application (filled by ecu_app.c before each
 *         call): the state of this tick, and the actions the master's frames may take. */
typedef struct ecu_proto_app {
    struct ecu_app *app;           /*!< the first argument of the actions */
    const ecu_hal_t *hal;          /*!< the port's HAL */
    ecu_proto_t *proto;            /*!< the protocol's own state (a member of the application) */
    const ecu_params_t *params;    /*!< the live parameter set */
    const ecu_ctl_info_t *ctl_info; /*!< controller internals of the last step that filled them */
    uint32_t mode;                 /*!< ecu_mode_t */
    uint32_t fault;                /*!< latched ecu_fault_t */
    uint32_t ref_mode;             /*!< ecu_ref_mode_t of the running shape */
    uint32_t y_valid;              /*!< this tick's sample passed the checks */
    uint32_t ticks;                /*!< control task executions */
    uint32_t overruns;             /*!< ticks that took longer than the period */
    assg_real_t r, y, u_out;       /*!< reference, position and motor command of this tick */
    uint32_t ref_limited;          /*!< the reference differs from the commanded shape (Status RefLimited) */
    uint32_t ref_limited_ticks;    /*!< ticks it did, since start-up */
    uint32_t ref_shape_limited;    /*!< ticks it did, since the running shape started */
    assg_real_t ref_worst;         /*!< the largest distance from the shape in those ticks [mm] */
    const ecu_nv_report_t *nv_load; /*!< what the parameter load at start found (Diagnostics page 9) */
    const ecu_nv_report_t *nv_save; /*!< what the last Save did */
    uint32_t reset_cause;          /*!< ecu_reset_cause_t at start (15: the HAL could not tell) */
    const ecu_proto_actions_t *act; /*!< the actions (every member set) */
    /** Optional (NULL: none): offered each frame that is not one of this protocol's; returns 1
     *  when it took the frame (the XCP slave, ecu_xcp.h), which this layer then does not count. */
    int (*other_rx)(const struct ecu_proto_app *v, const ecu_can_frame_t *f);
} ecu_proto_app_t;

/** \brief Base identifiers of the master-to-ECU messages plus \p node, for the port's
 *         receive filters (exact 11-bit matches). \return ECU_OK, ECU_ERR_NULL, ECU_ERR_ARG */
int ecu_proto_filters(uint32_t node, uint32_t ids[ECU_PROTO_RX_IDS]);

/** \brief Initialise from the CAN page at the control period (latches the node id). */
int ecu_proto_init(ecu_proto_t *p, const ecu_page_can_t *cfg, uint32_t period_us);
/** \brief Take new periods and timeout from the CAN page (the node id stays until restart). */
int ecu_proto_config(ecu_proto_t *p, const ecu_page_can_t *cfg, uint32_t period_us);

/**
 * \brief Handle one received frame (also the fuzzing entry point).
 * \param verdict ecu_proto_verdict_t (may be NULL)
 * \return ECU_OK (whatever the verdict); ECU_ERR_NULL
 */
int ecu_proto_rx(const ecu_proto_app_t *app, const ecu_can_frame_t *f, uint32_t *verdict);

/** \brief Take up to ECU_PROTO_RX_PER_TICK frames from the HAL and handle them. */
int ecu_proto_poll(const ecu_proto_app_t *app);

/**
 * \brief Advance the master supervision by one tick.
 * \param expired set to 1 when the application is in RUN and the master timeout expired
 */
int ecu_proto_supervise(const ecu_proto_app_t *app, uint32_t *expired);

/** \brief 1 if this tick's ecu_proto_send will send the controller internals (ControlGains ...):
 *         the control step fills them only then.  0 for a NULL argument or a HAL without CAN. */
uint32_t ecu_proto_internals_due(const ecu_proto_t *p, const ecu_hal_t *hal);

/** \brief Send what is due this tick: telemetry, status, diagnostics, heartbeat. */
int ecu_proto_send(const ecu_proto_app_t *app);

/** \brief Encode a real value as IEEE-754 binary32 bits (exact rounding in the fixed build). */
uint32_t ecu_proto_real_to_f32(assg_real_t x);
/** \brief Decode binary32 bits to a real value. \return ECU_OK, ECU_ERR_RANGE (NaN, inf, not representable) */
int ecu_proto_f32_to_real(uint32_t bits, assg_real_t *x);
/** \brief The same for adaptation-rate coefficients (assg_coef_t). */
uint32_t ecu_proto_coef_to_f32(assg_coef_t x);
int ecu_proto_f32_to_coef(uint32_t bits, assg_coef_t *x);

#ifdef __cplusplus
}
#endif

#endif /* ECU_PROTO_H */
