/**
 * \file hal.h
 * \brief The hardware abstraction layer of the ECU firmware: the only way the
 *        application reaches hardware.
 *
 * A port (firmware/port/<board>/) fills one ecu_hal_t and hands it to
 * ecu_app_init().  The application calls nothing else that touches hardware.
 *
 * Why a table of function pointers and not link-time functions:
 *  - the cmocka tests wire a different set of mocks per test (a store with a
 *    corrupted page, a sensor that returns NaN, a motor driver that fails)
 *    into one test binary, with no `-Wl,--wrap` per test program;
 *  - one image can hold several HALs: the processor-in-the-loop images run
 *    the same application against a replayed sensor or the in-process plant,
 *    and the Linux port chooses between a real-time and a virtual clock at
 *    run time;
 *  - the cost is one indirect call per access, about ten per control tick.
 *  The table is const and lives in flash on a board.
 *
 * Units: positions in mm and motor speeds in rpm, as assg_real_t (float in
 * the float build, Q16.16 in the fixed build), the control period in us.
 * Every function returns an ecu_hal_status_t (0 OK, negative errors) and
 * receives `ctx`, the port's private pointer.  All functions are called from
 * the control task only, never concurrently.
 */
#ifndef ECU_HAL_H
#define ECU_HAL_H

#include <stdint.h>

#include "assg/scalar.h"

#ifdef __cplusplus
extern "C" {
#endif

/** \brief Status codes of HAL functions. */
typedef enum {
    ECU_HAL_OK = 0,            /*!< success */
    ECU_HAL_ERR = -1,          /*!< the device failed (bus error, timeout, driver fault) */
    ECU_HAL_ERR_INVALID = -2,  /*!< the device delivered an invalid sample (sensor error bit, a
                                    non-finite value that the fixed build cannot represent) */
    ECU_HAL_ERR_ARG = -3,      /*!< an argument was out of the function's domain */
    ECU_HAL_ERR_BLANK = -4,    /*!< nv_read: the page is erased (never written) */
    ECU_HAL_ERR_EMPTY = -5     /*!< can_recv: no frame waiting */
} ecu_hal_status_t;

/** \brief Why the MCU (re)started, as far as the board can tell. */
typedef enum {
    ECU_RESET_POWER_ON = 0,    /*!< power-on or external reset pin */
    ECU_RESET_WATCHDOG = 1,    /*!< the watchdog expired: the last run was unhealthy */
    ECU_RESET_SOFTWARE = 2,    /*!< a software reset request the port cannot explain */
    ECU_RESET_OTHER = 3,       /*!< brown-out, reset pin, low-power, lockup, ... */
    ECU_RESET_FAULT = 4,       /*!< the port reset the MCU after a fault exception (HardFault, ...) */
    ECU_RESET_STACK = 5,       /*!< the port reset the MCU after a stack overflow */
    ECU_RESET_CLOCK = 6        /*!< the port reset the MCU after a clock failure (crystal lost) */
} ecu_reset_cause_t;

/** \brief One classic CAN frame (the protocol layer: firmware/app/ecu_proto.h, docs/can.md). */
typedef struct {
    uint32_t id;               /*!< 11- or 29-bit identifier */
    uint8_t ext;               /*!< 1: 29-bit identifier */
    uint8_t rtr;               /*!< 1: remote frame (no data) */
    uint8_t len;               /*!< 0..8 */
    uint8_t data[8];           /*!< payload */
} ecu_can_frame_t;

/** \brief Which fields of ecu_can_stats_t a driver fills (ecu_can_stats_t.have). */
#define ECU_CAN_STATS_RX_DROPPED 0x01u /*!< rx_dropped: the driver/kernel counts what it dropped */
#define ECU_CAN_STATS_ERR_STATE 0x02u  /*!< error_passive, bus_off, bus_off_count: the controller's state */
#define ECU_CAN_STATS_ERR_COUNT 0x04u  /*!< tec, rec: the controller's error counters */
#define ECU_CAN_STATS_ERR_DETAIL 0x08u /*!< bus_errors, warning_entries, passive_entries, last_error_code */

/**
 * \brief Statistics of one CAN link, as its driver sees them (can_stats).
 *
 * Every counter counts from start-up and saturates at its maximum (no wrap).
 * A field the driver cannot know stays 0 and its bit in `have` stays clear,
 * so that a 0 in a report says "none" only when the driver measures it.
 *
 * What fills them, for instance:
 *  - Linux SocketCAN / udp_multicast (firmware/port/linux/can_port.h):
 *    rx_dropped is the socket's drop count (SO_RXQ_OVFL, SO_MEMINFO): frames
 *    the kernel discarded because the socket's receive queue was full, before
 *    the application could read them; no controller state (a vcan or a UDP
 *    socket has none);
 *  - a bxCAN/FDCAN driver: rx_dropped from the FIFO overrun flags (FOVR) and a
 *    full software ring, error_passive/bus_off from the error status register
 *    (ESR: EPVF, BOFF), tec/rec from ESR.TEC/REC, bus_off_count from its
 *    bus-off interrupts, bus_errors/warning_entries/passive_entries and
 *    last_error_code (ESR.LEC) from its status-change interrupts.
 */
typedef struct {
    uint32_t rx_frames;        /*!< frames the driver handed to the application (can_recv OK) */
    uint32_t rx_dropped;       /*!< frames lost before the application read them (queue or FIFO full) */
    uint32_t rx_errors;        /*!< receive calls that failed, malformed or undecodable frames */
    uint32_t tx_frames;        /*!< frames accepted for transmission */
    uint32_t tx_errors;        /*!< transmissions that failed (interface down, a bad frame) */
    uint32_t tx_dropped;       /*!< frames refused because the transmit queue/mailboxes were full */
    uint32_t bus_off_count;    /*!< times the controller went bus-off (ECU_CAN_STATS_ERR_STATE) */
    uint32_t rcvbuf_bytes;     /*!< receive queue the driver has (a socket's SO_RCVBUF; 0: unknown) */
    uint8_t error_passive;     /*!< 1: the controller is error-passive now (ECU_CAN_STATS_ERR_STATE) */
    uint8_t bus_off;           /*!< 1: the controller is bus-off now (ECU_CAN_STATS_ERR_STATE) */
    uint8_t tec;               /*!< transmit error counter (ECU_CAN_STATS_ERR_COUNT; 255 and up: 255) */
    uint8_t rec;               /*!< receive error counter (ECU_CAN_STATS_ERR_COUNT; 255 and up: 255) */
    uint32_t bus_errors;       /*!< bus errors the controller reported (ECU_CAN_STATS_ERR_DETAIL) */
    uint32_t warning_entries;  /*!< entries into error-warning (ECU_CAN_STATS_ERR_DETAIL) */
    uint32_t passive_entries;  /*!< entries into error-passive (ECU_CAN_STATS_ERR_DETAIL) */
    uint8_t last_error_code;   /*!< the controller's last error code, 0 none .. 7 (ECU_CAN_STATS_ERR_DETAIL) */
    uint32_t have;             /*!< ECU_CAN_STATS_* bits: which of the optional fields are measured */
} ecu_can_stats_t;

/** \brief Where the system clock comes from (ecu_clock_state_t.source; Diagnostics page 5 ClockSource). */
typedef enum {
    ECU_CLOCK_NOMINAL = 0,       /*!< the board's crystal and PLL: the clock it was designed for */
    ECU_CLOCK_FALLBACK_FULL = 1, /*!< internal oscillator through the PLL: full speed, less accurate */
    ECU_CLOCK_FALLBACK_SLOW = 2, /*!< internal oscillator without the PLL: reduced speed */
    ECU_CLOCK_NOT_MEASURED = 3   /*!< the port has no clock tree to report (a host) */
} ecu_clock_source_t;

/** \brief Why the clock fell back (ecu_clock_state_t.fail bits; Diagnostics page 5 ClockFail). */
#define ECU_CLOCK_FAIL_OSC 0x1u    /*!< the crystal oscillator did not become ready within its bound */
#define ECU_CLOCK_FAIL_PLL 0x2u    /*!< the PLL did not lock within its bound */
#define ECU_CLOCK_FAIL_SWITCH 0x4u /*!< the switch of the system clock to the PLL did not happen within its bound */

/** \brief The clock the board runs on, as its start-up found it (clock_state). */
typedef struct {
    uint8_t source;            /*!< ecu_clock_source_t */
    uint8_t fail;              /*!< ECU_CLOCK_FAIL_* bits (0 on the nominal clock) */
    uint32_t sysclk_hz;        /*!< core clock [Hz] (0: unknown) */
} ecu_clock_state_t;

/** \brief What the port's own store found and did (nv_stats; Diagnostics page 9).  Every counter
 *  counts from start-up and saturates (no wrap). */
typedef struct {
    uint32_t bad_records;      /*!< records whose check failed when the store was mounted (decayed or cut) */
    uint32_t flash_errors;     /*!< erases and programs that failed (a worn sector) */
} ecu_nv_stats_t;

/** \brief Auxiliary measurements a board may have (telemetry only, no control use). */
typedef struct {
    assg_real_t p_head_bar;    /*!< head-side chamber pressure [bar] */
    assg_real_t p_rod_bar;     /*!< rod-side chamber pressure [bar] */
    assg_real_t load_n;        /*!< external load force [N] */
} ecu_aux_t;

/** \brief The HAL table.  Every pointer except the CAN ones, clock_state and aux_read is required. */
typedef struct ecu_hal {
    void *ctx;                 /*!< passed to every function */

    /* ---- time base ---------------------------------------------------- */
    /** Free-running microsecond counter (wraps at 2^32; the application
     *  only uses differences). */
    int (*time_us)(void *ctx, uint32_t *now_us);

    /* ---- position sensor ---------------------------------------------- */
    /** Latest position sample [mm].  ECU_HAL_ERR_INVALID for a sample the
     *  device itself flags as bad; the float build may also see NaN/inf,
     *  which the application checks. */
    int (*pos_read)(void *ctx, assg_real_t *pos_mm);

    /* ---- motor speed command ------------------------------------------ */
    /** Motor speed set-point [rpm], applied until the next call. */
    int (*motor_set)(void *ctx, assg_real_t speed_rpm);

    /* ---- watchdog ------------------------------------------------------- */
    /** Restart the watchdog period.  Called at most once per tick, and only
     *  while the control loop is healthy. */
    int (*wdg_feed)(void *ctx);
    /** Why the MCU started (read once by ecu_app_init: every cause but
     *  ECU_RESET_POWER_ON starts the application in FAULT). */
    int (*reset_cause)(void *ctx, ecu_reset_cause_t *cause);

    /* ---- non-volatile store --------------------------------------------- */
    /** Read `len` bytes from the start of page `page` (0 .. nv_pages-1);
     *  ECU_HAL_ERR_BLANK for an erased page. */
    int (*nv_read)(void *ctx, uint32_t page, void *buf, uint32_t len);
    /** Erase page `page` and program `len` bytes at its start (len <= nv_page_size). */
    int (*nv_write)(void *ctx, uint32_t page, const void *buf, uint32_t len);
    /** Optional (may be NULL: every nv_write counts at once): the pages written since the last
     *  commit become the set nv_read returns, all together (a cut before leaves the old set). */
    int (*nv_commit)(void *ctx);
    /** Optional (may be NULL: reported as not measured): the store's own counters.  Called once
     *  per Diagnostics period, like can_stats. */
    int (*nv_stats)(void *ctx, ecu_nv_stats_t *stats);
    uint32_t nv_page_size;     /*!< bytes per page */
    uint32_t nv_pages;         /*!< pages available to the parameter store */

    /* ---- status output -------------------------------------------------- */
    /** Show the mode and fault code (LEDs, a status pin, a console): once per tick. */
    int (*status_out)(void *ctx, uint8_t mode, uint16_t fault);

    /* ---- CAN (optional: both NULL means no protocol layer) ---------------- */
    /** Queue one frame for transmission (ECU_HAL_ERR when the queue is full or the bus is off). */
    int (*can_send)(void *ctx, const ecu_can_frame_t *frame);
    /** Take one received frame; ECU_HAL_ERR_EMPTY when none is waiting.  The port
     *  may filter by identifier (ecu_proto_filters()); the protocol layer checks anyway. */
    int (*can_recv)(void *ctx, ecu_can_frame_t *frame);
    /** The link's statistics (may be NULL: none).  Called once per Diagnostics
     *  period (can.diag_ms), not per frame. */
    int (*can_stats)(void *ctx, ecu_can_stats_t *stats);

    /* ---- clock (optional, may be NULL: reported as not measured) ---------- */
    /** The system clock's source and the reason for a fallback.  Called once per
     *  Diagnostics period, like can_stats. */
    int (*clock_state)(void *ctx, ecu_clock_state_t *clock);

    /* ---- auxiliary measurements (optional, may be NULL) ------------------- */
    /** Chamber pressures and load force, for the Pressures telemetry. */
    int (*aux_read)(void *ctx, ecu_aux_t *aux);
} ecu_hal_t;

#ifdef __cplusplus
}
#endif

#endif /* ECU_HAL_H */
