/*
 * CAN transports of the Linux port: spec parsing, filters, dispatch (can_port.h).
 */
#include "can_port.h"

#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

static const char SPEC_SOCKETCAN[] = "socketcan:";
static const char SPEC_UDPMC[] = "udp_multicast:";

int can_port_filter_match(const can_port_filter_t *filters, size_t n, uint32_t id)
{
    size_t i;
    if (n == 0u) {
        return 1;
    }
    for (i = 0; i < n; i++) {
        const uint32_t m = filters[i].mask & 0x7FFu;
        if ((id & m) == (filters[i].id & m)) {
            return 1;
        }
    }
    return 0;
}

size_t port_can_filters(uint32_t node, can_port_filter_t *out, size_t cap)
{
    static const uint32_t bases[PORT_CAN_N_RX_BASES] = PORT_CAN_RX_BASES;
    size_t i;
    if (node < PORT_CAN_NODE_MIN || node > PORT_CAN_NODE_MAX || out == NULL || cap < PORT_CAN_N_RX_BASES) {
        return 0;
    }
    for (i = 0; i < PORT_CAN_N_RX_BASES; i++) {
        out[i].id = bases[i] + node;
        out[i].mask = 0x7FFu;
    }
    return PORT_CAN_N_RX_BASES;
}

/* "GROUP[:PORT]" -> group string and port */
static int parse_group(const char *s, char *group, size_t glen, unsigned *port, char *err, size_t err_len)
{
    const char *colon = strrchr(s, ':');
    size_t n = (colon != NULL) ? (size_t)(colon - s) : strlen(s);
    *port = CAN_PORT_UDPMC_DEFAULT_PORT;
    if (colon != NULL && strchr(s, ':') != colon) {
        snprintf(err, err_len, "udp_multicast:%s: IPv6 groups are not supported (IPv6 multicast on lo alone "
                 "does not work); use an IPv4 group, e.g. udp_multicast:239.74.163.2", s);
        return -1;
    }
    if (n == 0u || n >= glen) {
        snprintf(err, err_len, "udp_multicast: expected udp_multicast:GROUP[:PORT] (e.g. udp_multicast:239.74.163.2)");
        return -1;
    }
    memcpy(group, s, n);
    group[n] = '\0';
    if (colon != NULL) {
        char *end = NULL;
        long v;
        errno = 0;
        v = strtol(colon + 1, &end, 10);
        if (end == colon + 1 || *end != '\0' || errno != 0 || v < 1 || v > 65535) {
            snprintf(err, err_len, "udp_multicast: bad port '%s' (1..65535)", colon + 1);
            return -1;
        }
        *port = (unsigned)v;
    }
    return 0;
}

int can_port_open(can_port_t *p, const char *spec, const can_port_filter_t *filters, size_t n,
                  char *err, size_t err_len)
{
    size_t i;
    if (p == NULL || spec == NULL || err == NULL || (filters == NULL && n > 0u)) {
        return -1;
    }
    memset(p, 0, sizeof *p);
    p->fd = -1;
    p->tx_fd = -1;
    err[0] = '\0';
    if (n > CAN_PORT_MAX_FILTERS) {
        snprintf(err, err_len, "at most %u CAN filters", (unsigned)CAN_PORT_MAX_FILTERS);
        return -1;
    }
    for (i = 0; i < n; i++) {
        if (filters[i].id > 0x7FFu || filters[i].mask > 0x7FFu) {
            snprintf(err, err_len, "CAN filter %u: id 0x%x / mask 0x%x is not 11-bit", (unsigned)i,
                     (unsigned)filters[i].id, (unsigned)filters[i].mask);
            return -1;
        }
        p->filters[i] = filters[i];
    }
    p->n_filters = n;
    snprintf(p->name, sizeof p->name, "%s", spec);
    if (strncmp(spec, SPEC_SOCKETCAN, sizeof SPEC_SOCKETCAN - 1u) == 0) {
        p->kind = CAN_PORT_SOCKETCAN;
        if (can_socketcan_open(p, spec + sizeof SPEC_SOCKETCAN - 1u, err, err_len) != 0) {
            can_port_close(p);
            return -1;
        }
        return 0;
    }
    if (strncmp(spec, SPEC_UDPMC, sizeof SPEC_UDPMC - 1u) == 0) {
        char group[64];
        unsigned port;
        p->kind = CAN_PORT_UDPMC;
        if (parse_group(spec + sizeof SPEC_UDPMC - 1u, group, sizeof group, &port, err, err_len) != 0 ||
            can_udpmc_open(p, group, port, err, err_len) != 0) {
            can_port_close(p);
            return -1;
        }
        return 0;
    }
    snprintf(err, err_len, "unknown CAN transport '%s': expected socketcan:IFACE or udp_multicast:GROUP[:PORT]",
             spec);
    return -1;
}

int can_port_send(can_port_t *p, const ecu_can_frame_t *frame)
{
    if (p == NULL || frame == NULL) {
        return ECU_HAL_ERR_ARG;
    }
    if (frame->len > 8u || frame->id >= (frame->ext ? 0x20000000u : 0x800u)) {
        p->cnt.tx_fail++;
        return ECU_HAL_ERR_ARG;
    }
    switch (p->kind) {
    case CAN_PORT_SOCKETCAN: return can_socketcan_send(p, frame);
    case CAN_PORT_UDPMC: return can_udpmc_send(p, frame);
    default:
        p->cnt.tx_fail++;
        return ECU_HAL_ERR;
    }
}

int can_port_recv(can_port_t *p, ecu_can_frame_t *frame)
{
    if (p == NULL || frame == NULL) {
        return ECU_HAL_ERR_ARG;
    }
    switch (p->kind) {
    case CAN_PORT_SOCKETCAN: return can_socketcan_recv(p, frame);
    case CAN_PORT_UDPMC: return can_udpmc_recv(p, frame);
    default: return ECU_HAL_ERR;
    }
}

void can_port_close(can_port_t *p)
{
    if (p == NULL) {
        return;
    }
    if (p->fd >= 0) {
        (void)close(p->fd);
        p->fd = -1;
    }
    if (p->tx_fd >= 0) {
        (void)close(p->tx_fd);
        p->tx_fd = -1;
    }
    p->kind = CAN_PORT_NONE;
}

int can_port_counters_json(const can_port_counters_t *c, char *buf, size_t len)
{
    const int n = snprintf(buf, len,
                           "\"can_tx\": %u, \"can_rx\": %u, \"can_tx_fail\": %u, \"can_malformed\": %u, "
                           "\"can_filtered\": %u, \"can_own\": %u, \"can_rx_err\": %u",
                           (unsigned)c->tx, (unsigned)c->rx, (unsigned)c->tx_fail, (unsigned)c->malformed,
                           (unsigned)c->filtered, (unsigned)c->own, (unsigned)c->rx_err);
    return (n > 0 && (size_t)n < len) ? 0 : -1;
}
