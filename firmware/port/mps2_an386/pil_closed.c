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

#include "ecu_closed.h"
#include "ecu_sim.h"
#include "semihost.h"

static ecu_sim_t sim;
static ecu_app_t app;
static ecu_hal_t hal;

int main(void)
{
    char cmdline[64];
    uint32_t kind = ECU_CTL_ASSG;
    ecu_sim_metrics_t m;
    ecu_diag_t d;
    if (sh_cmdline(cmdline, (uint32_t)sizeof cmdline) >= 0) {
        kind = ecu_closed_kind(cmdline);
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
    ecu_closed_put_head(sh_puts, kind, "cortex-m4");
    ecu_closed_put_metrics(sh_puts, &m);
    ecu_closed_put_tail(sh_puts, &d);
    return (d.faults == 0u) ? 0 : 1;
}
