/*
 * libFuzzer target of the CAN frame handler (firmware/app/ecu_proto.c), run
 * by `make fuzz` (mk/can.mk) for at least a million inputs.
 *
 * An input is a sequence of records, each one frame or one control tick:
 *   byte 0: flags  bit 0-1 message (Command, Reference, Setpoint, ParamRequest),
 *                  bit 2  a foreign identifier (the next byte is its low bits),
 *                  bit 3  extended identifier, bit 4 remote frame,
 *                  bit 5  seal the frame with a correct CRC (so that the fuzzer
 *                         reaches the checks behind the CRC),
 *                  bit 6  run one control tick before the frame,
 *                  bit 7  DLC from the next byte instead of the message length
 *   then the payload bytes.
 * The application runs on a minimal HAL (a constant sensor, a motor sink, a
 * CAN sink that counts frames).  After every frame the harness checks the
 * handler's contract: the call succeeds, the verdict is known, and a frame
 * that was not accepted left the application state unchanged: the parameter
 * set, the requests for the next tick, the mode, the fault, the controller
 * and the reference generator (counters and the E2E candidate may change).
 */
#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "assg_can.h"
#include "ecu_app.h"
#include "ecu_e2e.h"
#include "ecu_proto.h"
#include "fuzz_hal.h"

static const uint32_t msg_ids[4] = { ASSG_CAN_COMMAND_FRAME_ID, ASSG_CAN_REFERENCE_FRAME_ID,
                                     ASSG_CAN_SETPOINT_FRAME_ID, ASSG_CAN_PARAM_REQUEST_FRAME_ID };
static const uint8_t msg_len[4] = { ASSG_CAN_COMMAND_LENGTH, ASSG_CAN_REFERENCE_LENGTH, ASSG_CAN_SETPOINT_LENGTH,
                                    ASSG_CAN_PARAM_REQUEST_LENGTH };

/* the part of the application that a rejected frame must not touch */
typedef struct {
    ecu_params_t params;
    ecu_inbox_t inbox;
    ecu_ref_t ref;
    ecu_ctl_t ctl;
    uint32_t mode, fault, ctl_dirty;
} fz_snap_t;

/* byte images of the members (memcpy: their padding too), on a zeroed snapshot */
static void snap(const ecu_app_t *a, fz_snap_t *s)
{
    memset(s, 0, sizeof *s);
    memcpy(&s->params, &a->params, sizeof s->params);
    memcpy(&s->inbox, &a->inbox, sizeof s->inbox);
    memcpy(&s->ref, &a->ref, sizeof s->ref);
    memcpy(&s->ctl, &a->ctl, sizeof s->ctl);
    s->mode = a->mode;
    s->fault = a->fault;
    s->ctl_dirty = a->ctl_dirty;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    /* one instance per input, owned here (no state survives between inputs) */
    static ecu_app_t app;
    fz_hw_t hw;
    ecu_hal_t hal;
    size_t i = 0;
    unsigned t;
    fz_hal_fill(&hal, &hw);
    if (ecu_app_init(&app, &hal) != ECU_OK) {
        abort();
    }
    for (t = 0; t < 4u; t++) { /* to IDLE */
        (void)ecu_app_tick(&app);
        hw.now += 1000u;
    }
    while (i < size) {
        const uint8_t flags = data[i++];
        const uint32_t m = flags & 3u;
        ecu_can_frame_t f;
        fz_snap_t before, after;
        uint32_t verdict = 0xFFu;
        uint8_t len = msg_len[m];
        memset(&f, 0, sizeof f);
        if ((flags & 0x40u) != 0u) {
            if (ecu_app_tick(&app) != ECU_OK) {
                abort();
            }
            hw.now += 1000u;
        }
        f.id = msg_ids[m];
        if ((flags & 0x04u) != 0u && i < size) {
            f.id = (f.id & ~0xFFu) | data[i++];
        }
        if ((flags & 0x08u) != 0u) {
            f.ext = 1u;
            if (i < size) {
                f.id |= (uint32_t)data[i++] << 11;
            }
        }
        f.rtr = (uint8_t)((flags >> 4) & 1u);
        if ((flags & 0x80u) != 0u && i < size) {
            len = data[i++] & 0x0Fu; /* 0..15: also invalid lengths */
        }
        f.len = len;
        {
            const size_t n = (len < 8u) ? len : 8u;
            /* false positive: n is 0..8, and size - i is 0 once the input is used up */
            /* cppcheck-suppress knownConditionTrueFalse */
            const size_t take = (size - i < n) ? size - i : n;
            memcpy(f.data, data + i, take);
            i += take;
        }
        if ((flags & 0x20u) != 0u && len >= 2u && len <= 8u) {
            f.data[0] = ecu_e2e_crc(f.id, f.data, len);
        }
        snap(&app, &before);
        if (ecu_app_can_rx(&app, &f, &verdict) != ECU_OK || verdict >= ECU_PROTO_VERDICTS) {
            abort();
        }
        snap(&app, &after);
        /* the byte images: any byte written counts, padding included (the stricter test) */
        if (verdict != ECU_PROTO_ACCEPTED &&
            memcmp(&before, &after, sizeof before) != 0) { /* NOLINT(bugprone-suspicious-memory-comparison,cert-exp42-c,cert-flp37-c) */
            abort(); /* a rejected or ignored frame changed the application */
        }
    }
    (void)ecu_app_tick(&app);
    return 0;
}
