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
 * Frames the kernel drops: each receiving socket has SO_RXQ_OVFL on, so that
 * every recvmsg() carries the socket's drop count (sk_drops: frames, or
 * datagrams, the kernel discarded because the socket's receive queue was
 * full), and can_port_stats() also asks SO_MEMINFO, which gives the same
 * count even when no frame has arrived since the drops (on a UDP socket the
 * SO_RXQ_OVFL count comes with the first datagram queued after the drops).
 * Both are totals since the socket opened; `rx_dropped` keeps the larger.
 * On socketcan they are frames that passed the kernel filters (master frames
 * of this node); on udp_multicast they are datagrams of any sender on the
 * group (filtering happens afterwards, in software), the ECU's own
 * looped-back ones included.
 *
 * Receive buffer: can_port_open() asks for CAN_PORT_RCVBUF_DEFAULT bytes with
 * SO_RCVBUFFORCE (needs CAP_NET_ADMIN; root has it), else with SO_RCVBUF,
 * which the kernel caps at net.core.rmem_max; the kernel doubles the value
 * for its bookkeeping, and `rcvbuf` is what getsockopt(SO_RCVBUF) then
 * reports.  One queued classic frame costs about 830 bytes of it (the skb's
 * truesize; measured for 162-byte udp_multicast datagrams on Linux 6.x), so
 * the default 4 MiB hold about 5,000 frames: 0.55 s of a full 1 Mbit/s bus
 * (about 9,000 frames/s).  As a user with the stock rmem_max (212,992) the
 * grant is 425,984 bytes: about 500 frames, 55 ms.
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
/* The receive buffer asked for by can_port_open() (the kernel doubles it). */
#define CAN_PORT_RCVBUF_DEFAULT (2u * 1024u * 1024u)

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
    uint32_t rx_dropped; /* frames/datagrams the kernel dropped on the receiving socket (queue full) */
    uint32_t rcvbuf;     /* receive buffer granted, bytes (getsockopt SO_RCVBUF) */
    uint32_t rcvbuf_forced; /* 1: SO_RCVBUFFORCE was accepted (not capped at rmem_max) */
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
    uint32_t drop_tx_at;                        /* test hook, 0: off; else the drop_tx_at-th frame that
                                                   would be sent is counted in tx but not written
                                                   (a loss in the transmit path, for the load tests) */
    uint32_t tx_calls;                          /* sends attempted (for drop_tx_at) */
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
/*
 * Ask for a receive buffer of `bytes` (SO_RCVBUFFORCE, else SO_RCVBUF) and
 * record what the kernel granted in cnt.rcvbuf.  can_port_open() does this
 * with CAN_PORT_RCVBUF_DEFAULT.  Returns 0, or -1 with a message in err.
 */
int can_port_set_rcvbuf(can_port_t *p, uint32_t bytes, char *err, size_t err_len);
/* The link statistics for the HAL (ecu_can_stats_t); refreshes cnt.rx_dropped from
 * SO_MEMINFO.  ECU_HAL_OK or ECU_HAL_ERR_ARG. */
int can_port_stats(can_port_t *p, ecu_can_stats_t *st);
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
/* internal: the socket helpers both transports use (can_port.c) */
int can_port_enable_drop_count(can_port_t *p);
/* recvmsg() of one frame/datagram into buf; takes the SO_RXQ_OVFL count into
 * cnt.rx_dropped.  Returns the length, or -1 with errno. */
long can_port_recvmsg(can_port_t *p, void *buf, size_t cap, void *src, size_t src_len);
/* 1 when the test hook swallows this send (counted as sent, not written). */
int can_port_tx_hook(can_port_t *p);
/* One received datagram (from src; NULL: not ours) through the udp_multicast checks and
 * counters: ECU_HAL_OK with the frame, or ECU_HAL_ERR_EMPTY when it was dropped. */
int can_udpmc_ingest(can_port_t *p, const uint8_t *buf, size_t len, const struct sockaddr_in *src,
                     ecu_can_frame_t *frame);

#endif /* CAN_PORT_H */
