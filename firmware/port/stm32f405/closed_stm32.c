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

/* x >= 0 with 9 decimals */
static void put_fixed9(double x)
{
    const uint64_t v = (uint64_t)(x * 1e9 + 0.5);
    char frac[10];
    uint64_t f = v % 1000000000u;
    int i;
    con_put_u64(v / 1000000000u);
    for (i = 8; i >= 0; i--) {
        frac[i] = (char)('0' + (int)(f % 10u));
        f /= 10u;
    }
    frac[9] = '\0';
    con_puts(".");
    con_puts(frac);
}

int main(void)
{
    static const char *const names[4] = { "pid", "fpid", "smcpid", "assg" };
    char cmdline[64];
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
        uint32_t i;
        for (i = 0; i < 4u; i++) {
            char key[16] = "ctl="; /* + the longest name, "smcpid", and its NUL */
            memcpy(key + 4, names[i], strlen(names[i]) + 1u);
            if (strstr(cmdline, key) != 0) {
                kind = i;
            }
        }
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
    con_puts("{\"scenario\": \"");
    con_puts(ecu_scn_builtin.name);
    con_puts("\", \"controller\": \"");
    con_puts(names[kind]);
    con_puts("\", \"build\": \"");
    con_puts(ASSG_FIXED ? "fixed" : "float");
    con_puts("\", \"target\": \"stm32f405\", \"clock_failed\": ");
    con_put_u32(clk.failed);
    con_puts(", \"rmse_m\": ");
    put_fixed9(m.rmse_m);
    con_puts(", \"are_pct\": ");
    put_fixed9(m.are_pct);
    con_puts(", \"max_abs_err_m\": ");
    put_fixed9(m.max_abs_err_m);
    con_puts(", \"energy_j\": ");
    put_fixed9(m.energy_j);
    con_puts(", \"steps\": ");
    con_put_u32((uint32_t)m.steps);
    con_puts(", \"trace_ticks\": ");
    con_put_u32(trace.n);
    con_puts(", \"trace_crc\": \"");
    con_put_hex32(trace.crc);
    con_puts("\"");
    con_puts(", \"faults\": ");
    con_put_u32(d.faults);
    con_puts(", \"ctl_errors\": ");
    con_put_u32(d.ctl_errors);
    con_puts("}\n");
    con_flush();
    return (d.faults == 0u) ? 0 : 1;
}
