/*
 * CAN transports of the Linux port: spec parsing, filters, dispatch (can_port.h).
 */
#include "can_port.h"

#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include <sys/socket.h>
#include <sys/uio.h>

#include <asm/socket.h>     /* SO_RXQ_OVFL, SO_MEMINFO, SO_RCVBUFFORCE (Linux only; hidden by _POSIX_C_SOURCE) */
#include <linux/sock_diag.h> /* SK_MEMINFO_DROPS */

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

/* ---- receive buffer and drop count (both transports) ------------------------------ */
int can_port_set_rcvbuf(can_port_t *p, uint32_t bytes, char *err, size_t err_len)
{
    int v, got = 0;
    socklen_t sl = (socklen_t)sizeof got;
    if (p == NULL || err == NULL || p->fd < 0 || bytes == 0u || bytes > 0x3FFFFFFFu) {
        if (err != NULL) {
            snprintf(err, err_len, "receive buffer: expected 1..%u bytes on an open port", 0x3FFFFFFFu);
        }
        return -1;
    }
    v = (int)bytes;
    /* SO_RCVBUFFORCE needs CAP_NET_ADMIN and ignores rmem_max; SO_RCVBUF is capped at it */
    p->cnt.rcvbuf_forced = (setsockopt(p->fd, SOL_SOCKET, SO_RCVBUFFORCE, &v, (socklen_t)sizeof v) == 0) ? 1u : 0u;
    if (!p->cnt.rcvbuf_forced && setsockopt(p->fd, SOL_SOCKET, SO_RCVBUF, &v, (socklen_t)sizeof v) != 0) {
        snprintf(err, err_len, "%s: setsockopt(SO_RCVBUF, %u): %s", p->name, (unsigned)bytes, strerror(errno));
        return -1;
    }
    if (getsockopt(p->fd, SOL_SOCKET, SO_RCVBUF, &got, &sl) != 0 || got < 0) {
        snprintf(err, err_len, "%s: getsockopt(SO_RCVBUF): %s", p->name, strerror(errno));
        return -1;
    }
    p->cnt.rcvbuf = (uint32_t)got;
    return 0;
}

int can_port_enable_drop_count(can_port_t *p)
{
    const int on = 1;
    return setsockopt(p->fd, SOL_SOCKET, SO_RXQ_OVFL, &on, (socklen_t)sizeof on);
}

/* the socket's drop count is a running total (a u32 in the kernel): keep the largest seen */
static void take_drops(can_port_t *p, uint32_t total)
{
    if (total > p->cnt.rx_dropped) {
        p->cnt.rx_dropped = total;
    }
}

long can_port_recvmsg(can_port_t *p, void *buf, size_t cap, void *src, size_t src_len)
{
    union {
        char buf[CMSG_SPACE(sizeof(uint32_t))];
        struct cmsghdr align;
    } ctl;
    struct iovec iov;
    struct msghdr msg;
    struct cmsghdr *c;
    ssize_t r;
    memset(&msg, 0, sizeof msg);
    iov.iov_base = buf;
    iov.iov_len = cap;
    msg.msg_name = src;
    msg.msg_namelen = (socklen_t)src_len;
    msg.msg_iov = &iov;
    msg.msg_iovlen = 1;
    msg.msg_control = ctl.buf;
    msg.msg_controllen = sizeof ctl.buf;
    r = recvmsg(p->fd, &msg, 0);
    if (r < 0) {
        return -1;
    }
    for (c = CMSG_FIRSTHDR(&msg); c != NULL; c = CMSG_NXTHDR(&msg, c)) {
        if (c->cmsg_level == SOL_SOCKET && c->cmsg_type == SO_RXQ_OVFL && c->cmsg_len >= CMSG_LEN(sizeof(uint32_t))) {
            uint32_t total;
            memcpy(&total, CMSG_DATA(c), sizeof total);
            take_drops(p, total);
        }
    }
    return (long)r; /* a datagram longer than cap comes back as cap bytes (the callers' buffers are one byte
                       longer than the longest valid message, so they see it) */
}

int can_port_tx_hook(can_port_t *p)
{
    if (p->tx_calls < 0xFFFFFFFFu) {
        p->tx_calls++;
    }
    return (p->drop_tx_at != 0u && p->tx_calls == p->drop_tx_at) ? 1 : 0;
}

static uint32_t sat_add(uint32_t a, uint32_t b)
{
    return (a > 0xFFFFFFFFu - b) ? 0xFFFFFFFFu : a + b;
}

int can_port_stats(can_port_t *p, ecu_can_stats_t *st)
{
    uint32_t mi[SK_MEMINFO_VARS];
    socklen_t sl = (socklen_t)sizeof mi;
    if (p == NULL || st == NULL) {
        return ECU_HAL_ERR_ARG;
    }
    memset(mi, 0, sizeof mi);
    if (p->fd >= 0 && getsockopt(p->fd, SOL_SOCKET, SO_MEMINFO, mi, &sl) == 0 &&
        sl >= (socklen_t)((SK_MEMINFO_DROPS + 1) * sizeof mi[0])) {
        take_drops(p, mi[SK_MEMINFO_DROPS]);
    }
    memset(st, 0, sizeof *st);
    st->rx_frames = p->cnt.rx;
    st->rx_dropped = p->cnt.rx_dropped;
    st->rx_errors = sat_add(p->cnt.rx_err, p->cnt.malformed);
    st->tx_frames = p->cnt.tx;
    st->tx_errors = p->cnt.tx_fail;
    st->tx_dropped = 0u; /* a full queue is a failed send here (tx_errors): the socket does not tell them apart */
    st->rcvbuf_bytes = p->cnt.rcvbuf;
    st->have = ECU_CAN_STATS_RX_DROPPED;
    return ECU_HAL_OK;
}

/* both transports: the drop count on every recvmsg, the default receive buffer */
static int rx_setup(can_port_t *p, char *err, size_t err_len)
{
    if (can_port_enable_drop_count(p) != 0) {
        snprintf(err, err_len, "%s: setsockopt(SO_RXQ_OVFL): %s (the kernel would drop frames unseen)", p->name,
                 strerror(errno));
        return -1;
    }
    return can_port_set_rcvbuf(p, CAN_PORT_RCVBUF_DEFAULT, err, err_len);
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
        if (can_socketcan_open(p, spec + sizeof SPEC_SOCKETCAN - 1u, err, err_len) != 0 ||
            rx_setup(p, err, err_len) != 0) {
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
            can_udpmc_open(p, group, port, err, err_len) != 0 || rx_setup(p, err, err_len) != 0) {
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
                           "\"can_filtered\": %u, \"can_own\": %u, \"can_rx_err\": %u, \"can_rx_dropped\": %u, "
                           "\"can_rcvbuf\": %u",
                           (unsigned)c->tx, (unsigned)c->rx, (unsigned)c->tx_fail, (unsigned)c->malformed,
                           (unsigned)c->filtered, (unsigned)c->own, (unsigned)c->rx_err, (unsigned)c->rx_dropped,
                           (unsigned)c->rcvbuf);
    return (n > 0 && (size_t)n < len) ? 0 : -1;
}
