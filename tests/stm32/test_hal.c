/*
 * The STM32F405 HAL table (hal_stm32.c) on the register models: the reset
 * cause from RCC_CSR (RM0090 6.3.21) and the flags cleared, the watchdog
 * rule through the HAL (the application's wdg_feed alone never reloads the
 * IWDG, the end of a completed task does), CAN start-up with the protocol's
 * filters for the node and frames through the HAL's can_send/can_recv, and a
 * CAN controller that does not answer (as in QEMU) making can_send fail, and
 * the clock's source and fallback reason through clock_state.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include <cmocka.h>

#include "ecu_proto.h"
#include "hal_stm32.h"
#include "reg_model.h"
#include "stm32_fault.h"
#include "stm32f405.h"

/* the linker script's store symbols: here not two sectors, so the store stays unmounted */
uint32_t __nv_start__;
uint32_t __nv_end__;

static stm32_board_t board;
static ecu_hal_t hal;

static int setup(void **state)
{
    (void)state;
    model_reset();
    return 0;
}

static void init_with_csr(uint32_t csr)
{
    model_reset();
    mrcc.csr = csr;
    assert_int_equal(stm32_board_init(&board, &hal, 1), 0);
}

/* the nominal clock: the crystal and the PLL start (RM0090 6.3.1 HSERDY/PLLRDY, 6.3.3 SWS) */
static void init_nominal(void)
{
    model_reset();
    mrcc.hse_works = 1;
    mrcc.pll_works = 1;
    mrcc.switch_works = 1;
    assert_int_equal(stm32_board_init(&board, &hal, 1), 0);
}

static void test_reset_cause(void **state)
{
    ecu_reset_cause_t c;
    (void)state;
    init_with_csr(RCC_CSR_IWDGRSTF | RCC_CSR_PINRSTF);
    assert_int_equal(hal.reset_cause(hal.ctx, &c), ECU_HAL_OK);
    assert_int_equal(c, ECU_RESET_WATCHDOG);
    assert_int_equal(mrcc.csr & 0xFF000000u, 0u); /* RMVF cleared the flags for the next start */
    init_with_csr(RCC_CSR_SFTRSTF | RCC_CSR_PINRSTF);
    assert_int_equal(hal.reset_cause(hal.ctx, &c), ECU_HAL_OK);
    assert_int_equal(c, ECU_RESET_SOFTWARE);
    init_with_csr(RCC_CSR_PORRSTF | RCC_CSR_PINRSTF);
    assert_int_equal(hal.reset_cause(hal.ctx, &c), ECU_HAL_OK);
    assert_int_equal(c, ECU_RESET_POWER_ON);
    init_with_csr(RCC_CSR_LPWRRSTF);
    assert_int_equal(hal.reset_cause(hal.ctx, &c), ECU_HAL_OK);
    assert_int_equal(c, ECU_RESET_OTHER);
    init_with_csr(0u); /* QEMU: no flag */
    assert_int_equal(hal.reset_cause(hal.ctx, &c), ECU_HAL_OK);
    assert_int_equal(c, ECU_RESET_POWER_ON);
    assert_int_equal(hal.reset_cause(hal.ctx, NULL), ECU_HAL_ERR_ARG);
}

static void test_feed_through_the_hal(void **state)
{
    uint32_t r0;
    (void)state;
    init_with_csr(0u);
    assert_int_equal(stm32_task_iwdg_start(&board.task, 1500u), 0);
    r0 = miwdg.reloads;
    /* between tasks the application's feed does nothing */
    assert_int_equal(hal.wdg_feed(hal.ctx), ECU_HAL_OK);
    assert_int_equal(miwdg.reloads, r0);
    /* inside a task it is a request; the reload comes at the task's end */
    stm32_task_isr(&board.task);
    assert_int_equal(stm32_task_begin(&board.task), 1);
    assert_int_equal(hal.wdg_feed(hal.ctx), ECU_HAL_OK);
    assert_int_equal(miwdg.reloads, r0);
    assert_int_equal(stm32_task_end(&board.task, 0), 1);
    assert_int_equal(miwdg.reloads, r0 + 1u);
}

static void test_time_and_store_unmounted(void **state)
{
    uint32_t now = 0u;
    uint8_t buf[16];
    (void)state;
    init_with_csr(0u);
    model_mem_set(TIM_CNT(STM32_TIM5_BASE), 123456u);
    assert_int_equal(hal.time_us(hal.ctx, &now), ECU_HAL_OK);
    assert_int_equal(now, 123456u);
    /* TIM5 at 1 MHz from the timer clock (16 MHz on the fallback: PSC 15) */
    assert_int_equal(model_mem_get(TIM_PSC(STM32_TIM5_BASE)), 15u);
    assert_int_equal(board.nv_mounted, 0);
    assert_int_equal(hal.nv_read(hal.ctx, 0u, buf, sizeof buf), ECU_HAL_ERR_BLANK);
    assert_int_equal(hal.nv_write(hal.ctx, 0u, buf, sizeof buf), ECU_HAL_ERR);
    assert_int_equal(hal.nv_page_size, NVS_PAGE_SIZE);
    assert_true(hal.nv_page_size >= ECU_NV_IMAGE_MAX);
}

static void test_can_through_the_hal(void **state)
{
    uint32_t ids[ECU_PROTO_RX_IDS];
    ecu_can_frame_t f, g;
    (void)state;
    init_nominal();
    assert_int_equal(stm32_board_can_start(&board, 5u), BXCAN_OK);
    assert_int_equal(ecu_proto_filters(5u, ids), ECU_OK);
    assert_int_equal(mcan.fr1[0], (ids[0] << 5) | ((ids[1] << 5) << 16));
    assert_int_equal(mcan.fr2[0], (ids[2] << 5) | ((ids[3] << 5) << 16));
    /* bank 1: the XCP slave's command id of node 5, 0x2A0 + 5 (firmware/app/ecu_xcp.h), in every slot */
    assert_int_equal(mcan.fr1[1], (0x2A5u << 5) | ((0x2A5u << 5) << 16));
    assert_int_equal(mcan.fr2[1], (0x2A5u << 5) | ((0x2A5u << 5) << 16));
    assert_int_equal(mcan.fa1r, 3u); /* banks 0 and 1 active */
    /* 500 kbit/s from the 42 MHz APB1 of the crystal: BRP 6, 14 tq, 11 + 2 (CAN_BTR 0x001A0005) */
    assert_int_equal(mcan.btr, 0x001A0005u);
    memset(&f, 0, sizeof f);
    f.id = 0x185u;
    f.len = 1u;
    f.data[0] = 0x5Au;
    assert_int_equal(hal.can_send(hal.ctx, &f), ECU_HAL_OK);
    assert_int_equal(model_can_tx_id(0), 0x185u);
    assert_int_equal(hal.can_recv(hal.ctx, &g), ECU_HAL_ERR_EMPTY);
    f.id = ids[0];
    model_can_rx(&f);
    bxcan_rx0_isr(&board.can);
    assert_int_equal(hal.can_recv(hal.ctx, &g), ECU_HAL_OK);
    assert_int_equal(g.id, ids[0]);
    assert_int_equal(g.data[0], 0x5A);
}

/* Diagnostics pages 4-6 on the STM32: the driver's counters through the HAL's can_stats */
static void test_can_stats_through_the_hal(void **state)
{
    uint32_t ids[ECU_PROTO_RX_IDS];
    ecu_can_frame_t f;
    ecu_can_stats_t st;
    uint32_t i;
    (void)state;
    init_nominal();
    assert_non_null(hal.can_stats);
    assert_int_equal(hal.can_stats(hal.ctx, &st), ECU_HAL_ERR); /* not started */
    assert_int_equal(stm32_board_can_start(&board, 5u), BXCAN_OK);
    assert_int_equal(ecu_proto_filters(5u, ids), ECU_OK);
    memset(&f, 0, sizeof f);
    f.id = ids[0];
    f.len = 1u;
    for (i = 0; i < 4u; i++) { /* the fourth overruns the three-frame FIFO */
        model_can_rx(&f);
    }
    bxcan_rx0_isr(&board.can);
    f.id = 0x185u;
    assert_int_equal(hal.can_send(hal.ctx, &f), ECU_HAL_OK);
    /* error-warning with a form error (LEC 2), seen by the status-change interrupt */
    mcan.esr = CAN_ESR_EWGF | (100u << CAN_ESR_TEC_SHIFT) | (2u << CAN_ESR_LEC_SHIFT);
    bxcan_sce_isr(&board.can);
    /* error-passive with TEC 130 and REC 7, read from CAN_ESR without an interrupt */
    mcan.esr = CAN_ESR_EWGF | CAN_ESR_EPVF | (130u << CAN_ESR_TEC_SHIFT) | (7u << CAN_ESR_REC_SHIFT);
    assert_int_equal(hal.can_stats(hal.ctx, &st), ECU_HAL_OK);
    assert_int_equal(st.bus_errors, 1u);
    assert_int_equal(st.warning_entries, 1u);
    assert_int_equal(st.passive_entries, 1u); /* the call reads the state from CAN_ESR and counts the entry */
    assert_int_equal(st.last_error_code, 2u);
    assert_int_equal(st.rx_frames, 3u);
    assert_int_equal(st.rx_dropped, 1u);
    assert_int_equal(st.tx_frames, 1u);
    assert_int_equal(st.tx_dropped, 0u);
    assert_int_equal(st.error_passive, 1u);
    assert_int_equal(st.bus_off, 0u);
    assert_int_equal(st.tec, 130u);
    assert_int_equal(st.rec, 7u);
    assert_int_equal(st.bus_off_count, 0u);
    assert_int_equal(st.have, ECU_CAN_STATS_RX_DROPPED | ECU_CAN_STATS_ERR_STATE | ECU_CAN_STATS_ERR_COUNT |
                                  ECU_CAN_STATS_ERR_DETAIL);
    /* bus-off: counted, the state reported, TEC saturates at 255 */
    mcan.esr = CAN_ESR_EWGF | CAN_ESR_EPVF | CAN_ESR_BOFF | (255u << CAN_ESR_TEC_SHIFT);
    assert_int_equal(hal.can_stats(hal.ctx, &st), ECU_HAL_OK);
    assert_int_equal(st.bus_off, 1u);
    assert_int_equal(st.error_passive, 0u);
    assert_int_equal(st.bus_off_count, 1u);
    assert_int_equal(st.tec, 255u);
    assert_int_equal(hal.can_stats(hal.ctx, NULL), ECU_HAL_ERR_ARG);
}

/* Diagnostics page 5 on the STM32: the clock stm32_clock_init found, through the HAL's clock_state.
 * Each case sets which oscillators the RCC model lets start (RM0090 6.3.1 HSERDY/PLLRDY, 6.3.3 SWS). */
static void clock_case(int hse, int pll, int sw, uint8_t source, uint8_t fail, uint32_t sysclk_hz)
{
    ecu_clock_state_t ck;
    model_reset();
    mrcc.hse_works = hse;
    mrcc.pll_works = pll;
    mrcc.switch_works = sw;
    assert_int_equal(stm32_board_init(&board, &hal, 1), 0);
    assert_non_null(hal.clock_state);
    memset(&ck, 0xA5, sizeof ck);
    assert_int_equal(hal.clock_state(hal.ctx, &ck), ECU_HAL_OK);
    assert_int_equal(ck.source, source);
    assert_int_equal(ck.fail, fail);
    assert_int_equal(ck.sysclk_hz, sysclk_hz);
}

static void test_clock_state_through_the_hal(void **state)
{
    ecu_clock_state_t ck;
    stm32_clock_t bad;
    (void)state;
    clock_case(1, 1, 1, ECU_CLOCK_NOMINAL, 0u, 168000000u);
    clock_case(0, 1, 1, ECU_CLOCK_FALLBACK_FULL, ECU_CLOCK_FAIL_OSC, 168000000u);
    clock_case(1, 0, 1, ECU_CLOCK_FALLBACK_SLOW, ECU_CLOCK_FAIL_PLL, 16000000u);
    clock_case(0, 0, 0, ECU_CLOCK_FALLBACK_SLOW, ECU_CLOCK_FAIL_OSC | ECU_CLOCK_FAIL_PLL, 16000000u);
    clock_case(1, 1, 0, ECU_CLOCK_FALLBACK_SLOW, ECU_CLOCK_FAIL_SWITCH, 16000000u);
    assert_int_equal(hal.clock_state(hal.ctx, NULL), ECU_HAL_ERR_ARG);
    assert_int_equal(hal.clock_state(NULL, &ck), ECU_HAL_ERR_ARG);
    /* a source the driver does not know is reported as not measured, not as nominal */
    memset(&bad, 0, sizeof bad);
    bad.source = 7u;
    assert_int_equal(stm32_clock_state(&bad, &ck), ECU_HAL_OK);
    assert_int_equal(ck.source, ECU_CLOCK_NOT_MEASURED);
}

static void test_can_absent(void **state)
{
    ecu_can_frame_t f;
    (void)state;
    init_nominal();
    memset(&f, 0, sizeof f);
    assert_int_equal(hal.can_send(hal.ctx, &f), ECU_HAL_ERR); /* not started */
    mcan.inak_set_delay = UINT32_MAX;                      /* QEMU: INAK never sets */
    assert_int_equal(stm32_board_can_start(&board, 1u), BXCAN_ERR_INIT_TIMEOUT);
    assert_int_equal(hal.can_send(hal.ctx, &f), ECU_HAL_ERR);
    assert_int_equal(hal.can_recv(hal.ctx, &f), ECU_HAL_ERR_EMPTY);
    assert_int_equal(stm32_board_can_start(&board, 0u), BXCAN_ERR_ARG); /* node 0 does not exist */
}

/* Issue 27 item 3: a reset the port made after a fault is reported as that fault (the .noinit
 * record), not as a normal software reset; the reset pin, brown-out and low-power resets are
 * not a power-on; a power-on ignores the (lost) RAM. */
static void test_reset_cause_should_name_faults_and_every_non_power_on_reset(void **state)
{
    ecu_reset_cause_t c;
    static const uint32_t causes[3] = { ECU_RESET_FAULT, ECU_RESET_STACK, ECU_RESET_CLOCK };
    uint32_t i;
    (void)state;
    for (i = 0; i < 3u; i++) {
        stm32_fault_note(&stm32_fault_rec, causes[i], 3u, 0x08001234u, SCB_CFSR_MSTKERR, 0x20000100u);
        init_with_csr(RCC_CSR_SFTRSTF | RCC_CSR_PINRSTF); /* SYSRESETREQ */
        assert_int_equal(hal.reset_cause(hal.ctx, &c), ECU_HAL_OK);
        assert_int_equal(c, causes[i]);
        assert_int_equal(board.fault_exc, 3u);
        assert_int_equal(board.fault_pc, 0x08001234u);
        init_with_csr(RCC_CSR_SFTRSTF | RCC_CSR_PINRSTF); /* the record was taken: a plain software reset */
        assert_int_equal(hal.reset_cause(hal.ctx, &c), ECU_HAL_OK);
        assert_int_equal(c, ECU_RESET_SOFTWARE);
    }
    /* a corrupted record is no record */
    stm32_fault_note(&stm32_fault_rec, ECU_RESET_FAULT, 3u, 0u, 0u, 0u);
    stm32_fault_rec.pc ^= 1u;
    init_with_csr(RCC_CSR_SFTRSTF | RCC_CSR_PINRSTF);
    assert_int_equal(hal.reset_cause(hal.ctx, &c), ECU_HAL_OK);
    assert_int_equal(c, ECU_RESET_SOFTWARE);
    /* a power-on: whatever the RAM holds */
    stm32_fault_note(&stm32_fault_rec, ECU_RESET_STACK, 4u, 0u, 0u, 0u);
    init_with_csr(RCC_CSR_PORRSTF | RCC_CSR_BORRSTF | RCC_CSR_PINRSTF);
    assert_int_equal(hal.reset_cause(hal.ctx, &c), ECU_HAL_OK);
    assert_int_equal(c, ECU_RESET_POWER_ON);
    /* the reset pin alone, a brown-out alone: not a power-on */
    init_with_csr(RCC_CSR_PINRSTF);
    assert_int_equal(hal.reset_cause(hal.ctx, &c), ECU_HAL_OK);
    assert_int_equal(c, ECU_RESET_OTHER);
    init_with_csr(RCC_CSR_BORRSTF | RCC_CSR_PINRSTF);
    assert_int_equal(hal.reset_cause(hal.ctx, &c), ECU_HAL_OK);
    assert_int_equal(c, ECU_RESET_OTHER);
}

/* The stack guard: MPU region 0 over the 512 bytes below the stack, no access, the default map
 * elsewhere, the configurable faults enabled; an SP in or below the guard is an overflow. */
static void test_stack_guard_should_be_armed_and_an_overflow_recognised(void **state)
{
    const uint32_t guard = 0x20000000u, limit = guard + 512u;
    uint32_t rasr;
    (void)state;
    model_reset();
    stm32_fault_arm(guard);
    assert_int_equal(model_mem_get(MPU_RNR), 0u);
    assert_int_equal(model_mem_get(MPU_RBAR), guard);
    rasr = model_mem_get(MPU_RASR);
    assert_int_equal((rasr >> 1) & 0x1Fu, 8u); /* SIZE + 1 = log2(512) */
    assert_int_equal((rasr >> 24) & 7u, 0u);   /* AP: no access */
    assert_true((rasr & MPU_RASR_ENABLE) != 0u);
    assert_int_equal(model_mem_get(MPU_CTRL), MPU_CTRL_ENABLE | MPU_CTRL_PRIVDEFENA);
    assert_int_equal(model_mem_get(SCB_SHCSR) & (7u << 16), 7u << 16);
    assert_int_equal(stm32_fault_classify(limit - 32u, 0u, limit), ECU_RESET_STACK);
    assert_int_equal(stm32_fault_classify(guard - 8u, 0u, limit), ECU_RESET_STACK);
    assert_int_equal(stm32_fault_classify(limit + 512u, SCB_CFSR_MSTKERR, limit), ECU_RESET_STACK);
    assert_int_equal(stm32_fault_classify(limit + 512u, 0u, limit), ECU_RESET_FAULT);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test_setup(test_reset_cause, setup),
        cmocka_unit_test_setup(test_reset_cause_should_name_faults_and_every_non_power_on_reset, setup),
        cmocka_unit_test_setup(test_stack_guard_should_be_armed_and_an_overflow_recognised, setup),
        cmocka_unit_test_setup(test_feed_through_the_hal, setup),
        cmocka_unit_test_setup(test_time_and_store_unmounted, setup),
        cmocka_unit_test_setup(test_can_through_the_hal, setup),
        cmocka_unit_test_setup(test_can_stats_through_the_hal, setup),
        cmocka_unit_test_setup(test_clock_state_through_the_hal, setup),
        cmocka_unit_test_setup(test_can_absent, setup),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
