/*
 * The XCP-on-CAN slave (firmware/app/ecu_xcp.c) with the HAL mocked, frame by
 * frame against the packet layouts of ASAM MCD-1 XCP 1.x on classic CAN (one
 * packet per frame, no header, Intel byte order):
 *   CONNECT      ff 00                          -> ff RESOURCE COMM_MODE_BASIC MAX_CTO MAX_DTO(LE16) 01 01
 *   GET_STATUS   fd                             -> ff status protection reserved session_id(LE16)
 *   SYNCH        fc                             -> fe 00 (ERR_CMD_SYNCH)
 *   GET_COMM_MODE_INFO fb                       -> ff 00 optional 00 MAX_BS MIN_ST QUEUE_SIZE version
 *   GET_ID       fa type                        -> ff mode 00 00 length(LE32), MTA at the identification
 *   SET_MTA      f6 00 00 ext addr(LE32)        -> ff
 *   UPLOAD       f5 n                           -> ff data[n]
 *   SHORT_UPLOAD f4 n 00 ext addr(LE32)         -> ff data[n]
 *   DOWNLOAD     f0 n data[n]                   -> ff
 *   errors       fe code: 0x20 ERR_CMD_UNKNOWN, 0x21 ERR_CMD_SYNTAX, 0x22 ERR_OUT_OF_RANGE,
 *                0x23 ERR_WRITE_PROTECTED, 0x24 ERR_ACCESS_DENIED, 0x33 ERR_RESOURCE_TEMPORARY_NOT_ACCESSIBLE
 * Every response is padded to DLC 8 with 0 (MAX_DLC_REQUIRED: the DBC's length).
 * (the opcodes and the frames seen with pyxcp are in ../shared/reference/FACTS.md, "Calibration
 * and measurement"; the error codes are pyxcp 0.29.20's pyxcp/types.py XcpError, which has
 * ERR_WRITE_PROTECTED = 0x23 and 0x25 for ERR_ACCESS_LOCKED).  The expected bytes are written
 * out here, and the values compared with the parameter API and the status snapshot.
 */
#include <math.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include <setjmp.h>
#include <cmocka.h>

#include "fw_mock.h"

#define CMD_ID 0x2A1u /* node 1 */
#define RES_ID 0x2C1u
#define CAL 0x00010000u
#define MEAS 0x00020000u

/* an application in IDLE with the CAN pair attached */
static void start_idle(ecu_app_t *app, ecu_hal_t *hal)
{
    fw_start(app, hal);
    fw_can_attach(hal);
    fw_run_until(app, ECU_MODE_IDLE, 10);
}

/* Send one command; *res gets the response; returns the number of responses (0 or 1). */
static unsigned xcp(ecu_app_t *app, const uint8_t *cmd, uint8_t len, ecu_can_frame_t *res)
{
    ecu_can_frame_t f;
    uint32_t verdict = 99u;
    const unsigned before = fw_can_sent(RES_ID, NULL);
    memset(&f, 0, sizeof f);
    f.id = CMD_ID;
    f.len = len;
    memcpy(f.data, cmd, len);
    assert_int_equal(ecu_app_can_rx(app, &f, &verdict), ECU_OK);
    assert_int_equal(verdict, ECU_PROTO_FOREIGN); /* not one of the protocol's own frames */
    memset(res, 0, sizeof *res);
    return fw_can_sent(RES_ID, res) - before;
}

/* The response must be exactly these bytes. */
static void expect(ecu_app_t *app, const uint8_t *cmd, uint8_t len, const uint8_t *want, uint8_t want_len)
{
    ecu_can_frame_t r;
    assert_int_equal(xcp(app, cmd, len, &r), 1);
    assert_int_equal(r.id, RES_ID);
    assert_int_equal(r.ext, 0);
    assert_int_equal(r.len, 8); /* every response padded to DLC 8 with 0 (MAX_DLC_REQUIRED) */
    assert_memory_equal(r.data, want, want_len);
    {
        static const uint8_t zero[8] = { 0 };
        assert_memory_equal(&r.data[want_len], zero, 8u - want_len);
    }
}

static void expect_err(ecu_app_t *app, const uint8_t *cmd, uint8_t len, uint8_t code)
{
    const uint8_t want[2] = { 0xFE, code };
    expect(app, cmd, len, want, 2);
}

static void connect(ecu_app_t *app)
{
    static const uint8_t c[2] = { 0xFF, 0x00 };
    ecu_can_frame_t r;
    assert_int_equal(xcp(app, c, 2, &r), 1);
    assert_int_equal(r.data[0], 0xFF);
}

static void put32(uint8_t *p, uint32_t v)
{
    p[0] = (uint8_t)v;
    p[1] = (uint8_t)(v >> 8);
    p[2] = (uint8_t)(v >> 16);
    p[3] = (uint8_t)(v >> 24);
}

static uint32_t get32(const uint8_t *p)
{
    return (uint32_t)p[0] | ((uint32_t)p[1] << 8) | ((uint32_t)p[2] << 16) | ((uint32_t)p[3] << 24);
}

static uint32_t f32(float x)
{
    uint32_t b;
    memcpy(&b, &x, sizeof b);
    return b;
}

static float as_f32(uint32_t b)
{
    float x;
    memcpy(&x, &b, sizeof x);
    return x;
}

static uint32_t pid_of(const char *name)
{
    uint32_t id = 0u;
    assert_int_equal(ecu_param_find(name, &id), ECU_OK);
    return id;
}

static void set_mta(ecu_app_t *app, uint32_t addr)
{
    uint8_t c[8] = { 0xF6, 0, 0, 0, 0, 0, 0, 0 };
    static const uint8_t ok[1] = { 0xFF };
    put32(&c[4], addr);
    expect(app, c, 8, ok, 1);
}

/* SHORT_UPLOAD of 4 bytes at addr: the 32-bit little-endian value */
static uint32_t read32(ecu_app_t *app, uint32_t addr)
{
    uint8_t c[8] = { 0xF4, 4, 0, 0, 0, 0, 0, 0 };
    ecu_can_frame_t r;
    put32(&c[4], addr);
    assert_int_equal(xcp(app, c, 8, &r), 1);
    assert_int_equal(r.len, 8);
    assert_int_equal(r.data[0], 0xFF);
    return get32(&r.data[1]);
}

/* DOWNLOAD of a 32-bit value at the MTA; returns the response's first two bytes (ff xx or fe code) */
static unsigned download32(ecu_app_t *app, uint32_t value, unsigned *code)
{
    uint8_t c[6] = { 0xF0, 4, 0, 0, 0, 0 };
    ecu_can_frame_t r;
    put32(&c[2], value);
    assert_int_equal(xcp(app, c, 6, &r), 1);
    *code = (r.data[0] == 0xFE) ? r.data[1] : 0u;
    return r.data[0];
}

/* ---- session ------------------------------------------------------------------ */
static void test_a_disconnected_slave_should_answer_connect_only(void **state)
{
    ecu_app_t app;
    ecu_hal_t hal;
    ecu_can_frame_t r;
    static const uint8_t get_status[1] = { 0xFD };
    static const uint8_t upload[2] = { 0xF5, 1 };
    static const uint8_t unknown[1] = { 0xC0 };
    static const uint8_t connect_cmd[2] = { 0xFF, 0x00 };
    /* CAL/PAG available; Intel order, byte granularity, no slave block mode, optional commands;
     * MAX_CTO 8, MAX_DTO 8 (a WORD), protocol and transport layer version 1 */
    static const uint8_t connect_res[8] = { 0xFF, 0x01, 0x80, 0x08, 0x08, 0x00, 0x01, 0x01 };
    static const uint8_t disconnect[1] = { 0xFE };
    static const uint8_t ok[1] = { 0xFF };
    ecu_xcp_diag_t d;
    (void)state;
    start_idle(&app, &hal);
    assert_int_equal(xcp(&app, get_status, 1, &r), 0);
    assert_int_equal(xcp(&app, upload, 2, &r), 0);
    assert_int_equal(xcp(&app, unknown, 1, &r), 0);
    expect(&app, connect_cmd, 2, connect_res, 8);
    expect(&app, disconnect, 1, ok, 1);
    assert_int_equal(xcp(&app, get_status, 1, &r), 0);
    assert_int_equal(ecu_app_get_xcp_diag(&app, &d), ECU_OK);
    assert_int_equal(d.cmds, 6);
    assert_int_equal(d.ignored, 4);
}

static void test_session_commands_should_answer_the_standard_layouts(void **state)
{
    ecu_app_t app;
    ecu_hal_t hal;
    static const uint8_t get_status[1] = { 0xFD };
    static const uint8_t status_res[6] = { 0xFF, 0, 0, 0, 0, 0 };
    static const uint8_t synch[1] = { 0xFC };
    static const uint8_t cmi[1] = { 0xFB };
    static const uint8_t cmi_res[8] = { 0xFF, 0, 0, 0, 0, 0, 0, 0x10 };
    static const uint8_t get_id1[2] = { 0xFA, 1 };
    static const uint8_t get_id_res[8] = { 0xFF, 0, 0, 0, 8, 0, 0, 0 };
    static const uint8_t get_id9[2] = { 0xFA, 9 };
    static const uint8_t get_id_none[8] = { 0xFF, 0, 0, 0, 0, 0, 0, 0 };
    static const uint8_t up7[2] = { 0xF5, 7 };
    static const uint8_t up1[2] = { 0xF5, 1 };
    static const uint8_t id_a[8] = { 0xFF, 'a', 's', 's', 'g', '_', 'e', 'c' };
    static const uint8_t id_b[2] = { 0xFF, 'u' };
    static const uint8_t padded_connect[8] = { 0xFF, 0x00, 0, 0, 0, 0, 0, 0 };
    ecu_can_frame_t r;
    (void)state;
    start_idle(&app, &hal);
    connect(&app);
    expect(&app, get_status, 1, status_res, 6);
    expect_err(&app, synch, 1, 0x00);
    expect(&app, cmi, 1, cmi_res, 8);
    /* GET_ID type 1 (the A2L's name): length 8, read through the MTA */
    expect(&app, get_id1, 2, get_id_res, 8);
    expect(&app, up7, 2, id_a, 8);
    expect(&app, up1, 2, id_b, 2);
    expect_err(&app, up1, 2, 0x24); /* past its end */
    /* an identification the slave has not: length 0 */
    expect(&app, get_id9, 2, get_id_none, 8);
    /* a CONNECT padded to 8 bytes (pyxcp's max_dlc_required) is a CONNECT */
    assert_int_equal(xcp(&app, padded_connect, 8, &r), 1);
    assert_int_equal(r.len, 8);
    assert_int_equal(r.data[0], 0xFF);
}

static void test_other_commands_should_get_the_standard_error_codes(void **state)
{
    ecu_app_t app;
    ecu_hal_t hal;
    /* BUILD_CHECKSUM, GET_SEED, SET_CAL_PAGE, PROGRAM_START, USER_CMD, a free code, SET_DAQ_PTR */
    static const uint8_t unknown[] = { 0xF3, 0xF8, 0xEB, 0xD2, 0xF1, 0xC0, 0xE2, 0x00 };
    static const uint8_t set_mta_short[4] = { 0xF6, 0, 0, 0 };
    static const uint8_t short_upload_short[4] = { 0xF4, 4, 0, 0 };
    static const uint8_t download_short[4] = { 0xF0, 4, 0, 0 };
    static const uint8_t connect_bad_mode[2] = { 0xFF, 0x02 };
    static const uint8_t upload_8[2] = { 0xF5, 8 };
    static const uint8_t upload_0[2] = { 0xF5, 0 };
    static const uint8_t set_mta_ext1[8] = { 0xF6, 0, 0, 1, 0, 0, 1, 0 };
    static const uint8_t get_id_short[1] = { 0xFA };
    size_t i;
    (void)state;
    start_idle(&app, &hal);
    connect(&app);
    for (i = 0; i < sizeof unknown; i++) {
        expect_err(&app, &unknown[i], 1, 0x20);
    }
    expect_err(&app, set_mta_short, 4, 0x21);
    expect_err(&app, short_upload_short, 4, 0x21);
    expect_err(&app, download_short, 4, 0x21);
    expect_err(&app, get_id_short, 1, 0x21);
    expect_err(&app, connect_bad_mode, 2, 0x22);
    expect_err(&app, upload_8, 2, 0x22); /* more than a CAN frame holds: block mode, which it has not */
    expect_err(&app, upload_0, 2, 0x22);
    expect_err(&app, set_mta_ext1, 8, 0x22);
}

/* ---- memory -------------------------------------------------------------------- */
static void test_calibration_objects_should_read_as_the_parameters(void **state)
{
    ecu_app_t app;
    ecu_hal_t hal;
    ecu_can_frame_t r;
    static const uint8_t up7[2] = { 0xF5, 7 };
    const uint32_t kp = pid_of("pid.pid.kp"), ki = pid_of("pid.pid.ki");
    const uint32_t n = ecu_param_count();
    uint32_t id;
    (void)state;
    start_idle(&app, &hal);
    connect(&app);
    /* every parameter: binary32 for reals and coefficients, uint32 for the others */
    for (id = 0; id < n; id++) {
        const ecu_param_desc_t *d = NULL;
        ecu_pval_t v;
        const uint32_t bits = read32(&app, CAL + 4u * id);
        assert_int_equal(ecu_param_desc(id, &d), ECU_OK);
        assert_int_equal(ecu_app_param_read(&app, id, &v), ECU_OK);
        if (d->type == ECU_PT_U32) {
            assert_int_equal(bits, v.u);
        } else if (d->type == ECU_PT_COEF) {
            assert_int_equal(bits, f32((float)assg_c_to_double(v.c)));
        } else {
            assert_int_equal(bits, f32((float)fw_d(v.r)));
        }
    }
    /* UPLOAD of 7 bytes from the MTA: kp's 4 bytes and ki's first 3, and the MTA moves on */
    set_mta(&app, CAL + 4u * kp);
    assert_int_equal(ki, kp + 1u);
    assert_int_equal(xcp(&app, up7, 2, &r), 1);
    assert_int_equal(r.len, 8);
    assert_int_equal(get32(&r.data[1]), f32((float)fw_get_real(&app, "pid.pid.kp")));
    {
        const uint32_t kib = f32((float)fw_get_real(&app, "pid.pid.ki"));
        const uint8_t want[3] = { (uint8_t)kib, (uint8_t)(kib >> 8), (uint8_t)(kib >> 16) };
        assert_memory_equal(&r.data[5], want, 3);
    }
}

static void test_reads_outside_the_objects_should_be_denied(void **state)
{
    ecu_app_t app;
    ecu_hal_t hal;
    ecu_can_frame_t r;
    const uint32_t n = ecu_param_count();
    const uint32_t bad[] = { 0u, CAL - 4u, CAL - 1u, CAL + 4u * n - 3u, CAL + 4u * n, MEAS - 2u,
                             MEAS + 4u * ECU_XCP_MEAS_COUNT - 3u, 0xFFFFFFFEu, 0x20000000u };
    size_t i;
    (void)state;
    start_idle(&app, &hal);
    connect(&app);
    for (i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        uint8_t c[8] = { 0xF4, 4, 0, 0, 0, 0, 0, 0 };
        put32(&c[4], bad[i]);
        assert_int_equal(xcp(&app, c, 8, &r), 1);
        assert_int_equal(r.len, 8);
        assert_int_equal(r.data[0], 0xFE);
        assert_int_equal(r.data[1], 0x24);
    }
    /* the last byte of each region is readable */
    {
        uint8_t c[8] = { 0xF4, 1, 0, 0, 0, 0, 0, 0 };
        put32(&c[4], CAL + 4u * n - 1u);
        assert_int_equal(xcp(&app, c, 8, &r), 1);
        assert_int_equal(r.data[0], 0xFF);
        put32(&c[4], MEAS + 4u * ECU_XCP_MEAS_COUNT - 1u);
        assert_int_equal(xcp(&app, c, 8, &r), 1);
        assert_int_equal(r.data[0], 0xFF);
    }
}

static void test_measurements_should_be_the_signals_of_the_last_tick(void **state)
{
    ecu_app_t app;
    ecu_hal_t hal;
    ecu_app_status_t st;
    ecu_diag_t d;
    (void)state;
    fw_start_run(&app, &hal);
    fw_can_attach(&hal);
    fw_run(&app, 50);
    connect(&app);
    assert_int_equal(ecu_app_get_status(&app, &st), ECU_OK);
    d = fw_diag(&app);
    assert_int_equal(read32(&app, MEAS + 4u * ECU_XCP_M_POSITION), f32((float)fw_d(st.y_mm)));
    assert_int_equal(read32(&app, MEAS + 4u * ECU_XCP_M_REFERENCE), f32((float)fw_d(st.r_mm)));
    assert_int_equal(read32(&app, MEAS + 4u * ECU_XCP_M_MOTOR_CMD), f32((float)fw_d(st.u_rpm)));
    assert_true(fabs((double)as_f32(read32(&app, MEAS + 4u * ECU_XCP_M_ERROR)) - (fw_d(st.r_mm) - fw_d(st.y_mm))) <
                1e-3);
    assert_int_equal(read32(&app, MEAS + 4u * ECU_XCP_M_MODE), ECU_MODE_RUN);
    assert_int_equal(read32(&app, MEAS + 4u * ECU_XCP_M_FAULT), 0u);
    assert_int_equal(read32(&app, MEAS + 4u * ECU_XCP_M_CONTROLLER), st.controller);
    assert_int_equal(read32(&app, MEAS + 4u * ECU_XCP_M_REF_SHAPE), st.ref_mode);
    assert_int_equal(read32(&app, MEAS + 4u * ECU_XCP_M_SENSOR_VALID), 1u);
    assert_int_equal(read32(&app, MEAS + 4u * ECU_XCP_M_TICK), d.ticks);
    assert_int_equal(read32(&app, MEAS + 4u * ECU_XCP_M_OVERRUNS), d.overruns);
    /* the gains in effect: the ASSG's adapted ones lie inside its bounds */
    {
        const double kp = (double)as_f32(read32(&app, MEAS + 4u * ECU_XCP_M_KP));
        assert_true(kp > 0.0);
    }
    fw_run(&app, 1);
    assert_int_equal(read32(&app, MEAS + 4u * ECU_XCP_M_TICK), d.ticks + 1u);
}

static void test_a_download_should_write_one_parameter_through_its_validation(void **state)
{
    ecu_app_t app;
    ecu_hal_t hal;
    unsigned code = 0u;
    const uint32_t kp = pid_of("pid.pid.kp"), ki = pid_of("pid.pid.ki");
    ecu_diag_t d0;
    ecu_xcp_diag_t xd;
    (void)state;
    start_idle(&app, &hal);
    connect(&app);
    d0 = fw_diag(&app);
    set_mta(&app, CAL + 4u * kp);
    assert_int_equal(download32(&app, f32(12.5f), &code), 0xFF);
    assert_true(fw_get_real(&app, "pid.pid.kp") == 12.5);
    assert_int_equal(fw_diag(&app).param_writes, d0.param_writes + 1u);
    /* the MTA moved to the next object: the next DOWNLOAD writes ki */
    assert_int_equal(download32(&app, f32(3.25f), &code), 0xFF);
    assert_true(fw_get_real(&app, "pid.pid.ki") == 3.25);
    /* outside its range [0, 10000]: ERR_OUT_OF_RANGE, the value and the MTA stay */
    set_mta(&app, CAL + 4u * kp);
    assert_int_equal(download32(&app, f32(-1.0f), &code), 0xFE);
    assert_int_equal(code, 0x22);
    assert_int_equal(download32(&app, f32(20000.0f), &code), 0xFE);
    assert_int_equal(code, 0x22);
    assert_int_equal(download32(&app, 0x7FC00000u, &code), 0xFE); /* NaN */
    assert_int_equal(code, 0x22);
    assert_true(fw_get_real(&app, "pid.pid.kp") == 12.5);
    assert_int_equal(download32(&app, f32(7.0f), &code), 0xFF); /* the MTA had stayed at kp */
    assert_true(fw_get_real(&app, "pid.pid.kp") == 7.0);
    assert_true(fw_get_real(&app, "pid.pid.ki") == 3.25);
    assert_int_equal(read32(&app, CAL + 4u * ki), f32(3.25f));
    assert_int_equal(ecu_app_get_xcp_diag(&app, &xd), ECU_OK);
    assert_int_equal(xd.cal_writes, 3);
    assert_int_equal(xd.cal_refused, 3);
}

static void test_a_download_outside_the_calibration_objects_should_change_nothing(void **state)
{
    ecu_app_t app;
    ecu_hal_t hal;
    unsigned code = 0u;
    const uint32_t kp = pid_of("pid.pid.kp");
    const uint32_t n = ecu_param_count();
    ecu_params_t before;
    ecu_can_frame_t r;
    static const uint8_t dl2[4] = { 0xF0, 2, 0, 0 };
    static const uint8_t dl0[2] = { 0xF0, 0 };
    static const uint8_t dl7[8] = { 0xF0, 7, 0, 0, 0, 0, 0, 0 };
    const struct {
        uint32_t addr;
        unsigned code;
    } cases[] = {
        { 0u, 0x24 },                               /* nothing there */
        { CAL - 4u, 0x24 },                         /* just before the parameters */
        { CAL + 4u * n, 0x24 },                     /* just after them */
        { CAL + 4u * kp + 2u, 0x24 },               /* inside an object */
        { MEAS + 4u * ECU_XCP_M_POSITION, 0x23 },   /* a measurement: read only */
        { ECU_XCP_ADDR_ID, 0x23 },                  /* the identification */
    };
    size_t i;
    (void)state;
    start_idle(&app, &hal);
    connect(&app);
    before = app.params;
    for (i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        set_mta(&app, cases[i].addr);
        assert_int_equal(download32(&app, f32(1.0f), &code), 0xFE);
        assert_int_equal(code, cases[i].code);
    }
    /* a part of an object, an empty and an oversized DOWNLOAD */
    set_mta(&app, CAL + 4u * kp);
    expect_err(&app, dl2, 4, 0x24);
    expect_err(&app, dl0, 2, 0x22);
    expect_err(&app, dl7, 8, 0x22);
    assert_memory_equal(&app.params, &before, sizeof before);
    /* the MTA stayed at kp through all of them */
    assert_int_equal(download32(&app, f32(8.0f), &code), 0xFF);
    assert_true(fw_get_real(&app, "pid.pid.kp") == 8.0);
    (void)r;
}

static void test_calibration_switched_off_should_write_protect_every_parameter(void **state)
{
    ecu_app_t app;
    ecu_hal_t hal;
    unsigned code = 0u;
    ecu_can_frame_t r;
    static const uint8_t connect_cmd[2] = { 0xFF, 0x00 };
    const uint32_t kp = pid_of("pid.pid.kp");
    double kp0;
    (void)state;
    start_idle(&app, &hal);
    kp0 = fw_get_real(&app, "pid.pid.kp");
    assert_int_equal(ecu_app_xcp_calibration(&app, 2u), ECU_ERR_ARG);
    assert_int_equal(ecu_app_xcp_calibration(&app, 0u), ECU_OK);
    assert_int_equal(xcp(&app, connect_cmd, 2, &r), 1);
    assert_int_equal(r.data[1] & 0x01u, 0u); /* CONNECT no longer offers CAL/PAG */
    set_mta(&app, CAL + 4u * kp);
    assert_int_equal(download32(&app, f32(12.5f), &code), 0xFE);
    assert_int_equal(code, 0x23);
    assert_true(fw_get_real(&app, "pid.pid.kp") == kp0);
    /* reading stays possible */
    assert_int_equal(read32(&app, CAL + 4u * kp), f32((float)kp0));
    assert_int_equal(ecu_app_xcp_calibration(&app, 1u), ECU_OK);
    set_mta(&app, CAL + 4u * kp);
    assert_int_equal(download32(&app, f32(12.5f), &code), 0xFF);
}

static void test_a_download_the_mode_refuses_should_be_temporarily_not_accessible(void **state)
{
    ecu_app_t app;
    ecu_hal_t hal;
    unsigned code = 0u;
    const uint32_t per = pid_of("task.period_us");
    (void)state;
    fw_start_run(&app, &hal);
    fw_can_attach(&hal);
    connect(&app);
    set_mta(&app, CAL + 4u * per);
    assert_int_equal(download32(&app, 2000u, &code), 0xFE); /* the period, in RUN: refused as ParamRequest is */
    assert_int_equal(code, 0x33);
    assert_int_equal(app.params.task.period_us, 1000u);
    assert_int_equal(fw_mode(&app), ECU_MODE_RUN);
}

static void test_xcp_frames_should_leave_the_protocol_and_other_nodes_alone(void **state)
{
    ecu_app_t app;
    ecu_hal_t hal;
    ecu_proto_diag_t p0, p1;
    ecu_can_frame_t f;
    uint32_t verdict = 99u;
    const unsigned sent0 = fw_can_sent(0x2C2u, NULL);
    (void)state;
    start_idle(&app, &hal);
    assert_int_equal(ecu_app_get_proto_diag(&app, &p0), ECU_OK);
    connect(&app);
    /* node 2's command: not this slave's, ignored as any foreign frame */
    memset(&f, 0, sizeof f);
    f.id = 0x2A2u;
    f.len = 2;
    f.data[0] = 0xFF;
    assert_int_equal(ecu_app_can_rx(&app, &f, &verdict), ECU_OK);
    assert_int_equal(verdict, ECU_PROTO_FOREIGN);
    assert_int_equal(fw_can_sent(0x2C2u, NULL), sent0);
    /* an extended identifier with the same number is not the slave's either */
    f.id = CMD_ID;
    f.ext = 1;
    assert_int_equal(ecu_app_can_rx(&app, &f, &verdict), ECU_OK);
    assert_int_equal(ecu_app_get_proto_diag(&app, &p1), ECU_OK);
    assert_int_equal(p1.rx[ECU_PROTO_ACCEPTED], p0.rx[ECU_PROTO_ACCEPTED]);
    assert_int_equal(p1.rx[ECU_PROTO_FOREIGN], p0.rx[ECU_PROTO_FOREIGN] + 2u); /* the CONNECT is not counted */
    /* the slave's identifiers */
    {
        uint32_t c = 0u, r = 0u;
        assert_int_equal(ecu_xcp_can_ids(31u, &c, &r), ECU_OK);
        assert_int_equal(c, 0x2BFu);
        assert_int_equal(r, 0x2DFu);
        assert_int_equal(ecu_xcp_can_ids(0u, &c, &r), ECU_ERR_ARG);
        assert_int_equal(ecu_xcp_can_ids(32u, &c, &r), ECU_ERR_ARG);
        assert_int_equal(ecu_xcp_can_ids(1u, NULL, &r), ECU_ERR_NULL);
    }
}

static void test_without_a_master_no_xcp_frame_should_go_out(void **state)
{
    ecu_app_t app;
    ecu_hal_t hal;
    (void)state;
    fw_start_run(&app, &hal);
    fw_can_attach(&hal);
    fw_run(&app, 200);
    assert_int_equal(fw_can_sent(RES_ID, NULL), 0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_a_disconnected_slave_should_answer_connect_only),
        cmocka_unit_test(test_session_commands_should_answer_the_standard_layouts),
        cmocka_unit_test(test_other_commands_should_get_the_standard_error_codes),
        cmocka_unit_test(test_calibration_objects_should_read_as_the_parameters),
        cmocka_unit_test(test_reads_outside_the_objects_should_be_denied),
        cmocka_unit_test(test_measurements_should_be_the_signals_of_the_last_tick),
        cmocka_unit_test(test_a_download_should_write_one_parameter_through_its_validation),
        cmocka_unit_test(test_a_download_outside_the_calibration_objects_should_change_nothing),
        cmocka_unit_test(test_calibration_switched_off_should_write_protect_every_parameter),
        cmocka_unit_test(test_a_download_the_mode_refuses_should_be_temporarily_not_accessible),
        cmocka_unit_test(test_xcp_frames_should_leave_the_protocol_and_other_nodes_alone),
        cmocka_unit_test(test_without_a_master_no_xcp_frame_should_go_out),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
