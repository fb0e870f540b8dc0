/*
 * HAL of the MPS2 AN386 port (hal_mps2.h).
 */
#include "hal_mps2.h"

#include <string.h>

#include "board_io.h"
#include "mps2_an386.h"
#include "semihost.h"

/* ---- time base: SysTick ---------------------------------------------------- */
static volatile uint32_t systick_us;      /* microseconds at the last SysTick interrupt */
static volatile uint32_t systick_pending; /* periods not yet taken by the main loop */
static uint32_t systick_period_us;
static uint32_t systick_reload;

void SysTick_Handler(void)
{
    systick_us += systick_period_us;
    systick_pending++;
}

int mps2_timebase_start(uint32_t period_us)
{
    const uint32_t per_us = MPS2_SYSCLK_HZ / 1000000u;
    if (period_us == 0u || (uint64_t)period_us * per_us > 0x1000000u) {
        return ECU_HAL_ERR_ARG;
    }
    systick_period_us = period_us;
    systick_reload = period_us * per_us - 1u;
    MPS2_REG(MPS2_SYST_CSR) = 0u;
    MPS2_REG(MPS2_SYST_RVR) = systick_reload;
    MPS2_REG(MPS2_SYST_CVR) = 0u;
    /* SysTick at the lowest priority: the control loop runs in thread mode */
    MPS2_REG(MPS2_SCB_SHPR3) = (MPS2_REG(MPS2_SCB_SHPR3) & 0x00FFFFFFu) | 0xC0000000u;
    MPS2_REG(MPS2_SYST_CSR) = MPS2_SYST_CSR_CLKSOURCE | MPS2_SYST_CSR_TICKINT | MPS2_SYST_CSR_ENABLE;
    return ECU_HAL_OK;
}

uint32_t mps2_ticks_pending(void)
{
    uint32_t n;
    __asm__ volatile("cpsid i" ::: "memory");
    n = systick_pending;
    systick_pending = 0u;
    __asm__ volatile("cpsie i" ::: "memory");
    return n;
}

void mps2_wait_for_interrupt(void)
{
    __asm__ volatile("wfi" ::: "memory");
}

static int mps2_time_us(void *ctx, uint32_t *now_us)
{
    uint32_t base, cvr;
    (void)ctx;
    if (now_us == 0) {
        return ECU_HAL_ERR_ARG;
    }
    do {
        base = systick_us;
        cvr = MPS2_REG(MPS2_SYST_CVR);
    } while (base != systick_us);
    *now_us = base + (systick_reload - cvr) / (MPS2_SYSCLK_HZ / 1000000u);
    return ECU_HAL_OK;
}

/* ---- watchdog: CMSDK APB watchdog; its interrupt is the NMI -------------- */
/* Survives a reset (not in .bss: the startup code does not clear it). */
__attribute__((section(".noinit"))) static uint32_t reset_marker;
#define MARKER_WATCHDOG 0x57444F47u /* "WDOG" */

void NMI_Handler(void);
void NMI_Handler(void)
{
    /* first timeout: the loop missed its feeds; the second timeout resets the MCU */
    reset_marker = MARKER_WATCHDOG;
}

static uint32_t wdog_load;

int mps2_watchdog_start(uint32_t timeout_ms)
{
    if (timeout_ms == 0u) {
        return ECU_HAL_OK;
    }
    /* interrupt after one LOAD period, reset after the second */
    wdog_load = (MPS2_SYSCLK_HZ / 1000u) * timeout_ms / 2u;
    MPS2_REG(MPS2_WDOG_LOCK) = MPS2_WDOG_UNLOCK_KEY;
    MPS2_REG(MPS2_WDOG_LOAD) = wdog_load;
    MPS2_REG(MPS2_WDOG_CTRL) = 0x3u; /* INTEN | RESEN */
    MPS2_REG(MPS2_WDOG_LOCK) = 0u;
    return ECU_HAL_OK;
}

static int mps2_wdg_feed(void *ctx)
{
    (void)ctx;
    if (wdog_load != 0u) {
        MPS2_REG(MPS2_WDOG_LOCK) = MPS2_WDOG_UNLOCK_KEY;
        MPS2_REG(MPS2_WDOG_INTCLR) = 1u; /* clears the interrupt and reloads the counter */
        MPS2_REG(MPS2_WDOG_LOCK) = 0u;
    }
    return ECU_HAL_OK;
}

static int mps2_reset_cause(void *ctx, ecu_reset_cause_t *cause)
{
    (void)ctx;
    if (cause == 0) {
        return ECU_HAL_ERR_ARG;
    }
    *cause = (reset_marker == MARKER_WATCHDOG) ? ECU_RESET_WATCHDOG : ECU_RESET_POWER_ON;
    reset_marker = 0u;
    return ECU_HAL_OK;
}

/* ---- non-volatile store ------------------------------------------------------ */
/* above the FLASH region of both images (product.ld 32 KiB, product-m0.ld 64 KiB): at 0x8000 the
 * M0+ image, 35.7 KiB, had its code under the store */
#define NV_BASE 0x00010000u
#define NV_PAGES 12u /* ECU_PAGE_COUNT */
#define NV_PAGE_SIZE 256u

static uint8_t *nv_page(uint32_t page)
{
    return (uint8_t *)(uintptr_t)(NV_BASE + page * NV_PAGE_SIZE);
}

static int mps2_nv_read(void *ctx, uint32_t page, void *buf, uint32_t len)
{
    const uint8_t *p;
    uint32_t first;
    (void)ctx;
    if (buf == 0 || page >= NV_PAGES || len > NV_PAGE_SIZE || len < 4u) {
        return ECU_HAL_ERR_ARG;
    }
    p = nv_page(page);
    memcpy(&first, p, sizeof first);
    /* erased flash reads 0xFF; RAM that was never written reads 0 in QEMU */
    if (first == 0xFFFFFFFFu || first == 0u) {
        return ECU_HAL_ERR_BLANK;
    }
    memcpy(buf, p, len);
    return ECU_HAL_OK;
}

static int mps2_nv_write(void *ctx, uint32_t page, const void *buf, uint32_t len)
{
    uint8_t *p;
    (void)ctx;
    if (buf == 0 || page >= NV_PAGES || len > NV_PAGE_SIZE) {
        return ECU_HAL_ERR_ARG;
    }
    p = nv_page(page);
    memset(p, 0xFF, NV_PAGE_SIZE); /* "erase" */
    memcpy(p, buf, len);           /* "program" */
    return ECU_HAL_OK;
}

/* ---- status output: the console, on change --------------------------------- */
static uint8_t last_mode = 0xFFu;
static uint16_t last_fault = 0xFFFFu;

static int mps2_status_out(void *ctx, uint8_t mode, uint16_t fault)
{
    static const char *const names[4] = { "INIT", "IDLE", "RUN", "FAULT" };
    (void)ctx;
    if (mode != last_mode || fault != last_fault) {
        sh_puts("ecu: mode ");
        sh_puts(mode < 4u ? names[mode] : "?");
        sh_puts(" fault ");
        sh_put_hex32(fault);
        sh_puts("\n");
        last_mode = mode;
        last_fault = fault;
    }
    return ECU_HAL_OK;
}

int mps2_hal_init(ecu_hal_t *hal)
{
    if (hal == 0) {
        return ECU_HAL_ERR_ARG;
    }
    memset(hal, 0, sizeof *hal);
    hal->ctx = 0;
    hal->time_us = mps2_time_us;
    hal->pos_read = board_pos_read;
    hal->motor_set = board_motor_set;
    hal->wdg_feed = mps2_wdg_feed;
    hal->reset_cause = mps2_reset_cause;
    hal->nv_read = mps2_nv_read;
    hal->nv_write = mps2_nv_write;
    hal->nv_page_size = NV_PAGE_SIZE;
    hal->nv_pages = NV_PAGES;
    hal->status_out = mps2_status_out;
    hal->can_send = 0; /* CAN: a separate issue */
    hal->can_recv = 0;
    return ECU_HAL_OK;
}
