/*
 * bxCAN driver (bxcan.h), RM0090 32.
 */
#include "bxcan.h"

#include <string.h>

#include "stm32_reg.h"
#include "stm32f405.h"

static void update_state(bxcan_t *c);

/* ---- bit timing (RM0090 32.7.7) ----------------------------------------------- */
int bxcan_timing(uint32_t pclk_hz, uint32_t bitrate, bxcan_timing_t *t)
{
    uint32_t tq, best_err = 0xFFFFFFFFu;
    int found = 0;
    if (t == 0 || bitrate == 0u || pclk_hz == 0u) {
        return BXCAN_ERR_ARG;
    }
    /* from the finest resolution down: ties keep the larger number of quanta */
    for (tq = 25u; tq >= 8u; tq--) {
        uint32_t brp, ts2;
        if (pclk_hz % (bitrate * tq) != 0u) {
            continue;
        }
        brp = pclk_hz / (bitrate * tq);
        if (brp < 1u || brp > 1024u) {
            continue;
        }
        /* the two TS2 around tq / 8 (87.5 %): 1..8 tq, TS1 = tq - 1 - TS2 in 1..16 */
        for (ts2 = tq / 8u; ts2 <= tq / 8u + 1u; ts2++) {
            const uint32_t ts1 = tq - 1u - ts2;
            uint32_t sp, err;
            if (ts2 < 1u || ts2 > 8u || ts1 < 1u || ts1 > 16u) {
                continue;
            }
            sp = (1000u * (1u + ts1) + tq / 2u) / tq;
            err = sp > 875u ? sp - 875u : 875u - sp;
            if (err < best_err) {
                best_err = err;
                t->brp = brp;
                t->tq = tq;
                t->ts1 = ts1;
                t->ts2 = ts2;
                t->sjw = 1u;
                t->sample_permille = sp;
                found = 1;
            }
        }
    }
    if (!found) {
        return BXCAN_ERR_TIMING;
    }
    t->btr = ((t->sjw - 1u) << CAN_BTR_SJW_SHIFT) | ((t->ts2 - 1u) << CAN_BTR_TS2_SHIFT) |
             ((t->ts1 - 1u) << CAN_BTR_TS1_SHIFT) | (t->brp - 1u);
    return BXCAN_OK;
}

/* ---- init ------------------------------------------------------------------------ */
static int wait_inak(uint32_t base, uint32_t want, uint32_t polls)
{
    uint32_t i;
    for (i = 0; i < polls; i++) {
        if ((STM32_RD(CAN_MSR(base)) & CAN_MSR_INAK) == want) {
            return 1;
        }
    }
    return 0;
}

/* 16-bit filter word of a standard data frame id (RM0090 32.7.4, Figure 342): STID at 15:5 */
static uint32_t filt16(uint32_t id)
{
    return (id & 0x7FFu) << 5;
}

int bxcan_init(bxcan_t *c, uint32_t base, uint32_t pclk_hz, uint32_t bitrate, const uint32_t *ids, uint32_t n_ids,
               uint32_t polls)
{
    bxcan_timing_t tm;
    uint32_t bank, nbanks, i;
    if (c == 0 || ids == 0 || n_ids == 0u || n_ids > BXCAN_MAX_IDS) {
        return BXCAN_ERR_ARG;
    }
    for (i = 0; i < n_ids; i++) {
        if (ids[i] > 0x7FFu) {
            return BXCAN_ERR_ARG;
        }
    }
    if (bxcan_timing(pclk_hz, bitrate, &tm) != BXCAN_OK) {
        return BXCAN_ERR_TIMING;
    }
    memset(c, 0, sizeof *c);
    c->base = base;
    /* 32.4.1: leave sleep mode and request initialisation */
    STM32_WR(CAN_MCR(base), CAN_MCR_INRQ);
    if (!wait_inak(base, CAN_MSR_INAK, polls)) {
        return BXCAN_ERR_INIT_TIMEOUT;
    }
    /* automatic bus-off management, transmit by identifier, automatic retransmission,
       FIFO not locked (a new frame overwrites the oldest: FOVR counts it), debug freeze off */
    STM32_WR(CAN_MCR(base), CAN_MCR_INRQ | CAN_MCR_ABOM);
    STM32_WR(CAN_BTR(base), tm.btr);
    /* filters: init mode, banks 0.. in 16-bit list mode, FIFO 0, active */
    nbanks = (n_ids + 3u) / 4u;
    STM32_WR(CAN_FMR(base), STM32_RD(CAN_FMR(base)) | CAN_FMR_FINIT);
    STM32_WR(CAN_FA1R(base), 0u);
    for (bank = 0; bank < nbanks; bank++) {
        uint32_t w[4], k;
        for (k = 0; k < 4u; k++) {
            const uint32_t j = 4u * bank + k;
            w[k] = filt16(ids[j < n_ids ? j : 4u * bank]); /* unused slots repeat the bank's first id */
        }
        STM32_WR(CAN_FR1(base, bank), w[0] | (w[1] << 16));
        STM32_WR(CAN_FR2(base, bank), w[2] | (w[3] << 16));
    }
    STM32_WR(CAN_FM1R(base), (1u << nbanks) - 1u); /* list mode */
    STM32_WR(CAN_FS1R(base), 0u);                  /* 16-bit scale */
    STM32_WR(CAN_FFA1R(base), 0u);                 /* FIFO 0 */
    STM32_WR(CAN_FA1R(base), (1u << nbanks) - 1u);
    STM32_WR(CAN_FMR(base), STM32_RD(CAN_FMR(base)) & ~CAN_FMR_FINIT);
    STM32_WR(CAN_IER(base), CAN_IER_TMEIE | CAN_IER_FMPIE0 | CAN_IER_FOVIE0 | CAN_IER_EWGIE | CAN_IER_EPVIE |
                                CAN_IER_BOFIE | CAN_IER_ERRIE);
    /* leave initialisation: normal mode once 11 recessive bits are seen */
    STM32_WR(CAN_MCR(base), CAN_MCR_ABOM);
    if (!wait_inak(base, 0u, polls)) {
        return BXCAN_ERR_LEAVE_TIMEOUT;
    }
    return BXCAN_OK;
}

/* ---- transmit -------------------------------------------------------------------- */
static int id_in_mailbox(const bxcan_t *c, uint32_t id)
{
    uint32_t m;
    for (m = 0; m < 3u; m++) {
        if (c->mb_busy[m] && c->mb_id[m] == id) {
            return 1;
        }
    }
    return 0;
}

static uint32_t frame_key(const ecu_can_frame_t *f)
{
    /* the bus's priority: lower identifier first; a standard id before an extended one with its base */
    return f->ext ? (((f->id >> 18) & 0x7FFu) << 19) | (1u << 18) | (f->id & 0x3FFFFu) : (f->id & 0x7FFu) << 19;
}

/* Move queued frames into free mailboxes (interrupts masked by the caller). */
static void fill_mailboxes(bxcan_t *c)
{
    uint32_t m, i;
    for (m = 0; m < 3u; m++) {
        const ecu_can_frame_t *f = 0;
        uint32_t tir, k;
        if (c->mb_busy[m] || (STM32_RD(CAN_TSR(c->base)) & CAN_TSR_TME(m)) == 0u) {
            continue;
        }
        for (i = 0; i < c->txq_n; i++) {
            if (!id_in_mailbox(c, c->txq[i].id)) {
                f = &c->txq[i];
                break;
            }
        }
        if (f == 0) {
            return;
        }
        STM32_WR(CAN_TDTR(c->base, m), f->len);
        STM32_WR(CAN_TDLR(c->base, m), (uint32_t)f->data[0] | ((uint32_t)f->data[1] << 8) |
                                           ((uint32_t)f->data[2] << 16) | ((uint32_t)f->data[3] << 24));
        STM32_WR(CAN_TDHR(c->base, m), (uint32_t)f->data[4] | ((uint32_t)f->data[5] << 8) |
                                           ((uint32_t)f->data[6] << 16) | ((uint32_t)f->data[7] << 24));
        tir = f->ext ? ((f->id & 0x1FFFFFFFu) << 3) | CAN_TIR_IDE : (f->id & 0x7FFu) << 21;
        if (f->rtr) {
            tir |= CAN_TIR_RTR;
        }
        c->mb_busy[m] = 1u;
        c->mb_id[m] = f->id;
        c->mb_frame[m] = *f;
        c->mb_seq[m] = c->txq_seq[i];
        c->mb_abort[m] = 0u;
        STM32_WR(CAN_TIR(c->base, m), tir | CAN_TIR_TXRQ);
        /* remove entry i */
        for (k = i; k + 1u < c->txq_n; k++) {
            c->txq[k] = c->txq[k + 1u];
            c->txq_seq[k] = c->txq_seq[k + 1u];
        }
        c->txq_n--;
    }
}

/* Insert f (arrival number seq) by priority, after the entries of a higher priority and the older
 * ones of the same (interrupts masked by the caller; the queue has room). */
static void queue_insert(bxcan_t *c, const ecu_can_frame_t *f, uint32_t seq)
{
    const uint32_t key = frame_key(f);
    uint32_t i, k;
    for (i = 0; i < c->txq_n; i++) {
        const uint32_t ki = frame_key(&c->txq[i]);
        if (ki > key || (ki == key && (int32_t)(c->txq_seq[i] - seq) > 0)) {
            break;
        }
    }
    for (k = c->txq_n; k > i; k--) {
        c->txq[k] = c->txq[k - 1u];
        c->txq_seq[k] = c->txq_seq[k - 1u];
    }
    c->txq[i] = *f;
    c->txq_seq[i] = seq;
    c->txq_n++;
}

/* With the three mailboxes busy and no abort under way: a queued frame that may go (no frame of
 * its id in a mailbox) and has a higher priority than the lowest-priority mailbox aborts it. */
static void preempt(bxcan_t *c)
{
    uint32_t m, worst = 0u, i;
    const ecu_can_frame_t *f = 0;
    for (m = 0; m < 3u; m++) {
        if (!c->mb_busy[m] || c->mb_abort[m] != 0u) {
            return;
        }
        if (frame_key(&c->mb_frame[m]) > frame_key(&c->mb_frame[worst])) {
            worst = m;
        }
    }
    for (i = 0; i < c->txq_n && f == 0; i++) {
        if (!id_in_mailbox(c, c->txq[i].id)) {
            f = &c->txq[i];
        }
    }
    if (f != 0 && c->txq_n < BXCAN_TXQ && frame_key(f) < frame_key(&c->mb_frame[worst])) {
        c->mb_abort[worst] = 1u;
        c->st.tx_preempted++;
        STM32_WR(CAN_TSR(c->base), CAN_TSR_ABRQ(worst)); /* RQCP without TXOK when done */
    }
}

int bxcan_send(bxcan_t *c, const ecu_can_frame_t *f)
{
    int rc = BXCAN_OK;
    if (c == 0 || f == 0 || f->len > 8u || (f->ext ? f->id > 0x1FFFFFFFu : f->id > 0x7FFu)) {
        return BXCAN_ERR_ARG;
    }
    STM32_IRQ_OFF();
    if (c->st.state == BXCAN_BUS_OFF) {
        /* leaving bus-off raises no status interrupt: look whether ABOM has recovered */
        update_state(c);
    }
    if (c->st.state == BXCAN_BUS_OFF) {
        c->st.tx_busoff_drop++;
        rc = BXCAN_ERR_BUSOFF;
    } else if (c->txq_n >= BXCAN_TXQ) {
        c->st.tx_queue_full++;
        rc = BXCAN_ERR_FULL;
    } else {
        /* after every entry of the same or a higher priority: FIFO among equals */
        queue_insert(c, f, c->seq++);
        c->st.tx_queued++;
        fill_mailboxes(c);
        preempt(c);
    }
    STM32_IRQ_ON();
    return rc;
}

void bxcan_tx_isr(bxcan_t *c)
{
    const uint32_t tsr = STM32_RD(CAN_TSR(c->base));
    uint32_t m, clear = 0u;
    for (m = 0; m < 3u; m++) {
        if ((tsr & CAN_TSR_RQCP(m)) == 0u) {
            continue;
        }
        if ((tsr & CAN_TSR_TXOK(m)) != 0u) {
            c->st.tx_ok++; /* sent (also when it won the race against its abort) */
        } else if (c->mb_abort[m] == 1u && c->txq_n < BXCAN_TXQ) {
            queue_insert(c, &c->mb_frame[m], c->mb_seq[m]); /* preempted: sent later, in order */
        } else if (c->mb_abort[m] == 2u) {
            c->st.tx_busoff_drop++; /* stale after the bus-off */
        } else {
            c->st.tx_aborted++;
        }
        c->mb_abort[m] = 0u;
        if ((tsr & CAN_TSR_ALST(m)) != 0u) {
            c->st.tx_arb_lost++;
        }
        if ((tsr & CAN_TSR_TERR(m)) != 0u) {
            c->st.tx_errors++;
        }
        c->mb_busy[m] = 0u;
        clear |= CAN_TSR_RQCP(m); /* rc_w1: clears RQCP, TXOK, ALST, TERR of the mailbox */
    }
    if (clear != 0u) {
        STM32_WR(CAN_TSR(c->base), clear);
    }
    if (c->st.state != BXCAN_BUS_OFF) {
        fill_mailboxes(c);
        preempt(c);
    }
}

/* ---- receive ---------------------------------------------------------------------- */
void bxcan_rx0_isr(bxcan_t *c)
{
    uint32_t guard;
    for (guard = 0; guard < 3u && (STM32_RD(CAN_RF0R(c->base)) & CAN_RFR_FMP_MASK) != 0u; guard++) {
        const uint32_t rir = STM32_RD(CAN_RIR(c->base, 0u));
        const uint32_t rdtr = STM32_RD(CAN_RDTR(c->base, 0u));
        const uint32_t lo = STM32_RD(CAN_RDLR(c->base, 0u));
        const uint32_t hi = STM32_RD(CAN_RDHR(c->base, 0u));
        STM32_WR(CAN_RF0R(c->base), CAN_RFR_RFOM); /* release the output mailbox */
        c->st.rx_frames++;
        if (c->rx_n >= BXCAN_RXQ) {
            c->st.rx_ring_overflow++;
        } else {
            ecu_can_frame_t *f = &c->rxq[(c->rx_head + c->rx_n) % BXCAN_RXQ];
            uint32_t k;
            f->ext = (uint8_t)((rir & CAN_TIR_IDE) != 0u);
            f->rtr = (uint8_t)((rir & CAN_TIR_RTR) != 0u);
            f->id = f->ext ? (rir >> 3) & 0x1FFFFFFFu : (rir >> 21) & 0x7FFu;
            f->len = (uint8_t)((rdtr & 0xFu) > 8u ? 8u : (rdtr & 0xFu));
            for (k = 0; k < 4u; k++) {
                f->data[k] = (uint8_t)(lo >> (8u * k));
                f->data[4u + k] = (uint8_t)(hi >> (8u * k));
            }
            c->rx_n++;
        }
    }
    if ((STM32_RD(CAN_RF0R(c->base)) & CAN_RFR_FOVR) != 0u) {
        c->st.rx_fifo_overruns++;
        STM32_WR(CAN_RF0R(c->base), CAN_RFR_FOVR | CAN_RFR_FULL); /* rc_w1 */
    }
}

int bxcan_recv(bxcan_t *c, ecu_can_frame_t *f)
{
    int rc = BXCAN_ERR_EMPTY;
    if (c == 0 || f == 0) {
        return BXCAN_ERR_ARG;
    }
    STM32_IRQ_OFF();
    if (c->rx_n != 0u) {
        *f = c->rxq[c->rx_head];
        c->rx_head = (c->rx_head + 1u) % BXCAN_RXQ;
        c->rx_n--;
        rc = BXCAN_OK;
    }
    STM32_IRQ_ON();
    return rc;
}

/* ---- errors (RM0090 32.7.6, 32.9.2 CAN_ESR) --------------------------------------------- */
/* The state from CAN_ESR; entries and the return from bus-off counted. */
static void update_state(bxcan_t *c)
{
    const uint32_t esr = STM32_RD(CAN_ESR(c->base));
    const uint32_t lec = (esr >> CAN_ESR_LEC_SHIFT) & 0x7u;
    uint32_t state;
    c->st.tec = (esr >> CAN_ESR_TEC_SHIFT) & 0xFFu;
    c->st.rec = (esr >> CAN_ESR_REC_SHIFT) & 0xFFu;
    if (lec != 0u && lec != 7u) {
        c->st.bus_errors++;
        c->st.last_lec = lec;
        /* 7 is never set by the hardware: writing it shows whether the next error updates the code */
        STM32_WR(CAN_ESR(c->base), 7u << CAN_ESR_LEC_SHIFT);
    }
    if ((esr & CAN_ESR_BOFF) != 0u) {
        state = BXCAN_BUS_OFF;
    } else if ((esr & CAN_ESR_EPVF) != 0u) {
        state = BXCAN_ERROR_PASSIVE;
    } else if ((esr & CAN_ESR_EWGF) != 0u) {
        state = BXCAN_ERROR_WARNING;
    } else {
        state = BXCAN_ERROR_ACTIVE;
    }
    if (state != c->st.state) {
        if (state == BXCAN_BUS_OFF) {
            c->st.busoff_entries++;
            /* the queued frames and the pending mailboxes are stale by the time the bus is
             * back: flush the queue, abort the mailboxes (counted when they complete) */
            uint32_t m, abrq = 0u;
            c->st.tx_busoff_drop += c->txq_n;
            c->txq_n = 0u;
            for (m = 0; m < 3u; m++) {
                if (c->mb_busy[m]) {
                    c->mb_abort[m] = 2u;
                    abrq |= CAN_TSR_ABRQ(m);
                }
            }
            if (abrq != 0u) {
                STM32_WR(CAN_TSR(c->base), abrq);
            }
        } else if (c->st.state == BXCAN_BUS_OFF) {
            c->st.busoff_recoveries++;
        }
        if (state == BXCAN_ERROR_PASSIVE && c->st.state < BXCAN_ERROR_PASSIVE) {
            c->st.passive_entries++;
        }
        if (state == BXCAN_ERROR_WARNING && c->st.state < BXCAN_ERROR_WARNING) {
            c->st.warning_entries++;
        }
        c->st.state = state;
    }
}

void bxcan_sce_isr(bxcan_t *c)
{
    update_state(c);
    STM32_WR(CAN_MSR(c->base), CAN_MSR_ERRI); /* rc_w1 */
}

int bxcan_stats(bxcan_t *c, bxcan_stats_t *out)
{
    if (c == NULL || out == NULL) {
        return BXCAN_ERR_ARG;
    }
    STM32_IRQ_OFF();
    update_state(c); /* TEC and REC move without an interrupt: read them now */
    *out = c->st;
    STM32_IRQ_ON();
    return BXCAN_OK;
}
