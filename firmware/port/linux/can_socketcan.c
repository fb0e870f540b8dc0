/*
 * socketcan:IFACE, a raw AF_CAN socket (can_port.h).  Non-blocking, kernel
 * filters for the caller's 11-bit ids, classic frames only (CAN_RAW_FD_FRAMES
 * stays off, no error frames are subscribed, our own frames are not received:
 * CAN_RAW_RECV_OWN_MSGS stays off, while loopback to other sockets on the
 * host, candump for example, stays on).  SO_RXQ_OVFL is on (can_port.c): each
 * recvmsg() carries the number of frames the kernel dropped on this socket.
 */
#include "can_port.h"

#include <errno.h>
#include <fcntl.h>
#include <stdio.h>
#include <string.h>
#include <unistd.h>

#include <net/if.h>
#include <sys/socket.h>

#include <linux/can.h>
#include <linux/can/raw.h>

int can_socketcan_open(can_port_t *p, const char *iface, char *err, size_t err_len)
{
    struct can_filter kf[CAN_PORT_MAX_FILTERS];
    struct sockaddr_can addr;
    unsigned idx;
    size_t i, n;
    int fl;
    if (iface[0] == '\0' || strlen(iface) >= IF_NAMESIZE) {
        snprintf(err, err_len, "socketcan: expected socketcan:IFACE (e.g. socketcan:vcan0)");
        return -1;
    }
    p->fd = socket(PF_CAN, SOCK_RAW, CAN_RAW);
    if (p->fd < 0) {
        const int e = errno;
        if (e == EAFNOSUPPORT || e == EPROTONOSUPPORT) {
            snprintf(err, err_len,
                     "socketcan:%s: this kernel has no SocketCAN (socket(AF_CAN, SOCK_RAW, CAN_RAW): %s); "
                     "load the can and can-raw modules (modprobe can-raw), or use the bus without a kernel "
                     "module: --can udp_multicast:239.74.163.2",
                     iface, strerror(e));
        } else {
            snprintf(err, err_len, "socketcan:%s: socket(AF_CAN): %s", iface, strerror(e));
        }
        return -1;
    }
    idx = if_nametoindex(iface);
    if (idx == 0u) {
        const int e = errno;
        snprintf(err, err_len,
                 "socketcan:%s: no such interface (%s); for a virtual bus: modprobe vcan && "
                 "ip link add dev %s type vcan && ip link set up %s",
                 iface, strerror(e), iface, iface);
        return -1;
    }
    /* kernel filters: the caller's ids, standard data frames only */
    n = (p->n_filters > 0u) ? p->n_filters : 1u;
    for (i = 0; i < n; i++) {
        const uint32_t id = (p->n_filters > 0u) ? p->filters[i].id : 0u;
        const uint32_t mask = (p->n_filters > 0u) ? p->filters[i].mask : 0u;
        kf[i].can_id = id & CAN_SFF_MASK;
        kf[i].can_mask = (mask & CAN_SFF_MASK) | CAN_EFF_FLAG | CAN_RTR_FLAG;
    }
    if (setsockopt(p->fd, SOL_CAN_RAW, CAN_RAW_FILTER, kf, (socklen_t)(n * sizeof kf[0])) != 0) {
        snprintf(err, err_len, "socketcan:%s: setsockopt(CAN_RAW_FILTER): %s", iface, strerror(errno));
        return -1;
    }
    memset(&addr, 0, sizeof addr);
    addr.can_family = AF_CAN;
    addr.can_ifindex = (int)idx;
    if (bind(p->fd, (const struct sockaddr *)&addr, sizeof addr) != 0) {
        const int e = errno;
        snprintf(err, err_len, "socketcan:%s: bind: %s%s", iface, strerror(e),
                 (e == ENODEV) ? " (not a CAN interface?)" : "");
        return -1;
    }
    fl = fcntl(p->fd, F_GETFL, 0);
    if (fl < 0 || fcntl(p->fd, F_SETFL, fl | O_NONBLOCK) != 0) {
        snprintf(err, err_len, "socketcan:%s: O_NONBLOCK: %s", iface, strerror(errno));
        return -1;
    }
    return 0;
}

int can_socketcan_send(can_port_t *p, const ecu_can_frame_t *frame)
{
    struct can_frame cf;
    ssize_t w;
    memset(&cf, 0, sizeof cf);
    cf.can_id = frame->ext ? ((frame->id & CAN_EFF_MASK) | CAN_EFF_FLAG) : (frame->id & CAN_SFF_MASK);
    cf.can_dlc = frame->len;
    if (frame->rtr) {
        cf.can_id |= CAN_RTR_FLAG; /* a remote frame: the dlc, no data */
    } else {
        memcpy(cf.data, frame->data, frame->len);
    }
    w = can_port_tx_hook(p) ? (ssize_t)sizeof cf : write(p->fd, &cf, sizeof cf);
    if (w != (ssize_t)sizeof cf) {
        p->cnt.tx_fail++; /* EAGAIN/ENOBUFS: the queue is full; ENETDOWN: the interface is down */
        return ECU_HAL_ERR;
    }
    p->cnt.tx++;
    return ECU_HAL_OK;
}

int can_socketcan_recv(can_port_t *p, ecu_can_frame_t *frame)
{
    unsigned budget;
    for (budget = 0; budget < CAN_PORT_RECV_BUDGET; budget++) {
        struct can_frame cf;
        const long r = can_port_recvmsg(p, &cf, sizeof cf, NULL, 0u); /* + the socket's drop count */
        if (r < 0) {
            if (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR) {
                return ECU_HAL_ERR_EMPTY;
            }
            p->cnt.rx_err++;
            return ECU_HAL_ERR;
        }
        if (r != (long)sizeof cf || cf.can_dlc > 8u) {
            p->cnt.malformed++;
            continue;
        }
        if ((cf.can_id & (CAN_EFF_FLAG | CAN_RTR_FLAG | CAN_ERR_FLAG)) != 0u ||
            !can_port_filter_match(p->filters, p->n_filters, cf.can_id & CAN_SFF_MASK)) {
            p->cnt.filtered++; /* the kernel filter lets none of these through; kept as a check */
            continue;
        }
        memset(frame, 0, sizeof *frame);
        frame->id = cf.can_id & CAN_SFF_MASK;
        frame->ext = 0u;
        frame->len = cf.can_dlc;
        memcpy(frame->data, cf.data, cf.can_dlc);
        p->cnt.rx++;
        return ECU_HAL_OK;
    }
    return ECU_HAL_ERR_EMPTY;
}
