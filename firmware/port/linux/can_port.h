/*
 * CAN transports of the Linux port: one interface, two buses.
 *
 *   socketcan:IFACE              a raw AF_CAN socket on a SocketCAN interface
 *                                (vcan0, can0), kernel filters (CAN_RAW_FILTER)
 *   udp_multicast:GROUP[:PORT]   python-can's udp_multicast bus: one msgpack
 *                                datagram per frame to an IPv4 multicast group
 *                                (default port 43113), see can_udpmc_codec.h
 *
 * Everything is non-blocking: can_port_send() queues one frame or fails at
 * once, can_port_recv() returns one frame that passed the filters or
 * ECU_HAL_ERR_EMPTY.  The ECU polls it from the control tick.
 *
 * Filters: standard 11-bit data frames only (sending takes any classic frame:
 * standard or extended, data or remote).  A frame passes when
 * (frame.id & f.mask) == (f.id & f.mask) for one of the filters; with no
 * filters (n == 0) every standard data frame passes.  socketcan installs them
 * in the kernel (with CAN_EFF_FLAG and CAN_RTR_FLAG in the mask, so that the
 * kernel also drops extended and remote frames; error frames are never
 * subscribed), udp_multicast applies them in software.  Frames dropped by
 * the software check count in `filtered`; what the kernel drops is not seen.
 *
 * udp_multicast and our own frames: multicast loop stays on (the Linux
 * default), so two ECUs, or an ECU and python-can, on one host hear each
 * other.  The ECU sends from a second socket with its own ephemeral port,
 * connected to the group (which fixes its source address); the receiving
 * socket drops every datagram whose source address and port are those of
 * the sending socket (counted in `own`).  python-can's bus sends from its
 * receiving socket (port 43113 for every bus on a host), so its frames never
 * match ours.
 *
 * State lives in can_port_t, owned by the caller; no static state.
 */
#ifndef CAN_PORT_H
#define CAN_PORT_H

#include <stddef.h>
#include <stdint.h>

#include <netinet/in.h>

#include "hal.h"

#define CAN_PORT_MAX_FILTERS 16u
#define CAN_PORT_UDPMC_DEFAULT_PORT 43113u
/* How many datagrams/frames one can_port_recv() call reads at most while it
 * skips dropped ones, so that a flood cannot hold the control tick. */
#define CAN_PORT_RECV_BUDGET 32u

typedef enum {
    CAN_PORT_NONE = 0,
    CAN_PORT_SOCKETCAN = 1,
    CAN_PORT_UDPMC = 2
} can_port_kind_t;

/* One acceptance filter: 11-bit id and mask. */
typedef struct {
    uint32_t id;
    uint32_t mask;
} can_port_filter_t;

typedef struct {
    uint32_t tx;         /* frames sent */
    uint32_t rx;         /* frames received and handed to the caller */
    uint32_t tx_fail;    /* sends that failed (queue full, interface down, bad frame) */
    uint32_t malformed;  /* datagrams dropped as not a valid python-can message */
    uint32_t filtered;   /* valid frames dropped by the filters (extended, remote, error, FD, other ids) */
    uint32_t own;        /* udp_multicast: our own looped-back datagrams skipped */
    uint32_t rx_err;     /* receive calls that failed with an error other than "nothing waiting" */
} can_port_counters_t;

typedef struct {
    int kind;                                   /* can_port_kind_t */
    int fd;                                     /* socketcan socket / udp receiving socket */
    int tx_fd;                                  /* udp sending socket (socketcan: -1) */
    char name[64];                              /* the spec it was opened with */
    can_port_filter_t filters[CAN_PORT_MAX_FILTERS];
    size_t n_filters;
    can_port_counters_t cnt;
    struct sockaddr_in group;                   /* udp: destination group and port */
    struct sockaddr_in self;                    /* udp: source address of tx_fd */
    uint8_t buf[4097];                          /* udp: one datagram (+1 to see truncation) */
} can_port_t;

/*
 * Open a transport from its spec ("socketcan:vcan0", "udp_multicast:239.74.163.2",
 * "udp_multicast:239.74.163.2:43200") with n filters (n <= CAN_PORT_MAX_FILTERS).
 * Returns 0, or -1 with a message for the user in err.
 */
int can_port_open(can_port_t *p, const char *spec, const can_port_filter_t *filters, size_t n,
                  char *err, size_t err_len);
/* Queue one frame: ECU_HAL_OK, ECU_HAL_ERR_ARG (id or length out of range), ECU_HAL_ERR. */
int can_port_send(can_port_t *p, const ecu_can_frame_t *frame);
/* One waiting frame that passed the checks: ECU_HAL_OK, ECU_HAL_ERR_EMPTY, ECU_HAL_ERR. */
int can_port_recv(can_port_t *p, ecu_can_frame_t *frame);
/* Close the sockets (safe to call twice, or on a port that failed to open). */
void can_port_close(can_port_t *p);
/* One JSON fragment of the counters: "\"can_tx\": 1, ..." (no braces). */
int can_port_counters_json(const can_port_counters_t *c, char *buf, size_t len);

/* 1 if an 11-bit data frame with this id passes the filters. */
int can_port_filter_match(const can_port_filter_t *filters, size_t n, uint32_t id);

/*
 * The ECU's receive filters for node `node` (1..31): the ids base + node of
 * the master -> ECU messages, bases PORT_CAN_RX_BASES, exact match (mask 0x7FF).
 * Returns the number of filters written (0 for a node out of range or too
 * small a buffer).
 */
#define PORT_CAN_NODE_MIN 1u
#define PORT_CAN_NODE_MAX 31u
#define PORT_CAN_N_RX_BASES 4u
#define PORT_CAN_RX_BASES { 0x100u, 0x120u, 0x140u, 0x160u }
size_t port_can_filters(uint32_t node, can_port_filter_t *out, size_t cap);

/* internal: the two implementations (can_socketcan.c, can_udpmc.c) */
int can_socketcan_open(can_port_t *p, const char *iface, char *err, size_t err_len);
int can_socketcan_send(can_port_t *p, const ecu_can_frame_t *frame);
int can_socketcan_recv(can_port_t *p, ecu_can_frame_t *frame);
int can_udpmc_open(can_port_t *p, const char *group, unsigned port, char *err, size_t err_len);
int can_udpmc_send(can_port_t *p, const ecu_can_frame_t *frame);
int can_udpmc_recv(can_port_t *p, ecu_can_frame_t *frame);
/* One received datagram (from src; NULL: not ours) through the udp_multicast checks and
 * counters: ECU_HAL_OK with the frame, or ECU_HAL_ERR_EMPTY when it was dropped. */
int can_udpmc_ingest(can_port_t *p, const uint8_t *buf, size_t len, const struct sockaddr_in *src,
                     ecu_can_frame_t *frame);

#endif /* CAN_PORT_H */
