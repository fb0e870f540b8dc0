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
    ECU_RESET_SOFTWARE = 2,    /*!< a software reset request */
    ECU_RESET_OTHER = 3        /*!< brown-out, lockup, ... */
} ecu_reset_cause_t;

/** \brief One classic CAN frame (the protocol layer: firmware/app/ecu_proto.h, docs/can.md). */
typedef struct {
    uint32_t id;               /*!< 11- or 29-bit identifier */
    uint8_t ext;               /*!< 1: 29-bit identifier */
    uint8_t rtr;               /*!< 1: remote frame (no data) */
    uint8_t len;               /*!< 0..8 */
    uint8_t data[8];           /*!< payload */
} ecu_can_frame_t;

/** \brief Auxiliary measurements a board may have (telemetry only, no control use). */
typedef struct {
    assg_real_t p_head_bar;    /*!< head-side chamber pressure [bar] */
    assg_real_t p_rod_bar;     /*!< rod-side chamber pressure [bar] */
    assg_real_t load_n;        /*!< external load force [N] */
} ecu_aux_t;

/** \brief The HAL table.  Every pointer except the CAN pair is required. */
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
    /** Why the MCU started (read once by ecu_app_init). */
    int (*reset_cause)(void *ctx, ecu_reset_cause_t *cause);

    /* ---- non-volatile store --------------------------------------------- */
    /** Read `len` bytes from the start of page `page` (0 .. nv_pages-1);
     *  ECU_HAL_ERR_BLANK for an erased page. */
    int (*nv_read)(void *ctx, uint32_t page, void *buf, uint32_t len);
    /** Erase page `page` and program `len` bytes at its start (len <= nv_page_size). */
    int (*nv_write)(void *ctx, uint32_t page, const void *buf, uint32_t len);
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

    /* ---- auxiliary measurements (optional, may be NULL) ------------------- */
    /** Chamber pressures and load force, for the Pressures telemetry. */
    int (*aux_read)(void *ctx, ecu_aux_t *aux);
} ecu_hal_t;

#ifdef __cplusplus
}
#endif

#endif /* ECU_HAL_H */
