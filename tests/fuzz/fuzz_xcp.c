/*
 * libFuzzer target of the XCP slave (firmware/app/ecu_xcp.c), through the same
 * entry as the CAN protocol's fuzzer (ecu_app_can_rx), run by `make fuzz-xcp`
 * (mk/can.mk; a few seconds in make fuzz-short).
 *
 * An input is a sequence of records, each one XCP command frame:
 *   byte 0: flags  bit 0   run one control tick before the frame
 *                  bit 1   the command code from the next byte, among the ten the
 *                          slave implements (else the first payload byte is the code)
 *                  bit 2   an address from the next two bytes: a region (none, the
 *                          identification, the parameters, the measurements) and an
 *                          offset in it, written to bytes 4..7 (SET_MTA, SHORT_UPLOAD)
 *                  bit 3   remote frame; bit 4 extended identifier
 *                  bit 5   DLC from the next byte (0..15: also invalid lengths), else 8
 *                  bit 6   switch calibration off (bit 7 clear) or on (bit 7 set) first
 *   then the payload bytes.
 * After every frame the harness checks the slave's contract:
 *  - the call succeeds and every frame the slave sends is a standard DLC-8 frame on
 *    0x2C1, at most one per command;
 *  - a command that got no response or an error packet (PID 0xFE) left the
 *    application and the slave's own state (connection, MTA) unchanged;
 *  - the parameter set changes only by a positive DOWNLOAD, and then in exactly the
 *    one parameter whose object the MTA pointed at, to the value the command carried;
 *  - nothing else the control task owns changes (inbox, mode, fault), and the reference
 *    and the controller only by a parameter write (a new period re-initialises the
 *    reference; the controller's reconfiguration is left for the tick).
 */
#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "ecu_app.h"
#include "ecu_xcp.h"
#include "fuzz_hal.h"

/* the hardware of one input (file scope: the HAL's callbacks write it during ecu_app_can_rx) */
static fz_hw_t fz_hw;

static const uint8_t cmds[10] = { ECU_XCP_CMD_CONNECT,    ECU_XCP_CMD_DISCONNECT,         ECU_XCP_CMD_GET_STATUS,
                                  ECU_XCP_CMD_SYNCH,      ECU_XCP_CMD_GET_COMM_MODE_INFO, ECU_XCP_CMD_GET_ID,
                                  ECU_XCP_CMD_SET_MTA,    ECU_XCP_CMD_UPLOAD,             ECU_XCP_CMD_SHORT_UPLOAD,
                                  ECU_XCP_CMD_DOWNLOAD };
static const uint32_t regions[4] = { 0u, ECU_XCP_ADDR_ID, ECU_XCP_ADDR_CAL, ECU_XCP_ADDR_MEAS };

/* what the control task owns besides the parameters */
typedef struct {
    ecu_inbox_t inbox;
    ecu_ref_t ref;
    ecu_ctl_t ctl;
    uint32_t mode, fault;
} fz_snap_t;

static void snap(const ecu_app_t *a, fz_snap_t *s)
{
    memset(s, 0, sizeof *s);
    memcpy(&s->inbox, &a->inbox, sizeof s->inbox);
    memcpy(&s->ref, &a->ref, sizeof s->ref);
    memcpy(&s->ctl, &a->ctl, sizeof s->ctl);
    s->mode = a->mode;
    s->fault = a->fault;
}

/* the ids whose values differ between two parameter sets: how many, and the first */
static uint32_t changed_params(const ecu_params_t *a, const ecu_params_t *b, uint32_t *first)
{
    uint32_t id, n = 0u;
    for (id = 0; id < ecu_param_count(); id++) {
        ecu_pval_t va, vb;
        (void)ecu_params_get(a, id, &va);
        (void)ecu_params_get(b, id, &vb);
        if (memcmp(&va, &vb, sizeof va) != 0) { /* NOLINT(bugprone-suspicious-memory-comparison,cert-exp42-c,cert-flp37-c) */
            if (n == 0u) {
                *first = id;
            }
            n++;
        }
    }
    return n;
}

/* 1 if parameter id now holds the value of the DOWNLOAD's 4 bytes (rounded to the build's format) */
static int holds(const ecu_app_t *a, uint32_t id, uint32_t bits)
{
    const ecu_param_desc_t *d = NULL;
    ecu_pval_t v, w;
    memset(&w, 0, sizeof w);
    (void)ecu_param_desc(id, &d);
    (void)ecu_app_param_read(a, id, &v);
    if (d->type == ECU_PT_U32) {
        return v.u == bits;
    }
    if (d->type == ECU_PT_COEF) {
        return ecu_proto_f32_to_coef(bits, &w.c) == ECU_OK && w.c == v.c;
    }
    return ecu_proto_f32_to_real(bits, &w.r) == ECU_OK && w.r == v.r;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    static ecu_app_t app;
    static ecu_params_t params_before;
    ecu_hal_t hal;
    size_t i = 0;
    unsigned t;
    fz_hal_fill(&hal, &fz_hw);
    if (ecu_app_init(&app, &hal) != ECU_OK) {
        abort();
    }
    for (t = 0; t < 4u; t++) { /* to IDLE */
        (void)ecu_app_tick(&app);
        fz_hw.now += 1000u;
    }
    while (i < size) {
        const uint8_t flags = data[i++];
        ecu_can_frame_t f;
        fz_snap_t before, after;
        ecu_xcp_t xb;
        uint32_t verdict = 0xFFu, sent0, first = 0u;
        int negative, wrote;
        memset(&f, 0, sizeof f);
        if ((flags & 0x01u) != 0u) {
            if (ecu_app_tick(&app) != ECU_OK) {
                abort();
            }
            fz_hw.now += 1000u;
        }
        if ((flags & 0x40u) != 0u && ecu_app_xcp_calibration(&app, (flags & 0x80u) ? 1u : 0u) != ECU_OK) {
            abort();
        }
        f.id = ECU_XCP_ID_CMD_BASE + 1u;
        f.len = 8u;
        if ((flags & 0x20u) != 0u && i < size) {
            f.len = data[i++] & 0x0Fu;
        }
        {
            const size_t n = (f.len < 8u) ? f.len : 8u;
            /* cppcheck-suppress knownConditionTrueFalse */
            const size_t take = (size - i < n) ? size - i : n;
            memcpy(f.data, data + i, take);
            i += take;
        }
        if ((flags & 0x02u) != 0u) {
            f.data[0] = cmds[f.data[1] % 10u];
        }
        if ((flags & 0x04u) != 0u && i + 1u < size) {
            const uint32_t addr = regions[data[i] & 3u] + data[i + 1u];
            i += 2u;
            f.data[3] = 0u;
            f.data[4] = (uint8_t)addr;
            f.data[5] = (uint8_t)(addr >> 8);
            f.data[6] = (uint8_t)(addr >> 16);
            f.data[7] = (uint8_t)(addr >> 24);
        }
        f.rtr = (uint8_t)((flags >> 3) & 1u);
        f.ext = (uint8_t)((flags >> 4) & 1u);
        snap(&app, &before);
        params_before = app.params;
        xb = app.xcp;
        sent0 = fz_hw.sent;
        if (ecu_app_can_rx(&app, &f, &verdict) != ECU_OK || verdict >= ECU_PROTO_VERDICTS) {
            abort();
        }
        snap(&app, &after);
        if (fz_hw.sent > sent0 + 1u) {
            abort(); /* one response per command at most */
        }
        if (fz_hw.sent == sent0 + 1u && (fz_hw.last.id != ECU_XCP_ID_RES_BASE + 1u || fz_hw.last.ext || fz_hw.last.len != 8u)) {
            abort();
        }
        negative = (fz_hw.sent == sent0 || fz_hw.last.data[0] == ECU_XCP_PID_ERR) ? 1 : 0;
        if (negative && (app.xcp.connected != xb.connected || app.xcp.mta != xb.mta || app.xcp.cal_on != xb.cal_on)) {
            abort(); /* a refused or ignored command moved the slave */
        }
        wrote = (!negative && f.data[0] == ECU_XCP_CMD_DOWNLOAD) ? 1 : 0;
        if (memcmp(&before.inbox, &after.inbox, sizeof before.inbox) != 0 || /* NOLINT(bugprone-suspicious-memory-comparison,cert-exp42-c,cert-flp37-c) */
            before.mode != after.mode || before.fault != after.fault) {
            abort(); /* XCP reaches the control task only through the parameters */
        }
        if (!wrote && (memcmp(&before.ref, &after.ref, sizeof before.ref) != 0 || /* NOLINT(bugprone-suspicious-memory-comparison,cert-exp42-c,cert-flp37-c) */
                       memcmp(&before.ctl, &after.ctl, sizeof before.ctl) != 0)) { /* NOLINT(bugprone-suspicious-memory-comparison,cert-exp42-c,cert-flp37-c) */
            abort(); /* only a parameter write may (a new period re-initialises the reference) */
        }
        switch (changed_params(&params_before, &app.params, &first)) {
        case 0u:
            break;
        case 1u:
            /* only a positive DOWNLOAD of that very object, with its value */
            if (!wrote || !xb.cal_on || xb.mta != ECU_XCP_ADDR_CAL + ECU_XCP_OBJ_BYTES * first ||
                !holds(&app, first,
                       (uint32_t)f.data[2] | ((uint32_t)f.data[3] << 8) | ((uint32_t)f.data[4] << 16) |
                           ((uint32_t)f.data[5] << 24))) {
                abort();
            }
            break;
        default:
            abort(); /* never more than one parameter */
        }
    }
    (void)ecu_app_tick(&app);
    return 0;
}
