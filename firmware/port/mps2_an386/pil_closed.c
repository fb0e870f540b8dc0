/*
 * Processor-in-the-loop test image 2: closed loop on the target.
 *
 * The application and the EHA plant of host_sim (double precision, software
 * floating point on the Cortex-M4F) run the scenario compiled into the image
 * (scenarios/sine.ini) on the virtual clock, exactly as the host's virtual
 * ECU does with --accel 0.  The image prints one JSON line of metrics
 * (RMSE eq. 42, ARE eq. 43, max error, energy); the test compares the RMSE
 * with the host's.  The command line (-append "ctl=pid") picks the
 * controller; ASSG by default.
 */
#include <stdint.h>
#include <string.h>

#include "ecu_sim.h"
#include "semihost.h"

static ecu_sim_t sim;
static ecu_app_t app;
static ecu_hal_t hal;

/* x >= 0 with 9 decimals */
static void put_fixed9(double x)
{
    const uint64_t v = (uint64_t)(x * 1e9 + 0.5);
    char frac[10];
    uint64_t f = v % 1000000000u;
    int i;
    sh_put_u64(v / 1000000000u);
    for (i = 8; i >= 0; i--) {
        frac[i] = (char)('0' + (int)(f % 10u));
        f /= 10u;
    }
    frac[9] = '\0';
    sh_puts(".");
    sh_puts(frac);
}

int main(void)
{
    static const char *const names[4] = { "pid", "fpid", "smcpid", "assg" };
    char cmdline[64];
    uint32_t kind = ECU_CTL_ASSG;
    ecu_sim_metrics_t m;
    ecu_diag_t d;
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
        sh_puts("closed: init failed\n");
        return 2;
    }
    while (!ecu_scn_done(&sim.drv)) {
        if (ecu_sim_run_tick(&sim, &app) < -100 || sim.drv.status != ECU_OK) {
            sh_puts("closed: the plant or the driver failed\n");
            return 3;
        }
    }
    (void)ecu_sim_metrics(&sim, &m);
    (void)ecu_app_get_diag(&app, &d);
    sh_puts("{\"scenario\": \"");
    sh_puts(ecu_scn_builtin.name);
    sh_puts("\", \"controller\": \"");
    sh_puts(names[kind]);
    sh_puts("\", \"build\": \"");
    sh_puts(ASSG_FIXED ? "fixed" : "float");
    sh_puts("\", \"target\": \"cortex-m4\", \"rmse_m\": ");
    put_fixed9(m.rmse_m);
    sh_puts(", \"are_pct\": ");
    put_fixed9(m.are_pct);
    sh_puts(", \"max_abs_err_m\": ");
    put_fixed9(m.max_abs_err_m);
    sh_puts(", \"energy_j\": ");
    put_fixed9(m.energy_j);
    sh_puts(", \"steps\": ");
    sh_put_u32((uint32_t)m.steps);
    sh_puts(", \"faults\": ");
    sh_put_u32(d.faults);
    sh_puts(", \"ctl_errors\": ");
    sh_put_u32(d.ctl_errors);
    sh_puts("}\n");
    return (d.faults == 0u) ? 0 : 1;
}
