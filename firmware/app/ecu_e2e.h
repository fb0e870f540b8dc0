/**
 * \file ecu_e2e.h
 * \brief End-to-end protection of the master's frames (docs/can.md, "E2E"):
 *        AUTOSAR E2E Profile 1 style CRC-8 and a 4-bit alive counter.
 *
 * CRC: polynomial 0x1D, initial value 0x00, final xor 0x00, not reflected
 * (the effective parameters of Profile 1; the check value of "123456789" is
 * 0x37).  It covers the 16-bit data id (the frame's identifier, low byte then
 * high byte) and then the payload bytes 1 .. len-1 (byte 0 holds the CRC).
 *
 * Alive counter: 0..14 (15 is invalid), one sequence shared by all master
 * frames to one ECU.  The receiver:
 *  - accepts the first frame after a (re)start or after the master was silent
 *    for the resynchronisation time (it is not synchronised);
 *  - then accepts a counter that advanced by 1..ECU_E2E_MAX_DELTA (mod 15):
 *    up to two frames in between may be lost;
 *  - rejects a repeated (delta 0) or stale (delta > ECU_E2E_MAX_DELTA) counter
 *    and keeps it as a resynchronisation candidate: the next frame whose
 *    counter is the candidate's plus 1 is accepted.  A master that restarts
 *    therefore loses at most one frame, and a replayed single frame is never
 *    accepted.
 */
#ifndef ECU_E2E_H
#define ECU_E2E_H

#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#define ECU_E2E_COUNTER_MOD 15u  /*!< counter values 0..14 */
#define ECU_E2E_MAX_DELTA 3u     /*!< largest accepted counter step */

/** \brief Verdict on a received counter. */
typedef enum {
    ECU_E2E_OK = 0,            /*!< in sequence (or the first frame) */
    ECU_E2E_REPEATED = 1,      /*!< the same counter as the last accepted frame */
    ECU_E2E_STALE = 2,         /*!< too far from the last accepted counter (old or many lost) */
    ECU_E2E_INVALID = 3        /*!< counter 15 */
} ecu_e2e_verdict_t;

/** \brief Receiver state of one alive-counter sequence. */
typedef struct {
    uint8_t synced;            /*!< a frame has been accepted since the last (re)synchronisation */
    uint8_t last;              /*!< counter of the last accepted frame */
    uint8_t cand_valid;        /*!< a rejected counter is kept as resynchronisation candidate */
    uint8_t cand;              /*!< that counter */
} ecu_e2e_rx_t;

/** \brief CRC-8 (0x1D, init 0, xor-out 0) of \p len bytes, continuing from \p crc. */
uint8_t ecu_crc8(uint8_t crc, const uint8_t *data, uint32_t len);
/** \brief The Profile 1 CRC of a frame: data id \p id (16 bits), then bytes 1..len-1. */
uint8_t ecu_e2e_crc(uint32_t id, const uint8_t *data, uint32_t len);

/** \brief Forget the sequence: the next frame is accepted as the first. */
int ecu_e2e_rx_reset(ecu_e2e_rx_t *s);
/** \brief Judge \p counter without changing the state (\p verdict: ecu_e2e_verdict_t). */
int ecu_e2e_rx_check(const ecu_e2e_rx_t *s, uint8_t counter, uint32_t *verdict);
/** \brief The frame with \p counter was accepted: it becomes the reference. */
int ecu_e2e_rx_accept(ecu_e2e_rx_t *s, uint8_t counter);
/** \brief The frame with \p counter was rejected as repeated or stale: keep it as the candidate. */
int ecu_e2e_rx_reject(ecu_e2e_rx_t *s, uint8_t counter);

#ifdef __cplusplus
}
#endif

#endif /* ECU_E2E_H */
