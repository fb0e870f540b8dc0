/*
 * bxCAN driver of the STM32F405 port (RM0090 32: CAN1).
 *
 *   bit timing   computed from the APB1 clock for a bit rate (bxcan_timing):
 *                the largest number of time quanta (8..25) that divides the
 *                clock evenly and puts the sample point nearest 87.5 %
 *                (CiA 301's recommendation), SJW 1 tq; RM0090 32.7.7:
 *                bit time = tq (1 + (TS1+1) + (TS2+1)), tq = (BRP+1) / f_APB1
 *   init         the handshake of 32.4.1: leave sleep, INRQ, wait INAK (bounded),
 *                BTR and MCR (ABOM: automatic bus-off recovery; TXFP = 0:
 *                mailboxes by identifier; automatic retransmission), filters,
 *                leave INRQ and wait until INAK clears (11 recessive bits seen, bounded)
 *   filters      16-bit identifier list mode (32.7.4), four standard ids per
 *                bank, all to FIFO 0: the protocol's master ids (ecu_proto_filters)
 *   transmit     a priority queue (lowest identifier first, first-in first-out
 *                among equal ids) in front of the three mailboxes; a frame
 *                goes to a mailbox only while no frame of the same identifier
 *                is pending in another one (the hardware would send equal ids
 *                by mailbox number, out of order); with the three mailboxes
 *                busy, a queued frame of a higher priority aborts (ABRQ) the
 *                lowest-priority mailbox, whose frame goes back into the queue
 *                (one abort at a time)
 *   receive      FIFO 0 interrupt: every waiting frame is copied to a ring and
 *                released (RFOM); overruns (FOVR) and ring overflows are counted
 *   errors       the status-change interrupt: TEC, REC, last error code,
 *                error-warning / error-passive / bus-off entries, bus-off
 *                recoveries; at bus-off the queue is flushed and the pending
 *                mailboxes aborted, so nothing stale goes out after the recovery
 *                (ABOM recovers after 128 x 11 recessive bits; leaving
 *                bus-off raises no interrupt, so bxcan_send looks at CAN_ESR while
 *                the driver is in bus-off)
 *
 * Counters are in bxcan_stats_t.  The send and receive functions run in the
 * control task, the *_isr functions in the CAN interrupts; the shared queue
 * and ring are touched with interrupts masked.
 */
#ifndef BXCAN_H
#define BXCAN_H

#include <stdint.h>

#include "hal.h"

#define BXCAN_TXQ 16u   /*!< software transmit queue (frames) */
#define BXCAN_RXQ 32u   /*!< software receive ring (frames): two ticks' worth of the protocol */
#define BXCAN_MAX_IDS 8u

#define BXCAN_OK 0
#define BXCAN_ERR_ARG (-1)
#define BXCAN_ERR_TIMING (-2)       /*!< no bit timing for this clock and bit rate */
#define BXCAN_ERR_INIT_TIMEOUT (-3) /*!< INAK did not set after INRQ */
#define BXCAN_ERR_LEAVE_TIMEOUT (-4) /*!< INAK did not clear: no 11 recessive bits (bus stuck or absent) */
#define BXCAN_ERR_FULL (-5)         /*!< transmit queue full */
#define BXCAN_ERR_BUSOFF (-6)       /*!< bus-off: nothing is queued until the recovery */
#define BXCAN_ERR_EMPTY (-7)

typedef enum {
    BXCAN_ERROR_ACTIVE = 0,
    BXCAN_ERROR_WARNING = 1,  /*!< TEC or REC >= 96 */
    BXCAN_ERROR_PASSIVE = 2,  /*!< TEC or REC > 127 */
    BXCAN_BUS_OFF = 3         /*!< TEC > 255 */
} bxcan_state_t;

typedef struct {
    uint32_t brp;             /*!< prescaler (BRP + 1) */
    uint32_t tq;              /*!< time quanta per bit */
    uint32_t ts1;             /*!< bit segment 1 [tq] (TS1 + 1) */
    uint32_t ts2;             /*!< bit segment 2 [tq] (TS2 + 1) */
    uint32_t sjw;             /*!< resynchronisation jump width [tq] */
    uint32_t sample_permille; /*!< sample point, 1000 * (1 + ts1) / tq */
    uint32_t btr;             /*!< the CAN_BTR value */
} bxcan_timing_t;

/** The driver's counters (mapped into the Diagnostics telemetry by the port). */
typedef struct {
    uint32_t tx_queued;       /*!< frames accepted by bxcan_send */
    uint32_t tx_ok;           /*!< transmissions confirmed (TXOK) */
    uint32_t tx_aborted;      /*!< requests completed without TXOK */
    uint32_t tx_arb_lost;     /*!< arbitration lost (ALST), retried by the hardware */
    uint32_t tx_errors;       /*!< transmission errors (TERR) */
    uint32_t tx_queue_full;   /*!< frames refused: queue full */
    uint32_t tx_busoff_drop;  /*!< frames refused or flushed in bus-off (queue and mailboxes) */
    uint32_t tx_preempted;    /*!< mailboxes aborted for a higher-priority frame (the frame is sent later) */
    uint32_t rx_frames;       /*!< frames taken from the FIFO */
    uint32_t rx_fifo_overruns; /*!< FOVR events: the hardware FIFO lost at least one frame each (the
                                    hardware has no count: a lower bound; the protocol's E2E counters
                                    see every lost master frame) */
    uint32_t rx_ring_overflow; /*!< frames dropped: the software ring was full */
    uint32_t bus_errors;      /*!< status interrupts with a last error code (stuff, form, ack, bit, CRC) */
    uint32_t warning_entries; /*!< entries into error-warning */
    uint32_t passive_entries; /*!< entries into error-passive */
    uint32_t busoff_entries;  /*!< entries into bus-off */
    uint32_t busoff_recoveries; /*!< returns from bus-off (ABOM) */
    uint32_t tec, rec;        /*!< error counters at the last status update */
    uint32_t last_lec;        /*!< last error code (0 none .. 6 CRC) */
    uint32_t state;           /*!< bxcan_state_t */
} bxcan_stats_t;

typedef struct {
    uint32_t base;                      /*!< CAN1 registers */
    ecu_can_frame_t txq[BXCAN_TXQ];     /*!< sorted: txq[0] is sent first */
    uint32_t txq_seq[BXCAN_TXQ];        /*!< arrival numbers (FIFO among equal ids) */
    uint32_t txq_n;
    uint32_t seq;
    uint32_t mb_id[3];                  /*!< identifier pending in each mailbox */
    uint32_t mb_busy[3];
    ecu_can_frame_t mb_frame[3];        /*!< the frame in each mailbox (put back after a preemption) */
    uint32_t mb_seq[3];                 /*!< its arrival number */
    uint32_t mb_abort[3];               /*!< 0 none, 1 aborted for a higher priority (requeued), 2 at bus-off (dropped) */
    ecu_can_frame_t rxq[BXCAN_RXQ];
    uint32_t rx_head, rx_n;
    bxcan_stats_t st;
} bxcan_t;

/** Bit timing for bitrate from pclk_hz. \return BXCAN_OK, BXCAN_ERR_ARG, BXCAN_ERR_TIMING */
int bxcan_timing(uint32_t pclk_hz, uint32_t bitrate, bxcan_timing_t *t);
/**
 * Initialise the controller at base (CAN1: STM32_CAN1_BASE; clocks and pins are the port's):
 * bit timing, filters for the n_ids standard identifiers, interrupts.  polls bounds each wait.
 * \return BXCAN_OK; BXCAN_ERR_ARG, BXCAN_ERR_TIMING, BXCAN_ERR_INIT_TIMEOUT, BXCAN_ERR_LEAVE_TIMEOUT
 *         (then the controller is configured and joins the bus when it sees it idle)
 */
int bxcan_init(bxcan_t *c, uint32_t base, uint32_t pclk_hz, uint32_t bitrate, const uint32_t *ids, uint32_t n_ids,
               uint32_t polls);
/** Queue one frame. \return BXCAN_OK, BXCAN_ERR_ARG, BXCAN_ERR_FULL, BXCAN_ERR_BUSOFF */
int bxcan_send(bxcan_t *c, const ecu_can_frame_t *f);
/** Take one received frame. \return BXCAN_OK, BXCAN_ERR_EMPTY, BXCAN_ERR_ARG */
int bxcan_recv(bxcan_t *c, ecu_can_frame_t *f);
/** CAN1_TX interrupt: completed mailboxes, then refill from the queue. */
void bxcan_tx_isr(bxcan_t *c);
/** CAN1_RX0 interrupt: drain FIFO 0. */
void bxcan_rx0_isr(bxcan_t *c);
/** CAN1_SCE interrupt: error counters and state. */
void bxcan_sce_isr(bxcan_t *c);
/** The counters, with the error counters and state read from CAN_ESR now. \return BXCAN_OK, BXCAN_ERR_ARG */
int bxcan_stats(bxcan_t *c, bxcan_stats_t *out);

#endif /* BXCAN_H */
