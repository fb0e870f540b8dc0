/*
 * The datagram format of python-can's `udp_multicast` interface (python-can
 * 4.6.1, can/interfaces/udp_multicast/utils.py), encoded and decoded with
 * msgpack-c (Debian libmsgpack-dev 4.0, -lmsgpackc).  No sockets here: the
 * transport is can_udpmc.c; the cmocka test (tests/linux/) links this file alone.
 *
 * One datagram is one msgpack map with these 11 keys, in this order (the
 * encoder writes exactly the bytes python's msgpack.packb(use_bin_type=True)
 * writes for the same can.Message):
 *
 *   timestamp (float64), arbitration_id (int, smallest width), is_extended_id,
 *   is_remote_frame, is_error_frame (bool), channel (nil), dlc (int: the data
 *   length), data (bin), is_fd, bitrate_switch, error_state_indicator (bool)
 *
 * (python-can 4.6.1's `dlc` is the data length in bytes, 0..8 for classic CAN.)
 *
 * The decoder is as strict as python-can's receiver, which rebuilds the frame
 * with can.Message(check=True, **map):
 *   - the datagram is exactly one msgpack object, a map with string keys, no
 *     trailing bytes; a key outside the 11 above is an error, and so is a
 *     key given twice (python would keep the last one; we refuse);
 *   - a missing key takes can.Message's default (is_extended_id: True, dlc:
 *     len(data), the rest False/0/empty);
 *   - the check=True rules: arbitration_id >= 0 and < 2^11 (standard) or
 *     < 2^29 (extended); dlc >= 0, <= 8 (<= 64 for FD) and == len(data)
 *     unless it is a remote frame; no remote+error or remote+FD frame; no
 *     bitrate_switch/error_state_indicator outside FD;
 *   - types are strict: flags are msgpack bools, arbitration_id and dlc
 *     non-negative integers, data bin (or nil), channel nil or str, timestamp
 *     an integer or a float that is finite and >= 0 (python-can's bus replaces
 *     the timestamp with its receive time before the check, so this last
 *     rule is ours).
 * A datagram that breaks a rule is CAN_UDPMC_MALFORMED.  A valid message
 * that ecu_can_frame_t cannot hold (an error or FD frame) is
 * CAN_UDPMC_UNSUPPORTED.  A remote frame decodes with rtr = 1, len = its
 * dlc and no data (the encoder writes rtr frames the same way: dlc = len,
 * empty data, as python-can packs them).  The decoder never aborts: msgpack-c 4.0 would try
 * to allocate count x 24 bytes for an array or map header before it reads
 * the elements (an 8-byte datagram can ask for 96 GiB), so a pre-scan first
 * checks that every container count fits in the rest of the datagram (the
 * limit python's msgpack applies by default: max_*_len = buffer size).
 */
#ifndef CAN_UDPMC_CODEC_H
#define CAN_UDPMC_CODEC_H

#include <stddef.h>
#include <stdint.h>

#include "hal.h"

/* The largest datagram python-can receives (its max_buffer). */
#define CAN_UDPMC_MAX_DATAGRAM 4096u
/* The largest datagram the encoder writes (a classic frame: 162 bytes). */
#define CAN_UDPMC_MAX_ENCODED 192u

typedef enum {
    CAN_UDPMC_OK = 0,
    CAN_UDPMC_ERR_ARG = -1,       /* encode: id out of range, len > 8, buffer too small */
    CAN_UDPMC_MALFORMED = -2,     /* decode: not a valid python-can message */
    CAN_UDPMC_UNSUPPORTED = -3    /* decode: a valid error or FD frame */
} can_udpmc_status_t;

/* Encode one frame with the given timestamp [s since the epoch].
 * Returns CAN_UDPMC_OK and the length in *out_len. */
int can_udpmc_encode(const ecu_can_frame_t *frame, double timestamp, uint8_t *buf, size_t cap, size_t *out_len);

/* Decode one datagram.  On CAN_UDPMC_OK, *frame (and *timestamp when not
 * NULL) hold the message; on an error *frame is zeroed. */
int can_udpmc_decode(const uint8_t *buf, size_t len, ecu_can_frame_t *frame, double *timestamp);

#endif /* CAN_UDPMC_CODEC_H */
