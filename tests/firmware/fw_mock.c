/*
 * The mocked HAL of the firmware tests (fw_mock.h).
 */
#include "fw_mock.h"

#include <math.h>
#include <string.h>

fw_mock_t fw_m;

static int mock_time_us(void *ctx, uint32_t *now_us)
{
    (void)ctx;
    *now_us = fw_m.now_us + ((fw_m.time_calls % 2u) ? fw_m.exec_us : 0u);
    fw_m.time_calls++;
    return fw_m.time_status;
}

static int mock_pos_read(void *ctx, assg_real_t *pos_mm)
{
    (void)ctx;
    *pos_mm = fw_m.pos;
    return fw_m.pos_status;
}

int mock_motor_set(void *ctx, assg_real_t speed)
{
    (void)ctx;
    if (fw_m.strict_motor) {
        check_expected(speed);
    }
    fw_m.u = speed;
    fw_m.motor_calls++;
    fw_m.zero_run = (speed == ASSG_R(0.0) && fw_m.motor_status == ECU_HAL_OK) ? fw_m.zero_run + 1u : 0u;
    return fw_m.motor_status;
}

int mock_wdg_feed(void *ctx)
{
    (void)ctx;
    if (fw_m.strict_wdg) {
        function_called();
    }
    fw_m.feeds++;
    return ECU_HAL_OK;
}

static int mock_reset_cause(void *ctx, ecu_reset_cause_t *cause)
{
    (void)ctx;
    if (fw_m.cause_status != 0) {
        return fw_m.cause_status;
    }
    *cause = fw_m.cause;
    return ECU_HAL_OK;
}

static int mock_nv_read(void *ctx, uint32_t page, void *buf, uint32_t len)
{
    (void)ctx;
    if (fw_m.nv_read_status != 0) {
        return fw_m.nv_read_status;
    }
    if (page >= FW_NV_PAGES || len > FW_NV_PAGE_SIZE) {
        return ECU_HAL_ERR_ARG;
    }
    if (!fw_m.written[page]) {
        return ECU_HAL_ERR_BLANK;
    }
    memcpy(buf, fw_m.nv[page], len);
    return ECU_HAL_OK;
}

static int mock_nv_write(void *ctx, uint32_t page, const void *buf, uint32_t len)
{
    (void)ctx;
    if (page >= FW_NV_PAGES || len > FW_NV_PAGE_SIZE) {
        return ECU_HAL_ERR_ARG;
    }
    memset(fw_m.nv[page], 0xFF, FW_NV_PAGE_SIZE);
    memcpy(fw_m.nv[page], buf, len);
    fw_m.written[page] = 1u;
    if (fw_m.nv_writes == 0u) {
        fw_m.zero_ticks_at_first_write = fw_m.zero_run;
    }
    fw_m.nv_writes++;
    if (fw_m.u != ASSG_R(0.0)) {
        fw_m.nv_writes_moving++;
    }
    return ECU_HAL_OK;
}

static int mock_status_out(void *ctx, uint8_t mode, uint16_t fault)
{
    (void)ctx;
    fw_m.st_mode = mode;
    fw_m.st_fault = fault;
    fw_m.status_calls++;
    return ECU_HAL_OK;
}

static int mock_can_send(void *ctx, const ecu_can_frame_t *frame)
{
    (void)ctx;
    if (fw_m.can_send_status != 0) {
        return fw_m.can_send_status;
    }
    fw_m.tx[fw_m.n_tx % FW_CAN_TX] = *frame;
    fw_m.n_tx++;
    return ECU_HAL_OK;
}

static int mock_can_recv(void *ctx, ecu_can_frame_t *frame)
{
    (void)ctx;
    if (fw_m.rx_n == 0u) {
        return ECU_HAL_ERR_EMPTY;
    }
    *frame = fw_m.rxq[fw_m.rx_head];
    fw_m.rx_head = (fw_m.rx_head + 1u) % FW_CAN_Q;
    fw_m.rx_n--;
    return ECU_HAL_OK;
}

static int mock_can_stats(void *ctx, ecu_can_stats_t *st)
{
    (void)ctx;
    fw_m.can_stats_calls++;
    if (fw_m.can_stats_status != 0) {
        return fw_m.can_stats_status;
    }
    *st = fw_m.can_stats;
    return ECU_HAL_OK;
}

static int mock_clock_state(void *ctx, ecu_clock_state_t *ck)
{
    (void)ctx;
    if (fw_m.clock_status != 0) {
        return fw_m.clock_status;
    }
    *ck = fw_m.clock;
    return ECU_HAL_OK;
}

void fw_clock_attach(ecu_hal_t *hal)
{
    hal->clock_state = mock_clock_state;
}

static int mock_aux_read(void *ctx, ecu_aux_t *aux)
{
    (void)ctx;
    *aux = fw_m.aux;
    return ECU_HAL_OK;
}

void fw_can_attach(ecu_hal_t *hal)
{
    hal->can_send = mock_can_send;
    hal->can_recv = mock_can_recv;
    hal->can_stats = mock_can_stats;
    hal->aux_read = mock_aux_read;
}

void fw_can_push(const ecu_can_frame_t *f)
{
    assert_true(fw_m.rx_n < FW_CAN_Q);
    fw_m.rxq[(fw_m.rx_head + fw_m.rx_n) % FW_CAN_Q] = *f;
    fw_m.rx_n++;
}

unsigned fw_can_sent(uint32_t id, ecu_can_frame_t *last)
{
    unsigned i, n = 0u;
    const unsigned first = (fw_m.n_tx > FW_CAN_TX) ? fw_m.n_tx - FW_CAN_TX : 0u;
    for (i = first; i < fw_m.n_tx; i++) {
        const ecu_can_frame_t *f = &fw_m.tx[i % FW_CAN_TX];
        if (f->id == id) {
            n++;
            if (last != NULL) {
                *last = *f;
            }
        }
    }
    return n;
}

static void fill_hal(ecu_hal_t *hal)
{
    memset(hal, 0, sizeof *hal);
    hal->ctx = &fw_m;
    hal->time_us = mock_time_us;
    hal->pos_read = mock_pos_read;
    hal->motor_set = mock_motor_set;
    hal->wdg_feed = mock_wdg_feed;
    hal->reset_cause = mock_reset_cause;
    hal->nv_read = mock_nv_read;
    hal->nv_write = mock_nv_write;
    hal->nv_page_size = FW_NV_PAGE_SIZE;
    hal->nv_pages = FW_NV_PAGES;
    hal->status_out = mock_status_out;
}

void fw_mock_reset(ecu_hal_t *hal)
{
    memset(&fw_m, 0, sizeof fw_m);
    fw_m.period_us = 1000u;
    fw_m.exec_us = 50u;
    fw_m.pos = fw_r(250.0);
    fw_m.plant_gain = 0.003395;
    fw_m.cause = ECU_RESET_POWER_ON;
    fill_hal(hal);
}

void fw_start(ecu_app_t *app, ecu_hal_t *hal)
{
    fw_mock_reset(hal);
    assert_int_equal(ecu_app_init(app, hal), ECU_OK);
}

assg_real_t fw_r(double x)
{
    assg_sat_t sat = 0;
    return assg_from_double(x, &sat);
}

double fw_d(assg_real_t x)
{
    return assg_to_double(x);
}

void fw_run(ecu_app_t *app, unsigned n)
{
    unsigned i;
    for (i = 0; i < n; i++) {
        assert_int_equal(ecu_app_tick(app), ECU_OK);
        fw_m.u_hist[fw_m.n_hist % FW_HIST] = fw_m.u;
        fw_m.n_hist++;
        if (!fw_m.pos_frozen && fw_m.plant_gain != 0.0) {
            fw_m.pos = fw_r(fw_d(fw_m.pos) + fw_m.plant_gain * fw_d(fw_m.u));
        }
        fw_m.now_us += fw_m.period_us + fw_m.late_us;
        fw_m.late_us = 0u;
    }
}

uint32_t fw_mode(const ecu_app_t *app)
{
    ecu_app_status_t st;
    assert_int_equal(ecu_app_get_status(app, &st), ECU_OK);
    return st.mode;
}

uint32_t fw_fault(const ecu_app_t *app)
{
    ecu_app_status_t st;
    assert_int_equal(ecu_app_get_status(app, &st), ECU_OK);
    return st.fault;
}

ecu_diag_t fw_diag(const ecu_app_t *app)
{
    ecu_diag_t d;
    assert_int_equal(ecu_app_get_diag(app, &d), ECU_OK);
    return d;
}

void fw_run_until(ecu_app_t *app, uint32_t mode, unsigned max)
{
    unsigned i;
    for (i = 0; i < max && fw_mode(app) != mode; i++) {
        fw_run(app, 1);
    }
    assert_int_equal(fw_mode(app), mode);
}

void fw_start_run(ecu_app_t *app, ecu_hal_t *hal)
{
    fw_start(app, hal);
    fw_run_until(app, ECU_MODE_IDLE, 10);
    assert_int_equal(ecu_app_request(app, ECU_REQ_ENABLE), ECU_OK);
    fw_run(app, 1);
    assert_int_equal(fw_mode(app), ECU_MODE_RUN);
}

int fw_set_real(ecu_app_t *app, const char *name, double x)
{
    ecu_pval_t v;
    v.r = fw_r(x);
    return ecu_app_param_write_name(app, name, v);
}

int fw_set_u32(ecu_app_t *app, const char *name, uint32_t x)
{
    ecu_pval_t v;
    v.u = x;
    return ecu_app_param_write_name(app, name, v);
}

double fw_get_real(const ecu_app_t *app, const char *name)
{
    uint32_t id;
    ecu_pval_t v;
    assert_int_equal(ecu_param_find(name, &id), ECU_OK);
    assert_int_equal(ecu_app_param_read(app, id, &v), ECU_OK);
    return fw_d(v.r);
}
