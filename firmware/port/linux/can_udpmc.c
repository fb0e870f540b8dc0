/*
 * udp_multicast:GROUP[:PORT], python-can's udp_multicast bus over IPv4 (can_port.h,
 * can_udpmc_codec.h).
 *
 * Sockets, as python-can sets up its own (can/interfaces/udp_multicast/bus.py):
 *   - rx: SO_REUSEADDR + SO_REUSEPORT (python-can sets both, and Linux wants
 *     every socket sharing the port to set SO_REUSEPORT), bound to GROUP:PORT
 *     (not INADDR_ANY, and IP_MULTICAST_ALL off, so that a bus on another
 *     group with the same port is not heard), joined with IP_ADD_MEMBERSHIP
 *     on the default interface;
 *   - tx: its own socket (an ephemeral port), TTL 1 (python-can's hop_limit),
 *     IP_MULTICAST_LOOP on, connected to GROUP:PORT so that getsockname()
 *     gives the source address and port our datagrams carry: the rx side
 *     drops exactly those (our own frames), and keeps every other sender's,
 *     also another ECU's or python-can's on this host.
 * The receiving socket has SO_RXQ_OVFL on and a large receive buffer (can_port.c):
 * the kernel's drops of datagrams for it are counted (rx_dropped), not silent.
 * Timestamps are the wall clock (CLOCK_REALTIME) in seconds, as python-can's
 * Message timestamps; a python-can receiver replaces them with its receive time.
 */
/* struct ip_mreq, IP_MULTICAST_ALL: glibc's feature-test macro (a reserved name by design) */
#define _DEFAULT_SOURCE 1 /* NOLINT(bugprone-reserved-identifier,cert-dcl37-c,cert-dcl51-cpp) */

#include "can_port.h"
#include "can_udpmc_codec.h"

#include <errno.h>
#include <fcntl.h>
#include <stdio.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>

static int set_int(int fd, int level, int opt, int v)
{
    return setsockopt(fd, level, opt, &v, (socklen_t)sizeof v);
}

static int set_nonblock(int fd)
{
    const int fl = fcntl(fd, F_GETFL, 0);
    return (fl < 0 || fcntl(fd, F_SETFL, fl | O_NONBLOCK) != 0) ? -1 : 0;
}

static const char NO_ROUTE_HINT[] =
    " (no interface for multicast: in a network namespace with only lo, run "
    "`ip route add 224.0.0.0/4 dev lo`)";

int can_udpmc_open(can_port_t *p, const char *group, unsigned port, char *err, size_t err_len)
{
    struct ip_mreq mreq;
    struct in_addr ga;
    socklen_t sl;
    uint32_t h;
    if (inet_pton(AF_INET, group, &ga) != 1) {
        snprintf(err, err_len,
                 "udp_multicast:%s: not an IPv4 address (only IPv4 groups are supported, e.g. 239.74.163.2)",
                 group);
        return -1;
    }
    h = ntohl(ga.s_addr);
    if ((h >> 28) != 0xEu) {
        snprintf(err, err_len, "udp_multicast:%s: not a multicast address (224.0.0.0/4)", group);
        return -1;
    }
    memset(&p->group, 0, sizeof p->group);
    p->group.sin_family = AF_INET;
    p->group.sin_addr = ga;
    p->group.sin_port = htons((uint16_t)port);

    /* receiving socket */
    p->fd = socket(AF_INET, SOCK_DGRAM, 0);
    if (p->fd < 0) {
        snprintf(err, err_len, "udp_multicast: socket: %s", strerror(errno));
        return -1;
    }
    if (set_int(p->fd, SOL_SOCKET, SO_REUSEADDR, 1) != 0 || set_int(p->fd, SOL_SOCKET, SO_REUSEPORT, 1) != 0) {
        snprintf(err, err_len, "udp_multicast: SO_REUSEADDR/SO_REUSEPORT: %s", strerror(errno));
        return -1;
    }
    (void)set_int(p->fd, IPPROTO_IP, IP_MULTICAST_ALL, 0); /* Linux only; harmless if refused */
    if (bind(p->fd, (const struct sockaddr *)&p->group, sizeof p->group) != 0) {
        snprintf(err, err_len, "udp_multicast:%s:%u: bind: %s", group, port, strerror(errno));
        return -1;
    }
    memset(&mreq, 0, sizeof mreq);
    mreq.imr_multiaddr = ga;
    mreq.imr_interface.s_addr = htonl(INADDR_ANY);
    if (setsockopt(p->fd, IPPROTO_IP, IP_ADD_MEMBERSHIP, &mreq, (socklen_t)sizeof mreq) != 0) {
        const int e = errno;
        snprintf(err, err_len, "udp_multicast:%s: joining the group failed: %s%s", group, strerror(e),
                 (e == ENODEV) ? NO_ROUTE_HINT : "");
        return -1;
    }
    if (set_nonblock(p->fd) != 0) {
        snprintf(err, err_len, "udp_multicast: O_NONBLOCK: %s", strerror(errno));
        return -1;
    }

    /* sending socket */
    p->tx_fd = socket(AF_INET, SOCK_DGRAM, 0);
    if (p->tx_fd < 0) {
        snprintf(err, err_len, "udp_multicast: socket: %s", strerror(errno));
        return -1;
    }
    if (set_int(p->tx_fd, IPPROTO_IP, IP_MULTICAST_TTL, 1) != 0 ||
        set_int(p->tx_fd, IPPROTO_IP, IP_MULTICAST_LOOP, 1) != 0) {
        snprintf(err, err_len, "udp_multicast: IP_MULTICAST_TTL/LOOP: %s", strerror(errno));
        return -1;
    }
    if (connect(p->tx_fd, (const struct sockaddr *)&p->group, sizeof p->group) != 0) {
        const int e = errno;
        snprintf(err, err_len, "udp_multicast:%s:%u: connect: %s%s", group, port, strerror(e),
                 (e == ENETUNREACH || e == ENODEV) ? NO_ROUTE_HINT : "");
        return -1;
    }
    sl = (socklen_t)sizeof p->self;
    if (getsockname(p->tx_fd, (struct sockaddr *)&p->self, &sl) != 0 || p->self.sin_family != AF_INET) {
        snprintf(err, err_len, "udp_multicast: getsockname: %s", strerror(errno));
        return -1;
    }
    if (set_nonblock(p->tx_fd) != 0) {
        snprintf(err, err_len, "udp_multicast: O_NONBLOCK: %s", strerror(errno));
        return -1;
    }
    return 0;
}

static double wall_clock_s(void)
{
    struct timespec ts;
    if (clock_gettime(CLOCK_REALTIME, &ts) != 0) {
        return 0.0;
    }
    return (double)ts.tv_sec + (double)ts.tv_nsec * 1e-9;
}

int can_udpmc_send(can_port_t *p, const ecu_can_frame_t *frame)
{
    uint8_t out[CAN_UDPMC_MAX_ENCODED];
    size_t n = 0;
    ssize_t w;
    if (can_udpmc_encode(frame, wall_clock_s(), out, sizeof out, &n) != CAN_UDPMC_OK) {
        p->cnt.tx_fail++;
        return ECU_HAL_ERR_ARG;
    }
    w = can_port_tx_hook(p) ? (ssize_t)n : send(p->tx_fd, out, n, 0);
    if (w != (ssize_t)n) {
        p->cnt.tx_fail++; /* EAGAIN: the socket buffer is full */
        return ECU_HAL_ERR;
    }
    p->cnt.tx++;
    return ECU_HAL_OK;
}

int can_udpmc_ingest(can_port_t *p, const uint8_t *buf, size_t len, const struct sockaddr_in *src,
                     ecu_can_frame_t *frame)
{
    int st;
    if (src != NULL && src->sin_family == AF_INET && src->sin_port == p->self.sin_port &&
        src->sin_addr.s_addr == p->self.sin_addr.s_addr) {
        p->cnt.own++;
        return ECU_HAL_ERR_EMPTY;
    }
    if (len > CAN_UDPMC_MAX_DATAGRAM) {
        p->cnt.malformed++; /* longer than python-can reads: it would fail on the truncated part */
        return ECU_HAL_ERR_EMPTY;
    }
    st = can_udpmc_decode(buf, len, frame, NULL);
    if (st == CAN_UDPMC_UNSUPPORTED) {
        p->cnt.filtered++;
        return ECU_HAL_ERR_EMPTY;
    }
    if (st != CAN_UDPMC_OK) {
        p->cnt.malformed++;
        return ECU_HAL_ERR_EMPTY;
    }
    if (frame->ext || frame->rtr || !can_port_filter_match(p->filters, p->n_filters, frame->id)) {
        p->cnt.filtered++;
        return ECU_HAL_ERR_EMPTY;
    }
    p->cnt.rx++;
    return ECU_HAL_OK;
}

int can_udpmc_recv(can_port_t *p, ecu_can_frame_t *frame)
{
    unsigned budget;
    for (budget = 0; budget < CAN_PORT_RECV_BUDGET; budget++) {
        struct sockaddr_in src;
        long r;
        memset(&src, 0, sizeof src);
        r = can_port_recvmsg(p, p->buf, sizeof p->buf, &src, sizeof src); /* + the socket's drop count */
        if (r < 0) {
            if (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR) {
                return ECU_HAL_ERR_EMPTY;
            }
            p->cnt.rx_err++;
            return ECU_HAL_ERR;
        }
        if (can_udpmc_ingest(p, p->buf, (size_t)r, &src, frame) == ECU_HAL_OK) {
            return ECU_HAL_OK;
        }
    }
    return ECU_HAL_ERR_EMPTY;
}
