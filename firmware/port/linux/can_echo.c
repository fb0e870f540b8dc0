/*
 * can_echo: a test program of the Linux port's CAN transports (can_port.h).
 * It receives frames and sends each one back with id + 1 (0x7FF wraps to 0)
 * and the same data, on the transport the ECU uses.
 *
 *   can_echo --can SPEC [--filter ID:MASK ...] [--node N] [--send ID#HEX ...]
 *            [--count N] [--timeout S] [--quiet]
 *   can_echo --decode          (reads hex datagrams, one a line, from stdin and
 *                               prints "status id ext rtr len hexdata" for each)
 *
 *   --filter   an acceptance filter (hex or decimal, e.g. 0x123:0x7FF); several
 *              may be given; none: every standard data frame
 *   --node N   the ECU's filters for node N (port_can_filters) instead
 *   --send     send this frame once at start (candump syntax: 123#DEADBEEF)
 *   --count N  stop after N echoes; --timeout S stop after S seconds (default 60)
 *
 * On SIGINT/SIGTERM it reads what is already queued (not echoed) before it prints its counters.
 * Prints "ready <spec>" when the transport is open, "echo ID#DATA -> ID#DATA" for
 * each echo (unless --quiet), and at the end one JSON line of the counters.
 * Exit 0, or 1 when the transport did not open (the reason on stderr), 2 for usage.
 */
#include <errno.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "can_port.h"
#include "can_udpmc_codec.h"

static volatile sig_atomic_t stop_requested = 0;

static void on_signal(int sig)
{
    (void)sig;
    stop_requested = 1;
}

static int parse_u32(const char *s, uint32_t *out)
{
    char *end = NULL;
    unsigned long v;
    errno = 0;
    v = strtoul(s, &end, 0);
    if (end == s || *end != '\0' || errno != 0 || v > 0xFFFFFFFFul) {
        return -1;
    }
    *out = (uint32_t)v;
    return 0;
}

static int parse_filter(const char *s, can_port_filter_t *f)
{
    char buf[64];
    char *colon;
    const size_t n = strlen(s);
    if (n >= sizeof buf) {
        return -1;
    }
    memcpy(buf, s, n + 1u);
    colon = strchr(buf, ':');
    if (colon == NULL) {
        return -1;
    }
    *colon = '\0';
    return (parse_u32(buf, &f->id) == 0 && parse_u32(colon + 1, &f->mask) == 0) ? 0 : -1;
}

static int hexval(char c)
{
    if (c >= '0' && c <= '9') {
        return c - '0';
    }
    if (c >= 'a' && c <= 'f') {
        return c - 'a' + 10;
    }
    if (c >= 'A' && c <= 'F') {
        return c - 'A' + 10;
    }
    return -1;
}

/* candump/cansend syntax: 123#0102 (standard), 12345678#01 (extended: 8 hex digits), 123#R (remote) */
static int parse_frame(const char *s, ecu_can_frame_t *f)
{
    const char *hash = strchr(s, '#');
    const char *d;
    size_t idlen, i;
    uint32_t id = 0;
    memset(f, 0, sizeof *f);
    if (hash == NULL) {
        return -1;
    }
    idlen = (size_t)(hash - s);
    if (idlen != 3u && idlen != 8u) {
        return -1;
    }
    for (i = 0; i < idlen; i++) {
        const int h = hexval(s[i]);
        if (h < 0) {
            return -1;
        }
        id = (id << 4) | (uint32_t)h;
    }
    f->ext = (uint8_t)(idlen == 8u);
    f->id = id;
    if (f->id >= (f->ext ? 0x20000000u : 0x800u)) {
        return -1;
    }
    d = hash + 1;
    if (d[0] == 'R') {
        f->rtr = 1u;
        return 0;
    }
    while (d[0] != '\0') {
        int hi, lo;
        if (d[0] == '.') {
            d++;
            continue;
        }
        hi = hexval(d[0]);
        lo = (hi >= 0) ? hexval(d[1]) : -1;
        if (lo < 0 || f->len >= 8u) {
            return -1;
        }
        f->data[f->len++] = (uint8_t)((hi << 4) | lo);
        d += 2;
    }
    return 0;
}

static void format_frame(const ecu_can_frame_t *f, char *buf, size_t len)
{
    size_t i, n;
    n = (size_t)snprintf(buf, len, f->ext ? "%08X#" : "%03X#", (unsigned)f->id);
    if (f->rtr) {
        snprintf(buf + n, len - n, "R");
        return;
    }
    for (i = 0; i < f->len && n + 3u <= len; i++) {
        n += (size_t)snprintf(buf + n, len - n, "%02X", f->data[i]);
    }
}

static double now_s(void)
{
    struct timespec ts;
    (void)clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + (double)ts.tv_nsec * 1e-9;
}

/* --decode: the codec alone, for the differential test against python-can */
static int decode_lines(void)
{
    char line[2 * CAN_UDPMC_MAX_DATAGRAM + 16];
    uint8_t b[CAN_UDPMC_MAX_DATAGRAM + 1];
    while (fgets(line, (int)sizeof line, stdin) != NULL) {
        ecu_can_frame_t f;
        char out[40];
        size_t n = 0;
        const char *p = line;
        int st;
        while (hexval(p[0]) >= 0 && hexval(p[1]) >= 0 && n < sizeof b) {
            b[n++] = (uint8_t)((hexval(p[0]) << 4) | hexval(p[1]));
            p += 2;
        }
        st = can_udpmc_decode(b, n, &f, NULL);
        format_frame(&f, out, sizeof out);
        printf("%d %u %u %u %u %s\n", st, (unsigned)f.id, (unsigned)f.ext, (unsigned)f.rtr, (unsigned)f.len,
               strchr(out, '#') + 1);
    }
    return 0;
}

int main(int argc, char **argv)
{
    can_port_t port; /* the transport's state, with its datagram buffer */
    can_port_filter_t filters[CAN_PORT_MAX_FILTERS];
    ecu_can_frame_t to_send[8];
    size_t n_filters = 0, n_send = 0, i;
    const char *spec = NULL;
    uint32_t count = 0, node = 0, echoes = 0;
    double timeout = 60.0, t_end;
    int quiet = 0, a;
    char err[512], json[256];

    for (a = 1; a < argc; a++) {
        const char *o = argv[a];
        const int has = (a + 1 < argc);
        if (strcmp(o, "--decode") == 0) {
            return decode_lines();
        } else if (strcmp(o, "--can") == 0 && has) {
            spec = argv[++a];
        } else if (strcmp(o, "--filter") == 0 && has) {
            if (n_filters >= CAN_PORT_MAX_FILTERS || parse_filter(argv[++a], &filters[n_filters]) != 0) {
                fprintf(stderr, "can_echo: bad or too many --filter (ID:MASK)\n");
                return 2;
            }
            n_filters++;
        } else if (strcmp(o, "--node") == 0 && has) {
            if (parse_u32(argv[++a], &node) != 0 || node < PORT_CAN_NODE_MIN || node > PORT_CAN_NODE_MAX) {
                fprintf(stderr, "can_echo: --node must be %u..%u\n", PORT_CAN_NODE_MIN, PORT_CAN_NODE_MAX);
                return 2;
            }
        } else if (strcmp(o, "--send") == 0 && has) {
            if (n_send >= sizeof to_send / sizeof to_send[0] || parse_frame(argv[++a], &to_send[n_send]) != 0) {
                fprintf(stderr, "can_echo: bad --send frame '%s' (123#DEADBEEF)\n", argv[a]);
                return 2;
            }
            n_send++;
        } else if (strcmp(o, "--count") == 0 && has) {
            if (parse_u32(argv[++a], &count) != 0) {
                fprintf(stderr, "can_echo: bad --count\n");
                return 2;
            }
        } else if (strcmp(o, "--timeout") == 0 && has) {
            timeout = strtod(argv[++a], NULL);
        } else if (strcmp(o, "--quiet") == 0) {
            quiet = 1;
        } else {
            fprintf(stderr, "usage: can_echo --can SPEC [--filter ID:MASK ...] [--node N] [--send ID#HEX ...]\n"
                            "                [--count N] [--timeout S] [--quiet]\n"
                            "       can_echo --decode < hex-datagrams\n");
            return 2;
        }
    }
    if (spec == NULL) {
        fprintf(stderr, "can_echo: --can SPEC is required (socketcan:vcan0, udp_multicast:239.74.163.2[:PORT])\n");
        return 2;
    }
    if (node != 0u) {
        n_filters = port_can_filters(node, filters, CAN_PORT_MAX_FILTERS);
    }
    if (can_port_open(&port, spec, filters, n_filters, err, sizeof err) != 0) {
        fprintf(stderr, "can_echo: %s\n", err);
        return 1;
    }
    signal(SIGINT, on_signal);
    signal(SIGTERM, on_signal);
    printf("ready %s\n", spec);
    fflush(stdout);
    for (i = 0; i < n_send; i++) {
        if (can_port_send(&port, &to_send[i]) != ECU_HAL_OK) {
            fprintf(stderr, "can_echo: sending frame %u failed\n", (unsigned)i);
        }
    }
    t_end = now_s() + timeout;
    while (!stop_requested && (count == 0u || echoes < count) && now_s() < t_end) {
        ecu_can_frame_t f;
        const int st = can_port_recv(&port, &f);
        if (st == ECU_HAL_OK) {
            ecu_can_frame_t e = f;
            e.id = f.ext ? ((f.id + 1u) & 0x1FFFFFFFu) : ((f.id + 1u) & 0x7FFu);
            if (can_port_send(&port, &e) == ECU_HAL_OK) {
                echoes++;
            }
            if (!quiet) {
                char in_s[40], out_s[40];
                format_frame(&f, in_s, sizeof in_s);
                format_frame(&e, out_s, sizeof out_s);
                printf("echo %s -> %s\n", in_s, out_s);
                fflush(stdout);
            }
        } else {
            const struct timespec ms = { 0, 1000000L }; /* poll at 1 kHz, as the ECU's tick */
            (void)nanosleep(&ms, NULL);
        }
    }
    if (stop_requested) {
        /* read what is already queued (its own echoes looped back, datagrams sent just before the
         * signal) so that the counters printed cover them: a test stops the echo after it has seen
         * the last reply, without sleeping (tests/python/test_can_udpmc_interop.py) */
        unsigned k;
        for (k = 0; k < 256u; k++) {
            ecu_can_frame_t f;
            if (can_port_recv(&port, &f) == ECU_HAL_ERR_EMPTY) {
                break;
            }
        }
    }
    (void)can_port_counters_json(&port.cnt, json, sizeof json);
    printf("{\"transport\": \"%s\", \"echoes\": %u, %s}\n", spec, (unsigned)echoes, json);
    fflush(stdout);
    can_port_close(&port);
    return 0;
}
