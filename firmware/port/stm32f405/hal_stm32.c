/*
 * HAL of the STM32F405 port (hal_stm32.h).
 */
#include "hal_stm32.h"

#include <string.h>

#include "board.h"
#include "board_io.h"
#include "ecu_proto.h"
#include "ecu_xcp.h"
#include "stm32_gpio.h"
#include "stm32_console.h"
#include "stm32_fault.h"
#include "stm32_reg.h"
#include "stm32f405.h"

extern uint32_t __nv_start__; /* linker script: the store's sectors */
extern uint32_t __nv_end__;

/* ---- time base: TIM5 at 1 MHz (RM0090 18.4) ------------------------------------ */
static void timebase_start(uint32_t tim_hz)
{
    const uint32_t b = STM32_TIM5_BASE;
    STM32_SET(RCC_APB1ENR, RCC_APB1ENR_TIM5);
    STM32_WR(TIM_PSC(b), tim_hz / 1000000u - 1u);
    STM32_WR(TIM_ARR(b), 0xFFFFFFFFu);
    STM32_WR(TIM_EGR(b), TIM_EGR_UG);
    STM32_WR(TIM_CR1(b), TIM_CR1_CEN);
}

static int stm32_time_us(void *ctx, uint32_t *now_us)
{
    (void)ctx;
    if (now_us == 0) {
        return ECU_HAL_ERR_ARG;
    }
    *now_us = STM32_RD(TIM_CNT(STM32_TIM5_BASE));
    return ECU_HAL_OK;
}

/* ---- watchdog: the request; the reload is stm32_task_end's ------------------- */
static int stm32_wdg_feed(void *ctx)
{
    stm32_board_t *b = (stm32_board_t *)ctx;
    stm32_task_request_feed(&b->task);
    return ECU_HAL_OK;
}

static int stm32_reset_cause(void *ctx, ecu_reset_cause_t *cause)
{
    const stm32_board_t *b = (const stm32_board_t *)ctx;
    if (cause == 0) {
        return ECU_HAL_ERR_ARG;
    }
    *cause = b->reset_cause;
    return ECU_HAL_OK;
}

/* ---- non-volatile store ------------------------------------------------------ */
static int stm32_nv_read(void *ctx, uint32_t page, void *buf, uint32_t len)
{
    stm32_board_t *b = (stm32_board_t *)ctx;
    int rc;
    if (!b->nv_mounted) {
        return ECU_HAL_ERR_BLANK;
    }
    rc = nvstore_read(&b->nv, page, buf, len);
    if (rc == NVS_ERR_CORRUPT) {
        return ECU_HAL_ERR; /* decayed: reported, not replaced by an older value */
    }
    return rc == NVS_OK ? ECU_HAL_OK : (rc == NVS_ERR_BLANK ? ECU_HAL_ERR_BLANK : ECU_HAL_ERR_ARG);
}

static int stm32_nv_write(void *ctx, uint32_t page, const void *buf, uint32_t len)
{
    stm32_board_t *b = (stm32_board_t *)ctx;
    int rc;
    if (!b->nv_mounted) {
        return ECU_HAL_ERR;
    }
    /* the core stalls during a flash operation: only with the motor commanded to 0, and held there
     * (the DAC at mid-scale, the drive disabled until the next motor_set) */
    if (board_motor_hold(b) != ECU_HAL_OK) {
        b->nv_refused++;
        return ECU_HAL_ERR;
    }
    rc = nvstore_write(&b->nv, page, buf, len);
    return rc == NVS_OK ? ECU_HAL_OK : (rc == NVS_ERR_ARG ? ECU_HAL_ERR_ARG : ECU_HAL_ERR);
}

static int stm32_nv_commit(void *ctx)
{
    stm32_board_t *b = (stm32_board_t *)ctx;
    if (!b->nv_mounted) {
        return ECU_HAL_ERR;
    }
    if (board_motor_hold(b) != ECU_HAL_OK) {
        b->nv_refused++;
        return ECU_HAL_ERR;
    }
    return nvstore_commit(&b->nv) == NVS_OK ? ECU_HAL_OK : ECU_HAL_ERR;
}

/* the store's counters (Diagnostics page 9): records that failed their CRC at the mount, failed
 * erases and programs since */
static int stm32_nv_stats(void *ctx, ecu_nv_stats_t *st)
{
    const stm32_board_t *b = (const stm32_board_t *)ctx;
    if (b == NULL || st == NULL) {
        return ECU_HAL_ERR_ARG;
    }
    if (!b->nv_mounted) {
        return ECU_HAL_ERR;
    }
    st->bad_records = b->nv.bad_records;
    st->flash_errors = b->nv.flash_errors;
    return ECU_HAL_OK;
}

/* ---- status: the console, on change ------------------------------------------- */
static int stm32_status_out(void *ctx, uint8_t mode, uint16_t fault)
{
    static const char *const names[4] = { "INIT", "IDLE", "RUN", "FAULT" };
    stm32_board_t *b = (stm32_board_t *)ctx;
    if (mode != b->last_mode || fault != b->last_fault) {
        con_puts("ecu: mode ");
        con_puts(mode < 4u ? names[mode] : "?");
        con_puts(" fault ");
        con_put_hex32(fault);
        con_puts("\n");
        b->last_mode = mode;
        b->last_fault = fault;
    }
    return ECU_HAL_OK;
}

/* ---- CAN: bxCAN CAN1 ------------------------------------------------------------ */
static stm32_board_t *can_board; /* the instance the CAN interrupts serve */

void CAN1_TX_IRQHandler(void);
void CAN1_RX0_IRQHandler(void);
void CAN1_SCE_IRQHandler(void);
void CAN1_TX_IRQHandler(void)
{
    bxcan_tx_isr(&can_board->can);
}
void CAN1_RX0_IRQHandler(void)
{
    bxcan_rx0_isr(&can_board->can);
}
void CAN1_SCE_IRQHandler(void)
{
    bxcan_sce_isr(&can_board->can);
}

static int stm32_can_send(void *ctx, const ecu_can_frame_t *frame)
{
    stm32_board_t *b = (stm32_board_t *)ctx;
    if (b->can_status != BXCAN_OK && b->can_status != BXCAN_ERR_LEAVE_TIMEOUT) {
        return ECU_HAL_ERR;
    }
    return bxcan_send(&b->can, frame) == BXCAN_OK ? ECU_HAL_OK : ECU_HAL_ERR;
}

static int stm32_can_recv(void *ctx, ecu_can_frame_t *frame)
{
    stm32_board_t *b = (stm32_board_t *)ctx;
    if (b->can_status != BXCAN_OK && b->can_status != BXCAN_ERR_LEAVE_TIMEOUT) {
        return ECU_HAL_ERR_EMPTY;
    }
    return bxcan_recv(&b->can, frame) == BXCAN_OK ? ECU_HAL_OK : ECU_HAL_ERR_EMPTY;
}

static uint8_t sat_u8(uint32_t v)
{
    return (uint8_t)((v > 255u) ? 255u : v);
}

/* The bxCAN driver's counters in the HAL's terms (hal.h, ecu_can_stats_t): Diagnostics pages 4-6.
 * rx_dropped: frames the hardware FIFO overwrote (FOVR) and frames the software ring refused;
 * tx_errors: transmissions that ended with an error (TERR) or without TXOK; tx_dropped: frames
 * refused because the queue was full or the controller bus-off; the state and TEC/REC from
 * CAN_ESR; the error events (bus errors, warning and passive entries, the last error code) from
 * the status-change interrupt; rcvbuf_bytes: the software receive ring. */
static int stm32_can_stats(void *ctx, ecu_can_stats_t *s)
{
    stm32_board_t *b = (stm32_board_t *)ctx;
    bxcan_stats_t c;
    if (b == NULL || s == NULL) {
        return ECU_HAL_ERR_ARG;
    }
    if (b->can_status != BXCAN_OK && b->can_status != BXCAN_ERR_LEAVE_TIMEOUT) {
        return ECU_HAL_ERR;
    }
    if (bxcan_stats(&b->can, &c) != BXCAN_OK) {
        return ECU_HAL_ERR;
    }
    memset(s, 0, sizeof *s);
    s->rx_frames = c.rx_frames;
    s->rx_dropped = c.rx_fifo_overruns + c.rx_ring_overflow;
    s->tx_frames = c.tx_queued;
    s->tx_errors = c.tx_errors + c.tx_aborted;
    s->tx_dropped = c.tx_queue_full + c.tx_busoff_drop;
    s->bus_off_count = c.busoff_entries;
    s->rcvbuf_bytes = (uint32_t)(BXCAN_RXQ * sizeof(ecu_can_frame_t));
    s->error_passive = (uint8_t)((c.state == (uint32_t)BXCAN_ERROR_PASSIVE) ? 1u : 0u);
    s->bus_off = (uint8_t)((c.state == (uint32_t)BXCAN_BUS_OFF) ? 1u : 0u);
    s->tec = sat_u8(c.tec);
    s->rec = sat_u8(c.rec);
    s->bus_errors = c.bus_errors;
    s->warning_entries = c.warning_entries;
    s->passive_entries = c.passive_entries;
    s->last_error_code = (uint8_t)(c.last_lec & 7u);
    s->have = ECU_CAN_STATS_RX_DROPPED | ECU_CAN_STATS_ERR_STATE | ECU_CAN_STATS_ERR_COUNT | ECU_CAN_STATS_ERR_DETAIL;
    return ECU_HAL_OK;
}

/* The clock that stm32_clock_init found, in the HAL's terms (hal.h, ecu_clock_state_t):
 * Diagnostics page 5 ClockSource and ClockFail. */
int stm32_clock_state(const stm32_clock_t *clk, ecu_clock_state_t *st)
{
    if (clk == 0 || st == 0) {
        return ECU_HAL_ERR_ARG;
    }
    memset(st, 0, sizeof *st);
    switch (clk->source) {
    case STM32_CLK_SRC_HSE_PLL:
        st->source = (uint8_t)ECU_CLOCK_NOMINAL;
        break;
    case STM32_CLK_SRC_HSI_PLL:
        st->source = (uint8_t)ECU_CLOCK_FALLBACK_FULL;
        break;
    case STM32_CLK_SRC_HSI:
        st->source = (uint8_t)ECU_CLOCK_FALLBACK_SLOW;
        break;
    default:
        st->source = (uint8_t)ECU_CLOCK_NOT_MEASURED;
        break;
    }
    st->fail = (uint8_t)((((clk->failed & STM32_CLK_FAIL_HSE) != 0u) ? ECU_CLOCK_FAIL_OSC : 0u) |
                         (((clk->failed & STM32_CLK_FAIL_PLL) != 0u) ? ECU_CLOCK_FAIL_PLL : 0u) |
                         (((clk->failed & STM32_CLK_FAIL_SWITCH) != 0u) ? ECU_CLOCK_FAIL_SWITCH : 0u));
    st->sysclk_hz = clk->sysclk_hz;
    return ECU_HAL_OK;
}

static int stm32_hal_clock_state(void *ctx, ecu_clock_state_t *st)
{
    const stm32_board_t *b = (const stm32_board_t *)ctx;
    return (b == 0) ? ECU_HAL_ERR_ARG : stm32_clock_state(&b->clock, st);
}

int stm32_board_can_start(stm32_board_t *b, uint32_t node)
{
    uint32_t ids[ECU_PROTO_RX_IDS + 1u]; /* the protocol's master ids and the XCP slave's commands */
    uint32_t xcp_res = 0u;
    static const uint32_t irqs[3] = { STM32_IRQ_CAN1_TX, STM32_IRQ_CAN1_RX0, STM32_IRQ_CAN1_SCE };
    if (b == 0 || ecu_proto_filters(node, ids) != ECU_OK ||
        ecu_xcp_can_ids(node, &ids[ECU_PROTO_RX_IDS], &xcp_res) != ECU_OK) {
        return BXCAN_ERR_ARG;
    }
    STM32_SET(RCC_AHB1ENR, RCC_AHB1ENR_GPIOB);
    STM32_SET(RCC_APB1ENR, RCC_APB1ENR_CAN1);
    stm32_gpio_af(BOARD_CAN_RX_PORT, BOARD_CAN_RX_PIN, BOARD_CAN_AF);
    stm32_gpio_af(BOARD_CAN_TX_PORT, BOARD_CAN_TX_PIN, BOARD_CAN_AF);
    if (b->clock.source != (uint32_t)STM32_CLK_SRC_HSE_PLL) {
        /* the internal oscillator (+-1 %, more over temperature) is outside CAN's tolerance
         * (0.31 % with this bit timing): the node stays off the bus, the pins untouched */
        b->can_status = STM32_CAN_CLOCK_REFUSED;
        con_puts("stm32f405: can1 off the bus: the clock is not the crystal (outside CAN's tolerance)\n");
        return b->can_status;
    }
    can_board = b;
    b->can_status = bxcan_init(&b->can, STM32_CAN1_BASE, b->clock.pclk1_hz, BOARD_CAN_BITRATE, ids,
                               ECU_PROTO_RX_IDS + 1u, 100000u);
    if (b->can_status == BXCAN_OK || b->can_status == BXCAN_ERR_LEAVE_TIMEOUT) {
        uint32_t irq;
        /* the CAN interrupts above the control task's TIM2 (priority 0x80 < 0xC0) */
        for (irq = 0; irq < 3u; irq++) {
            const uint32_t n = irqs[irq];
            STM32_WR(NVIC_IPR(n & ~3u),
                     (STM32_RD(NVIC_IPR(n & ~3u)) & ~(0xFFu << (8u * (n & 3u)))) | (0x80u << (8u * (n & 3u))));
            STM32_WR(NVIC_ISER(n / 32u), 1u << (n % 32u));
        }
    }
    con_puts("stm32f405: can1 ");
    con_puts(b->can_status == BXCAN_OK ? "on the bus" :
             b->can_status == BXCAN_ERR_LEAVE_TIMEOUT ? "configured, waiting for an idle bus" :
             b->can_status == BXCAN_ERR_INIT_TIMEOUT ? "not responding (INAK timeout)" : "configuration refused");
    con_puts("\n");
    return b->can_status;
}

int stm32_board_init(stm32_board_t *b, ecu_hal_t *hal, int use_flash_store)
{
    if (b == 0 || hal == 0) {
        return -1;
    }
    memset(b, 0, sizeof *b);
    /* the actuator outputs safe before anything that can wait (the clock's bounded polls) */
    (void)board_io_begin(b);
    b->last_mode = 0xFFu;
    b->last_fault = 0xFFFFu;
    b->can_status = STM32_CAN_NOT_STARTED;
    (void)stm32_clock_init(&b->clock, BOARD_HSE_HZ, STM32_CLOCK_POLLS);
    (void)con_init(b->clock.pclk1_hz, BOARD_CON_BAUD);
    con_puts("stm32f405: board " BOARD_NAME "\nstm32f405: clock ");
    con_puts(stm32_clock_str(&b->clock));
    con_puts("\n");
    b->reset_csr = STM32_RD(RCC_CSR);
    STM32_SET(RCC_CSR, RCC_CSR_RMVF); /* clear the reset flags for the next start */
    {
        stm32_fault_rec_t rec;
        const int have = stm32_fault_take(&stm32_fault_rec, &rec);
        b->reset_cause = stm32_reset_decode(b->reset_csr, &rec, have);
        b->fault_exc = have ? rec.exc : 0u;
        b->fault_pc = have ? rec.pc : 0u;
    }
    timebase_start(b->clock.tim1_hz);
    (void)stm32_task_init(&b->task);
    if (use_flash_store && (uintptr_t)&__nv_end__ - (uintptr_t)&__nv_start__ == 2u * 0x4000u) {
        b->nv_mounted = (nvstore_mount(&b->nv, (uint32_t)(uintptr_t)&__nv_start__, BOARD_NV_SECTOR_A,
                                       (uint32_t)(uintptr_t)&__nv_start__ + 0x4000u, BOARD_NV_SECTOR_B,
                                       0x4000u) == NVS_OK);
        if (b->nv_mounted && b->nv.bad_pages != 0u) {
            /* the pages whose newest record decayed: the application loads their defaults */
            con_puts("stm32f405: store: decayed records, pages (bit mask) ");
            con_put_hex32(b->nv.bad_pages);
            con_puts("\n");
        }
    }
    memset(hal, 0, sizeof *hal);
    hal->ctx = b;
    hal->time_us = stm32_time_us;
    hal->pos_read = board_pos_read;
    hal->motor_set = board_motor_set;
    hal->wdg_feed = stm32_wdg_feed;
    hal->reset_cause = stm32_reset_cause;
    hal->nv_read = stm32_nv_read;
    hal->nv_write = stm32_nv_write;
    hal->nv_commit = stm32_nv_commit;
    hal->nv_stats = stm32_nv_stats;
    hal->nv_page_size = NVS_PAGE_SIZE;
    hal->nv_pages = NVS_PAGES;
    hal->status_out = stm32_status_out;
    hal->can_send = stm32_can_send;
    hal->can_recv = stm32_can_recv;
    hal->can_stats = stm32_can_stats;
    hal->clock_state = stm32_hal_clock_state;
    return 0;
}
