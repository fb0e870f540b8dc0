/*
 * E2E protection of the master's frames (ecu_e2e.h, docs/can.md).
 */
#include "ecu_e2e.h"

#include <stddef.h>

#include "ecu_status.h"

/* CRC-8, polynomial x^8 + x^4 + x^3 + x^2 + 1 (0x1D), MSB first, four bits per step. */
static const uint8_t crc8_nibble[16] = {
    0x00u, 0x1Du, 0x3Au, 0x27u, 0x74u, 0x69u, 0x4Eu, 0x53u,
    0xE8u, 0xF5u, 0xD2u, 0xCFu, 0x9Cu, 0x81u, 0xA6u, 0xBBu,
};

uint8_t ecu_crc8(uint8_t crc, const uint8_t *data, uint32_t len)
{
    uint32_t i;
    if (data == NULL) {
        return crc;
    }
    for (i = 0; i < len; i++) {
        crc ^= data[i];
        crc = (uint8_t)((uint8_t)(crc << 4) ^ crc8_nibble[crc >> 4]);
        crc = (uint8_t)((uint8_t)(crc << 4) ^ crc8_nibble[crc >> 4]);
    }
    return crc;
}

uint8_t ecu_e2e_crc(uint32_t id, const uint8_t *data, uint32_t len)
{
    uint8_t did[2];
    uint8_t crc;
    did[0] = (uint8_t)(id & 0xFFu);
    did[1] = (uint8_t)((id >> 8) & 0xFFu);
    crc = ecu_crc8(0x00u, did, 2u);
    if (data == NULL || len < 2u) {
        return crc;
    }
    return ecu_crc8(crc, data + 1, len - 1u);
}

int ecu_e2e_rx_reset(ecu_e2e_rx_t *s)
{
    if (s == NULL) {
        return ECU_ERR_NULL;
    }
    s->synced = 0u;
    s->last = 0u;
    s->cand_valid = 0u;
    s->cand = 0u;
    return ECU_OK;
}

int ecu_e2e_rx_check(const ecu_e2e_rx_t *s, uint8_t counter, uint32_t *verdict)
{
    uint32_t delta;
    if (s == NULL || verdict == NULL) {
        return ECU_ERR_NULL;
    }
    if (counter >= ECU_E2E_COUNTER_MOD) {
        *verdict = ECU_E2E_INVALID;
        return ECU_OK;
    }
    if (!s->synced) {
        *verdict = ECU_E2E_OK;
        return ECU_OK;
    }
    delta = ((uint32_t)counter + ECU_E2E_COUNTER_MOD - (uint32_t)s->last) % ECU_E2E_COUNTER_MOD;
    if ((delta >= 1u && delta <= ECU_E2E_MAX_DELTA) ||
        /* or resynchronised on the candidate */
        (s->cand_valid && (uint32_t)counter == ((uint32_t)s->cand + 1u) % ECU_E2E_COUNTER_MOD)) {
        *verdict = ECU_E2E_OK;
    } else {
        *verdict = (delta == 0u) ? ECU_E2E_REPEATED : ECU_E2E_STALE;
    }
    return ECU_OK;
}

int ecu_e2e_rx_accept(ecu_e2e_rx_t *s, uint8_t counter)
{
    if (s == NULL) {
        return ECU_ERR_NULL;
    }
    if (counter >= ECU_E2E_COUNTER_MOD) {
        return ECU_ERR_ARG;
    }
    s->synced = 1u;
    s->last = counter;
    s->cand_valid = 0u;
    return ECU_OK;
}

int ecu_e2e_rx_reject(ecu_e2e_rx_t *s, uint8_t counter)
{
    if (s == NULL) {
        return ECU_ERR_NULL;
    }
    if (counter >= ECU_E2E_COUNTER_MOD) {
        return ECU_ERR_ARG;
    }
    s->cand_valid = 1u;
    s->cand = counter;
    return ECU_OK;
}
