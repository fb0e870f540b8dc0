/*
 * Test image of the STM32F405 port: the closed loop with the plant in
 * process, as the MPS2 port's pil_closed.c and the host's virtual ECU
 * (--accel 0) do: the application and the EHA plant of host_sim (double
 * precision, software floating point) run the scenario compiled into the
 * image (scenarios/sine.ini, the paper's sinusoid) on the virtual clock.
 *
 * The image starts as the product does (clock with its fallback, console on
 * USART2), prints the clock line, then one JSON line of metrics (RMSE
 * eq. 42, ARE eq. 43, max error, energy), and exits through semihosting.
 * The semihosting command line (-append "ctl=pid") picks the controller;
 * ASSG by default.
 */
#include <stdint.h>
#include <string.h>

#include "board.h"
#include "ecu_closed.h"
#include "ecu_sim.h"
#include "semihost.h"
#include "stm32_clock.h"
#include "stm32_console.h"

static ecu_sim_t sim;
static ecu_app_t app;
static ecu_hal_t hal;
static stm32_clock_t clk;

/* CRC-32 of every tick's sensor value, reference and command, as the host's
 * --record file lays them out (three little-endian 32-bit words per tick):
 * the fixed build's trace must equal the host's bit for bit. */
typedef struct {
    uint32_t crc;
    uint32_t n;
} trace_t;
static trace_t trace;

static void put_bits(uint8_t *b, assg_real_t x)
{
    uint32_t v;
    memcpy(&v, &x, sizeof v);
    b[0] = (uint8_t)v;
    b[1] = (uint8_t)(v >> 8);
    b[2] = (uint8_t)(v >> 16);
    b[3] = (uint8_t)(v >> 24);
}

static void trace_sample(void *user, const ecu_sim_sample_t *smp)
{
    trace_t *t = (trace_t *)user;
    uint8_t b[12];
    put_bits(b, smp->y_in);
    put_bits(b + 4, smp->r);
    put_bits(b + 8, smp->u);
    t->crc = ecu_crc32(t->crc, b, 12u);
    t->n++;
}

int main(void)
{
    char cmdline[64];
    char b[ECU_FMT_BUF];
    uint32_t kind = ECU_CTL_ASSG;
    ecu_sim_metrics_t m;
    ecu_diag_t d;
    (void)stm32_clock_init(&clk, BOARD_HSE_HZ, STM32_CLOCK_POLLS);
    (void)con_init(clk.pclk1_hz, BOARD_CON_BAUD);
    con_puts("stm32f405: clock ");
    con_puts(stm32_clock_str(&clk));
    con_puts("\n");
    con_flush();
    if (sh_cmdline(cmdline, (uint32_t)sizeof cmdline) >= 0) {
        kind = ecu_closed_kind(cmdline);
    }
    if (ecu_sim_init(&sim, &ecu_scn_builtin, kind, 0) != ECU_OK || ecu_sim_hal(&sim, &hal) != ECU_OK ||
        ecu_app_init(&app, &hal) != ECU_OK) {
        con_puts("closed: init failed\n");
        return 2;
    }
    sim.record = trace_sample;
    sim.record_user = &trace;
    while (!ecu_scn_done(&sim.drv)) {
        if (ecu_sim_run_tick(&sim, &app) < -100 || sim.drv.status != ECU_OK) {
            con_puts("closed: the plant or the driver failed\n");
            return 3;
        }
    }
    (void)ecu_sim_metrics(&sim, &m);
    (void)ecu_app_get_diag(&app, &d);
    ecu_closed_put_head(con_puts, kind, "stm32f405");
    ecu_closed_put_field(con_puts, "clock_failed", ecu_fmt_u64(b, clk.failed));
    ecu_closed_put_metrics(con_puts, &m);
    ecu_closed_put_field(con_puts, "trace_ticks", ecu_fmt_u64(b, trace.n));
    con_puts(", \"trace_crc\": \"");
    con_puts(ecu_fmt_hex32(b, trace.crc));
    con_puts("\"");
    ecu_closed_put_tail(con_puts, &d);
    con_flush();
    return (d.faults == 0u) ? 0 : 1;
}
