/**
 * \file ecu_xcp.h
 * \brief An XCP-on-CAN slave (ASAM MCD-1 XCP 1.x, classic CAN: 8-byte CTO and
 *        DTO, one packet per frame, no header), beside the ECU's own protocol
 *        (docs/can.md, "XCP").
 *
 * Identifiers: the master's commands (CMD, CTO) on 0x2A0 + node id, the slave's
 * responses and errors (RES, ERR) on 0x2C0 + node id (firmware/can/assg.dbc,
 * messages XcpCommand and XcpResponse).  Intel byte order, byte address
 * granularity, no block mode, no resource protection (seed and key).  Every
 * response frame has DLC 8, padded with 0 (MAX_DLC_REQUIRED), so that it decodes
 * with the DBC like every other frame of the ECU; commands may be shorter.
 *
 * Commands: CONNECT, DISCONNECT, GET_STATUS, SYNCH, GET_COMM_MODE_INFO, GET_ID,
 * SET_MTA, UPLOAD, SHORT_UPLOAD, DOWNLOAD.  Any other command is answered
 * ERR_CMD_UNKNOWN; a command too short for its parameters ERR_CMD_SYNTAX.  As
 * the standard says, a disconnected slave answers CONNECT only.
 *
 * The address space (extension 0) is not the MCU's memory: it holds only the
 * objects an A2L describes, each a 4-byte little-endian value in the same
 * layout in the float and the fixed build, at addresses computed from the
 * tables (none is written by hand):
 *   - ECU_XCP_ADDR_ID + i: the identification GET_ID points the MTA at (read only);
 *   - ECU_XCP_ADDR_CAL + 4 id: calibration object = parameter `id` of the parameter
 *     table (ecu_params.h, generated from params/schema.toml): IEEE-754 binary32
 *     for the real and coefficient parameters, uint32 for the others;
 *   - ECU_XCP_ADDR_MEAS + 4 i: measurement i of ECU_XCP_MEASUREMENTS (read only),
 *     the signals the telemetry carries, as of the last control tick.
 * Reads (UPLOAD, SHORT_UPLOAD) must lie wholly inside one region; a read that
 * touches any other byte is refused with ERR_ACCESS_DENIED and returns nothing.
 * A write (DOWNLOAD) must be exactly one whole calibration object: it goes
 * through the parameter protocol's write (range check, validation of the whole
 * set with rollback, refusal by mode) and so takes effect at the same tick
 * boundary as a ParamRequest.  A refused write changes nothing (the MTA
 * included) and answers:
 *   ERR_ACCESS_DENIED    an address outside every object, or a part of an object (a
 *                        length other than 4, an address inside an object)
 *   ERR_WRITE_PROTECTED  a measurement or the identification; every calibration
 *                        object while calibration is switched off
 *   ERR_OUT_OF_RANGE     a value outside the parameter's range (or NaN), or one the
 *                        validation of the set refuses; a length of 0 or over 6
 *   ERR_RESOURCE_TEMPORARY_NOT_ACCESSIBLE  a parameter the mode refuses (task.period_us
 *                        in RUN), as the parameter protocol's Result State
 *
 * Calibration can be switched off: at build time (-DECU_XCP_CAL=0: no write
 * reaches the parameters at all) and at run time (ecu_xcp_calibration, the
 * vECU's --xcp-cal off).  Reads stay possible.
 *
 * Threading: like the protocol layer, in the control task (ecu_app_tick hands
 * every XCP frame to ecu_xcp_rx).  Nothing runs while no frame arrives, so the
 * control tick costs the same with no master connected.
 */
#ifndef ECU_XCP_H
#define ECU_XCP_H

#include <stdint.h>

#include "ecu_proto.h"
#include "hal.h"

#ifdef __cplusplus
extern "C" {
#endif

/** 1: DOWNLOAD may write calibration objects (the default); 0: it never does. */
#ifndef ECU_XCP_CAL
#define ECU_XCP_CAL 1
#endif

/** Base identifiers (plus the node id): master -> slave and slave -> master. */
#define ECU_XCP_ID_CMD_BASE 0x2A0u
#define ECU_XCP_ID_RES_BASE 0x2C0u

/** Regions of the address space (address extension 0). */
#define ECU_XCP_ADDR_ID 0x00001000u
#define ECU_XCP_ADDR_CAL 0x00010000u
#define ECU_XCP_ADDR_MEAS 0x00020000u
/** Bytes per object. */
#define ECU_XCP_OBJ_BYTES 4u

/** Packet identifiers and error codes of the standard (ASAM MCD-1 XCP, "Table of error codes"). */
#define ECU_XCP_PID_RES 0xFFu
#define ECU_XCP_PID_ERR 0xFEu
#define ECU_XCP_ERR_CMD_SYNCH 0x00u
#define ECU_XCP_ERR_CMD_UNKNOWN 0x20u
#define ECU_XCP_ERR_CMD_SYNTAX 0x21u
#define ECU_XCP_ERR_OUT_OF_RANGE 0x22u
#define ECU_XCP_ERR_WRITE_PROTECTED 0x23u
#define ECU_XCP_ERR_ACCESS_DENIED 0x24u
#define ECU_XCP_ERR_RES_TEMP_NOT_ACCESSIBLE 0x33u

/** Command codes the slave implements. */
#define ECU_XCP_CMD_CONNECT 0xFFu
#define ECU_XCP_CMD_DISCONNECT 0xFEu
#define ECU_XCP_CMD_GET_STATUS 0xFDu
#define ECU_XCP_CMD_SYNCH 0xFCu
#define ECU_XCP_CMD_GET_COMM_MODE_INFO 0xFBu
#define ECU_XCP_CMD_GET_ID 0xFAu
#define ECU_XCP_CMD_SET_MTA 0xF6u
#define ECU_XCP_CMD_UPLOAD 0xF5u
#define ECU_XCP_CMD_SHORT_UPLOAD 0xF4u
#define ECU_XCP_CMD_DOWNLOAD 0xF0u

/** The identification GET_ID returns (the A2L's file name without path and extension). */
#define ECU_XCP_IDENT "assg_ecu"

/** Type of a measurement in the XCP space. */
#define ECU_XCP_T_REAL 0u /*!< IEEE-754 binary32 */
#define ECU_XCP_T_U32 1u  /*!< uint32 */

/**
 * The measurements, in address order: X(enum suffix, name, unit, type).  The
 * signals of TelemetryFast, ControlGains/Sliding/Predictor and Status
 * (docs/can.md), at full resolution and every tick.  Append only: the index is
 * the address.  The controller internals (Kp ... Prediction) are those of the
 * last step that filled them (every can.telem_ctl_ms, ecu_proto_internals_due).
 */
#define ECU_XCP_MEASUREMENTS(X)                                   \
    X(REFERENCE, "Reference", "mm", ECU_XCP_T_REAL)               \
    X(POSITION, "Position", "mm", ECU_XCP_T_REAL)                 \
    X(ERROR, "Error", "mm", ECU_XCP_T_REAL)                       \
    X(MOTOR_CMD, "MotorCmd", "rpm", ECU_XCP_T_REAL)               \
    X(KP, "Kp", "rpm/mm", ECU_XCP_T_REAL)                         \
    X(KI, "Ki", "rpm/(mm s)", ECU_XCP_T_REAL)                     \
    X(KD, "Kd", "rpm s/mm", ECU_XCP_T_REAL)                       \
    X(SLIDING, "Sliding", "mm", ECU_XCP_T_REAL)                   \
    X(DELTA, "Delta", "", ECU_XCP_T_REAL)                         \
    X(PREDICTION, "Prediction", "mm", ECU_XCP_T_REAL)             \
    X(MODE, "Mode", "", ECU_XCP_T_U32)                            \
    X(FAULT, "Fault", "", ECU_XCP_T_U32)                          \
    X(CONTROLLER, "Controller", "", ECU_XCP_T_U32)                \
    X(REF_SHAPE, "RefShape", "", ECU_XCP_T_U32)                   \
    X(SENSOR_VALID, "SensorValid", "", ECU_XCP_T_U32)             \
    X(TICK, "Tick", "", ECU_XCP_T_U32)                            \
    X(OVERRUNS, "Overruns", "", ECU_XCP_T_U32)

#define ECU_XCP_X_ENUM(sym, name, unit, type) ECU_XCP_M_##sym,
/** \brief Index of each measurement (its address is ECU_XCP_ADDR_MEAS + 4 index). */
typedef enum { ECU_XCP_MEASUREMENTS(ECU_XCP_X_ENUM) ECU_XCP_MEAS_COUNT } ecu_xcp_meas_t;
#undef ECU_XCP_X_ENUM

/** \brief Counters of the slave (saturating). */
typedef struct {
    uint32_t cmds;             /*!< command frames received on the slave's identifier */
    uint32_t ignored;          /*!< commands ignored while disconnected (all but CONNECT) */
    uint32_t errors;           /*!< negative responses (ERR) sent */
    uint32_t cal_writes;       /*!< calibration objects written */
    uint32_t cal_refused;      /*!< DOWNLOADs refused */
    uint32_t tx_failed;        /*!< responses the HAL refused (queue full, bus off) */
} ecu_xcp_diag_t;

/** \brief State of the slave (part of ecu_app_t). */
typedef struct {
    uint32_t node;             /*!< node id (1..31), latched at init */
    uint32_t connected;        /*!< 1 between CONNECT and DISCONNECT */
    uint32_t cal_on;           /*!< 1: DOWNLOAD may write calibration objects (0 when ECU_XCP_CAL is 0) */
    uint32_t mta;              /*!< memory transfer address (extension 0: the only one) */
    ecu_xcp_diag_t diag;
} ecu_xcp_t;

/**
 * \brief Initialise (disconnected, calibration on unless the build switches it off).
 * \return ECU_OK, ECU_ERR_NULL, ECU_ERR_ARG (node outside 1..31)
 */
int ecu_xcp_init(ecu_xcp_t *x, uint32_t node);

/** \brief Switch calibration (DOWNLOAD to calibration objects) on (1) or off (0); in a build with
 *         ECU_XCP_CAL 0 it stays off. \return ECU_OK, ECU_ERR_NULL, ECU_ERR_ARG (neither 0 nor 1) */
int ecu_xcp_calibration(ecu_xcp_t *x, uint32_t on);

/** \brief The slave's identifiers for \p node: commands in, responses out. \return ECU_OK, ECU_ERR_NULL, ECU_ERR_ARG */
int ecu_xcp_can_ids(uint32_t node, uint32_t *cmd_id, uint32_t *res_id);

/**
 * \brief Handle one received frame if it is on the slave's command identifier
 *        (a standard data frame): execute the command and send its response
 *        through the view's HAL.
 * \param taken set to 1 when the frame was the slave's (0: not an XCP frame)
 * \return ECU_OK (whatever the command did); ECU_ERR_NULL
 */
int ecu_xcp_rx(ecu_xcp_t *x, const ecu_proto_app_t *v, const ecu_can_frame_t *f, uint32_t *taken);

/** \brief Name, unit and type (ECU_XCP_T_*) of measurement \p i (for the A2L and the tools).
 *         \return ECU_OK, ECU_ERR_NULL, ECU_ERR_ARG (no such measurement) */
int ecu_xcp_meas_desc(uint32_t i, const char **name, const char **unit, uint32_t *type);

#ifdef __cplusplus
}
#endif

#endif /* ECU_XCP_H */
