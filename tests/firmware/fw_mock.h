/*
 * A mocked HAL for the cmocka tests of the ECU application.
 *
 * Every HAL function is a mock over one state struct (fw_mock_t): the test
 * sets what the "hardware" returns (time, sensor value and status, store
 * contents, reset cause) and reads what the application did (motor
 * commands, watchdog feeds, status outputs, store writes).  Where a test
 * wants cmocka's own expectation lists, it sets `strict_wdg` or
 * `strict_motor`: the watchdog mock then calls function_called() and the
 * motor mock check_expected(speed), so the test lists the expected calls first
 * (expect_function_call(mock_wdg_feed), expect_value(mock_motor_set, speed, x))
 * and then makes one call.
 *
 * The "plant" of fw_run is an integrator, pos += plant_gain * u per tick (the
 * pump's nominal 3.395 mm/s per rpm at 1 kHz), enough for the loop to close.
 */
#ifndef FW_MOCK_H
#define FW_MOCK_H

#include <math.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <setjmp.h>
#include <cmocka.h>

#include "ecu_app.h"

#define FW_NV_PAGES 12u /* ECU_PAGE_COUNT */
#define FW_NV_PAGE_SIZE 256u
#define FW_HIST 4096u
#define FW_CAN_Q 64u          /* frames waiting for can_recv */
#define FW_CAN_TX 4096u       /* transmitted frames kept (the last ones) */

typedef struct {
    uint32_t now_us;          /* time base: start of the next tick */
    uint32_t exec_us;         /* what the second time read of a tick adds (execution time) */
    uint32_t period_us;       /* fw_run advances now_us by this per tick */
    uint32_t late_us;         /* fw_run adds this once to the next tick's start */
    int time_status;
    unsigned time_calls;
    assg_real_t pos;          /* sensor value */
    int pos_status;
    double plant_gain;        /* mm per rpm per tick; 0: the position only changes when the test sets it */
    int pos_frozen;           /* 1: fw_run does not move pos */
    assg_real_t u;            /* last motor command */
    int motor_status;
    unsigned motor_calls;
    int strict_motor;
    assg_real_t u_hist[FW_HIST]; /* motor commands of the last ticks */
    unsigned n_hist;
    unsigned feeds;
    int strict_wdg;
    ecu_reset_cause_t cause;
    int cause_status;         /* != 0: reset_cause fails with it (the HAL cannot tell) */
    uint8_t nv[FW_NV_PAGES][FW_NV_PAGE_SIZE];
    uint8_t written[FW_NV_PAGES];
    int nv_read_status;       /* != 0: every nv_read fails with it */
    unsigned nv_writes;
    unsigned nv_writes_moving; /* page writes while the last motor command was not 0 */
    unsigned zero_ticks_at_first_write; /* motor commands of 0 in a row before the first page write */
    unsigned zero_run;        /* motor commands of 0 in a row so far */
    uint8_t st_mode;
    uint16_t st_fault;
    unsigned status_calls;
    /* CAN (fw_can_attach wires it into the HAL) */
    ecu_can_frame_t rxq[FW_CAN_Q];
    unsigned rx_head, rx_n;
    ecu_can_frame_t tx[FW_CAN_TX];
    unsigned n_tx;            /* frames sent in total; tx[] keeps the last FW_CAN_TX */
    int can_send_status;
    ecu_can_stats_t can_stats; /* what can_stats reports */
    int can_stats_status;     /* != 0: can_stats fails with it */
    unsigned can_stats_calls;
    ecu_clock_state_t clock;  /* what clock_state reports (fw_clock_attach) */
    int clock_status;         /* != 0: clock_state fails with it */
    ecu_aux_t aux;
} fw_mock_t;

extern fw_mock_t fw_m;        /* the one mock of a test program (reset by fw_setup) */

int mock_wdg_feed(void *ctx);
int mock_motor_set(void *ctx, assg_real_t speed);

/* Give the HAL the mocked CAN functions (send, recv, stats) and aux_read (no CAN by default). */
void fw_can_attach(ecu_hal_t *hal);
/* Give the HAL the mocked clock_state (none by default: the clock is not measured). */
void fw_clock_attach(ecu_hal_t *hal);
/* Queue one frame for the application's next can_recv. */
void fw_can_push(const ecu_can_frame_t *f);
/* Frames sent with identifier id among the kept ones; the last one into *last (may be NULL). */
unsigned fw_can_sent(uint32_t id, ecu_can_frame_t *last);

/* Reset the mock and fill hal with it. */
void fw_mock_reset(ecu_hal_t *hal);
/* fw_mock_reset, then ecu_app_init; asserts ECU_OK. */
void fw_start(ecu_app_t *app, ecu_hal_t *hal);
/* n ticks: tick, record the command, move the plant, advance time. */
void fw_run(ecu_app_t *app, unsigned n);
/* run until the mode is `mode` (at most max ticks); asserts that it got there */
void fw_run_until(ecu_app_t *app, uint32_t mode, unsigned max);
/* start, reach IDLE, ENABLE, one tick: RUN */
void fw_start_run(ecu_app_t *app, ecu_hal_t *hal);
uint32_t fw_mode(const ecu_app_t *app);
uint32_t fw_fault(const ecu_app_t *app);
ecu_diag_t fw_diag(const ecu_app_t *app);
/* a real in the build's type, and back */
assg_real_t fw_r(double x);
double fw_d(assg_real_t x);
/* write a parameter by name; returns the status */
int fw_set_real(ecu_app_t *app, const char *name, double x);
int fw_set_u32(ecu_app_t *app, const char *name, uint32_t x);
double fw_get_real(const ecu_app_t *app, const char *name);

#endif /* FW_MOCK_H */
