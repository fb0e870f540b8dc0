/*
 * The ECU's parameter set (ecu_params.h): descriptors, defaults, validation
 * with rollback, and CRC-checked pages in the non-volatile store.
 */
#include "ecu_params.h"

#include <stddef.h>
#include <string.h>

#include "ecu_num.h"
#include "ctl_schema.h"         /* generated from params/schema.toml */
#include "ecu_param_defaults.h" /* generated from params/ctl_<kind>.ini and scenarios/<name>.ini */

/* ---- defaults that are firmware choices (docs/firmware.md, "Parameters") -- */
#define ECU_DEF_PERIOD_US 1000u         /* 1 kHz control task */
#define ECU_DEF_CONTROLLER ECU_CTL_ASSG
#define ECU_DEF_IDLE_RAMP 2.0           /* rpm/ms: 600 rpm -> 0 in 0.3 s */
#define ECU_DEF_FAULT_RAMP 100.0        /* rpm/ms: quick stop, 600 rpm -> 0 in 6 ms */
#define ECU_DEF_BUMPLESS 1.0            /* rpm/ms: a 5 rpm transfer offset is gone in 5 ms */
#define ECU_DEF_INIT_SAMPLES 3u
/* 1000 rpm x 100 cm^3/rev over the 3.68 cm^2 annulus is 4.5 m/s, the fastest the
 * piston can move (FACTS.md, Table 3): anything faster is a sensor fault. */
#define ECU_DEF_RATE_MAX 5000.0         /* mm/s */
#define ECU_DEF_STUCK_MS 100u           /* 30 rpm moves the piston ~100 mm/s: 10 mm in 100 ms */
#define ECU_DEF_STUCK_U_MIN 30.0        /* rpm */
#define ECU_DEF_FOLLOW_MAX 40.0         /* mm; the SIL's worst sinusoid error is ~16 mm (PID) */
#define ECU_DEF_FOLLOW_MS 50u
#define ECU_DEF_OVERRUN_LIMIT 10u
#define ECU_DEF_V_MAX 1000.0            /* mm/s; the paper's sinusoid peaks at 314 mm/s, the trapezoid at 200 */
/* Shapes every level move (HOLD to a level, STEP, RAMP) and the catch-up of a trajectory
 * after a jump; the paper's own speed steps pass unchanged (ecu_ref.h), so the ECU still
 * reproduces the SIL.  The paper's sinusoid (250 +- 100 mm, 0.5 Hz) needs 987 mm/s^2 of
 * its own: 2000 leaves it 49 %, and a sinusoid may need at most ECU_REF_SHARE_PCT (90 %)
 * of a_max (issue 25: 1000 left it 1.3 %).  0 gives the raw step. */
#define ECU_DEF_A_MAX 2000.0            /* mm/s^2 */
#define ECU_DEF_STEP_MM 250.0           /* mid-stroke */
/* the identification chirp: 2 mm around mid-stroke from 0.2 to 4 Hz in 30 s; peaks at 50 mm/s and
 * 1264 mm/s^2, inside 90 % of the default limits (raise ref.a_max_mm_s2 for a wider band) */
#define ECU_DEF_IDENT_OFFSET_MM 250.0
#define ECU_DEF_IDENT_AMPLITUDE_MM 2.0
#define ECU_DEF_IDENT_F0_HZ 0.2
#define ECU_DEF_IDENT_F1_HZ 4.0
#define ECU_DEF_IDENT_DURATION_S 30.0
#define ECU_DEF_RAMP_TARGET_MM 250.0
#define ECU_DEF_RAMP_RATE 50.0          /* mm/s */
#define ECU_DEF_STREAM_TIMEOUT_MS 100u
/* CAN (docs/can.md): telemetry at 100 Hz, status at 10 Hz, heartbeat at 1 Hz, diagnostics at
 * 1 Hz; a master that stays silent for 0.5 s in RUN stops the actuator. */
#define ECU_DEF_CAN_NODE 1u
#define ECU_DEF_CAN_MASTER_TIMEOUT_MS 500u
#define ECU_DEF_CAN_TELEM_FAST_MS 10u
#define ECU_DEF_CAN_TELEM_CTL_MS 10u
#define ECU_DEF_CAN_STATUS_MS 100u
#define ECU_DEF_CAN_HEARTBEAT_MS 1000u
#define ECU_DEF_CAN_DIAG_MS 1000u

#define M2MM(x) ((x) * 1000.0)

#if ECU_PARAM_NAMES
#define PNAME(s) s,
#else
#define PNAME(s)
#endif

#define R_(x) { .r = ASSG_R(x) }
#define C_(x) { .c = ASSG_C(x) }
#define U_(x) { .u = (uint32_t)(x) }
#define DR(name, page, type, member, lo, hi, def) \
    { PNAME(name) (page), ECU_PT_REAL, (uint16_t)offsetof(type, member), R_(lo), R_(hi), R_(def) }
#define DC(name, page, type, member, lo, hi, def) \
    { PNAME(name) (page), ECU_PT_COEF, (uint16_t)offsetof(type, member), C_(lo), C_(hi), C_(def) }
#define DU(name, page, type, member, lo, hi, def) \
    { PNAME(name) (page), ECU_PT_U32, (uint16_t)offsetof(type, member), U_(lo), U_(hi), U_(def) }

/* The controller pages are the schema's (params/schema.toml through build/fw-gen/ctl_schema.h:
 * CTL_SCHEMA_FW_<NAME> lists a page's parameters in id order with their page member, type,
 * range and default macro); TYPE selects the descriptor kind. */
#define ECU_FW_D_REAL(name, page, ptype, member, lo, hi, def) DR(name, page, ptype, member, lo, hi, def)
#define ECU_FW_D_COEF(name, page, ptype, member, lo, hi, def) DC(name, page, ptype, member, lo, hi, def)
#define ECU_FW_D_U32(name, page, ptype, member, lo, hi, def) DU(name, page, ptype, member, lo, hi, def)
#define ECU_X_FW(id, name, page, ptype, member, type, lo, hi, def) \
    ECU_FW_D_##type(name, page, ptype, member, lo, hi, def),

static const ecu_param_desc_t descs[] = {
    /* ---- task ---- */
    DU("task.period_us", ECU_PAGE_TASK, ecu_page_task_t, period_us, 100, 100000, ECU_DEF_PERIOD_US),
    DU("task.controller", ECU_PAGE_TASK, ecu_page_task_t, controller, 0, ECU_CTL_COUNT - 1, ECU_DEF_CONTROLLER),
    DR("task.idle_ramp_rpm_per_ms", ECU_PAGE_TASK, ecu_page_task_t, idle_ramp_rpm_per_ms, 0.01, 3000.0,
       ECU_DEF_IDLE_RAMP),
    DR("task.fault_ramp_rpm_per_ms", ECU_PAGE_TASK, ecu_page_task_t, fault_ramp_rpm_per_ms, 1.0, 30000.0,
       ECU_DEF_FAULT_RAMP),
    DR("task.bumpless_rpm_per_ms", ECU_PAGE_TASK, ecu_page_task_t, bumpless_rpm_per_ms, 0.01, 3000.0,
       ECU_DEF_BUMPLESS),
    DU("task.init_samples", ECU_PAGE_TASK, ecu_page_task_t, init_samples, 1, 1000, ECU_DEF_INIT_SAMPLES),
    /* ---- monitors ---- */
    DR("mon.pos_min_mm", ECU_PAGE_MON, ecu_page_mon_t, pos_min_mm, -1000.0, 1000.0, ECU_DEF_ASSG_LOOP_Y_MIN_MM),
    DR("mon.pos_max_mm", ECU_PAGE_MON, ecu_page_mon_t, pos_max_mm, -1000.0, 1000.0, ECU_DEF_ASSG_LOOP_Y_MAX_MM),
    DR("mon.rate_max_mm_s", ECU_PAGE_MON, ecu_page_mon_t, rate_max_mm_s, 1.0, 30000.0, ECU_DEF_RATE_MAX),
    DU("mon.stuck_ms", ECU_PAGE_MON, ecu_page_mon_t, stuck_ms, 1, 60000, ECU_DEF_STUCK_MS),
    DR("mon.stuck_u_min_rpm", ECU_PAGE_MON, ecu_page_mon_t, stuck_u_min_rpm, 0.0, 3000.0, ECU_DEF_STUCK_U_MIN),
    DR("mon.follow_max_mm", ECU_PAGE_MON, ecu_page_mon_t, follow_max_mm, 0.01, 1000.0, ECU_DEF_FOLLOW_MAX),
    DU("mon.follow_ms", ECU_PAGE_MON, ecu_page_mon_t, follow_ms, 1, 60000, ECU_DEF_FOLLOW_MS),
    DU("mon.overrun_limit", ECU_PAGE_MON, ecu_page_mon_t, overrun_limit, 0, 1000000, ECU_DEF_OVERRUN_LIMIT),
    /* ---- reference generator ---- */
    DU("ref.mode", ECU_PAGE_REF, ecu_page_ref_t, mode, 0, ECU_REF_MODE_COUNT - 1, ECU_REF_HOLD),
    DR("ref.v_max_mm_s", ECU_PAGE_REF, ecu_page_ref_t, v_max_mm_s, 0.0, 30000.0, ECU_DEF_V_MAX),
    DR("ref.a_max_mm_s2", ECU_PAGE_REF, ecu_page_ref_t, a_max_mm_s2, 0.0, 30000.0, ECU_DEF_A_MAX),
    DR("ref.sine_offset_mm", ECU_PAGE_REF, ecu_page_ref_t, sine_offset_mm, -1000.0, 1000.0,
       M2MM(ECU_DEF_SCN_SINE_TRAJECTORY_OFFSET_M)),
    DR("ref.sine_amplitude_mm", ECU_PAGE_REF, ecu_page_ref_t, sine_amplitude_mm, 0.0, 500.0,
       M2MM(ECU_DEF_SCN_SINE_TRAJECTORY_AMPLITUDE_M)),
    DR("ref.sine_freq_hz", ECU_PAGE_REF, ecu_page_ref_t, sine_freq_hz, 0.001, 50.0,
       ECU_DEF_SCN_SINE_TRAJECTORY_FREQUENCY_HZ),
    DR("ref.sine_phase_rad", ECU_PAGE_REF, ecu_page_ref_t, sine_phase_rad, -10.0, 10.0,
       ECU_DEF_SCN_SINE_TRAJECTORY_PHASE_RAD),
    DR("ref.trap_low_mm", ECU_PAGE_REF, ecu_page_ref_t, trap_low_mm, -1000.0, 1000.0,
       M2MM(ECU_DEF_SCN_TRAPEZOID_TRAJECTORY_LOW_M)),
    DR("ref.trap_high_mm", ECU_PAGE_REF, ecu_page_ref_t, trap_high_mm, -1000.0, 1000.0,
       M2MM(ECU_DEF_SCN_TRAPEZOID_TRAJECTORY_HIGH_M)),
    DR("ref.trap_start_s", ECU_PAGE_REF, ecu_page_ref_t, trap_start_s, 0.0, 3600.0,
       ECU_DEF_SCN_TRAPEZOID_TRAJECTORY_START_S),
    DR("ref.trap_rise_s", ECU_PAGE_REF, ecu_page_ref_t, trap_rise_s, 0.001, 3600.0,
       ECU_DEF_SCN_TRAPEZOID_TRAJECTORY_RISE_S),
    DR("ref.trap_hold_high_s", ECU_PAGE_REF, ecu_page_ref_t, trap_hold_high_s, 0.0, 3600.0,
       ECU_DEF_SCN_TRAPEZOID_TRAJECTORY_HOLD_HIGH_S),
    DR("ref.trap_fall_s", ECU_PAGE_REF, ecu_page_ref_t, trap_fall_s, 0.001, 3600.0,
       ECU_DEF_SCN_TRAPEZOID_TRAJECTORY_FALL_S),
    DR("ref.trap_hold_low_s", ECU_PAGE_REF, ecu_page_ref_t, trap_hold_low_s, 0.0, 3600.0,
       ECU_DEF_SCN_TRAPEZOID_TRAJECTORY_HOLD_LOW_S),
    DR("ref.step_mm", ECU_PAGE_REF, ecu_page_ref_t, step_mm, -1000.0, 1000.0, ECU_DEF_STEP_MM),
    DR("ref.ramp_target_mm", ECU_PAGE_REF, ecu_page_ref_t, ramp_target_mm, -1000.0, 1000.0,
       ECU_DEF_RAMP_TARGET_MM),
    DR("ref.ramp_rate_mm_s", ECU_PAGE_REF, ecu_page_ref_t, ramp_rate_mm_s, 0.01, 30000.0, ECU_DEF_RAMP_RATE),
    DU("ref.stream_timeout_ms", ECU_PAGE_REF, ecu_page_ref_t, stream_timeout_ms, 1, 60000,
       ECU_DEF_STREAM_TIMEOUT_MS),
    /* ---- the controller pages: params/ctl_<name>.ini, parameters and order from params/schema.toml ---- */
    CTL_SCHEMA_FW_PID(ECU_X_FW)
    CTL_SCHEMA_FW_FPID(ECU_X_FW)
    CTL_SCHEMA_FW_SMCPID(ECU_X_FW)
    CTL_SCHEMA_FW_ASSG(ECU_X_FW)
    /* ---- CAN (appended: the ids above are part of the protocol, firmware/can/assg.dbc) ---- */
    DU("can.node_id", ECU_PAGE_CAN, ecu_page_can_t, node_id, 1, 31, ECU_DEF_CAN_NODE),
    DU("can.master_timeout_ms", ECU_PAGE_CAN, ecu_page_can_t, master_timeout_ms, 0, 60000,
       ECU_DEF_CAN_MASTER_TIMEOUT_MS),
    DU("can.telem_fast_ms", ECU_PAGE_CAN, ecu_page_can_t, telem_fast_ms, 0, 10000, ECU_DEF_CAN_TELEM_FAST_MS),
    DU("can.telem_ctl_ms", ECU_PAGE_CAN, ecu_page_can_t, telem_ctl_ms, 0, 10000, ECU_DEF_CAN_TELEM_CTL_MS),
    DU("can.status_ms", ECU_PAGE_CAN, ecu_page_can_t, status_ms, 0, 10000, ECU_DEF_CAN_STATUS_MS),
    DU("can.heartbeat_ms", ECU_PAGE_CAN, ecu_page_can_t, heartbeat_ms, 0, 65535, ECU_DEF_CAN_HEARTBEAT_MS),
    DU("can.diag_ms", ECU_PAGE_CAN, ecu_page_can_t, diag_ms, 0, 60000, ECU_DEF_CAN_DIAG_MS),
    /* ---- appended after the first release (the ids above are the protocol): ASSG's adaptive law,
     * then issue 20's controllers, each page in the schema's order ---- */
    CTL_SCHEMA_FW2_ASSG(ECU_X_FW)
    CTL_SCHEMA_FW_PID_FF(ECU_X_FW)
    CTL_SCHEMA_FW_ASSG_FF(ECU_X_FW)
    CTL_SCHEMA_FW2_ASSG_FF(ECU_X_FW)
    CTL_SCHEMA_FW_ADRC(ECU_X_FW)
    CTL_SCHEMA_FW_SMITHPID(ECU_X_FW)
    /* ---- appended (issue 21): the identification chirp of the reference page ---- */
    DR("ref.ident_offset_mm", ECU_PAGE_REF, ecu_page_ref_t, ident_offset_mm, -1000.0, 1000.0,
       ECU_DEF_IDENT_OFFSET_MM),
    DR("ref.ident_amplitude_mm", ECU_PAGE_REF, ecu_page_ref_t, ident_amplitude_mm, 0.0, 500.0,
       ECU_DEF_IDENT_AMPLITUDE_MM),
    DR("ref.ident_f0_hz", ECU_PAGE_REF, ecu_page_ref_t, ident_f0_hz, 0.001, 50.0, ECU_DEF_IDENT_F0_HZ),
    DR("ref.ident_f1_hz", ECU_PAGE_REF, ecu_page_ref_t, ident_f1_hz, 0.001, 50.0, ECU_DEF_IDENT_F1_HZ),
    DR("ref.ident_duration_s", ECU_PAGE_REF, ecu_page_ref_t, ident_duration_s, 0.1, 3600.0,
       ECU_DEF_IDENT_DURATION_S),
};

#define N_DESCS ((uint32_t)(sizeof descs / sizeof descs[0]))

/* ---- CRC-32 --------------------------------------------------------------- */
/* Reflected polynomial 0xEDB88320, four bits per step (a 64-byte table). */
static const uint32_t crc_nibble[16] = {
    0x00000000u, 0x1DB71064u, 0x3B6E20C8u, 0x26D930ACu, 0x76DC4190u, 0x6B6B51F4u, 0x4DB26158u, 0x5005713Cu,
    0xEDB88320u, 0xF00F9344u, 0xD6D6A3E8u, 0xCB61B38Cu, 0x9B64C2B0u, 0x86D3D2D4u, 0xA00AE278u, 0xBDBDF21Cu,
};

uint32_t ecu_crc32(uint32_t crc, const void *data, uint32_t len)
{
    const uint8_t *p = (const uint8_t *)data;
    uint32_t i;
    if (p == NULL) {
        return crc;
    }
    crc = ~crc;
    for (i = 0; i < len; i++) {
        crc ^= p[i];
        crc = (crc >> 4) ^ crc_nibble[crc & 0xFu];
        crc = (crc >> 4) ^ crc_nibble[crc & 0xFu];
    }
    return ~crc;
}

/* ---- descriptors ------------------------------------------------------------ */
uint32_t ecu_param_count(void)
{
    return N_DESCS;
}

int ecu_param_desc(uint32_t id, const ecu_param_desc_t **desc)
{
    if (desc == NULL) {
        return ECU_ERR_NULL;
    }
    if (id >= N_DESCS) {
        return ECU_ERR_ARG;
    }
    *desc = &descs[id];
    return ECU_OK;
}

int ecu_param_find(const char *name, uint32_t *id)
{
    uint32_t i;
    if (name == NULL || id == NULL) {
        return ECU_ERR_NULL;
    }
#if ECU_PARAM_NAMES
    for (i = 0; i < N_DESCS; i++) {
        if (strcmp(descs[i].name, name) == 0) {
            *id = i;
            return ECU_OK;
        }
    }
#else
    (void)i;
#endif
    return ECU_ERR_ARG;
}

static uint32_t page_size(uint32_t page)
{
    switch (page) {
    case ECU_PAGE_TASK:
        return (uint32_t)sizeof(ecu_page_task_t);
    case ECU_PAGE_MON:
        return (uint32_t)sizeof(ecu_page_mon_t);
    case ECU_PAGE_REF:
        return (uint32_t)sizeof(ecu_page_ref_t);
    case ECU_PAGE_PID:
        return (uint32_t)sizeof(ecu_page_pid_t);
    case ECU_PAGE_FPID:
        return (uint32_t)sizeof(ecu_page_fpid_t);
    case ECU_PAGE_SMCPID:
        return (uint32_t)sizeof(ecu_page_smcpid_t);
    case ECU_PAGE_ASSG:
        return (uint32_t)sizeof(ecu_page_assg_t);
    case ECU_PAGE_CAN:
        return (uint32_t)sizeof(ecu_page_can_t);
    case ECU_PAGE_PID_FF:
        return (uint32_t)sizeof(ecu_page_pid_ff_t);
    case ECU_PAGE_ASSG_FF:
        return (uint32_t)sizeof(ecu_page_assg_ff_t);
    case ECU_PAGE_ADRC:
        return (uint32_t)sizeof(ecu_page_adrc_t);
    case ECU_PAGE_SMITHPID:
        return (uint32_t)sizeof(ecu_page_smithpid_t);
    default:
        return 0u;
    }
}

/* where a page lives inside ecu_params_t */
static uint32_t page_offset(uint32_t page)
{
    switch (page) {
    case ECU_PAGE_TASK:
        return (uint32_t)offsetof(ecu_params_t, task);
    case ECU_PAGE_MON:
        return (uint32_t)offsetof(ecu_params_t, mon);
    case ECU_PAGE_REF:
        return (uint32_t)offsetof(ecu_params_t, ref);
    case ECU_PAGE_PID:
        return (uint32_t)offsetof(ecu_params_t, pid);
    case ECU_PAGE_FPID:
        return (uint32_t)offsetof(ecu_params_t, fpid);
    case ECU_PAGE_SMCPID:
        return (uint32_t)offsetof(ecu_params_t, smcpid);
    case ECU_PAGE_CAN:
        return (uint32_t)offsetof(ecu_params_t, can);
    case ECU_PAGE_PID_FF:
        return (uint32_t)offsetof(ecu_params_t, pid_ff);
    case ECU_PAGE_ASSG_FF:
        return (uint32_t)offsetof(ecu_params_t, assg_ff);
    case ECU_PAGE_ADRC:
        return (uint32_t)offsetof(ecu_params_t, adrc);
    case ECU_PAGE_SMITHPID:
        return (uint32_t)offsetof(ecu_params_t, smithpid);
    default:
        return (uint32_t)offsetof(ecu_params_t, assg);
    }
}

static uint8_t *page_base(ecu_params_t *p, uint32_t page, uint32_t *len)
{
    *len = page_size(page);
    return (*len == 0u) ? NULL : (uint8_t *)p + page_offset(page);
}

static const uint8_t *page_base_c(const ecu_params_t *p, uint32_t page, uint32_t *len)
{
    *len = page_size(page);
    return (*len == 0u) ? NULL : (const uint8_t *)p + page_offset(page);
}

int ecu_params_page_ref(const ecu_params_t *p, uint32_t page, const void **data, uint32_t *len)
{
    const uint8_t *b;
    if (p == NULL || data == NULL || len == NULL) {
        return ECU_ERR_NULL;
    }
    b = page_base_c(p, page, len);
    if (b == NULL) {
        return ECU_ERR_ARG;
    }
    *data = b;
    return ECU_OK;
}

static void put_raw(ecu_params_t *p, const ecu_param_desc_t *d, ecu_pval_t v)
{
    uint32_t len;
    uint8_t *b = page_base(p, d->page, &len);
    switch (d->type) {
    case ECU_PT_REAL:
        memcpy(b + d->offset, &v.r, sizeof v.r);
        break;
    case ECU_PT_COEF:
        memcpy(b + d->offset, &v.c, sizeof v.c);
        break;
    default:
        memcpy(b + d->offset, &v.u, sizeof v.u);
        break;
    }
}

static ecu_pval_t get_raw(const ecu_params_t *p, const ecu_param_desc_t *d)
{
    uint32_t len;
    const uint8_t *b = page_base_c(p, d->page, &len);
    ecu_pval_t v;
    memset(&v, 0, sizeof v);
    switch (d->type) {
    case ECU_PT_REAL:
        memcpy(&v.r, b + d->offset, sizeof v.r);
        break;
    case ECU_PT_COEF:
        memcpy(&v.c, b + d->offset, sizeof v.c);
        break;
    default:
        memcpy(&v.u, b + d->offset, sizeof v.u);
        break;
    }
    return v;
}

/* 1 if v lies in the descriptor's closed range (NaN never does) */
static int in_range(const ecu_param_desc_t *d, ecu_pval_t v)
{
    switch (d->type) {
    case ECU_PT_REAL:
        return (v.r >= d->lo.r && v.r <= d->hi.r) ? 1 : 0;
    case ECU_PT_COEF:
        return (v.c >= d->lo.c && v.c <= d->hi.c) ? 1 : 0;
    default:
        return (v.u >= d->lo.u && v.u <= d->hi.u) ? 1 : 0;
    }
}

int ecu_params_page_defaults(ecu_params_t *p, uint32_t page)
{
    uint32_t i, len;
    uint8_t *b;
    if (p == NULL) {
        return ECU_ERR_NULL;
    }
    b = page_base(p, page, &len);
    if (b == NULL) {
        return ECU_ERR_ARG;
    }
    memset(b, 0, len);
    for (i = 0; i < N_DESCS; i++) {
        if (descs[i].page == page) {
            put_raw(p, &descs[i], descs[i].def);
        }
    }
    return ECU_OK;
}

int ecu_params_defaults(ecu_params_t *p)
{
    uint32_t page;
    if (p == NULL) {
        return ECU_ERR_NULL;
    }
    for (page = 0; page < ECU_PAGE_COUNT; page++) {
        (void)ecu_params_page_defaults(p, page);
    }
    return ECU_OK;
}

int ecu_params_get(const ecu_params_t *p, uint32_t id, ecu_pval_t *v)
{
    if (p == NULL || v == NULL) {
        return ECU_ERR_NULL;
    }
    if (id >= N_DESCS) {
        return ECU_ERR_ARG;
    }
    *v = get_raw(p, &descs[id]);
    return ECU_OK;
}

/* ---- validation ---------------------------------------------------------- */
static int within(assg_real_t x, assg_real_t lo, assg_real_t hi)
{
    return (x >= lo && x <= hi) ? 1 : 0;
}

/* Range of every value of one page */
static int page_ranges_ok(const ecu_params_t *p, uint32_t page)
{
    uint32_t i;
    for (i = 0; i < N_DESCS; i++) {
        if (descs[i].page == page && !in_range(&descs[i], get_raw(p, &descs[i]))) {
            return 0;
        }
    }
    return 1;
}

int ecu_params_sine_peaks(assg_real_t amplitude_mm, assg_real_t freq_hz, assg_real_t *v_peak, assg_real_t *a_peak)
{
    assg_sat_t sat = 0;
    assg_real_t w;
    if (v_peak == NULL || a_peak == NULL) {
        return ECU_ERR_NULL;
    }
    /* w = 2 pi f; A w and A w^2, saturated (a limit far above any a_max) */
    w = assg_mul(ASSG_R(6.28318530717958647692), assg_max(freq_hz, ASSG_R(0.0)), &sat);
    *v_peak = assg_mul(ecu_real_abs(amplitude_mm), w, &sat);
    *a_peak = assg_mul(*v_peak, w, &sat);
    return ECU_OK;
}

int ecu_params_sine_ok(const ecu_page_ref_t *cfg)
{
    assg_real_t vp, ap;
    if (cfg == NULL || ecu_params_sine_peaks(cfg->sine_amplitude_mm, cfg->sine_freq_hz, &vp, &ap) != ECU_OK) {
        return 0;
    }
    if (cfg->v_max_mm_s > ASSG_R(0.0) && vp > ecu_real_scale(cfg->v_max_mm_s, ECU_REF_SHARE_PCT, 100u)) {
        return 0;
    }
    if (cfg->a_max_mm_s2 > ASSG_R(0.0) && ap > ecu_real_scale(cfg->a_max_mm_s2, ECU_REF_SHARE_PCT, 100u)) {
        return 0;
    }
    return 1;
}

int ecu_params_ident_ok(const ecu_page_ref_t *cfg)
{
    assg_sat_t sat = 0;
    assg_real_t vp, ap, v_sweep, a_sweep, rate;
    if (cfg == NULL || cfg->ident_f1_hz < cfg->ident_f0_hz ||
        ecu_params_sine_peaks(cfg->ident_amplitude_mm, cfg->ident_f1_hz, &vp, &ap) != ECU_OK) {
        return 0;
    }
    /* the sweep's own term A 2 pi (f1 - f0) / T of the acceleration (the duration is >= 0.1 s) */
    rate = assg_div(ecu_real_sub(cfg->ident_f1_hz, cfg->ident_f0_hz), cfg->ident_duration_s, &sat);
    (void)ecu_params_sine_peaks(cfg->ident_amplitude_mm, rate, &a_sweep, &v_sweep);
    ap = assg_add(ap, a_sweep, &sat);
    if (cfg->v_max_mm_s > ASSG_R(0.0) && vp > ecu_real_scale(cfg->v_max_mm_s, ECU_REF_SHARE_PCT, 100u)) {
        return 0;
    }
    if (cfg->a_max_mm_s2 > ASSG_R(0.0) && ap > ecu_real_scale(cfg->a_max_mm_s2, ECU_REF_SHARE_PCT, 100u)) {
        return 0;
    }
    return 1;
}

const ecu_p_loop_t *ecu_params_ctl_loop(const ecu_params_t *p)
{
    if (p == NULL) {
        return NULL;
    }
    switch (p->task.controller) {
    case ECU_CTL_PID:
        return &p->pid.loop;
    case ECU_CTL_FPID:
        return &p->fpid.pid.loop;
    case ECU_CTL_SMCPID:
        return &p->smcpid.loop;
    case ECU_CTL_PID_FF:
        return &p->pid_ff.pid.loop;
    case ECU_CTL_ASSG_FF:
        return &p->assg_ff.assg.smc.loop;
    case ECU_CTL_ADRC:
        return &p->adrc.loop;
    case ECU_CTL_SMITHPID:
        return &p->smithpid.pid.loop;
    default:
        return &p->assg.smc.loop;
    }
}

int ecu_params_ctl_range(const ecu_params_t *p, assg_real_t *y_min, assg_real_t *y_max)
{
    const ecu_p_loop_t *l;
    if (p == NULL || y_min == NULL || y_max == NULL) {
        return ECU_ERR_NULL;
    }
    l = ecu_params_ctl_loop(p);
    *y_min = l->y_min_mm;
    *y_max = l->y_max_mm;
    return ECU_OK;
}

int ecu_params_ref_window(const ecu_params_t *p, assg_real_t *lo, assg_real_t *hi)
{
    const ecu_p_loop_t *l;
    if (p == NULL || lo == NULL || hi == NULL) {
        return ECU_ERR_NULL;
    }
    l = ecu_params_ctl_loop(p);
    *lo = assg_max(assg_max(p->mon.pos_min_mm, ASSG_R(0.0)), ecu_real_add(l->y_min_mm, ASSG_R(ECU_REF_MARGIN_MM)));
    *hi = assg_min(assg_min(p->mon.pos_max_mm, ASSG_R(ECU_STROKE_MM)),
                   ecu_real_sub(l->y_max_mm, ASSG_R(ECU_REF_MARGIN_MM)));
    return ECU_OK;
}

/* every shape of the reference page inside the window (the generator then keeps it
 * ECU_REF_MARGIN_MM off the stroke's ends too) */
static int ref_window_ok(const ecu_params_t *p)
{
    const ecu_page_ref_t *r = &p->ref;
    assg_real_t lo = ASSG_R(0.0), hi = ASSG_R(0.0);
    (void)ecu_params_ref_window(p, &lo, &hi);
    return (within(ecu_real_sub(r->sine_offset_mm, r->sine_amplitude_mm), lo, hi) &&
            within(ecu_real_add(r->sine_offset_mm, r->sine_amplitude_mm), lo, hi) &&
            within(r->trap_low_mm, lo, hi) && within(r->trap_high_mm, lo, hi) &&
            within(r->step_mm, lo, hi) && within(r->ramp_target_mm, lo, hi) &&
            within(ecu_real_sub(r->ident_offset_mm, r->ident_amplitude_mm), lo, hi) &&
            within(ecu_real_add(r->ident_offset_mm, r->ident_amplitude_mm), lo, hi))
               ? 1
               : 0;
}

/* Cross-checks of one page (ranges already hold) */
static int page_checks_ok(const ecu_params_t *p, uint32_t page, const ecu_params_check_t *scratch)
{
    const ecu_page_mon_t *m = &p->mon;
    const ecu_page_ref_t *r = &p->ref;
    switch (page) {
    case ECU_PAGE_TASK:
        return 1;
    case ECU_PAGE_MON:
        return (m->pos_min_mm < m->pos_max_mm) ? 1 : 0;
    case ECU_PAGE_REF:
        return (ref_window_ok(p) && ecu_params_sine_ok(r) && ecu_params_ident_ok(r)) ? 1 : 0;
    case ECU_PAGE_PID:
        return (scratch->check(scratch->work, ECU_CTL_PID, p) == ECU_OK) ? 1 : 0;
    case ECU_PAGE_FPID:
        return (scratch->check(scratch->work, ECU_CTL_FPID, p) == ECU_OK) ? 1 : 0;
    case ECU_PAGE_SMCPID:
        return (scratch->check(scratch->work, ECU_CTL_SMCPID, p) == ECU_OK) ? 1 : 0;
    case ECU_PAGE_ASSG:
        return (scratch->check(scratch->work, ECU_CTL_ASSG, p) == ECU_OK) ? 1 : 0;
    case ECU_PAGE_CAN:
        return 1; /* the ranges are the whole check */
    case ECU_PAGE_PID_FF:
        return (scratch->check(scratch->work, ECU_CTL_PID_FF, p) == ECU_OK) ? 1 : 0;
    case ECU_PAGE_ASSG_FF:
        return (scratch->check(scratch->work, ECU_CTL_ASSG_FF, p) == ECU_OK) ? 1 : 0;
    case ECU_PAGE_ADRC:
        return (scratch->check(scratch->work, ECU_CTL_ADRC, p) == ECU_OK) ? 1 : 0;
    case ECU_PAGE_SMITHPID:
        return (scratch->check(scratch->work, ECU_CTL_SMITHPID, p) == ECU_OK) ? 1 : 0;
    default:
        return 0;
    }
}

int ecu_params_validate(const ecu_params_t *p, const ecu_params_check_t *scratch, uint32_t *bad_page)
{
    uint32_t page;
    if (p == NULL || scratch == NULL || scratch->check == NULL) {
        return ECU_ERR_NULL;
    }
    for (page = 0; page < ECU_PAGE_COUNT; page++) {
        if (!page_ranges_ok(p, page)) {
            if (bad_page != NULL) {
                *bad_page = page;
            }
            return ECU_ERR_RANGE;
        }
    }
    for (page = 0; page < ECU_PAGE_COUNT; page++) {
        if (!page_checks_ok(p, page, scratch)) {
            if (bad_page != NULL) {
                *bad_page = page;
            }
            return ECU_ERR_REJECTED;
        }
    }
    return ECU_OK;
}

uint32_t ecu_params_reason(const ecu_params_t *p, const ecu_params_check_t *scratch)
{
    uint32_t page;
    if (p == NULL || scratch == NULL || scratch->check == NULL) {
        return ECU_REJ_NONE;
    }
    for (page = 0; page < ECU_PAGE_COUNT; page++) {
        if (!page_ranges_ok(p, page)) {
            return ECU_REJ_RANGE;
        }
    }
    if (!ref_window_ok(p)) {
        return ECU_REJ_WINDOW;
    }
    if (!ecu_params_sine_ok(&p->ref) || !ecu_params_ident_ok(&p->ref)) {
        return ECU_REJ_INFEASIBLE;
    }
    return (ecu_params_validate(p, scratch, NULL) == ECU_OK) ? ECU_REJ_NONE : ECU_REJ_CONFIG;
}

int ecu_params_write(ecu_params_t *live, ecu_params_t *shadow, const ecu_params_check_t *scratch, uint32_t id,
                     ecu_pval_t v)
{
    int st;
    if (live == NULL || shadow == NULL || scratch == NULL || scratch->check == NULL) {
        return ECU_ERR_NULL;
    }
    if (id >= N_DESCS) {
        return ECU_ERR_ARG;
    }
    if (!in_range(&descs[id], v)) {
        return ECU_ERR_RANGE;
    }
    *shadow = *live;
    put_raw(shadow, &descs[id], v);
    st = ecu_params_validate(shadow, scratch, NULL);
    if (st != ECU_OK) {
        return ECU_ERR_REJECTED; /* rollback: live was never touched */
    }
    *live = *shadow;
    return ECU_OK;
}

/* ---- non-volatile store ------------------------------------------------------ */
#define ECU_NV_MAGIC 0x50554345u /* "ECUP" */

uint32_t ecu_params_schema_crc(uint32_t page)
{
    uint32_t i, crc = 0u;
    const uint32_t len = page_size(page);
    uint8_t meta[4];
    for (i = 0; i < N_DESCS; i++) {
        if (descs[i].page != page) {
            continue;
        }
        /* the id (the table index) is the parameter's identity, on the wire and here */
        meta[0] = (uint8_t)(i & 0xFFu);
        meta[1] = (uint8_t)(i >> 8);
        crc = ecu_crc32(crc, meta, 2u);
        meta[0] = descs[i].type;
        meta[1] = (uint8_t)(descs[i].offset & 0xFFu);
        meta[2] = (uint8_t)(descs[i].offset >> 8);
        meta[3] = (uint8_t)ASSG_FIXED;
        crc = ecu_crc32(crc, meta, 4u);
    }
    meta[0] = (uint8_t)(len & 0xFFu);
    meta[1] = (uint8_t)(len >> 8);
    meta[2] = (uint8_t)page;
    meta[3] = (uint8_t)sizeof(assg_real_t);
    return ecu_crc32(crc, meta, 4u);
}

static void put_u32(uint8_t *b, uint32_t v)
{
    b[0] = (uint8_t)(v & 0xFFu);
    b[1] = (uint8_t)((v >> 8) & 0xFFu);
    b[2] = (uint8_t)((v >> 16) & 0xFFu);
    b[3] = (uint8_t)(v >> 24);
}

static uint32_t get_u32(const uint8_t *b)
{
    return (uint32_t)b[0] | ((uint32_t)b[1] << 8) | ((uint32_t)b[2] << 16) | ((uint32_t)b[3] << 24);
}

static int nv_usable(const ecu_hal_t *hal, uint32_t buflen)
{
    return (hal->nv_read != NULL && hal->nv_write != NULL && hal->nv_pages >= (uint32_t)ECU_PAGE_COUNT &&
            hal->nv_page_size >= ECU_NV_IMAGE_MAX && buflen >= ECU_NV_IMAGE_MAX)
               ? 1
               : 0;
}

int ecu_params_save(const ecu_params_t *p, const ecu_hal_t *hal, uint8_t *buf, uint32_t buflen,
                    ecu_nv_report_t *rep)
{
    uint32_t page;
    int st = ECU_OK;
    if (p == NULL || hal == NULL || buf == NULL || rep == NULL) {
        return ECU_ERR_NULL;
    }
    memset(rep, 0, sizeof *rep);
    if (!nv_usable(hal, buflen)) {
        return ECU_ERR_NV;
    }
    for (page = 0; page < ECU_PAGE_COUNT; page++) {
        const void *data = NULL;
        uint32_t len = 0u, n;
        if (ecu_params_page_ref(p, page, &data, &len) != ECU_OK || data == NULL) {
            return ECU_ERR_ARG; /* not reached: every page below ECU_PAGE_COUNT has its struct */
        }
        put_u32(buf, ECU_NV_MAGIC);
        put_u32(buf + 4, ecu_params_schema_crc(page));
        put_u32(buf + 8, page | (len << 16));
        memcpy(buf + ECU_NV_HDR_BYTES, data, len);
        n = ECU_NV_HDR_BYTES + len;
        put_u32(buf + n, ecu_crc32(0u, buf, n));
        if (hal->nv_write(hal->ctx, page, buf, n + 4u) != ECU_HAL_OK) {
            rep->io_errors++;
            st = ECU_ERR_NV;
        } else {
            rep->saved++;
        }
    }
    /* a store that keeps sets: the new set counts only once every page is written */
    if (st == ECU_OK && hal->nv_commit != NULL && hal->nv_commit(hal->ctx) != ECU_HAL_OK) {
        rep->io_errors++;
        st = ECU_ERR_NV;
    }
    return st;
}

/* ecu_nv_report_t.failed_pages has a bit for every page */
typedef char ecu_failed_pages_fit[((uint32_t)ECU_PAGE_COUNT <= 12u) ? 1 : -1]; /* 12 bits in the DBC */

static int all_erased(const uint8_t *b, uint32_t n)
{
    uint32_t i;
    for (i = 0; i < n; i++) {
        if (b[i] != 0xFFu) {
            return 0;
        }
    }
    return 1;
}

int ecu_params_load(ecu_params_t *p, const ecu_hal_t *hal, const ecu_params_check_t *scratch, uint8_t *buf,
                    uint32_t buflen, ecu_nv_report_t *rep)
{
    uint32_t page, bad, guard, from_store = 0u;
    if (p == NULL || hal == NULL || scratch == NULL || scratch->check == NULL || buf == NULL || rep == NULL) {
        return ECU_ERR_NULL;
    }
    memset(rep, 0, sizeof *rep);
    (void)ecu_params_defaults(p);
    if (!nv_usable(hal, buflen)) {
        return ECU_ERR_NV;
    }
    for (page = 0; page < ECU_PAGE_COUNT; page++) {
        uint32_t len = 0u, n;
        uint8_t *dst = page_base(p, page, &len);
        int rc;
        n = ECU_NV_HDR_BYTES + len;
        rc = hal->nv_read(hal->ctx, page, buf, n + 4u);
        if (rc == ECU_HAL_ERR_BLANK) {
            rep->blank++;
            continue;
        }
        if (rc != ECU_HAL_OK) {
            rep->io_errors++;
            rep->failed_pages |= (uint16_t)(1u << page);
            continue;
        }
        if (ecu_crc32(0u, buf, n) != get_u32(buf + n)) {
            if (all_erased(buf, n + 4u)) {
                rep->blank++;
            } else {
                rep->crc_errors++;
                rep->failed_pages |= (uint16_t)(1u << page);
            }
            continue;
        }
        if (get_u32(buf) != ECU_NV_MAGIC || get_u32(buf + 4) != ecu_params_schema_crc(page) ||
            get_u32(buf + 8) != (page | (len << 16))) {
            rep->foreign++;
            rep->failed_pages |= (uint16_t)(1u << page);
            continue;
        }
        memcpy(dst, buf + ECU_NV_HDR_BYTES, len);
        if (!page_ranges_ok(p, page)) {
            rep->invalid++;
            rep->failed_pages |= (uint16_t)(1u << page);
            (void)ecu_params_page_defaults(p, page);
            continue;
        }
        rep->loaded++;
        from_store |= 1u << page;
    }
    /* Cross-checks over the whole set: a page that fails goes back to its
     * defaults, until the set validates (the defaults always do). */
    for (guard = 0; guard <= (uint32_t)ECU_PAGE_COUNT; guard++) {
        bad = 0u;
        if (ecu_params_validate(p, scratch, &bad) == ECU_OK) {
            return ECU_OK;
        }
        (void)ecu_params_page_defaults(p, bad);
        if ((from_store & (1u << bad)) != 0u) {
            from_store &= ~(1u << bad);
            rep->loaded--;
            rep->invalid++;
            rep->failed_pages |= (uint16_t)(1u << bad);
        }
    }
    (void)ecu_params_defaults(p);
    return ECU_OK;
}
