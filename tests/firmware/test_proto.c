/*
 * The CAN protocol layer (firmware/app/ecu_proto.c) with the HAL mocked:
 * E2E checks and every rejection reason, the actions of each master
 * message, parameter requests with their answers, the master timeout, the
 * telemetry schedule and scaling, and the binary32 conversions of the fixed
 * build against the compiler's own conversion.
 *
 * Frames are built with the codec generated from the DBC; the Python tests
 * (tests/python/test_can_*.py, test_ecu_e2e.py) cross-check the same frames
 * against cantools and an independent CRC.
 */
#include <math.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include <setjmp.h>
#include <cmocka.h>

#include "assg_can.h"
#include "ecu_e2e.h"
#include "ecu_proto.h"
#include "fw_mock.h"

#define NODE 1u

/* ---- frame builders ------------------------------------------------------------ */
static ecu_can_frame_t seal(uint32_t id, const uint8_t *buf, uint8_t len)
{
    ecu_can_frame_t f;
    memset(&f, 0, sizeof f);
    f.id = id;
    f.len = len;
    memcpy(f.data, buf, len);
    f.data[0] = ecu_e2e_crc(f.id, f.data, len);
    return f;
}

static ecu_can_frame_t cmd(uint8_t counter, uint8_t request, uint8_t controller)
{
    struct assg_can_command_t m;
    uint8_t buf[8];
    memset(&m, 0, sizeof m);
    m.counter = counter;
    m.request = request;
    m.controller = controller;
    assert_int_equal(assg_can_command_pack(buf, &m, sizeof buf), 4);
    return seal(ASSG_CAN_COMMAND_FRAME_ID, buf, 4);
}

static ecu_can_frame_t preq(uint8_t counter, uint8_t op, uint8_t kind, uint16_t id, uint32_t raw)
{
    struct assg_can_param_request_t m;
    uint8_t buf[8];
    memset(&m, 0, sizeof m);
    m.counter = counter;
    m.op = op;
    m.kind = kind;
    m.param_id = id;
    m.value_u32 = raw;
    memcpy(&m.value_real, &raw, sizeof raw);
    assert_int_equal(assg_can_param_request_pack(buf, &m, sizeof buf), 8);
    return seal(ASSG_CAN_PARAM_REQUEST_FRAME_ID, buf, 8);
}

static ecu_can_frame_t refr(uint8_t counter, uint8_t shape, int has_level, double level_mm)
{
    struct assg_can_reference_t m;
    uint8_t buf[8];
    memset(&m, 0, sizeof m);
    m.counter = counter;
    m.shape = shape;
    m.has_level = (uint8_t)has_level;
    m.level = (int32_t)llround(level_mm * 1e4);
    assert_int_equal(assg_can_reference_pack(buf, &m, sizeof buf), 8);
    return seal(ASSG_CAN_REFERENCE_FRAME_ID, buf, 8);
}

static ecu_can_frame_t setp(uint8_t counter, double mm)
{
    struct assg_can_setpoint_t m;
    uint8_t buf[8];
    memset(&m, 0, sizeof m);
    m.counter = counter;
    m.position = (int32_t)llround(mm * 1e4);
    assert_int_equal(assg_can_setpoint_pack(buf, &m, sizeof buf), 6);
    return seal(ASSG_CAN_SETPOINT_FRAME_ID, buf, 6);
}

#define assert_near(a, b, tol) assert_true(fabs((double)(a) - (double)(b)) <= (double)(tol))

static uint32_t rx(ecu_app_t *app, ecu_can_frame_t f)
{
    uint32_t v = 99u;
    assert_int_equal(ecu_app_can_rx(app, &f, &v), ECU_OK);
    return v;
}

static ecu_proto_diag_t pdiag(const ecu_app_t *app)
{
    ecu_proto_diag_t d;
    assert_int_equal(ecu_app_get_proto_diag(app, &d), ECU_OK);
    return d;
}

static uint32_t f32(float x)
{
    uint32_t b;
    memcpy(&b, &x, sizeof b);
    return b;
}

/* an application in IDLE with the CAN pair attached */
static void start_idle(ecu_app_t *app, ecu_hal_t *hal)
{
    fw_start(app, hal);
    fw_can_attach(hal);
    fw_run_until(app, ECU_MODE_IDLE, 10);
}

/* ---- E2E primitives -------------------------------------------------------------- */
static void test_crc8_should_give_the_profile_1_check_value(void **state)
{
    (void)state;
    assert_int_equal(ecu_crc8(0x00u, (const uint8_t *)"123456789", 9u), 0x37);
    assert_int_equal(ecu_crc8(0x00u, (const uint8_t *)"", 0u), 0x00);
    {
        /* E2E Profile 1 vector (tests/reference/README.md): data id 0x0123, eight zero
         * bytes, the counter in byte 1 */
        static const uint8_t want[3] = { 0xCCu, 0x91u, 0x76u };
        uint8_t c;
        for (c = 0u; c < 3u; c++) {
            uint8_t d[8] = { 0 };
            d[1] = c;
            assert_int_equal(ecu_e2e_crc(0x0123u, d, 8u), want[c]);
        }
    }
}

static void test_counter_receiver_should_accept_steps_1_to_3_and_resync_on_a_candidate(void **state)
{
    ecu_e2e_rx_t s;
    uint32_t v;
    uint8_t c;
    (void)state;
    assert_int_equal(ecu_e2e_rx_reset(&s), ECU_OK);
    assert_int_equal(ecu_e2e_rx_check(&s, 9u, &v), ECU_OK);
    assert_int_equal(v, ECU_E2E_OK); /* the first frame */
    (void)ecu_e2e_rx_accept(&s, 9u);
    for (c = 0u; c < 15u; c++) {
        const uint32_t delta = (c + 15u - 9u) % 15u;
        (void)ecu_e2e_rx_check(&s, c, &v);
        if (delta == 0u) {
            assert_int_equal(v, ECU_E2E_REPEATED);
        } else if (delta <= 3u) {
            assert_int_equal(v, ECU_E2E_OK);
        } else {
            assert_int_equal(v, ECU_E2E_STALE);
        }
    }
    (void)ecu_e2e_rx_check(&s, 15u, &v);
    assert_int_equal(v, ECU_E2E_INVALID);
    /* wrap 14 -> 0 is a step of 1 */
    (void)ecu_e2e_rx_accept(&s, 14u);
    (void)ecu_e2e_rx_check(&s, 0u, &v);
    assert_int_equal(v, ECU_E2E_OK);
    /* a stale 5 becomes the candidate; 6 is then accepted, 7 without the candidate is not */
    (void)ecu_e2e_rx_check(&s, 5u, &v);
    assert_int_equal(v, ECU_E2E_STALE);
    (void)ecu_e2e_rx_reject(&s, 5u);
    (void)ecu_e2e_rx_check(&s, 6u, &v);
    assert_int_equal(v, ECU_E2E_OK);
    (void)ecu_e2e_rx_check(&s, 7u, &v);
    assert_int_equal(v, ECU_E2E_STALE);
}

/* ---- commands ------------------------------------------------------------------------ */
static void test_a_valid_enable_should_start_run_and_count_as_accepted(void **state)
{
    ecu_app_t app;
    ecu_hal_t hal;
    (void)state;
    start_idle(&app, &hal);
    fw_can_push((ecu_can_frame_t[]){ cmd(0u, ASSG_CAN_COMMAND_REQUEST_ENABLE_CHOICE, 15u) });
    fw_run(&app, 1);
    assert_int_equal(fw_mode(&app), ECU_MODE_RUN);
    assert_int_equal(pdiag(&app).rx[ECU_PROTO_ACCEPTED], 1u);
    fw_can_push((ecu_can_frame_t[]){ cmd(1u, ASSG_CAN_COMMAND_REQUEST_DISABLE_CHOICE, 15u) });
    fw_run(&app, 1);
    assert_int_equal(fw_mode(&app), ECU_MODE_IDLE);
}

/* Each bad frame is rejected for its reason and changes nothing. */
static void test_bad_frames_should_be_rejected_by_reason_and_change_nothing(void **state)
{
    ecu_app_t app;
    ecu_hal_t hal;
    ecu_can_frame_t f;
    ecu_proto_diag_t d;
    (void)state;
    start_idle(&app, &hal);
    assert_int_equal(rx(&app, cmd(3u, ASSG_CAN_COMMAND_REQUEST_NONE_CHOICE, 15u)), ECU_PROTO_ACCEPTED);

    f = cmd(4u, ASSG_CAN_COMMAND_REQUEST_ENABLE_CHOICE, 15u);
    f.len = 8u; /* wrong DLC */
    assert_int_equal(rx(&app, f), ECU_PROTO_REJ_LENGTH);
    f = cmd(4u, ASSG_CAN_COMMAND_REQUEST_ENABLE_CHOICE, 15u);
    f.data[0] ^= 0x01u; /* wrong CRC */
    assert_int_equal(rx(&app, f), ECU_PROTO_REJ_CRC);
    f = cmd(4u, ASSG_CAN_COMMAND_REQUEST_ENABLE_CHOICE, 15u);
    f.data[2] ^= 0x01u; /* a flipped payload bit: the CRC catches it */
    assert_int_equal(rx(&app, f), ECU_PROTO_REJ_CRC);
    assert_int_equal(rx(&app, cmd(3u, ASSG_CAN_COMMAND_REQUEST_ENABLE_CHOICE, 15u)), ECU_PROTO_REJ_COUNTER);
    assert_int_equal(rx(&app, cmd(15u, ASSG_CAN_COMMAND_REQUEST_ENABLE_CHOICE, 15u)), ECU_PROTO_REJ_COUNTER);
    assert_int_equal(rx(&app, cmd(10u, ASSG_CAN_COMMAND_REQUEST_ENABLE_CHOICE, 15u)), ECU_PROTO_REJ_COUNTER);
    /* 10 was stale and is now the candidate: only 11 resynchronises; take 4 instead,
       in sequence with the last accepted 3 */
    assert_int_equal(rx(&app, cmd(4u, 7u, 15u)), ECU_PROTO_REJ_RANGE);          /* request 7 */
    assert_int_equal(rx(&app, cmd(4u, ASSG_CAN_COMMAND_REQUEST_ENABLE_CHOICE, 9u)), ECU_PROTO_REJ_RANGE);
    assert_int_equal(rx(&app, cmd(4u, ASSG_CAN_COMMAND_REQUEST_RESET_CHOICE, 15u)), ECU_PROTO_REJ_STATE);
    f = cmd(4u, ASSG_CAN_COMMAND_REQUEST_ENABLE_CHOICE, 15u);
    f.rtr = 1u;
    assert_int_equal(rx(&app, f), ECU_PROTO_REJ_FORMAT);
    f = cmd(4u, ASSG_CAN_COMMAND_REQUEST_ENABLE_CHOICE, 15u);
    f.id += 1u; /* node 2's command */
    assert_int_equal(rx(&app, f), ECU_PROTO_FOREIGN);
    f.id = 0x12345u;
    f.ext = 1u;
    assert_int_equal(rx(&app, f), ECU_PROTO_FOREIGN);
    f = (ecu_can_frame_t){ .id = ASSG_CAN_COMMAND_FRAME_ID, .len = 9u };
    assert_int_equal(rx(&app, f), ECU_PROTO_REJ_LENGTH);

    fw_run(&app, 3);
    assert_int_equal(fw_mode(&app), ECU_MODE_IDLE);
    d = pdiag(&app);
    assert_int_equal(d.rx[ECU_PROTO_ACCEPTED], 1u);
    assert_int_equal(d.rx[ECU_PROTO_REJ_LENGTH], 2u);
    assert_int_equal(d.rx[ECU_PROTO_REJ_CRC], 2u);
    assert_int_equal(d.rx[ECU_PROTO_REJ_COUNTER], 3u);
    assert_int_equal(d.rx[ECU_PROTO_REJ_RANGE], 2u);
    assert_int_equal(d.rx[ECU_PROTO_REJ_STATE], 1u);
    assert_int_equal(d.rx[ECU_PROTO_REJ_FORMAT], 1u);
    assert_int_equal(d.rx[ECU_PROTO_FOREIGN], 2u);
    /* the sequence still continues from 3 */
    assert_int_equal(rx(&app, cmd(4u, ASSG_CAN_COMMAND_REQUEST_ENABLE_CHOICE, 15u)), ECU_PROTO_ACCEPTED);
    fw_run(&app, 1);
    assert_int_equal(fw_mode(&app), ECU_MODE_RUN);
}

static void test_a_restarted_master_should_lose_at_most_one_frame(void **state)
{
    ecu_app_t app;
    ecu_hal_t hal;
    (void)state;
    start_idle(&app, &hal);
    assert_int_equal(rx(&app, cmd(7u, 0u, 15u)), ECU_PROTO_ACCEPTED);
    /* a new master session starts at 0 without waiting: 0 is stale, 1 resynchronises */
    assert_int_equal(rx(&app, cmd(0u, 0u, 15u)), ECU_PROTO_REJ_COUNTER);
    assert_int_equal(rx(&app, cmd(1u, 0u, 15u)), ECU_PROTO_ACCEPTED);
    /* after the resynchronisation time of silence any counter starts a new sequence */
    fw_run(&app, 600);
    assert_int_equal(rx(&app, cmd(1u, 0u, 15u)), ECU_PROTO_ACCEPTED);
    assert_true(pdiag(&app).resyncs >= 1u);
}

static void test_the_controller_field_should_select_the_controller(void **state)
{
    ecu_app_t app;
    ecu_hal_t hal;
    ecu_app_status_t st;
    (void)state;
    start_idle(&app, &hal);
    assert_int_equal(rx(&app, cmd(0u, 0u, ASSG_CAN_COMMAND_CONTROLLER_SMCPID_CHOICE)), ECU_PROTO_ACCEPTED);
    fw_run(&app, 1);
    assert_int_equal(ecu_app_get_status(&app, &st), ECU_OK);
    assert_int_equal(st.controller, ECU_CTL_SMCPID);
}

/* ---- master supervision ------------------------------------------------------------------ */
static void test_a_silent_master_in_run_should_fault_after_the_timeout(void **state)
{
    ecu_app_t app;
    ecu_hal_t hal;
    unsigned i;
    (void)state;
    start_idle(&app, &hal);
    fw_can_push((ecu_can_frame_t[]){ cmd(0u, ASSG_CAN_COMMAND_REQUEST_ENABLE_CHOICE, 15u) });
    fw_run(&app, 1);
    assert_int_equal(fw_mode(&app), ECU_MODE_RUN);
    /* keep-alives every 100 ms hold RUN for 2 s */
    for (i = 0; i < 20; i++) {
        fw_can_push((ecu_can_frame_t[]){ cmd((uint8_t)((i + 1u) % 15u), 0u, 15u) });
        fw_run(&app, 100);
        assert_int_equal(fw_mode(&app), ECU_MODE_RUN);
    }
    /* then silence: the last keep-alive arrived 100 ticks ago; FAULT on the
       500th tick after it (500 ms), not before */
    fw_run(&app, 399);
    assert_int_equal(fw_mode(&app), ECU_MODE_RUN);
    fw_run(&app, 1);
    assert_int_equal(fw_mode(&app), ECU_MODE_FAULT);
    assert_int_equal(fw_fault(&app), ECU_FAULT_MASTER_TIMEOUT);
    assert_int_equal(pdiag(&app).master_timeouts, 1u);
    fw_run(&app, 20); /* the quick stop: the command is 0 */
    assert_true(fabs(fw_d(fw_m.u)) < 1e-9);
    /* FAULT is latched: Enable is refused, Reset is the way out */
    assert_int_equal(rx(&app, cmd(0u, ASSG_CAN_COMMAND_REQUEST_ENABLE_CHOICE, 15u)), ECU_PROTO_REJ_STATE);
    assert_int_equal(rx(&app, cmd(1u, ASSG_CAN_COMMAND_REQUEST_RESET_CHOICE, 15u)), ECU_PROTO_ACCEPTED);
    fw_run(&app, 1);
    assert_int_equal(fw_mode(&app), ECU_MODE_INIT);
}

static void test_a_zero_timeout_should_never_fault(void **state)
{
    ecu_app_t app;
    ecu_hal_t hal;
    (void)state;
    start_idle(&app, &hal);
    assert_int_equal(fw_set_u32(&app, "can.master_timeout_ms", 0u), ECU_OK);
    fw_can_push((ecu_can_frame_t[]){ cmd(0u, ASSG_CAN_COMMAND_REQUEST_ENABLE_CHOICE, 15u) });
    fw_run(&app, 3000);
    assert_int_equal(fw_mode(&app), ECU_MODE_RUN);
}

/* ---- reference and set-points -------------------------------------------------------------- */
static void test_reference_and_setpoint_frames_should_drive_the_reference(void **state)
{
    ecu_app_t app;
    ecu_hal_t hal;
    ecu_app_status_t st;
    (void)state;
    start_idle(&app, &hal);
    assert_int_equal(rx(&app, refr(0u, ASSG_CAN_REFERENCE_SHAPE_STREAM_CHOICE, 0, 0.0)), ECU_PROTO_ACCEPTED);
    assert_int_equal(rx(&app, setp(1u, 262.5)), ECU_PROTO_REJ_STATE); /* not streaming yet: refused */
    assert_int_equal(rx(&app, cmd(2u, ASSG_CAN_COMMAND_REQUEST_ENABLE_CHOICE, 15u)), ECU_PROTO_ACCEPTED);
    fw_run(&app, 1);
    assert_int_equal(ecu_app_get_status(&app, &st), ECU_OK);
    assert_int_equal(st.ref_mode, ECU_REF_STREAM);
    fw_can_push((ecu_can_frame_t[]){ setp(3u, 262.5) });
    fw_run(&app, 300); /* the limiter takes the reference there: a 12.5 mm catch-up at the default
                        * ref.a_max_mm_s2 takes 2 sqrt(12.5 / (15/16 2000)) s = 0.16 s */
    assert_int_equal(ecu_app_get_status(&app, &st), ECU_OK);
    assert_near(fw_d(st.r_mm), 262.5, 1e-3);
    /* out of the sensor range, a shape that does not exist */
    assert_int_equal(rx(&app, setp(4u, 900.0)), ECU_PROTO_REJ_RANGE);
    assert_int_equal(rx(&app, refr(4u, 9u, 0, 0.0)), ECU_PROTO_REJ_RANGE);
    assert_int_equal(rx(&app, refr(4u, ASSG_CAN_REFERENCE_SHAPE_STEP_CHOICE, 1, -50.0)), ECU_PROTO_REJ_RANGE);
    /* inside the sensor window (mon.pos_*: -10 ... 510 mm) but beyond the 0 ... 500 mm stroke */
    assert_int_equal(rx(&app, refr(4u, ASSG_CAN_REFERENCE_SHAPE_STEP_CHOICE, 1, 505.0)), ECU_PROTO_REJ_RANGE);
    assert_int_equal(rx(&app, setp(4u, -5.0)), ECU_PROTO_REJ_RANGE);
    assert_int_equal(rx(&app, refr(4u, ASSG_CAN_REFERENCE_SHAPE_HOLD_CHOICE, 1, 240.0)), ECU_PROTO_ACCEPTED);
    fw_run(&app, 400); /* 22.5 mm at the default limits: 2 sqrt(22.5 / (15/16 2000)) s = 0.22 s */
    assert_int_equal(ecu_app_get_status(&app, &st), ECU_OK);
    assert_int_equal(st.ref_mode, ECU_REF_HOLD);
    assert_near(fw_d(st.r_mm), 240.0, 1e-3);
}

/* ---- parameters ----------------------------------------------------------------------------- */
static struct assg_can_param_response_t last_response(void)
{
    ecu_can_frame_t f;
    struct assg_can_param_response_t r;
    assert_true(fw_can_sent(ASSG_CAN_PARAM_RESPONSE_FRAME_ID, &f) > 0u);
    assert_int_equal(f.len, 8);
    assert_int_equal(assg_can_param_response_unpack(&r, f.data, f.len), 0);
    return r;
}

static void test_parameter_requests_should_be_answered_and_validated(void **state)
{
    ecu_app_t app;
    ecu_hal_t hal;
    struct assg_can_param_response_t r;
    uint32_t kp_id, per_id, bits;
    (void)state;
    start_idle(&app, &hal);
    assert_int_equal(ecu_param_find("assg.pid.kp", &kp_id), ECU_OK);
    assert_int_equal(kp_id, ASSG_CAN_PARAM_REQUEST_PARAM_ID_ASSG_PID_KP_CHOICE);
    assert_int_equal(ecu_param_find("pid.pid.kp", &kp_id), ECU_OK); /* no cross-checks on this page */
    assert_int_equal(ecu_param_find("task.period_us", &per_id), ECU_OK);
    assert_int_equal(ECU_PID_TASK_CONTROLLER, ASSG_CAN_PARAM_REQUEST_PARAM_ID_TASK_CONTROLLER_CHOICE);
    assert_int_equal(ECU_PID_CAN_NODE_ID, ASSG_CAN_PARAM_REQUEST_PARAM_ID_CAN_NODE_ID_CHOICE);

    /* read: the answer carries the kind and the value */
    assert_int_equal(rx(&app, preq(0u, 0u, 1u, (uint16_t)kp_id, 0u)), ECU_PROTO_ACCEPTED);
    r = last_response();
    assert_int_equal(r.result, ASSG_CAN_PARAM_RESPONSE_RESULT_OK_CHOICE);
    assert_int_equal(r.kind, ASSG_CAN_PARAM_RESPONSE_KIND_REAL_CHOICE);
    assert_int_equal(r.counter, 0);
    assert_int_equal(r.param_id, kp_id);
    assert_near((double)r.value_real, fw_get_real(&app, "pid.pid.kp"), 1e-4);

    /* write 12.5 */
    assert_int_equal(rx(&app, preq(1u, 1u, 0u, (uint16_t)kp_id, f32(12.5f))), ECU_PROTO_ACCEPTED);
    r = last_response();
    assert_int_equal(r.result, ASSG_CAN_PARAM_RESPONSE_RESULT_OK_CHOICE);
    assert_near((double)r.value_real, 12.5, 1e-9);
    assert_near(fw_get_real(&app, "pid.pid.kp"), 12.5, 1e-9);

    /* out of range, NaN, the wrong kind, an unknown id: answered, nothing changes */
    assert_int_equal(rx(&app, preq(2u, 1u, 0u, (uint16_t)kp_id, f32(-1.0f))), ECU_PROTO_REJ_RANGE);
    r = last_response();
    assert_int_equal(r.result, ASSG_CAN_PARAM_RESPONSE_RESULT_RANGE_CHOICE);
    assert_near((double)r.value_real, 12.5, 1e-9);
    assert_int_equal(rx(&app, preq(2u, 1u, 0u, (uint16_t)kp_id, 0x7FC00000u)), ECU_PROTO_REJ_RANGE);
    assert_int_equal(last_response().result, ASSG_CAN_PARAM_RESPONSE_RESULT_RANGE_CHOICE);
    assert_int_equal(rx(&app, preq(2u, 1u, 1u, (uint16_t)kp_id, 12u)), ECU_PROTO_REJ_RANGE);
    assert_int_equal(last_response().result, ASSG_CAN_PARAM_RESPONSE_RESULT_KIND_CHOICE);
    assert_int_equal(rx(&app, preq(2u, 0u, 0u, 4000u, 0u)), ECU_PROTO_REJ_RANGE);
    assert_int_equal(last_response().result, ASSG_CAN_PARAM_RESPONSE_RESULT_UNKNOWN_ID_CHOICE);
    assert_near(fw_get_real(&app, "pid.pid.kp"), 12.5, 1e-9);

    /* an integer parameter; the period may not change in RUN */
    assert_int_equal(ecu_param_find("mon.stuck_ms", &bits), ECU_OK);
    assert_int_equal(rx(&app, preq(2u, 1u, 1u, (uint16_t)bits, 250u)), ECU_PROTO_ACCEPTED);
    assert_int_equal(last_response().value_u32, 250u);
    assert_int_equal(rx(&app, preq(3u, 1u, 1u, (uint16_t)per_id, 1000u)), ECU_PROTO_ACCEPTED);
    assert_int_equal(rx(&app, cmd(4u, ASSG_CAN_COMMAND_REQUEST_ENABLE_CHOICE, 15u)), ECU_PROTO_ACCEPTED);
    fw_run(&app, 1);
    assert_int_equal(fw_mode(&app), ECU_MODE_RUN);
    assert_int_equal(rx(&app, preq(5u, 1u, 1u, (uint16_t)per_id, 500u)), ECU_PROTO_REJ_STATE);
    r = last_response();
    assert_int_equal(r.result, ASSG_CAN_PARAM_RESPONSE_RESULT_STATE_CHOICE);
    assert_int_equal(r.value_u32, 1000u);
    /* a frame that fails the E2E check gets no answer */
    {
        const unsigned n = fw_can_sent(ASSG_CAN_PARAM_RESPONSE_FRAME_ID, NULL);
        ecu_can_frame_t f = preq(5u, 0u, 0u, (uint16_t)kp_id, 0u);
        f.data[0] ^= 0xFFu;
        assert_int_equal(rx(&app, f), ECU_PROTO_REJ_CRC);
        assert_int_equal(fw_can_sent(ASSG_CAN_PARAM_RESPONSE_FRAME_ID, NULL), n);
    }
}

static void test_an_adaptation_rate_should_round_trip_through_binary32(void **state)
{
    ecu_app_t app;
    ecu_hal_t hal;
    uint32_t id;
    ecu_pval_t v;
    (void)state;
    start_idle(&app, &hal);
    assert_int_equal(ecu_param_find("assg.adapt.eta_p", &id), ECU_OK);
    assert_int_equal(rx(&app, preq(0u, 1u, 0u, (uint16_t)id, f32(3.0e-6f))), ECU_PROTO_ACCEPTED);
    assert_int_equal(last_response().result, ASSG_CAN_PARAM_RESPONSE_RESULT_OK_CHOICE);
    assert_int_equal(ecu_app_param_read(&app, id, &v), ECU_OK);
    assert_near(assg_c_to_double(v.c), 3.0e-6, ASSG_FIXED ? ASSG_COEF_LSB : 1e-12);
}

/* ---- telemetry -------------------------------------------------------------------------------- */
static void test_telemetry_should_follow_the_default_periods(void **state)
{
    ecu_app_t app;
    ecu_hal_t hal;
    ecu_can_frame_t f;
    struct assg_can_heartbeat_t hb;
    (void)state;
    fw_start(&app, &hal);
    fw_can_attach(&hal);
    fw_run(&app, 1);
    assert_int_equal(fw_m.n_tx, 1u); /* boot-up first */
    assert_int_equal(fw_m.tx[0].id, ASSG_CAN_HEARTBEAT_FRAME_ID);
    assert_int_equal(fw_m.tx[0].data[0], 0x00);
    fw_m.n_tx = 0u;
    fw_run(&app, 1000);
    assert_int_equal(fw_can_sent(ASSG_CAN_TELEMETRY_FAST_FRAME_ID, NULL), 100u);
    assert_int_equal(fw_can_sent(ASSG_CAN_CONTROL_GAINS_FRAME_ID, NULL), 100u);
    assert_int_equal(fw_can_sent(ASSG_CAN_PRESSURES_FRAME_ID, NULL), 100u);
    assert_int_equal(fw_can_sent(ASSG_CAN_STATUS_FRAME_ID, NULL), 10u);
    assert_int_equal(fw_can_sent(ASSG_CAN_DIAGNOSTICS_FRAME_ID, NULL), 10u); /* pages 0..9 */
    assert_int_equal(fw_can_sent(ASSG_CAN_HEARTBEAT_FRAME_ID, &f), 1u);
    assert_int_equal(assg_can_heartbeat_unpack(&hb, f.data, f.len), 0);
    assert_int_equal(hb.state, 0x7F); /* IDLE: pre-operational */
    assert_int_equal(pdiag(&app).tx_frames, 1u + fw_m.n_tx);
}

/* the last Diagnostics page `page` sent */
static struct assg_can_diagnostics_t last_diag_page(uint8_t page)
{
    struct assg_can_diagnostics_t d;
    unsigned i;
    memset(&d, 0, sizeof d);
    d.page = 0xFFu;
    for (i = (fw_m.n_tx > FW_CAN_TX) ? fw_m.n_tx - FW_CAN_TX : 0u; i < fw_m.n_tx; i++) {
        const ecu_can_frame_t *f = &fw_m.tx[i % FW_CAN_TX];
        struct assg_can_diagnostics_t x;
        if (f->id == ASSG_CAN_DIAGNOSTICS_FRAME_ID && assg_can_diagnostics_unpack(&x, f->data, f->len) == 0 &&
            x.page == page) {
            d = x;
        }
    }
    return d;
}

static struct assg_can_diagnostics_t last_diag_page4(void)
{
    return last_diag_page(4u);
}

static void test_diagnostics_page_4_should_report_the_link_statistics(void **state)
{
    ecu_app_t app;
    ecu_hal_t hal;
    struct assg_can_diagnostics_t d;
    (void)state;
    fw_start(&app, &hal);
    fw_can_attach(&hal);
    fw_m.can_stats.rx_dropped = 518u;      /* frames the kernel dropped before the ECU read them */
    fw_m.can_stats.rx_errors = 70000u;     /* saturates at 16 bits on the bus */
    fw_m.can_stats.have = ECU_CAN_STATS_RX_DROPPED;
    fw_run(&app, 1000);
    d = last_diag_page4();
    assert_int_equal(d.page, 4u);
    assert_int_equal(d.rx_dropped, 518u);
    assert_int_equal(d.rx_errors, 65535u);
    assert_int_equal(d.link_state, 3u); /* no controller state measured */
    assert_int_equal(fw_m.can_stats_calls, 1u); /* once per Diagnostics period, not per tick */
    assert_int_equal(pdiag(&app).link.rx_dropped, 518u);
    /* a controller that is error-passive, then bus-off */
    fw_m.can_stats.have |= ECU_CAN_STATS_ERR_STATE;
    fw_m.can_stats.error_passive = 1u;
    fw_m.can_stats.rx_dropped = 0xFFFFFFFFu;
    fw_run(&app, 1000);
    d = last_diag_page4();
    assert_int_equal(d.link_state, 1u);
    assert_int_equal(d.rx_dropped, 0xFFFFFFFFu);
    fw_m.can_stats.bus_off = 1u;
    fw_run(&app, 1000);
    assert_int_equal(last_diag_page4().link_state, 2u);
    /* a failing can_stats keeps the last values */
    fw_m.can_stats_status = ECU_HAL_ERR;
    fw_m.can_stats.rx_dropped = 1u;
    fw_run(&app, 1000);
    assert_int_equal(last_diag_page4().rx_dropped, 0xFFFFFFFFu);
    assert_int_equal(pdiag(&app).link_reads, 3u);
}

static void test_diagnostics_page_4_without_can_stats_should_say_not_measured(void **state)
{
    ecu_app_t app;
    ecu_hal_t hal;
    struct assg_can_diagnostics_t d;
    (void)state;
    fw_start(&app, &hal);
    fw_can_attach(&hal);
    hal.can_stats = NULL;
    fw_run(&app, 1000);
    d = last_diag_page4();
    assert_int_equal(d.page, 4u);
    assert_int_equal(d.rx_dropped, 0u);
    assert_int_equal(d.link_state, 3u);
    assert_int_equal(fw_m.can_stats_calls, 0u);
}

static void test_diagnostics_page_5_should_report_error_counters_bus_offs_tx_drops_and_clock(void **state)
{
    ecu_app_t app;
    ecu_hal_t hal;
    struct assg_can_diagnostics_t d;
    (void)state;
    fw_start(&app, &hal);
    fw_can_attach(&hal);
    fw_clock_attach(&hal);
    fw_m.can_stats.tec = 130u;
    fw_m.can_stats.rec = 7u;
    fw_m.can_stats.bus_off_count = 70000u; /* saturates at 16 bits on the bus */
    fw_m.can_stats.tx_dropped = 12u;
    fw_m.can_stats.have = ECU_CAN_STATS_ERR_STATE | ECU_CAN_STATS_ERR_COUNT;
    fw_m.clock.source = ECU_CLOCK_FALLBACK_SLOW;
    fw_m.clock.fail = ECU_CLOCK_FAIL_OSC | ECU_CLOCK_FAIL_PLL;
    fw_m.clock.sysclk_hz = 16000000u;
    fw_run(&app, 1000);
    d = last_diag_page(5u);
    assert_int_equal(d.page, 5u);
    assert_int_equal(d.tec, 130u);
    assert_int_equal(d.rec, 7u);
    assert_int_equal(d.err_counts_valid, 1u);
    assert_int_equal(d.bus_offs, 65535u);
    assert_int_equal(d.tx_dropped, 12u);
    assert_int_equal(d.clock_source, 2u);
    assert_int_equal(d.clock_fail, 3u);
    /* the nominal clock; a failing clock_state keeps the last values */
    fw_m.clock.source = ECU_CLOCK_NOMINAL;
    fw_m.clock.fail = 0u;
    fw_run(&app, 1000);
    assert_int_equal(last_diag_page(5u).clock_source, 0u);
    fw_m.clock_status = ECU_HAL_ERR;
    fw_m.clock.source = ECU_CLOCK_FALLBACK_FULL;
    fw_run(&app, 1000);
    assert_int_equal(last_diag_page(5u).clock_source, 0u);
    /* a driver without error counters: Tec/Rec 0 and flagged as not measured, bus-offs 0 without a state */
    fw_m.can_stats.have = 0u;
    fw_run(&app, 1000);
    d = last_diag_page(5u);
    assert_int_equal(d.err_counts_valid, 0u);
    assert_int_equal(d.tec, 0u);
    assert_int_equal(d.rec, 0u);
    assert_int_equal(d.bus_offs, 0u);
    assert_int_equal(d.tx_dropped, 12u);
}

static void test_diagnostics_page_5_without_hooks_should_say_not_measured(void **state)
{
    ecu_app_t app;
    ecu_hal_t hal;
    struct assg_can_diagnostics_t d;
    (void)state;
    fw_start(&app, &hal);
    fw_can_attach(&hal);
    hal.can_stats = NULL;
    fw_run(&app, 1000);
    d = last_diag_page(5u);
    assert_int_equal(d.page, 5u);
    assert_int_equal(d.err_counts_valid, 0u);
    assert_int_equal(d.clock_source, 3u); /* ECU_CLOCK_NOT_MEASURED: no clock_state */
    assert_int_equal(d.clock_fail, 0u);
}

static void test_diagnostics_page_6_should_report_the_controller_error_events(void **state)
{
    ecu_app_t app;
    ecu_hal_t hal;
    struct assg_can_diagnostics_t d;
    (void)state;
    fw_start(&app, &hal);
    fw_can_attach(&hal);
    fw_m.can_stats.tx_errors = 70000u;     /* saturates at 16 bits on the bus */
    fw_m.can_stats.bus_errors = 9u;
    fw_m.can_stats.warning_entries = 300u; /* saturates at 8 bits */
    fw_m.can_stats.passive_entries = 2u;
    fw_m.can_stats.last_error_code = 6u;   /* CRC */
    fw_m.can_stats.have = ECU_CAN_STATS_ERR_DETAIL;
    fw_run(&app, 1000);
    d = last_diag_page(6u);
    assert_int_equal(d.page, 6u);
    assert_int_equal(d.tx_errors, 65535u);
    assert_int_equal(d.bus_errors, 9u);
    assert_int_equal(d.warning_entries, 255u);
    assert_int_equal(d.passive_entries, 2u);
    assert_int_equal(d.last_error_code, 6u);
    assert_int_equal(d.err_detail_valid, 1u);
    /* a driver that does not count them: zeros, flagged as not measured; TxErrors stays */
    fw_m.can_stats.have = 0u;
    fw_run(&app, 1000);
    d = last_diag_page(6u);
    assert_int_equal(d.err_detail_valid, 0u);
    assert_int_equal(d.bus_errors, 0u);
    assert_int_equal(d.warning_entries, 0u);
    assert_int_equal(d.passive_entries, 0u);
    assert_int_equal(d.last_error_code, 0u);
    assert_int_equal(d.tx_errors, 65535u);
}

/* ---- issue 25: no uncommanded motion, no foreseeable fault, refusals with a reason ------- */

/* the reason of the last refusal on Diagnostics page 8 (after the next Diagnostics period) */
static struct assg_can_diagnostics_t page8_after(ecu_app_t *app)
{
    fw_run(app, 1000);
    return last_diag_page(8u);
}

/* A set-point sent while no Stream runs (IDLE, or RUN under another shape) is refused with
 * RejectedState and reason State; a Stream started later (at RUN, or switched to in RUN)
 * holds the measured position until a set-point of its own arrives.  On the old code the
 * IDLE set-point was stored silently and the Stream run moved the actuator to it (issue 25). */
static void test_a_stale_setpoint_should_never_move_the_actuator(void **state)
{
    ecu_app_t app;
    ecu_hal_t hal;
    ecu_app_status_t st;
    struct assg_can_diagnostics_t d;
    (void)state;
    start_idle(&app, &hal);
    /* case 1: a set-point in IDLE, then a Stream run without one */
    assert_int_equal(rx(&app, setp(0u, 450.0)), ECU_PROTO_REJ_STATE);
    assert_int_equal(pdiag(&app).rx[ECU_PROTO_REJ_STATE], 1u);
    d = page8_after(&app);
    assert_int_equal(d.reject_source, ASSG_CAN_DIAGNOSTICS_REJECT_SOURCE_SETPOINT_CHOICE);
    assert_int_equal(d.reject_reason, ECU_REJ_STATE);
    assert_int_equal(rx(&app, refr(1u, ASSG_CAN_REFERENCE_SHAPE_STREAM_CHOICE, 0, 0.0)), ECU_PROTO_ACCEPTED);
    assert_int_equal(rx(&app, cmd(2u, ASSG_CAN_COMMAND_REQUEST_ENABLE_CHOICE, 15u)), ECU_PROTO_ACCEPTED);
    fw_can_push((ecu_can_frame_t[]){ cmd(3u, 0u, 15u) });
    fw_run(&app, 400);
    assert_int_equal(ecu_app_get_status(&app, &st), ECU_OK);
    assert_int_equal(st.mode, ECU_MODE_RUN);
    assert_int_equal(st.ref_mode, ECU_REF_STREAM);
    assert_near(fw_d(st.r_mm), 250.0, 0.5); /* where the piston was: not 450 */
    /* case 2: a set-point of an earlier Stream, then Hold elsewhere, then Stream again */
    assert_int_equal(rx(&app, setp(4u, 300.0)), ECU_PROTO_ACCEPTED);
    fw_can_push((ecu_can_frame_t[]){ cmd(5u, 0u, 15u) });
    fw_run(&app, 400);
    assert_int_equal(rx(&app, refr(6u, ASSG_CAN_REFERENCE_SHAPE_HOLD_CHOICE, 1, 200.0)), ECU_PROTO_ACCEPTED);
    fw_can_push((ecu_can_frame_t[]){ cmd(7u, 0u, 15u) });
    fw_run(&app, 400);
    fw_can_push((ecu_can_frame_t[]){ cmd(8u, 0u, 15u) });
    fw_run(&app, 400); /* 100 mm at the default limits: 2 sqrt(100 / (15/16 2000)) s = 0.46 s */
    assert_int_equal(rx(&app, setp(9u, 450.0)), ECU_PROTO_REJ_STATE); /* RUN, but Hold: refused */
    assert_int_equal(rx(&app, refr(10u, ASSG_CAN_REFERENCE_SHAPE_STREAM_CHOICE, 0, 0.0)), ECU_PROTO_ACCEPTED);
    fw_can_push((ecu_can_frame_t[]){ cmd(11u, 0u, 15u) });
    fw_run(&app, 400);
    assert_int_equal(ecu_app_get_status(&app, &st), ECU_OK);
    assert_int_equal(st.ref_mode, ECU_REF_STREAM);
    assert_near(fw_d(st.r_mm), 200.0, 1e-3); /* holds: neither the old 300 nor the refused 450 */
    assert_int_equal(pdiag(&app).rx[ECU_PROTO_REJ_STATE], 2u);
}

/* issue 21: the identification chirp's parameters are checked like the sinusoid's: a band that
 * needs more than 90 % of a_max is Infeasible, a working point whose chirp leaves the window
 * Envelope; the refused write keeps the old value (on the old code these ids did not exist). */
static void test_an_identification_chirp_outside_the_limits_should_be_refused_with_the_reason(void **state)
{
    ecu_app_t app;
    ecu_hal_t hal;
    struct assg_can_param_response_t r;
    uint32_t f1_id, io_id;
    (void)state;
    start_idle(&app, &hal);
    assert_int_equal(ecu_param_find("ref.ident_f1_hz", &f1_id), ECU_OK);
    assert_int_equal(ecu_param_find("ref.ident_offset_mm", &io_id), ECU_OK);
    /* 2 mm (2 pi 10 Hz)^2 = 7896 mm/s^2 > 90 % of 2000 */
    assert_int_equal(rx(&app, preq(0u, 1u, 0u, (uint16_t)f1_id, f32(10.0f))), ECU_PROTO_REJ_RANGE);
    r = last_response();
    assert_int_equal(r.result, ASSG_CAN_PARAM_RESPONSE_RESULT_INFEASIBLE_CHOICE);
    assert_near((double)r.value_real, 4.0, 1e-6);
    /* the window ends at the stroke's 500 mm (ASSG's range 510 - 5 mm is wider): 499 + 2 mm leaves it */
    assert_int_equal(rx(&app, preq(1u, 1u, 0u, (uint16_t)io_id, f32(499.0f))), ECU_PROTO_REJ_RANGE);
    r = last_response();
    assert_int_equal(r.result, ASSG_CAN_PARAM_RESPONSE_RESULT_ENVELOPE_CHOICE);
    assert_near((double)r.value_real, 250.0, 1e-6);
    assert_int_equal(rx(&app, preq(2u, 1u, 0u, (uint16_t)io_id, f32(497.0f))), ECU_PROTO_ACCEPTED);
    assert_int_equal(last_response().result, ASSG_CAN_PARAM_RESPONSE_RESULT_OK_CHOICE);
    assert_near(fw_d(app.params.ref.ident_offset_mm), 497.0, 1e-3);
}

/* A level, a shape or a parameter write that would take the reference outside the running
 * controller's range is refused with its reason; on the old code assg.loop.y_max_mm 480 and
 * a Step to 490 were both acknowledged and the loop faulted at 480 mm (issue 25). */
static void test_a_level_outside_the_controllers_range_should_be_refused_with_the_reason(void **state)
{
    ecu_app_t app;
    ecu_hal_t hal;
    struct assg_can_param_response_t r;
    struct assg_can_diagnostics_t d;
    uint32_t ymax_id, step_id, freq_id;
    (void)state;
    start_idle(&app, &hal);
    assert_int_equal(app.params.task.controller, ECU_CTL_ASSG);
    assert_int_equal(ecu_param_find("assg.loop.y_max_mm", &ymax_id), ECU_OK);
    assert_int_equal(ecu_param_find("ref.step_mm", &step_id), ECU_OK);
    assert_int_equal(ecu_param_find("ref.sine_freq_hz", &freq_id), ECU_OK);
    assert_int_equal(rx(&app, preq(0u, 1u, 0u, (uint16_t)ymax_id, f32(480.0f))), ECU_PROTO_ACCEPTED);
    assert_int_equal(last_response().result, ASSG_CAN_PARAM_RESPONSE_RESULT_OK_CHOICE);
    /* the window is now 0 .. 475 mm (5 mm inside the controller's range) */
    assert_int_equal(rx(&app, refr(1u, ASSG_CAN_REFERENCE_SHAPE_STEP_CHOICE, 1, 490.0)), ECU_PROTO_REJ_RANGE);
    d = page8_after(&app);
    assert_int_equal(d.reject_source, ASSG_CAN_DIAGNOSTICS_REJECT_SOURCE_REFERENCE_CHOICE);
    assert_int_equal(d.reject_reason, ECU_REJ_WINDOW);
    assert_int_equal(d.window_lo, 0);
    assert_int_equal(d.window_hi, 4750);
    /* the same level as the page's Step target: Result Envelope, the old value stays */
    assert_int_equal(rx(&app, preq(2u, 1u, 0u, (uint16_t)step_id, f32(490.0f))), ECU_PROTO_REJ_RANGE);
    r = last_response();
    assert_int_equal(r.result, ASSG_CAN_PARAM_RESPONSE_RESULT_ENVELOPE_CHOICE);
    assert_near((double)r.value_real, 250.0, 1e-6);
    /* issue 28: 505 mm (beyond the stroke) says the same */
    assert_int_equal(rx(&app, preq(3u, 1u, 0u, (uint16_t)step_id, f32(505.0f))), ECU_PROTO_REJ_RANGE);
    assert_int_equal(last_response().result, ASSG_CAN_PARAM_RESPONSE_RESULT_ENVELOPE_CHOICE);
    d = page8_after(&app);
    assert_int_equal(d.reject_source, ASSG_CAN_DIAGNOSTICS_REJECT_SOURCE_PARAM_REQUEST_CHOICE);
    assert_int_equal(d.reject_param, step_id);
    /* a sinusoid faster than the limits allow: 100 mm at 1 Hz needs 3948 mm/s^2 > 90 % of 2000 */
    assert_int_equal(rx(&app, preq(4u, 1u, 0u, (uint16_t)freq_id, f32(1.0f))), ECU_PROTO_REJ_RANGE);
    assert_int_equal(last_response().result, ASSG_CAN_PARAM_RESPONSE_RESULT_INFEASIBLE_CHOICE);
    /* a range that leaves the page's shapes outside: Window */
    assert_int_equal(rx(&app, preq(5u, 1u, 0u, (uint16_t)ymax_id, f32(300.0f))), ECU_PROTO_REJ_RANGE);
    assert_int_equal(last_response().result, ASSG_CAN_PARAM_RESPONSE_RESULT_ENVELOPE_CHOICE);
    /* in RUN at 420 mm, a range that keeps the shapes (up to 350 mm) but not the piston: Position */
    assert_int_equal(rx(&app, refr(6u, ASSG_CAN_REFERENCE_SHAPE_HOLD_CHOICE, 1, 420.0)), ECU_PROTO_ACCEPTED);
    assert_int_equal(rx(&app, cmd(7u, ASSG_CAN_COMMAND_REQUEST_ENABLE_CHOICE, 15u)), ECU_PROTO_ACCEPTED);
    fw_run(&app, 400);
    fw_can_push((ecu_can_frame_t[]){ cmd(8u, 0u, 15u) });
    fw_run(&app, 400);
    assert_int_equal(fw_mode(&app), ECU_MODE_RUN);
    assert_int_equal(rx(&app, preq(9u, 1u, 0u, (uint16_t)ymax_id, f32(400.0f))), ECU_PROTO_REJ_RANGE);
    r = last_response();
    assert_int_equal(r.result, ASSG_CAN_PARAM_RESPONSE_RESULT_ENVELOPE_CHOICE);
    assert_near((double)r.value_real, 480.0, 1e-6);
    assert_near(fw_get_real(&app, "assg.loop.y_max_mm"), 480.0, 1e-6);
    d = page8_after(&app);
    assert_int_equal(d.reject_reason, ECU_REJ_POSITION);
}

static void test_fast_telemetry_should_carry_the_scaled_loop_signals(void **state)
{
    ecu_app_t app;
    ecu_hal_t hal;
    ecu_can_frame_t f;
    struct assg_can_telemetry_fast_t t;
    struct assg_can_status_t s;
    struct assg_can_pressures_t p;
    ecu_app_status_t st;
    (void)state;
    start_idle(&app, &hal);
    fw_m.aux.p_head_bar = fw_r(31.25);
    fw_m.aux.p_rod_bar = fw_r(7.5);
    fw_m.aux.load_n = fw_r(-200.0);
    assert_int_equal(rx(&app, refr(0u, ASSG_CAN_REFERENCE_SHAPE_SINE_CHOICE, 0, 0.0)), ECU_PROTO_ACCEPTED);
    assert_int_equal(rx(&app, cmd(1u, ASSG_CAN_COMMAND_REQUEST_ENABLE_CHOICE, 15u)), ECU_PROTO_ACCEPTED);
    fw_run(&app, 200);
    {
        /* run to a tick that sent fast telemetry: the frame holds that tick's signals */
        unsigned n0 = fw_can_sent(ASSG_CAN_TELEMETRY_FAST_FRAME_ID, NULL), k;
        for (k = 0; k < 20u && fw_can_sent(ASSG_CAN_TELEMETRY_FAST_FRAME_ID, NULL) == n0; k++) {
            fw_run(&app, 1);
        }
    }
    assert_int_equal(ecu_app_get_status(&app, &st), ECU_OK);
    assert_true(fw_can_sent(ASSG_CAN_TELEMETRY_FAST_FRAME_ID, &f) > 0u);
    assert_int_equal(assg_can_telemetry_fast_unpack(&t, f.data, f.len), 0);
    assert_int_equal(t.position, (uint16_t)llround(fw_d(st.y_mm) * 100.0));
    assert_int_equal(t.reference, (uint16_t)llround(fw_d(st.r_mm) * 100.0));
    assert_true(abs(t.error - (int)llround((fw_d(st.r_mm) - fw_d(st.y_mm)) * 1000.0)) <= 1);
    assert_true(abs(t.motor_cmd - (int)llround(fw_d(st.u_rpm) * 10.0)) <= 1);
    {
        /* the internals go out in the same tick (both periods 10 ms) and were
           filled by that tick's step: the adapted gain, not a stale zero */
        struct assg_can_control_gains_t g;
        assert_true(fw_can_sent(ASSG_CAN_CONTROL_GAINS_FRAME_ID, &f) > 0u);
        assert_int_equal(assg_can_control_gains_unpack(&g, f.data, f.len), 0);
        assert_true(g.kp > 0.0f);
        assert_near(g.kp, fw_d(app.ctl_info.kp), 1e-4 * fw_d(app.ctl_info.kp));
    }
    assert_true(fw_can_sent(ASSG_CAN_STATUS_FRAME_ID, &f) > 0u);
    assert_int_equal(assg_can_status_unpack(&s, f.data, f.len), 0);
    assert_int_equal(s.mode, ECU_MODE_RUN);
    assert_int_equal(s.controller, ECU_CTL_ASSG);
    assert_int_equal(s.ref_shape, ECU_REF_SINE);
    assert_int_equal(s.master_alive, 1);
    assert_true(s.tick <= fw_diag(&app).ticks && s.tick + 100u > fw_diag(&app).ticks);
    assert_true(fw_can_sent(ASSG_CAN_PRESSURES_FRAME_ID, &f) > 0u);
    assert_int_equal(assg_can_pressures_unpack(&p, f.data, f.len), 0);
    assert_int_equal(p.head_side, 3125);
    assert_int_equal(p.rod_side, 750);
    assert_int_equal(p.load_force, -2000);
}

/* the raw telemetry values round to nearest with ties away from zero in both builds (to_raw):
 * -200.25 N is -2002.5 raw and goes out as -2003, as binary32 rounds it, not -2002 */
static void test_raw_telemetry_should_round_ties_away_from_zero(void **state)
{
    static const double load_n[4] = { -200.25, 200.25, -200.75, -0.05 };
    static const int16_t raw[4] = { -2003, 2003, -2008, -1 };
    unsigned i;
    (void)state;
    for (i = 0; i < 4u; i++) {
        ecu_app_t app;
        ecu_hal_t hal;
        ecu_can_frame_t f;
        struct assg_can_pressures_t p;
        start_idle(&app, &hal);
        fw_m.aux.load_n = fw_r(load_n[i]);
        assert_int_equal(rx(&app, cmd(1u, ASSG_CAN_COMMAND_REQUEST_ENABLE_CHOICE, 15u)), ECU_PROTO_ACCEPTED);
        fw_run(&app, 200);
        assert_true(fw_can_sent(ASSG_CAN_PRESSURES_FRAME_ID, &f) > 0u);
        assert_int_equal(assg_can_pressures_unpack(&p, f.data, f.len), 0);
        assert_int_equal(p.load_force, raw[i]);
    }
}

static void test_a_refused_send_should_be_counted(void **state)
{
    ecu_app_t app;
    ecu_hal_t hal;
    (void)state;
    start_idle(&app, &hal);
    fw_m.can_send_status = ECU_HAL_ERR;
    fw_run(&app, 100);
    assert_true(pdiag(&app).tx_failed >= 10u);
    assert_int_equal(fw_mode(&app), ECU_MODE_IDLE);
}

/* ---- number conversions ------------------------------------------------------------------------ */
/* the protocol's binary32 conversions are the scalar layer's (test_scalar: exact rounding); a value
 * the build cannot hold is refused with ECU_ERR_RANGE and not stored */
static void test_binary32_conversions_should_refuse_what_the_build_cannot_hold(void **state)
{
    assg_real_t r = fw_r(1.0);
    assg_coef_t c;
    (void)state;
    assert_int_equal(ecu_proto_f32_to_real(0x7F800000u, &r), ECU_ERR_RANGE); /* inf */
    assert_int_equal(ecu_proto_f32_to_real(0x7FC00000u, &r), ECU_ERR_RANGE); /* NaN */
    assert_true(r == fw_r(1.0));
    assert_int_equal(ecu_proto_f32_to_real(f32(-0.75f), &r), ECU_OK);
    assert_true(r == fw_r(-0.75));
    assert_int_equal(ecu_proto_real_to_f32(fw_r(-0.75)), f32(-0.75f));
    assert_int_equal(ecu_proto_f32_to_coef(f32(3.0e-6f), &c), ECU_OK);
    {
        const uint32_t back = ecu_proto_coef_to_f32(c);
        float f;
        memcpy(&f, &back, sizeof f);
        assert_near(f, 3.0e-6f, ASSG_FIXED ? ASSG_COEF_LSB : 0.0);
    }
    assert_int_equal(ecu_proto_f32_to_coef(0xFF800000u, &c), ECU_ERR_RANGE); /* -inf */
#if ASSG_FIXED
    assert_int_equal(ecu_proto_f32_to_real(f32(40000.0f), &r), ECU_ERR_RANGE);
    assert_int_equal(ecu_proto_f32_to_coef(f32(16.0f), &c), ECU_ERR_RANGE);
    assert_int_equal(ecu_proto_f32_to_real(f32(1e-30f), &r), ECU_OK);
    assert_true(r == fw_r(0.0));
#endif
    assert_int_equal(ecu_proto_f32_to_real(0u, NULL), ECU_ERR_NULL);
}

static void test_the_node_id_should_move_every_identifier(void **state)
{
    ecu_app_t app;
    ecu_hal_t hal;
    ecu_can_frame_t f;
    (void)state;
    fw_start(&app, &hal);
    fw_can_attach(&hal);
    assert_int_equal(ecu_app_can_node(&app, 0u), ECU_ERR_RANGE);
    assert_int_equal(ecu_app_can_node(&app, 5u), ECU_OK);
    fw_run_until(&app, ECU_MODE_IDLE, 10);
    assert_int_equal(ecu_app_can_node(&app, 6u), ECU_ERR_STATE); /* latched at the first tick */
    f = cmd(0u, ASSG_CAN_COMMAND_REQUEST_ENABLE_CHOICE, 15u);
    assert_int_equal(rx(&app, f), ECU_PROTO_FOREIGN); /* node 1's frame */
    f.id = ASSG_CAN_COMMAND_FRAME_ID + 4u;
    f.data[0] = ecu_e2e_crc(f.id, f.data, f.len);
    assert_int_equal(rx(&app, f), ECU_PROTO_ACCEPTED);
    fw_run(&app, 1);
    assert_int_equal(fw_mode(&app), ECU_MODE_RUN);
    assert_true(fw_can_sent(ASSG_CAN_HEARTBEAT_FRAME_ID + 4u, NULL) >= 1u);
    assert_int_equal(fw_can_sent(ASSG_CAN_HEARTBEAT_FRAME_ID, NULL), 0u);
}

static void test_filters_should_list_the_master_ids_of_the_node(void **state)
{
    uint32_t ids[ECU_PROTO_RX_IDS];
    (void)state;
    assert_int_equal(ecu_proto_filters(3u, ids), ECU_OK);
    assert_int_equal(ids[0], ASSG_CAN_COMMAND_FRAME_ID + 2u);
    assert_int_equal(ids[3], ASSG_CAN_PARAM_REQUEST_FRAME_ID + 2u);
    assert_int_equal(ecu_proto_filters(0u, ids), ECU_ERR_ARG);
    assert_int_equal(ecu_proto_filters(32u, ids), ECU_ERR_ARG);
    assert_int_equal(ecu_proto_filters(1u, NULL), ECU_ERR_NULL);
    assert_int_equal(ecu_proto_rx(NULL, NULL, NULL), ECU_ERR_NULL);
    assert_int_equal(ecu_app_can_rx(NULL, NULL, NULL), ECU_ERR_NULL);
    {
        /* an incomplete view of the application is refused, not followed */
        ecu_proto_app_t v;
        ecu_can_frame_t f;
        uint32_t expired = 0u;
        memset(&v, 0, sizeof v);
        memset(&f, 0, sizeof f);
        assert_int_equal(ecu_proto_rx(&v, &f, NULL), ECU_ERR_NULL);
        assert_int_equal(ecu_proto_poll(&v), ECU_ERR_NULL);
        assert_int_equal(ecu_proto_supervise(&v, &expired), ECU_ERR_NULL);
        assert_int_equal(ecu_proto_send(&v), ECU_ERR_NULL);
        assert_int_equal(ecu_proto_internals_due(NULL, NULL), 0u);
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_crc8_should_give_the_profile_1_check_value),
        cmocka_unit_test(test_counter_receiver_should_accept_steps_1_to_3_and_resync_on_a_candidate),
        cmocka_unit_test(test_a_valid_enable_should_start_run_and_count_as_accepted),
        cmocka_unit_test(test_bad_frames_should_be_rejected_by_reason_and_change_nothing),
        cmocka_unit_test(test_a_restarted_master_should_lose_at_most_one_frame),
        cmocka_unit_test(test_the_controller_field_should_select_the_controller),
        cmocka_unit_test(test_a_silent_master_in_run_should_fault_after_the_timeout),
        cmocka_unit_test(test_a_zero_timeout_should_never_fault),
        cmocka_unit_test(test_reference_and_setpoint_frames_should_drive_the_reference),
        cmocka_unit_test(test_parameter_requests_should_be_answered_and_validated),
        cmocka_unit_test(test_an_adaptation_rate_should_round_trip_through_binary32),
        cmocka_unit_test(test_telemetry_should_follow_the_default_periods),
        cmocka_unit_test(test_diagnostics_page_4_should_report_the_link_statistics),
        cmocka_unit_test(test_diagnostics_page_4_without_can_stats_should_say_not_measured),
        cmocka_unit_test(test_diagnostics_page_5_should_report_error_counters_bus_offs_tx_drops_and_clock),
        cmocka_unit_test(test_diagnostics_page_5_without_hooks_should_say_not_measured),
        cmocka_unit_test(test_diagnostics_page_6_should_report_the_controller_error_events),
        cmocka_unit_test(test_a_stale_setpoint_should_never_move_the_actuator),
        cmocka_unit_test(test_a_level_outside_the_controllers_range_should_be_refused_with_the_reason),
        cmocka_unit_test(test_an_identification_chirp_outside_the_limits_should_be_refused_with_the_reason),
        cmocka_unit_test(test_fast_telemetry_should_carry_the_scaled_loop_signals),
        cmocka_unit_test(test_raw_telemetry_should_round_ties_away_from_zero),
        cmocka_unit_test(test_a_refused_send_should_be_counted),
        cmocka_unit_test(test_binary32_conversions_should_refuse_what_the_build_cannot_hold),
        cmocka_unit_test(test_the_node_id_should_move_every_identifier),
        cmocka_unit_test(test_filters_should_list_the_master_ids_of_the_node),
    };
    return cmocka_run_group_tests_name("firmware: CAN protocol layer", tests, NULL, NULL);
}
