/*
 * Register models of the STM32F405 peripherals (reg_model.h), from RM0090:
 * bxCAN 32.4 (modes), 32.7 (functional description), 32.9 (registers);
 * flash interface 3.5 (unlock, program, erase), 3.9 (registers); RCC 6.3;
 * IWDG 21.4.
 */
#include "reg_model.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "stm32_reg.h"
#include "stm32_startup.h"
#include "stm32f405.h"

model_can_t mcan;
model_flash_t mflash;
model_rcc_t mrcc;
model_iwdg_t miwdg;
model_cpu_t mcpu;
model_io_at_flash_t mioflash;
model_resets_t mreset;
model_time_t mtime;
static void io_at_flash(void);

/* ---- plain memory --------------------------------------------------------------- */
#define MEM_SLOTS 1024u
static uintptr_t mem_addr[MEM_SLOTS];
static uint32_t mem_val[MEM_SLOTS];
static uint32_t mem_n;

uint32_t model_mem_get(uintptr_t addr)
{
    uint32_t i;
    for (i = 0; i < mem_n; i++) {
        if (mem_addr[i] == addr) {
            return mem_val[i];
        }
    }
    return 0u;
}

void model_mem_set(uintptr_t addr, uint32_t v)
{
    uint32_t i;
    for (i = 0; i < mem_n; i++) {
        if (mem_addr[i] == addr) {
            mem_val[i] = v;
            return;
        }
    }
    if (mem_n < MEM_SLOTS) {
        mem_addr[mem_n] = addr;
        mem_val[mem_n] = v;
        mem_n++;
    } else {
        fprintf(stderr, "reg_model: out of memory slots\n");
        abort();
    }
}

void model_reset(void)
{
    memset(&mcan, 0, sizeof mcan);
    mcan.base = STM32_CAN1_BASE;
    mcan.mcr = 0x00010002u; /* reset values (32.9.2): DBF, SLEEP */
    mcan.msr = 0x00000C02u; /* SLAK */
    mcan.btr = 0x01230000u;
    mcan.fmr = 0x2A1C0E01u; /* FINIT */
    mcan.inak_set_delay = 3u;
    mcan.inak_clear_delay = 5u;
    memset(&mflash, 0, sizeof mflash);
    memset(mflash.mem, 0xFF, sizeof mflash.mem);
    mflash.locked = 1u;
    mflash.rng = 12345u;
    memset(&mrcc, 0, sizeof mrcc);
    memset(&miwdg, 0, sizeof miwdg);
    miwdg.rlr = 0xFFFu; /* reset values (21.4.3) */
    memset(&mtime, 0, sizeof mtime);
    memset(&mcpu, 0, sizeof mcpu);
    memset(&mioflash, 0, sizeof mioflash);
    memset(&mreset, 0, sizeof mreset);
    mem_n = 0u;
}

/* ---- bxCAN ------------------------------------------------------------------------ */
static uint32_t can_tsr(void)
{
    uint32_t v = mcan.tsr, m, code = 0u, found = 0u;
    for (m = 0; m < 3u; m++) {
        if (!mcan.busy[m]) {
            v |= CAN_TSR_TME(m);
            if (!found) {
                code = m;
                found = 1u;
            }
        }
    }
    return v | (code << 24);
}

uint32_t model_can_tx_id(uint32_t m)
{
    return (mcan.tir[m] >> 21) & 0x7FFu;
}

void model_can_complete(uint32_t m, int ok, int alst, int terr)
{
    mcan.busy[m] = 0u;
    mcan.tsr |= CAN_TSR_RQCP(m);
    if (ok) {
        mcan.tsr |= CAN_TSR_TXOK(m);
    }
    if (alst) {
        mcan.tsr |= CAN_TSR_ALST(m);
    }
    if (terr) {
        mcan.tsr |= CAN_TSR_TERR(m);
    }
}

void model_can_rx(const ecu_can_frame_t *f)
{
    if (mcan.fifo_n >= 3u) {
        mcan.fovr = 1u; /* RFLM = 0: the new frame overwrites the last one (32.7.5) */
        mcan.fifo[2] = *f;
        return;
    }
    mcan.fifo[mcan.fifo_n++] = *f;
    mcan.full = (mcan.fifo_n == 3u);
}

static int can_rd(uint32_t off, uint32_t *v)
{
    const ecu_can_frame_t *h = &mcan.fifo[0];
    if (off >= 0x240u && off < 0x240u + 8u * 28u) {
        const uint32_t i = (off - 0x240u) / 8u;
        *v = ((off & 4u) != 0u) ? mcan.fr2[i] : mcan.fr1[i];
        return 1;
    }
    switch (off) {
    case 0x000: *v = mcan.mcr; return 1;
    case 0x004:
        mcan.msr_reads_since++;
        if ((mcan.mcr & CAN_MCR_INRQ) != 0u && (mcan.msr & CAN_MSR_INAK) == 0u &&
            mcan.inak_set_delay != UINT32_MAX && mcan.msr_reads_since >= mcan.inak_set_delay) {
            mcan.msr |= CAN_MSR_INAK;
        }
        if ((mcan.mcr & CAN_MCR_INRQ) == 0u && (mcan.msr & CAN_MSR_INAK) != 0u &&
            mcan.inak_clear_delay != UINT32_MAX && mcan.msr_reads_since >= mcan.inak_clear_delay) {
            mcan.msr &= ~CAN_MSR_INAK;
        }
        *v = mcan.msr;
        return 1;
    case 0x008: *v = can_tsr(); return 1;
    case 0x00C: *v = mcan.fifo_n | (mcan.full << 3) | (mcan.fovr << 4); return 1;
    case 0x010: *v = 0u; return 1;
    case 0x014: *v = mcan.ier; return 1;
    case 0x018: *v = mcan.esr; return 1;
    case 0x01C: *v = mcan.btr; return 1;
    case 0x1B0:
        *v = mcan.fifo_n == 0u ? 0u : (h->ext ? (h->id << 3) | CAN_TIR_IDE : h->id << 21) | (h->rtr ? CAN_TIR_RTR : 0u);
        return 1;
    case 0x1B4: *v = mcan.fifo_n == 0u ? 0u : h->len; return 1;
    case 0x1B8:
        *v = (uint32_t)h->data[0] | ((uint32_t)h->data[1] << 8) | ((uint32_t)h->data[2] << 16) | ((uint32_t)h->data[3] << 24);
        return 1;
    case 0x1BC:
        *v = (uint32_t)h->data[4] | ((uint32_t)h->data[5] << 8) | ((uint32_t)h->data[6] << 16) | ((uint32_t)h->data[7] << 24);
        return 1;
    case 0x200: *v = mcan.fmr; return 1;
    case 0x204: *v = mcan.fm1r; return 1;
    case 0x20C: *v = mcan.fs1r; return 1;
    case 0x214: *v = mcan.ffa1r; return 1;
    case 0x21C: *v = mcan.fa1r; return 1;
    default: break;
    }
    if (off >= 0x180u && off < 0x1B0u) {
        const uint32_t m = (off - 0x180u) / 16u, r = (off - 0x180u) % 16u;
        *v = r == 0u ? mcan.tir[m] : r == 4u ? mcan.tdtr[m] : r == 8u ? mcan.tdlr[m] : mcan.tdhr[m];
        return 1;
    }
    return 0;
}

static int can_wr(uint32_t off, uint32_t v)
{
    const int finit = (mcan.fmr & CAN_FMR_FINIT) != 0u;
    if (off >= 0x240u && off < 0x240u + 8u * 28u) {
        const uint32_t i = (off - 0x240u) / 8u;
        /* 32.9.4: a bank's registers change only with FINIT set or the bank inactive */
        if (!finit && (mcan.fa1r & (1u << i)) != 0u) {
            mcan.filter_write_outside_finit++;
            return 1;
        }
        if ((off & 4u) != 0u) {
            mcan.fr2[i] = v;
        } else {
            mcan.fr1[i] = v;
        }
        return 1;
    }
    switch (off) {
    case 0x000:
        mcan.mcr = v;
        mcan.msr_reads_since = 0u;
        if ((v & CAN_MCR_SLEEP) == 0u) {
            mcan.msr &= ~CAN_MSR_SLAK;
        }
        return 1;
    case 0x004: mcan.msr &= ~(v & 0x1Cu); return 1; /* ERRI, WKUI, SLAKI: rc_w1 */
    case 0x008: {
        uint32_t m;
        for (m = 0; m < 3u; m++) {
            if ((v & CAN_TSR_RQCP(m)) != 0u) {
                mcan.tsr &= ~(0xFu << (8u * m));
            }
            /* 32.7.1: an abort of a pending mailbox is done at once: empty, RQCP without TXOK */
            if ((v & CAN_TSR_ABRQ(m)) != 0u && mcan.busy[m]) {
                mcan.busy[m] = 0u;
                mcan.tsr = (mcan.tsr & ~(0xFu << (8u * m))) | CAN_TSR_RQCP(m);
                mcan.aborts++;
            }
        }
        return 1;
    }
    case 0x00C:
        if ((v & CAN_RFR_RFOM) != 0u && mcan.fifo_n > 0u) {
            memmove(&mcan.fifo[0], &mcan.fifo[1], 2u * sizeof mcan.fifo[0]);
            mcan.fifo_n--;
            mcan.full = 0u;
            mcan.rfom_count++;
        }
        if ((v & CAN_RFR_FOVR) != 0u) {
            mcan.fovr = 0u;
        }
        if ((v & CAN_RFR_FULL) != 0u) {
            mcan.full = 0u;
        }
        return 1;
    case 0x014: mcan.ier = v; return 1;
    case 0x018: mcan.esr = (mcan.esr & ~0x70u) | (v & 0x70u); return 1; /* only LEC is writable */
    case 0x01C:
        if ((mcan.msr & CAN_MSR_INAK) == 0u) {
            mcan.btr_write_outside_init++; /* 32.9.2: BTR can be written only in initialisation mode */
        } else {
            mcan.btr = v;
        }
        return 1;
    case 0x200: mcan.fmr = v; return 1;
    case 0x204:
    case 0x20C:
    case 0x214:
        if (!finit) {
            mcan.filter_write_outside_finit++;
            return 1;
        }
        if (off == 0x204u) {
            mcan.fm1r = v;
        } else if (off == 0x20Cu) {
            mcan.fs1r = v;
        } else {
            mcan.ffa1r = v;
        }
        return 1;
    case 0x21C: mcan.fa1r = v; return 1;
    default: break;
    }
    if (off >= 0x180u && off < 0x1B0u) {
        const uint32_t m = (off - 0x180u) / 16u, r = (off - 0x180u) % 16u;
        if (r == 0u) {
            mcan.tir[m] = v & ~CAN_TIR_TXRQ;
            if ((v & CAN_TIR_TXRQ) != 0u) {
                if (mcan.busy[m]) {
                    fprintf(stderr, "reg_model: TXRQ on a busy mailbox %u\n", (unsigned)m);
                    abort();
                }
                mcan.busy[m] = 1u;
                if (mcan.tx_n < 64u) {
                    mcan.tx_order[mcan.tx_n++] = m;
                }
            }
        } else if (r == 4u) {
            mcan.tdtr[m] = v;
        } else if (r == 8u) {
            mcan.tdlr[m] = v;
        } else {
            mcan.tdhr[m] = v;
        }
        return 1;
    }
    return 0;
}

/* ---- flash -------------------------------------------------------------------------- */
static uint32_t rnd(void)
{
    mflash.rng = mflash.rng * 1103515245u + 12345u;
    return mflash.rng;
}

void model_flash_power_on(void)
{
    mflash.dead = 0u;
    mflash.cut_at = 0u;
    mflash.locked = 1u;
    mflash.key_state = 0u;
    mflash.bus_error = 0u;
    mflash.cr = 0u;
    mflash.sr = 0u;
    mflash.busy_reads = 0u;
}

static int flash_in(uintptr_t a)
{
    return a >= MODEL_FLASH_BASE && a < MODEL_FLASH_BASE + 2u * MODEL_FLASH_SECTOR;
}

static void flash_erase(uint32_t snb)
{
    uint32_t *sec, i;
    if (snb != 1u && snb != 2u) {
        fprintf(stderr, "reg_model: erase of sector %u, outside the store\n", (unsigned)snb);
        abort();
    }
    sec = &mflash.mem[(snb - 1u) * (MODEL_FLASH_SECTOR / 4u)];
    io_at_flash();
    mflash.ops++;
    mflash.erases++;
    if (mflash.cut_at != 0u && mflash.ops == mflash.cut_at) {
        /* cut during the erase: some words erased, some not, some half */
        for (i = 0; i < MODEL_FLASH_SECTOR / 4u; i++) {
            const uint32_t r = rnd() % 3u;
            sec[i] = r == 0u ? 0xFFFFFFFFu : r == 1u ? sec[i] : (sec[i] | rnd());
        }
        mflash.dead = 1u;
        return;
    }
    for (i = 0; i < MODEL_FLASH_SECTOR / 4u; i++) {
        sec[i] = 0xFFFFFFFFu;
    }
    mflash.busy_reads = 5u;
    mflash.sr |= FLASH_SR_EOP;
}

static void flash_program(uintptr_t a, uint32_t v)
{
    uint32_t *w = &mflash.mem[(a - MODEL_FLASH_BASE) / 4u];
    if (mflash.locked || (mflash.cr & FLASH_CR_PG) == 0u) {
        mflash.program_without_pg++;
        mflash.sr |= FLASH_SR_PGSERR;
        return;
    }
    if ((mflash.cr & FLASH_CR_PSIZE_MASK) != FLASH_CR_PSIZE_X32 || (a & 3u) != 0u) {
        mflash.program_bad_psize++;
        mflash.sr |= FLASH_SR_PGPERR;
        return;
    }
    io_at_flash();
    mflash.ops++;
    if (*w != 0xFFFFFFFFu) {
        mflash.program_not_erased++; /* erase before program */
    }
    if (mflash.cut_at != 0u && mflash.ops == mflash.cut_at) {
        *w &= v | rnd(); /* half programmed: some of the bits cleared */
        mflash.dead = 1u;
        return;
    }
    if (mflash.worn_addr != 0u && a == mflash.worn_addr) {
        mflash.busy_reads = 2u;
        mflash.sr |= FLASH_SR_EOP; /* worn out: nothing changes, the read-back finds it */
        return;
    }
    *w &= v; /* programming only clears bits */
    mflash.busy_reads = 2u;
    mflash.sr |= FLASH_SR_EOP;
}

static int flash_rd(uintptr_t a, uint32_t *v)
{
    if (flash_in(a)) {
        mflash.reads++;
        *v = mflash.mem[(a - MODEL_FLASH_BASE) / 4u];
        return 1;
    }
    switch (a) {
    case FLASH_CR: *v = mflash.cr | (mflash.locked ? FLASH_CR_LOCK : 0u); return 1;
    case FLASH_SR:
        if (mflash.busy_reads > 0u && !mflash.dead) {
            mflash.busy_reads--;
            *v = mflash.sr | FLASH_SR_BSY;
        } else {
            *v = mflash.sr;
        }
        return 1;
    default: return 0;
    }
}

static int flash_wr(uintptr_t a, uint32_t v)
{
    if (mflash.dead) {
        return flash_in(a) || a == FLASH_CR || a == FLASH_SR || a == FLASH_KEYR;
    }
    if (flash_in(a)) {
        flash_program(a, v);
        return 1;
    }
    switch (a) {
    case FLASH_KEYR:
        /* 3.5.1: KEY1 then KEY2; a wrong sequence locks until the next reset */
        if (mflash.bus_error) {
            return 1;
        }
        if (mflash.key_state == 0u && v == FLASH_KEY1) {
            mflash.key_state = 1u;
        } else if (mflash.key_state == 1u && v == FLASH_KEY2) {
            mflash.key_state = 0u;
            mflash.locked = 0u;
        } else {
            mflash.bus_error = 1u;
        }
        return 1;
    case FLASH_CR:
        if (mflash.locked) {
            mflash.write_while_locked++;
            return 1;
        }
        if ((v & FLASH_CR_LOCK) != 0u) {
            mflash.locked = 1u;
        }
        mflash.cr = v & ~(FLASH_CR_LOCK | FLASH_CR_STRT);
        if ((v & FLASH_CR_STRT) != 0u && (v & FLASH_CR_SER) != 0u) {
            if ((mflash.sr & FLASH_SR_BSY) != 0u || mflash.busy_reads != 0u) {
                mflash.sr |= FLASH_SR_PGSERR;
            } else {
                flash_erase((v & FLASH_CR_SNB_MASK) >> 3);
            }
        }
        return 1;
    case FLASH_SR: mflash.sr &= ~v; return 1; /* rc_w1 */
    default: return 0;
    }
}

/* ---- RCC ------------------------------------------------------------------------------ */
static int rcc_rd(uintptr_t a, uint32_t *v)
{
    switch (a) {
    case RCC_CR: {
        mrcc.cr_accesses++;
        uint32_t r = mrcc.cr & ~(RCC_CR_HSIRDY | RCC_CR_HSERDY | RCC_CR_PLLRDY);
        if ((mrcc.cr & RCC_CR_HSION) != 0u) {
            r |= RCC_CR_HSIRDY;
        }
        if ((mrcc.cr & RCC_CR_HSEON) != 0u && mrcc.hse_works) {
            r |= RCC_CR_HSERDY;
        }
        if ((mrcc.cr & RCC_CR_HSEON) != 0u) {
            mrcc.hse_reads++;
        }
        if ((mrcc.cr & RCC_CR_PLLON) != 0u && mrcc.pll_works) {
            r |= RCC_CR_PLLRDY;
        }
        *v = r;
        return 1;
    }
    case RCC_PLLCFGR: *v = mrcc.pllcfgr; return 1;
    case RCC_CFGR: {
        const uint32_t sw = mrcc.cfgr & RCC_CFGR_SW_MASK;
        uint32_t sws = 0u;
        if (sw == RCC_CFGR_SW_PLL && mrcc.switch_works && (mrcc.cr & RCC_CR_PLLON) != 0u && mrcc.pll_works) {
            sws = RCC_CFGR_SWS_PLL;
        }
        *v = (mrcc.cfgr & ~RCC_CFGR_SWS_MASK) | sws;
        return 1;
    }
    case RCC_CSR: *v = mrcc.csr; return 1;
    case RCC_CIR: *v = mrcc.cir; return 1;
    default: return 0;
    }
}

static int rcc_wr(uintptr_t a, uint32_t v)
{
    switch (a) {
    case RCC_CR:
        mrcc.cr_accesses++;
        mrcc.cr = v;
        return 1;
    case RCC_PLLCFGR: mrcc.pllcfgr = v; return 1;
    case RCC_CFGR: mrcc.cfgr = v; return 1;
    case RCC_CSR:
        if ((v & RCC_CSR_RMVF) != 0u) {
            mrcc.csr &= 0x00FFFFFFu; /* clears the reset flags */
        }
        mrcc.csr = (mrcc.csr & 0xFF000000u) | (v & 0x00FFFFFFu);
        return 1;
    case RCC_CIR:
        if ((v & RCC_CIR_CSSC) != 0u) {
            mrcc.cir &= ~RCC_CIR_CSSF; /* 6.3.4: CSSC clears CSSF */
        }
        mrcc.cir = (mrcc.cir & RCC_CIR_CSSF) | (v & 0x00003F00u); /* the interrupt enables */
        return 1;
    default: return 0;
    }
}

/* ---- IWDG ------------------------------------------------------------------------------- */
static int iwdg_wr(uintptr_t a, uint32_t v)
{
    switch (a) {
    case IWDG_KR:
        if (v == IWDG_KEY_RELOAD) {
            miwdg.reloads++;
            miwdg.reload_ns = mtime.ns;
        } else if (v == IWDG_KEY_START) {
            miwdg.starts++;
            if (!miwdg.running) {
                miwdg.running = 1u;
                miwdg.reload_ns = mtime.ns;
                miwdg.rcc_cr_at_start = mrcc.cr_accesses;
            }
        } else if (v == IWDG_KEY_ACCESS) {
            miwdg.unlocks++;
        }
        return 1;
    case IWDG_PR: miwdg.pr = v; return 1;
    case IWDG_RLR: miwdg.rlr = v; return 1;
    default: return 0;
    }
}

/* ---- interrupt mask, WFI -------------------------------------------------------------------- */
void model_irq_raise(void (*isr)(void))
{
    mcpu.isr = isr;
    if (mcpu.masked) {
        mcpu.pending = 1u;
    } else {
        isr();
    }
}

void stm32_model_irq(int on)
{
    mcpu.masked = on ? 0 : 1;
    if (on && mcpu.pending != 0u) {
        mcpu.pending = 0u;
        mcpu.isr();
    }
}

void stm32_model_wfi(void)
{
    mcpu.wfi_calls++;
    if (mcpu.pending != 0u) {
        mcpu.wfi_woken++; /* B1.5.19: a pending interrupt wakes WFI even with PRIMASK set */
    } else {
        mcpu.wfi_slept++;
    }
}

/* the DAC and the drive enable at a flash operation (board.h: DAC1 PA4, enable PB12) */
static void io_at_flash(void)
{
    const uint32_t code = model_mem_get(DAC_DHR12R1) & 0xFFFu;
    const uint32_t off = code > 2048u ? code - 2048u : 2048u - code;
    const uint32_t dac_on = (model_mem_get(DAC_CR) & DAC_CR_EN1) != 0u;
    const uint32_t drive_on = (model_mem_get(GPIO_ODR(GPIO_BASE(1u))) & (1u << 12)) != 0u;
    mioflash.ops++;
    if (off != 0u || !dac_on || drive_on) {
        mioflash.moving++;
    }
    if (off > mioflash.dac_max_off) {
        mioflash.dac_max_off = off;
    }
}

/* ---- GPIO BSRR: sets and resets ODR bits (RM0090 8.4.7) ----------------------------------- */
static int gpio_wr(uintptr_t a, uint32_t v)
{
    uint32_t port;
    for (port = 0; port < 9u; port++) {
        const uint32_t b = GPIO_BASE(port);
        if (a == GPIO_BSRR(b)) {
            model_mem_set(GPIO_ODR(b), (model_mem_get(GPIO_ODR(b)) | (v & 0xFFFFu)) & ~(v >> 16));
            return 1;
        }
    }
    return 0;
}

/* ---- resets --------------------------------------------------------------------------------- */
static void model_sysreset(void)
{
    mreset.sysresetreq++;
    mrcc.csr |= RCC_CSR_SFTRSTF | RCC_CSR_PINRSTF; /* 6.3.21: a software reset sets both */
    if (mreset.to == NULL) {
        fprintf(stderr, "reg_model: unexpected reset (SYSRESETREQ)\n");
        abort();
    }
    longjmp(*mreset.to, 1);
}

static int scb_wr(uintptr_t a, uint32_t v)
{
    if (a == SCB_AIRCR && (v & 0xFFFF0000u) == 0x05FA0000u && (v & (1u << 2)) != 0u) {
        model_sysreset(); /* B3.2.6: with VECTKEY, SYSRESETREQ resets the MCU */
    }
    return 0;
}

/* startup.c is not built for the host: its two services as the product has them (the weak
 * stm32_fatal: SYSRESETREQ, which the model turns into the reset) */
void stm32_fatal(uint32_t exception)
{
    mreset.fatal_exc = exception;
    STM32_WR(SCB_AIRCR, SCB_AIRCR_SYSRESETREQ);
    fprintf(stderr, "reg_model: SYSRESETREQ did not reset\n");
    abort();
}

void stm32_stack_range(uint32_t *limit, uint32_t *top)
{
    *limit = MODEL_STACK_LIMIT;
    *top = MODEL_STACK_TOP;
}

/* ---- model time and the IWDG countdown ------------------------------------------------------- */
uint64_t model_iwdg_timeout_ns(void)
{
    const uint64_t lsi = miwdg.lsi_hz != 0u ? miwdg.lsi_hz : 32000u;
    return ((uint64_t)(miwdg.rlr & 0xFFFu) + 1u) * (4u << (miwdg.pr & 7u)) * 1000000000u / lsi;
}

static void model_time(uintptr_t addr)
{
    if (addr >= mtime.slow_lo && addr < mtime.slow_hi) {
        mtime.ns += mtime.slow_ns;
    }
    if (miwdg.running && mtime.ns - miwdg.reload_ns >= model_iwdg_timeout_ns()) {
        /* 21.3.1: the counter reached 0: a reset, IWDGRSTF (and PINRSTF: the reset drives NRST) */
        miwdg.running = 0u;
        mreset.iwdg++;
        mreset.iwdg_ns = mtime.ns;
        mrcc.csr |= RCC_CSR_IWDGRSTF | RCC_CSR_PINRSTF;
        if (mreset.to == NULL) {
            fprintf(stderr, "reg_model: unexpected reset (IWDG)\n");
            abort();
        }
        longjmp(*mreset.to, 1);
    }
}

/* ---- dispatch ---------------------------------------------------------------------------- */
uint32_t stm32_model_rd(uintptr_t addr)
{
    uint32_t v = 0u;
    model_time(addr);
    if (addr >= STM32_CAN1_BASE && addr < STM32_CAN1_BASE + 0x400u && can_rd((uint32_t)(addr - STM32_CAN1_BASE), &v)) {
        return v;
    }
    if (flash_rd(addr, &v) || rcc_rd(addr, &v)) {
        return v;
    }
    if (addr == IWDG_SR) {
        return 0u;
    }
    return model_mem_get(addr);
}

void stm32_model_wr(uintptr_t addr, uint32_t value)
{
    model_time(addr);
    if (addr >= STM32_CAN1_BASE && addr < STM32_CAN1_BASE + 0x400u && can_wr((uint32_t)(addr - STM32_CAN1_BASE), value)) {
        return;
    }
    if (flash_wr(addr, value) || rcc_wr(addr, value) || iwdg_wr(addr, value) || gpio_wr(addr, value) ||
        scb_wr(addr, value)) {
        return;
    }
    model_mem_set(addr, value);
}
