/*
 * assg_ecu: the Linux virtual ECU.  The same application as the Cortex-M
 * image, on the HAL of the virtual hardware (firmware/port/common/ecu_sim.c):
 * the EHA plant and the sensor of host_sim in-process, a real-time,
 * accelerated or free-running clock, and a CAN bus (can_port.h).
 *
 *   assg_ecu [--controller pid|fpid|smcpid|assg|pid_ff|assg_ff|adrc|smithpid] [--scenario FILE] [--plant FILE]
 *            [--duration S]
 *            [--accel X] [--metrics] [--status-every S] [--record FILE]
 *            [--nv FILE] [--set name=value ...] [--can SPEC [--node N] [--can-rcvbuf BYTES]
 *            [--xcp-cal on|off]]
 *
 *   --plant FILE a complete plant file (params/eha_default.ini's keys, e.g. the one
 *               assg-ident writes) instead of the default plant; the scenario's [plant]
 *               overrides apply on top of it.  The scenario's [sensor] delay_s delays
 *               the measured position by that many control periods (rounded, at
 *               most ECU_SIM_DELAY_MAX), as in the SIL.
 *   --accel X   1: real time (default); X > 1: X times faster; 0: as fast as
 *               possible, on a virtual clock (deterministic, no overruns)
 *   --metrics   print one JSON line of metrics at the end (as assg_sil)
 *   --record    write every tick (sensor value, reference, command) to FILE,
 *               the input of the bit-exact replay on the target
 *   --nv FILE   keep the non-volatile store in FILE: loaded at start, written
 *               after every tick that saved parameters, by atomic replacement
 *               (nv_file.h), so a kill loses no completed Save; `--set` values
 *               persist with --save
 *   --save      save the parameter set to the store before running
 *   --can SPEC  socketcan:IFACE or udp_multicast:GROUP[:PORT]: the HAL's
 *               can_send/can_recv use this transport (the protocol layer polls
 *               it every tick), and the bus is the master: the scenario still
 *               gives the plant, the load profile, the noise and the period, but
 *               its driver issues no request (ecu_scn_driver_set_passive).  The
 *               run lasts --duration S if given, else until SIGINT/SIGTERM.
 *               The transport counters are printed at the end (merged into the
 *               --metrics line as can_* keys, else one line on stderr).
 *   --node N    the node id on the bus (1..31; default the parameter
 *               can.node_id: 1, or the value a Save stored in --nv FILE, or
 *               --set's): the receive filters are the master -> ECU ids of
 *               that node (ecu_proto_filters); --node overrides can.node_id
 *   --can-rcvbuf BYTES  the receive buffer to ask for (default
 *               CAN_PORT_RCVBUF_DEFAULT, 2 MiB, which the kernel doubles);
 *               what the kernel granted is printed at start (stderr) and in
 *               the counters (can_rcvbuf).  Frames the kernel drops because
 *               the buffer is full are counted (can_rx_dropped, Diagnostics
 *               page 4 RxDropped).
 *   --xcp-cal on|off  whether the XCP slave (firmware/app/ecu_xcp.h; commands on
 *               0x2A0 + node, responses on 0x2C0 + node) may write calibration
 *               objects (default on); off: every DOWNLOAD to a parameter answers
 *               ERR_WRITE_PROTECTED, reads still work
 *
 * Test hook (load tests only): ASSG_ECU_TEST_DROP_TX=N in the environment
 * makes the N-th frame the ECU sends vanish (counted as sent, not written),
 * so that a load test can show it notices one lost frame.
 */
#include <errno.h>
#include <math.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "can_port.h"
#include "nv_file.h"
#include "ecu_app.h"
#include "ecu_scn.h"
#include "ecu_sim.h"
#include "scenario.h"
#include "sim/eha_params_ini.h"

static volatile sig_atomic_t stop_requested = 0;

static void on_signal(int sig)
{
    (void)sig;
    stop_requested = 1;
}

typedef struct {
    double accel;
    struct timespec t0;
} rt_clock_t;

/*
 * The board: the virtual hardware and what the port adds to it.  The HAL's
 * ctx is &board, which is also &board.sim (the first member), so the sim's own
 * HAL functions (ecu_sim.c) take it as their ecu_sim_t, and the port's
 * functions below reach the clock and the CAN transport.
 */
typedef struct {
    ecu_sim_t sim;              /* first member (see above) */
    rt_clock_t rt;              /* real-time or accelerated clock (--accel > 0) */
    can_port_t can;             /* the CAN transport (--can) */
    int have_can;
    uint32_t can_node;          /* --node: the node id on the bus (1..31) */
} lnx_board_t;

static int rt_time_us(void *ctx, uint32_t *now_us)
{
    const lnx_board_t *b = (const lnx_board_t *)ctx;
    struct timespec now;
    double us;
    if (clock_gettime(CLOCK_MONOTONIC, &now) != 0) {
        return ECU_HAL_ERR;
    }
    us = ((double)(now.tv_sec - b->rt.t0.tv_sec) * 1e6 + (double)(now.tv_nsec - b->rt.t0.tv_nsec) * 1e-3) *
         b->rt.accel;
    *now_us = (uint32_t)(uint64_t)us;
    return ECU_HAL_OK;
}

static int lnx_can_send(void *ctx, const ecu_can_frame_t *frame)
{
    lnx_board_t *b = (lnx_board_t *)ctx;
    return can_port_send(&b->can, frame);
}

static int lnx_can_recv(void *ctx, ecu_can_frame_t *frame)
{
    lnx_board_t *b = (lnx_board_t *)ctx;
    return can_port_recv(&b->can, frame);
}

static int lnx_can_stats(void *ctx, ecu_can_stats_t *stats)
{
    lnx_board_t *b = (lnx_board_t *)ctx;
    return can_port_stats(&b->can, stats);
}

/* ASSG_ECU_TEST_DROP_TX=N: the test hook of can_port_t (drop_tx_at); 0 when unset */
static int test_drop_tx(uint32_t *at)
{
    const char *s = getenv("ASSG_ECU_TEST_DROP_TX");
    char *end = NULL;
    unsigned long v;
    *at = 0u;
    if (s == NULL || s[0] == '\0') {
        return 0;
    }
    errno = 0;
    v = strtoul(s, &end, 10);
    if (end == s || *end != '\0' || errno != 0 || v == 0ul || v > 0xFFFFFFFFul) {
        fprintf(stderr, "assg_ecu: ASSG_ECU_TEST_DROP_TX=%s: expected a frame number >= 1\n", s);
        return -1;
    }
    *at = (uint32_t)v;
    return 0;
}

/*
 * Puts the ECU on the bus: opens the transport `spec` with the receive filters
 * of node `node` (ecu_proto_filters: the application's own list of the master
 * -> ECU ids of that node) and
 * fills the HAL's CAN pair.  This is where the node id is handed over: the
 * transport filters on it here, and board.can_node keeps it for the
 * application's CAN configuration (the protocol layer latches its node id).
 */
static int can_attach(lnx_board_t *b, ecu_hal_t *hal, const char *spec, uint32_t node, uint32_t rcvbuf)
{
    can_port_filter_t filters[ECU_PROTO_RX_IDS + 1u];
    uint32_t ids[ECU_PROTO_RX_IDS];
    uint32_t xcp_res = 0u;
    char err[512];
    size_t i;
    if (ecu_proto_filters(node, ids) != ECU_OK ||
        ecu_xcp_can_ids(node, &filters[ECU_PROTO_RX_IDS].id, &xcp_res) != ECU_OK) {
        fprintf(stderr, "assg_ecu: --node %u: expected %u..%u\n", (unsigned)node, PORT_CAN_NODE_MIN,
                PORT_CAN_NODE_MAX);
        return -1;
    }
    for (i = 0; i < ECU_PROTO_RX_IDS; i++) {
        filters[i].id = ids[i];
        filters[i].mask = 0x7FFu;
    }
    filters[ECU_PROTO_RX_IDS].mask = 0x7FFu; /* and the XCP slave's commands */
    if (can_port_open(&b->can, spec, filters, ECU_PROTO_RX_IDS + 1u, err, sizeof err) != 0) {
        fprintf(stderr, "assg_ecu: --can %s: %s\n", spec, err);
        return -1;
    }
    if (rcvbuf != 0u && can_port_set_rcvbuf(&b->can, rcvbuf, err, sizeof err) != 0) {
        fprintf(stderr, "assg_ecu: --can-rcvbuf %u: %s\n", (unsigned)rcvbuf, err);
        can_port_close(&b->can);
        return -1;
    }
    if (test_drop_tx(&b->can.drop_tx_at) != 0) {
        can_port_close(&b->can);
        return -1;
    }
    /* what the kernel granted (it doubles the request; SO_RCVBUF is capped at net.core.rmem_max);
     * ~830 bytes per queued frame (can_port.h), a full 1 Mbit/s bus ~9,000 frames/s */
    fprintf(stderr, "assg_ecu: CAN %s: receive buffer %u bytes (%s), about %u frames = %u ms of a full "
            "1 Mbit/s bus%s\n", spec, (unsigned)b->can.cnt.rcvbuf,
            b->can.cnt.rcvbuf_forced ? "SO_RCVBUFFORCE" : "SO_RCVBUF, capped at net.core.rmem_max",
            (unsigned)(b->can.cnt.rcvbuf / 830u), (unsigned)(b->can.cnt.rcvbuf / 830u / 9u),
            (b->can.cnt.rcvbuf / 830u / 9u < 200u) ? "; less than 200 ms: raise net.core.rmem_max or run with "
                                                    "CAP_NET_ADMIN" : "");
    b->have_can = 1;
    b->can_node = node;
    hal->can_send = lnx_can_send;
    hal->can_recv = lnx_can_recv;
    hal->can_stats = lnx_can_stats;
    return 0;
}

static void usage(const char *argv0)
{
    fprintf(stderr,
            "usage: %s [--controller pid|fpid|smcpid|assg|pid_ff|assg_ff|adrc|smithpid] [--scenario FILE]\n"
            "          [--plant FILE] [--duration S]\n"
            "          [--accel X] [--metrics] [--status-every S] [--record FILE] [--nv FILE] [--save]\n"
            "          [--set name=value ...] [--can SPEC [--node N] [--can-rcvbuf BYTES] [--xcp-cal on|off]]\n"
            "  --plant FILE  the plant file (default: the built-in default plant); the scenario's\n"
            "        [plant] overrides apply on top, its [sensor] delay_s delays the measurement\n"
            "  --accel 1 real time (default), X > 1 accelerated, 0 as fast as possible (virtual clock)\n"
            "  --can socketcan:IFACE | udp_multicast:GROUP[:PORT] (default port 43113): the bus is the\n"
            "        master; runs --duration S, or until SIGINT/SIGTERM.  --node 1..31 (default: the\n"
            "        parameter can.node_id, 1 unless a Save stored another in --nv FILE)\n"
            "  --freeze-idle  with --can: the plant does not move outside RUN (as if a lock valve held it),\n"
            "        so that a run starts from the same state however long the ECU idled before it\n"
            "  --can-rcvbuf BYTES: receive buffer to ask for (default 2 MiB; the kernel doubles it)\n"
            "  --xcp-cal on|off: whether XCP (0x2A0/0x2C0 + node) may write parameters (default on)\n"
            "  parameter names: %s --list\n",
            argv0, argv0);
}

static int kind_from_name(const char *s)
{
    static const char *const names[ECU_CTL_COUNT] = { "pid", "fpid", "smcpid", "assg", "pid_ff", "assg_ff", "adrc", "smithpid" };
    int i;
    for (i = 0; i < (int)ECU_CTL_COUNT; i++) {
        if (strcmp(s, names[i]) == 0) {
            return i;
        }
    }
    return -1;
}

static const char *kind_name(uint32_t k)
{
    static const char *const names[ECU_CTL_COUNT] = { "pid", "fpid", "smcpid", "assg", "pid_ff", "assg_ff", "adrc", "smithpid" };
    return (k < ECU_CTL_COUNT) ? names[k] : "?";
}

/* sil_scenario_t (the SIL's loader) -> ecu_scn_t */
static int convert_scenario(const sil_scenario_t *in, ecu_scn_t *out, char *name_buf, size_t name_len)
{
    int i;
    memset(out, 0, sizeof *out);
    snprintf(name_buf, name_len, "%s", in->name);
    out->name = name_buf;
    out->duration_s = in->duration_s;
    out->dt_us = in->dt_us;
    out->seed = in->seed;
    switch (in->traj.shape) {
    case SIL_TRAJ_SINE: out->shape = ECU_SCN_SINE; break;
    case SIL_TRAJ_TRAPEZOID: out->shape = ECU_SCN_TRAPEZOID; break;
    case SIL_TRAJ_STEP: out->shape = ECU_SCN_STEP; break;
    case SIL_TRAJ_MULTISINE: out->shape = ECU_SCN_MULTISINE; break;
    case SIL_TRAJ_HOLD:
    default: out->shape = ECU_SCN_HOLD; break;
    }
    out->offset_m = in->traj.offset_m;
    out->amplitude_m = in->traj.amplitude_m;
    out->frequency_hz = in->traj.frequency_hz;
    out->phase_rad = in->traj.phase_rad;
    out->low_m = in->traj.low_m;
    out->high_m = in->traj.high_m;
    out->start_s = in->traj.start_s;
    out->rise_s = in->traj.rise_s;
    out->hold_high_s = in->traj.hold_high_s;
    out->fall_s = in->traj.fall_s;
    out->hold_low_s = in->traj.hold_low_s;
    out->step_to_m = in->traj.step_to_m;
    out->n_sines = in->traj.n_sines;
    for (i = 0; i < in->traj.n_sines && i < ECU_SCN_MAX_SINES; i++) {
        out->sine_amp_m[i] = in->traj.sine_amp_m[i];
        out->sine_freq_hz[i] = in->traj.sine_freq_hz[i];
    }
    if (in->n_load > ECU_SCN_MAX_POINTS || in->n_pulses > ECU_SCN_MAX_PULSES) {
        return -1;
    }
    out->n_load = in->n_load;
    for (i = 0; i < in->n_load; i++) {
        out->load_t_s[i] = in->load_t_s[i];
        out->load_n[i] = in->load_n[i];
    }
    out->n_pulses = in->n_pulses;
    for (i = 0; i < in->n_pulses; i++) {
        out->pulse_t_s[i] = in->pulse_t_s[i];
        out->pulse_len_s[i] = in->pulse_len_s[i];
        out->pulse_n[i] = in->pulse_n[i];
    }
    out->noise_quant_m = in->noise_quant_m;
    out->noise_white_m = in->noise_white_m;
    out->noise_sine_m = in->noise_sine_m;
    out->noise_sine_hz = in->noise_sine_hz;
    return 0;
}

/* "name=value" -> a validated write through the application */
static int apply_set(ecu_app_t *app, const char *arg)
{
    char name[128];
    const char *eq = strchr(arg, '=');
    const ecu_param_desc_t *d;
    uint32_t id;
    ecu_pval_t v;
    char *end = NULL;
    double x;
    int st;
    if (eq == NULL || (size_t)(eq - arg) >= sizeof name) {
        fprintf(stderr, "assg_ecu: --set %s: expected name=value\n", arg);
        return -1;
    }
    memcpy(name, arg, (size_t)(eq - arg));
    name[eq - arg] = '\0';
    if (ecu_param_find(name, &id) != ECU_OK || ecu_param_desc(id, &d) != ECU_OK) {
        fprintf(stderr, "assg_ecu: --set %s: unknown parameter '%s' (see --list)\n", arg, name);
        return -1;
    }
    errno = 0;
    x = strtod(eq + 1, &end);
    if (end == eq + 1 || *end != '\0' || errno != 0 || !isfinite(x)) {
        fprintf(stderr, "assg_ecu: --set %s: not a number\n", arg);
        return -1;
    }
    memset(&v, 0, sizeof v);
    switch (d->type) {
    case ECU_PT_REAL:
        v.r = ecu_scn_mm(x);
        break;
    case ECU_PT_COEF: {
        assg_sat_t sat = 0;
        v.c = assg_c_from_double(x, &sat);
        if (sat != 0u) {
            fprintf(stderr, "assg_ecu: --set %s: out of range\n", arg);
            return -1;
        }
        break;
    }
    default:
        if (x < 0.0 || x > 4294967295.0 || x != floor(x)) {
            fprintf(stderr, "assg_ecu: --set %s: expected a non-negative integer\n", arg);
            return -1;
        }
        v.u = (uint32_t)x;
        break;
    }
    st = ecu_app_param_write(app, id, v);
    if (st != ECU_OK) {
        fprintf(stderr, "assg_ecu: --set %s: %s\n", arg, ecu_status_str(st));
        return -1;
    }
    return 0;
}

/* one value of a descriptor as --list prints it */
static void print_pval(uint8_t type, ecu_pval_t v)
{
    if (type == (uint8_t)ECU_PT_U32) {
        printf("%u", (unsigned)v.u);
    } else if (type == (uint8_t)ECU_PT_COEF) {
        printf("%.9g", assg_c_to_double(v.c));
    } else {
        printf("%.9g", assg_to_double(v.r));
    }
}

/* --list: one line per parameter, in id order: name, type, range [lo, hi] and default */
static void list_params(void)
{
    uint32_t i;
    static const char *const types[] = { "real", "coef", "u32" };
    for (i = 0; i < ecu_param_count(); i++) {
        const ecu_param_desc_t *d;
        if (ecu_param_desc(i, &d) != ECU_OK || d->type > (uint8_t)ECU_PT_U32) {
            continue;
        }
        printf("%-32s %-4s [", d->name, types[d->type]);
        print_pval(d->type, d->lo);
        printf(", ");
        print_pval(d->type, d->hi);
        printf("], default ");
        print_pval(d->type, d->def);
        printf("\n");
    }
}

/* ---- recording ------------------------------------------------------------ */
typedef struct {
    FILE *f;
    uint32_t n;
    int failed;
} recorder_t;

static void put_u32le(unsigned char *b, uint32_t v)
{
    b[0] = (unsigned char)(v & 0xFFu);
    b[1] = (unsigned char)((v >> 8) & 0xFFu);
    b[2] = (unsigned char)((v >> 16) & 0xFFu);
    b[3] = (unsigned char)(v >> 24);
}

static uint32_t real_bits(assg_real_t x)
{
    uint32_t b;
    memcpy(&b, &x, sizeof b);
    return b;
}

static void record_sample(void *user, const ecu_sim_sample_t *s)
{
    recorder_t *r = (recorder_t *)user;
    unsigned char b[12];
    put_u32le(b, real_bits(s->y_in));
    put_u32le(b + 4, real_bits(s->r));
    put_u32le(b + 8, real_bits(s->u));
    if (fwrite(b, 1, sizeof b, r->f) != sizeof b) {
        r->failed = 1;
    }
    r->n++;
}

/* header: "ECUREC1\0", controller, dt_us, samples, run_tick, fixed build, sample bytes */
static int write_header(FILE *f, uint32_t controller, uint32_t dt_us, uint32_t n, uint32_t run_tick)
{
    unsigned char h[32];
    memcpy(h, "ECUREC1", 8);
    put_u32le(h + 8, controller);
    put_u32le(h + 12, dt_us);
    put_u32le(h + 16, n);
    put_u32le(h + 20, run_tick);
    put_u32le(h + 24, (uint32_t)ASSG_FIXED);
    put_u32le(h + 28, 12u);
    return (fwrite(h, 1, sizeof h, f) == sizeof h) ? 0 : -1;
}

/* ---- non-volatile store file (nv_file.h): written at every Save ----------------- */
static int nv_save_if_written(const ecu_sim_t *sim, const char *path, uint32_t *saved_writes)
{
    char err[512];
    if (sim->nv_writes == *saved_writes) {
        return 0;
    }
    if (nv_file_store(path, &sim->nv[0][0], sim->nv_written, ECU_SIM_NV_PAGES, ECU_SIM_NV_PAGE_SIZE, err,
                      sizeof err) != 0) {
        fprintf(stderr, "assg_ecu: %s\n", err);
        return -1;
    }
    *saved_writes = sim->nv_writes;
    return 0;
}

static void timespec_add_ns(struct timespec *t, long ns)
{
    t->tv_nsec += ns;
    while (t->tv_nsec >= 1000000000L) {
        t->tv_nsec -= 1000000000L;
        t->tv_sec++;
    }
}

/* the command line */
typedef struct {
    const char *scen_path, *plant_path, *record_path, *nv_path, *can_spec;
    uint32_t can_node, can_rcvbuf;
    int node_given, rcvbuf_given; /* --node, --can-rcvbuf */
    int xcp_cal;                  /* --xcp-cal: 1 on (default), 0 off, -1 not given */
    const char *sets[64];
    int n_sets, want_metrics, want_save, freeze_idle, kind;
    double accel, duration, status_every;
} lnx_opts_t;

enum { LNX_GO = -1 };

/* an integer lo..hi, the whole argument */
static int parse_long(const char *s, long lo, long hi, long *out)
{
    char *end = NULL;
    const long v = strtol(s, &end, 10);
    if (end == s || *end != '\0' || v < lo || v > hi) {
        return -1;
    }
    *out = v;
    return 0;
}

/* the options into o: LNX_GO, or the exit status (0 after --list and --help) */
static int parse_args(int argc, char **argv, lnx_opts_t *o)
{
    int i;
    for (i = 1; i < argc; i++) {
        const char *a = argv[i];
        const int has = (i + 1 < argc);
        long v;
        if (strcmp(a, "--controller") == 0 && has) {
            o->kind = kind_from_name(argv[++i]);
            if (o->kind < 0) {
                fprintf(stderr, "assg_ecu: unknown controller '%s'\n", argv[i]);
                return 2;
            }
        } else if (strcmp(a, "--scenario") == 0 && has) {
            o->scen_path = argv[++i];
        } else if (strcmp(a, "--plant") == 0 && has) {
            o->plant_path = argv[++i];
        } else if (strcmp(a, "--duration") == 0 && has) {
            o->duration = strtod(argv[++i], NULL);
        } else if (strcmp(a, "--accel") == 0 && has) {
            o->accel = strtod(argv[++i], NULL);
        } else if (strcmp(a, "--status-every") == 0 && has) {
            o->status_every = strtod(argv[++i], NULL);
        } else if (strcmp(a, "--record") == 0 && has) {
            o->record_path = argv[++i];
        } else if (strcmp(a, "--nv") == 0 && has) {
            o->nv_path = argv[++i];
        } else if (strcmp(a, "--can") == 0 && has) {
            o->can_spec = argv[++i];
        } else if (strcmp(a, "--node") == 0 && has) {
            if (parse_long(argv[++i], (long)PORT_CAN_NODE_MIN, (long)PORT_CAN_NODE_MAX, &v) != 0) {
                fprintf(stderr, "assg_ecu: --node %s: expected an integer %u..%u\n", argv[i], PORT_CAN_NODE_MIN,
                        PORT_CAN_NODE_MAX);
                return 2;
            }
            o->can_node = (uint32_t)v;
            o->node_given = 1;
        } else if (strcmp(a, "--can-rcvbuf") == 0 && has) {
            if (parse_long(argv[++i], 1, 0x3FFFFFFFL, &v) != 0) {
                fprintf(stderr, "assg_ecu: --can-rcvbuf %s: expected bytes, 1..%ld\n", argv[i], 0x3FFFFFFFL);
                return 2;
            }
            o->can_rcvbuf = (uint32_t)v;
            o->rcvbuf_given = 1;
        } else if (strcmp(a, "--xcp-cal") == 0 && has) {
            ++i;
            if (strcmp(argv[i], "on") == 0 || strcmp(argv[i], "off") == 0) {
                o->xcp_cal = (strcmp(argv[i], "on") == 0) ? 1 : 0;
            } else {
                fprintf(stderr, "assg_ecu: --xcp-cal %s: expected on or off\n", argv[i]);
                return 2;
            }
        } else if (strcmp(a, "--set") == 0 && has) {
            if (o->n_sets >= 64) {
                fprintf(stderr, "assg_ecu: at most 64 --set options\n");
                return 2;
            }
            o->sets[o->n_sets++] = argv[++i];
        } else if (strcmp(a, "--metrics") == 0) {
            o->want_metrics = 1;
        } else if (strcmp(a, "--save") == 0) {
            o->want_save = 1;
        } else if (strcmp(a, "--freeze-idle") == 0) {
            o->freeze_idle = 1;
        } else if (strcmp(a, "--list") == 0) {
            list_params();
            return 0;
        } else if (strcmp(a, "-h") == 0 || strcmp(a, "--help") == 0) {
            usage(argv[0]);
            return 0;
        } else {
            fprintf(stderr, "assg_ecu: unknown or incomplete option '%s'\n", a);
            usage(argv[0]);
            return 2;
        }
    }
    if (!(o->accel >= 0.0) || !(o->status_every >= 0.0)) {
        fprintf(stderr, "assg_ecu: --accel and --status-every must be >= 0\n");
        return 2;
    }
    if ((o->node_given || o->rcvbuf_given || o->xcp_cal >= 0) && o->can_spec == NULL) {
        fprintf(stderr, "assg_ecu: --node, --can-rcvbuf and --xcp-cal need --can\n");
        return 2;
    }
    return LNX_GO;
}

/* --scenario: the SIL scenario file with its plant overrides, converted (else the built-in
 * scenario), its duration as --duration or --can ask, into *out: 0 or the exit status */
static int load_scenario(const lnx_opts_t *o, eha_params_t *pp, ecu_scn_t *out, uint32_t *delay_ticks)
{
    static sil_scenario_t sil;
    static ecu_scn_t scn_file;
    const ecu_scn_t *scn = &ecu_scn_builtin;
    *delay_ticks = 0u;
    (void)eha_params_default(pp);
    if (o->plant_path != NULL) {
        char err[512];
        if (eha_params_load_ini(o->plant_path, pp, err, sizeof err) != 0) {
            fprintf(stderr, "assg_ecu: --plant %s\n", err);
            return 1;
        }
    }
    if (o->scen_path != NULL) {
        static char scn_name[64];
        char err[512];
        int i;
        if (sil_scenario_load(o->scen_path, &sil, err, sizeof err) != 0) {
            fprintf(stderr, "assg_ecu: %s\n", err);
            return 1;
        }
        for (i = 0; i < sil.n_overrides; i++) {
            char msg[256];
            if (eha_params_set(pp, sil.ov_sec[i], sil.ov_key[i], sil.ov_val[i], msg, sizeof msg) != 0) {
                fprintf(stderr, "assg_ecu: %s:%d: [plant] %s\n", sil.path, sil.ov_line[i], msg);
                return 1;
            }
        }
        if (convert_scenario(&sil, &scn_file, scn_name, sizeof scn_name) != 0) {
            fprintf(stderr, "assg_ecu: %s: too many points\n", o->scen_path);
            return 1;
        }
        if (sil.sensor_delay_ticks < 0 || sil.sensor_delay_ticks > (long)ECU_SIM_DELAY_MAX) {
            fprintf(stderr, "assg_ecu: %s: [sensor] delay_s is %ld control periods, the vECU delays at most %u\n",
                    o->scen_path, sil.sensor_delay_ticks, (unsigned)ECU_SIM_DELAY_MAX);
            return 1;
        }
        if (sil.actuator_delay_ticks != 0) {
            fprintf(stderr, "assg_ecu: %s: [actuator] delay_s is not modelled by the vECU\n", o->scen_path);
            return 1;
        }
        *delay_ticks = (uint32_t)sil.sensor_delay_ticks;
        scn = &scn_file;
    }
    {
        char msg[256];
        if (eha_params_check_msg(pp, msg, sizeof msg) != 0) {
            fprintf(stderr, "assg_ecu: the plant%s%s%s is refused: %s\n", o->plant_path ? " of " : "",
                    o->plant_path ? o->plant_path : "", o->scen_path ? " with the scenario's [plant]" : "", msg);
            return 1;
        }
    }
    *out = *scn;
    if (o->duration > 0.0) {
        out->duration_s = o->duration;
    } else if (o->can_spec != NULL) {
        out->duration_s = 0.0; /* on the bus: until SIGINT/SIGTERM */
    }
    return 0;
}

/* the virtual hardware, the --nv store, the bus, the real-time clock, the application with
 * the --set options, the recorder: 0 or the exit status.  The application keeps hal: it
 * must live as long as app. */
static int start(const lnx_opts_t *o, lnx_board_t *board, ecu_app_t *app, ecu_hal_t *hal, const ecu_scn_t *scn,
                 const eha_params_t *pp, uint32_t delay_ticks, recorder_t *rec)
{
    ecu_sim_t *const sim = &board->sim;
    int i;
    if (ecu_sim_init(sim, scn, (uint32_t)o->kind, pp) != ECU_OK) {
        fprintf(stderr, "assg_ecu: the plant or the sensor rejected the scenario\n");
        return 1;
    }
    if (ecu_sim_set_sensor_delay(sim, delay_ticks) != ECU_OK) {
        fprintf(stderr, "assg_ecu: the sensor delay of %u periods was refused\n", (unsigned)delay_ticks);
        return 1;
    }
    if (o->nv_path != NULL) {
        char err[512];
        if (nv_file_load(o->nv_path, &sim->nv[0][0], sim->nv_written, ECU_SIM_NV_PAGES, ECU_SIM_NV_PAGE_SIZE, err,
                         sizeof err) < 0) {
            fprintf(stderr, "assg_ecu: --nv %s (the file is left as it is)\n", err);
            return 1;
        }
    }
    (void)ecu_sim_hal(sim, hal);
    hal->ctx = board; /* == sim: the first member */
    if (o->can_spec != NULL) {
        (void)ecu_scn_driver_set_passive(&sim->drv, 1);
        sim->freeze_idle = o->freeze_idle;
    }
    if (o->accel > 0.0) {
        board->rt.accel = o->accel;
        (void)clock_gettime(CLOCK_MONOTONIC, &board->rt.t0);
        hal->time_us = rt_time_us;
    }
    if (ecu_app_init(app, hal) != ECU_OK) {
        fprintf(stderr, "assg_ecu: the application did not start\n");
        return 1;
    }
    for (i = 0; i < o->n_sets; i++) {
        if (apply_set(app, o->sets[i]) != 0) {
            return 1;
        }
    }
    if (o->can_spec != NULL) {
        /* the node: --node, else the application's can.node_id (the --nv store's, after --set), so
         * that a node id written over CAN and saved takes effect at the next start */
        uint32_t node = o->can_node;
        ecu_pval_t v;
        if (!o->node_given) {
            if (ecu_app_param_read(app, ECU_PID_CAN_NODE_ID, &v) != ECU_OK) {
                fprintf(stderr, "assg_ecu: can.node_id: not readable\n");
                return 1;
            }
            node = v.u;
        }
        /* the application keeps hal (a pointer): the CAN pair filled in here is the one it uses */
        if (can_attach(board, hal, o->can_spec, node, o->can_rcvbuf) != 0) {
            return 1;
        }
        if (ecu_app_can_node(app, node) != ECU_OK) {
            fprintf(stderr, "assg_ecu: --node %u: refused by the application\n", (unsigned)node);
            return 1;
        }
        if (o->xcp_cal == 0 && ecu_app_xcp_calibration(app, 0u) != ECU_OK) {
            fprintf(stderr, "assg_ecu: --xcp-cal off: refused by the application\n");
            return 1;
        }
    }
    if (o->want_save) {
        (void)ecu_app_request(app, ECU_REQ_SAVE);
    }
    if (o->record_path != NULL) {
        rec->f = fopen(o->record_path, "wb");
        if (rec->f == NULL || write_header(rec->f, (uint32_t)o->kind, scn->dt_us, 0u, 0u) != 0) {
            fprintf(stderr, "assg_ecu: cannot write %s: %s\n", o->record_path, strerror(errno));
            return 1;
        }
        sim->record = record_sample;
        sim->record_user = rec;
    }
    return 0;
}

/* the ticks until the scenario ends or a signal: 0, or 1 after a failure */
static int run_ticks(const lnx_opts_t *o, lnx_board_t *board, ecu_app_t *app, const ecu_scn_t *scn,
                     uint32_t *nv_saved_writes)
{
    ecu_sim_t *const sim = &board->sim;
    struct timespec next = { 0, 0 };
    long period_ns = 0;
    double next_status = 0.0;
    int rc = 0;
    if (o->accel > 0.0) {
        period_ns = (long)((double)scn->dt_us * 1e3 / o->accel);
        next = board->rt.t0;
    }
    while (!stop_requested && !ecu_scn_done(&sim->drv)) {
        int st;
        if (o->accel > 0.0) {
            timespec_add_ns(&next, period_ns);
            while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &next, NULL) == EINTR && !stop_requested) {
            }
        }
        st = ecu_sim_run_tick(sim, app);
        if (o->nv_path != NULL && nv_save_if_written(sim, o->nv_path, nv_saved_writes) != 0) {
            rc = 1;
        }
        if (st < -100) {
            fprintf(stderr, "assg_ecu: plant step failed at tick %u: %s\n", (unsigned)sim->drv.tick,
                    eha_status_str(sim->plant_status));
            return 1;
        }
        if (sim->drv.status != ECU_OK) {
            fprintf(stderr, "assg_ecu: the scenario driver's request was refused: %s\n",
                    ecu_status_str(sim->drv.status));
            return 1;
        }
        if (o->status_every > 0.0 && ecu_scn_time(&sim->drv) >= next_status) {
            ecu_app_status_t s;
            (void)ecu_app_get_status(app, &s);
            printf("t=%8.3f  %-5s fault=%-18s r=%9.4f mm  y=%9.4f mm  u=%9.3f rpm\n", ecu_scn_time(&sim->drv),
                   ecu_mode_str(s.mode), ecu_fault_str(s.fault), ecu_scn_to_double(s.r_mm), ecu_scn_to_double(s.y_mm),
                   ecu_scn_to_double(s.u_rpm));
            fflush(stdout);
            next_status += o->status_every;
        }
    }
    return rc;
}

/* --metrics: the run as one JSON object on stdout; "controller" is the one in effect at the end (a
 * master may have selected another than --controller's) */
static void print_metrics(const lnx_opts_t *o, lnx_board_t *board, const ecu_app_t *app, const ecu_scn_t *scn)
{
    ecu_sim_metrics_t m;
    ecu_diag_t d;
    ecu_app_status_t s;
    char can_json[512] = "";
    if (board->have_can) {
        char frag[320];
        (void)can_port_counters_json(&board->can.cnt, frag, sizeof frag);
        snprintf(can_json, sizeof can_json, ", \"can\": \"%s\", \"can_node\": %u, %s", board->can.name,
                 (unsigned)board->can_node, frag);
    }
    (void)ecu_sim_metrics(&board->sim, &m);
    (void)ecu_app_get_diag(app, &d);
    (void)ecu_app_get_status(app, &s);
    printf("{\"scenario\": \"%s\", \"controller\": \"%s\", \"build\": \"%s\", \"rmse_m\": %.9g, "
           "\"are_pct\": %.9g, \"max_abs_err_m\": %.9g, \"energy_j\": %.9g, \"steps\": %ld, "
           "\"mode\": \"%s\", \"fault\": \"%s\", \"ticks\": %u, \"overruns\": %u, \"late_starts\": %u, "
           "\"exec_us_max\": %u, \"ctl_errors\": %u, \"saturations\": %u, \"wdg_withheld\": %u, "
           "\"nv_pages_loaded\": %u, \"accel\": %g%s}\n",
           scn->name, kind_name(s.controller), ASSG_FIXED ? "fixed" : "float", m.rmse_m, m.are_pct,
           m.max_abs_err_m, m.energy_j, m.steps, ecu_mode_str(s.mode), ecu_fault_str(s.fault), (unsigned)d.ticks,
           (unsigned)d.overruns, (unsigned)d.late_starts, (unsigned)d.exec_us_max, (unsigned)d.ctl_errors,
           (unsigned)d.ctl_saturations, (unsigned)d.wdg_withheld, (unsigned)d.nv_load.loaded, o->accel, can_json);
}

/* after the run: the record's final header, a last store of the --nv file, the bus's counters,
 * --metrics: rc, or 1 after a failure */
static int finish(const lnx_opts_t *o, lnx_board_t *board, const ecu_app_t *app, const ecu_scn_t *scn,
                  recorder_t *rec, uint32_t *nv_saved_writes, int rc)
{
    ecu_sim_t *const sim = &board->sim;
    if (rec->f != NULL) {
        if (fseek(rec->f, 0, SEEK_SET) != 0 ||
            write_header(rec->f, (uint32_t)o->kind, scn->dt_us, rec->n, sim->drv.run_tick) != 0 || rec->failed ||
            fclose(rec->f) != 0) {
            fprintf(stderr, "assg_ecu: error writing %s\n", o->record_path);
            rc = 1;
        }
    }
    if (o->nv_path != NULL && nv_save_if_written(sim, o->nv_path, nv_saved_writes) != 0) {
        rc = 1; /* a last try of a store that failed during the run */
    }
    if (board->have_can) {
        ecu_can_stats_t cs;
        (void)can_port_stats(&board->can, &cs); /* the kernel's final drop count (SO_MEMINFO) */
        if (!o->want_metrics) {
            const can_port_counters_t *c = &board->can.cnt;
            fprintf(stderr,
                    "assg_ecu: CAN %s node %u: tx %u, rx %u, tx_fail %u, malformed %u, filtered %u, own %u, "
                    "rx_err %u, rx_dropped %u\n",
                    board->can.name, (unsigned)board->can_node, (unsigned)c->tx, (unsigned)c->rx,
                    (unsigned)c->tx_fail, (unsigned)c->malformed, (unsigned)c->filtered, (unsigned)c->own,
                    (unsigned)c->rx_err, (unsigned)c->rx_dropped);
        }
        can_port_close(&board->can);
    }
    if (o->want_metrics) {
        print_metrics(o, board, app, scn);
    }
    return rc;
}

int main(int argc, char **argv)
{
    static lnx_board_t board; /* the port's state, owned here; board.sim is the virtual hardware */
    static ecu_app_t app;
    static lnx_opts_t opts;
    ecu_hal_t hal; /* the application's HAL table, for the whole run */
    uint32_t nv_saved_writes = 0u; /* sim->nv_writes already in the --nv file */
    ecu_scn_t scn;
    eha_params_t pp;
    recorder_t rec;
    uint32_t delay_ticks = 0u;
    int rc;

    memset(&rec, 0, sizeof rec);
    opts.can_node = 1u;
    opts.kind = ECU_CTL_ASSG;
    opts.accel = 1.0;
    opts.duration = -1.0;
    opts.xcp_cal = -1;
    rc = parse_args(argc, argv, &opts);
    if (rc != LNX_GO) {
        return rc;
    }
    rc = load_scenario(&opts, &pp, &scn, &delay_ticks);
    if (rc == 0) {
        rc = start(&opts, &board, &app, &hal, &scn, &pp, delay_ticks, &rec);
    }
    if (rc != 0) {
        return rc;
    }
    signal(SIGINT, on_signal);
    signal(SIGTERM, on_signal);
    rc = run_ticks(&opts, &board, &app, &scn, &nv_saved_writes);
    return finish(&opts, &board, &app, &scn, &rec, &nv_saved_writes, rc);
}
