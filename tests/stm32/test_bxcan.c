/*
 * bxCAN driver (firmware/port/stm32f405/bxcan.c) against the register model
 * of tests/stm32/reg_model.c.
 *
 * The bit-timing references are independent of the driver: the reference
 * manual's formula (RM0090 32.7.7), evaluated here on the register value the
 * driver produced, and a table of CAN_BTR values for a 42 MHz APB1 clock
 * worked out by hand from that formula with the rule bxcan.h states (the
 * sample point nearest 87.5 %, then the most time quanta): 42 MHz / 125 k =
 * 336 = 21 x 16 tq (1 + 13 + 2: 87.5 %); 42 MHz / 250 k = 168 = 21 x 8 tq
 * (1 + 6 + 1: 87.5 %; 14 tq would give 85.7 %); 500 k: 84 = 6 x 14 tq and
 * 1 M: 42 = 3 x 14 tq (1 + 11 + 2: 85.7 %, the nearest 42 MHz allows).
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include <cmocka.h>

#include "bxcan.h"
#include "reg_model.h"
#include "stm32f405.h"

#define APB1_HZ 42000000u
/* the protocol's master ids for node 1 (firmware/can/assg.dbc: Command 257, Reference 289,
 * Setpoint 321, ParamRequest 353: the ids ecu_proto_filters(1) gives) */
static const uint32_t ids[4] = { 0x101u, 0x121u, 0x141u, 0x161u };

static bxcan_t can;

static int setup(void **state)
{
    (void)state;
    model_reset();
    return 0;
}

/* RM0090 32.7.7: bit rate = f_APB1 / ((BRP + 1) (1 + (TS1 + 1) + (TS2 + 1))), sample point after 1 + TS1 + 1 tq */
static void btr_decode(uint32_t btr, uint32_t pclk, double *rate, double *sp)
{
    const uint32_t brp = (btr & 0x3FFu) + 1u, ts1 = ((btr >> 16) & 0xFu) + 1u, ts2 = ((btr >> 20) & 0x7u) + 1u;
    *rate = (double)pclk / ((double)brp * (double)(1u + ts1 + ts2));
    *sp = (double)(1u + ts1) / (double)(1u + ts1 + ts2);
}

static void test_timing_known_good(void **state)
{
    static const struct {
        uint32_t rate, btr;
    } good[] = {
        { 125000u, 0x001C0014u },  /* 21 x 16 tq, 13 + 2: 87.5 % */
        { 250000u, 0x00050014u },  /* 21 x  8 tq,  6 + 1: 87.5 % */
        { 500000u, 0x001A0005u },  /*  6 x 14 tq, 11 + 2: 85.7 % */
        { 1000000u, 0x001A0002u }, /*  3 x 14 tq, 11 + 2: 85.7 % */
    };
    size_t i;
    (void)state;
    for (i = 0; i < sizeof good / sizeof good[0]; i++) {
        bxcan_timing_t t;
        double rate, sp;
        assert_int_equal(bxcan_timing(APB1_HZ, good[i].rate, &t), BXCAN_OK);
        assert_int_equal(t.btr, good[i].btr);
        btr_decode(t.btr, APB1_HZ, &rate, &sp);
        assert_true(rate == (double)good[i].rate);
        assert_true(sp >= 0.85 && sp <= 0.875);
        assert_int_equal(t.sjw, 1);
    }
}

static void test_timing_formula_other_clocks(void **state)
{
    static const uint32_t clocks[] = { 16000000u, 42000000u, 36000000u, 48000000u };
    static const uint32_t rates[] = { 125000u, 250000u, 500000u, 1000000u };
    size_t i, j;
    (void)state;
    for (i = 0; i < 4; i++) {
        for (j = 0; j < 4; j++) {
            bxcan_timing_t t;
            double rate, sp;
            assert_int_equal(bxcan_timing(clocks[i], rates[j], &t), BXCAN_OK);
            btr_decode(t.btr, clocks[i], &rate, &sp);
            assert_true(rate == (double)rates[j]);                 /* exact: no bit-rate error */
            assert_true(sp > 0.80 && sp < 0.93);                   /* near 87.5 % */
            assert_true(t.ts1 >= 1 && t.ts1 <= 16 && t.ts2 >= 1 && t.ts2 <= 8);
        }
    }
    /* 16 MHz (the HSI fallback): 1 Mbit/s in 16 tq, sample point exactly 87.5 % */
    {
        bxcan_timing_t t;
        assert_int_equal(bxcan_timing(16000000u, 1000000u, &t), BXCAN_OK);
        assert_int_equal(t.tq, 16);
        assert_int_equal(t.sample_permille, 875);
    }
    {
        bxcan_timing_t t;
        assert_int_equal(bxcan_timing(1000000u, 1000000u, &t), BXCAN_ERR_TIMING); /* 1 tq per bit: impossible */
        assert_int_equal(bxcan_timing(APB1_HZ, 0u, &t), BXCAN_ERR_ARG);
    }
}

static void test_init_handshake(void **state)
{
    (void)state;
    mcan.inak_set_delay = 4u;
    mcan.inak_clear_delay = 7u;
    assert_int_equal(bxcan_init(&can, STM32_CAN1_BASE, APB1_HZ, 500000u, ids, 4u, 100u), BXCAN_OK);
    assert_int_equal(mcan.btr, 0x001A0005u);          /* written in init mode, so it took */
    assert_int_equal(mcan.btr_write_outside_init, 0);
    assert_int_equal(mcan.filter_write_outside_finit, 0);
    assert_true((mcan.mcr & CAN_MCR_ABOM) != 0u);      /* automatic bus-off recovery */
    assert_true((mcan.mcr & (CAN_MCR_INRQ | CAN_MCR_SLEEP | CAN_MCR_TXFP | CAN_MCR_NART)) == 0u);
    assert_true((mcan.msr & CAN_MSR_INAK) == 0u);      /* back in normal mode */
    assert_true((mcan.fmr & CAN_FMR_FINIT) == 0u);
    assert_true((mcan.ier & (CAN_IER_FMPIE0 | CAN_IER_TMEIE | CAN_IER_BOFIE | CAN_IER_EPVIE | CAN_IER_ERRIE)) ==
                (CAN_IER_FMPIE0 | CAN_IER_TMEIE | CAN_IER_BOFIE | CAN_IER_EPVIE | CAN_IER_ERRIE));
}

static void test_init_timeouts(void **state)
{
    (void)state;
    /* INAK never comes: the wait gives up after exactly the bound */
    mcan.inak_set_delay = UINT32_MAX;
    mcan.msr_reads_since = 0u;
    assert_int_equal(bxcan_init(&can, STM32_CAN1_BASE, APB1_HZ, 500000u, ids, 4u, 50u), BXCAN_ERR_INIT_TIMEOUT);
    assert_int_equal(mcan.msr_reads_since, 50);
    /* the bus never goes idle: INAK stays set after INRQ is cleared */
    model_reset();
    mcan.inak_clear_delay = UINT32_MAX;
    assert_int_equal(bxcan_init(&can, STM32_CAN1_BASE, APB1_HZ, 500000u, ids, 4u, 50u), BXCAN_ERR_LEAVE_TIMEOUT);
    assert_int_equal(mcan.btr, 0x001A0005u); /* configured all the same */
    /* a bit rate the clock cannot make: nothing is touched */
    model_reset();
    assert_int_equal(bxcan_init(&can, STM32_CAN1_BASE, 1000000u, 1000000u, ids, 4u, 50u), BXCAN_ERR_TIMING);
    assert_int_equal(mcan.mcr, 0x00010002u);
}

static void test_filters(void **state)
{
    (void)state;
    assert_int_equal(bxcan_init(&can, STM32_CAN1_BASE, APB1_HZ, 500000u, ids, 4u, 100u), BXCAN_OK);
    /* RM0090 Figure 342, 16-bit list: STID[10:0] in bits 15:5 of each half, RTR = IDE = 0 */
    assert_int_equal(mcan.fr1[0], (0x101u << 5) | ((0x121u << 5) << 16));
    assert_int_equal(mcan.fr2[0], (0x141u << 5) | ((0x161u << 5) << 16));
    assert_int_equal(mcan.fm1r & 1u, 1u);  /* list mode */
    assert_int_equal(mcan.fs1r & 1u, 0u);  /* 16-bit scale */
    assert_int_equal(mcan.ffa1r & 1u, 0u); /* FIFO 0 */
    assert_int_equal(mcan.fa1r, 1u);       /* only bank 0 active */
    /* six ids take two banks; the unused slots repeat a bank's first id (no extra match) */
    {
        static const uint32_t six[6] = { 1u, 2u, 3u, 4u, 5u, 6u };
        model_reset();
        assert_int_equal(bxcan_init(&can, STM32_CAN1_BASE, APB1_HZ, 500000u, six, 6u, 100u), BXCAN_OK);
        assert_int_equal(mcan.fa1r, 3u);
        assert_int_equal(mcan.fr1[1], (5u << 5) | ((6u << 5) << 16));
        assert_int_equal(mcan.fr2[1], (5u << 5) | ((5u << 5) << 16));
    }
    {
        static const uint32_t bad[1] = { 0x800u };
        assert_int_equal(bxcan_init(&can, STM32_CAN1_BASE, APB1_HZ, 500000u, bad, 1u, 100u), BXCAN_ERR_ARG);
    }
}

static ecu_can_frame_t frame(uint32_t id, uint8_t tag)
{
    ecu_can_frame_t f;
    memset(&f, 0, sizeof f);
    f.id = id;
    f.len = 2u;
    f.data[0] = tag;
    f.data[1] = (uint8_t)(id & 0xFFu);
    return f;
}

static void test_mailbox_order(void **state)
{
    ecu_can_frame_t f;
    (void)state;
    assert_int_equal(bxcan_init(&can, STM32_CAN1_BASE, APB1_HZ, 500000u, ids, 4u, 100u), BXCAN_OK);
    f = frame(0x300u, 1u);
    assert_int_equal(bxcan_send(&can, &f), BXCAN_OK);
    f = frame(0x100u, 2u);
    assert_int_equal(bxcan_send(&can, &f), BXCAN_OK);
    f = frame(0x200u, 3u);
    assert_int_equal(bxcan_send(&can, &f), BXCAN_OK);
    /* the three mailboxes are full: the next ones wait in the queue, by priority */
    f = frame(0x100u, 4u); /* same id as mailbox 1: must not overtake it */
    assert_int_equal(bxcan_send(&can, &f), BXCAN_OK);
    f = frame(0x050u, 5u);
    assert_int_equal(bxcan_send(&can, &f), BXCAN_OK);
    assert_int_equal(mcan.tx_n, 3);
    assert_int_equal(model_can_tx_id(0), 0x300u);
    assert_int_equal(model_can_tx_id(1), 0x100u);
    assert_int_equal(model_can_tx_id(2), 0x200u);
    assert_int_equal(can.txq_n, 2);
    /* 0x050 outranks every mailbox: the lowest-priority one (0x300, mailbox 0) is aborted ... */
    assert_int_equal(mcan.aborts, 1u);
    assert_int_equal(can.st.tx_preempted, 1u);
    bxcan_tx_isr(&can);
    /* ... 0x050 takes it, 0x300 waits in the queue behind the second 0x100 */
    assert_int_equal(mcan.tx_n, 4);
    assert_int_equal(model_can_tx_id(0), 0x050u);
    assert_int_equal(mcan.tdlr[0] & 0xFFu, 5u);
    assert_int_equal(can.txq_n, 2);
    assert_int_equal(can.st.tx_aborted, 0u); /* a preemption is not a failed transmission */
    /* mailbox 2 (0x200) completes: the second 0x100 still waits for the first, 0x300 goes */
    model_can_complete(2u, 1, 0, 0);
    bxcan_tx_isr(&can);
    assert_int_equal(mcan.tx_n, 5);
    assert_int_equal(model_can_tx_id(2), 0x300u);
    assert_int_equal(mcan.tdlr[2] & 0xFFu, 1u);
    assert_int_equal(can.txq_n, 1);
    /* mailbox 1 (the first 0x100) completes after a lost arbitration: now the second goes */
    model_can_complete(1u, 1, 1, 0);
    bxcan_tx_isr(&can);
    assert_int_equal(mcan.tx_n, 6);
    assert_int_equal(model_can_tx_id(mcan.tx_order[5]), 0x100u);
    assert_int_equal(mcan.tdlr[mcan.tx_order[5]] & 0xFFu, 4u);
    assert_int_equal(mcan.tdtr[mcan.tx_order[5]] & 0xFu, 2u);
    assert_int_equal(can.st.tx_ok, 2);
    assert_int_equal(can.st.tx_arb_lost, 1);
    assert_int_equal((mcan.tsr & 0xFFFFFFu), 0u); /* every completion flag cleared (rc_w1) */
    /* a frame of a lower priority than every mailbox aborts nothing */
    f = frame(0x7F0u, 6u);
    assert_int_equal(bxcan_send(&can, &f), BXCAN_OK);
    assert_int_equal(mcan.aborts, 1u);
}

static void test_queue_full(void **state)
{
    uint32_t i;
    ecu_can_frame_t f;
    (void)state;
    assert_int_equal(bxcan_init(&can, STM32_CAN1_BASE, APB1_HZ, 500000u, ids, 4u, 100u), BXCAN_OK);
    for (i = 0; i < 3u + BXCAN_TXQ; i++) {
        f = frame(0x10u + i, (uint8_t)i);
        assert_int_equal(bxcan_send(&can, &f), BXCAN_OK);
    }
    f = frame(0x7FFu, 0u);
    assert_int_equal(bxcan_send(&can, &f), BXCAN_ERR_FULL);
    assert_int_equal(can.st.tx_queue_full, 1);
    f.id = 0x800u;
    assert_int_equal(bxcan_send(&can, &f), BXCAN_ERR_ARG);
}

static void test_rx_fifo_release(void **state)
{
    ecu_can_frame_t f, g;
    uint32_t i;
    (void)state;
    assert_int_equal(bxcan_init(&can, STM32_CAN1_BASE, APB1_HZ, 500000u, ids, 4u, 100u), BXCAN_OK);
    for (i = 0; i < 4u; i++) { /* the fourth overruns the three-frame FIFO */
        f = frame(0x101u, (uint8_t)(10u + i));
        f.len = 8u;
        f.data[7] = (uint8_t)(0xA0u + i);
        model_can_rx(&f);
    }
    bxcan_rx0_isr(&can);
    assert_int_equal(mcan.rfom_count, 3);  /* every frame released */
    assert_int_equal(mcan.fifo_n, 0);
    assert_int_equal(mcan.fovr, 0);        /* the overrun flag cleared ... */
    assert_int_equal(can.st.rx_fifo_overruns, 1); /* ... and counted */
    assert_int_equal(can.st.rx_frames, 3);
    assert_int_equal(bxcan_recv(&can, &g), BXCAN_OK);
    assert_int_equal(g.id, 0x101u);
    assert_int_equal(g.len, 8);
    assert_int_equal(g.data[0], 10);
    assert_int_equal(g.data[7], 0xA0);
    assert_int_equal(bxcan_recv(&can, &g), BXCAN_OK);
    assert_int_equal(g.data[0], 11);
    assert_int_equal(bxcan_recv(&can, &g), BXCAN_OK);
    assert_int_equal(g.data[0], 13); /* the overrun replaced the third frame (RFLM = 0) */
    assert_int_equal(bxcan_recv(&can, &g), BXCAN_ERR_EMPTY);
    /* an extended frame */
    f = frame(0x1ABCDEFu, 1u);
    f.ext = 1u;
    model_can_rx(&f);
    bxcan_rx0_isr(&can);
    assert_int_equal(bxcan_recv(&can, &g), BXCAN_OK);
    assert_int_equal(g.ext, 1);
    assert_int_equal(g.id, 0x1ABCDEFu);
}

static void test_error_states_and_busoff(void **state)
{
    ecu_can_frame_t f = frame(0x181u, 1u);
    (void)state;
    assert_int_equal(bxcan_init(&can, STM32_CAN1_BASE, APB1_HZ, 500000u, ids, 4u, 100u), BXCAN_OK);
    /* error warning, then error passive (TEC 130), with a stuff error */
    mcan.esr = CAN_ESR_EWGF | (100u << CAN_ESR_TEC_SHIFT) | (1u << CAN_ESR_LEC_SHIFT);
    bxcan_sce_isr(&can);
    assert_int_equal(can.st.state, BXCAN_ERROR_WARNING);
    assert_int_equal(can.st.warning_entries, 1);
    assert_int_equal(can.st.bus_errors, 1);
    assert_int_equal(can.st.last_lec, 1);
    assert_int_equal((mcan.esr >> CAN_ESR_LEC_SHIFT) & 7u, 7u);
    mcan.esr = CAN_ESR_EWGF | CAN_ESR_EPVF | (130u << CAN_ESR_TEC_SHIFT) | (7u << CAN_ESR_LEC_SHIFT);
    bxcan_sce_isr(&can);
    assert_int_equal(can.st.state, BXCAN_ERROR_PASSIVE);
    assert_int_equal(can.st.passive_entries, 1);
    assert_int_equal(can.st.tec, 130);
    assert_int_equal(can.st.bus_errors, 1); /* LEC 7: no new error */
    assert_int_equal(bxcan_send(&can, &f), BXCAN_OK); /* error passive still sends */
    /* bus-off: frames are refused and the queue is flushed */
    f.id = 0x182u;
    assert_int_equal(bxcan_send(&can, &f), BXCAN_OK);
    f.id = 0x183u;
    assert_int_equal(bxcan_send(&can, &f), BXCAN_OK);
    f.id = 0x184u;
    assert_int_equal(bxcan_send(&can, &f), BXCAN_OK); /* mailboxes full: queued */
    assert_int_equal(can.txq_n, 1);
    mcan.esr = CAN_ESR_EWGF | CAN_ESR_EPVF | CAN_ESR_BOFF | (255u << CAN_ESR_TEC_SHIFT);
    bxcan_sce_isr(&can);
    assert_int_equal(can.st.state, BXCAN_BUS_OFF);
    assert_int_equal(can.st.busoff_entries, 1);
    assert_int_equal(can.txq_n, 0);
    assert_int_equal(can.st.tx_busoff_drop, 1);
    /* the three pending mailboxes are aborted too: nothing stale goes out after the recovery */
    assert_int_equal(mcan.busy[0] + mcan.busy[1] + mcan.busy[2], 0u);
    bxcan_tx_isr(&can); /* their completions: counted as dropped in bus-off, nothing refilled */
    assert_int_equal(can.st.tx_busoff_drop, 4);
    assert_int_equal(can.st.tx_aborted, 0);
    assert_int_equal(mcan.tx_n, 3);
    assert_int_equal(bxcan_send(&can, &f), BXCAN_ERR_BUSOFF);
    assert_int_equal(can.st.tx_busoff_drop, 5);
    /* ABOM recovered after 128 x 11 recessive bits; no interrupt says so: the next send sees it */
    mcan.esr = 0u;
    assert_int_equal(bxcan_send(&can, &f), BXCAN_OK);
    assert_int_equal(mcan.tx_n, 4); /* only the new frame */
    assert_int_equal(model_can_tx_id(mcan.tx_order[3]), 0x184u);
    assert_int_equal(can.st.state, BXCAN_ERROR_ACTIVE);
    assert_int_equal(can.st.busoff_recoveries, 1);
    assert_int_equal(can.st.busoff_entries, 1);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test_setup(test_timing_known_good, setup),
        cmocka_unit_test_setup(test_timing_formula_other_clocks, setup),
        cmocka_unit_test_setup(test_init_handshake, setup),
        cmocka_unit_test_setup(test_init_timeouts, setup),
        cmocka_unit_test_setup(test_filters, setup),
        cmocka_unit_test_setup(test_mailbox_order, setup),
        cmocka_unit_test_setup(test_queue_full, setup),
        cmocka_unit_test_setup(test_rx_fifo_release, setup),
        cmocka_unit_test_setup(test_error_states_and_busoff, setup),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
