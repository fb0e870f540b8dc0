/*
 * Register models of the STM32F405 peripherals the port's drivers use,
 * written from RM0090 (sections in reg_model.c).  The drivers are built with
 * -DSTM32_REG_MODEL, so every STM32_RD/STM32_WR of theirs lands in
 * stm32_model_rd/stm32_model_wr here.
 *
 *   bxCAN (32)       the INRQ/INAK and sleep handshakes with programmable delays
 *                    (or never), BTR and filters writable only where the manual
 *                    allows (violations counted), three TX mailboxes that a test
 *                    completes (TXOK, ALST, TERR), RX FIFO 0 of three frames with
 *                    FMP, FULL, FOVR and RFOM, ESR set by the test
 *   flash (3)        KEYR unlock sequence, LOCK, SR with BSY, erase of a sector
 *                    and 32-bit programming of the store's sectors 1-2, with
 *                    erase-before-program and PSIZE checks, and a power cut at a
 *                    chosen operation (the operation is left half done, every
 *                    later write is lost)
 *   RCC (6)          HSERDY, PLLRDY and SWS that follow their enables, or never
 *   RCC_CIR (6.3.4)  CSSF set by the test (the crystal failed), cleared by CSSC
 *   IWDG (21)        the key register (start, reloads, unlock), PR, RLR, and the countdown
 *                    on the model's time: at 0 it resets (IWDGRSTF, a longjmp like SYSRESETREQ)
 *   time             model time advances only at the accesses of a range the test slows
 *                    down (a wait that hangs): mtime
 *   SCB_AIRCR        SYSRESETREQ with its key: a reset (a longjmp to model_resets_t.to)
 *   everything else  plain memory (GPIO, TIM, DAC, NVIC, ...)
 */
#ifndef REG_MODEL_H
#define REG_MODEL_H

#include <setjmp.h>
#include <stdint.h>

#include "hal.h"

void model_reset(void);

/* ---- bxCAN ---- */
typedef struct {
    uint32_t base;
    uint32_t mcr, msr, btr, ier, esr, fmr, fm1r, fs1r, ffa1r, fa1r;
    uint32_t fr1[28], fr2[28];
    /* handshake: INAK follows INRQ after this many MSR reads; UINT32_MAX: never */
    uint32_t inak_set_delay, inak_clear_delay, msr_reads_since;
    /* violations of the manual's rules */
    uint32_t btr_write_outside_init, filter_write_outside_finit;
    /* TX mailboxes */
    uint32_t tir[3], tdtr[3], tdlr[3], tdhr[3];
    uint32_t tsr;                 /* RQCP/TXOK/ALST/TERR bits (TME computed from busy) */
    uint32_t busy[3];
    uint32_t tx_order[64];        /* mailbox numbers in the order their TXRQ was set */
    uint32_t tx_n;
    uint32_t aborts;              /* mailboxes emptied by ABRQ */
    /* RX FIFO 0 */
    ecu_can_frame_t fifo[3];
    uint32_t fifo_n, fovr, full, rfom_count;
} model_can_t;
extern model_can_t mcan;
/* a frame arrives in FIFO 0 (FOVR when three are waiting) */
void model_can_rx(const ecu_can_frame_t *f);
/* mailbox m finishes: ok -> TXOK, else ALST/TERR as given */
void model_can_complete(uint32_t m, int ok, int alst, int terr);
/* the identifier of mailbox m as the driver wrote it (standard ids) */
uint32_t model_can_tx_id(uint32_t m);

/* ---- flash ---- */
#define MODEL_FLASH_BASE 0x08004000u
#define MODEL_FLASH_SECTOR 0x4000u   /* sectors 1 and 2: 16 KiB each */
typedef struct {
    uint32_t mem[2 * MODEL_FLASH_SECTOR / 4u];
    uint32_t cr, sr, locked, key_state, bus_error;
    uint32_t busy_reads;          /* SR reads left with BSY */
    uint32_t ops;                 /* erases + word programs done (or begun) */
    uint32_t cut_at;              /* 0: never; n: the n-th operation is cut */
    uint32_t dead;                /* the power is gone: writes are lost */
    uint32_t program_not_erased;  /* erase-before-program violations */
    uint32_t program_bad_psize, program_without_pg, write_while_locked, erases;
    uint32_t rng;
    uint32_t reads;               /* word reads of the array (the store's scan) */
    uintptr_t worn_addr;          /* != 0: a worn word that programs no bit (the read-back fails) */
} model_flash_t;
extern model_flash_t mflash;
void model_flash_power_on(void); /* a restart after a cut: the memory stays, the interface resets */

/* ---- RCC ---- */
typedef struct {
    uint32_t cr, pllcfgr, cfgr, csr, cir;
    uint32_t cr_accesses;         /* reads and writes of RCC_CR (the clock start-up) */
    int hse_works, pll_works, switch_works;
    uint32_t hse_reads;           /* reads of RCC_CR with HSEON before HSERDY */
} model_rcc_t;
extern model_rcc_t mrcc;

/* ---- IWDG ---- */
typedef struct {
    uint32_t reloads, starts, unlocks, pr, rlr;
    uint32_t running;             /* started (it cannot be stopped, 21.3.2) */
    uint64_t reload_ns;           /* model time of the start or the last reload */
    uint32_t lsi_hz;              /* the LSI of this part (17..47 kHz, DS8626); 0: 32 kHz */
    uint32_t rcc_cr_at_start;     /* RCC_CR accesses before the start (0: before the clock's start-up) */
} model_iwdg_t;
extern model_iwdg_t miwdg;

/* ---- resets: the port's SYSRESETREQ (stm32_fatal -> stm32_system_reset, as in the product) ----
 * A test sets `to` (setjmp) before the code that may reset; the reset sets the reset flags the
 * hardware sets in RCC_CSR (SFTRSTF, PINRSTF) and returns there with 1.  With `to` NULL a reset
 * aborts the test.  The rest of the model stays as the reset found it, for the test to check. */
typedef struct {
    jmp_buf *to;                  /* where a reset lands */
    uint32_t sysresetreq;         /* SYSRESETREQ writes */
    uint32_t fatal_exc;           /* the exception number stm32_fatal was given */
    uint32_t iwdg;                /* IWDG expiries */
    uint64_t iwdg_ns;             /* model time of the last one */
} model_resets_t;

/* ---- model time: each access to [slow_lo, slow_hi) costs slow_ns (a wait that lasts) ---- */
typedef struct {
    uint64_t ns;                  /* model time */
    uintptr_t slow_lo, slow_hi;   /* the slow range (empty: time stands still) */
    uint32_t slow_ns;             /* ns per access there */
} model_time_t;
extern model_time_t mtime;
/* the IWDG's timeout as the model counts it: (RLR + 1) x 4 x 2^PR / LSI [ns] */
uint64_t model_iwdg_timeout_ns(void);
extern model_resets_t mreset;
/* the stack stm32_stack_range reports (sections.ld: a 512-byte guard, then the 2 KiB stack) */
#define MODEL_STACK_LIMIT 0x20000200u
#define MODEL_STACK_TOP 0x20000A00u

/* ---- interrupt mask and WFI (STM32_IRQ_OFF/ON, STM32_WFI of the drivers) ---- */
typedef struct {
    int masked;                   /* PRIMASK */
    void (*isr)(void);            /* the interrupt a test raises (model_irq_raise) */
    uint32_t pending;             /* raised while masked: runs at the unmask */
    uint32_t wfi_calls, wfi_woken; /* WFIs; of them, woken at once by a pending interrupt */
    uint32_t wfi_slept;           /* WFIs that slept to the next interrupt (none pending) */
} model_cpu_t;
extern model_cpu_t mcpu;
/* an interrupt: runs now, or (masked) when the mask is lifted */
void model_irq_raise(void (*isr)(void));

/* ---- what the DAC and the drive enable showed at each flash operation ---- */
typedef struct {
    uint32_t ops;                 /* flash operations (erase or program) seen */
    uint32_t moving;              /* of them, with the DAC not at mid-scale or the drive enabled */
    uint32_t dac_max_off;         /* largest |DAC code - 2048| seen at a flash operation */
} model_io_at_flash_t;
extern model_io_at_flash_t mioflash;

/* plain memory for every other address */
uint32_t model_mem_get(uintptr_t addr);
void model_mem_set(uintptr_t addr, uint32_t v);

#endif /* REG_MODEL_H */
